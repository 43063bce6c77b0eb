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
- :func:`score`: the dance's measures of a body's path against its targets
  (:func:`follow` scores a policy with it, :mod:`mirrorlab.dance.ceiling` a controller).
"""
from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import cv2
import numpy as np
import torch
from PIL import Image

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.core.paths import DATA
from mirrorlab.dance import measures
from mirrorlab.envs import get_agent
from mirrorlab.envs.humanoid_body import humanoid_body
from mirrorlab.envs.poses import PoseSet
from mirrorlab.envs.sequences import SequenceSet
from mirrorlab.envs.world import PybulletWorld
from mirrorlab.evaluation.lead import Lead
from mirrorlab.evaluation.still import evaluate_poses
from mirrorlab.evaluation.tracking import evaluate_moving
from mirrorlab.human import arms, clips, motion, skeleton
from mirrorlab.human.render import HumanInMirror, human_picture


def body_key_points(agent: str, q: np.ndarray) -> np.ndarray:
    """The agent's key points (T, 4, 3), metres, at joint angles ``q`` (T, n_joints), by pybullet's
    forward kinematics of its model (elbow, wrist, elbow, wrist in its key-point order)."""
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
    if get_agent(agent).features == "joint_angles":
        return np.asarray(q, dtype=np.float64)
    return np.asarray(key_points).reshape(len(key_points), -1)


def retarget_loss(r: motion.Retargeted, body: np.ndarray | None = None) -> dict:
    """Mean elbow and wrist distance (mm) between the body at its targets and the human's key points
    (``r.key_points``); ``body``: the body's key points at ``r.q`` if already computed."""
    body = body_key_points(r.agent, r.q) if body is None else body
    return {"elbow_mm": round(measures.position_error_mm(body[:, [0, 2]], r.key_points[:, [0, 2]]), 1),
            "wrist_mm": round(measures.position_error_mm(body[:, [1, 3]], r.key_points[:, [1, 3]]), 1)}


def behind_baseline(r: motion.Retargeted, k: int = 1, body: np.ndarray | None = None,
                    threshold: float = measures.THRESHOLD, start: int | None = None) -> dict:
    """A tracker exactly ``k`` frames behind the targets ``r.q``, scored on the agent's own body.

    Its pose at frame t is the target of frame t - k; frames ``start``.. are scored (default k, the
    first frame that has one k frames earlier; the dance scores from :data:`DANCE_SKIP`).
    Returns the mean joint error over the joints the clip drives (rad), the
    mean elbow and wrist error against the body at the targets (mm), the same
    against the human's key points (``*_vs_human_mm``, which adds the
    retargeting's own loss), and the fraction of frames whose potential
    (the agent's features' distance) is within ``threshold``.
    """
    body = body_key_points(r.agent, r.q) if body is None else body
    start = k if start is None else start
    if not k <= start < len(r.q):
        raise MirrorlabError(f"behind_baseline: scoring from frame {start} of {len(r.q)}, {k} frames late: give "
                             f"a start from {k} to {len(r.q) - 1}")
    late_q, target_q = measures.behind(r.q[start - k:], k)
    late, target = measures.behind(body[start - k:], k)
    human = r.key_points[start:]
    f_late, f_target = features(r.agent, late_q, late), features(r.agent, target_q, target)
    return {
        "joint_error_rad": round(measures.joint_error(late_q, target_q, r.driven), 4),
        "elbow_error_mm": round(measures.position_error_mm(late[:, [0, 2]], target[:, [0, 2]]), 1),
        "wrist_error_mm": round(measures.position_error_mm(late[:, [1, 3]], target[:, [1, 3]]), 1),
        "elbow_vs_human_mm": round(measures.position_error_mm(late[:, [0, 2]], human[:, [0, 2]]), 1),
        "wrist_vs_human_mm": round(measures.position_error_mm(late[:, [1, 3]], human[:, [1, 3]]), 1),
        "within_threshold": round(measures.fraction_within(measures.frame_distances(f_late, f_target), threshold), 4),
    }


