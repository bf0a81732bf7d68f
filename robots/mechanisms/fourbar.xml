<mujoco model="fourbar">
  <!-- Planar four-bar (crank-rocker, Grashof): crank a=1.0, coupler b=3.0, rocker c=2.5, ground d=3.0.
       Ground pivots A=(0,0,0), D=(d,0,0); every hinge turns about world z. q_crank and q_rocker are the
       crank's and rocker's absolute angles from the ground line (hinge ref = the written angle);
       q_coupler is the coupler's angle relative to the crank. Defined at theta2=1.0471975511965976 (open branch);
       the loop is closed by a connect of the coupler's end to the rocker's end. One root body (base)
       so that Pinocchio's MJCF reader, which reads only the first tree under worldbody, sees it all. -->
  <compiler angle="radian"/>
  <worldbody>
   <body name="base">
    <body name="crank" quat="0.8660254037844386 0.0 0.0 0.5">
      <joint name="crank" type="hinge" axis="0 0 1" ref="1.0471975511965976"/>
      <geom type="capsule" fromto="0 0 0 1.0 0 0" size="0.02"/>
      <body name="coupler" pos="1.0 0 0" quat="0.9723702099604178 0.0 0.0 -0.23344415773699076">
        <joint name="coupler" type="hinge" axis="0 0 1" ref="-0.47123641725680399"/>
        <geom type="capsule" fromto="0 0 0 3.0 0 0" size="0.02"/>
      </body>
    </body>
    <body name="rocker" pos="3.0 0 0" quat="0.709366992527413 0.0 0.0 0.7048393220533409">
      <joint name="rocker" type="hinge" axis="0 0 1" ref="1.5643932228659467"/>
      <geom type="capsule" fromto="0 0 0 2.5 0 0" size="0.02"/>
    </body>
   </body>
  </worldbody>
  <equality>
    <connect name="loop" body1="coupler" body2="rocker" anchor="3.0 0 0"/>
  </equality>
  <actuator>
    <motor name="drive" joint="crank"/>
  </actuator>
</mujoco>
