<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vel_gripper_controller</name>
  <version>0.1.0</version>
  <description>Gripper controller for vel_gripper: the GripperCommand, ParallelGripperCommand and Grasp action servers (a thin rclpy node over pure cores) and the model-based joint-state estimate.</description>
  <maintainer email="dev@vel-gripper.invalid">vel_gripper developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>vel_gripper_common</exec_depend>
  <exec_depend>vel_gripper_model</exec_depend>
  <exec_depend>vel_gripper_interfaces</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
