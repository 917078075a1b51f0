<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vel_gripper_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the VEL soft gripper: launcher, vel-gripper CLI, client library, closed-loop grasp, demo, combined config and launch file.</description>
  <maintainer email="dev@vel-gripper.invalid">vel_gripper developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>vel_gripper_common</exec_depend>
  <exec_depend>vel_gripper_model</exec_depend>
  <exec_depend>vel_gripper_driver</exec_depend>
  <exec_depend>vel_gripper_sim</exec_depend>
  <exec_depend>vel_gripper_controller</exec_depend>
  <exec_depend>vel_gripper_description</exec_depend>
  <exec_depend>vel_gripper_live</exec_depend>
  <exec_depend>vel_gripper_interfaces</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2cli</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- rosbags (the bag writer) has no rosdep key: pip install rosbags (pinned in requirements.txt) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
