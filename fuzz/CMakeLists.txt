# libFuzzer targets (#16): built by `./run.sh fuzz` into build-fuzz/ with clang (-fsanitize=fuzzer,address,
# undefined), never part of the default build. Each target links only the sources it exercises.
# The inputs of crashes found are kept in tests/fuzz-regressions/TARGET/ and replayed by the unit test
# FuzzRegressions (tests/unit/test_fuzz_regressions.cpp) in the normal build.
cmake_minimum_required(VERSION 3.20)
project(flarerig_fuzz CXX)
set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(root ${CMAKE_CURRENT_SOURCE_DIR}/..)
# libstdc++ 12's <expected> (every flarerig Result<T>) wants __cpp_concepts >= 202002L; clang 16 implements
# what it uses (P0848) but still reports 201907L. clang 14 does not, so the fuzz build uses clang 16.
add_compile_options(-U__cpp_concepts -D__cpp_concepts=202002L -Wno-builtin-macro-redefined)
find_package(PkgConfig REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(fmt REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
find_package(PNG REQUIRED)
find_package(TIFF REQUIRED)
find_package(JPEG REQUIRED)
find_package(ICU REQUIRED COMPONENTS uc)
# The code under test, instrumented for coverage; every target links it (fuzz/harnesses.h names them all).
add_library(fuzz_core STATIC ${root}/drivers/core/csv.cpp ${root}/drivers/core/error.cpp ${root}/daemon/engine/kinds/capture/plan.cpp
  ${root}/drivers/core/utf8.cpp ${root}/drivers/core/image_limits.cpp ${root}/daemon/api/request_line.cpp
  ${root}/drivers/plate/grbl_replies.cpp ${root}/drivers/plate/psfp_replies.cpp ${root}/mocks/ptpip/ptp_codec.cpp ${root}/mocks/ptpip/ptp_properties.cpp)
target_include_directories(fuzz_core PUBLIC ${root} ${OpenCV_INCLUDE_DIRS})
target_compile_options(fuzz_core PRIVATE -fsanitize=fuzzer-no-link,address,undefined -g -O1)
target_link_libraries(fuzz_core PUBLIC nlohmann_json::nlohmann_json fmt::fmt PNG::PNG TIFF::TIFF JPEG::JPEG ICU::uc ${OpenCV_LIBS})
set(sanitize -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
foreach(t csv plan utf8 image_header request_line grbl_reply psfp_reply ptpip)
  add_executable(${t}_fuzz ${t}_fuzz.cpp)
  target_compile_options(${t}_fuzz PRIVATE ${sanitize})
  target_link_options(${t}_fuzz PRIVATE ${sanitize})
  target_link_libraries(${t}_fuzz PRIVATE fuzz_core)
endforeach()
