# Unit tests (GoogleTest) mirror the tree; integration tests run the real binaries on the sims.
find_package(GTest REQUIRED)
find_package(ZLIB REQUIRED)  # test_image_limits writes a PNG header by hand
find_package(TIFF REQUIRED)  # ... and a float TIFF with NaN in it
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)  # test_web's HTTP client (the daemon serves with libmicrohttpd)
add_executable(flarerig_unit_tests
  unit/test_catalog.cpp unit/test_pupil_psf.cpp unit/test_renderer.cpp unit/test_image_io.cpp
  unit/test_static_check.cpp unit/test_static_check_input.cpp unit/test_hard_cases.cpp unit/test_shot_recorder.cpp unit/test_registry.cpp unit/test_drivers.cpp unit/test_engine.cpp unit/test_plates.cpp unit/test_dataset.cpp unit/test_psf_similarity.cpp unit/test_psf_field.cpp unit/test_field_psf.cpp unit/test_calibration_plan.cpp unit/test_ptpip_camera.cpp unit/test_engine_ptpip.cpp
  unit/test_engine_crash.cpp unit/test_kind_registry.cpp unit/test_rig_seams.cpp unit/test_sensor_kind.cpp unit/test_engine_host.cpp unit/test_csv.cpp unit/test_export.cpp unit/test_pictures.cpp unit/test_synth.cpp unit/test_synth_catalog.cpp unit/test_template_extraction.cpp unit/test_synth_isp.cpp unit/test_synth_backgrounds.cpp unit/test_flare7k.cpp
  unit/test_ghost_analysis.cpp unit/test_slider_scene.cpp unit/test_multiview_session.cpp unit/test_multiview_fusion.cpp unit/test_layered_registration.cpp unit/test_reflective_pair.cpp unit/test_independent_frames.cpp unit/test_static_night.cpp unit/test_web.cpp
  unit/test_json_line_server.cpp unit/test_serial_lock.cpp unit/test_image_limits.cpp
  unit/test_catalog_sql.cpp unit/test_export_paths.cpp unit/test_utf8.cpp unit/test_fuzz_regressions.cpp unit/test_rejection_cause.cpp
  unit/test_shared_catalog.cpp unit/test_shared_catalog_concurrency.cpp unit/test_pg_dialect.cpp support/pg_server.cpp support/ghost_frames.cpp)
target_link_libraries(flarerig_unit_tests PRIVATE flarerig_shared_export flarerig_shared_catalog flarerig_ghost_store flarerig_http flarerig_ptpip_sim flarerig_synth flarerig_dataset flarerig_api flarerig_engine flarerig_firmware_sim flarerig_capture flarerig_backends flarerig_sim flarerig_independent_frames PkgConfig::SERIALPORT PkgConfig::HTTPLIB GTest::gtest_main ZLIB::ZLIB TIFF::TIFF flarerig_warnings)
# The tests' own code is glue around the code under test (which keeps its -O2): -O1 here compiles a test
# file in 0.76x the time of -O2, and 0.63x under the sanitizers (22.7 s -> 14.2 s for test_synth_backgrounds.cpp),
# the largest part of the sanitized build.
target_compile_options(flarerig_unit_tests PRIVATE $<$<CONFIG:RelWithDebInfo>:-O1>)
set_source_files_properties(unit/test_fuzz_regressions.cpp PROPERTIES COMPILE_DEFINITIONS FLARERIG_FUZZ_REGRESSIONS="${CMAKE_CURRENT_SOURCE_DIR}/fuzz-regressions")
if(NOT (WITH_GPHOTO2 AND WITH_SERIALPORT AND WITH_LIBUSB))
  message(FATAL_ERROR "the unit tests need all three real drivers (WITH_GPHOTO2, WITH_SERIALPORT, WITH_LIBUSB)")
endif()
include(GoogleTest)
gtest_discover_tests(flarerig_unit_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

add_test(NAME cli_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_test.sh $<TARGET_FILE:flarerig>)
set_tests_properties(cli_integration PROPERTIES TIMEOUT 300)

add_test(NAME daemon_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/daemon_test.sh $<TARGET_FILE_DIR:flarerig>)
set_tests_properties(daemon_integration PROPERTIES TIMEOUT 600)

# The real COLMAP (CPU) on a sim multi-view sequence exported with --layout colmap: every view registered.
add_test(NAME colmap_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/colmap_test.sh $<TARGET_FILE_DIR:flarerig>)
set_tests_properties(colmap_integration PROPERTIES TIMEOUT 600)

# The lab's shared catalogue through the CLI: four sim rigs sync into a real PostgreSQL at once while a
# reader queries; repeat, cut and resumed syncs; --files; catalog pairs / stats --catalog against --root.
add_test(NAME lab_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/lab_test.sh $<TARGET_FILE:flarerig>)
set_tests_properties(lab_integration PROPERTIES TIMEOUT 600)

add_test(NAME ptpip_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/ptpip_test.sh $<TARGET_FILE_DIR:flarerig>)
set_tests_properties(ptpip_integration PROPERTIES TIMEOUT 300)

# The operator page in a real headless Chromium (tests/web: puppeteer-core from npm, Debian's chromium).
add_test(NAME web_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/web/run.sh $<TARGET_FILE_DIR:flarerigd> ${CMAKE_BINARY_DIR}/test-artifacts)
set_tests_properties(web_integration PROPERTIES TIMEOUT 300)

# `./run.sh demo` builds only what scripts/demo.sh runs (ninja's command list for the demo's targets).
add_test(NAME run_sh_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/run_sh_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(run_sh_integration PROPERTIES TIMEOUT 60)

add_test(NAME socket_access_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/socket_access_test.sh $<TARGET_FILE_DIR:flarerig>)
set_tests_properties(socket_access_integration PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)

# #30: the HTTP layer under hostile and heavy clients, loopback only and bounded in time. The hostile test
# replays each reproduction of the issue; the load test holds 200 slowloris clients, 500 idle event
# streams and 1,000 token-less connects while it measures /api/status and SIGTERM (bench/RESULTS.md).
add_test(NAME http_hostile_integration COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/http_hostile_test.py $<TARGET_FILE_DIR:flarerigd>)
set_tests_properties(http_hostile_integration PROPERTIES TIMEOUT 180)
add_test(NAME http_load_integration COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/http_load_test.py $<TARGET_FILE_DIR:flarerigd> ${CMAKE_BINARY_DIR}/test-artifacts/http_load.json)
set_tests_properties(http_load_integration PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
