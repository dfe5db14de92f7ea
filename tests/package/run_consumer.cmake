# SPDX-License-Identifier: MIT
# ctest driver for the package tests: configures, builds and runs tests/package/consumer against
#   MODE=find_package      lightslab installed (cmake --install) into INSTALL_PREFIX
#   MODE=build_tree        lightslab's build tree (lightslab_DIR=LIGHTSLAB_BINARY_DIR, from export())
#   MODE=add_subdirectory  lightslab's source tree, added with add_subdirectory()
# Every mode works in its own WORK_DIR, so the tests can run in parallel.
cmake_minimum_required(VERSION 3.25)

foreach(_v IN ITEMS MODE BUILD_DIR LIGHTSLAB_BINARY_DIR SOURCE_DIR CONSUMER_DIR WORK_DIR INSTALL_PREFIX GENERATOR CXX_COMPILER)
  if(NOT DEFINED ${_v} OR "${${_v}}" STREQUAL "")
    message(FATAL_ERROR "run_consumer.cmake: -D${_v}=... is required")
  endif()
endforeach()

# _step(<name> <command>...): run, log to WORK_DIR/<name>.log, stop with the log on failure.
function(_step name)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE _rc OUTPUT_VARIABLE _out ERROR_VARIABLE _out)
  file(WRITE "${WORK_DIR}/${name}.log" "${ARGN}\n\n${_out}")
  if(NOT _rc EQUAL 0)
    string(REPLACE ";" " " _cmd "${ARGN}")
    message(FATAL_ERROR "package test ${MODE}: step '${name}' failed (${_rc})\n  ${_cmd}\n${_out}")
  endif()
  message(STATUS "package test ${MODE}: ${name} ok")
endfunction()

set(_config_args "")
if(NOT "${CONFIG}" STREQUAL "")
  set(_config_args --config "${CONFIG}")
endif()

file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")

set(_configure
  "${CMAKE_COMMAND}" -S "${CONSUMER_DIR}" -B "${WORK_DIR}/build" -G "${GENERATOR}"
  "-DCMAKE_CXX_COMPILER=${CXX_COMPILER}"
  -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
  "-DLIGHTSLAB_CONSUMER_MODE=${MODE}"
  "-DLIGHTSLAB_CONSUMER_COMPONENTS=${COMPONENTS}")
if(NOT "${MAKE_PROGRAM}" STREQUAL "")
  list(APPEND _configure "-DCMAKE_MAKE_PROGRAM=${MAKE_PROGRAM}")
endif()
if(NOT "${CONFIG}" STREQUAL "")
  list(APPEND _configure "-DCMAKE_BUILD_TYPE=${CONFIG}")
endif()

if(MODE STREQUAL "find_package")
  # Several modes may run at once; only this one writes INSTALL_PREFIX.
  file(REMOVE_RECURSE "${INSTALL_PREFIX}")
  _step(install "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${INSTALL_PREFIX}" ${_config_args})
  file(GLOB_RECURSE _configs "${INSTALL_PREFIX}/*/lightslabConfig.cmake")
  if(NOT EXISTS "${INSTALL_PREFIX}/include/lightslab/lightslab.hpp" OR NOT _configs)
    message(FATAL_ERROR "package test: the install into ${INSTALL_PREFIX} lacks lightslab/lightslab.hpp or lightslabConfig.cmake")
  endif()
  list(APPEND _configure "-DCMAKE_PREFIX_PATH=${INSTALL_PREFIX}")
  set(_expected_dir "${INSTALL_PREFIX}")
elseif(MODE STREQUAL "build_tree")
  list(APPEND _configure "-Dlightslab_DIR=${LIGHTSLAB_BINARY_DIR}")
  set(_expected_dir "${LIGHTSLAB_BINARY_DIR}")
elseif(MODE STREQUAL "add_subdirectory")
  list(APPEND _configure "-DLIGHTSLAB_SOURCE_DIR=${SOURCE_DIR}")
else()
  message(FATAL_ERROR "run_consumer.cmake: unknown MODE '${MODE}'")
endif()

_step(configure ${_configure})

if(DEFINED _expected_dir)
  # Make sure the package came from where this test put it, not from somewhere else on the system.
  file(STRINGS "${WORK_DIR}/build/CMakeCache.txt" _dir_line REGEX "^lightslab_DIR:")
  string(REGEX REPLACE "^lightslab_DIR:[A-Z]+=" "" _found_dir "${_dir_line}")
  string(FIND "${_found_dir}" "${_expected_dir}" _pos)
  if(NOT _pos EQUAL 0)
    message(FATAL_ERROR "package test ${MODE}: found lightslab in '${_found_dir}', expected under '${_expected_dir}'")
  endif()
endif()

_step(build "${CMAKE_COMMAND}" --build "${WORK_DIR}/build" ${_config_args})
_step(run "${WORK_DIR}/build/bin/lightslab_consumer")
