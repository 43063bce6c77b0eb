"""Motion-capture clips (DeepMimic's), and their arm motion retargeted onto an agent's joints.

A clip is a human dancing (or kicking, walking...) as DeepMimic stores it, a
JSON object ``{"Loop": "wrap" | "none", "Frames": [[44 numbers], ...]}``. The
clips ship inside the pinned pybullet wheel (``pybullet_data/data/motions/
humanoid3d_*.txt``, read through :func:`clip_path`), with their skeleton,
``pybullet_data/humanoid/humanoid.urdf``. Each frame:

| index | value |
|---|---|
| 0 | the frame's duration: seconds from this frame to the next (the last frame's is unused) |
| 1-3, 4-7 | root position, root rotation |
| 8-11, 12-15 | chest, neck |
| 16-19, 20, 21-24 | right hip, knee (angle), ankle |
| 25-28, 29 | right shoulder, right elbow (angle) |
| 30-33, 34, 35-38 | left hip, knee, ankle |
| 39-42, 43 | left shoulder, left elbow (angle) |

Quaternions are stored (w, x, y, z) (pybullet's own order is (x, y, z, w)),
each a joint's rotation in its parent's frame; the elbows and knees are angles
in radians. Only the arms are read here: the agents have fixed torsos, so the
arms are taken in the chest's frame and the root, chest and neck are dropped.

The skeleton's frame: x forward, y up, z to the character's right. At rest (all
rotations identity) the arms hang along -y; the elbow is a hinge about the
upper arm's local z, and a positive angle (0 to 3.14) bends the forearm
forward. At the model's own scale the upper arm is 1.099152 and the forearm
1.035788 long; pybullet's DeepMimic loads it at ``globalScaling=0.25``
(:data:`CLIP_SCALE`), a 0.27 m upper arm.

Retargeting (:func:`retarget`) turns the arms into target joint angles of an
agent, frame by frame, clamped to its limits:

1. the upper-arm direction ``d = R(q_shoulder) (0, -1, 0)`` and the forearm
   direction ``f = R(q_shoulder) (sin e, -cos e, 0)`` (``e`` the elbow angle),
   in the chest's frame;
2. in the agents' frame (x forward, y to the body's left, z up) these are
   ``(v_x, -v_z, v_y)``: :data:`SKELETON_TO_AGENT`;
3. the agent's joint angles that point its own upper arm along ``d`` and its
   forearm along ``f`` (the right arm follows the human's right arm, the left
   the left: the mirror's pictures are photographs, not reflections). The
   formulas per agent are in :func:`retarget_humanoid` and
   :func:`mirrorlab.human.pepper_retarget.retarget_pepper`; both are exact where no limit is hit (tested against
   pybullet's forward kinematics). Angles outside a joint's limits are clamped.
4. continuity in time: where a limit is hit, a frame's own best pose can lie
   on another branch of the solution than its neighbour's (a shoulder root, an
   ElbowYaw limit), and the targets would jump by up to 4.17 rad in a frame.
   Both agents weigh a change from frame to frame against the elbow and wrist
   distances; Pepper chooses its branches for the whole clip at once and moves
   its clamped stretches together, within its joints' max speeds where the
   frames allow (:func:`mirrorlab.human.pepper_retarget.retarget_pepper`).

An arm has 4 degrees of freedom that show (the two directions); the upper
arm's twist is invisible once the elbow is straight. Pepper has those 4
(ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll); the humanoid torso has 3
(no upper-arm twist), so it matches the elbow and bends its own elbow by the
human's angle, and its wrist can land off the human's: compare bodies by
elbow and wrist positions (:mod:`mirrorlab.evaluation.tracking`), not angles.

Time (:func:`resample`): a clip played at ``speed`` (0.5: half speed, a
sequence twice as long) is sampled at the agent's frame time ``dt``,
quaternions slerped and elbow angles interpolated linearly between key
frames, as DeepMimic's ``humanoid_pose_interpolator`` does.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mirrorlab.human.arms import (GEOMETRY, KEY_POINT_SIDES, PEPPER_ELBOW_OFFSET, PEPPER_ELBOW_TILT,  # noqa: F401
                            PEPPER_FOREARM, ArmGeometry, _wrap, humanoid_fk, pepper_fk, rot_x, rot_y, rot_z)
from mirrorlab.core.errors import MirrorlabError

FRAME_SIZE = 44
"""numbers per frame of a DeepMimic humanoid clip"""
RIGHT_SHOULDER, RIGHT_ELBOW = slice(25, 29), 29
LEFT_SHOULDER, LEFT_ELBOW = slice(39, 43), 43
LOOPS = ("wrap", "none")
CLIP_PREFIX = "humanoid3d_"
"""clip files are ``humanoid3d_NAME.txt``; the other files there are other skeletons"""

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


def motions_folder() -> Path:
    """The folder of DeepMimic's clips inside the installed pybullet wheel."""
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "data" / "motions"


