<mujoco model="delta">
  <!-- Delta robot (Clavel) with ball-jointed parallelogram forearms. Base radius Rb=0.20000000000000001, upper arm
       La=0.25, forearm rods Lf=0.59999999999999998, platform radius rp=0.050000000000000003, parallelogram width w=0.059999999999999998; arms at
       0, 120, 240 degrees about z. q_hipi is arm i's angle below the horizontal (hinge about the
       tangent; ref = the written angle 0.5). Each rod hangs from a ball joint at the elbow (La, +-w/2, 0
       in the arm frame) and its end (0 0 Lf) is connected to the platform (a free body) at
       rp u_i +- w/2 t_i. Defined with the platform at (0, 0, -0.59266380929647933). -->
  <compiler angle="radian"/>
  <worldbody>
    <body name="arm1" pos="0.2 0.0 0.0" quat="0.9689124217106448 0.0 0.2474039592545229 0.0">
      <joint name="hip1" type="hinge" axis="0 1 0" ref="0.5"/>
      <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.01"/>
        <body name="rod1l" pos="0.25 0.029999999999999999 0" zaxis="-0.16249869716728776 0.0 -0.9867087581545703">
          <joint name="ball1l" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.59999999999999998" size="0.005"/>
        </body>
        <body name="rod1r" pos="0.25 -0.029999999999999999 0" zaxis="-0.16249869716728776 0.0 -0.9867087581545703">
          <joint name="ball1r" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.59999999999999998" size="0.005"/>
        </body>
    </body>
    <body name="arm2" pos="-0.09999999999999996 0.17320508075688776 0.0" quat="0.4844562108553225 -0.21425811371126702 0.12370197962726148 0.8391027712437193">
      <joint name="hip2" type="hinge" axis="0 1 0" ref="0.5"/>
      <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.01"/>
        <body name="rod2l" pos="0.25 0.029999999999999999 0" zaxis="-0.16249869716728765 -1.1102230246251565e-16 -0.9867087581545703">
          <joint name="ball2l" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.59999999999999998" size="0.005"/>
        </body>
        <body name="rod2r" pos="0.25 -0.029999999999999999 0" zaxis="-0.16249869716728776 0.0 -0.9867087581545703">
          <joint name="ball2r" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.59999999999999998" size="0.005"/>
        </body>
    </body>
    <body name="arm3" pos="-0.10000000000000009 -0.17320508075688767 0.0" quat="-0.4844562108553222 -0.21425811371126707 -0.12370197962726141 0.8391027712437196">
      <joint name="hip3" type="hinge" axis="0 1 0" ref="0.5"/>
      <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.01"/>
        <body name="rod3l" pos="0.25 0.029999999999999999 0" zaxis="-0.16249869716728776 0.0 -0.9867087581545703">
          <joint name="ball3l" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.59999999999999998" size="0.005"/>
        </body>
        <body name="rod3r" pos="0.25 -0.029999999999999999 0" zaxis="-0.16249869716728776 0.0 -0.9867087581545703">
          <joint name="ball3r" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.59999999999999998" size="0.005"/>
        </body>
    </body>
    <body name="platform" pos="0.0 0.0 -0.5926638092964793">
      <freejoint name="platform"/>
      <geom type="cylinder" size="0.050000000000000003 0.005"/>
    </body>
  </worldbody>
  <equality>
    <connect name="close1l" body1="rod1l" body2="platform" anchor="0 0 0.59999999999999998"/>
    <connect name="close1r" body1="rod1r" body2="platform" anchor="0 0 0.59999999999999998"/>
    <connect name="close2l" body1="rod2l" body2="platform" anchor="0 0 0.59999999999999998"/>
    <connect name="close2r" body1="rod2r" body2="platform" anchor="0 0 0.59999999999999998"/>
    <connect name="close3l" body1="rod3l" body2="platform" anchor="0 0 0.59999999999999998"/>
    <connect name="close3r" body1="rod3r" body2="platform" anchor="0 0 0.59999999999999998"/>
  </equality>
  <actuator>
    <motor name="m1" joint="hip1"/>
    <motor name="m2" joint="hip2"/>
    <motor name="m3" joint="hip3"/>
  </actuator>
</mujoco>
