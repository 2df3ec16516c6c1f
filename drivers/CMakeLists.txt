# Device interfaces, core value types and the real backends (the only code that includes device libraries).
add_library(flarerig_core STATIC
  core/error.cpp core/image_io.cpp core/sha256.cpp core/durable_file.cpp)
target_link_libraries(flarerig_core PUBLIC fmt::fmt ${OpenCV_LIBS} PkgConfig::LIBRAW OpenSSL::Crypto PRIVATE flarerig_warnings)
target_include_directories(flarerig_core PUBLIC ${OpenCV_INCLUDE_DIRS})

add_library(flarerig_drivers STATIC registry.cpp)
target_link_libraries(flarerig_drivers PUBLIC flarerig_core PRIVATE flarerig_warnings)
