<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vel_gripper_fe</name>
  <version>0.1.0</version>
  <description>Finite-element twin of the fold finger: hex20 mesh from the model's geometry, the model's Mooney-Rivlin, cavity pressure, the tendon lock, fold-wall contact detection, sweeps (no ROS).</description>
  <maintainer email="dev@vel-gripper.invalid">vel_gripper developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>vel_gripper_model</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- felupe, tensortrax, gmsh, distributed (dask) and tqdm have no rosdep keys: pip only
       (requirements.txt pins them). pypardiso is optional (setup.py extra "pardiso"). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
