# Simulated hardware: the sim camera, the sim lens operator and slider (doubles of the rig's devices, on
# the product's optical model, daemon/optics), and the sim pairs and sequences they would shoot, with
# their truth, for the tests and the bench.
add_library(flarerig_sim STATIC
  sim/sim_camera.cpp sim/sim_pair.cpp sim/hard_cases.cpp sim/sim_lens_operator.cpp sim/multiview_ghosts.cpp sim/multiview_sequence.cpp sim/sim_slider.cpp)
target_link_libraries(flarerig_sim PUBLIC flarerig_optics flarerig_drivers PRIVATE flarerig_warnings)

# Plate firmware simulators behind a pseudo-terminal (the real drivers and line protocols run against them).
add_library(flarerig_firmware_sim STATIC firmware/pty_firmware.cpp firmware/grbl_firmware.cpp firmware/psfp_firmware.cpp firmware/sim_plate.cpp usb/fake_usb_plate.cpp)
target_link_libraries(flarerig_firmware_sim PUBLIC flarerig_drivers flarerig_sim Threads::Threads PRIVATE util flarerig_warnings)
add_executable(flarerig-firmware-sim firmware/firmware_sim_main.cpp)
target_link_libraries(flarerig-firmware-sim PRIVATE flarerig_firmware_sim flarerig_warnings)

# The PTP/IP camera simulator: the real libgphoto2 and the stock gphoto2 CLI drive a simulated camera.
add_library(flarerig_ptpip_sim STATIC ptpip/ptp_codec.cpp ptpip/ptp_properties.cpp ptpip/ptpip_camera.cpp)
target_link_libraries(flarerig_ptpip_sim PUBLIC flarerig_sim Threads::Threads PRIVATE flarerig_warnings)
add_executable(flarerig-ptpip-camera ptpip/ptpip_camera_main.cpp)
target_link_libraries(flarerig-ptpip-camera PRIVATE flarerig_ptpip_sim CLI11::CLI11 flarerig_warnings)
