<mujoco model="3-PRS">
  <!-- 3-PRS parallel mechanism: three vertical slides at radius Rb=0.29999999999999999 (0, 120, 240 degrees about z),
       each carrying a hinge about the tangent t_i and a leg of length L=0.40000000000000002 ending in a spherical joint
       (a connect) at rp u_i, rp=0.14999999999999999, on the platform (a free body). q_slidei is carriage i's height
       (slide ref = 0.37080992435478322, the written height); the platform is defined at (0, 0, 0). -->
  <compiler angle="radian"/>
  <worldbody>
    <body name="carriage1" pos="0.3 0.0 0.0" quat="1.0 0.0 0.0 0.0">
      <joint name="slide1" type="slide" axis="0 0 1" ref="0.37080992435478322" pos="0 0 0"/>
      <geom type="box" size="0.02 0.02 0.02" pos="0 0 0.37080992435478322"/>
      <body name="leg1" pos="0 0 0.37080992435478322" zaxis="-0.37499999999999994 0.0 -0.927024810886958">
        <joint name="knee1" type="hinge" axis="0.0 1.0 0.0"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.40000000000000002" size="0.01"/>
      </body>
    </body>
    <body name="carriage2" pos="-0.14999999999999994 0.2598076211353316 0.0" quat="0.5000000000000001 0.0 0.0 0.8660254037844385">
      <joint name="slide2" type="slide" axis="0 0 1" ref="0.37080992435478322" pos="0 0 0"/>
      <geom type="box" size="0.02 0.02 0.02" pos="0 0 0.37080992435478322"/>
      <body name="leg2" pos="0 0 0.37080992435478322" zaxis="-0.3749999999999999 -2.7755575615628914e-17 -0.927024810886958">
        <joint name="knee2" type="hinge" axis="0.0 0.9999999999999999 0.0"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.40000000000000002" size="0.01"/>
      </body>
    </body>
    <body name="carriage3" pos="-0.15000000000000013 -0.2598076211353315 0.0" quat="-0.4999999999999997 0.0 0.0 0.8660254037844388">
      <joint name="slide3" type="slide" axis="0 0 1" ref="0.37080992435478322" pos="0 0 0"/>
      <geom type="box" size="0.02 0.02 0.02" pos="0 0 0.37080992435478322"/>
      <body name="leg3" pos="0 0 0.37080992435478322" zaxis="-0.375 0.0 -0.927024810886958">
        <joint name="knee3" type="hinge" axis="0.0 1.0 0.0"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.40000000000000002" size="0.01"/>
      </body>
    </body>
    <body name="platform" pos="0 0 0">
      <freejoint name="platform"/>
      <geom type="cylinder" size="0.14999999999999999 0.005"/>
    </body>
  </worldbody>
  <equality>
    <connect name="sphere1" body1="leg1" body2="platform" anchor="0 0 0.40000000000000002"/>
    <connect name="sphere2" body1="leg2" body2="platform" anchor="0 0 0.40000000000000002"/>
    <connect name="sphere3" body1="leg3" body2="platform" anchor="0 0 0.40000000000000002"/>
  </equality>
  <actuator>
    <motor name="m1" joint="slide1"/>
    <motor name="m2" joint="slide2"/>
    <motor name="m3" joint="slide3"/>
  </actuator>
</mujoco>
