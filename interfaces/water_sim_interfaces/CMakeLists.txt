cmake_minimum_required(VERSION 3.16)
project(water_sim_interfaces)

# Works in a real ROS 2 install (colcon / ament) and with the ROS 2 PyPI wheels
# (`ros-jazzy-*`, built by pip through scikit-build-core or by plain cmake into a venv;
# AMENT_PREFIX_PATH and CMAKE_PREFIX_PATH must point at the venv prefix while configuring).

# pip route (scikit-build-core, no build isolation): the ROS wheels live in the prefix of the
# interpreter that runs the build (the venv). Point ament and find_package at it unless the caller did.
if(DEFINED SKBUILD AND NOT DEFINED ENV{AMENT_PREFIX_PATH})
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c "import sys; print(sys.prefix)"
    OUTPUT_VARIABLE _wsi_prefix OUTPUT_STRIP_TRAILING_WHITESPACE)
  message(STATUS "water_sim_interfaces: AMENT_PREFIX_PATH unset, using ${_wsi_prefix}")
  set(ENV{AMENT_PREFIX_PATH} "${_wsi_prefix}")
  list(APPEND CMAKE_PREFIX_PATH "${_wsi_prefix}")
endif()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "srv/SampleSurface.srv"
  "srv/Disturb.srv"
  "srv/SpawnBody.srv"
  "srv/RemoveBody.srv"
  "msg/ParticleSurface.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs std_msgs
)

# The PyPI wheels' exported CMake targets carry include directories of the machine they were
# built on (e.g. /opt/python/cp311-cp311/include/python3.11); CMake refuses targets whose
# INTERFACE_INCLUDE_DIRECTORIES name a missing path. Drop such entries from the imported
# targets. In a real ROS install every path exists and this changes nothing.
if(CMAKE_VERSION VERSION_GREATER_EQUAL 3.21)
  get_directory_property(_wsi_imported IMPORTED_TARGETS)
  foreach(_wsi_target IN LISTS _wsi_imported)
    get_target_property(_wsi_dirs ${_wsi_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _wsi_dirs)
      continue()
    endif()
    set(_wsi_keep "")
    set(_wsi_changed FALSE)
    foreach(_wsi_dir IN LISTS _wsi_dirs)
      if(_wsi_dir MATCHES "\\$<" OR EXISTS "${_wsi_dir}")
        list(APPEND _wsi_keep "${_wsi_dir}")
      else()
        set(_wsi_changed TRUE)
      endif()
    endforeach()
    if(_wsi_changed)
      message(STATUS "water_sim_interfaces: dropping missing include dirs from ${_wsi_target}")
      set_property(TARGET ${_wsi_target} PROPERTY INTERFACE_INCLUDE_DIRECTORIES "${_wsi_keep}")
    endif()
  endforeach()
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
