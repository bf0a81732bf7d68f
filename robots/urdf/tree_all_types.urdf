<?xml version="1.0"?>
<!-- A branched tree with every URDF joint type, non-unit axes, arbitrary rpy
     and a mimic joint. Hand-written for tests: the numbers are arbitrary but
     fixed, and the tests check the parse against them.

     world
      └ base_float (floating) ─ torso
         ├ shoulder (revolute, axis 1 1 0) ─ upper_arm
         │  └ wrist (continuous, axis 0 0 2) ─ forearm
         │     └ slide (prismatic, axis 0 1 1) ─ carriage
         │        └ tool_mount (fixed) ─ tool
         ├ finger (revolute, mimics shoulder) ─ finger_link
         └ base_plane (planar, axis 0 0 1) ─ sled
    The decorations (visual, collision, inertial, material, transmission,
    gazebo) are there to be ignored. -->
<robot name="tree_all_types" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>

  <link name="world"/>
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="3.0"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><box size="0.2 0.2 0.4"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <geometry><box size="0.2 0.2 0.4"/></geometry>
    </collision>
  </link>
  <link name="upper_arm"/>
  <link name="forearm"/>
  <link name="carriage"/>
  <link name="tool"/>
  <link name="finger_link"/>
  <link name="sled"/>

  <joint name="base_float" type="floating">
    <parent link="world"/>
    <child link="torso"/>
    <origin xyz="0.1 -0.2 0.9" rpy="0 0 0.25"/>
  </joint>

  <joint name="shoulder" type="revolute">
    <parent link="torso"/>
    <child link="upper_arm"/>
    <origin xyz="0.05 0.2 0.3" rpy="0.3 -0.2 0.5"/>
    <axis xyz="1 1 0"/>
    <limit lower="-1.5" upper="2.0" velocity="3.0" effort="40.0"/>
    <dynamics damping="0.1"/>
  </joint>

  <joint name="wrist" type="continuous">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.4 0 -0.05" rpy="-1.2 0.7 2.9"/>
    <axis xyz="0 0 2"/>
    <limit velocity="5.0" effort="12.0"/>
  </joint>

  <joint name="slide" type="prismatic">
    <parent link="forearm"/>
    <child link="carriage"/>
    <origin xyz="0 0.1 0.25" rpy="0.1 0.2 0.3"/>
    <axis xyz="0 1 1"/>
    <limit lower="-0.1" upper="0.2" velocity="0.5" effort="100"/>
  </joint>

  <joint name="tool_mount" type="fixed">
    <parent link="carriage"/>
    <child link="tool"/>
    <origin xyz="0 0 0.12" rpy="1.5707963267948966 0 0.3"/>
  </joint>

  <joint name="finger" type="revolute">
    <parent link="torso"/>
    <child link="finger_link"/>
    <origin xyz="-0.05 -0.2 0.3" rpy="0 0.4 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.0" upper="1.0" velocity="3.0" effort="5.0"/>
    <mimic joint="shoulder" multiplier="-0.5" offset="0.1"/>
  </joint>

  <joint name="base_plane" type="planar">
    <parent link="torso"/>
    <child link="sled"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <transmission name="shoulder_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_motor"><mechanicalReduction>50</mechanicalReduction></actuator>
  </transmission>
  <gazebo reference="torso"><material>Gazebo/Grey</material></gazebo>
</robot>
