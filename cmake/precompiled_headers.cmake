# Precompiled headers for every flarerig target with a few sources (FLARERIG_PCH, on by default).
#
# Why: nearly every translation unit includes nlohmann/json, OpenCV's core and imgproc, fmt and a dozen
# standard headers; parsing them is ~3 s of a typical unit's ~7 s of compile time on this project's
# 2-core CI machine, paid ~220 times per build and again in the sanitizer build. A per-target PCH parses
# them once per target. Per target, not shared (REUSE_FROM): the targets differ in definitions (spdlog,
# httplib, the driver switches) and GCC refuses a PCH built with other ones.
#
# The cost of the convenience: a file that forgets to include one of these still compiles here. Configure
# with -DFLARERIG_PCH=OFF to check a file's own includes (clang-tidy reads compile_commands.json and
# does not see the PCH either).
if(NOT FLARERIG_PCH)
  return()
endif()

set(flarerig_pch_headers
  <algorithm> <chrono> <cmath> <filesystem> <functional> <map> <memory> <optional> <string> <vector>
  <fmt/format.h> <nlohmann/json.hpp> <opencv2/core.hpp> <opencv2/imgproc.hpp>)

function(flarerig_collect_targets dir out)
  get_property(targets DIRECTORY "${dir}" PROPERTY BUILDSYSTEM_TARGETS)
  get_property(subdirs DIRECTORY "${dir}" PROPERTY SUBDIRECTORIES)
  foreach(sub IN LISTS subdirs)
    flarerig_collect_targets("${sub}" more)
    list(APPEND targets ${more})
  endforeach()
  set(${out} ${targets} PARENT_SCOPE)
endfunction()

flarerig_collect_targets("${CMAKE_SOURCE_DIR}" flarerig_all_targets)
foreach(t IN LISTS flarerig_all_targets)
  get_target_property(type ${t} TYPE)
  if(NOT type STREQUAL "STATIC_LIBRARY" AND NOT type STREQUAL "EXECUTABLE")
    continue()
  endif()
  get_target_property(sources ${t} SOURCES)
  list(FILTER sources INCLUDE REGEX "\\.cpp$")
  list(LENGTH sources n)
  if(n LESS 3)  # the PCH costs about as much as one unit: not worth it below three
    continue()
  endif()
  target_precompile_headers(${t} PRIVATE ${flarerig_pch_headers})
  if(t STREQUAL "flarerig_unit_tests")
    target_precompile_headers(${t} PRIVATE <gtest/gtest.h>)
  endif()
endforeach()
