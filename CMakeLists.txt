# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.25)
project(lightslab VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only C++20 light-field library")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
include("${PROJECT_SOURCE_DIR}/cmake/LightslabOpenImageIOFix.cmake")

# ---------------------------------------------------------------------------------------------
# Options
option(LIGHTSLAB_BUILD_TESTS    "Build the lightslab tests"      ${PROJECT_IS_TOP_LEVEL})
option(LIGHTSLAB_BUILD_EXAMPLES "Build the lightslab examples"   ${PROJECT_IS_TOP_LEVEL})
option(LIGHTSLAB_BUILD_BENCH    "Build the lightslab benchmarks" OFF)
option(LIGHTSLAB_BUILD_FUZZERS  "Build the libFuzzer targets in fuzz/ (needs Clang; scripts/fuzz runs them)" OFF)
option(LIGHTSLAB_BUILD_TOOLS    "Build the lightslab command-line tool (needs embree, oiio, mesh, CLI11)" ${PROJECT_IS_TOP_LEVEL})
option(LIGHTSLAB_BENCH_NATIVE   "Compile the benchmarks with -march=native" ON)
option(LIGHTSLAB_CHECK_HEADERS  "With the tests, compile every public header alone (target lightslab_header_check)" ON)
option(LIGHTSLAB_INSTALL        "Generate lightslab's install and export rules" ON)
option(LIGHTSLAB_WITH_OIIO   "Provide lightslab::oiio if OpenImageIO and zstd are found" ON)
option(LIGHTSLAB_WITH_EMBREE "Provide lightslab::embree if Embree is found"    ON)
option(LIGHTSLAB_WITH_GL     "Provide lightslab::gl if OpenGL and EGL are found" ON)
option(LIGHTSLAB_WITH_MESH   "Provide lightslab::mesh if tinyobjloader and tinygltf are found (Draco: if libdraco is found)" ON)
option(LIGHTSLAB_WERROR "Treat warnings as errors in lightslab's own tests, examples and benches" OFF)
set(LIGHTSLAB_SANITIZE "" CACHE STRING
    "Sanitizers for lightslab's own tests, examples and benches: empty, address,undefined or thread")
set_property(CACHE LIGHTSLAB_SANITIZE PROPERTY STRINGS "" "address,undefined" "address" "undefined" "thread")

# Embree major version: the only line to change for Embree 4 (the headers then need <embree4/...>).
set(LIGHTSLAB_EMBREE_MAJOR 3)

# The version macros in the headers must agree with project(VERSION).
set(_lightslab_config_header "${PROJECT_SOURCE_DIR}/include/lightslab/core/config.hpp")
if(EXISTS "${_lightslab_config_header}")
  file(STRINGS "${_lightslab_config_header}" _lightslab_version_lines
       REGEX "^#[ \t]*define[ \t]+LIGHTSLAB_VERSION_(MAJOR|MINOR|PATCH)[ \t]")
  set(_lightslab_header_version "")
  foreach(_part IN ITEMS MAJOR MINOR PATCH)
    foreach(_line IN LISTS _lightslab_version_lines)
      if(_line MATCHES "LIGHTSLAB_VERSION_${_part}[ \t]+([0-9]+)")
        list(APPEND _lightslab_header_version ${CMAKE_MATCH_1})
      endif()
    endforeach()
  endforeach()
  list(JOIN _lightslab_header_version "." _lightslab_header_version)
  if(NOT _lightslab_header_version VERSION_EQUAL PROJECT_VERSION)
    message(AUTHOR_WARNING "lightslab: include/lightslab/core/config.hpp says version "
            "'${_lightslab_header_version}', CMakeLists.txt says ${PROJECT_VERSION}")
  endif()
endif()

# ---------------------------------------------------------------------------------------------
# Core: header-only, depends on GLM and the platform's threads only.
find_package(glm REQUIRED)
find_package(Threads REQUIRED)

add_library(lightslab INTERFACE)
add_library(lightslab::lightslab ALIAS lightslab)
target_compile_features(lightslab INTERFACE cxx_std_20)
target_include_directories(lightslab INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(lightslab INTERFACE glm::glm Threads::Threads)

set(LIGHTSLAB_COMPONENTS "")   # components actually provided; consumed by tests and the package config
set(_lightslab_exported lightslab)

# lightslab::oiio ------------------------------------------------------------------------------
if(LIGHTSLAB_WITH_OIIO)
  lightslab_openimageio_preflight(_lightslab_oiio_loadable _lightslab_oiio_reason)
  if(_lightslab_oiio_loadable)
    find_package(OpenImageIO QUIET)
    # zstd (Debian libzstd-dev): the entropy coding of VQ files' index arrays (io/index_coding.hpp)
    find_package(zstd CONFIG QUIET)
  endif()
  if(NOT _lightslab_oiio_loadable)
    message(STATUS "lightslab: skipping lightslab::oiio (${_lightslab_oiio_reason})")
  elseif(NOT (zstd_FOUND AND TARGET zstd::libzstd_shared))
    message(STATUS "lightslab: skipping lightslab::oiio (zstd's CMake package not found: Debian libzstd-dev)")
  elseif(OpenImageIO_FOUND AND TARGET OpenImageIO::OpenImageIO)
    lightslab_fix_openimageio_targets()
    add_library(lightslab_oiio INTERFACE)
    add_library(lightslab::oiio ALIAS lightslab_oiio)
    set_target_properties(lightslab_oiio PROPERTIES EXPORT_NAME oiio)
    target_link_libraries(lightslab_oiio INTERFACE lightslab OpenImageIO::OpenImageIO zstd::libzstd_shared)
    list(APPEND LIGHTSLAB_COMPONENTS oiio)
    list(APPEND _lightslab_exported lightslab_oiio)
    message(STATUS "lightslab: lightslab::oiio with OpenImageIO ${OpenImageIO_VERSION} and zstd ${zstd_VERSION}")
  else()
    message(STATUS "lightslab: skipping lightslab::oiio (OpenImageIO not found)")
  endif()
else()
  message(STATUS "lightslab: skipping lightslab::oiio (LIGHTSLAB_WITH_OIIO is OFF)")
endif()

# lightslab::embree ----------------------------------------------------------------------------
set(LIGHTSLAB_EMBREE_USES_TBB FALSE)
if(LIGHTSLAB_WITH_EMBREE)
  find_package(embree ${LIGHTSLAB_EMBREE_MAJOR} QUIET)
  if(embree_FOUND AND TARGET embree)
    add_library(lightslab_embree INTERFACE)
    add_library(lightslab::embree ALIAS lightslab_embree)
    set_target_properties(lightslab_embree PROPERTIES EXPORT_NAME embree)
    target_link_libraries(lightslab_embree INTERFACE lightslab embree)
    find_package(TBB QUIET)
    if(TBB_FOUND AND TARGET TBB::tbb)
      target_link_libraries(lightslab_embree INTERFACE TBB::tbb)
      set(LIGHTSLAB_EMBREE_USES_TBB TRUE)
    endif()
    list(APPEND LIGHTSLAB_COMPONENTS embree)
    list(APPEND _lightslab_exported lightslab_embree)
    message(STATUS "lightslab: lightslab::embree with Embree ${embree_VERSION} (TBB: ${LIGHTSLAB_EMBREE_USES_TBB})")
  else()
    message(STATUS "lightslab: skipping lightslab::embree (Embree ${LIGHTSLAB_EMBREE_MAJOR} not found)")
  endif()
else()
  message(STATUS "lightslab: skipping lightslab::embree (LIGHTSLAB_WITH_EMBREE is OFF)")
endif()

# lightslab::gl --------------------------------------------------------------------------------
set(LIGHTSLAB_GL_USES_EPOXY FALSE)
if(LIGHTSLAB_WITH_GL)
  set(OpenGL_GL_PREFERENCE GLVND)
  find_package(OpenGL QUIET COMPONENTS OpenGL EGL)
  if(OpenGL_FOUND AND TARGET OpenGL::OpenGL AND TARGET OpenGL::EGL)
    add_library(lightslab_gl INTERFACE)
    add_library(lightslab::gl ALIAS lightslab_gl)
    set_target_properties(lightslab_gl PROPERTIES EXPORT_NAME gl)
    target_link_libraries(lightslab_gl INTERFACE lightslab OpenGL::OpenGL OpenGL::EGL)
    find_package(PkgConfig QUIET)
    if(PkgConfig_FOUND)
      pkg_check_modules(lightslab_epoxy QUIET IMPORTED_TARGET epoxy)
      if(TARGET PkgConfig::lightslab_epoxy)
        target_link_libraries(lightslab_gl INTERFACE PkgConfig::lightslab_epoxy)
        set(LIGHTSLAB_GL_USES_EPOXY TRUE)
      endif()
    endif()
    list(APPEND LIGHTSLAB_COMPONENTS gl)
    list(APPEND _lightslab_exported lightslab_gl)
    message(STATUS "lightslab: lightslab::gl with OpenGL (GLVND) + EGL (libepoxy: ${LIGHTSLAB_GL_USES_EPOXY})")
  else()
    message(STATUS "lightslab: skipping lightslab::gl (OpenGL/EGL not found)")
  endif()
else()
  message(STATUS "lightslab: skipping lightslab::gl (LIGHTSLAB_WITH_GL is OFF)")
endif()

# lightslab::mesh ------------------------------------------------------------------------------
# Debian ships tinyobjloader and tinygltf as shared libraries (no *_IMPLEMENTATION macro needed).
# libdraco is optional: with it, LIGHTSLAB_HAVE_DRACO=1 and Draco-compressed glTF files load
# (-DCMAKE_DISABLE_FIND_PACKAGE_draco=ON builds without it).
set(LIGHTSLAB_MESH_USES_DRACO FALSE)
if(LIGHTSLAB_WITH_MESH)
  find_package(tinyobjloader QUIET)
  find_package(TinyGLTF QUIET)
  if(tinyobjloader_FOUND AND TARGET tinyobjloader::tinyobjloader AND TinyGLTF_FOUND AND TARGET TinyGLTF::TinyGLTF)
    add_library(lightslab_mesh INTERFACE)
    add_library(lightslab::mesh ALIAS lightslab_mesh)
    set_target_properties(lightslab_mesh PROPERTIES EXPORT_NAME mesh)
    target_link_libraries(lightslab_mesh INTERFACE lightslab tinyobjloader::tinyobjloader TinyGLTF::TinyGLTF)
    find_package(draco QUIET)
    if(draco_FOUND AND TARGET draco::draco)
      target_link_libraries(lightslab_mesh INTERFACE draco::draco)
      target_compile_definitions(lightslab_mesh INTERFACE LIGHTSLAB_HAVE_DRACO=1)
      set(LIGHTSLAB_MESH_USES_DRACO TRUE)
    endif()
    list(APPEND LIGHTSLAB_COMPONENTS mesh)
    list(APPEND _lightslab_exported lightslab_mesh)
    message(STATUS "lightslab: lightslab::mesh with tinyobjloader ${tinyobjloader_VERSION} + tinygltf ${TinyGLTF_VERSION} (Draco: ${LIGHTSLAB_MESH_USES_DRACO})")
  else()
    message(STATUS "lightslab: skipping lightslab::mesh (tinyobjloader or tinygltf not found)")
  endif()
else()
  message(STATUS "lightslab: skipping lightslab::mesh (LIGHTSLAB_WITH_MESH is OFF)")
endif()

# ---------------------------------------------------------------------------------------------
# Private warnings/sanitizer target, linked only by lightslab's own tests, examples and benches.
# Never exported or installed.
if(LIGHTSLAB_BUILD_TESTS OR LIGHTSLAB_BUILD_EXAMPLES OR LIGHTSLAB_BUILD_BENCH OR LIGHTSLAB_BUILD_FUZZERS)
  add_library(lightslab_warnings INTERFACE)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(lightslab_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
    if(LIGHTSLAB_WERROR)
      target_compile_options(lightslab_warnings INTERFACE -Werror)
    endif()
  elseif(MSVC)
    target_compile_options(lightslab_warnings INTERFACE /W4 /permissive- $<$<BOOL:${LIGHTSLAB_WERROR}>:/WX>)
  endif()

  if(LIGHTSLAB_SANITIZE)
    if(NOT LIGHTSLAB_SANITIZE MATCHES "^(address|undefined|thread|leak)(,(address|undefined|thread|leak))*$")
      message(FATAL_ERROR "lightslab: LIGHTSLAB_SANITIZE='${LIGHTSLAB_SANITIZE}' is not a comma-separated list of address, undefined, thread, leak")
    endif()
    if(LIGHTSLAB_SANITIZE MATCHES "thread" AND LIGHTSLAB_SANITIZE MATCHES "address")
      message(FATAL_ERROR "lightslab: the thread and address sanitizers cannot be combined")
    endif()
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
      message(FATAL_ERROR "lightslab: LIGHTSLAB_SANITIZE needs GCC or Clang")
    endif()
    set(_lightslab_sanitize "${LIGHTSLAB_SANITIZE}")
    if(LIGHTSLAB_SANITIZE MATCHES "undefined")
      # Not part of -fsanitize=undefined: float-to-integer conversions out of range (e.g. a NaN
      # or huge coordinate turned into an index), which the library must never do.
      string(APPEND _lightslab_sanitize ",float-cast-overflow")
    endif()
    target_compile_options(lightslab_warnings INTERFACE
      -fsanitize=${_lightslab_sanitize} -fno-omit-frame-pointer -fno-sanitize-recover=all)
    target_link_options(lightslab_warnings INTERFACE -fsanitize=${_lightslab_sanitize})
    message(STATUS "lightslab: tests, examples and benches use -fsanitize=${_lightslab_sanitize}")
  endif()
endif()

# ---------------------------------------------------------------------------------------------
if(LIGHTSLAB_BUILD_TESTS OR LIGHTSLAB_BUILD_EXAMPLES)
  enable_testing()
  include("${PROJECT_SOURCE_DIR}/cmake/LightslabTesting.cmake")
endif()
if(LIGHTSLAB_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(LIGHTSLAB_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(LIGHTSLAB_BUILD_TESTS OR LIGHTSLAB_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
if(LIGHTSLAB_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(LIGHTSLAB_BUILD_BENCH)
  include("${PROJECT_SOURCE_DIR}/cmake/LightslabTesting.cmake")
  add_subdirectory(bench)
endif()

# ---------------------------------------------------------------------------------------------
# Install and export
set(LIGHTSLAB_CMAKE_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/lightslab"
    CACHE STRING "Install directory of lightslab's CMake package, relative to the prefix")
mark_as_advanced(LIGHTSLAB_CMAKE_INSTALL_DIR)

write_basic_package_version_file(
  "${PROJECT_BINARY_DIR}/lightslabConfigVersion.cmake"
  VERSION ${PROJECT_VERSION}
  COMPATIBILITY SameMajorVersion
  ARCH_INDEPENDENT)

install(TARGETS ${_lightslab_exported} EXPORT lightslabTargets)

# Build tree: find_package(lightslab) with lightslab_DIR=<this build dir> works without installing.
export(EXPORT lightslabTargets NAMESPACE lightslab::
       FILE "${PROJECT_BINARY_DIR}/lightslabTargets.cmake")
configure_package_config_file(
  "${PROJECT_SOURCE_DIR}/cmake/lightslabConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/lightslabConfig.cmake"
  INSTALL_DESTINATION "${PROJECT_BINARY_DIR}")
configure_file("${PROJECT_SOURCE_DIR}/cmake/LightslabOpenImageIOFix.cmake"
               "${PROJECT_BINARY_DIR}/LightslabOpenImageIOFix.cmake" COPYONLY)

if(LIGHTSLAB_INSTALL)
  install(DIRECTORY "${PROJECT_SOURCE_DIR}/include/lightslab"
          DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
  install(EXPORT lightslabTargets
          NAMESPACE lightslab::
          DESTINATION "${LIGHTSLAB_CMAKE_INSTALL_DIR}")
  configure_package_config_file(
    "${PROJECT_SOURCE_DIR}/cmake/lightslabConfig.cmake.in"
    "${PROJECT_BINARY_DIR}/cmake-install/lightslabConfig.cmake"
    INSTALL_DESTINATION "${LIGHTSLAB_CMAKE_INSTALL_DIR}")
  install(FILES
            "${PROJECT_BINARY_DIR}/cmake-install/lightslabConfig.cmake"
            "${PROJECT_BINARY_DIR}/lightslabConfigVersion.cmake"
            "${PROJECT_SOURCE_DIR}/cmake/LightslabOpenImageIOFix.cmake"
          DESTINATION "${LIGHTSLAB_CMAKE_INSTALL_DIR}")
  install(FILES "${PROJECT_SOURCE_DIR}/LICENSE"
          DESTINATION "${CMAKE_INSTALL_DATADIR}/doc/lightslab")
endif()
