"""``drive``: a trained Pepper policy on whatever answers NAOqi at a URL.

The same command drives ``serve-pepper`` and a real Pepper: only ``--url``
changes (and, on a robot, ``--camera`` if the policy reads pictures). The
target is one of Pepper's named poses (the thesis's "hurray"); the episode
runs ``frames`` frames of 0.05 s, and the robot rests when it ends, fails or
is interrupted (Ctrl-C).
"""
from __future__ import annotations

import tempfile
import time

import numpy as np
import torch

from mirrorlab import envs
from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.envs.pepper_body import PEPPER
from mirrorlab.envs.sequences import SequenceSet
from mirrorlab.human import motion
from mirrorlab.learning.loaders import load_policy
from mirrorlab.learning.ppo import obs_to_tensors
from mirrorlab.naoqi.connection import DEFAULT_URL, import_qi
from mirrorlab.naoqi.backend import _AuthenticatorFactory, _first_line

REPORT_EVERY = 20
"""frames between two progress lines"""


def drive(checkpoint, url: str = DEFAULT_URL, pose: str = "hurray", clip: str | None = None, frames: int = 300,
          camera=None, crop=None, timeout: float = 5.0, user: str | None = None, password: str | None = None,
          threshold: float = 0.1, hold: int = 50, report=print, speed: float = 0.5) -> dict:
    """Run the policy in ``checkpoint`` on the robot at ``url`` towards ``pose``, or along the dance
    ``clip`` retargeted onto Pepper at ``speed`` (:mod:`mirrorlab.human.motion`: a new target every 0.05 s
    frame, the clip played once); a summary dict.

    The summary: the final potential (rad), the frame at which the potential
    had stayed under ``threshold`` for ``hold`` frames (None if never: the pose
    evaluation's test), the seconds taken and the frame rate (Hz; 20 = the
    thesis's 0.05 s frames); for a clip also the mean potential and the fraction
    of frames under ``threshold``.
    """
    moving = {}
    if clip is not None:
        targets = motion.clip_targets(clip, "pepper", speed=speed)
        folder = tempfile.mkdtemp(prefix="mirrorlab-clip-")
        path = f"{folder}/{clip}.npz"
        SequenceSet("pepper", targets.q[None].astype(np.float32), {"clip": clip, "speed": speed}).save(path)
        moving = {"moving": 1, "sequences": path}
        frames = len(targets.q)
    elif pose not in PEPPER.named_poses:
        raise unknown_name("Pepper pose", pose, PEPPER.named_poses)
    if int(frames) < 1:
        raise MirrorlabError(f"--frames {frames} must be a positive number of frames (0.05 s each)")

    policy, ckpt = load_policy(checkpoint)
    if ckpt["env"] != "pepper":
        raise MirrorlabError(f"{checkpoint} is a {ckpt['env']} policy: drive runs Pepper policies (train --env pepper)")
    kwargs = {k: v for k, v in ckpt["env_kwargs"].items() if k not in ("poses", "targets", "episode_frames")}
    env = envs.make("pepper", obs_keys=policy.obs_keys, episode_frames=int(frames), backend="naoqi", url=url,
                    camera=camera, crop=crop, timeout=timeout, user=user, password=password,
                    **({} if moving else {"targets": pose}), **moving, **kwargs)
    potentials: list[float] = []
    reached_at, run = None, 0
    try:
        obs, info = env.reset(options={"sequence": 0, "sequence_start": 0} if moving else None)
        report(f"at StandInit on {url}; target {clip or pose}: potential {info['potential']:.3f} rad")
        start = time.perf_counter()
        for t in range(int(frames)):
            batch = {k: v[None] for k, v in obs.items()}
            with torch.no_grad():
                action = policy.act(obs_to_tensors(batch, policy.obs_keys, "cpu"), True).numpy()[0]
            obs, _, _, _, info = env.step(action)
            d = float(info["potential"])
            potentials.append(d)
            run = run + 1 if d < threshold else 0
            if reached_at is None and run >= hold:
                reached_at = t + 1
            if (t + 1) % REPORT_EVERY == 0 or t + 1 == frames:
                report(f"frame {t + 1}: potential {d:.3f} rad")
        seconds = time.perf_counter() - start
    except KeyboardInterrupt:
        report("interrupted: resting the robot")
        raise
    finally:
        env.close()  # rest(): an eased move, then stiffness off
    summary = {"url": url, "pose": pose, "frames": len(potentials), "final_potential": round(potentials[-1], 4),
               "reached_at": reached_at, "min_potential": round(float(np.min(potentials)), 4),
               "seconds": round(seconds, 2), "frame_rate_hz": round(len(potentials) / seconds, 2)}
    if moving:  # a still pose's test means little on a target that moves every frame
        summary.update(pose=None, clip=clip, speed=speed, reached_at=None,
                       mean_potential=round(float(np.mean(potentials)), 4),
                       under_threshold=round(float(np.mean(np.asarray(potentials) < threshold)), 4))
    return summary


def emergency_rest(url: str = DEFAULT_URL, timeout: float = 5.0, user: str | None = None,
                   password: str | None = None) -> None:
    """``ALMotion.rest()`` on the robot at ``url`` now (an eased move to rest, then stiffness off)."""
    qi = import_qi()
    session = qi.Session()
    if user is not None:
        session.setClientAuthenticatorFactory(_AuthenticatorFactory(user, password or ""))
    try:
        session.connect(url, _async=True).value(int(timeout * 1000))
        session.service("ALMotion").rest(_async=True).value(int((timeout + 10.0) * 1000))
    except RuntimeError as e:
        raise MirrorlabError(f"could not rest the robot at {url} ({_first_line(e)}): press its emergency stop "
                             f"button (Pepper: behind its head)") from None
    finally:
        session.close()
