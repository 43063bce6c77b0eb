"""The human's arms: DeepMimic's skeleton (``pybullet_data/humanoid/humanoid.urdf``), its frame and lengths.

The skeleton's frame: x forward, y up, z to the character's right. At rest (all
rotations identity) the arms hang along -y; the elbow is a hinge about the
upper arm's local z, and a positive angle (0 to 3.14) bends the forearm
forward. At the model's own scale the upper arm is 1.099152 and the forearm
1.035788 long; pybullet's DeepMimic loads it at ``globalScaling=0.25``
(:data:`CLIP_SCALE`), a 0.27 m upper arm.

Only the arms are read: the agents have fixed torsos, so the arms are taken in
the chest's frame (:class:`ArmPose`) and the root, chest and neck are dropped.
In the agents' frame (x forward, y to the body's left, z up) a skeleton vector
``v`` is ``(v_x, -v_z, v_y)``: :data:`SKELETON_TO_AGENT`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mirrorlab.human.quaternions import matrix_to_quat, quat_normalize, quat_to_matrix

HUMAN_UPPER_ARM = 1.099152
"""shoulder to elbow at the skeleton's own scale (humanoid.urdf's elbow joint origin)"""
HUMAN_FOREARM = 1.035788
"""elbow to wrist at the skeleton's own scale (humanoid.urdf's wrist joint origin)"""
CLIP_SCALE = 0.25
"""the scale pybullet's DeepMimic loads humanoid.urdf at (a 0.27 m upper arm, 0.26 m forearm)"""
HANG = np.array([0.0, -1.0, 0.0])
"""the skeleton's arm direction at rest (its own frame: x forward, y up, z right)"""
SKELETON_TO_AGENT = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""rotation from the skeleton's frame (x forward, y up, z right) to the agents' (x forward, y left, z up):
``agent = SKELETON_TO_AGENT @ skeleton``, i.e. (x, y, z) -> (x, -z, y), a quarter turn about x"""
SIDES = ("right", "left")
"""the arms, in the order :meth:`ArmPose.key_points` gives them"""


@dataclass(frozen=True)
class ArmPose:
    """The human's two arms over T frames, in the chest's frame (the skeleton's axes).

    ``*_shoulder``: (T, 4) unit quaternions (w, x, y, z), the upper arm's
    rotation from hanging; ``*_elbow``: (T,) elbow angles in radians (0:
    straight, + bends the forearm forward); ``times``: (T,) seconds.
    """

    right_shoulder: np.ndarray
    right_elbow: np.ndarray
    left_shoulder: np.ndarray
    left_elbow: np.ndarray
    times: np.ndarray

    def __len__(self) -> int:
        return len(self.times)

    def shoulder(self, side: str) -> np.ndarray:
        return self.right_shoulder if side == "right" else self.left_shoulder

    def elbow(self, side: str) -> np.ndarray:
        return self.right_elbow if side == "right" else self.left_elbow

    def directions(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        """(upper-arm, forearm) unit directions (T, 3) of arm ``side`` in the skeleton's frame."""
        r = quat_to_matrix(self.shoulder(side))
        e = self.elbow(side)
        forearm_local = np.stack([np.sin(e), -np.cos(e), np.zeros_like(e)], -1)
        return r @ HANG, np.einsum("tij,tj->ti", r, forearm_local)

    def key_points(self, scale: float = CLIP_SCALE) -> np.ndarray:
        """Elbows and wrists relative to their own shoulders, (T, 4, 3) metres in the skeleton's frame:
        right elbow, right wrist, left elbow, left wrist, the skeleton scaled by ``scale``."""
        out = []
        for side in SIDES:
            d, f = self.directions(side)
            elbow = scale * HUMAN_UPPER_ARM * d
            out += [elbow, elbow + scale * HUMAN_FOREARM * f]
        return np.stack(out, axis=1)


def arm_from_directions(upper: np.ndarray, forearm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The shoulder quaternions (T, 4) and elbow angles (T,) that point an arm's upper arm along
    ``upper`` and its forearm along ``forearm`` (unit vectors (T, 3), the skeleton's frame).

    The inverse of :meth:`ArmPose.directions`: the rotation's columns are the
    upper arm's local axes, -y along ``upper`` and the elbow's hinge (local z)
    along ``upper x forearm`` (normalised), so that the elbow angle
    ``acos(upper . forearm)`` bends the forearm onto ``forearm``. A straight arm
    has no hinge direction: the one nearest the skeleton's z is taken.
    """
    d = quat_normalize(upper)
    f = quat_normalize(forearm)
    n = np.cross(d, f)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    fallback = np.cross(np.cross(d, [0.0, 0.0, 1.0]), d)  # z made perpendicular to d
    fallback = np.where(np.linalg.norm(fallback, axis=-1, keepdims=True) < 1e-9,
                        np.cross(np.cross(d, [1.0, 0.0, 0.0]), d), fallback)
    n = np.where(norm < 1e-12, quat_normalize(fallback), n / np.where(norm < 1e-12, 1, norm))
    y = -d
    x = np.cross(y, n)
    r = np.stack([x, y, n], axis=-1)  # columns: the local axes
    elbow = np.arccos(np.sum(d * f, axis=-1).clip(-1.0, 1.0))
    return matrix_to_quat(r), elbow

