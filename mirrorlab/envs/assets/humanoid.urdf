<?xml version="1.0"?>
<!-- mirrorlab's humanoid upper torso (the thesis's custom humanoid, section 3.3).
     Frame: the origin lies between the shoulders; x points forward (to the
     camera), y to the body's left, z up. The torso (the fixed base, with a
     head) carries two arms, each a chain
       shoulder_pitch (flexion, about -y) -> shoulder_roll (abduction, about
       -x on the right, +x on the left) -> elbow (flexion, about -y) -> hand
     (fixed to the forearm's end), mirror images of each other: equal angles
     give mirrored arms. All angles zero: both arms hang straight down.
     Upper arm 0.28 m, 1.5 kg; forearm 0.25 m, 1.0 kg; hand a ball of 0.4 kg;
     inertias of solid cylinders and balls. Joint ranges: see humanoid.py.

     The shoulder links carry a rotor of 0.1 kg m^2 about the pitch axis (the
     thesis's MuJoCo model gave its joints an armature too). Without it, an
     arm raised sideways (roll 90 deg) lies along the pitch axis, which then
     turns it about its own length against 0.002 kg m^2, and the actuator's
     explicit damping (4 N m s/rad, one step late) diverges; with it, damping
     times timestep over the smallest effective inertia stays below 1.

     Collision shapes are a little slimmer than the visuals. pybullet's
     self-collision skips only parent-child pairs, and the torso is the upper
     arm's grandparent, so the upper arms' collision cylinders start 0.07 m
     below the shoulder: an arm at its shoulder never touches the torso, while
     arms, hands and torso collide everywhere else. -->
<robot name="humanoid">
  <material name="torso_grey"><color rgba="0.45 0.45 0.48 1"/></material>
  <material name="head_grey"><color rgba="0.7 0.7 0.72 1"/></material>
  <material name="joint_grey"><color rgba="0.25 0.25 0.25 1"/></material>
  <material name="upper_blue"><color rgba="0.15 0.35 0.85 1"/></material>
  <material name="fore_orange"><color rgba="0.95 0.55 0.1 1"/></material>
  <material name="hand_red"><color rgba="0.85 0.1 0.1 1"/></material>
  <material name="upper_green"><color rgba="0.1 0.65 0.25 1"/></material>
  <material name="fore_purple"><color rgba="0.6 0.2 0.75 1"/></material>
  <material name="hand_yellow"><color rgba="0.95 0.8 0.1 1"/></material>
  <link name="torso">
    <contact><lateral_friction value="0.3"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0 0 -0.22"/><geometry><box size="0.2 0.25 0.5"/></geometry><material name="torso_grey"/></visual>
    <visual><origin xyz="0 0 0.18"/><geometry><sphere radius="0.1"/></geometry><material name="head_grey"/></visual>
    <visual><origin xyz="0 0 0.06"/><geometry><cylinder radius="0.04" length="0.1"/></geometry><material name="head_grey"/></visual>
    <collision><origin xyz="0 0 -0.26"/><geometry><box size="0.18 0.22 0.4"/></geometry></collision>
    <collision><origin xyz="0 0 0.18"/><geometry><sphere radius="0.09"/></geometry></collision>
  </link>

  <link name="right_shoulder">
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="0.050010" ixy="0" ixz="0" iyy="0.100010" iyz="0" izz="0.050010"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.055"/></geometry><material name="joint_grey"/></visual>
  </link>
  <link name="right_upper_arm">
    <contact><lateral_friction value="0.3"/></contact>
    <inertial><origin xyz="0 0 -0.14"/><mass value="1.5"/><inertia ixx="0.010559" ixy="0" ixz="0" iyy="0.010559" iyz="0" izz="0.001519"/></inertial>
    <visual><origin xyz="0 0 -0.14"/><geometry><cylinder radius="0.045" length="0.28"/></geometry><material name="upper_blue"/></visual>
    <collision><origin xyz="0 0 -0.165"/><geometry><cylinder radius="0.04" length="0.19"/></geometry></collision>
  </link>
  <link name="right_forearm">
    <contact><lateral_friction value="0.3"/></contact>
    <inertial><origin xyz="0 0 -0.125"/><mass value="1.0"/><inertia ixx="0.005608" ixy="0" ixz="0" iyy="0.005608" iyz="0" izz="0.000800"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.045"/></geometry><material name="joint_grey"/></visual>
    <visual><origin xyz="0 0 -0.125"/><geometry><cylinder radius="0.04" length="0.25"/></geometry><material name="fore_orange"/></visual>
    <collision><origin xyz="0 0 -0.125"/><geometry><cylinder radius="0.035" length="0.21"/></geometry></collision>
  </link>
  <link name="right_hand">
    <contact><lateral_friction value="0.3"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.4"/><inertia ixx="0.000324" ixy="0" ixz="0" iyy="0.000324" iyz="0" izz="0.000324"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.045"/></geometry><material name="hand_red"/></visual>
    <collision><origin xyz="0 0 0"/><geometry><sphere radius="0.045"/></geometry></collision>
  </link>
  <joint name="right_shoulder_pitch" type="revolute">
    <parent link="torso"/><child link="right_shoulder"/>
    <origin xyz="0 -0.17 0"/><axis xyz="0 -1 0"/>
    <limit lower="-0.8" upper="2.4" effort="100" velocity="100"/>
  </joint>
  <joint name="right_shoulder_roll" type="revolute">
    <parent link="right_shoulder"/><child link="right_upper_arm"/>
    <origin xyz="0 0 0"/><axis xyz="-1 0 0"/>
    <limit lower="-0.4" upper="2.2" effort="100" velocity="100"/>
  </joint>
  <joint name="right_elbow" type="revolute">
    <parent link="right_upper_arm"/><child link="right_forearm"/>
    <origin xyz="0 0 -0.28"/><axis xyz="0 -1 0"/>
    <limit lower="-0.3" upper="2.4" effort="100" velocity="100"/>
  </joint>
  <joint name="right_wrist" type="fixed">
    <parent link="right_forearm"/><child link="right_hand"/>
    <origin xyz="0 0 -0.25"/>
  </joint>

  <link name="left_shoulder">
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="0.050010" ixy="0" ixz="0" iyy="0.100010" iyz="0" izz="0.050010"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.055"/></geometry><material name="joint_grey"/></visual>
  </link>
  <link name="left_upper_arm">
    <contact><lateral_friction value="0.3"/></contact>
    <inertial><origin xyz="0 0 -0.14"/><mass value="1.5"/><inertia ixx="0.010559" ixy="0" ixz="0" iyy="0.010559" iyz="0" izz="0.001519"/></inertial>
    <visual><origin xyz="0 0 -0.14"/><geometry><cylinder radius="0.045" length="0.28"/></geometry><material name="upper_green"/></visual>
    <collision><origin xyz="0 0 -0.165"/><geometry><cylinder radius="0.04" length="0.19"/></geometry></collision>
  </link>
  <link name="left_forearm">
    <contact><lateral_friction value="0.3"/></contact>
    <inertial><origin xyz="0 0 -0.125"/><mass value="1.0"/><inertia ixx="0.005608" ixy="0" ixz="0" iyy="0.005608" iyz="0" izz="0.000800"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.045"/></geometry><material name="joint_grey"/></visual>
    <visual><origin xyz="0 0 -0.125"/><geometry><cylinder radius="0.04" length="0.25"/></geometry><material name="fore_purple"/></visual>
    <collision><origin xyz="0 0 -0.125"/><geometry><cylinder radius="0.035" length="0.21"/></geometry></collision>
  </link>
  <link name="left_hand">
    <contact><lateral_friction value="0.3"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.4"/><inertia ixx="0.000324" ixy="0" ixz="0" iyy="0.000324" iyz="0" izz="0.000324"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.045"/></geometry><material name="hand_yellow"/></visual>
    <collision><origin xyz="0 0 0"/><geometry><sphere radius="0.045"/></geometry></collision>
  </link>
  <joint name="left_shoulder_pitch" type="revolute">
    <parent link="torso"/><child link="left_shoulder"/>
    <origin xyz="0 0.17 0"/><axis xyz="0 -1 0"/>
    <limit lower="-0.8" upper="2.4" effort="100" velocity="100"/>
  </joint>
  <joint name="left_shoulder_roll" type="revolute">
    <parent link="left_shoulder"/><child link="left_upper_arm"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="2.2" effort="100" velocity="100"/>
  </joint>
  <joint name="left_elbow" type="revolute">
    <parent link="left_upper_arm"/><child link="left_forearm"/>
    <origin xyz="0 0 -0.28"/><axis xyz="0 -1 0"/>
    <limit lower="-0.3" upper="2.4" effort="100" velocity="100"/>
  </joint>
  <joint name="left_wrist" type="fixed">
    <parent link="left_forearm"/><child link="left_hand"/>
    <origin xyz="0 0 -0.25"/>
  </joint>

</robot>
