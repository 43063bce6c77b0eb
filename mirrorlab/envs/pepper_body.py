"""SoftBank Robotics' Pepper's body: both arms, 12 joints (the env is :mod:`mirrorlab.envs.pepper`).

The numbers below are Pepper's own: joint names and order, limits, max
speeds and the named postures come from Aldebaran/SoftBank's documentation
(NAOqi and the Apache-2.0 Pepper URDF), as summarised in the course's
reference notes on Pepper; the hurray pose is the thesis's (Ekstedt 2018).
The model file ``assets/pepper.urdf`` is mirrorlab's own, from simple shapes.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs.actuators import IncrementalAngleActuator
from mirrorlab.envs.body import AgentSpec, Camera, Physics

# NAOqi's joint order (the chains "LArm" then "RArm"): the one order for the
# state, the action and the target. (The thesis code listed its actions from
# ShoulderRoll while its states came in this order: a mismatch not repeated.)
ARM = ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll", "WristYaw", "Hand")
JOINTS = tuple("L" + j for j in ARM) + tuple("R" + j for j in ARM)

# (low, high) in radians; the Hand joints in NAOqi's unit (fraction open).
# Source: the Pepper URDF's <limit> tags (= NAOqi's; Table 1 of the thesis
# gives the same ranges in degrees: +-119.5, 0.5 .. 89.5, +-104.5).
_SHOULDER_PITCH = (-2.08567, 2.08567)
_ELBOW_YAW = (-2.08567, 2.08567)
_WRIST_YAW = (-1.82387, 1.82387)
_HAND = (0.02, 0.98)
_POSITIVE_ROLL = (0.00872665, 1.56207)
_NEGATIVE_ROLL = (-1.56207, -0.00872665)
JOINT_RANGES = (
    _SHOULDER_PITCH, _POSITIVE_ROLL, _ELBOW_YAW, _NEGATIVE_ROLL, _WRIST_YAW, _HAND,  # left
    _SHOULDER_PITCH, _NEGATIVE_ROLL, _ELBOW_YAW, _POSITIVE_ROLL, _WRIST_YAW, _HAND,  # right
)

# rad/s (the URDF's velocity limits, = NAOqi's max joint speeds), per arm
_ARM_MAX_SPEEDS = (7.33998, 9.22756, 7.33998, 9.22756, 17.3835, 12.56)
MAX_SPEEDS = _ARM_MAX_SPEEDS * 2

# ALRobotPosture's "StandInit" (= "Stand"), arms only; the model file holds
# the head and legs there (HeadPitch -0.2117, legs 0; HeadYaw 0 for -0.0077)
STAND_INIT = (
    1.5800, 0.1166, -1.2180, -0.5185, -0.0307, 0.5896,  # left
    1.5800, -0.1150, 1.2257, 0.5185, 0.0276, 0.5888,  # right
)

# The thesis's static "hurray" target (arms raised), in the arm-chain order
# above: ShoulderRoll second, where the joint limits put it (a negative
# ShoulderRoll is impossible on the left arm). Its hand values, 0.0199 and
# 0.01999, were sensor readings a hair under the Hand limit 0.02: HURRAY
# holds them clipped into the limits.
HURRAY_THESIS = (
    -0.38450, 0.81796, -0.99049, -1.18418, -1.3949, 0.0199,  # left
    -0.90522, -1.03321, -0.05766, 0.84596, 1.39495, 0.01999,  # right
)
HURRAY = tuple(float(np.clip(q, lo, hi)) for q, (lo, hi) in zip(HURRAY_THESIS, JOINT_RANGES))

PEPPER = AgentSpec(
    name="pepper",
    model="pepper.urdf",
    joints=JOINTS,
    joint_ranges=JOINT_RANGES,
    # elbows (the forearm's frame sits on the elbow) and wrists: for pictures
    # only, the state and the potential are joint angles
    key_points=("LForeArm", "l_wrist", "RForeArm", "r_wrist"),
    features="joint_angles",
    actuator=IncrementalAngleActuator(max_speeds=MAX_SPEEDS, step_fraction=0.05, speed_fraction=0.1),
    # a frame is 0.05 s, the thesis's sleep after each changeAngles; no
    # gravity: the robot's motion controller holds any commanded pose, and a
    # simulated arm sagging under its effort limits would only add a tracking
    # error the real robot does not show
    physics=Physics(timestep=0.01, frame_skip=5, gravity=0.0),
    # frontal, at chest height, framing the reach of both arms (0.4 m from the
    # shoulders); the robot faces +x, so its left arm is on the picture's right
    camera=Camera(eye=(2.4, 0.0, 0.05), target=(0.0, 0.0, 0.05), fov=29.0),
    start_pose=STAND_INIT,
    start_noise=0.0,
    max_joint_speed=max(MAX_SPEEDS),  # no joint exceeds its own max speed
    # the largest |limit| is 2.08567; pybullet's joint limits give by micro-radians
    feature_bound=2.1,
    named_poses={"hurray": HURRAY},
)


def pepper_body(speed_fraction: float | None = None, step_fraction: float | None = None,
                base: AgentSpec = PEPPER) -> AgentSpec:
    """Pepper (``base``) with its joints moved at ``speed_fraction`` of their max speeds and by at most ``step_fraction`` of
    their ranges in a frame (None: the thesis's 0.1 and 0.05, what Table 6 uses). The real robot's speeds, for a
    dance, are ``speed_fraction=1``: at the thesis's 10 % the joints move 0.73-0.92 rad/s, and the 5 % step caps the
    rolls at 1.55 rad/s, where a dance asks several rad/s. Each fraction is in (0, 1]; another is a one-line error."""
    for name, value in (("speed_fraction", speed_fraction), ("step_fraction", step_fraction)):
        if value is not None and not (isinstance(value, (int, float)) and 0 < value <= 1):
            raise MirrorlabError(f"Pepper's {name} {value!r} is outside (0, 1]: give a fraction of the joints' "
                                 f"{'max speeds' if name == 'speed_fraction' else 'ranges'}, 1 at most")
    if speed_fraction is None and step_fraction is None:
        return base
    actuator = dataclasses.replace(base.actuator, **{k: float(v) for k, v in
                                                       (("speed_fraction", speed_fraction), ("step_fraction", step_fraction))
                                                       if v is not None})
    return dataclasses.replace(base, actuator=actuator)
