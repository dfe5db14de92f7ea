# SPDX-License-Identifier: MIT
# Fuzz targets (libFuzzer). Each <name>_fuzz.cpp defines LLVMFuzzerTestOneInput and is built
#   - with the tests (any compiler; LIGHTSLAB_FUZZ_REPLAY): lightslab_fuzz_<name>_replay, which runs it over the seed
#     corpus fuzz/corpus/<name>/ and the regressions fuzz/regressions/<name>/ (ctest fuzz.<name>,
#     label fuzz): every input that ever crashed stays a test, in every sanitizer build;
#   - with LIGHTSLAB_BUILD_FUZZERS=ON (Clang): lightslab_fuzz_<name>, the libFuzzer binary with
#     AddressSanitizer and UndefinedBehaviorSanitizer, which scripts/fuzz runs for a bounded time.
# A target is built only when the lightslab components it reads with exist.
option(LIGHTSLAB_FUZZ_REPLAY "With the tests, replay the fuzz corpora (ctest fuzz.<target>)" ON)
if(NOT COMMAND lightslab_own_target)
  include("${PROJECT_SOURCE_DIR}/cmake/LightslabTesting.cmake")
endif()

set(_fuzz_targets "")
function(_lightslab_fuzz name opt)  # opt: -O0 or -O1; ARGN: libraries
  foreach(_lib IN LISTS ARGN)
    if(NOT TARGET ${_lib})
      message(STATUS "lightslab: skipping fuzz target ${name} (no ${_lib})")
      return()
    endif()
  endforeach()
  set(_src "${CMAKE_CURRENT_SOURCE_DIR}/${name}_fuzz.cpp")
  if(LIGHTSLAB_BUILD_TESTS AND LIGHTSLAB_FUZZ_REPLAY)
    add_executable(lightslab_fuzz_${name}_replay ${_src} replay_main.cpp)
    target_include_directories(lightslab_fuzz_${name}_replay PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
    target_link_libraries(lightslab_fuzz_${name}_replay PRIVATE lightslab::lightslab ${ARGN})
    lightslab_own_target(lightslab_fuzz_${name}_replay)
    set(_inputs "${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}")
    if(IS_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}")
      list(APPEND _inputs "${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}")
    endif()
    add_test(NAME fuzz.${name} COMMAND lightslab_fuzz_${name}_replay ${_inputs})
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  endif()
  if(LIGHTSLAB_BUILD_FUZZERS)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
      message(FATAL_ERROR "lightslab: LIGHTSLAB_BUILD_FUZZERS needs Clang (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}")
    endif()
    add_executable(lightslab_fuzz_${name} ${_src})
    target_include_directories(lightslab_fuzz_${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
    target_link_libraries(lightslab_fuzz_${name} PRIVATE lightslab::lightslab ${ARGN})
    lightslab_own_target(lightslab_fuzz_${name})
    target_compile_options(lightslab_fuzz_${name} PRIVATE
      -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g1 ${opt})
    target_link_options(lightslab_fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  endif()
  set(_fuzz_targets ${_fuzz_targets} ${name} PARENT_SCOPE)
endfunction()

# The readers at -O0: their time goes to OpenEXR (optimized, uninstrumented) and file I/O, so -O1
# tried no more inputs a second here and took four times as long to compile (every sample type).
# The parser at -O1: seven times the inputs a second of -O0, for 30 s of compiling.
_lightslab_fuzz(field_file -O0 lightslab::oiio)
_lightslab_fuzz(vq_file -O0 lightslab::oiio)
find_package(CLI11 CONFIG QUIET)
_lightslab_fuzz(cli -O1 lightslab::embree CLI11::CLI11)
message(STATUS "lightslab: fuzz targets: ${_fuzz_targets}")
