<?xml version="1.0"?>
<!-- mirrorlab's planar reacher (the thesis's custom reacher, section 3.3).
     Two 0.2 m links hinged about z in the horizontal plane, each a light rod
     (60 g). The thesis's joint dynamics (armature 1 kg m^2, damping 1) are not
     in this file: pybullet has no armature, so mirrorlab's ArmatureActuator
     solves them and places the joints; pybullet does the kinematics and the
     pictures. -->
<robot name="reacher">
  <material name="base_grey"><color rgba="0.35 0.35 0.35 1"/></material>
  <material name="upper_blue"><color rgba="0.15 0.35 0.85 1"/></material>
  <material name="fore_orange"><color rgba="0.95 0.55 0.1 1"/></material>
  <material name="hand_red"><color rgba="0.85 0.1 0.1 1"/></material>

  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.02"/></geometry><material name="base_grey"/></visual>
  </link>

  <link name="upper_arm">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.06"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="2e-4" iyz="0" izz="2e-4"/></inertial>
    <!-- a capsule along x: cylinder turned by pi/2 about y, plus rounded ends -->
    <visual><origin xyz="0.1 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.022" length="0.2"/></geometry><material name="upper_blue"/></visual>
  </link>

  <link name="forearm">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.06"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="2e-4" iyz="0" izz="2e-4"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.022"/></geometry><material name="base_grey"/></visual>
    <visual><origin xyz="0.1 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.02" length="0.2"/></geometry><material name="fore_orange"/></visual>
  </link>

  <link name="hand">
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.028"/></geometry><material name="hand_red"/></visual>
  </link>

  <joint name="shoulder" type="continuous">
    <parent link="base"/><child link="upper_arm"/>
    <origin xyz="0 0 0.02"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="hand_fixed" type="fixed">
    <parent link="forearm"/><child link="hand"/>
    <origin xyz="0.2 0 0"/>
  </joint>
</robot>