def human_behind_baseline(clip: clips.Clip, k: int = 1, scale: float = skeleton.CLIP_SCALE) -> dict:
    """The human itself k key frames behind, at the clip's own frame rate and ``scale``: mean elbow and
    wrist error (mm), each relative to its shoulder (the skeleton's chest frame)."""
    points = clip.arms().key_points(scale)
    late, target = measures.behind(points, k)
    return {"elbow_error_mm": round(measures.position_error_mm(late[:, [0, 2]], target[:, [0, 2]]), 1),
            "wrist_error_mm": round(measures.position_error_mm(late[:, [1, 3]], target[:, [1, 3]]), 1)}


def demands(r: motion.Retargeted, joints: tuple[str, ...]) -> dict:
    """Per driven joint: the fraction of frames the clip asks for an angle outside the limits, and the
    95th percentile and largest change of the clip's (unclamped) angle from one frame to the next (rad).
    (Outside the joint's own limits: on a frame where another joint is clamped, Pepper's target may move
    this one too, which :attr:`~mirrorlab.human.motion.Retargeted.clamped` marks.)"""
    ranges = get_agent(r.agent).ranges
    outside = (r.raw < ranges[:, 0]) | (r.raw > ranges[:, 1])
    step = np.abs(arms._wrap(np.diff(r.raw, axis=0)))  # a pitch past +-pi wraps: the shorter way round
    out = {}
    for j in np.flatnonzero(r.driven):
        out[joints[j]] = {"outside_limits": round(float(outside[:, j].mean()), 4),
                          "step_p95_rad": round(float(np.percentile(step[:, j], 95)), 4),
                          "step_max_rad": round(float(step[:, j].max()), 4)}
    return out


# --- the dance: a policy following a clip's targets (python -m mirrorlab dance) ----------------------------------

DANCE_SKIP = 20
"""frames left out of the dance's measures at the start: the agent starts at its start pose, not the clip's first"""


def clip_sequence(clip: str, agent, speed: float = 1.0, cycles: int = 1,
                  path: str = "frame-by-frame") -> tuple[skeleton.ArmPose, motion.Retargeted]:
    """Clip ``clip`` at ``speed``, ``cycles`` times, every frame of ``agent`` (a name or its spec; 0.0165 s
    humanoid, 0.05 s Pepper): the human's arms (:class:`mirrorlab.human.skeleton.ArmPose`) and their targets in
    the agent's joint space, the torso's chosen by ``path`` (:data:`mirrorlab.human.motion.PATHS`)."""
    spec = get_agent(agent) if isinstance(agent, str) else agent
    key = (clip, repr(spec), float(speed), int(cycles), path)
    if key not in _SEQUENCES:
        arm = clips.resample(clips.load_clip(clip), speed=speed, dt=spec.physics.timestep * spec.physics.frame_skip,
                             cycles=cycles)
        if len(_SEQUENCES) >= 16:
            _SEQUENCES.clear()
        _SEQUENCES[key] = (arm, motion.retarget(arm, spec, path=path))
    return _SEQUENCES[key]


_SEQUENCES: dict = {}
"""(clip, body, speed, cycles, path) -> :func:`clip_sequence`'s answer, kept for the process: a whole-clip path of a
slow clip takes seconds to choose, and a dance's row asks for it several times (the policy, the controller, the
likeness). Its arrays are shared: a caller copies before it changes one."""


def human_understanding(agent: str, path=None):
    """The understanding network that reads the human in ``agent``'s mirror: ``path``, else the shipped
    ``data/<agent>-human-understanding/best.pt``; a network trained on the agent's own pictures, or none
    there, is a one-line error."""
    path = Path(path) if path else DATA / f"{agent}-human-understanding" / "best.pt"
    if not path.is_file():
        raise MirrorlabError(f"no understanding network of the human at {path}: make one with `python -m mirrorlab "
                             f"dataset --env {agent} --source human --out D` and `python -m mirrorlab understand "
                             f"--dataset D --out RUN`, then give --understanding RUN/best.pt")
    ckpt = torch.load(path, weights_only=True, map_location="cpu")
    env, source = ckpt.get("env"), ckpt.get("source", "self")
    if env != agent or source != "human":
        whose = "the human in its mirror" if source == "human" else "its own body"
        raise MirrorlabError(f"{path} reads {env}'s pictures of {whose}, not the human in {agent}'s mirror: give a "
                             f"network trained on `dataset --env {agent} --source human`")
    return path


