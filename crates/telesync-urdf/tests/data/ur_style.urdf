<?xml version="1.0"?>
<!-- A six-axis arm written the way public descriptions write it (UR5 numbers): a massless
     world root, frames without mass (base, tool0, ee_link, a frame in mid-arm), meshes,
     materials with and without textures, Gazebo tags and ROS transmissions. -->
<robot name="ur_style">
  <material name="grey"><color rgba="0.7 0.7 0.7 1"/><texture/></material>
  <link name="world"/>
  <joint name="world_joint" type="fixed">
    <parent link="world"/><child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <visual><geometry><mesh filename="package://ur_description/meshes/ur5/visual/base.dae"/></geometry><material name="grey"/></visual>
    <collision><geometry><mesh filename="package://ur_description/meshes/ur5/collision/base.stl"/></geometry></collision>
    <inertial><mass value="4.0"/><origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="0.00443333156" ixy="0" ixz="0" iyy="0.00443333156" iyz="0" izz="0.0072"/></inertial>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0.089159" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="150" velocity="3.15"/>
    <dynamics damping="0.1" friction="0"/>
    <calibration rising="0.0"/>
    <safety_controller soft_lower_limit="-6.1" soft_upper_limit="6.1" k_position="15" k_velocity="10"/>
  </joint>
  <link name="shoulder_link">
    <visual><geometry><mesh filename="package://ur_description/meshes/ur5/visual/shoulder.dae"/></geometry>
      <material name="blue"><color rgba="0 0 1 1"/><texture /></material></visual>
    <inertial><mass value="3.7"/><origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="0.010267495893" ixy="0" ixz="0" iyy="0.010267495893" iyz="0" izz="0.00666"/></inertial>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0.13585 0" rpy="0 1.570796325 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="150" velocity="3.15"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="upper_arm_link">
    <inertial><mass value="8.393"/><origin xyz="0 0 0.28" rpy="0 0 0"/>
      <inertia ixx="0.22689067591" ixy="0" ixz="0" iyy="0.22689067591" iyz="0" izz="0.0151074"/></inertial>
  </link>
  <!--MID--><joint name="upper_arm_to_frame" type="fixed">
    <parent link="upper_arm_link"/><child link="elbow_frame"/><origin xyz="0 -0.1197 0" rpy="0 0 0"/>
  </joint>
  <link name="elbow_frame"><inertial><mass value="0"/></inertial></link><!--/MID-->
  <joint name="elbow_joint" type="revolute">
    <parent link="elbow_frame"/><child link="forearm_link"/>
    <origin xyz="0 0 0.425" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="3.15"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="forearm_link">
    <inertial><mass value="2.275"/><origin xyz="0 0 0.25" rpy="0 0 0"/>
      <inertia ixx="0.049443313556" ixy="0" ixz="0" iyy="0.049443313556" iyz="0" izz="0.004095"/></inertial>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="0 0 0.39225" rpy="0 1.570796325 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="28" velocity="3.2"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="wrist_1_link">
    <inertial><mass value="1.219"/><origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="0.111172755531" ixy="0" ixz="0" iyy="0.111172755531" iyz="0" izz="0.21942"/></inertial>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0 0.093 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="28" velocity="3.2"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="wrist_2_link">
    <inertial><mass value="1.219"/><origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="0.111172755531" ixy="0" ixz="0" iyy="0.111172755531" iyz="0" izz="0.21942"/></inertial>
  </link>
  <joint name="wrist_3_joint" type="continuous">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit effort="28" velocity="3.2"/>
    <dynamics damping="0.1" friction="0.3"/>
  </joint>
  <link name="wrist_3_link">
    <inertial><mass value="0.1879"/><origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="0.0171364731454" ixy="0" ixz="0" iyy="0.0171364731454" iyz="0" izz="0.033822"/></inertial>
  </link>
  <!--EE--><joint name="ee_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="ee_link"/>
    <origin xyz="0 0.0823 0" rpy="0 0 1.570796325"/>
  </joint>
  <link name="ee_link">
    <collision><geometry><box size="0.01 0.01 0.01"/></geometry><origin rpy="0 0 0" xyz="-0.01 0 0"/></collision>
  </link>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <origin xyz="0 0.0823 0" rpy="-1.570796325 0 0"/>
    <parent link="wrist_3_link"/><child link="tool0"/>
  </joint>
  <link name="tool0"><inertial><mass value="0"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link><!--/EE-->
  <joint name="base_link-base_fixed_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 -3.14159265"/>
    <parent link="base_link"/><child link="base"/>
  </joint>
  <link name="base"/>
  <transmission name="shoulder_pan_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_pan_joint"><hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_pan_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <gazebo reference="shoulder_link"><selfCollide>true</selfCollide></gazebo>
  <gazebo><plugin name="ros_control" filename="libgazebo_ros_control.so"/></gazebo>
</robot>
