<?xml version="1.0"?>
<!-- A revolute joint without <axis>: URDF's default axis is x (1 0 0). kinpy turns it
     about z; docs/peers.md. -->
<robot name="no_axis">
  <link name="base"/>
  <link name="arm"/>
  <link name="tip"/>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="arm"/><child link="tip"/>
    <origin xyz="0 0.5 0" rpy="0 0 0"/>
  </joint>
</robot>
