<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vel_gripper_description</name>
  <version>0.1.0</version>
  <description>URDF (xacro) of the VEL soft gripper rendered from the model's finger geometry, and an RViz config.</description>
  <maintainer email="dev@vel-gripper.invalid">vel_gripper developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>vel_gripper_common</exec_depend>
  <exec_depend>vel_gripper_model</exec_depend>
  <exec_depend>xacro</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- What consumes the description on a full ROS install (gripper.launch.py); neither
       exists as a PyPI wheel, so the venv never runs them. -->
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz2</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
