<!--
  The paper's slave (models/slave_planar3.urdf) for MuJoCo, with the same parameters:
    link lengths 0.20, 0.15, 0.102 m; masses 0.60, 0.40, 0.20 kg at mid-link; inertia m l²/12
    about the joint axis (and the URDF's small inertia about the link);
    viscous friction 0.05 N·m·s/rad (`damping`); joint limits ±2.618 rad; effort limits 10 N·m
    (`actuatorfrcrange`, and the motors' `ctrlrange`);
    reflected rotor inertia 3.8e-7 kg·m² × 66.9² = 0.0017007318 kg·m² (`armature`, the URDF's
    Drake transmission).
  Frames: y up, the arm hangs along −y at q = 0, joint axes along −z. Gravity (0, −9.81, 0).
  Geometry is for display only: it has no mass (inertiafromgeom="false") and no contacts.
  The tool site is the URDF's tool frame; the sites link1_end ... link3_end are the links' far ends.
-->
<mujoco model="slave_planar3">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 -9.81 0">
    <!-- No contacts: the obstacle is seen by the controller and measured by the caller. -->
    <flag contact="disable"/>
  </option>

  <default>
    <joint type="hinge" axis="0 0 -1" range="-2.618 2.618" damping="0.05" armature="0.0017007318"
           actuatorfrcrange="-10 10"/>
    <geom type="capsule" size="0.01" contype="0" conaffinity="0" rgba="0.3 0.4 0.8 1"/>
    <motor ctrlrange="-10 10"/>
  </default>

  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="joint1"/>
      <inertial pos="0 -0.1 0" mass="0.6" diaginertia="0.002 9.0725625e-06 0.002"/>
      <geom fromto="0 0 0 0 -0.2 0"/>
      <site name="link1_end" pos="0 -0.2 0"/>
      <body name="link2" pos="0 -0.2 0">
        <joint name="joint2"/>
        <inertial pos="0 -0.075 0" mass="0.4" diaginertia="0.00075 6.048375e-06 0.00075"/>
        <geom fromto="0 0 0 0 -0.15 0"/>
        <site name="link2_end" pos="0 -0.15 0"/>
        <body name="link3" pos="0 -0.15 0">
          <joint name="joint3"/>
          <inertial pos="0 -0.051 0" mass="0.2" diaginertia="0.00017340 3.0241875e-06 0.00017340"/>
          <geom fromto="0 0 0 0 -0.102 0"/>
          <site name="link3_end" pos="0 -0.102 0"/>
          <site name="tool" pos="0 -0.102 0"/>
        </body>
      </body>
    </body>
    <!-- The scenario's obstacle, moved by the caller (mocap); display only. -->
    <body name="obstacle" mocap="true" pos="-0.3 -0.28 0">
      <geom type="cylinder" size="0.02 0.005" rgba="0.9 0.2 0.2 1"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="motor1" joint="joint1" gear="1"/>
    <motor name="motor2" joint="joint2" gear="1"/>
    <motor name="motor3" joint="joint3" gear="1"/>
  </actuator>
</mujoco>
