# SPDX-License-Identifier: MIT
# The `lightslab` command-line tool: needs lightslab::embree, lightslab::oiio, lightslab::mesh and
# CLI11 (Debian libcli11-dev). Skipped, with a message, when one is missing.
set(_missing "")
foreach(_c IN ITEMS embree oiio mesh)
  if(NOT TARGET lightslab::${_c})
    list(APPEND _missing lightslab::${_c})
  endif()
endforeach()
find_package(CLI11 CONFIG QUIET)
if(NOT TARGET CLI11::CLI11)
  list(APPEND _missing CLI11)
endif()
if(_missing)
  message(STATUS "lightslab: skipping the lightslab tool (missing: ${_missing})")
  return()
endif()

add_executable(lightslab_tool lightslab.cpp)
set_target_properties(lightslab_tool PROPERTIES OUTPUT_NAME lightslab)
target_link_libraries(lightslab_tool PRIVATE lightslab::lightslab lightslab::embree lightslab::oiio lightslab::mesh
                                             CLI11::CLI11)
if(COMMAND lightslab_own_target AND (LIGHTSLAB_BUILD_TESTS OR LIGHTSLAB_BUILD_EXAMPLES))
  lightslab_own_target(lightslab_tool)
endif()
if(LIGHTSLAB_INSTALL)
  install(TARGETS lightslab_tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
set(LIGHTSLAB_TOOL_TARGET lightslab_tool PARENT_SCOPE)
