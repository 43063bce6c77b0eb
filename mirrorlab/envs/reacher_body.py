"""The thesis's planar reacher's body: two 0.2 m links hinged about z (the env is :mod:`mirrorlab.envs.reacher`).

A spec with no simulator in it, so that :func:`mirrorlab.envs.get_agent` (and ``import mirrorlab``) reads
it without pybullet.
"""
from __future__ import annotations

import math

from mirrorlab.envs.actuators import ArmatureActuator
from mirrorlab.envs.body import AgentSpec, Camera, Physics

REACHER = AgentSpec(
    name="reacher",
    model="reacher.urdf",
    joints=("shoulder", "elbow"),
    # unlimited hinges: the ranges are what uniform target sampling draws from
    joint_ranges=((-math.pi, math.pi), (-math.pi, math.pi)),
    key_points=("forearm", "hand"),  # the forearm link's frame sits on the elbow
    key_point_axes=(0, 1),
    features="key_points",
    # armature 0.25 kg m^2 (time constant 0.25 s); the thesis's model had 1.0 (1 s):
    # ReacherEnv(armature=1.0) gives that. See the README's decisions for why.
    actuator=ArmatureActuator(scale=2.5, damping=1.0, armature=0.25),
    physics=Physics(timestep=0.0165 / 4, frame_skip=4, gravity=0.0),
    camera=Camera(eye=(0.0, 0.0, 1.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov=52.0),
    start_pose=(0.0, 0.0),
    start_noise=0.01,
    # no speed exceeds torque / damping = 2.5 rad/s by much; 10 leaves room
    max_joint_speed=10.0,
    feature_bound=0.5,  # the arm reaches 0.4 m
)
