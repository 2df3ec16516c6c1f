# Simulated hardware: the physics sim camera (and, later, plate firmware simulators).
add_library(flarerig_sim STATIC
  sim/lens_state.cpp sim/pupil_psf.cpp sim/night_scene.cpp sim/renderer.cpp sim/sensor.cpp sim/sim_camera.cpp sim/sim_pair.cpp sim/sim_lens_operator.cpp)
target_link_libraries(flarerig_sim PUBLIC flarerig_drivers PRIVATE flarerig_warnings)
