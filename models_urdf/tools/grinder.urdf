<?xml version="1.0"?>
<!-- A small grinding tool: a motor body and a spherical burr. Heavier than the pen, with a
     larger tip; the tip sphere is a rigid hydroelastic collision. -->
<robot name="grinder" xmlns:drake="http://drake.mit.edu">
  <link name="tool_base">
    <inertial><origin xyz="0 0 0.045"/><mass value="0.45"/><inertia ixx="4e-4" ixy="0" ixz="0" iyy="4e-4" iyz="0" izz="1e-4"/></inertial>
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder length="0.02" radius="0.03"/></geometry><material name="sensor"><color rgba="0.2 0.4 0.8 1"/></material></visual>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder length="0.06" radius="0.02"/></geometry><material name="motor"><color rgba="0.6 0.6 0.62 1"/></material></visual>
    <visual><origin xyz="0 0 0.085"/><geometry><cylinder length="0.02" radius="0.003"/></geometry><material name="shaft"><color rgba="0.3 0.3 0.3 1"/></material></visual>
    <visual><origin xyz="0 0 0.092"/><geometry><sphere radius="0.008"/></geometry><material name="burr"><color rgba="0.75 0.65 0.3 1"/></material></visual>
    <collision name="tip">
      <origin xyz="0 0 0.092"/>
      <geometry><sphere radius="0.008"/></geometry>
      <drake:proximity_properties>
        <drake:rigid_hydroelastic/>
        <drake:mesh_resolution_hint value="0.002"/>
        <drake:mu_dynamic value="0.3"/>
        <drake:mu_static value="0.3"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed"><parent link="tool_base"/><child link="tip"/><origin xyz="0 0 0.1"/></joint>
</robot>