def body_of(ckpt: dict):
    """The :class:`~mirrorlab.envs.body.AgentSpec` a policy's checkpoint was trained on: its env, and for the
    humanoid torso the body its ``env_kwargs`` name (the thesis's when none)."""
    if ckpt["env"] == "humanoid":
        return humanoid_body(ckpt["env_kwargs"].get("body", "thesis"))
    return get_agent(ckpt["env"])


VIDEO_SIZE = 224
"""pixels, the side of each of a dance video's three pictures (the human, the agent, its target): with the two
4-pixel gaps a frame is 680 pixels wide, at least the 640 a video needs to be watched"""


def follow(policy, ckpt: dict, clip: str, speed: float = 1.0, cycles: int = 2, seed: int = 1,
           targets: str = "ground-truth", understanding=None, video: str | None = None, size: int = VIDEO_SIZE,
           lead: float | None = None, path: str = "frame-by-frame") -> dict:
    """Run ``policy`` on clip ``clip`` retargeted onto its agent, a new target every frame (the moving-target
    mode of :func:`mirrorlab.evaluation.tracking.evaluate_moving`, exact), and measure it.

    The measures, over the frames after the first :data:`DANCE_SKIP`: the mean joint error over the joints
    the clip drives (rad); the mean elbow and wrist error (mm) against the agent's own body at its targets,
    and against the human's (``*_vs_human_mm``, which adds the retargeting's loss); the lag (frames, from the
    key points, negative when the agent is ahead); the fraction of frames within the pose threshold; and the
    same for a tracker exactly one frame behind the targets (``one_frame_behind``), on the same frames.
    ``video``: an .mp4 (opencv) or .gif of the human, the agent and its target side by side; ``lead``: a
    tracking policy leads its target by that many frames (:class:`mirrorlab.evaluation.lead.Lead`); ``path``:
    the torso's targets chosen frame by frame or over the whole clip within its body's speed
    (:data:`mirrorlab.human.motion.PATHS`; the body is the checkpoint's, :func:`body_of`).
    """
    agent = ckpt["env"]
    if lead is not None:
        policy = Lead(policy, lead)
    arm, r = clip_sequence(clip, body_of(ckpt), speed, cycles, path=path)
    q_target = r.q.astype(np.float32).astype(np.float64)  # what the env shows: a sequence file holds float32
    pictures = []

    def on_frame(env, s, t):
        if video:
            left = human_picture(agent, arm, t, size).transpose(1, 2, 0).copy()
            cv2.putText(left, "human", (8, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (20, 20, 20), 2, cv2.LINE_AA)
            pictures.append(np.concatenate([left, np.full((size, 4, 3), 255, np.uint8), env.render()], axis=1))

    with tempfile.TemporaryDirectory() as d:
        sequence_file = Path(d) / f"{clip}.npz"
        SequenceSet(agent, q_target[None].astype(np.float32), {"clip": clip, "speed": speed}).save(sequence_file)
        mirror = None
        if targets == "understand":  # the understanding network reads the human's picture, never the body's
            image_size = ckpt["env_kwargs"].get("image_size", 40)
            understanding = human_understanding(agent, understanding)
            mirror = lambda env: HumanInMirror(env, arm, image_size)  # noqa: E731
        result = evaluate_moving(policy, agent, ckpt["env_kwargs"], moving=1, sequences=1, sequence_set=sequence_file,
                                 seed=seed, targets=targets, understanding=understanding,
                                 render_size=size if video else None, on_frame=on_frame, wrap=mirror)
    q = result.q[0]
    out = {"clip": clip, "env": agent, **({"body": ckpt["env_kwargs"]["body"]} if "body" in ckpt["env_kwargs"] else {}),
           "path": path, "speed": speed, "cycles": cycles, "frames": len(q), "scored_from": DANCE_SKIP + 1,
           "targets": targets, **({"lead_frames": lead} if lead is not None else {}), **score(r, q, q_target)}
    if video:
        write_video(pictures, video, fps=1.0 / float(np.diff(r.times).mean()) if len(r.times) > 1 else 20.0)
        out["video"] = str(video)
    return out


def score(r: motion.Retargeted, q: np.ndarray, q_target: np.ndarray) -> dict:
    """The dance's measures of a body that moved through ``q`` (T, n_joints) after being shown ``q_target``
    (T, n_joints, rad: ``r.q`` as the env showed it), over the frames after :data:`DANCE_SKIP`:
    :func:`mirrorlab.dance.measures.summary`'s, the elbow and wrist error against the human (mm), and the
    one-frame-behind baseline on the same frames (``one_frame_behind``)."""
    agent, k = r.agent, DANCE_SKIP
    target_points, points = body_key_points(agent, q_target), body_key_points(agent, q)
    f_agent, f_target = features(agent, q, points), features(agent, q_target, target_points)
    shown = dataclasses.replace(r, q=q_target)
    return {**measures.summary(q[k:], q_target[k:], points[k:], target_points[k:], f_agent[k:], f_target[k:],
                               joints=r.driven),
            "elbow_vs_human_mm": round(measures.position_error_mm(points[k:, [0, 2]], r.key_points[k:, [0, 2]]), 1),
            "wrist_vs_human_mm": round(measures.position_error_mm(points[k:, [1, 3]], r.key_points[k:, [1, 3]]), 1),
            "one_frame_behind": behind_baseline(shown, 1, body=target_points, start=k)}


def held_still(policy, ckpt: dict, clip: str, every: int = 4, seed: int = 2026) -> dict:
    """Is it the speed or the poses? Every ``every``-th frame of ``clip`` (retargeted at 1x onto the
    policy's agent) held still as a target, by the pose protocol (:func:`mirrorlab.evaluation.still.evaluate_poses`,
    exact): the clip's poses without its speed. Returns the protocol's summary, with ``reached`` out of
    ``poses``, and ``at_a_limit``: the fraction of those poses where the clip asks a driven joint past a limit (clamped onto it)."""
    agent = ckpt["env"]
    _, r = clip_sequence(clip, agent)
    q = r.q[::every]
    poses = PoseSet(agent, q.astype(np.float32), features(agent, q, body_key_points(agent, q)).astype(np.float32),
                    {"source": f"{clip} every {every}th frame"})
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"{clip}-poses.npz"
        poses.save(path)
        result = evaluate_poses(policy, agent, ckpt["env_kwargs"], poses=len(poses), seed=seed, pose_set=str(path))
    summary = {k: v for k, v in result.summary().items() if k != "pose_set"}  # a temporary file's name
    return {**summary, "pose_set": f"{clip} every {every}th frame", "poses": len(poses),
            "at_a_limit": round(float(r.clamped[::every][:, r.driven].any(1).mean()), 4)}


def write_video(pictures: list[np.ndarray], path, fps: float) -> None:
    """Pictures (H, W, 3) uint8 RGB as an .mp4 (opencv, mp4v) or an animated .gif, written atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    if path.suffix.lower() == ".gif":
        frames = [Image.fromarray(p).quantize(256, method=Image.Quantize.FASTOCTREE) for p in pictures]
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], duration=round(1000 / fps), loop=0)
    else:
        h, w = pictures[0].shape[:2]
        writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
        try:
            for p in pictures:
                writer.write(np.ascontiguousarray(p[:, :, ::-1]))
        finally:
            writer.release()
    tmp.replace(path)
