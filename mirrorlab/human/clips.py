"""Motion-capture clips (DeepMimic's): reading them, and playing their arms at a speed and frame time.

A clip is a human dancing (or kicking, walking...) as DeepMimic stores it, a
JSON object ``{"Loop": "wrap" | "none", "Frames": [[44 numbers], ...]}``. The
clips ship inside the pinned pybullet wheel (``pybullet_data/data/motions/
humanoid3d_*.txt``, read through :func:`clip_path`), with their skeleton,
``pybullet_data/humanoid/humanoid.urdf`` (:mod:`mirrorlab.human.skeleton`). Each frame:

| index | value |
|---|---|
| 0 | the frame's duration: seconds from this frame to the next (the last frame's is unused) |
| 1-3, 4-7 | root position, root rotation |
| 8-11, 12-15 | chest, neck |
| 16-19, 20, 21-24 | right hip, knee (angle), ankle |
| 25-28, 29 | right shoulder, right elbow (angle) |
| 30-33, 34, 35-38 | left hip, knee, ankle |
| 39-42, 43 | left shoulder, left elbow (angle) |

Quaternions are stored (w, x, y, z) (:mod:`mirrorlab.human.quaternions`),
each a joint's rotation in its parent's frame; the elbows and knees are angles
in radians. Only the arms are read (:meth:`Clip.arms`).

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
import pybullet_data

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.human.quaternions import quat_normalize, slerp
from mirrorlab.human.skeleton import ArmPose

FRAME_SIZE = 44
"""numbers per frame of a DeepMimic humanoid clip"""
RIGHT_SHOULDER, RIGHT_ELBOW = slice(25, 29), 29
"""a frame's columns of the right shoulder's quaternion and the right elbow's angle"""
LEFT_SHOULDER, LEFT_ELBOW = slice(39, 43), 43
"""a frame's columns of the left shoulder's quaternion and the left elbow's angle"""
LOOPS = ("wrap", "none")
"""a clip's ``Loop``: played again from its start ("wrap") or once"""
CLIP_PREFIX = "humanoid3d_"
"""clip files are ``humanoid3d_NAME.txt``; the other files there are other skeletons"""


def motions_folder() -> Path:
    """The folder of DeepMimic's clips inside the installed pybullet wheel."""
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

