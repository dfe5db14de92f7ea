# SPDX-License-Identifier: MIT
# Benchmarks (LIGHTSLAB_BUILD_BENCH=ON): every bench/<topic>_bench.cpp becomes executable
# <build>/bench/<topic>_bench, linked with Google Benchmark, lightslab and every lightslab
# component that exists. A line "// REQUIRES: <component>..." skips the bench when one is missing.
# -O3 (LIGHTSLAB_BENCH_OPT); -march=native unless LIGHTSLAB_BENCH_NATIVE=OFF.
find_package(benchmark REQUIRED)
set(LIGHTSLAB_BENCH_OPT "-O3" CACHE STRING
    "Optimization flag of the benchmarks (scripts/test builds them at -O0: it only checks that they compile)")

set(_components "")
foreach(_c IN LISTS LIGHTSLAB_COMPONENTS)
  list(APPEND _components lightslab::${_c})
endforeach()

file(GLOB _benches CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp")
foreach(_src IN LISTS _benches)
  get_filename_component(_name "${_src}" NAME_WE)
  lightslab_file_requirements("${_src}" _reqs)
  lightslab_missing_components(_missing ${_reqs})
  if(_missing)
    message(STATUS "lightslab: skipping bench ${_name} (no lightslab::${_missing})")
    continue()
  endif()
  add_executable(${_name} "${_src}")
  target_link_libraries(${_name} PRIVATE benchmark::benchmark lightslab::lightslab ${_components})
  if(TARGET lightslab::gl)  # benches that can add GL rows (report_bench) say so with this
    target_compile_definitions(${_name} PRIVATE LIGHTSLAB_BENCH_HAVE_GL=1)
  endif()
  if(TARGET lightslab::oiio)  # benches that can also run without image files (gl_bench) say so with this
    target_compile_definitions(${_name} PRIVATE LIGHTSLAB_BENCH_HAVE_OIIO=1)
  endif()
  lightslab_own_target(${_name})
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${_name} PRIVATE ${LIGHTSLAB_BENCH_OPT} $<$<BOOL:${LIGHTSLAB_BENCH_NATIVE}>:-march=native>)
  endif()
endforeach()
