<?xml version="1.0"?>
<!-- A 6-DOF arm of our own making, sized so that its joint-space inertia at the drawing
     pose is close to Table II's nominal inertias; reflected rotor inertia (rotor inertia x
     gear ratio^2, in each transmission) makes up most of the wrist joints' share, as on a
     geared industrial arm. Visual geometry only: the tool tip is the one collision. -->
<robot name="hcvae_arm6" xmlns:drake="http://drake.mit.edu">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.1"/><mass value="10"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.05"/></inertial>
    <visual><origin xyz="0 0 0.1"/><geometry><cylinder length="0.2" radius="0.09"/></geometry><material name="dark"><color rgba="0.25 0.25 0.28 1"/></material></visual>
  </link>
  <link name="link1">
    <inertial><origin xyz="0 0 0.06"/><mass value="5.0"/><inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.02"/></inertial>
    <visual><origin xyz="0 0 0.06"/><geometry><cylinder length="0.12" radius="0.075"/></geometry><material name="link1_color"><color rgba="0.85 0.45 0.10 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder length="0.18" radius="0.07875"/></geometry><material name="link1_joint"><color rgba="0.35 0.35 0.38 1"/></material></visual>
  </link>
  <link name="link2">
    <inertial><origin xyz="0 0 0.175"/><mass value="3.5"/><inertia ixx="0.04" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.004"/></inertial>
    <visual><origin xyz="0 0 0.175"/><geometry><cylinder length="0.35" radius="0.045"/></geometry><material name="link2_color"><color rgba="0.90 0.90 0.90 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder length="0.108" radius="0.04725"/></geometry><material name="link2_joint"><color rgba="0.35 0.35 0.38 1"/></material></visual>
  </link>
  <link name="link3">
    <inertial><origin xyz="0 0 0.15"/><mass value="2.0"/><inertia ixx="0.016" ixy="0" ixz="0" iyy="0.016" iyz="0" izz="0.002"/></inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><cylinder length="0.3" radius="0.038"/></geometry><material name="link3_color"><color rgba="0.85 0.45 0.10 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder length="0.09119999999999999" radius="0.0399"/></geometry><material name="link3_joint"><color rgba="0.35 0.35 0.38 1"/></material></visual>
  </link>
  <link name="link4">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.8"/><inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0006"/></inertial>
    <visual><origin xyz="0 0 0.03"/><geometry><cylinder length="0.06" radius="0.033"/></geometry><material name="link4_color"><color rgba="0.90 0.90 0.90 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder length="0.0792" radius="0.03465"/></geometry><material name="link4_joint"><color rgba="0.35 0.35 0.38 1"/></material></visual>
  </link>
  <link name="link5">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.6"/><inertia ixx="0.0006" ixy="0" ixz="0" iyy="0.0006" iyz="0" izz="0.0004"/></inertial>
    <visual><origin xyz="0 0 0.04"/><geometry><cylinder length="0.08" radius="0.03"/></geometry><material name="link5_color"><color rgba="0.85 0.45 0.10 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder length="0.072" radius="0.0315"/></geometry><material name="link5_joint"><color rgba="0.35 0.35 0.38 1"/></material></visual>
  </link>
  <link name="link6">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.2"/><inertia ixx="8e-05" ixy="0" ixz="0" iyy="8e-05" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder length="0.02" radius="0.032"/></geometry><material name="link6_color"><color rgba="0.3 0.3 0.3 1"/></material></visual>
    <visual><origin xyz="0 0 0" rpy="1.5708 0 0"/><geometry><cylinder length="0.0768" radius="0.033600000000000005"/></geometry><material name="link6_joint"><color rgba="0.35 0.35 0.38 1"/></material></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="200" velocity="2.0"/>
    <dynamics damping="0.5"/>
  </joint>
  <transmission name="joint1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint1_motor">
      <drake:rotor_inertia value="9.9e-05"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.12"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="200" velocity="2.0"/>
    <dynamics damping="0.5"/>
  </joint>
  <transmission name="joint2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint2_motor">
      <drake:rotor_inertia value="2e-06"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.35"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="100" velocity="2.5"/>
    <dynamics damping="0.5"/>
  </joint>
  <transmission name="joint3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint3_motor">
      <drake:rotor_inertia value="2.2e-06"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="40" velocity="3.0"/>
    <dynamics damping="0.5"/>
  </joint>
  <transmission name="joint4_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint4_motor">
      <drake:rotor_inertia value="2.9e-05"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.06"/><axis xyz="0 1 0"/>
    <limit lower="-2.1" upper="2.1" effort="40" velocity="3.0"/>
    <dynamics damping="0.5"/>
  </joint>
  <transmission name="joint5_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint5_motor">
      <drake:rotor_inertia value="2.95e-05"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0.08"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="15" velocity="4.0"/>
    <dynamics damping="0.5"/>
  </joint>
  <transmission name="joint6_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint6_motor">
      <drake:rotor_inertia value="4e-06"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <!-- The flange face, where the 6-axis force sensor sits (the tool is welded here). -->
  <link name="flange"/>
  <joint name="flange_joint" type="fixed"><parent link="link6"/><child link="flange"/><origin xyz="0 0 0.02"/></joint>
</robot>
