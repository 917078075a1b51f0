# venv-only subset of tf2_msgs: TFMessage, the one type this project publishes (/tf), and
# nothing else (the services and the LookupTransform action would cost compile time for
# nothing). See README.md.
cmake_minimum_required(VERSION 3.16)
project(tf2_msgs NONE)
enable_language(C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
