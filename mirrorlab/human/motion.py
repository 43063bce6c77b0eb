"""A clip's arm motion retargeted onto an agent's joints, and the human arm pose that mimics an agent.

The human's arms come from a clip (:mod:`mirrorlab.human.clips`, played by
:func:`~mirrorlab.human.clips.resample`) as an :class:`~mirrorlab.human.skeleton.ArmPose`.
Retargeting (:func:`retarget`) turns them into target joint angles of an
agent, frame by frame, clamped to its limits:

1. the upper-arm direction ``d = R(q_shoulder) (0, -1, 0)`` and the forearm
   direction ``f = R(q_shoulder) (sin e, -cos e, 0)`` (``e`` the elbow angle),
   in the chest's frame;
2. in the agents' frame (x forward, y to the body's left, z up) these are
   ``(v_x, -v_z, v_y)``: :data:`~mirrorlab.human.skeleton.SKELETON_TO_AGENT`;
3. the agent's joint angles that point its own upper arm along ``d`` and its
   forearm along ``f`` (the right arm follows the human's right arm, the left
   the left: the mirror's pictures are photographs, not reflections). The
   formulas per agent are in :func:`mirrorlab.human.torso_retarget.retarget_humanoid` and
   :func:`mirrorlab.human.pepper_retarget.retarget_pepper`; both are exact where no limit is hit (tested against
   pybullet's forward kinematics). Angles outside a joint's limits are clamped.
4. continuity in time: where a limit is hit, a frame's own best pose can lie
   on another branch of the solution than its neighbour's (a shoulder root, an
   ElbowYaw limit), and the targets would jump by up to 4.17 rad in a frame.
   Both agents weigh a change from frame to frame against the elbow and wrist
   distances; Pepper chooses its branches for the whole clip at once and moves
   its clamped stretches together, within its joints' max speeds where the
   frames allow (:func:`mirrorlab.human.pepper_retarget.retarget_pepper`).

An arm has 4 degrees of freedom that show (the two directions); Pepper has those 4
(ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll), the humanoid torso 3
(:mod:`mirrorlab.human.torso_retarget`).

The other way round, :func:`arm_from_agent` gives the human arm pose that
mimics an agent's joint angles: the pictures of a human in poses the agent can
take (the human understanding dataset).
"""
from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.envs import get_agent
from mirrorlab.human.arms import GEOMETRY, KEY_POINT_SIDES, humanoid_fk, pepper_fk
from mirrorlab.human.clips import load_clip, resample
from mirrorlab.human.pepper_retarget import retarget_pepper
from mirrorlab.human.skeleton import SIDES, SKELETON_TO_AGENT, ArmPose, arm_from_directions
from mirrorlab.human.torso_path import torso_path
from mirrorlab.human.torso_retarget import retarget_humanoid

PATHS = ("frame-by-frame", "whole-clip", "nearest")
"""how :func:`retarget` chooses the torso's path: each frame's pose by the retargeting formulas on its own (what
the tables and the torso's first trackers were measured on); the whole clip at once, continuous and within the
body's speed and out of its own way (:func:`mirrorlab.human.torso_path.torso_path`); or each frame's nearest pose
to the human on its own, out of the body's way but with no bound on its steps (the same solver with no cost on
steps: the likeness a continuous path is held to). Pepper's is always chosen over the whole clip."""


@dataclass(frozen=True)
class Retargeted:
    """A clip's arms as one agent's targets, frame by frame.

    ``q``: (T, n_joints) target angles inside the agent's limits (radians,
    its joint order); ``raw``: the same before clamping (the clip's demand:
    the formulas' angles, on Pepper those of the branch
    :func:`retarget_pepper` chose); on a frame where no limit is hit ``q``
    equals ``raw``, and on Pepper's clamped frames the joints inside their
    limits may move too, to point the arm as near the human's as the limits
    allow and to keep the path continuous;
    ``driven``: (n_joints,) bool, the joints the clip sets (Pepper's WristYaw and
    Hand are held at the rest pose); ``key_points``: (T, 4, 3) the human's
    elbows and wrists moved onto the agent's shoulders and scaled to its
    upper arm and forearm (metres, the agents' frame, the agent's key-point
    order): where a body that mimics perfectly puts them; ``times``: (T,) s.
    """

    agent: str
    q: np.ndarray
    raw: np.ndarray
    driven: np.ndarray
    key_points: np.ndarray
    times: np.ndarray

    @property
    def clamped(self) -> np.ndarray:
        """(T, n_joints) bool: where ``q`` departs from ``raw``. A frame with any is one where the clip asks
        for more than the limits allow; on Pepper the joint marked may be inside its own limits, moved
        for another's (:func:`mirrorlab.dance.perform.demands` counts a joint's own limits)."""
        return np.abs(self.raw - self.q) > 1e-12