def clip_names() -> list[str]:
    """The clips in :func:`motions_folder`, by short name ("dance_a", ...), sorted."""
    return sorted(p.stem[len(CLIP_PREFIX):] for p in motions_folder().glob(f"{CLIP_PREFIX}*.txt"))


def clip_path(name: str) -> Path:
    """The file of clip ``name`` (a short name, or a path to a clip file)."""
    p = Path(name)
    if p.suffix in (".txt", ".json") or "/" in name or p.is_file():
        if not p.is_file():
            problem = "is a folder" if p.is_dir() else "does not exist"
            raise MirrorlabError(f"clip file {name} {problem}: give a clip name ({', '.join(clip_names())}) "
                                 f"or a DeepMimic clip file")
        return p
    if name not in clip_names():
        raise MirrorlabError(f"unknown clip {name!r}: choose one of {', '.join(clip_names())} (or give a clip file)")
    return motions_folder() / f"{CLIP_PREFIX}{name}.txt"


# --- quaternions (w, x, y, z), any leading shape ------------------------------
def quat_normalize(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Hamilton product ``a b`` (rotate by ``b``, then by ``a``)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) stored (w, x, y, z)."""
    w, x, y, z = np.moveaxis(quat_normalize(q), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) (w, x, y, z), w >= 0, of rotation matrices (..., 3, 3).

    Shepperd's method: build the quaternion from its largest component, which
    keeps the division well away from zero for every rotation.
    """
    m = np.asarray(m, dtype=np.float64)
    flat = m.reshape(-1, 3, 3)
    out = np.empty((len(flat), 4))
    for i, r in enumerate(flat):
        t = np.trace(r)
        k = int(np.argmax([t, r[0, 0], r[1, 1], r[2, 2]]))
        if k == 0:
            s = 2.0 * math.sqrt(1.0 + t)
            q = (0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s)
        elif k == 1:
            s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
            q = ((r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s)
        elif k == 2:
            s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
            q = ((r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s)
        else:
            s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
            q = ((r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s)
        out[i] = q
    out *= np.where(out[:, :1] < 0, -1.0, 1.0)  # q and -q are the same rotation: w >= 0
    return out.reshape(m.shape[:-2] + (4,))


def slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical interpolation from unit quaternions ``q0`` to ``q1`` (..., 4) at fractions ``u`` (...),
    along the shorter arc (``q1`` is flipped when the two are more than a half turn apart)."""
    q0, q1, u = quat_normalize(q0), quat_normalize(q1), np.asarray(u, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot).clip(max=1.0)
    theta = np.arccos(dot)
    sin = np.sin(theta)
    near = sin < 1e-9  # (almost) the same rotation: linear interpolation is exact enough
    w0 = np.where(near, 1 - u, np.sin((1 - u) * theta) / np.where(near, 1, sin))
    w1 = np.where(near, u, np.sin(u * theta) / np.where(near, 1, sin))
    return quat_normalize(w0 * q0 + w1 * q1)


# --- the human's arms ----------------------------------------------------------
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


@dataclass(frozen=True)
class Clip:
    """A loaded clip: ``frames`` (N, 44) as stored, ``times`` (N,) seconds of each key frame."""

    name: str
    loop: str
    frames: np.ndarray
    times: np.ndarray

    @property
    def duration(self) -> float:
        """Seconds from the first key frame to the last (DeepMimic's cycle time)."""
        return float(self.times[-1])

    @property
    def frame_time(self) -> float:
        """The first frame's duration (s): 1/60 for the dances, 1/30 for walk and run."""
        return float(self.frames[0, 0])

    def arms(self) -> ArmPose:
        """The arms at the key frames."""
        f = self.frames
        return ArmPose(quat_normalize(f[:, RIGHT_SHOULDER]), f[:, RIGHT_ELBOW].copy(),
                       quat_normalize(f[:, LEFT_SHOULDER]), f[:, LEFT_ELBOW].copy(), self.times.copy())


def load_clip(name: str) -> Clip:
    """Read clip ``name`` (a short name such as "dance_a", or a clip file's path).

    Refused in one line (:class:`MirrorlabError`): an unknown name (the
    message lists the clips), a file that is not JSON, one without ``Loop`` and
    ``Frames``, a frame without 44 finite numbers, a duration of 0 or below
    before the last frame, a zero quaternion.
    """
    path = clip_path(name)
    short = path.stem[len(CLIP_PREFIX):] if path.stem.startswith(CLIP_PREFIX) else path.stem
    try:
        data = json.loads(path.read_text())
    except UnicodeDecodeError:
        raise MirrorlabError(f"clip file {path} is not JSON (not even text): give a DeepMimic clip "
                             f"{{\"Loop\": ..., \"Frames\": [...]}}") from None
    except json.JSONDecodeError as e:
        raise MirrorlabError(f"clip file {path} is not JSON ({e.msg} at line {e.lineno}, column {e.colno}): give a "
                             f"DeepMimic clip {{\"Loop\": ..., \"Frames\": [...]}}") from None
    if not isinstance(data, dict) or "Frames" not in data or "Loop" not in data:
        raise MirrorlabError(f"clip file {path} has no \"Loop\" and \"Frames\": give a DeepMimic clip "
                             f"{{\"Loop\": \"wrap\"|\"none\", \"Frames\": [[44 numbers], ...]}}")
    if data["Loop"] not in LOOPS:
        raise MirrorlabError(f"clip file {path}: Loop {data['Loop']!r} is neither wrap nor none: give one of those")
    frames = data["Frames"]
    if not isinstance(frames, list) or len(frames) < 2:
        raise MirrorlabError(f"clip file {path} has {len(frames) if isinstance(frames, list) else 'no list of'} "
                             f"frames: give a clip of 2 frames or more")
    for i, f in enumerate(frames):
        if not isinstance(f, list) or len(f) != FRAME_SIZE:
            size = len(f) if isinstance(f, list) else type(f).__name__
            raise MirrorlabError(f"clip file {path}: frame {i} has {size} numbers: give a humanoid clip "
                                 f"({FRAME_SIZE} numbers a frame, humanoid.urdf's skeleton)")
    try:
        f = np.array(frames, dtype=np.float64)
    except (TypeError, ValueError):
        raise MirrorlabError(f"clip file {path} holds frames that are not numbers: give a DeepMimic clip") from None
    if not np.isfinite(f).all():
        raise MirrorlabError(f"clip file {path} holds NaN or inf: give a clip of finite numbers")
    if (f[:-1, 0] <= 0).any():
        i = int(np.argmax(f[:-1, 0] <= 0))
        raise MirrorlabError(f"clip file {path}: frame {i} lasts {f[i, 0]:g} s: give every frame but the last a "
                             f"positive duration")
    for cols in (RIGHT_SHOULDER, LEFT_SHOULDER):
        if (np.linalg.norm(f[:, cols], axis=1) < 1e-9).any():
            raise MirrorlabError(f"clip file {path} holds a zero shoulder quaternion: give unit quaternions (w, x, y, z)")
    times = np.concatenate([[0.0], np.cumsum(f[:-1, 0])])
    return Clip(short, data["Loop"], f, times)


def check_speed(speed: float) -> float:
    """``speed`` if it is a finite number above 0, else the one-line error."""
    try:
        s = float(speed)
    except (TypeError, ValueError):
        raise MirrorlabError(f"speed {speed!r} is not a number: give a speed factor above 0 (1: the clip's own "
                             f"speed, 0.5: half speed)") from None
    if not math.isfinite(s) or s <= 0:
        raise MirrorlabError(f"speed {speed} must be above 0: give a speed factor such as 1 (the clip's own speed) "
                             f"or 0.5 (half speed, twice as long)")
    return s


def resample(clip: Clip, speed: float = 1.0, dt: float = 1 / 60, cycles: int = 1) -> ArmPose:
    """The clip's arms played at ``speed`` and sampled every ``dt`` seconds of the agent's time.

    Agent frame k is at agent time ``k dt`` and clip time ``speed k dt``. The
    sequence covers ``cycles`` plays of the clip (more than 1 only for a
    "wrap" clip), so it lasts ``cycles * duration / speed`` seconds, rounded
    down to whole frames: ``floor(cycles * duration / (speed dt)) + 1``
    frames, the last within ``dt`` of the end. ``times`` are the agent's
    (``k dt``). Between key frames, quaternions are slerped and elbow angles
    interpolated linearly.
    """
    speed = check_speed(speed)
    if not (math.isfinite(dt) and dt > 0):
        raise MirrorlabError(f"frame time {dt} must be above 0 seconds: give the agent's frame time (e.g. 1/60)")
    if int(cycles) != cycles or cycles < 1:
        raise MirrorlabError(f"cycles {cycles} must be a whole number of plays, 1 or more")
    if cycles > 1 and clip.loop != "wrap":
        raise MirrorlabError(f"clip {clip.name} does not loop (Loop {clip.loop!r}): play it once (cycles=1)")
    total = cycles * clip.duration
    n = int(math.floor(total / (speed * dt) + 1e-9)) + 1
    agent_t = np.arange(n) * dt
    s = np.minimum(agent_t * speed, total)
    local = s - clip.duration * np.minimum(np.floor(s / clip.duration), cycles - 1)  # within [0, duration]
    i = np.clip(np.searchsorted(clip.times, local, side="right") - 1, 0, len(clip.times) - 2)
    u = ((local - clip.times[i]) / (clip.times[i + 1] - clip.times[i])).clip(0.0, 1.0)
    f0, f1 = clip.frames[i], clip.frames[i + 1]
    return ArmPose(slerp(f0[:, RIGHT_SHOULDER], f1[:, RIGHT_SHOULDER], u),
                   (1 - u) * f0[:, RIGHT_ELBOW] + u * f1[:, RIGHT_ELBOW],
                   slerp(f0[:, LEFT_SHOULDER], f1[:, LEFT_SHOULDER], u),
                   (1 - u) * f0[:, LEFT_ELBOW] + u * f1[:, LEFT_ELBOW], agent_t)


# --- the agents' arms (their kinematics: mirrorlab.human.arms) ----------------------
TORSO_CONTINUITY = 0.002
"""m^2 per rad^2: what a change of the torso's shoulder angles from the previous frame costs in
:func:`retarget_humanoid`, against the squared elbow and wrist distances (m^2): a 1 rad jump is
taken only where it brings them about 45 mm nearer"""


def _torso_pointing(gamma: np.ndarray, target: np.ndarray, sign: float) -> list[np.ndarray]:
    """The two (pitch, roll) (T, 2) that turn the torso arm's vector ``(sin gamma, 0, -cos gamma)`` (its own
    frame: gamma forward of hanging) onto the unit ``target`` (T, 3); ``sign`` +1 left, -1 right.

    The arm's frame is ``Ry(-p) Rx(sign r)``: with ``th = sign r``, ``Rx(th)`` gives
    ``(sin g, sin th cos g, -cos th cos g)``, so ``th = asin(t_y / cos g)`` or ``pi - asin(...)``, and ``Ry(-p)``
    turns its (x, z) part by ``p``: ``p = atan2(t_z, t_x) - atan2(-cos th cos g, sin g)``.
    """
    cg, sg = np.cos(gamma), np.sin(gamma)
    a = np.arcsin((target[:, 1] / np.maximum(cg, 1e-12)).clip(-1.0, 1.0))
    out = []
    for th in (a, np.pi - a):
        pitch = _wrap(np.arctan2(target[:, 2], target[:, 0]) - np.arctan2(-np.cos(th) * cg, sg))
        out.append(np.stack([pitch, sign * _wrap(th)], 1))
    return out


def retarget_humanoid(upper: np.ndarray, forearm: np.ndarray, elbow: np.ndarray, side: str,
                      ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The humanoid torso's (pitch, roll, elbow) for one arm: raw (T, 3) and clamped (T, 3), radians.

    ``upper``, ``forearm``: the human's unit directions (T, 3) in the agents'
    frame; ``elbow``: the human's elbow angles (T,); ``ranges``: (3, 2) limits.

    The torso's elbow takes the human's angle, and its shoulder points the
    upper arm along ``d``. Its upper arm points along
    ``(sin p cos r, s sin r, -cos p cos r)`` (``s`` = +1 left, -1 right), so
    ``r = asin(s d_y)`` and ``p = atan2(d_x, -d_z)``; ``(p + pi, pi - r)``
    points it the same way with the elbow's hinge flipped. A third candidate
    keeps the previous frame's pitch and takes the roll nearest ``d``: near
    ``|r| = pi/2`` (the arm along the pitch axis) the pitch is undefined and
    the roots' pitches swing by up to pi between frames, while hardly moving
    the arm. Frame by frame, of the candidates clamped to the limits, the one
    with the least cost is taken: the squared elbow and wrist distances to the
    human's (at the agent's lengths, m^2) plus :data:`TORSO_CONTINUITY` times
    the squared change of (pitch, roll) from the previous frame; a tie keeps
    the earlier candidate.

    The torso's arm has no twist: where the human's elbow is bent, the
    forearm's plane is fixed by (p, r), and the wrist can land off the
    human's (docs/experiments.md gives the numbers, and those of pointing the
    shoulder-to-wrist vector instead, which :func:`_torso_pointing` also solves).
    """
    sign = 1.0 if side == "left" else -1.0
    g = GEOMETRY["humanoid"][side]
    want_elbow = np.asarray(g.shoulder) + g.upper * upper
    want_wrist = want_elbow + g.forearm * forearm
    roots = [np.concatenate([pr, elbow[:, None]], 1) for pr in _torso_pointing(np.zeros(len(elbow)), upper, sign)]
    raw_out, out = np.empty((len(elbow), 3)), np.empty((len(elbow), 3))
    previous = None
    for t in range(len(elbow)):
        candidates = [root[t] for root in roots]
        if previous is not None:
            # keep the pitch, roll as near d as it allows: near |r| = pi/2 the pitch hardly moves the
            # arm, and the two roots' pitches swing by up to pi from one frame to the next
            p = previous[0]
            v = rot_y(np.array([-p]))[0].T @ upper[t]  # d in the pitched frame = Rx(sign r) (0, 0, -1)
            candidates.append(np.array([p, sign * math.atan2(v[1], -v[2]), elbow[t]]))
        best = None
        for raw in candidates:
            q = raw.clip(ranges[:, 0], ranges[:, 1])
            e, w = humanoid_fk(q[None], side)
            cost = float(np.sum((e[0] - want_elbow[t]) ** 2) + np.sum((w[0] - want_wrist[t]) ** 2))
            if previous is not None:
                cost += TORSO_CONTINUITY * float(np.sum(_wrap(q[:2] - previous[:2]) ** 2))
            if best is None or cost < best[0] - 1e-15:  # a tie keeps the earlier candidate
                best = (cost, raw, q)
        _, raw_out[t], out[t] = best
        previous = out[t]
    return raw_out, out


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


def retarget(arm: ArmPose, agent) -> Retargeted:
    """``arm`` as target sequences in ``agent``'s joint space ("humanoid" or "pepper", or its spec).

    See the module's docstring for the mapping and :func:`retarget_humanoid`,
    :func:`retarget_pepper` for each body's formulas. Pepper's steps are held
    near its joints' max speeds (its actuator's ``max_speeds``, rad/s) times
    the frame time of ``arm.times`` (the median step, s) where a limit leaves
    the choice.
    """
    from mirrorlab.envs import get_agent

    spec = get_agent(agent) if isinstance(agent, str) else agent
    if spec.name not in GEOMETRY:
        raise MirrorlabError(f"{spec.name} has no arms to retarget a clip onto: use humanoid or pepper")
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
            from mirrorlab.human.pepper_retarget import retarget_pepper  # it builds on this module's kinematics

            max_step = None if speeds is None or frame <= 0 else np.asarray(speeds, dtype=np.float64)[cols] * frame
            r, c = retarget_pepper(d, f, side, ranges[cols], rest_yaw=spec.start_pose[cols[2]], max_step=max_step)
        raw[:, cols], q[:, cols], driven[cols] = r, c, True
    return Retargeted(spec.name, q, raw, driven, human_targets(arm, spec.name), arm.times.copy())


def _side_columns(spec, side: str) -> list[int]:
    """The columns of ``spec``'s joints that arm ``side`` retargets onto (shoulder to elbow)."""
    if spec.name == "humanoid":
        return [spec.joints.index(f"{side}_{j}") for j in ("shoulder_pitch", "shoulder_roll", "elbow")]
    return [spec.joints.index(side[0].upper() + j) for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")]


def arm_from_agent(agent, q: np.ndarray, dt: float = 1 / 60) -> ArmPose:
    """The human arm pose that mimics ``agent`` at joint angles ``q`` (T, n_joints): each of the agent's
    upper arms and forearms points the human's the same way (the inverse of :func:`retarget` where no
    limit is hit: retargeting it gives ``q`` back). For pictures of a human in poses the agent can take:
    the human understanding dataset. ``times``: frames ``dt`` s apart."""
    from mirrorlab.envs import get_agent

    spec = get_agent(agent) if isinstance(agent, str) else agent
    if spec.name not in GEOMETRY:
        raise MirrorlabError(f"{spec.name} has no arms for a human to mimic: use humanoid or pepper")
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    fk = humanoid_fk if spec.name == "humanoid" else pepper_fk
    unit = lambda v: v / np.linalg.norm(v, axis=1, keepdims=True)  # noqa: E731
    parts = []
    for side in SIDES:
        elbow, wrist = fk(q[:, _side_columns(spec, side)], side)
        shoulder = np.asarray(GEOMETRY[spec.name][side].shoulder)
        # agent frame -> skeleton frame (SKELETON_TO_AGENT is a rotation: its inverse is its transpose)
        upper, forearm = unit(elbow - shoulder) @ SKELETON_TO_AGENT, unit(wrist - elbow) @ SKELETON_TO_AGENT
        parts += list(arm_from_directions(upper, forearm))
    return ArmPose(parts[0], parts[1], parts[2], parts[3], np.arange(len(q)) * dt)


def save_sequence(path, r: Retargeted, body: np.ndarray | None = None, meta: dict | None = None) -> None:
    """Write ``r`` to ``path`` (.npz) atomically: arrays ``q``, ``raw``, ``driven``, ``key_points``,
    ``times``, ``body`` (the agent's own key points at ``q``, if given) and ``meta`` (JSON text)."""
    import os
    import tempfile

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
    from mirrorlab.envs import get_agent

    spec = get_agent(agent)
    if dt is None:
        dt = spec.physics.timestep * spec.physics.frame_skip
    return retarget(resample(load_clip(name), speed=speed, dt=dt, cycles=cycles), spec)
