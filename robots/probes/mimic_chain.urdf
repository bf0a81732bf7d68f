<?xml version="1.0"?>
<!-- A follower of a follower: j3 mimics j2, which mimics j1. URDF (and Pinocchio,
     finite-screw) resolve the chain: q3 = 1.0 * (2.0 * q1) + 0.1. yourdfpy sets q3 to
     0 + offset, urchin drops j3's motion and offset; docs/peers.md. -->
<robot name="mimic_chain">
  <link name="base"/>
  <link name="l1"/>
  <link name="l2"/>
  <link name="l3"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="j1" multiplier="2.0" offset="0.0"/>
  </joint>
  <joint name="j3" type="revolute">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="j2" multiplier="1.0" offset="0.1"/>
  </joint>
</robot>
