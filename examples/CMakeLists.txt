# SPDX-License-Identifier: MIT
# Examples: examples/<name>/<name>.cpp, listed explicitly below. Each is built into
# <build>/examples/<name>/<name> and registered with ctest as example.<name> (label example),
# run from the build directory with its TEST_ARGS (small, fast inputs).
#
#   lightslab_add_example(<name> [REQUIRES <component>...] [LIBS <library>...] [TEST_ARGS <arg>...])
#
# An example whose components are missing is skipped with a STATUS line.
option(LIGHTSLAB_EXAMPLES_NATIVE "Build the examples with -march=native" ON)

function(lightslab_add_example name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "REQUIRES;LIBS;TEST_ARGS")
  set(_src "${CMAKE_CURRENT_SOURCE_DIR}/${name}/${name}.cpp")
  if(NOT EXISTS "${_src}")
    message(STATUS "lightslab: skipping example ${name} (examples/${name}/${name}.cpp not found)")
    return()
  endif()
  lightslab_missing_components(_missing ${arg_REQUIRES})
  if(_missing)
    message(STATUS "lightslab: skipping example ${name} (no lightslab::${_missing})")
    return()
  endif()
  add_executable(${name} "${_src}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/${name}")
  target_link_libraries(${name} PRIVATE lightslab::lightslab)
  foreach(_c IN LISTS arg_REQUIRES)
    target_link_libraries(${name} PRIVATE lightslab::${_c})
  endforeach()
  target_link_libraries(${name} PRIVATE ${arg_LIBS})
  target_compile_definitions(${name} PRIVATE LIGHTSLAB_EXAMPLE_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  # The examples report speed: build them for this CPU (F16C for Half samples, AVX for 8-lane
  # setup), as a user rendering on it would. The library itself imposes no flags.
  if(LIGHTSLAB_EXAMPLES_NATIVE AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${name} PRIVATE -march=native)
  endif()
  lightslab_own_target(${name})
  add_test(NAME example.${name} COMMAND ${name} ${arg_TEST_ARGS} WORKING_DIRECTORY "${CMAKE_BINARY_DIR}")
  set_tests_properties(example.${name} PROPERTIES LABELS example TIMEOUT 300)
endfunction()

# The PSNR floors are regression guards just under the measured values of --small (bunny 20.7 dB,
# sphere 20.6 dB, both at 12x12 (s,t) x 64x64 (u,v) on a view slab; the lowest row counts).
lightslab_add_example(demo REQUIRES oiio embree mesh TEST_ARGS --small --out example-output --min-psnr 19.5)
if(TARGET demo)
  add_test(NAME example.demo_sphere COMMAND demo --small --sphere --out example-output-sphere --min-psnr 19.5
           WORKING_DIRECTORY "${CMAKE_BINARY_DIR}")
  set_tests_properties(example.demo_sphere PROPERTIES LABELS example TIMEOUT 300)
endif()

# The compile-time configured examples (examples/common/configured.hpp): each configuration is a
# type. Their tests run the --small size (8x8 x 48x48 fields, 128x128 frames); the PSNR floors are
# regression guards just under the values measured there.
set(_floors paper_parabolic 18.5 octahedral_half 18.5 mirror 20 prism 33)  # measured 20.19, 19.96, 21.80, 35.98
while(_floors)
  list(POP_FRONT _floors _ex _floor)
  lightslab_add_example(${_ex} REQUIRES oiio embree mesh
                        TEST_ARGS --small --out example-output/${_ex} --min-psnr ${_floor})
endwhile()

# Near-field illumination (issue 5): environment map against illumination light field against the
# direct reference. Guards under the --small --sphere values measured: light field 26.45 dB on the
# object, 4.4 dB above the environment map.
lightslab_add_example(near_field REQUIRES oiio embree mesh
                      TEST_ARGS --small --sphere --out example-output/near_field --min-psnr 25 --min-gap 3)

# The interactive viewer (examples/viewer): a GLFW window on the GL backend. Its test opens it
# under Xvfb and compares a screenshot with the headless render of the same view
# (tests/tool/viewer_test.sh, test tool.viewer).
find_package(glfw3 3.3 QUIET)
find_package(CLI11 CONFIG QUIET)
lightslab_missing_components(_viewer_missing gl oiio embree)
if(_viewer_missing OR NOT TARGET glfw OR NOT TARGET CLI11::CLI11)
  message(STATUS "lightslab: skipping example viewer (needs lightslab::gl, oiio, embree, GLFW 3.3 (libglfw3-dev) and CLI11)")
else()
  add_executable(viewer viewer/viewer.cpp)
  set_target_properties(viewer PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/viewer")
  target_link_libraries(viewer PRIVATE lightslab::lightslab lightslab::gl lightslab::oiio lightslab::embree glfw CLI11::CLI11)
  target_compile_definitions(viewer PRIVATE LIGHTSLAB_EXAMPLE_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  lightslab_own_target(viewer)
  if(LIGHTSLAB_BUILD_TESTS AND TARGET lightslab_tool)
    add_test(NAME tool.viewer
      COMMAND bash "${PROJECT_SOURCE_DIR}/tests/tool/viewer_test.sh" "$<TARGET_FILE:viewer>"
              "$<TARGET_FILE:lightslab_tool>" "${CMAKE_CURRENT_SOURCE_DIR}/data" "${CMAKE_BINARY_DIR}/tests/tool-viewer-work")
    set_tests_properties(tool.viewer PROPERTIES LABELS "tool;gl;example" TIMEOUT 300 COST 100)
  endif()
endif()
