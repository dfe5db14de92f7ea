# SPDX-License-Identifier: MIT
# ctest: headers outside io/, bake/ (embree/) and gl/ must not include OpenImageIO, Embree, TBB,
# OpenGL/EGL, tinyobjloader, tinygltf, zstd, Draco or a component header (they would compile here anyway:
# those headers live in /usr/include, so the header check alone cannot catch it).
#   cmake -DINCLUDE_DIR=<repo>/include -P check_core_headers.cmake
cmake_minimum_required(VERSION 3.25)
file(GLOB_RECURSE _headers RELATIVE "${INCLUDE_DIR}" "${INCLUDE_DIR}/lightslab/*.hpp" "${INCLUDE_DIR}/lightslab/*.h")
set(_bad "")
foreach(_h IN LISTS _headers)
  if(_h MATCHES "^lightslab/(io|oiio|bake|embree|gl)/")
    continue()
  endif()
  file(STRINGS "${INCLUDE_DIR}/${_h}" _incs REGEX "^[ \t]*#[ \t]*include")
  foreach(_inc IN LISTS _incs)
    if(_inc MATCHES "<(OpenImageIO|embree[0-9]|tbb|oneapi|GL|GLES[0-9]*|EGL|KHR|epoxy|glad|draco)/"
       OR _inc MATCHES "<(tiny_obj_loader|tiny_gltf|zstd)\\.h>"
       OR _inc MATCHES "[\"<]([./]*/)?(lightslab/)?(io|oiio|bake|embree|gl)/")
      string(STRIP "${_inc}" _inc)
      list(APPEND _bad "  include/${_h}: ${_inc}")
    endif()
  endforeach()
endforeach()
if(_bad)
  list(JOIN _bad "\n" _bad)
  message(FATAL_ERROR "core headers must depend on GLM and the standard library only:\n${_bad}")
endif()
list(LENGTH _headers _n)
message(STATUS "checked ${_n} headers")
