# Unit tests (GoogleTest) mirror the tree; integration tests run the real binaries on the sims.
find_package(GTest REQUIRED)
add_executable(flarerig_unit_tests
  unit/test_catalog.cpp unit/test_pupil_psf.cpp unit/test_renderer.cpp unit/test_image_io.cpp
  unit/test_static_check.cpp unit/test_hard_cases.cpp unit/test_shot_recorder.cpp unit/test_registry.cpp unit/test_drivers.cpp unit/test_engine.cpp unit/test_plates.cpp unit/test_dataset.cpp unit/test_psf_similarity.cpp unit/test_calibration_plan.cpp unit/test_ptpip_camera.cpp
  unit/test_engine_crash.cpp unit/test_engine_host.cpp unit/test_csv.cpp unit/test_export.cpp unit/test_pictures.cpp unit/test_synth.cpp
  unit/test_shared_catalog.cpp unit/test_shared_catalog_concurrency.cpp support/pg_server.cpp)
target_link_libraries(flarerig_unit_tests PRIVATE flarerig_shared_catalog flarerig_ptpip_sim flarerig_synth flarerig_dataset flarerig_api flarerig_engine flarerig_firmware_sim flarerig_capture flarerig_backends flarerig_sim PkgConfig::SERIALPORT GTest::gtest_main flarerig_warnings)
if(NOT (WITH_GPHOTO2 AND WITH_SERIALPORT AND WITH_LIBUSB))
  message(FATAL_ERROR "the unit tests need all three real drivers (WITH_GPHOTO2, WITH_SERIALPORT, WITH_LIBUSB)")
endif()
include(GoogleTest)
gtest_discover_tests(flarerig_unit_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

add_test(NAME cli_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_test.sh $<TARGET_FILE:flarerig>)
set_tests_properties(cli_integration PROPERTIES TIMEOUT 300)

add_test(NAME daemon_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/daemon_test.sh $<TARGET_FILE_DIR:flarerig>)
set_tests_properties(daemon_integration PROPERTIES TIMEOUT 600)

add_test(NAME ptpip_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/ptpip_test.sh $<TARGET_FILE_DIR:flarerig>)
set_tests_properties(ptpip_integration PROPERTIES TIMEOUT 300)
