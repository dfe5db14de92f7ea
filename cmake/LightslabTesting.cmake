# SPDX-License-Identifier: MIT
# Helpers for lightslab's own tests, examples and benches. Not installed.
include_guard(GLOBAL)

# The components a header under include/lightslab/<dir>/ needs, by <dir>.
set(LIGHTSLAB_HEADER_DIR_COMPONENT_io     oiio)
set(LIGHTSLAB_HEADER_DIR_COMPONENT_oiio   oiio)
set(LIGHTSLAB_HEADER_DIR_COMPONENT_bake   embree)
set(LIGHTSLAB_HEADER_DIR_COMPONENT_embree embree)
set(LIGHTSLAB_HEADER_DIR_COMPONENT_gl     gl)
# Per-header overrides, checked first: LIGHTSLAB_HEADER_COMPONENT_<C identifier of the path
# relative to include/> (string(MAKE_C_IDENTIFIER)).
set(LIGHTSLAB_HEADER_COMPONENT_lightslab_io_mesh_hpp mesh)

# lightslab_file_requirements(<file> <out-var>)
# Components named on lines "// REQUIRES: <component>..." of <file> (e.g. "// REQUIRES: oiio gl").
function(lightslab_file_requirements file out)
  file(STRINGS "${file}" _lines REGEX "^[ \t]*//[ \t]*REQUIRES:")
  set(_comps "")
  foreach(_line IN LISTS _lines)
    string(REGEX REPLACE "^[ \t]*//[ \t]*REQUIRES:[ \t]*" "" _line "${_line}")
    string(REGEX REPLACE "[ \t\r]+" ";" _line "${_line}")
    list(APPEND _comps ${_line})
  endforeach()
  list(REMOVE_DUPLICATES _comps)
  set(${out} "${_comps}" PARENT_SCOPE)
endfunction()

# lightslab_missing_components(<out-var> <component>...)
function(lightslab_missing_components out)
  set(_missing "")
  foreach(_c IN LISTS ARGN)
    if(NOT TARGET lightslab::${_c})
      list(APPEND _missing ${_c})
    endif()
  endforeach()
  set(${out} "${_missing}" PARENT_SCOPE)
endfunction()

# lightslab_own_target(<target>)
# Settings shared by every target lightslab builds for itself: warnings/sanitizers, strict C++20.
function(lightslab_own_target tgt)
  target_link_libraries(${tgt} PRIVATE lightslab_warnings)
  set_target_properties(${tgt} PROPERTIES CXX_EXTENSIONS OFF)
endfunction()
