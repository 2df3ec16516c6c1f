# The independent test-frame generator (README.md here): night static-check pairs and ghost frames written
# apart from mocks/sim. Added from the top-level CMakeLists.txt before tests/ and bench/, so both link it.
add_library(flarerig_independent_frames STATIC
  independent_scene.cpp independent_flare.cpp independent_sensor.cpp independent_night.cpp independent_ghosts.cpp)
target_include_directories(flarerig_independent_frames PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(flarerig_independent_frames PUBLIC opencv_core opencv_imgproc PRIVATE flarerig_warnings)
