# SPDX-License-Identifier: MIT
# Included by CTest (a TEST_INCLUDE_FILES entry, see tests/CMakeLists.txt): lists the GoogleTest
# binary's tests and adds one CTest test per test suite, `<label>.<Suite>`, running
# `--gtest_filter=<Suite>.*`. One process per suite rather than per test: a process start costs
# 0.2 s (ASan, the unit binary) to 0.8 s (ASan, the binaries linking OpenImageIO), which across
# ~650 tests was a third of CI's test time.
# Variables set by the including file: _exe, _label, _timeout, _workdir.
if(NOT EXISTS "${_exe}")
  add_test("${_label}.NOT_BUILT" "${_exe}")
  return()
endif()
execute_process(COMMAND "${_exe}" --gtest_list_tests
                OUTPUT_VARIABLE _out ERROR_VARIABLE _err RESULT_VARIABLE _rc TIMEOUT 60)
if(NOT _rc EQUAL 0)
  message(WARNING "lightslab: ${_exe} --gtest_list_tests failed (${_rc}): ${_err}")
  add_test("${_label}.DISCOVERY_FAILED" "${_exe}" --gtest_list_tests)
  return()
endif()
string(REPLACE "\n" ";" _lines "${_out}")
foreach(_line IN LISTS _lines)
  # Suite lines start in column 0 ("Suite." or "Typed/0.  # TypeParam = ..."); test lines are indented.
  if(_line MATCHES "^([^ #]+)\\.")
    set(_suite "${CMAKE_MATCH_1}")
    set(_name "${_label}.${_suite}")
    # LIGHTSLAB_GTEST_EXCLUDE (when ctest runs): GoogleTest patterns, ':'-separated, left out of
    # every suite (scripts/test's TSan stage).
    set(_filter "${_suite}.*")
    if(NOT "$ENV{LIGHTSLAB_GTEST_EXCLUDE}" STREQUAL "")
      string(APPEND _filter "-$ENV{LIGHTSLAB_GTEST_EXCLUDE}")
    endif()
    add_test("${_name}" "${_exe}" "--gtest_filter=${_filter}")
    # Skipped only when no test of the suite ran (every one called GTEST_SKIP).
    set_tests_properties("${_name}" PROPERTIES LABELS "${_label}" TIMEOUT "${_timeout}"
                         WORKING_DIRECTORY "${_workdir}" SKIP_REGULAR_EXPRESSION "\\[  PASSED  \\] 0 tests")
  endif()
endforeach()
