cmake_minimum_required(VERSION 3.16)
project(vel_gripper_interfaces NONE)
# C and C++ only after project(): the rosidl generators need both.
enable_language(C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GripperStatus.msg"
  "srv/SetPressure.srv"
  "srv/SetEffectiveLength.srv"
  "action/Grasp.action"
  DEPENDENCIES action_msgs std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
