# SPDX-License-Identifier: Apache-2.0
# The ROS 2 PyPI wheels' exported cmake targets name include directories of the machine
# that built them (/opt/python/...). Drop the ones that do not exist here; our own
# targets get the Python and NumPy includes from rosidl_generator_py anyway.
# Loaded with -DCMAKE_PROJECT_INCLUDE=<this file>; harmless on a normal ROS install.
function(_fix_ros_wheel_imported_includes)
  get_directory_property(_targets IMPORTED_TARGETS)
  foreach(_t IN LISTS _targets)
    get_target_property(_inc ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _inc)
      continue()
    endif()
    set(_new "")
    set(_changed FALSE)
    foreach(_d IN LISTS _inc)
      if(_d MATCHES "^/opt/python/" AND NOT EXISTS "${_d}")
        set(_changed TRUE)
      else()
        list(APPEND _new "${_d}")
      endif()
    endforeach()
    if(_changed)
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new}")
    endif()
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _fix_ros_wheel_imported_includes)
