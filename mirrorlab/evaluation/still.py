"""Pose evaluation: how many target poses does a policy reach? (thesis 3.6, Table 8)

The thesis code's protocol, which mirrorlab uses by default:

- for each of ``poses`` targets, the agent starts again from its start pose;
- the potential is the Euclidean distance between the agent's and the
  target's pose features (metres for key points, radians for joint angles);
- a pose is reached when the potential stays under ``threshold`` (0.1) for
  ``hold`` (50) consecutive frames;
- the target changes when it is reached or after ``max_frames`` (300) frames.

The thesis text describes the potential as the sum of absolute distances;
``potential="sum-abs"`` measures that instead (a stricter test: the sum of
absolute values is never smaller than the Euclidean norm).

Targets come from the ``test`` pose pool by default, which training never
samples, drawn with the evaluation seed.

The evaluation is exact by default: the policy (and an understanding
network) act in float64 on a copy of their weights, and each action is
rounded to float32 before the physics gets it. In float32 the matrix
products sum in an order that depends on the CPU's vector unit, the thread
count and the batch, so actions on two machines differ by ~1e-7; over 300
frames a pose that hovers at the threshold can then flip (measured: Table
6's run 1 held the hurray pose 0/10 on one x86 CPU and 10/10 on another).
In float64 those differences are ~1e-16 and vanish in the rounding, so the
same checkpoint and seed give the same count on any x86 machine and thread
count (tested). ``exact=False`` acts in float32, as training does.

``targets="understand"`` is Table 8's "understanding" rows: the policy's
target state is what the understanding network sees in the target image
(:class:`mirrorlab.learning.understanding.UnderstoodTargets`), never the true one;
success is still measured against the true target.
"""
from __future__ import annotations

import copy
import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mirrorlab import envs as mirror_envs
from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.envs.moving import TRACKING_KEYS
from mirrorlab.core.paths import DATA, in_repo
from mirrorlab.learning.plain_regions import FrameMemo
from mirrorlab.learning.ppo import Policy, obs_to_tensors
from mirrorlab.learning.understanding import UnderstoodTargets, shared_guesses
from mirrorlab.learning.loaders import load_understanding

POTENTIALS = ("euclidean", "sum-abs")
TARGET_SOURCES = ("ground-truth", "understand")
"""where the policy's target state comes from at test time"""
PIXEL_LANES = 25
"""poses a pixel policy tries side by side in :func:`evaluate_poses` (one batch per frame)"""


