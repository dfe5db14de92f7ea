# SPDX-License-Identifier: MIT
# lightslab tests. Labels: unit, <component>, header_check, compile_fail, package.
#   tests/unit/*_test.cpp              -> lightslab_unit_tests   (core only)
#   tests/simd/*_test.cpp              -> lightslab_simd_tests   (core, built with -mavx2 -mfma -mf16c; x86-64)
#   tests/<component>/*_test.cpp       -> lightslab_<component>_tests, for component oiio, embree, gl, mesh,
#                                         built only when lightslab::<component> exists
#   tests/support/                     -> shared helpers: #include "support/x.hpp" or "x.hpp"
#   tests/compile_fail/*.cpp           -> must fail to compile, matching "// EXPECT-ERROR: <regex>";
#                                         with -DLIGHTSLAB_POSITIVE_TWIN it must compile
#   tests/package/                     -> consumer projects (find_package, add_subdirectory, build tree)
# New *_test.cpp / compile_fail files are picked up at the next build (CONFIGURE_DEPENDS globs).
find_package(GTest REQUIRED)

set(_support_dirs "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/support")

# ---------------------------------------------------------------------------------------------
# GoogleTest suites
# LIGHTSLAB_TEST_SUITES: ON (every suite), unit (the foundation's: tests/unit and tests/simd),
# plain (the suites that only a build without sanitizers has: the AVX-512 bit-identity suite at
# -O2 and the portable suite, below) or OFF (none; the header, compile-fail, package, tool and
# example tests remain). scripts/test builds and runs every suite in its sanitizer configuration
# and the plain ones in Debug.
set(LIGHTSLAB_TEST_SUITES ON CACHE STRING "With the tests, the GoogleTest suites to build and run: ON (all), unit, plain, OFF")
set_property(CACHE LIGHTSLAB_TEST_SUITES PROPERTY STRINGS ON unit plain OFF)
if(NOT LIGHTSLAB_TEST_SUITES MATCHES "^(unit|plain|ON|OFF|on|off|TRUE|FALSE|true|false|1|0)$")
  message(FATAL_ERROR "LIGHTSLAB_TEST_SUITES is '${LIGHTSLAB_TEST_SUITES}': ON, unit, plain or OFF")
endif()
set(_lightslab_unit_suites OFF)       # tests/unit, tests/simd and their AVX-512 builds
set(_lightslab_plain_suites OFF)      # the suites built only without sanitizers
set(_lightslab_component_suites OFF)
if(LIGHTSLAB_TEST_SUITES STREQUAL "plain")
  if(LIGHTSLAB_SANITIZE)
    message(FATAL_ERROR "LIGHTSLAB_TEST_SUITES=plain builds the suites that only a build without sanitizers has, "
                        "but LIGHTSLAB_SANITIZE is '${LIGHTSLAB_SANITIZE}': use unit or ON")
  endif()
  set(_lightslab_plain_suites ON)
elseif(LIGHTSLAB_TEST_SUITES STREQUAL "unit")
  set(_lightslab_unit_suites ON)
  set(_lightslab_plain_suites ON)
elseif(LIGHTSLAB_TEST_SUITES)
  set(_lightslab_unit_suites ON)
  set(_lightslab_plain_suites ON)
  set(_lightslab_component_suites ON)
