<?xml version="1.0"?>
<!-- A prismatic axis of norm 2. URDF means a direction (Pinocchio and finite-screw
     normalise it): at q = 0.1 the child is 0.1 m up. yourdfpy moves it q * axis = 0.2 m;
     docs/peers.md. -->
<robot name="prismatic_axis_2">
  <link name="base"/>
  <link name="slider"/>
  <joint name="slide" type="prismatic">
    <parent link="base"/><child link="slider"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 2"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