def human_targets(arm: ArmPose, agent: str) -> np.ndarray:
    """The human's elbows and wrists on ``agent``'s arms (T, 4, 3), in its key-point order:
    each arm's directions put on the agent's shoulder, at its upper arm's and forearm's lengths."""
    out = {}
    for side in SIDES:
        d, f = (v @ SKELETON_TO_AGENT.T for v in arm.directions(side))
        g = GEOMETRY[agent][side]
        elbow = np.asarray(g.shoulder) + g.upper * d
        out[side] = (elbow, elbow + g.forearm * f)
    seen: dict = {}
    points = []
    for side in KEY_POINT_SIDES[agent]:
        k = seen.get(side, 0)
        points.append(out[side][k])
        seen[side] = k + 1
    return np.stack(points, axis=1)


def retarget(arm: ArmPose, agent, path: str = "frame-by-frame") -> Retargeted:
    """``arm`` as target sequences in ``agent``'s joint space ("humanoid" or "pepper", or its spec).

    ``path`` (:data:`PATHS`): the torso's targets chosen frame by frame, or over the whole clip within its
    body's free speed (``spec.actuator.free_speed`` times the frame time of ``arm.times``).

    See the module's docstring for the mapping and :func:`retarget_humanoid`,
    :func:`retarget_pepper` for each body's formulas. Pepper's steps are held
    near its joints' max speeds (its actuator's ``max_speeds``, rad/s) times
    the frame time of ``arm.times`` (the median step, s) where a limit leaves
    the choice.
    """
    spec = get_agent(agent) if isinstance(agent, str) else agent
    if spec.name not in GEOMETRY:
        raise MirrorlabError(f"{spec.name} has no arms to retarget a clip onto: use humanoid or pepper")
    if path not in PATHS:
        raise unknown_name("target path", path, PATHS)
    ranges = spec.ranges
    n = len(arm)
    raw = np.tile(np.asarray(spec.start_pose, dtype=np.float64), (n, 1))
    q = raw.copy()
    driven = np.zeros(spec.n_joints, dtype=bool)
    speeds = getattr(spec.actuator, "max_speeds", None)
    frame = float(np.median(np.diff(arm.times))) if n > 1 else 0.0
    for side in SIDES:
        d, f = (v @ SKELETON_TO_AGENT.T for v in arm.directions(side))
        cols = _side_columns(spec, side)
        if spec.name == "humanoid":
            r, c = retarget_humanoid(d, f, arm.elbow(side), side, ranges[cols])
        else:
            max_step = None if speeds is None or frame <= 0 else np.asarray(speeds, dtype=np.float64)[cols] * frame
            r, c = retarget_pepper(d, f, side, ranges[cols], rest_yaw=spec.start_pose[cols[2]], max_step=max_step)
        raw[:, cols], q[:, cols], driven[cols] = r, c, True
    if spec.name == "humanoid" and path != "frame-by-frame":
        directions = {side: tuple(v @ SKELETON_TO_AGENT.T for v in arm.directions(side)) for side in SIDES}
        elbows = {side: arm.elbow(side) for side in SIDES}
        if path == "whole-clip":
            raw, q = torso_path(directions, elbows, ranges, np.full(spec.n_joints, spec.actuator.free_speed * frame))
        else:  # nearest: no continuity, no speed bound
            raw, q = torso_path(directions, elbows, ranges, np.full(spec.n_joints, np.inf), continuity=0.0, overspeed=0.0)
    return Retargeted(spec.name, q, raw, driven, human_targets(arm, spec.name), arm.times.copy())


