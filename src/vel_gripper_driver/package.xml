<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vel_gripper_driver</name>
  <version>0.1.0</version>
  <description>ROS 2 driver for the two-mode VEL soft gripper: pressure regulator and tendon lock over a HAL.</description>
  <maintainer email="dev@vel-gripper.invalid">vel_gripper developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>vel_gripper_common</exec_depend>
  <!-- ament_cmake (rosidl): built into the venv by make install, so not in install_requires -->
  <exec_depend>vel_gripper_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <!-- launch/driver.launch.py -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
