<?xml version="1.0"?>
<!--
  The slave robot of Portillo-Vélez, Cruz-Villar and Rodríguez-Ángeles, "On-line Master/Slave Robot
  System Synchronization with Obstacle Avoidance": a 3-DOF planar arm in a vertical plane.
  The paper does not give its dynamic parameters; these are telesync's documented defaults
  (9.525 mm aluminium links with small geared motors):
    link lengths 0.20, 0.15, 0.102 m (reach 0.452 m); masses 0.60, 0.40, 0.20 kg at mid-link;
    inertia m l²/12 about the joint axis; viscous friction 0.05 N·m·s/rad; joint limits ±2.618 rad;
    reflected rotor inertia 3.8e-7 kg·m² × 66.9² = 0.0017 kg·m² on every joint.
  Frames: y up, the arm hangs along −y at q = 0, joint axes along −z so that positive q moves the
  tip toward −x. Load with gravity (0, −9.81, 0).
-->
<robot name="slave_planar3" xmlns:drake="http://drake.mit.edu">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0 -0.1 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="9.0725625e-06" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 -0.075 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00075" ixy="0" ixz="0" iyy="6.048375e-06" iyz="0" izz="0.00075"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0 -0.051 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.00017340" ixy="0" ixz="0" iyy="3.0241875e-06" iyz="0" izz="0.00017340"/>
    </inertial>
  </link>
  <link name="tool"/>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.618" upper="2.618" effort="10" velocity="10"/>
    <dynamics damping="0.05"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 -0.2 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.618" upper="2.618" effort="10" velocity="10"/>
    <dynamics damping="0.05"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 -0.15 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.618" upper="2.618" effort="10" velocity="10"/>
    <dynamics damping="0.05"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0 -0.102 0" rpy="0 0 0"/>
  </joint>

  <transmission name="joint1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor1">
      <drake:rotor_inertia value="3.8e-7"/>
      <drake:gear_ratio value="66.9"/>
    </actuator>
  </transmission>
  <transmission name="joint2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor2">
      <drake:rotor_inertia value="3.8e-7"/>
      <drake:gear_ratio value="66.9"/>
    </actuator>
  </transmission>
  <transmission name="joint3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor3">
      <drake:rotor_inertia value="3.8e-7"/>
      <drake:gear_ratio value="66.9"/>
    </actuator>
  </transmission>
</robot>
