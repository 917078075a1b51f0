<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vel_gripper_live</name>
  <version>0.1.0</version>
  <description>The VEL gripper live in a browser and in the Foxglove app.</description>
  <maintainer email="dev@vel-gripper.invalid">vel_gripper developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>vel_gripper_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>vel_gripper_interfaces</exec_depend>
  <!-- websockets >= 13 (its asyncio API): Ubuntu 24.04's python3-websockets is 10.4, so
       pip install websockets==17.4 there (pinned in requirements.txt) -->
  <exec_depend>python3-websockets</exec_depend>
  <!-- foxglove-sdk has no rosdep key: pip install foxglove-sdk (pinned in requirements.txt) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
