<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vel_gripper_common</name>
  <version>0.1.0</version>
  <description>The vocabulary the vel_gripper nodes, bring-up and tests share: names, QoS profiles, the gripper mode, parameter specs.</description>
  <maintainer email="dev@vel-gripper.invalid">vel_gripper developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