def _side_columns(spec, side: str) -> list[int]:
    """The columns of ``spec``'s joints that arm ``side`` retargets onto (shoulder to elbow)."""
    if spec.name == "humanoid":
        return [spec.joints.index(f"{side}_{j}") for j in ("shoulder_pitch", "shoulder_roll", "elbow")]
    return [spec.joints.index(side[0].upper() + j) for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")]


def _arms(agent, q: np.ndarray, what: str) -> tuple:
    """(spec, {side: (elbow, wrist)}): ``agent``'s elbows and wrists (T, 3 each, metres) at joint angles ``q``
    (T, n_joints, rad) by the arms' forward kinematics; an agent without arms is a one-line error naming ``what``
    needed them."""
    spec = get_agent(agent) if isinstance(agent, str) else agent
    if spec.name not in GEOMETRY:
        raise MirrorlabError(f"{spec.name} has no arms {what}: use humanoid or pepper")
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    fk = humanoid_fk if spec.name == "humanoid" else pepper_fk
    return spec, {side: fk(q[:, _side_columns(spec, side)], side) for side in SIDES}


def arm_from_agent(agent, q: np.ndarray, dt: float = 1 / 60) -> ArmPose:
    """The human arm pose that mimics ``agent`` at joint angles ``q`` (T, n_joints): each of the agent's
    upper arms and forearms points the human's the same way (the inverse of :func:`retarget` where no
    limit is hit: retargeting it gives ``q`` back). For pictures of a human in poses the agent can take:
    the human understanding dataset. ``times``: frames ``dt`` s apart."""
    spec, arms = _arms(agent, q, "for a human to mimic")
    unit = lambda v: v / np.linalg.norm(v, axis=1, keepdims=True)  # noqa: E731
    parts = []
    for side in SIDES:
        elbow, wrist = arms[side]
        shoulder = np.asarray(GEOMETRY[spec.name][side].shoulder)
        # agent frame -> skeleton frame (SKELETON_TO_AGENT is a rotation: its inverse is its transpose)
        upper, forearm = unit(elbow - shoulder) @ SKELETON_TO_AGENT, unit(wrist - elbow) @ SKELETON_TO_AGENT
        parts += list(arm_from_directions(upper, forearm))
    return ArmPose(parts[0], parts[1], parts[2], parts[3], np.arange(len(elbow)) * dt)


def arm_key_points(agent, q: np.ndarray) -> np.ndarray:
    """(T, 4, 3) metres: ``agent``'s elbows and wrists at joint angles ``q`` (T, n_joints, radians), by the
    arms' forward kinematics (:mod:`mirrorlab.human.arms`, the retargeting's), in the agent's key-point order
    (:data:`mirrorlab.human.arms.KEY_POINT_SIDES`: elbow, wrist, elbow, wrist). What an error in joint angles
    means in space: near a singularity (Pepper's ElbowYaw with the elbow straight) an angle moves no point."""
    spec, arms = _arms(agent, q, "to measure")
    sides = KEY_POINT_SIDES[spec.name]
    return np.stack([arms[sides[i]][i % 2] for i in range(4)], axis=1)


def save_sequence(path, r: Retargeted, body: np.ndarray | None = None, meta: dict | None = None) -> None:
    """Write ``r`` to ``path`` (.npz) atomically: arrays ``q``, ``raw``, ``driven``, ``key_points``,
    ``times``, ``body`` (the agent's own key points at ``q``, if given) and ``meta`` (JSON text)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"q": r.q, "raw": r.raw, "driven": r.driven, "key_points": r.key_points, "times": r.times}
    if body is not None:
        arrays["body"] = np.asarray(body)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
    with os.fdopen(fd, "wb") as f:
        np.savez(f, **arrays, meta=np.array(json.dumps({"agent": r.agent, **(meta or {})})))
    os.replace(tmp, path)


def clip_targets(name: str, agent: str, speed: float = 1.0, dt: float | None = None, cycles: int = 1) -> Retargeted:
    """Clip ``name`` retargeted onto ``agent`` at ``speed``, every ``dt`` s (default: the agent's own frame
    time, 0.0165 s for the humanoid torso, 0.05 s for Pepper)."""
    spec = get_agent(agent)
    if dt is None:
        dt = spec.physics.timestep * spec.physics.frame_skip
    return retarget(resample(load_clip(name), speed=speed, dt=dt, cycles=cycles), spec)

