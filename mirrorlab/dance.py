"""The dance's measures that need no policy: a clip's demands on a body, and the baselines.

- :func:`body_key_points`: an agent's elbows and wrists at given joint angles,
  by pybullet's forward kinematics on the agent's own model (its mirror world);
- :func:`retarget_loss`: how far a body at its retargeted targets is from the
  human's elbows and wrists (moved onto its shoulders, at its lengths):
  what even a perfect tracker of the targets misses;
- :func:`behind_baseline`: a tracker exactly k frames behind the targets, on
  the agent's own body;
- :func:`human_behind_baseline`: the same for the human itself at the clip's
  own scale (pybullet's 0.25), wrists relative to the shoulders;
- :func:`demands`: per joint, how often the clip asks for more than the limits
  and how fast it asks a joint to move.
"""
from __future__ import annotations

import numpy as np

from mirrorlab import motion, tracking


def body_key_points(agent: str, q: np.ndarray) -> np.ndarray:
    """The agent's key points (T, 4, 3), metres, at joint angles ``q`` (T, n_joints), by pybullet's
    forward kinematics of its model (elbow, wrist, elbow, wrist in its key-point order)."""
    from mirrorlab.envs import get_agent
    from mirrorlab.envs.world import PybulletWorld

    world = PybulletWorld(get_agent(agent))
    try:
        out = []
        for pose in np.asarray(q, dtype=np.float64):
            world.set_pose(pose)
            out.append(world.key_points())
        return np.array(out)
    finally:
        world.close()


def features(agent: str, q: np.ndarray, key_points: np.ndarray) -> np.ndarray:
    """The agent's pose features per frame (T, feature_dim): what its potential is measured on
    (joint angles for Pepper, the key points' coordinates for the humanoid torso)."""
    from mirrorlab.envs import get_agent

    if get_agent(agent).features == "joint_angles":
        return np.asarray(q, dtype=np.float64)
    return np.asarray(key_points).reshape(len(key_points), -1)


def retarget_loss(r: motion.Retargeted, body: np.ndarray | None = None) -> dict:
    """Mean elbow and wrist distance (mm) between the body at its targets and the human's key points
    (``r.key_points``); ``body``: the body's key points at ``r.q`` if already computed."""
    body = body_key_points(r.agent, r.q) if body is None else body
    return {"elbow_mm": round(tracking.position_error_mm(body[:, [0, 2]], r.key_points[:, [0, 2]]), 1),
            "wrist_mm": round(tracking.position_error_mm(body[:, [1, 3]], r.key_points[:, [1, 3]]), 1)}


def behind_baseline(r: motion.Retargeted, k: int = 1, body: np.ndarray | None = None,
                    threshold: float = tracking.THRESHOLD) -> dict:
    """A tracker exactly ``k`` frames behind the targets ``r.q``, scored on the agent's own body.

    Its pose at frame t is the target of frame t - k (frames k.. are scored).
    Returns the mean joint error over the joints the clip drives (rad), the
    mean elbow and wrist error against the body at the targets (mm), the same
    against the human's key points (``*_vs_human_mm``, which adds the
    retargeting's own loss), and the fraction of frames whose potential
    (the agent's features' distance) is within ``threshold``.
    """
    body = body_key_points(r.agent, r.q) if body is None else body
    late_q, target_q = tracking.behind(r.q, k)
    late, target = tracking.behind(body, k)
    human = r.key_points[k:]
    f_late, f_target = features(r.agent, late_q, late), features(r.agent, target_q, target)
    return {
        "joint_error_rad": round(tracking.joint_error(late_q, target_q, r.driven), 4),
        "elbow_mm": round(tracking.position_error_mm(late[:, [0, 2]], target[:, [0, 2]]), 1),
        "wrist_mm": round(tracking.position_error_mm(late[:, [1, 3]], target[:, [1, 3]]), 1),
        "elbow_vs_human_mm": round(tracking.position_error_mm(late[:, [0, 2]], human[:, [0, 2]]), 1),
        "wrist_vs_human_mm": round(tracking.position_error_mm(late[:, [1, 3]], human[:, [1, 3]]), 1),
        "within_threshold": round(tracking.fraction_within(tracking.frame_distances(f_late, f_target), threshold), 4),
    }


def human_behind_baseline(clip: motion.Clip, k: int = 1, scale: float = motion.CLIP_SCALE) -> dict:
    """The human itself k key frames behind, at the clip's own frame rate and ``scale``: mean elbow and
    wrist error (mm), each relative to its shoulder (the skeleton's chest frame)."""
    points = clip.arms().key_points(scale)
    late, target = tracking.behind(points, k)
    return {"elbow_mm": round(tracking.position_error_mm(late[:, [0, 2]], target[:, [0, 2]]), 1),
            "wrist_mm": round(tracking.position_error_mm(late[:, [1, 3]], target[:, [1, 3]]), 1)}


def demands(r: motion.Retargeted, joints: tuple[str, ...]) -> dict:
    """Per driven joint: the fraction of frames the clip asks for an angle outside the limits, and the
    95th percentile and largest change of the clip's (unclamped) angle from one frame to the next (rad)."""
    step = np.abs(motion._wrap(np.diff(r.raw, axis=0)))  # a pitch past +-pi wraps: the shorter way round
    out = {}
    for j in np.flatnonzero(r.driven):
        out[joints[j]] = {"outside_limits": round(float(r.clamped[:, j].mean()), 4),
                          "step_p95_rad": round(float(np.percentile(step[:, j], 95)), 4),
                          "step_max_rad": round(float(step[:, j].max()), 4)}
    return out