@dataclass
class PoseEvaluation:
    """The outcome of :func:`evaluate_poses`. ``traces[i]`` is pose i's potential per frame."""

    reached: int
    attempted: int
    frames_to_reach: list = field(default_factory=list)
    """frames until pose i counted as reached (its hold completed), or None"""
    traces: list = field(default_factory=list)
    settings: dict = field(default_factory=dict)

    @property
    def success_rate(self) -> float:
        return self.reached / self.attempted if self.attempted else 0.0

    def summary(self) -> dict:
        done = [f for f in self.frames_to_reach if f is not None]
        final = [t[-1] for t in self.traces]
        return {
            "reached": self.reached, "attempted": self.attempted,
            "success_rate": round(self.success_rate, 4),
            "mean_frames_to_reach": round(float(np.mean(done)), 1) if done else None,
            "median_final_potential": round(float(np.median(final)), 4) if final else None,
            **self.settings,
        }

    def save_trace(self, path: str | Path) -> None:
        """CSV with columns pose, frame, potential, reached (for a plot like Figure 25)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["pose", "frame", "potential", "reached"])
            for i, trace in enumerate(self.traces):
                reached = int(self.frames_to_reach[i] is not None)
                for t, d in enumerate(trace):
                    w.writerow([i, t + 1, f"{d:.5f}", reached])


@torch.no_grad()
def evaluate_poses(policy: Policy, env: str = "reacher", env_kwargs: dict | None = None, poses: int = 100,
                   seed: int = 1, threshold: float = 0.1, hold: int = 50, max_frames: int = 300,
                   potential: str = "euclidean", pose_set: str = "test", targets: str = "ground-truth",
                   deterministic: bool = True, progress: bool = False,
                   understanding: str | Path | None = None, lanes: int | None = None,
                   exact: bool = True, start_noise: float = 0.0) -> PoseEvaluation:
    """Run the pose-evaluation protocol on ``poses`` targets; see the module docstring.

    ``understanding``: the understanding network's checkpoint for
    ``targets="understand"`` (default: the shipped ``data/<env>-understanding/best.pt``).

    ``start_noise``: each attempt starts from the env's start pose moved by uniform noise of
    this half-width (radians) in every joint, kept inside the joint ranges and drawn from its own
    generator seeded with ``seed`` (the targets stay the same). Pepper starts at StandInit exactly,
    so tries at one named pose are otherwise one episode repeated; 0 (the default) adds nothing.

    ``lanes``: how many poses run side by side, each in its own env, so the policy
    acts on a batch of up to ``lanes`` observations at once. The starts and targets
    are the sequential protocol's all the same: every one is drawn first, from one
    env seeded with ``seed``, one reset per pose. ``lanes=1`` is the one-pose-at-a-time
    loop. The default is :data:`PIXEL_LANES` for an exact evaluation or a policy that reads
    pictures, and 1 for a state policy in float32 or a NAOqi backend (one robot). A batch sums its floats in another order:
    in float32 its actions are ~1e-6 apart from one pose's, which flips a few of Pepper's poses
    that hover near the threshold (93 -> 91 random poses on one row with 25 lanes); in float64
    they are ~1e-16 apart, far under the float32 rounding every action gets, and every count
    stays the one-lane count (measured on every shipped state row). Lanes save the policy's
    per-call cost: the semi-modular row's 100 poses took 71 s in one lane and 28 s in 25.
    """
    if potential not in POTENTIALS:
        raise unknown_name("potential", potential, POTENTIALS)
    if start_noise < 0:
        raise MirrorlabError(f"start_noise {start_noise}: give a half-width of 0 or more (radians)")
    if poses < 1 or seed < 0:
        # 0 poses would report a success rate of 0/0; gymnasium refuses a negative seed only deep in a reset
        raise MirrorlabError(f"poses {poses}, seed {seed}: give at least 1 pose and a seed of 0 or more")
    one_robot = (env_kwargs or {}).get("backend", "pybullet") != "pybullet"  # a NAOqi backend drives one robot
    if lanes is None:
        pixels = bool({"image", "target_image"} & set(policy.obs_keys))
        lanes = 1 if one_robot else PIXEL_LANES if pixels or (exact and isinstance(policy, torch.nn.Module)) else 1
    if lanes < 1:
        raise MirrorlabError(f"lanes {lanes} must be at least 1 (poses run side by side)")
    if lanes > 1 and one_robot:
        raise MirrorlabError(f"lanes {lanes}: the {env_kwargs['backend']} backend drives one robot, so its poses run "
                             f"one at a time: give lanes=1")
    # a stand-in that is not a torch module (it only has act()) is fed float32, as it always was
    exact = exact and isinstance(policy, torch.nn.Module)
    dtype = torch.float64 if exact else torch.float32
    policy = as_exact(policy) if exact else policy
    kwargs = dict(env_kwargs or {})
    if pose_set in mirror_envs.get_agent(env).named_poses:
        # a named static pose (Pepper's "hurray"): the same target every time
        kwargs.update(episode_frames=max_frames, targets=pose_set)
        kwargs.pop("poses", None)
    else:
        kwargs.update(poses=pose_set, episode_frames=max_frames, targets="visited")
    env_name = env
    envs = []
    traces: list = [None] * poses
    frames_to_reach: list = [None] * poses
    try:
        for _ in range(max(1, min(lanes, poses))):
            envs.append(make_test_env(policy, env_name, kwargs, targets, understanding, exact=exact))
        schedule = pose_schedule(envs[0], poses, seed, start_noise)
        waiting = iter(range(poses))
        running: dict[int, _Attempt] = {}  # lane -> the pose it is on

        def next_pose(lane: int) -> None:
            i = next(waiting, None)
            if i is None:
                running.pop(lane, None)
                return
            start_q, target_q = schedule[i]
            obs, _ = envs[lane].reset(options={"start_pose": start_q, "target_pose": target_q})
            running[lane] = _Attempt(i, obs)

        for lane in range(len(envs)):
            next_pose(lane)
        # a pixel network convolves a target image once per pose, not once per frame (networks.PixelPolicyNet):
        # each pose's index is its target's number, and the float64 copy keeps the parts between frames; it
        # names the lane's episode too, so each frame computes only the windows whose pixels changed
        target_ids = "target_image" in policy.obs_keys
        if exact and target_ids and hasattr(getattr(policy, "net", None), "target_memo"):
            policy.net.target_memo = {}
            policy.net.frame_memo = FrameMemo()
        with tqdm(total=poses, disable=not progress, desc="poses", unit="pose") as bar:
            while running:
                order = list(running)
                batch = {k: np.stack([running[lane].obs[k] for lane in order]) for k in policy.obs_keys}
                # float64 actions rounded to float32 (exact) or float32 ones: the same numbers the env gets
                x = obs_to_tensors(batch, policy.obs_keys, "cpu", dtype)
                if target_ids:
                    x["target_id"] = torch.tensor([running[lane].pose for lane in order])
                actions = policy.act(x, deterministic).float().numpy()
                for lane, action in zip(order, actions):
                    attempt = running[lane]
                    attempt.obs, _, _, _, info = envs[lane].step(action)
                    if potential == "euclidean":
                        d = info["potential"]
                    else:
                        base = envs[lane].unwrapped
                        d = float(np.abs(base.features - base.target_features).sum())
                    attempt.trace.append(d)
                    attempt.run = attempt.run + 1 if d < threshold else 0
                    held = attempt.run >= hold
                    if held or len(attempt.trace) >= max_frames:
                        traces[attempt.pose] = attempt.trace
                        frames_to_reach[attempt.pose] = len(attempt.trace) if held else None
                        bar.update()
                        next_pose(lane)
    finally:
        for e in envs:
            e.close()
    settings = {"threshold": threshold, "hold_frames": hold, "max_frames": max_frames, "potential": potential,
                "pose_set": pose_set, "seed": seed, "targets": targets, "deterministic": deterministic,
                "precision": "float64" if exact else "float32"}
    if start_noise:
        settings["start_noise"] = start_noise
    if targets == "understand":
        settings["understanding"] = in_repo(understanding_checkpoint(env_name, understanding))
    reached = sum(f is not None for f in frames_to_reach)
    return PoseEvaluation(reached, poses, frames_to_reach, traces, settings)


@dataclass
class _Attempt:
    """One pose being tried in a lane: its index, the last observation, the run of frames under the threshold."""

    pose: int
    obs: dict
    run: int = 0
    trace: list = field(default_factory=list)


def pose_schedule(env, poses: int, seed: int, start_noise: float = 0.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """(start pose, target pose) in radians for each of ``poses`` attempts, drawn as the
    sequential protocol draws them: ``env`` reset with ``seed`` once, then once per pose.

    Steps draw nothing from the env's generator, so these are the poses one env would
    meet trying them one after another. ``start_noise`` > 0 moves each start by uniform
    noise of that half-width per joint (clipped to the ranges), from a generator of its own
    seeded with ``seed``: the env's draws, and so the targets, are unchanged.
    """
    base = env.unwrapped  # its own reset: a wrapper's work on the observation is not needed here
    noise = np.random.default_rng(seed) if start_noise > 0 else None
    low, high = base.agent.ranges.T
    schedule = []
    for i in range(poses):
        base.reset(seed=seed if i == 0 else None)
        start = base.start_q.copy()
        if noise is not None:
            start = np.clip(start + noise.uniform(-start_noise, start_noise, size=start.shape), low, high)
        schedule.append((start, base.target_q.copy()))
    return schedule


def as_exact(module: torch.nn.Module) -> torch.nn.Module:
    """A float64 copy of ``module`` in eval mode (the caller's network is left as it was); anything
    that is not a torch module (a stand-in with an ``act`` method) acts as it is."""
    if not isinstance(module, torch.nn.Module):
        return module

    return copy.deepcopy(module).double().eval()


def make_test_env(policy: Policy, env: str, env_kwargs: dict, targets: str = "ground-truth",
                  understanding: str | Path | None = None, exact: bool = False, wrap=None, **extra):
    """The env a policy is tested in: it observes what the policy reads, with the
    target state coming from ``targets`` ("understand": the understanding network's guess,
    in float64 with ``exact``). ``wrap(env)``: a wrapper put on the mirror env first, under
    the understanding network (the dance's human in the mirror)."""
    wrap = wrap or (lambda e: e)
    if targets not in TARGET_SOURCES:
        raise unknown_name("target source", targets, TARGET_SOURCES)
    obs_keys = policy.obs_keys
    kwargs = {**env_kwargs, **extra}
    if targets == "understand":
        if "target_state" not in obs_keys:
            raise MirrorlabError("this policy reads no target state (combined approach): evaluate it with "
                                 "--targets ground-truth, it already sees only the target image")
        net = _understanding_net(understanding, env, kwargs.get("image_size", 40))
        net = as_exact(net) if exact else net
        # the tracking inputs too come from what the network reads, never from the true target
        tracking = tuple(k for k in obs_keys if k in TRACKING_KEYS)
        obs_keys = tuple(k for k in obs_keys if k != "target_state" and k not in tracking) + ("target_image",)
        return UnderstoodTargets(wrap(mirror_envs.make(env, obs_keys=obs_keys, **kwargs)), net, tracking,
                                 guesses=shared_guesses(net))
    return wrap(mirror_envs.make(env, obs_keys=obs_keys, **kwargs))


def default_understanding(env: str) -> Path:
    """The shipped understanding network of ``env``."""
    return DATA / f"{env}-understanding" / "best.pt"


def understanding_checkpoint(env: str, path: str | Path | None = None) -> Path:
    """The understanding network ``targets="understand"`` reads: ``path``, else ``env``'s
    shipped one; an agent without one (Pepper, the humanoid) gets an error saying so."""
    if path is not None:
        return Path(path)

    shipped = default_understanding(env)
    if not shipped.is_file():
        have = sorted(p.parent.name.removesuffix("-understanding") for p in DATA.glob("*-understanding/best.pt"))
        raise MirrorlabError(f"{env} has no understanding network (shipped for: {', '.join(have) or 'none'}): "
                             f"make one with `python -m mirrorlab dataset --env {env} --out DIR` and "
                             f"`python -m mirrorlab understand --dataset DIR --out RUN`, then use --understanding "
                             f"RUN/best.pt")
    return shipped


def _understanding_net(path, env: str, image_size: int):
    net, _ = load_understanding(understanding_checkpoint(env, path), env=env, image_size=image_size)
    return net
