cmake_minimum_required(VERSION 3.8)
project(dcv_crane_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

# The PyPI wheels of std_msgs and builtin_interfaces export their Python typesupport
# targets with the include directory of the Python they were built with (a path of the
# wheel's build machine). Point them at this interpreter's headers (and numpy's, which
# rosidl_generator_py needs) before the generators link against them.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
foreach(_dcv_target
    std_msgs::std_msgs__rosidl_generator_py
    builtin_interfaces::builtin_interfaces__rosidl_generator_py)
  if(TARGET ${_dcv_target})
    set_target_properties(${_dcv_target} PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AccelBatch.msg"
  "msg/GeneralBatch.msg"
  "msg/GeneralState.msg"
  "msg/Measurement.msg"
  "msg/ObserverEstimate.msg"
  "msg/ObserverPhysical.msg"
  "msg/TruthSample.msg"
  "msg/TruthState.msg"
  "msg/TruthTension.msg"
  "msg/TruthSummary.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
