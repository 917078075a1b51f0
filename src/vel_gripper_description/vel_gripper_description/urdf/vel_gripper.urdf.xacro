<?xml version="1.0"?>
<!--
  The two-finger VEL gripper, as the sim (vel_gripper_sim) builds it in its plane.

  Every dimension is an argument without a default: vel_gripper_description.generate renders
  this file from the model's FingerGeometry (python -m vel_gripper_description), so the
  numbers live in one place. Lengths in m, angles in rad.

  Frames (all links carry the prefix; joint names do not, so a gripper's joint_states
  drive its robot_state_publisher unchanged):
    palm              the sim plane: x across the gripper toward the right finger, y up
                      (the fingers point to -y), z out of the plane; origin midway between
                      the finger mounts, level with their top ends (y = 0)
    <f>_mount         the rigid base of finger f (left, right), from the palm to fold 1:
                      x along the straight finger, the inner (contact) face on y = 0
    <f>_segment_<i>   the segment distal to fold i, its origin on the fold's pivot (the
                      inner, strain-limiting edge), x along the segment
    <f>_tip           the fingertip's inner corner
  Joint <f>_fold_<i> turns segment i about z by +angle (left) or -angle (right): positive
  closes either finger toward the other, the model's sign.
-->
<robot name="vel_gripper" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- The other arguments have no default (xacro requires one for a declared arg, so
       they are used undeclared): a missing one is an "Undefined substitution argument". -->
  <xacro:arg name="prefix" default=""/>

  <xacro:property name="prefix" value="$(arg prefix)"/>
  <xacro:property name="n_folds" value="${int($(arg n_folds))}"/>
  <xacro:property name="base_length" value="$(arg base_length)"/>
  <xacro:property name="fold_pitch" value="$(arg fold_pitch)"/>
  <xacro:property name="tip_length" value="$(arg tip_length)"/>
  <xacro:property name="height" value="$(arg height)"/>
  <xacro:property name="width" value="$(arg width)"/>
  <xacro:property name="opening" value="$(arg opening)"/>
  <xacro:property name="palm_thickness" value="$(arg palm_thickness)"/>

  <material name="finger"><color rgba="0.2 0.5 0.9 0.8"/></material>
  <material name="palm"><color rgba="0.3 0.3 0.3 1.0"/></material>

  <!-- A box of `length` along x, `height` to the outer side (-sign y), `width` deep. -->
  <xacro:macro name="segment_box" params="length sign">
    <visual>
      <origin xyz="${length / 2} ${-sign * height / 2} 0" rpy="0 0 0"/>
      <geometry><box size="${length} ${height} ${width}"/></geometry>
      <material name="finger"/>
    </visual>
    <collision>
      <origin xyz="${length / 2} ${-sign * height / 2} 0" rpy="0 0 0"/>
      <geometry><box size="${length} ${height} ${width}"/></geometry>
    </collision>
  </xacro:macro>

  <!-- Fold `fold` of finger `finger` and everything distal to it (recursive). -->
  <xacro:macro name="fold_chain" params="finger sign fold parent pivot_x">
    <xacro:property name="length" value="${fold_pitch if fold &lt; n_folds else tip_length}"/>
    <joint name="${finger}_fold_${fold}" type="revolute">
      <parent link="${prefix}${parent}"/>
      <child link="${prefix}${finger}_segment_${fold}"/>
      <origin xyz="${pivot_x} 0 0" rpy="0 0 0"/>
      <axis xyz="0 0 ${sign}"/>
      <limit lower="$(arg fold_lower)" upper="$(arg fold_upper)"
             effort="$(arg fold_effort)" velocity="$(arg fold_velocity)"/>
    </joint>
    <link name="${prefix}${finger}_segment_${fold}">
      <xacro:segment_box length="${length}" sign="${sign}"/>
    </link>
    <xacro:if value="${fold &lt; n_folds}">
      <xacro:fold_chain finger="${finger}" sign="${sign}" fold="${fold + 1}"
                        parent="${finger}_segment_${fold}" pivot_x="${fold_pitch}"/>
    </xacro:if>
    <xacro:unless value="${fold &lt; n_folds}">
      <joint name="${finger}_tip_joint" type="fixed">
        <parent link="${prefix}${finger}_segment_${fold}"/>
        <child link="${prefix}${finger}_tip"/>
        <origin xyz="${tip_length} 0 0" rpy="0 0 0"/>
      </joint>
      <link name="${prefix}${finger}_tip"/>
    </xacro:unless>
  </xacro:macro>

  <!-- sign +1: the left finger (closes counter-clockwise about z), -1: the right. -->
  <xacro:macro name="finger" params="finger sign">
    <joint name="${finger}_mount_joint" type="fixed">
      <parent link="${prefix}palm"/>
      <child link="${prefix}${finger}_mount"/>
      <origin xyz="${-sign * opening / 2} 0 0" rpy="0 0 ${-pi / 2}"/>
    </joint>
    <link name="${prefix}${finger}_mount">
      <xacro:segment_box length="${base_length}" sign="${sign}"/>
    </link>
    <xacro:fold_chain finger="${finger}" sign="${sign}" fold="1"
                      parent="${finger}_mount" pivot_x="${base_length}"/>
  </xacro:macro>

  <!-- The palm between the mounts: the sim's palm segment (its thickness straddles y = 0). -->
  <link name="${prefix}palm">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="${opening} ${palm_thickness} ${width}"/></geometry>
      <material name="palm"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="${opening} ${palm_thickness} ${width}"/></geometry>
    </collision>
  </link>
  <xacro:finger finger="left" sign="1"/>
  <xacro:finger finger="right" sign="-1"/>
</robot>
