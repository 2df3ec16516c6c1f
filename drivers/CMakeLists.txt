# Device interfaces, core value types and the real backends (the only code that includes device libraries).
add_library(flarerig_core STATIC
  core/error.cpp core/csv.cpp core/image_io.cpp core/png_luminance.cpp core/image_limits.cpp core/image_size.cpp core/utf8.cpp core/sha256.cpp core/durable_file.cpp core/crash_point.cpp)
# libpng / libtiff / libjpeg: image headers read before OpenCV decodes anything (core/image_limits).
find_package(PNG REQUIRED)
find_package(TIFF REQUIRED)
find_package(JPEG REQUIRED)
find_package(ICU REQUIRED COMPONENTS uc)  # core/utf8: device strings made valid UTF-8
target_link_libraries(flarerig_core PUBLIC fmt::fmt ${OpenCV_LIBS} PkgConfig::LIBRAW OpenSSL::Crypto PRIVATE PNG::PNG TIFF::TIFF JPEG::JPEG ICU::uc flarerig_warnings)
target_include_directories(flarerig_core PUBLIC ${OpenCV_INCLUDE_DIRS})

add_library(flarerig_drivers STATIC registry.cpp serial/pty_link.cpp serial/port_lock.cpp plate/grbl_codes.cpp plate/grbl_replies.cpp plate/grbl_plate.cpp plate/psfp_replies.cpp plate/psfp_plate.cpp)
target_link_libraries(flarerig_drivers PUBLIC flarerig_core PRIVATE flarerig_warnings)

if(WITH_GPHOTO2)
  target_sources(flarerig_drivers PRIVATE gphoto2/gphoto2_camera.cpp gphoto2/gphoto2_errors.cpp gphoto2/gphoto2_values.cpp gphoto2/capture_sequence.cpp)
  target_link_libraries(flarerig_drivers PRIVATE PkgConfig::GPHOTO2)
  target_compile_definitions(flarerig_drivers PUBLIC FLARERIG_WITH_GPHOTO2=1)
endif()
if(WITH_SERIALPORT)
  target_sources(flarerig_drivers PRIVATE serial/libserialport_link.cpp)
  target_link_libraries(flarerig_drivers PRIVATE PkgConfig::SERIALPORT)
  target_compile_definitions(flarerig_drivers PUBLIC FLARERIG_WITH_SERIALPORT=1)
else()
  target_sources(flarerig_drivers PRIVATE serial/pty_only_link.cpp)
endif()
if(WITH_LIBUSB)
  target_sources(flarerig_drivers PRIVATE usb/usb_devices.cpp usb/libusb_transport.cpp plate/usb_plate.cpp)
  target_link_libraries(flarerig_drivers PRIVATE PkgConfig::LIBUSB)
  target_compile_definitions(flarerig_drivers PUBLIC FLARERIG_WITH_LIBUSB=1)
endif()
