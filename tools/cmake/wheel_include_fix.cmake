# Injected with -DCMAKE_PROJECT_INCLUDE=<this file> when building rosidl packages against
# the ROS 2 PyPI wheels (tools/build_interfaces.sh).
#
# About 20 share/<pkg>/cmake/export_<pkg>__rosidl_generator_pyExport.cmake files in the
# wheels carry the wheel builder's include directories (/opt/python/cp311-cp311/include/
# python3.11 and its numpy include dir) on their imported targets, and CMake's generate
# step rejects a non-existent INTERFACE_INCLUDE_DIRECTORIES entry. This file runs right
# after project() and defers a fix-up to the end of the top directory, i.e. after every
# find_package() has created those targets: each missing entry is re-pointed at this
# interpreter's include dir (or numpy's). No file in the venv is edited, so it survives
# pip reinstalls.

function(_velg_fix_wheel_include_dirs)
  if(NOT Python3_EXECUTABLE)
    message(FATAL_ERROR "wheel_include_fix: pass -DPython3_EXECUTABLE=<venv>/bin/python")
  endif()
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
      "import sysconfig, numpy; print(sysconfig.get_paths()['include']); print(numpy.get_include())"
    OUTPUT_VARIABLE _out OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0)
    message(FATAL_ERROR "wheel_include_fix: ${Python3_EXECUTABLE} cannot report its include dirs")
  endif()
  string(REPLACE "\n" ";" _out "${_out}")
  list(GET _out 0 _py_include)
  list(GET _out 1 _numpy_include)

  get_directory_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" IMPORTED_TARGETS)
  set(_fixed 0)
  foreach(_t IN LISTS _targets)
    get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_new "")
    set(_changed FALSE)
    foreach(_d IN LISTS _dirs)
      if(NOT _d MATCHES "^\\$<" AND NOT EXISTS "${_d}" AND _d MATCHES "numpy")
        list(APPEND _new "${_numpy_include}")
        set(_changed TRUE)
      elseif(NOT _d MATCHES "^\\$<" AND NOT EXISTS "${_d}" AND _d MATCHES "/include/python3")
        list(APPEND _new "${_py_include}")
        set(_changed TRUE)
      else()
        list(APPEND _new "${_d}")
      endif()
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _new)
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new}")
      math(EXPR _fixed "${_fixed} + 1")
    endif()
  endforeach()
  message(STATUS "wheel_include_fix: re-pointed the include dirs of ${_fixed} imported targets")
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _velg_fix_wheel_include_dirs)
