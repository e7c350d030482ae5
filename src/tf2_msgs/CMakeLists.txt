# tf2_msgs' messages (/tf), built from their definitions with the rosidl generators of the PyPI wheels:
# ROS 2's tf2_msgs has no wheel on PyPI, and the sim publishes /tf only where the package imports.
cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TF2Error.msg"
  "msg/TFMessage.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

# The wheels' exported Python targets name the include folders of the machine they were built on
# (/opt/python/cp311-cp311/include/python3.11 and its numpy's): this machine's own, found by CMake.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
get_property(imported_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(target IN LISTS imported_targets)
  get_target_property(include_dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
  if(include_dirs)
    list(TRANSFORM include_dirs REPLACE "^/opt/python/[^/]+/include/python3[.0-9]*$" "${Python3_INCLUDE_DIRS}")
    list(TRANSFORM include_dirs REPLACE "^/opt/python/.*/numpy/_?core/include$" "${Python3_NumPy_INCLUDE_DIRS}")
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${include_dirs}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
