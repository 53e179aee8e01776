<?xml version="1.0"?>
<package format="2">
  <name>hcvae_models</name>
  <version>0.1.0</version>
  <description>The 6-DOF arm, wrist force sensor, pen and grinding tools, and plate of the hcvae-drake project.</description>
  <maintainer email="dev@example.org">hcvae-drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
