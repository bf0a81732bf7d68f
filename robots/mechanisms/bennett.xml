<mujoco model="bennett">
  <!-- Bennett linkage in Denavit-Hartenberg form: link i+1's frame is link i's times
       Rz(theta_i) Tx(a_i) Rx(alpha_i), with (a_1, alpha_1) = (a_3, alpha_3) = (a=1, alpha=0.52359877559829882) and
       (a_2, alpha_2) = (a_4, alpha_4) = (b=1.7320508075688774, beta=1.0471975511965976), so a/sin(alpha) = b/sin(beta) (Bennett's
       condition). q_ji = theta_i (hinge ref = the written angle). The chain's end (ground_copy) is welded
       to the base: the fourth link is the ground. (One root body, base, so that Pinocchio's MJCF reader,
       which reads the first tree under worldbody only, sees the whole linkage.) Defined at theta1=1, theta2=2.7468773240153332
       (tan(theta1/2) tan(theta2/2) = sin((beta+alpha)/2)/sin((beta-alpha)/2)), theta3 = 2 pi - theta1,
       theta4 = 2 pi - theta2. -->
  <compiler angle="radian"/>
  <worldbody>
   <body name="base">
    <body name="link1" pos="0 0 0" quat="0.8775825618903728 0.0 0.0 0.47942553860420295">
      <joint name="j1" type="hinge" axis="0 0 1" ref="1"/>
      <geom type="capsule" fromto="0 0 0 1 0 0" size="0.03"/>
      <body name="link2" pos="1 0 0" quat="0.1893977467477034 0.05074897328932141 -0.25379487744605955 0.947175377329411">
        <joint name="j2" type="hinge" axis="0 0 1" ref="2.7468773240153332"/>
        <geom type="capsule" fromto="0 0 0 1.7320508075688774 0 0" size="0.03"/>
        <body name="link3" pos="1.7320508075688774 0 0" quat="0.7600087925152921 0.4387912809451863 0.23971276930210153 -0.415194695654277">
          <joint name="j3" type="hinge" axis="0 0 1" ref="5.2831853071795862"/>
          <geom type="capsule" fromto="0 0 0 1 0 0" size="0.03"/>
          <body name="link4" pos="1 0 0" quat="-0.1893977467477033 -0.05074897328932138 -0.2537948774460596 0.947175377329411">
            <joint name="j4" type="hinge" axis="0 0 1" ref="3.536307983164253"/>
            <geom type="capsule" fromto="0 0 0 1.7320508075688774 0 0" size="0.03"/>
            <body name="ground_copy" pos="1.7320508075688774 0 0" quat="0.8660254037844386 0.5 0.0 0.0">
              <geom type="sphere" size="0.04"/>
            </body>
          </body>
        </body>
      </body>
    </body>
   </body>
  </worldbody>
  <equality>
    <weld name="loop" body1="ground_copy" body2="base"/>
  </equality>
  <actuator>
    <motor name="drive" joint="j1"/>
  </actuator>
</mujoco>
