<?xml version="1.0"?>
<!-- mirrorlab's Pepper: SoftBank Robotics' Pepper (arms, head, torso, legs) built from
     simple shapes. SoftBank's meshes are encrypted and licensed, so this model is
     mirrorlab's own; its kinematics are the real robot's:

     - joint names, origins (link offsets), axes, limits, max speeds (velocity,
       rad/s) and efforts (N m) are those of Aldebaran/SoftBank's Apache-2.0
       Pepper URDF (ros-naoqi pepper_description pepper1.0_generated_urdf, the same
       numbers as qibullet's pepper.urdf) and NAOqi's documentation, as summarised
       in the course's reference notes on Pepper;
     - link masses (kg) are the real ones; inertias are those of the link's simple
       shape with that mass (the real inertia tensors are not needed: the arms are
       position controlled); l_gripper / r_gripper (0.01 kg) are mirrorlab's;
     - the hips and knee are fixed at StandInit (0), the head at StandInit's
       HeadPitch (-0.2117 rad) and HeadYaw 0 (StandInit: -0.0077): Pepper's arms
       are the agent; the base is fixed; the wheels' mass is lumped into Tibia;
     - LHand / RHand keep the real joint's origin and its 0.02 .. 0.98 limits, in
       NAOqi's unit (fraction open, 1 rad per unit). On the robot it drives the
       fingers through mimic joints; here it is one finger hinge that curls the
       fingers towards the palm by (1 - opening) rad, so the opening shows in
       pictures. Its axis (z of the wrist, -z on the right) is mirrorlab's choice;
     - no collision shapes: like Choregraphe's virtual robot, nothing collides.

     Frame: rooted at torso (at the world origin), X forward, Y left, Z up; the
     ground is at z = -0.820. Metres, radians, kg.
     Colours: a white body with its black chest tablet and blue eyes; the arm
     segments light grey and the elbows and wrists dark grey, so that an arm
     shows in front of the white torso too. The backdrop behind the robot
     (in torso, 0.8 m back) is scenery, not Pepper: a slate grey, like
     Choregraphe's robot view, so that the white robot stands out in pictures
     (the renderer's own background is white). -->
<robot name="pepper">
  <material name="white"><color rgba="0.96 0.96 0.95 1"/></material>
  <material name="arm_grey"><color rgba="0.78 0.78 0.80 1"/></material>
  <material name="joint_grey"><color rgba="0.30 0.30 0.33 1"/></material>
  <material name="tablet_black"><color rgba="0.08 0.08 0.10 1"/></material>
  <material name="eye_blue"><color rgba="0.10 0.30 0.75 1"/></material>
  <material name="backdrop_grey"><color rgba="0.62 0.68 0.78 1"/></material>
  <!-- torso: the fixed base; its inertial frame is its link frame (where a fixed base's mass sits does not matter) -->
  <link name="torso">
    <inertial><origin xyz="0 0 0"/><mass value="3.99533"/><inertia ixx="0.052472" ixy="0" ixz="0" iyy="0.0432827" iyz="0" izz="0.0358248"/></inertial>
    <visual><origin xyz="-0.035 0 -0.01"/><geometry><cylinder radius="0.115" length="0.25"/></geometry><material name="white"/></visual>
    <visual><origin xyz="-0.045 0 0.085"/><geometry><box size="0.17 0.27 0.07"/></geometry><material name="white"/></visual>
    <visual><origin xyz="-0.03 0 -0.13"/><geometry><cylinder radius="0.1" length="0.06"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0.081 0 -0.02"/><geometry><box size="0.012 0.17 0.12"/></geometry><material name="tablet_black"/></visual>
    <visual><origin xyz="-0.8 0 0"/><geometry><box size="0.02 3 3"/></geometry><material name="backdrop_grey"/></visual>
  </link>
  <joint name="HeadYaw" type="fixed">
    <parent link="torso"/><child link="Neck"/>
    <origin xyz="-0.038 0 0.1699" rpy="0 0 0"/>
  </joint>
  <!-- HeadYaw (real: z, +-2.08567, 7.33998 rad/s) and HeadPitch (y, -0.706858 .. 0.637045) held at StandInit -->
  <link name="Neck">
    <inertial><origin xyz="0 0 0"/><mass value="0.27391"/><inertia ixx="0.000175302" ixy="0" ixz="0" iyy="0.000175302" iyz="0" izz="0.000175302"/></inertial>
    <visual><origin xyz="0 0 -0.03"/><geometry><cylinder radius="0.035" length="0.08"/></geometry><material name="joint_grey"/></visual>
  </link>
  <joint name="HeadPitch" type="fixed">
    <parent link="Neck"/><child link="Head"/>
    <origin xyz="0 0 0" rpy="0 -0.2117 0"/>
  </joint>
  <link name="Head">
    <inertial><origin xyz="0 0 0.1"/><mass value="1.51893"/><inertia ixx="0.00607572" ixy="0" ixz="0" iyy="0.00607572" iyz="0" izz="0.00607572"/></inertial>
    <visual><origin xyz="0 0 0.105"/><geometry><sphere radius="0.105"/></geometry><material name="white"/></visual>
    <visual><origin xyz="-0.01 0 0.09" rpy="1.5708 0 0"/><geometry><cylinder radius="0.03" length="0.22"/></geometry><material name="joint_grey"/></visual>
    <visual><origin xyz="0.092 0.038 0.12"/><geometry><sphere radius="0.022"/></geometry><material name="eye_blue"/></visual>
    <visual><origin xyz="0.092 -0.038 0.12"/><geometry><sphere radius="0.022"/></geometry><material name="eye_blue"/></visual>
  </link>
  <joint name="HipRoll" type="fixed">
    <parent link="torso"/><child link="Hip"/>
    <origin xyz="2e-05 0 -0.139" rpy="0 0 0"/>
  </joint>
  <!-- the legs: HipRoll (x, +-0.514872), HipPitch (y, +-1.03847), KneePitch (y, +-0.514872) held at StandInit (0) -->
  <link name="Hip">
    <inertial><origin xyz="0 0 0"/><mass value="1.02338"/><inertia ixx="0.00261815" ixy="0" ixz="0" iyy="0.00261815" iyz="0" izz="0.00414469"/></inertial>
    <visual><origin xyz="-0.03 0 -0.04"/><geometry><cylinder radius="0.09" length="0.08"/></geometry><material name="white"/></visual>
  </link>
  <joint name="HipPitch" type="fixed">
    <parent link="Hip"/><child link="Pelvis"/>
    <origin xyz="0 0 -0.079" rpy="0 0 0"/>
  </joint>
  <link name="Pelvis">
    <inertial><origin xyz="0 0 -0.13"/><mass value="2.45917"/><inertia ixx="0.0210874" ixy="0" ixz="0" iyy="0.0210874" iyz="0" izz="0.0122959"/></inertial>
    <visual><origin xyz="-0.03 0 -0.135"/><geometry><cylinder radius="0.1" length="0.27"/></geometry><material name="white"/></visual>
  </link>
  <joint name="KneePitch" type="fixed">
    <parent link="Pelvis"/><child link="Tibia"/>
    <origin xyz="0 0 -0.268" rpy="0 0 0"/>
  </joint>
  <link name="Tibia">
    <inertial><origin xyz="0 0 -0.2"/><mass value="16.3423"/><inertia ixx="0.28595" ixy="0" ixz="0" iyy="0.28595" iyz="0" izz="0.3268"/></inertial>
    <visual><origin xyz="-0.03 0 -0.06"/><geometry><cylinder radius="0.13" length="0.12"/></geometry><material name="white"/></visual>
    <visual><origin xyz="-0.03 0 -0.18"/><geometry><cylinder radius="0.18" length="0.12"/></geometry><material name="white"/></visual>
    <visual><origin xyz="-0.03 0 -0.284"/><geometry><cylinder radius="0.23" length="0.1"/></geometry><material name="white"/></visual>
  </link>

  <!-- ===== left arm ===== -->
  <joint name="LShoulderPitch" type="revolute">
    <parent link="torso"/><child link="LShoulder"/>
    <origin xyz="-0.057 0.14974 0.08682" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="7.33998" effort="5.428"/>
  </joint>
  <link name="LShoulder">
    <inertial><origin xyz="0 0 0"/><mass value="0.3125"/><inertia ixx="0.0003125" ixy="0" ixz="0" iyy="0.0003125" iyz="0" izz="0.0003125"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.05"/></geometry><material name="white"/></visual>
  </link>
  <joint name="LShoulderRoll" type="revolute">
    <parent link="LShoulder"/><child link="LBicep"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0.00872665" upper="1.56207" velocity="9.22756" effort="2.666"/>
  </joint>
  <link name="LBicep">
    <inertial><origin xyz="0.095 0.0075 0"/><mass value="0.50527"/><inertia ixx="0.000364805" ixy="0" ixz="0" iyy="0.00112978" iyz="0" izz="0.00112978"/></inertial>
    <visual><origin xyz="0.095 0.0075 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.038" length="0.15"/></geometry><material name="arm_grey"/></visual>
  </link>
  <joint name="LElbowYaw" type="revolute">
    <parent link="LBicep"/><child link="LElbow"/>
    <origin xyz="0.1812 0.015 0.00013" rpy="0 -0.157079 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="7.33998" effort="5.428"/>
  </joint>
  <link name="LElbow">
    <inertial><origin xyz="0 0 0"/><mass value="0.27495"/><inertia ixx="0.000142534" ixy="0" ixz="0" iyy="0.000142534" iyz="0" izz="0.000142534"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.036"/></geometry><material name="joint_grey"/></visual>
  </link>
  <joint name="LElbowRoll" type="revolute">
    <parent link="LElbow"/><child link="LForeArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.56207" upper="-0.00872665" velocity="9.22756" effort="2.666"/>
  </joint>
  <link name="LForeArm">
    <inertial><origin xyz="0.075 0 0"/><mass value="0.16579"/><inertia ixx="7.96621e-05" ixy="0" ixz="0" iyy="0.000207003" iyz="0" izz="0.000207003"/></inertial>
    <visual><origin xyz="0.075 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.031" length="0.11"/></geometry><material name="arm_grey"/></visual>
  </link>
  <joint name="LWristYaw" type="revolute">
    <parent link="LForeArm"/><child link="l_wrist"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.82387" upper="1.82387" velocity="17.3835" effort="0.2014"/>
  </joint>
  <link name="l_wrist">
    <inertial><origin xyz="0.03 0 0"/><mass value="0.27555"/><inertia ixx="8.75331e-05" ixy="0" ixz="0" iyy="0.000184527" iyz="0" izz="0.000128039"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.027" length="0.02"/></geometry><material name="joint_grey"/></visual>
    <visual><origin xyz="0.04 0 0"/><geometry><box size="0.06 0.026 0.056"/></geometry><material name="white"/></visual>
  </link>
  <!-- LHand: one finger hinge; its angle is NAOqi's opening fraction (1 rad per unit);
       the fingers' box sits turned -1 rad about z in the link: closed (0.02) curls it
       towards the palm, open (0.98) leaves it nearly straight -->
  <joint name="LHand" type="revolute">
    <parent link="l_wrist"/><child link="l_gripper"/>
    <origin xyz="0.025 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0.02" upper="0.98" velocity="12.56" effort="0.144"/>
  </joint>
  <link name="l_gripper">
    <inertial><origin xyz="0.0351196 -0.0546956 0"/><mass value="0.01"/><inertia ixx="2.29667e-06" ixy="0" ixz="0" iyy="4.16667e-06" iyz="0" izz="2.29667e-06"/></inertial>
    <visual><origin xyz="0.0351196 -0.0546956 0" rpy="0 0 -1"/><geometry><box size="0.05 0.016 0.05"/></geometry><material name="arm_grey"/></visual>
  </link>

  <!-- ===== right arm ===== -->
  <joint name="RShoulderPitch" type="revolute">
    <parent link="torso"/><child link="RShoulder"/>
    <origin xyz="-0.057 -0.14974 0.08682" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="7.33998" effort="5.428"/>
  </joint>
  <link name="RShoulder">
    <inertial><origin xyz="0 0 0"/><mass value="0.3125"/><inertia ixx="0.0003125" ixy="0" ixz="0" iyy="0.0003125" iyz="0" izz="0.0003125"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.05"/></geometry><material name="white"/></visual>
  </link>
  <joint name="RShoulderRoll" type="revolute">
    <parent link="RShoulder"/><child link="RBicep"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.56207" upper="-0.00872665" velocity="9.22756" effort="2.666"/>
  </joint>
  <link name="RBicep">
    <inertial><origin xyz="0.095 -0.0075 0"/><mass value="0.50527"/><inertia ixx="0.000364805" ixy="0" ixz="0" iyy="0.00112978" iyz="0" izz="0.00112978"/></inertial>
    <visual><origin xyz="0.095 -0.0075 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.038" length="0.15"/></geometry><material name="arm_grey"/></visual>
  </link>
  <joint name="RElbowYaw" type="revolute">
    <parent link="RBicep"/><child link="RElbow"/>
    <origin xyz="0.1812 -0.015 0.00013" rpy="0 -0.157079 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="7.33998" effort="5.428"/>
  </joint>
  <link name="RElbow">
    <inertial><origin xyz="0 0 0"/><mass value="0.27495"/><inertia ixx="0.000142534" ixy="0" ixz="0" iyy="0.000142534" iyz="0" izz="0.000142534"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.036"/></geometry><material name="joint_grey"/></visual>
  </link>
  <joint name="RElbowRoll" type="revolute">
    <parent link="RElbow"/><child link="RForeArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0.00872665" upper="1.56207" velocity="9.22756" effort="2.666"/>
  </joint>
  <link name="RForeArm">
    <inertial><origin xyz="0.075 0 0"/><mass value="0.16579"/><inertia ixx="7.96621e-05" ixy="0" ixz="0" iyy="0.000207003" iyz="0" izz="0.000207003"/></inertial>
    <visual><origin xyz="0.075 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.031" length="0.11"/></geometry><material name="arm_grey"/></visual>
  </link>
  <joint name="RWristYaw" type="revolute">
    <parent link="RForeArm"/><child link="r_wrist"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.82387" upper="1.82387" velocity="17.3835" effort="0.2014"/>
  </joint>
  <link name="r_wrist">
    <inertial><origin xyz="0.03 0 0"/><mass value="0.27555"/><inertia ixx="8.75331e-05" ixy="0" ixz="0" iyy="0.000184527" iyz="0" izz="0.000128039"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.027" length="0.02"/></geometry><material name="joint_grey"/></visual>
    <visual><origin xyz="0.04 0 0"/><geometry><box size="0.06 0.026 0.056"/></geometry><material name="white"/></visual>
  </link>
  <!-- RHand: one finger hinge; its angle is NAOqi's opening fraction (1 rad per unit);
       the fingers' box sits turned 1 rad about z in the link: closed (0.02) curls it
       towards the palm, open (0.98) leaves it nearly straight -->
  <joint name="RHand" type="revolute">
    <parent link="r_wrist"/><child link="r_gripper"/>
    <origin xyz="0.025 0 0" rpy="0 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="0.02" upper="0.98" velocity="12.56" effort="0.144"/>
  </joint>
  <link name="r_gripper">
    <inertial><origin xyz="0.0351196 0.0546956 0"/><mass value="0.01"/><inertia ixx="2.29667e-06" ixy="0" ixz="0" iyy="4.16667e-06" iyz="0" izz="2.29667e-06"/></inertial>
    <visual><origin xyz="0.0351196 0.0546956 0" rpy="0 0 1"/><geometry><box size="0.05 0.016 0.05"/></geometry><material name="arm_grey"/></visual>
  </link>
</robot>
