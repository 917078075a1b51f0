# venv-only subset of control_msgs: the three types this project serves, nothing else
# (the whole package takes minutes to compile on 2 cores). See README.md.
cmake_minimum_required(VERSION 3.16)
project(control_msgs NONE)
enable_language(C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GripperCommand.msg"
  "action/GripperCommand.action"
  "action/ParallelGripperCommand.action"
  DEPENDENCIES action_msgs sensor_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
