<mujoco model="delta_tree">
  <!-- The Delta robot of delta.xml (same parameters: Rb=0.20000000000000001, La=0.25, Lf=0.59999999999999998, rp=0.050000000000000003,
       w=0.059999999999999998; platform defined at (0, 0, -0.59266380929647933)) as one tree: the platform hangs from rod1l's end by
       a ball joint (platform_ball, at rp u_1 + w/2 t_1 in the platform frame) and the other five rods are
       connected to it. One root body (base), so that Pinocchio's MJCF reader, which reads only the first
       tree under worldbody, sees it all. -->
  <compiler angle="radian"/>
  <worldbody>
   <body name="base">
    <body name="arm1" pos="0.2 0.0 0.0" quat="0.9689124217106448 0.0 0.2474039592545229 0.0">
      <joint name="hip1" type="hinge" axis="0 1 0" ref="0.5"/>
      <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.01"/>
        <body name="rod1l" pos="0.25 0.029999999999999999 0" zaxis="-0.16249869716728776 0.0 -0.9867087581545703">
          <joint name="ball1l" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.59999999999999998" size="0.005"/>
          <body name="platform" pos="0.039400618720452474 -0.03 0.6307829700393828" quat="0.3255669098595189 0.0 0.9455190041477347 0.0">
            <joint name="platform_ball" type="ball" pos="0.05 0.03 0.0"/>
            <geom type="cylinder" size="0.050000000000000003 0.005"/>
          </body>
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
   </body>
  </worldbody>
  <equality>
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
