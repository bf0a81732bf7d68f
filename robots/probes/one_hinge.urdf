<?xml version="1.0"?>
<!-- One revolute joint about z, an arm 0.5 m long along x: the probes' smallest robot
     (a pose is a rotation about z, checked against Rodrigues' formula). Its <inertial>
     sits 0.2 m off the link origin (pybullet's inertial-frame pitfall). -->
<robot name="one_hinge">
  <link name="base"/>
  <link name="arm">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/><mass value="1"/>
      <inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <link name="tip"/>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="arm"/><child link="tip"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
</robot>
