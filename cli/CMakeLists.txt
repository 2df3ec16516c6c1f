# The flarerig command-line tool.
add_executable(flarerig main.cpp cmd_sim.cpp cmd_check_static.cpp cmd_demo.cpp cmd_catalog.cpp cmd_devices.cpp cmd_operator.cpp cmd_plate.cpp cmd_camera.cpp cmd_catalog_query.cpp cmd_catalog_sync.cpp cmd_dataset.cpp cmd_psf.cpp cmd_synth.cpp cmd_calibrate.cpp client.cpp parse_errors.cpp operator_print.cpp session_run.cpp calibrate_print.cpp)
target_link_libraries(flarerig PRIVATE flarerig_shared_catalog flarerig_synth flarerig_dataset flarerig_engine flarerig_capture flarerig_backends flarerig_sim CLI11::CLI11 nlohmann_json::nlohmann_json flarerig_warnings)
