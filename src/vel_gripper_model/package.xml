<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vel_gripper_model</name>
  <version>0.1.0</version>
  <description>Energy-based bending model of a fold-based NinjaFlex pneumatic finger (no ROS).</description>
  <maintainer email="dev@vel-gripper.invalid">vel_gripper developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- python3-matplotlib is optional: only demo.py's chart uses it (extras "demo" in setup.py) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
