"""The dance's measures: a whole trajectory against its targets (pure functions of arrays).

Shapes: T frames; joint angles (T, n) in radians; key points (T, K, 3) in metres (the agents' frame). Every mean
is over all frames given and all joints or points given. A frame's distance (:func:`frame_distances`) is the
mirror env's potential D, and the threshold 0.1 is the pose evaluation's. :func:`signed_lag`, unlike the
moving-target protocol's :func:`mirrorlab.evaluation.tracking.lag`, also tries negative shifts (an agent ahead
of its target) and uses every frame.
"""
from __future__ import annotations

import numpy as np

from mirrorlab.core.errors import MirrorlabError

THRESHOLD = 0.1
"""the pose evaluation's threshold on the potential (rad for Pepper, m for the humanoid)"""


def _pair(a, b, what: str) -> tuple[np.ndarray, np.ndarray]:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape or a.ndim < 2 or len(a) == 0:
        raise MirrorlabError(f"{what}: the agent's {a.shape} and the target's {b.shape} differ or are empty: "
                             f"give two arrays of the same shape, frames first")
    return a, b


def joint_error(q, target, joints=None) -> float:
    """Mean absolute joint error (rad) between angles ``q`` and ``target`` (T, n), over the columns
    ``joints`` (a bool mask or indices; default all)."""
    q, target = _pair(q, target, "joint error")
    if joints is not None:
        q, target = q[:, joints], target[:, joints]
    return float(np.mean(np.abs(q - target)))


def position_error_mm(points, target) -> float:
    """Mean Euclidean distance (mm) between key points ``points`` and ``target`` (T, K, 3) in metres."""
    points, target = _pair(points, target, "position error")
    return float(np.mean(np.linalg.norm(points - target, axis=-1)) * 1000.0)


def frame_distances(features, target) -> np.ndarray:
    """Per-frame Euclidean distance (T,) between pose features (T, ...) and their targets (the potential D)."""
    features, target = _pair(features, target, "frame distances")
    return np.linalg.norm((features - target).reshape(len(features), -1), axis=1)


def fraction_within(distances, threshold: float = THRESHOLD) -> float:
    """The fraction of frames whose distance (T,) is at most ``threshold``."""
    d = np.asarray(distances, dtype=np.float64)
    if d.size == 0:
        raise MirrorlabError("fraction within: no frames: give at least one frame's distance")
    return float(np.mean(d <= threshold))


def signed_lag(points, target, max_lag: int = 10) -> int:
    """The shift k in [-max_lag, max_lag] (frames) minimising the mean distance between
    ``points[t]`` and ``target[t - k]`` over the frames where both exist (positive: the agent is late).

    ``points`` and ``target`` are (T, ...) arrays of the same shape (key points
    or joint angles); a frame's distance is the Euclidean norm over all its
    numbers. Shifts that leave fewer than half the frames are not tried; a tie
    goes to the smallest abs(k).
    """
    points, target = _pair(points, target, "signed lag")
    n = len(points)
    a, b = points.reshape(n, -1), target.reshape(n, -1)
    best, best_k = np.inf, 0
    for k in sorted(range(-max_lag, max_lag + 1), key=abs):
        if n - abs(k) < max(1, n // 2):
            continue
        d = a[k:] - b[:n - k] if k >= 0 else a[:n + k] - b[-k:]
        mean = float(np.mean(np.linalg.norm(d, axis=1)))
        if mean < best - 1e-12:
            best, best_k = mean, k
    return best_k


def behind(sequence, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(late, target): a tracker exactly ``k`` frames behind ``sequence`` (T, ...), and the frames it is
    scored on. ``late[t] = sequence[t - k]`` for t >= k, paired with ``target = sequence[k:]``: the
    first k frames, where a late tracker has no earlier frame to show, are left out."""
    s = np.asarray(sequence)
    if not 0 < k < len(s):
        raise MirrorlabError(f"behind: {k} frames late on a {len(s)}-frame sequence: give 1 to {len(s) - 1} frames")
    return s[:-k], s[k:]


def summary(q, target_q, points, target_points, features, target_features, joints=None,
            threshold: float = THRESHOLD, max_lag: int = 10, elbows=(0, 2), wrists=(1, 3)) -> dict:
    """The dance's numbers: mean joint error (rad), mean elbow and wrist error (mm), lag (frames,
    from the key points) and the fraction of frames within ``threshold`` of the target features.

    ``points``, ``target_points``: (T, 4, 3) elbow, wrist, elbow, wrist;
    ``elbows``, ``wrists``: which of the 4 are which.
    """
    points, target_points = _pair(points, target_points, "summary")
    return {
        "joint_error_rad": round(joint_error(q, target_q, joints), 4),
        "elbow_error_mm": round(position_error_mm(points[:, list(elbows)], target_points[:, list(elbows)]), 1),
        "wrist_error_mm": round(position_error_mm(points[:, list(wrists)], target_points[:, list(wrists)]), 1),
        "lag_frames": signed_lag(points, target_points, max_lag),
        "within_threshold": round(fraction_within(frame_distances(features, target_features), threshold), 4),
    }
