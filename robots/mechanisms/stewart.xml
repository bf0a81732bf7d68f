<mujoco model="stewart">
  <!-- 6-UPS Stewart platform. Base joints B_i at radius 0.5, angles -10, 10, 110, 130, 230, 250 degrees;
       platform joints P_i at radius 0.29999999999999999 in the platform frame, angles -50, 50, 70, 170, 190, -70 degrees;
       the platform (a free body) is defined at (0, 0, 0.59999999999999998) with no rotation. Leg i: a universal joint
       (u_ix, u_iy) at B_i, a slide p_i along the leg (q = extension from the written length |P_i - B_i|),
       and a spherical joint (a connect) at P_i. -->
  <compiler angle="radian"/>
  <worldbody>
    <body name="cyl1" pos="0.492403876506104 -0.08682408883346517 0.0" zaxis="-0.43687749754774946 -0.20852984259374885 0.875016203783817">
      <joint name="u1x" type="hinge" axis="1 0 0"/>
      <joint name="u1y" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.02"/>
      <body name="rod1">
        <joint name="p1" type="slide" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0.2 0 0 0.68570158747395837" size="0.01"/>
      </body>
    </body>
    <body name="cyl2" pos="0.492403876506104 0.08682408883346517 0.0" zaxis="-0.43687749754774946 0.20852984259374885 0.875016203783817">
      <joint name="u2x" type="hinge" axis="1 0 0"/>
      <joint name="u2y" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.02"/>
      <body name="rod2">
        <joint name="p2" type="slide" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0.2 0 0 0.68570158747395837" size="0.01"/>
      </body>
    </body>
    <body name="cyl3" pos="-0.17101007166283436 0.4698463103929542 0.0" zaxis="0.39903088990723157 -0.27408208992125055 0.875016203783817">
      <joint name="u3x" type="hinge" axis="1 0 0"/>
      <joint name="u3y" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.02"/>
      <body name="rod3">
        <joint name="p3" type="slide" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0.2 0 0 0.68570158747395837" size="0.01"/>
      </body>
    </body>
    <body name="cyl4" pos="-0.3213938048432697 0.383022221559489 0.0" zaxis="0.03784660764051811 -0.4826119325149994 0.875016203783817">
      <joint name="u4x" type="hinge" axis="1 0 0"/>
      <joint name="u4y" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.02"/>
      <body name="rod4">
        <joint name="p4" type="slide" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0.2 0 0 0.68570158747395837" size="0.01"/>
      </body>
    </body>
    <body name="cyl5" pos="-0.32139380484326974 -0.38302222155948895 0.0" zaxis="0.03784660764051819 0.48261193251499923 0.875016203783817">
      <joint name="u5x" type="hinge" axis="1 0 0"/>
      <joint name="u5y" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.02"/>
      <body name="rod5">
        <joint name="p5" type="slide" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0.2 0 0 0.68570158747395837" size="0.01"/>
      </body>
    </body>
    <body name="cyl6" pos="-0.17101007166283427 -0.4698463103929542 0.0" zaxis="0.39903088990723146 0.27408208992125055 0.875016203783817">
      <joint name="u6x" type="hinge" axis="1 0 0"/>
      <joint name="u6y" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.02"/>
      <body name="rod6">
        <joint name="p6" type="slide" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0.2 0 0 0.68570158747395837" size="0.01"/>
      </body>
    </body>
    <body name="platform" pos="0 0 0.59999999999999998">
      <freejoint name="platform"/>
      <geom type="cylinder" size="0.29999999999999999 0.01"/>
    </body>
  </worldbody>
  <equality>
    <connect name="s1" body1="rod1" body2="platform" anchor="0 0 0.68570158747395837"/>
    <connect name="s2" body1="rod2" body2="platform" anchor="0 0 0.68570158747395837"/>
    <connect name="s3" body1="rod3" body2="platform" anchor="0 0 0.68570158747395837"/>
    <connect name="s4" body1="rod4" body2="platform" anchor="0 0 0.68570158747395837"/>
    <connect name="s5" body1="rod5" body2="platform" anchor="0 0 0.68570158747395837"/>
    <connect name="s6" body1="rod6" body2="platform" anchor="0 0 0.68570158747395837"/>
  </equality>
  <actuator>
    <motor name="m1" joint="p1"/>
    <motor name="m2" joint="p2"/>
    <motor name="m3" joint="p3"/>
    <motor name="m4" joint="p4"/>
    <motor name="m5" joint="p5"/>
    <motor name="m6" joint="p6"/>
  </actuator>
</mujoco>
