# flarerig_bench prints speed-against-error tables (scripts/bench.sh runs it; bench/RESULTS.md records one run).
find_package(OpenCV REQUIRED COMPONENTS video)
add_executable(flarerig_bench flarerig_bench.cpp catalog_bench.cpp psf_bench.cpp capture_loop_bench.cpp engine_session_bench.cpp ptpip_sim_process.cpp
  hard_case_bench.cpp static_floor_bench.cpp static_decode_bench.cpp pair_cache.cpp ghost_bench.cpp ghost_scene_bench.cpp fusion_bench.cpp synth_bench.cpp render_bench.cpp
  shared_catalog_bench.cpp night_bench.cpp template_bench.cpp ${CMAKE_SOURCE_DIR}/tests/support/pg_server.cpp
  ${CMAKE_SOURCE_DIR}/tests/support/ghost_frames.cpp)
target_link_libraries(flarerig_bench PRIVATE flarerig_independent_frames flarerig_shared_catalog flarerig_engine flarerig_backends flarerig_capture flarerig_analysis flarerig_catalog flarerig_synth flarerig_sim opencv_video CLI11::CLI11 flarerig_warnings)
add_dependencies(flarerig_bench flarerig-ptpip-camera flarerig)
