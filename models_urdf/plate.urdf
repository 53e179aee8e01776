<?xml version="1.0"?>
<!-- The work plate: a compliant-hydroelastic box, 0.2 x 0.2 x 0.01 m; its frame is at the
     centre of the top surface. -->
<robot name="plate" xmlns:drake="http://drake.mit.edu">
  <link name="plate">
    <inertial><origin xyz="0 0 -0.005"/><mass value="3.1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/></inertial>
    <visual><origin xyz="0 0 -0.005"/><geometry><box size="0.2 0.2 0.01"/></geometry><material name="metal"><color rgba="0.78 0.8 0.82 1"/></material></visual>
    <collision name="surface">
      <origin xyz="0 0 -0.005"/>
      <geometry><box size="0.2 0.2 0.01"/></geometry>
      <drake:proximity_properties>
        <drake:compliant_hydroelastic/>
        <drake:hydroelastic_modulus value="1.0e7"/>
        <drake:hunt_crossley_dissipation value="5.0"/>
        <drake:relaxation_time value="0.01"/>
        <drake:mu_dynamic value="0.3"/>
        <drake:mu_static value="0.3"/>
      </drake:proximity_properties>
    </collision>
  </link>
</robot>
