<?xml version="1.0"?>
<!-- A pen held in a tool adapter. Its frame `tool_base` is the sensor's child frame; the tip
     sphere is a rigid hydroelastic collision (the plate is the compliant side). -->
<robot name="pen" xmlns:drake="http://drake.mit.edu">
  <link name="tool_base">
    <inertial><origin xyz="0 0 0.05"/><mass value="0.08"/><inertia ixx="7e-5" ixy="0" ixz="0" iyy="7e-5" iyz="0" izz="4e-6"/></inertial>
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder length="0.02" radius="0.03"/></geometry><material name="sensor"><color rgba="0.2 0.4 0.8 1"/></material></visual>
    <visual><origin xyz="0 0 0.065"/><geometry><cylinder length="0.09" radius="0.006"/></geometry><material name="pen_body"><color rgba="0.1 0.1 0.1 1"/></material></visual>
    <visual><origin xyz="0 0 0.115"/><geometry><sphere radius="0.005"/></geometry><material name="ink"><color rgba="0.05 0.1 0.6 1"/></material></visual>
    <collision name="tip">
      <origin xyz="0 0 0.115"/>
      <geometry><sphere radius="0.005"/></geometry>
      <drake:proximity_properties>
        <drake:rigid_hydroelastic/>
        <drake:mesh_resolution_hint value="0.002"/>
        <drake:mu_dynamic value="0.3"/>
        <drake:mu_static value="0.3"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed"><parent link="tool_base"/><child link="tip"/><origin xyz="0 0 0.12"/></joint>
</robot>
