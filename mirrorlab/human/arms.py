"""The agents' arms as retargeting sees them: rotations, each arm's geometry, and its forward kinematics.

Both retargeting modules build on these (:mod:`mirrorlab.human.torso_retarget` for the torso,
:mod:`mirrorlab.human.pepper_retarget` for Pepper), so they live apart from either. Units: metres, radians; the
agents' frame (x forward, y to the body's left, z up).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def rot_x(a) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(a) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(a) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


@dataclass(frozen=True)
class ArmGeometry:
    """One agent arm's kinematics as retargeting needs them (the agents' frame, metres).

    ``shoulder``: the shoulder joints' common point; ``upper``: shoulder to
    elbow; ``forearm``: elbow to wrist (the key points' frames). The numbers are
    the model files' (``assets/humanoid.urdf``, ``assets/pepper.urdf``); a
    test holds them to pybullet's forward kinematics.
    """

    shoulder: tuple[float, float, float]
    upper: float
    forearm: float


# Pepper's bicep -> elbow offset (LElbowYaw's origin; y negated on the right) and
# the elbow frame's tilt (that origin's rpy pitch, -0.157079 rad): the model file's
PEPPER_ELBOW_OFFSET = (0.1812, 0.015, 0.00013)
PEPPER_ELBOW_TILT = 0.157079
PEPPER_FOREARM = 0.15
"""elbow roll axis to the wrist yaw joint (LWristYaw's origin)"""

GEOMETRY = {
    "humanoid": {"right": ArmGeometry((0.0, -0.17, 0.0), 0.28, 0.25),
                 "left": ArmGeometry((0.0, 0.17, 0.0), 0.28, 0.25)},
    "pepper": {side: ArmGeometry((-0.057, sign * 0.14974, 0.08682),
                                 float(np.linalg.norm(PEPPER_ELBOW_OFFSET)), PEPPER_FOREARM)
               for side, sign in (("left", 1.0), ("right", -1.0))},
}
"""agent -> arm side -> its :class:`ArmGeometry`"""

KEY_POINT_SIDES = {"humanoid": ("right", "right", "left", "left"), "pepper": ("left", "left", "right", "right")}
"""the side of each of the agent's 4 key points (elbow, wrist, elbow, wrist), in its key-point order"""


def _wrap(a: np.ndarray) -> np.ndarray:
    """Angles into (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def humanoid_fk(q: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray]:
    """(elbow, wrist) positions (T, 3) of the humanoid torso's arm ``side`` at angles ``q`` (T, 3):
    shoulder pitch, roll and elbow (radians), the agents' frame.

    The model file's chain: pitch about -y, then roll about -x (right) or +x
    (left), then the elbow about -y; at zero the arm hangs along -z.
    """
    g = GEOMETRY["humanoid"][side]
    sign = 1.0 if side == "left" else -1.0
    r = rot_y(-q[:, 0]) @ rot_x(sign * q[:, 1])
    down = np.array([0.0, 0.0, -1.0])
    elbow = np.asarray(g.shoulder) + g.upper * (r @ down)
    wrist = elbow + g.forearm * np.einsum("tij,tj->ti", r @ rot_y(-q[:, 2]), np.broadcast_to(down, (len(q), 3)))
    return elbow, wrist


def pepper_fk(q: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray]:
    """(elbow, wrist) positions (T, 3) of Pepper's arm ``side`` at angles ``q`` (T, 4 or more):
    ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll (radians), in the torso's frame.

    The model file's chain: pitch about y, roll about z (the bicep), the elbow
    at ``PEPPER_ELBOW_OFFSET`` in the bicep's frame, its frame pitched by
    ``-PEPPER_ELBOW_TILT``, then ElbowYaw about x and ElbowRoll about z; the
    wrist 0.15 m along the forearm's x. At zero the arm points forward (+x).
    """
    g = GEOMETRY["pepper"][side]
    sign = 1.0 if side == "left" else -1.0
    offset = np.array([PEPPER_ELBOW_OFFSET[0], sign * PEPPER_ELBOW_OFFSET[1], PEPPER_ELBOW_OFFSET[2]])
    b = rot_y(q[:, 0]) @ rot_z(q[:, 1])
    elbow = np.asarray(g.shoulder) + b @ offset
    f = b @ rot_y(np.full(len(q), -PEPPER_ELBOW_TILT)) @ rot_x(q[:, 2]) @ rot_z(q[:, 3])
    return elbow, elbow + PEPPER_FOREARM * f[:, :, 0]