endif()
option(LIGHTSLAB_TEST_PCH "Precompile the headers the GoogleTest suites share" ON)
set(_lightslab_pch_oiio <lightslab/io/field_file.hpp> <lightslab/io/vq_file.hpp> <lightslab/io/image.hpp>)
set(_lightslab_pch_embree <lightslab/bake/bake.hpp> <lightslab/bake/reference.hpp> <lightslab/render/two_pass.hpp>)
function(_lightslab_add_suite target dir label)   # ARGN: extra libraries [SOURCES files...: instead of dir's]
  cmake_parse_arguments(PARSE_ARGV 3 _suite "" "" "SOURCES")
  if(_suite_SOURCES)
    set(_sources ${_suite_SOURCES})
  else()
    file(GLOB _sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cpp")
  endif()
  if(NOT _sources)
    return()
  endif()
  add_executable(${target} ${_sources})
  target_include_directories(${target} PRIVATE ${_support_dirs})
  target_link_libraries(${target} PRIVATE lightslab::lightslab ${_suite_UNPARSED_ARGUMENTS} GTest::gtest_main)
  if(TARGET GTest::gmock)
    target_link_libraries(${target} PRIVATE GTest::gmock)
  endif()
  lightslab_own_target(${target})
  # Suites of several files share one precompiled header: GoogleTest, the core library and the
  # component's heaviest headers take 2 to 5 s to parse in every file, as long as many files'
  # own code (LIGHTSLAB_TEST_PCH=OFF: none; the header checks compile each header without it).
  list(LENGTH _sources _n_sources)
  if(LIGHTSLAB_TEST_PCH AND _n_sources GREATER 1)
    target_precompile_headers(${target} PRIVATE <gtest/gtest.h> <lightslab/lightslab.hpp> ${_lightslab_pch_${label}})
  endif()
  # One CTest test per GoogleTest suite, `<label>.<Suite>`, found when ctest runs
  # (cmake/scripts/gtest_suites.cmake).
  set(_include "${CMAKE_CURRENT_BINARY_DIR}/${target}_suites.cmake")
  file(GENERATE OUTPUT "${_include}" CONTENT
"set(_exe \"$<TARGET_FILE:${target}>\")
set(_label \"${label}\")
set(_timeout 600)
set(_workdir \"${CMAKE_CURRENT_BINARY_DIR}\")
include(\"${PROJECT_SOURCE_DIR}/cmake/scripts/gtest_suites.cmake\")
")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${_include}")
endfunction()

if(_lightslab_unit_suites OR _lightslab_plain_suites)
  if(_lightslab_unit_suites)
    _lightslab_add_suite(lightslab_unit_tests unit unit)
  endif()
  # tests/simd: the vector kernels, compiled with the instruction sets they need whatever the
  # build's flags (the kernels are chosen at compile time), skipped at run time on CPUs without them.
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag("-mavx2 -mfma -mf16c" LIGHTSLAB_CXX_HAS_AVX2_FLAGS)
  if(LIGHTSLAB_CXX_HAS_AVX2_FLAGS AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
    if(_lightslab_unit_suites)
      _lightslab_add_suite(lightslab_simd_tests simd unit)
      target_compile_options(lightslab_simd_tests PRIVATE -mavx2 -mfma -mf16c)
    endif()
    # With AVX-512 the batch lookups' setup runs 16 lanes at once (detail/simd.hpp): the kernels'
    # and the batch lookups' bit-identity tests (and the fan decode's and sqrt_lanes') again, built with -mavx512f, where the building
    # machine can run them (the binary may use AVX-512 anywhere, so no run-time skip is possible).
    check_cxx_compiler_flag("-mavx512f -mavx2 -mfma -mf16c" LIGHTSLAB_CXX_HAS_AVX512_FLAGS)
    set(_host_avx512 OFF)
    if(EXISTS /proc/cpuinfo)
      file(STRINGS /proc/cpuinfo _avx512_flags REGEX "^flags.* avx512f( |$)" LIMIT_COUNT 1)
      if(_avx512_flags)
        set(_host_avx512 ON)
      endif()
    endif()
    if(LIGHTSLAB_CXX_HAS_AVX512_FLAGS AND _host_avx512)
      _lightslab_add_suite(lightslab_simd512_tests simd simd512 SOURCES
        "${CMAKE_CURRENT_SOURCE_DIR}/simd/quad_kernel_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/simd/env_kernel_test.cpp"
        "${CMAKE_CURRENT_SOURCE_DIR}/unit/batch_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/unit/block_paths_test.cpp"
        "${CMAKE_CURRENT_SOURCE_DIR}/unit/two_plane_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/unit/lanes_test.cpp"
        "${CMAKE_CURRENT_SOURCE_DIR}/unit/coverage_tiles_test.cpp"
        "${CMAKE_CURRENT_SOURCE_DIR}/unit/direction_blend_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/unit/seam_mask_test.cpp"
        "${CMAKE_CURRENT_SOURCE_DIR}/unit/slab_atlas_test.cpp")
      target_compile_options(lightslab_simd512_tests PRIVATE -mavx512f -mavx2 -mfma -mf16c)
      # -O2: a compiler contracts a * b + c into a fused multiply-add only when it optimizes, so
      # only an optimized build with FMA sees a site that contracts in one caller and not in
      # another (SlabAtlas::local did, and broke the Illumination's batch bit identity). Not in
      # the sanitizer builds, where it only costs compile time (the Debug run covers it).
      if(NOT LIGHTSLAB_SANITIZE)
        target_compile_options(lightslab_simd512_tests PRIVATE -O2)
      endif()
      # -mavx512f alone (no -mfma, no -mf16c: GCC still fuses with AVX-512F's own FMA, which
      # LIGHTSLAB_FMA counts): the same bit-identity tests, without the FMA3/F16C kernel suites.
      if(_lightslab_unit_suites)
        _lightslab_add_suite(lightslab_simd512_nofma_tests simd simd512_nofma SOURCES
          "${CMAKE_CURRENT_SOURCE_DIR}/unit/batch_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/unit/block_paths_test.cpp"
          "${CMAKE_CURRENT_SOURCE_DIR}/unit/two_plane_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/unit/lanes_test.cpp"
          "${CMAKE_CURRENT_SOURCE_DIR}/unit/coverage_tiles_test.cpp"
          "${CMAKE_CURRENT_SOURCE_DIR}/unit/direction_blend_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/unit/seam_mask_test.cpp"
          "${CMAKE_CURRENT_SOURCE_DIR}/unit/slab_atlas_test.cpp")
        target_compile_options(lightslab_simd512_nofma_tests PRIVATE -mavx512f)
      endif()
    else()
      message(STATUS "lightslab: skipping the AVX-512 batch tests (no -mavx512f, or this machine has no AVX-512)")
    endif()
  endif()
  # The portable path: detail/simd.hpp without GNU vector extensions (LIGHTSLAB_NO_VECTOR_EXT),
  # where the block functions run their scalar twins lane by lane, as with a compiler that has
  # none: the batch and block paths' bit-identity suites, resampling and prefiltering, VQ's
  # distance, built that way so that the #else branches compile and give the same answers. Not
  # in the sanitizer builds (compile time: the Debug run covers it).
  if(NOT LIGHTSLAB_SANITIZE)
    _lightslab_add_suite(lightslab_portable_tests unit portable SOURCES
      "${CMAKE_CURRENT_SOURCE_DIR}/unit/batch_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/unit/block_paths_test.cpp"
      "${CMAKE_CURRENT_SOURCE_DIR}/unit/two_plane_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/unit/lanes_test.cpp"
      "${CMAKE_CURRENT_SOURCE_DIR}/unit/direction_blend_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/unit/slab_atlas_test.cpp"
      "${CMAKE_CURRENT_SOURCE_DIR}/unit/env_resample_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/unit/vq_train_test.cpp")
    target_compile_definitions(lightslab_portable_tests PRIVATE LIGHTSLAB_NO_VECTOR_EXT)
  endif()
  if(_lightslab_component_suites)  # the components' suites (LIGHTSLAB_TEST_SUITES=ON)
    foreach(_comp IN ITEMS oiio embree gl mesh)
      file(GLOB _have CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${_comp}/*_test.cpp")
      if(NOT _have)
        continue()
      endif()
      if(_comp STREQUAL "gl" AND NOT TARGET lightslab::embree)
        message(STATUS "lightslab: skipping tests/gl (they bake their fields: no lightslab::embree)")
      elseif(TARGET lightslab::${_comp})
        _lightslab_add_suite(lightslab_${_comp}_tests ${_comp} ${_comp} lightslab::${_comp})
        target_compile_definitions(lightslab_${_comp}_tests PRIVATE
          LIGHTSLAB_TEST_DATA="${PROJECT_SOURCE_DIR}/examples/data")
        if(_comp STREQUAL "gl")  # the GL tests render fields baked with Embree
          target_link_libraries(lightslab_gl_tests PRIVATE lightslab::embree)
        endif()
        if(_comp STREQUAL "embree" AND TARGET lightslab::mesh)  # the tracer tests also trace the shipped meshes
          target_link_libraries(lightslab_embree_tests PRIVATE lightslab::mesh)
          target_compile_definitions(lightslab_embree_tests PRIVATE LIGHTSLAB_TEST_HAVE_MESH=1)
        endif()
        # The tracer's packets run their lanes' bookkeeping block_lanes at a time (4 with SSE, as
        # above; 8 with AVX2, 16 with AVX-512): its tests again at the wider widths, where the
        # compiler has the flags and (for AVX-512, which the binary may use anywhere) this machine
        # the instructions (AVX-512: with the two-pass renderer tests too). Labels embree_avx2, embree_avx512.
        if(_comp STREQUAL "embree" AND LIGHTSLAB_CXX_HAS_AVX2_FLAGS AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
          set(_tracer_widths avx2)
          if(LIGHTSLAB_CXX_HAS_AVX512_FLAGS AND _host_avx512)
            list(APPEND _tracer_widths avx512)
          endif()
          foreach(_w IN LISTS _tracer_widths)
            set(_w_sources "${CMAKE_CURRENT_SOURCE_DIR}/embree/tracer_test.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/embree/hard_inputs_test.cpp")
            if(_w STREQUAL "avx512")  # and the renderer's direction blending, whose taps AVX-512 gathers
              list(APPEND _w_sources "${CMAKE_CURRENT_SOURCE_DIR}/embree/two_pass_test.cpp")
            endif()
            _lightslab_add_suite(lightslab_embree_${_w}_tests embree embree_${_w} lightslab::embree SOURCES ${_w_sources})
            target_compile_definitions(lightslab_embree_${_w}_tests PRIVATE
              LIGHTSLAB_TEST_DATA="${PROJECT_SOURCE_DIR}/examples/data")
            if(_w STREQUAL "avx2")
              target_compile_options(lightslab_embree_${_w}_tests PRIVATE -mavx2 -mfma -mf16c)
            else()
              target_compile_options(lightslab_embree_${_w}_tests PRIVATE -mavx512f -mavx2 -mfma -mf16c)
            endif()
          endforeach()
        endif()
      else()
        message(STATUS "lightslab: skipping tests/${_comp} (no lightslab::${_comp})")
      endif()
    endforeach()
  endif()
endif()

# The hard-case suite's list (tests/hard_cases.list, run by scripts/hard-cases): every name in it
# must be a test of these binaries.
if(TARGET lightslab_unit_tests AND TARGET lightslab_embree_tests)
  add_test(NAME hard_cases.list
    COMMAND bash "${PROJECT_SOURCE_DIR}/scripts/hard-cases" --check "$<TARGET_FILE_DIR:lightslab_unit_tests>")
  set_tests_properties(hard_cases.list PROPERTIES LABELS unit TIMEOUT 60)
endif()

# ---------------------------------------------------------------------------------------------
# Header self-containment: one generated TU per public header, including it twice.
# Core headers compile with lightslab::lightslab only; io/, bake/ (or embree/) and gl/ headers get
# their component (a per-header LIGHTSLAB_HEADER_COMPONENT_<id> wins over the directory's: io/mesh.hpp
# -> mesh), and are skipped without it. Since OpenImageIO's, Embree's and GL's headers sit in
# /usr/include, test header_check.core_dependencies also scans core headers for such includes.
if(LIGHTSLAB_CHECK_HEADERS)
  set(_include_root "${PROJECT_SOURCE_DIR}/include")
  file(GLOB_RECURSE _headers CONFIGURE_DEPENDS RELATIVE "${_include_root}"
       "${_include_root}/lightslab/*.hpp" "${_include_root}/lightslab/*.h")
  set(_check_core "")
  set(_check_oiio "")
  set(_check_embree "")
  set(_check_gl "")
  set(_check_mesh "")
  set(_skipped "")
  foreach(_h IN LISTS _headers)
    set(_comp core)
    string(MAKE_C_IDENTIFIER "${_h}" _id)
    if(DEFINED LIGHTSLAB_HEADER_COMPONENT_${_id})
      set(_comp ${LIGHTSLAB_HEADER_COMPONENT_${_id}})
    elseif(_h MATCHES "^lightslab/([^/]+)/")
      if(DEFINED LIGHTSLAB_HEADER_DIR_COMPONENT_${CMAKE_MATCH_1})
        set(_comp ${LIGHTSLAB_HEADER_DIR_COMPONENT_${CMAKE_MATCH_1}})
      endif()
    endif()
    if(NOT _comp STREQUAL "core" AND NOT TARGET lightslab::${_comp})
      list(APPEND _skipped "${_h}")
      continue()
    endif()
    set(_tu "${CMAKE_CURRENT_BINARY_DIR}/header_check/${_id}.cpp")
    file(CONFIGURE OUTPUT "${_tu}" @ONLY CONTENT
"// Generated by tests/CMakeLists.txt: <@_h@> must compile alone and be include-guarded.
#include <@_h@>
#include <@_h@>
")
    list(APPEND _check_${_comp} "${_tu}")
  endforeach()
  if(_skipped)
    list(LENGTH _skipped _n)
    message(STATUS "lightslab: header check skips ${_n} header(s) whose component is missing")
  endif()

  if(_check_core)
    add_library(lightslab_header_check OBJECT ${_check_core})
    target_link_libraries(lightslab_header_check PRIVATE lightslab::lightslab)
    lightslab_own_target(lightslab_header_check)
  else()
    add_custom_target(lightslab_header_check ALL)
  endif()
  foreach(_comp IN ITEMS oiio embree gl mesh)
    if(_check_${_comp})
      add_library(lightslab_header_check_${_comp} OBJECT ${_check_${_comp}})
      target_link_libraries(lightslab_header_check_${_comp} PRIVATE lightslab::lightslab lightslab::${_comp})
      lightslab_own_target(lightslab_header_check_${_comp})
      add_dependencies(lightslab_header_check lightslab_header_check_${_comp})
    endif()
  endforeach()
endif()

# ---------------------------------------------------------------------------------------------
# Optimized builds free of warnings: tests/warnings/optimized.cpp instantiates the CPU hot paths
# (renders in every map with every code and VQ, batch lookups) and must compile at -O2 with
# -Wall -Wextra -Wpedantic -Wshadow -Werror for x86-64-v3 (AVX2, FMA, F16C) and x86-64-v4
# (AVX-512): warnings that only inlining shows (GCC 12's -Wmaybe-uninitialized of an intrinsic's
# undefined source) never reach the Debug suites. With the header check, so only in the main
# configuration; built at test time (about 30 s each), in the build tree's lock.
if(LIGHTSLAB_CHECK_HEADERS AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang"
   AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  include(CheckCXXCompilerFlag)
  foreach(_isa IN ITEMS x86-64-v3 x86-64-v4)
    string(MAKE_C_IDENTIFIER "${_isa}" _isa_id)
    check_cxx_compiler_flag("-march=${_isa}" LIGHTSLAB_CXX_HAS_MARCH_${_isa_id})
    if(NOT LIGHTSLAB_CXX_HAS_MARCH_${_isa_id})
      message(STATUS "lightslab: skipping warnings.optimized_${_isa_id} (no -march=${_isa})")
      continue()
    endif()
    set(_tgt lightslab_warnings_optimized_${_isa_id})
    add_library(${_tgt} OBJECT EXCLUDE_FROM_ALL "${CMAKE_CURRENT_SOURCE_DIR}/warnings/optimized.cpp")
    # not lightslab_own_target: its sanitizer flags would change the warnings, and -Werror is
    # the point here, whatever LIGHTSLAB_WERROR says
    target_link_libraries(${_tgt} PRIVATE lightslab::lightslab)
    target_compile_options(${_tgt} PRIVATE -O2 -g0 -march=${_isa} -Wall -Wextra -Wpedantic -Wshadow -Werror)
    set_target_properties(${_tgt} PROPERTIES CXX_EXTENSIONS OFF)
    add_test(NAME warnings.optimized_${_isa_id}
      COMMAND "${CMAKE_COMMAND}" "-DBUILD_DIR=${CMAKE_BINARY_DIR}" "-DTARGET=${_tgt}" "-DCONFIG=$<CONFIG>"
              "-DEXPECT=pass" "-DSOURCE=tests/warnings/optimized.cpp (-O2 -march=${_isa} -Werror)"
              "-DPASS_WHAT=must compile free of warnings" -P "${PROJECT_SOURCE_DIR}/cmake/scripts/compile_check.cmake")
    set_tests_properties(warnings.optimized_${_isa_id} PROPERTIES
      LABELS warnings RESOURCE_LOCK lightslab_build_tree TIMEOUT 600 COST 1000)  # started first: the longest
  endforeach()
endif()

add_test(NAME header_check.core_dependencies
  COMMAND "${CMAKE_COMMAND}" "-DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include"
          -P "${PROJECT_SOURCE_DIR}/cmake/scripts/check_core_headers.cmake")
set_tests_properties(header_check.core_dependencies PROPERTIES LABELS header_check)

# ---------------------------------------------------------------------------------------------
# Compile-fail tests with positive twins. Each file needs "// EXPECT-ERROR: <regex>" and may say
# "// REQUIRES: <component>..." (skipped when a component is missing).
set(_cf_driver "${PROJECT_SOURCE_DIR}/cmake/scripts/compile_check.cmake")
file(GLOB _cf_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/*.cpp")
foreach(_src IN LISTS _cf_sources)
  get_filename_component(_name "${_src}" NAME_WE)
  string(MAKE_C_IDENTIFIER "${_name}" _id)
  file(READ "${_src}" _text)
  if(NOT _text MATCHES "//[ \t]*EXPECT-ERROR:[ \t]*([^\r\n]*)")
    message(FATAL_ERROR "tests/compile_fail/${_name}.cpp: missing a line '// EXPECT-ERROR: <regex>'")
  endif()
  string(STRIP "${CMAKE_MATCH_1}" _regex)
  if(_regex STREQUAL "")
    message(FATAL_ERROR "tests/compile_fail/${_name}.cpp: empty EXPECT-ERROR regex")
  endif()
  lightslab_file_requirements("${_src}" _reqs)
  lightslab_missing_components(_missing ${_reqs})
  if(_missing)
    message(STATUS "lightslab: skipping compile_fail/${_name} (no lightslab::${_missing})")
    continue()
  endif()
  set(_regex_file "${CMAKE_CURRENT_BINARY_DIR}/compile_fail/${_id}.regex")
  file(WRITE "${_regex_file}" "${_regex}\n")

  set(_libs lightslab::lightslab)
  foreach(_r IN LISTS _reqs)
    list(APPEND _libs lightslab::${_r})
  endforeach()
  foreach(_kind IN ITEMS fail twin)
    set(_tgt lightslab_compile_fail_${_id}_${_kind})
    add_library(${_tgt} OBJECT EXCLUDE_FROM_ALL "${_src}")
    target_include_directories(${_tgt} PRIVATE ${_support_dirs})
    target_link_libraries(${_tgt} PRIVATE ${_libs})
    lightslab_own_target(${_tgt})
    if(_kind STREQUAL "twin")
      target_compile_definitions(${_tgt} PRIVATE LIGHTSLAB_POSITIVE_TWIN)
      set(_test compile_fail.${_name}.twin)
      set(_expect pass)
    else()
      set(_test compile_fail.${_name})
      set(_expect fail)
    endif()
    add_test(NAME ${_test}
      COMMAND "${CMAKE_COMMAND}"
        "-DBUILD_DIR=${CMAKE_BINARY_DIR}" "-DTARGET=${_tgt}" "-DCONFIG=$<CONFIG>"
        "-DEXPECT=${_expect}" "-DREGEX_FILE=${_regex_file}" "-DSOURCE=tests/compile_fail/${_name}.cpp"
        -P "${_cf_driver}")
    # They build in this build tree: one at a time.
    set_tests_properties(${_test} PROPERTIES
      LABELS compile_fail RESOURCE_LOCK lightslab_build_tree TIMEOUT 300)
  endforeach()
endforeach()

# ---------------------------------------------------------------------------------------------
# Package tests: consumers of the installed package, of the build tree, and of add_subdirectory.
set(_pkg_driver "${CMAKE_CURRENT_SOURCE_DIR}/package/run_consumer.cmake")
string(REPLACE ";" "," _pkg_components "${LIGHTSLAB_COMPONENTS}")
foreach(_mode IN ITEMS find_package build_tree add_subdirectory)
  add_test(NAME package.${_mode}
    COMMAND "${CMAKE_COMMAND}"
      "-DMODE=${_mode}"
      "-DBUILD_DIR=${CMAKE_BINARY_DIR}"
      "-DLIGHTSLAB_BINARY_DIR=${PROJECT_BINARY_DIR}"
      "-DSOURCE_DIR=${PROJECT_SOURCE_DIR}"
      "-DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/package/consumer"
      "-DWORK_DIR=${CMAKE_BINARY_DIR}/package/${_mode}"
      "-DINSTALL_PREFIX=${CMAKE_BINARY_DIR}/package-prefix"
      "-DCOMPONENTS=${_pkg_components}"
      "-DGENERATOR=${CMAKE_GENERATOR}"
      "-DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM}"
      "-DCXX_COMPILER=${CMAKE_CXX_COMPILER}"
      "-DCONFIG=$<CONFIG>"
      -P "${_pkg_driver}")
  set_tests_properties(package.${_mode} PROPERTIES LABELS package TIMEOUT 600)
endforeach()

# ---------------------------------------------------------------------------------------------
# The command-line tool, end to end (tests/tool/cli_test.sh).
if(TARGET lightslab_tool)
  add_test(NAME tool.cli
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/tool/cli_test.sh" "$<TARGET_FILE:lightslab_tool>"
            "${PROJECT_SOURCE_DIR}/examples/data" "${CMAKE_CURRENT_BINARY_DIR}/tool-work")
  # COST: the longest tests start first (with -j2 on a clean build, tool.cli used to start last
  # and run alone for two minutes under ASan).
  set_tests_properties(tool.cli PROPERTIES LABELS tool TIMEOUT 300 COST 1000)
  # bake --checkpoint / --resume, Ctrl-C included (tests/tool/checkpoint_test.sh).
  add_test(NAME tool.checkpoint
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/tool/checkpoint_test.sh" "$<TARGET_FILE:lightslab_tool>"
            "${PROJECT_SOURCE_DIR}/examples/data" "${CMAKE_CURRENT_BINARY_DIR}/tool-checkpoint-work")
  set_tests_properties(tool.checkpoint PROPERTIES LABELS tool TIMEOUT 300 COST 300)
  # A full disk, Ctrl-C and the fuzzers' findings, end to end (tests/tool/faults_test.sh).
  add_test(NAME tool.faults
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/tool/faults_test.sh" "$<TARGET_FILE:lightslab_tool>"
            "${PROJECT_SOURCE_DIR}/examples/data" "${CMAKE_CURRENT_BINARY_DIR}/tool-faults-work"
            "${PROJECT_SOURCE_DIR}/fuzz/regressions")
  set_tests_properties(tool.faults PROPERTIES LABELS tool TIMEOUT 300 COST 200)
  # Near-field illumination: capture, bake --code ray4, render, reference --room (tests/tool/illumination_test.sh).
  add_test(NAME tool.illumination
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/tool/illumination_test.sh" "$<TARGET_FILE:lightslab_tool>"
            "${PROJECT_SOURCE_DIR}/examples/data" "${CMAKE_CURRENT_BINARY_DIR}/tool-illumination-work")
  set_tests_properties(tool.illumination PROPERTIES LABELS tool TIMEOUT 300 COST 100)
  # bake --target-psnr / --max-mib / --max-frame-ms: choosing from measured curves (tests/tool/choose_test.sh).
  add_test(NAME tool.choose
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/tool/choose_test.sh" "$<TARGET_FILE:lightslab_tool>"
            "${PROJECT_SOURCE_DIR}/examples/data" "${CMAKE_CURRENT_BINARY_DIR}/tool-choose-work")
  set_tests_properties(tool.choose PROPERTIES LABELS tool TIMEOUT 300 COST 20)
  # Relighting: bake --code surface, render --surface --highlight, reference --highlight (tests/tool/relight_test.sh).
  add_test(NAME tool.relight
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/tool/relight_test.sh" "$<TARGET_FILE:lightslab_tool>"
            "${PROJECT_SOURCE_DIR}/examples/data" "${CMAKE_CURRENT_BINARY_DIR}/tool-relight-work")
  set_tests_properties(tool.relight PROPERTIES LABELS tool TIMEOUT 300 COST 50)
  # render --backend gl against the CPU, and GL missing (tests/tool/gl_test.sh).
  if(TARGET lightslab::gl)
    add_test(NAME tool.gl
      COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/tool/gl_test.sh" "$<TARGET_FILE:lightslab_tool>"
              "${PROJECT_SOURCE_DIR}/examples/data" "${CMAKE_CURRENT_BINARY_DIR}/tool-gl-work")
    set_tests_properties(tool.gl PROPERTIES LABELS "tool;gl" TIMEOUT 300 COST 150)
  endif()
endif()
