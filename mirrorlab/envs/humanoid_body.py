"""The thesis's humanoid upper torso's body: two arms of 3 joints each (the env is :mod:`mirrorlab.envs.humanoid`).

A spec with no simulator in it, so that :func:`mirrorlab.envs.get_agent` (and ``import mirrorlab``) reads
it without pybullet.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from mirrorlab.core.errors import unknown_name
from mirrorlab.envs.actuators import TorqueActuator
from mirrorlab.envs.body import AgentSpec, Camera, Physics

# Human-like ranges in radians, the same for both arms (the URDF mirrors the
# axes, so equal angles give mirror-image arms). Each contains the
# zero-action rest of a hanging arm (all zeros) with room on both sides, so
# gravity never lays a joint on a stop:
SHOULDER_PITCH = (-0.8, 2.4)  # flexion: -46 deg (arm back) to 137 deg (forward and up)
SHOULDER_ROLL = (-0.4, 2.2)   # abduction: -23 deg (across the chest) to 126 deg (out and up)
ELBOW = (-0.3, 2.4)           # flexion: -17 deg (beyond straight) to 137 deg (bent)

HUMANOID = AgentSpec(
    name="humanoid",
    model="humanoid.urdf",
    # the thesis code's order: right arm, then left
    joints=(
        "right_shoulder_pitch", "right_shoulder_roll", "right_elbow",
        "left_shoulder_pitch", "left_shoulder_roll", "left_elbow",
    ),
    joint_ranges=(SHOULDER_PITCH, SHOULDER_ROLL, ELBOW) * 2,
    # the forearm links' frames sit on the elbows, the hand links' at the hands'
    # centres; the same right-then-left order as the joints (the thesis code
    # listed the left arm's key points first)
    key_points=("right_forearm", "right_hand", "left_forearm", "left_hand"),
    key_point_axes=(0, 1, 2),
    features="key_points",
    # 16 N m is twice the largest gravity torque on a shoulder (8.1 N m, the arm
    # stretched horizontally) and seven times the elbow's (2.2 N m), so full
    # torque lifts an arm out of any pose; free speed 16 / 4 = 4 rad/s. The
    # damping is explicit (one step late), which is stable while
    # b dt / (smallest effective joint inertia) < 2: 4 N m s/rad keeps that
    # under 1 (see the URDF's shoulder rotor).
    actuator=TorqueActuator(scale=16.0, damping=4.0),
    physics=Physics(timestep=0.0165 / 4, frame_skip=4, gravity=9.81),
    # from the front (+x); a 50 deg view 1.8 m away keeps arms stretched
    # sideways (0.75 m out) or towards the camera inside the picture
    camera=Camera(eye=(1.8, 0.0, -0.02), target=(0.0, 0.0, -0.02), up=(0.0, 0.0, 1.0), fov=50.0),
    # the middle of every range: arms half raised forward and out, elbows bent
    start_pose=tuple(float(np.mean(r)) for r in (SHOULDER_PITCH, SHOULDER_ROLL, ELBOW)) * 2,
    start_noise=0.1,
    # measured under random actions: below 9 rad/s (an arm falling with gravity and full torque)
    max_joint_speed=20.0,
    feature_bound=1.0,  # key points lie within 0.17 + 0.53 m of the torso's centre
)

HUMANOID_DANCE = dataclasses.replace(HUMANOID, actuator=TorqueActuator(scale=64.0, damping=4.0), max_joint_speed=40.0)
"""The torso with motors for a human dance at 1x (``body="dance"``): 64 N m at full action, four times the
thesis's 16, with the same damping (4 N m s/rad), so a free joint runs at 64 / 4 = 16 rad/s against the thesis's
4. A dance clip swings the upper arm at 5.3 rad/s on average (95th percentile 9.5), faster than 4 rad/s on 99 %
of frames; 16 rad/s keeps up. The same arms, limits, masses and camera; the observation's joint speeds are
bounded at 40 rad/s. The tables use the thesis's body; a result on this one is always named so."""

BODIES = {"thesis": HUMANOID, "dance": HUMANOID_DANCE}
"""the torso's bodies by name: the thesis's (the tables') and the dance's"""


def humanoid_body(body: str = "thesis"):
    """The torso's :class:`AgentSpec` called ``body`` ("thesis" or "dance"); another name is a one-line error."""
    if body not in BODIES:
        raise unknown_name("humanoid body", body, BODIES)
    return BODIES[body]
