# SPDX-License-Identifier: MIT
# ctest driver for tests/compile_fail: builds one target of the build tree and checks the outcome.
#   cmake -DBUILD_DIR=<dir> -DTARGET=<target> [-DCONFIG=<cfg>] -DEXPECT=fail|pass
#         [-DREGEX_FILE=<file holding the regex the compiler output must match>] -DSOURCE=<file>
#         [-DPASS_WHAT=<what EXPECT=pass checks, for its messages>]
#         -P compile_check.cmake
cmake_minimum_required(VERSION 3.25)

foreach(_v IN ITEMS BUILD_DIR TARGET EXPECT)
  if(NOT DEFINED ${_v} OR "${${_v}}" STREQUAL "")
    message(FATAL_ERROR "compile_check.cmake: -D${_v}=... is required")
  endif()
endforeach()

set(_cmd "${CMAKE_COMMAND}" --build "${BUILD_DIR}" --target "${TARGET}")
if(NOT "${CONFIG}" STREQUAL "")
  list(APPEND _cmd --config "${CONFIG}")
endif()
execute_process(COMMAND ${_cmd} RESULT_VARIABLE _rc OUTPUT_VARIABLE _out ERROR_VARIABLE _out)

if(EXPECT STREQUAL "fail")
  if(_rc EQUAL 0)
    message(FATAL_ERROR "${SOURCE}: compiled, but it must fail to compile.\n"
                        "(remove the object file or touch the source to retry)\n${_out}")
  endif()
  file(READ "${REGEX_FILE}" _regex)
  string(STRIP "${_regex}" _regex)
  if(NOT _out MATCHES "${_regex}")
    message(FATAL_ERROR "${SOURCE}: failed to compile as expected, but no diagnostic matches\n"
                        "  EXPECT-ERROR: ${_regex}\ncompiler output:\n${_out}")
  endif()
  message(STATUS "${SOURCE}: fails to compile, with a diagnostic matching '${_regex}'")
elseif(EXPECT STREQUAL "pass")
  if(NOT DEFINED PASS_WHAT OR "${PASS_WHAT}" STREQUAL "")
    set(PASS_WHAT "the positive twin (-DLIGHTSLAB_POSITIVE_TWIN) must compile")
  endif()
  if(NOT _rc EQUAL 0)
    message(FATAL_ERROR "${SOURCE}: ${PASS_WHAT}, but failed (${_rc}):\n${_out}")
  endif()
  message(STATUS "${SOURCE}: compiles (${PASS_WHAT})")
else()
  message(FATAL_ERROR "compile_check.cmake: EXPECT must be fail or pass, not '${EXPECT}'")
endif()
