# SPDX-License-Identifier: MIT
# Work arounds for Debian's OpenImageIO CMake package (2.4.x). Used by lightslab's own build and
# by lightslabConfig.cmake.
#
# 1. Its imported targets list /usr/include/opencv4 among their interface include directories even
#    when OpenCV is not installed; CMake's generate step then fails ("includes non-existent path").
# 2. Its targets file also imports the command-line tools (iconvert, oiiotool, ...) and stops with
#    a FATAL_ERROR when they are missing, i.e. when openimageio-tools is not installed; even
#    find_package(OpenImageIO QUIET) then aborts the configuration.
#
# lightslab_openimageio_preflight(<ok-var> <reason-var>) looks for OpenImageIO's CMake package
# and checks, without loading it, that every file its targets file checks for exists. <ok-var> is
# FALSE (and <reason-var> says why) only when loading it would abort; call find_package only
# when it is TRUE.
#
# lightslab_fix_openimageio_targets() removes every plain absolute path that does not exist from
# INTERFACE_INCLUDE_DIRECTORIES and INTERFACE_SYSTEM_INCLUDE_DIRECTORIES of the OpenImageIO
# imported targets. Call it after find_package(OpenImageIO). It is idempotent, and a no-op on a
# correctly packaged OpenImageIO. Used by lightslab's own build and by lightslabConfig.cmake.
include_guard(GLOBAL)

function(lightslab_openimageio_preflight ok_var reason_var)
  set(${ok_var} TRUE PARENT_SCOPE)
  set(${reason_var} "" PARENT_SCOPE)
  set(_hints "")
  foreach(_p IN LISTS OpenImageIO_ROOT CMAKE_PREFIX_PATH CMAKE_SYSTEM_PREFIX_PATH)
    list(APPEND _hints "${_p}")
  endforeach()
  if(DEFINED OpenImageIO_DIR AND OpenImageIO_DIR AND EXISTS "${OpenImageIO_DIR}/OpenImageIOTargets.cmake")
    set(_dir "${OpenImageIO_DIR}")
  else()
    find_path(_lightslab_oiio_cfg_dir OpenImageIOTargets.cmake NO_CACHE NO_DEFAULT_PATH
      HINTS ${_hints}
      PATH_SUFFIXES "lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenImageIO" lib/cmake/OpenImageIO
                    lib64/cmake/OpenImageIO share/cmake/OpenImageIO)
    if(NOT _lightslab_oiio_cfg_dir)
      return()   # not found, or in an unusual place: let find_package decide
    endif()
    string(REGEX REPLACE "/+$" "" _dir "${_lightslab_oiio_cfg_dir}")
  endif()
  # _IMPORT_PREFIX is the config folder with as many components removed as the targets file says.
  file(STRINGS "${_dir}/OpenImageIOTargets.cmake" _ups
       REGEX "^get_filename_component\\(_IMPORT_PREFIX \"\\\${_IMPORT_PREFIX}\" PATH\\)")
  get_filename_component(_prefix "${_dir}" REALPATH)
  foreach(_u IN LISTS _ups)
    get_filename_component(_prefix "${_prefix}" DIRECTORY)
  endforeach()
  if(_prefix STREQUAL "/")
    set(_prefix "")
  endif()
  file(GLOB _per_config "${_dir}/OpenImageIOTargets-*.cmake")
  foreach(_f IN LISTS _per_config)
    file(STRINGS "${_f}" _checks REGEX "_cmake_import_check_files_for_")
    foreach(_line IN LISTS _checks)
      string(REGEX MATCHALL "\"[^\"]+\"" _files "${_line}")
      foreach(_file IN LISTS _files)
        string(REPLACE "\"" "" _file "${_file}")
        string(REPLACE "\${_IMPORT_PREFIX}" "${_prefix}" _file "${_file}")
        if(NOT EXISTS "${_file}")
          set(${ok_var} FALSE PARENT_SCOPE)
          set(${reason_var} "OpenImageIO's CMake package in ${_dir} needs ${_file}, which is missing; on Debian install openimageio-tools" PARENT_SCOPE)
          return()
        endif()
      endforeach()
    endforeach()
  endforeach()
endfunction()

function(lightslab_fix_openimageio_targets)
  foreach(_tgt IN ITEMS OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util)
    if(NOT TARGET ${_tgt})
      continue()
    endif()
    get_target_property(_aliased ${_tgt} ALIASED_TARGET)
    if(_aliased)
      continue()
    endif()
    foreach(_prop IN ITEMS INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
      get_target_property(_dirs ${_tgt} ${_prop})
      if(NOT _dirs)
        continue()
      endif()
      set(_kept "")
      set(_changed FALSE)
      foreach(_dir IN LISTS _dirs)
        if(IS_ABSOLUTE "${_dir}" AND NOT _dir MATCHES "\\$<" AND NOT IS_DIRECTORY "${_dir}")
          message(VERBOSE "lightslab: dropping non-existent '${_dir}' from ${_tgt} ${_prop}")
          set(_changed TRUE)
        else()
          list(APPEND _kept "${_dir}")
        endif()
      endforeach()
      if(_changed)
        set_property(TARGET ${_tgt} PROPERTY ${_prop} "${_kept}")
      endif()
    endforeach()
  endforeach()
endfunction()
