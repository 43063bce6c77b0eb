"""Tracking: how well a policy follows a moving target (thesis Table 10, measured).

The thesis ran its still-target policy on "a sequence of connected poses", a new target
every n frames, and judged it from videos. Here the same run is measured. Each of the
test pool's sequences (:mod:`mirrorlab.envs.sequences`, never trained on) is shown from its
first pose to its last, every pose for n frames (T poses: T * n frames), the agent
starting from its start pose; the run never resets mid-sequence.

A trace is indexed by frame t = 0 .. T*n - 1: the state after the policy's (t+1)-th
action, against the target shown while it acted, pose t // n of the sequence.

The metrics (pure functions of arrays, below; every distance in the potential's units:
metres for key points, radians for joint angles):

- :func:`fraction_under`: the fraction of frames with the potential under the threshold
  (0.1), after the first :data:`SKIP_FRAMES` (20) frames of each sequence, in which the
  agent comes from its start pose to the target;
- :func:`mean_potential`: the mean potential over the same frames;
- :func:`lag`: the shift k in frames, 0 .. :data:`MAX_LAG`, that minimises the mean
  distance between agent(t) and target(t - k): how far behind the target the agent is;
- :func:`targets_reached`, for n >= 10: the fraction of targets the potential went under
  the threshold for at least one of their n frames (targets first shown after the first
  20 frames).

:func:`evaluate_moving` runs the protocol, exact (float64) like the pose evaluation
(:mod:`mirrorlab.evaluation.still`), on the true target or, with ``targets="understand"``, on
what the understanding network reads from every target image.

Built on these: the lead rule (:mod:`mirrorlab.evaluation.lead`), Table 10's rows
(:mod:`mirrorlab.results.table_10`), the training run's periodic tracking test
(:mod:`mirrorlab.training.periodic`); the dance's measures of a whole trajectory are
:mod:`mirrorlab.dance.measures`.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mirrorlab import envs as mirror_envs
from mirrorlab.core.checkpoint import atomic_write_text
from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.core.paths import in_repo
from mirrorlab.envs.moving import TRACKING_KEYS, check_moving
from mirrorlab.envs.sequences import sequence_pool
from mirrorlab.evaluation.still import as_exact, make_test_env, understanding_checkpoint
from mirrorlab.learning.ppo import obs_to_tensors
from mirrorlab.learning.understanding import UnderstoodTargets

SKIP_FRAMES = 20
"""frames at the start of each sequence left out of the fractions and the mean (the approach)"""
MAX_LAG = 30
"""the largest shift, in frames, :func:`lag` tries"""
REACHED_FROM = 10
"""the rate n from which the fraction of targets reached in their n frames is reported"""
POTENTIALS = ("euclidean", "sum-abs")
MOVING_LANES = 25
"""sequences :func:`evaluate_moving` follows side by side by default"""


# --- the metrics ------------------------------------------------------------

def distance(agent: np.ndarray, target: np.ndarray, potential: str = "euclidean") -> np.ndarray:
    """The potential between pose features (..., F) and (..., F): shape (...,).

    "euclidean": the norm of the difference (the thesis code's); "sum-abs": the sum of the
    absolute differences (the thesis text's).
    """
    if potential not in POTENTIALS:
        raise unknown_name("potential", potential, POTENTIALS)
    d = np.asarray(agent, np.float64) - np.asarray(target, np.float64)
    return np.abs(d).sum(-1) if potential == "sum-abs" else np.linalg.norm(d, axis=-1)


def _after_skip(potential: np.ndarray, skip: int) -> np.ndarray:
    p = np.atleast_2d(np.asarray(potential, np.float64))  # (S, frames)
    if p.shape[1] <= skip:
        raise MirrorlabError(f"sequences of {p.shape[1]} frames leave none after the first {skip}: evaluate longer ones")
    return p[:, skip:]


def fraction_under(potential: np.ndarray, threshold: float = 0.1, skip: int = SKIP_FRAMES) -> float:
    """The fraction of frames with ``potential < threshold``, leaving out each sequence's first ``skip`` frames.

    ``potential``: (frames,) for one sequence or (S, frames) for S sequences (pooled:
    every counted frame weighs the same).
    """
    return float((_after_skip(potential, skip) < threshold).mean())


def mean_potential(potential: np.ndarray, skip: int = SKIP_FRAMES) -> float:
    """The mean potential over each sequence's frames after the first ``skip``: (frames,) or (S, frames)."""
    return float(_after_skip(potential, skip).mean())


def lag_curve(agent: np.ndarray, target: np.ndarray, max_lag: int = MAX_LAG, skip: int = SKIP_FRAMES,
              potential: str = "euclidean") -> np.ndarray:
    """The mean distance between agent(t) and target(t - k) for k = 0 .. ``max_lag``: shape (max_lag + 1,).

    ``agent``, ``target``: pose features (frames, F) for one sequence or (S, frames, F);
    ``target[t]`` is the target shown at frame t. Every k averages the same frames,
    t = max(skip, max_lag) .. frames - 1, so the values compare.
    """
    a, g = np.asarray(agent, np.float64), np.asarray(target, np.float64)
    if a.ndim == 2:
        a, g = a[None], g[None]
    if a.shape != g.shape:
        raise MirrorlabError(f"agent {a.shape} and target {g.shape} features differ in shape: give the same frames")
    start = max(skip, max_lag)
    if a.shape[1] <= start:
        raise MirrorlabError(f"{a.shape[1]} frames are too few for lags up to {max_lag} after {skip} frames")
    return np.array([distance(a[:, start:], g[:, start - k:a.shape[1] - k], potential).mean()
                     for k in range(max_lag + 1)])


def lag(agent: np.ndarray, target: np.ndarray, max_lag: int = MAX_LAG, skip: int = SKIP_FRAMES,
        potential: str = "euclidean") -> int:
    """The shift k in frames (0 .. ``max_lag``) that minimises the mean distance between agent(t)
    and target(t - k); the smallest such k on a tie. See :func:`lag_curve` for the shapes."""
    return int(np.argmin(lag_curve(agent, target, max_lag, skip, potential)))


def targets_reached(potential: np.ndarray, n: int, threshold: float = 0.1, skip: int = SKIP_FRAMES) -> float:
    """The fraction of targets under the threshold within their ``n`` frames.

    ``potential``: (frames,) or (S, frames), target j shown at frames j*n .. (j+1)*n - 1.
    Target j counts as reached when the potential is under ``threshold`` at one of its
    frames, at least; targets first shown before frame ``skip`` are left out.
    """
    p = np.atleast_2d(np.asarray(potential, np.float64))
    first = -(-skip // n)  # the first target shown at or after frame skip
    whole = p.shape[1] // n  # targets shown for all n of their frames
    if whole <= first:
        raise MirrorlabError(f"{p.shape[1]} frames at n = {n} hold no target after the first {skip} frames")
    shown = p[:, first * n:whole * n].reshape(p.shape[0], whole - first, n)
    return float((shown < threshold).any(axis=2).mean())


# --- the protocol -----------------------------------------------------------

@dataclass
class TrackingEvaluation:
    """The outcome of :func:`evaluate_moving`: S sequences of F = T * n frames each.

    ``potential`` (S, F); ``agent``, ``target`` (S, F, feature_dim): the agent's pose
    features after each frame and the target's shown during it; ``target_index`` (S, F)
    the pose of the sequence shown; ``q`` (S, F, n_joints): the agent's joint angles after
    each frame (radians).
    """

    moving: int
    potential: np.ndarray
    agent: np.ndarray
    target: np.ndarray
    target_index: np.ndarray
    threshold: float = 0.1
    settings: dict = field(default_factory=dict)
    q: np.ndarray | None = None

    def summary(self) -> dict:
        S, F = self.potential.shape
        p = self.settings.get("potential", "euclidean")
        return {
            "moving": self.moving, "sequences": S, "frames_per_sequence": F,
            "fraction_under_threshold": round(fraction_under(self.potential, self.threshold), 4),
            "mean_potential": round(mean_potential(self.potential), 4),
            "lag_frames": lag(self.agent, self.target, potential=p),
            "targets_reached": (round(targets_reached(self.potential, self.moving, self.threshold), 4)
                                if self.moving >= REACHED_FROM else None),
            **self.settings,
        }

    def save_trace(self, path: str | Path) -> None:
        """CSV: sequence, frame (1 = after the first action), target (pose index), potential, then the
        agent's and the target's pose features (agent_0.., target_0..): enough to recompute every metric."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        dim = self.agent.shape[-1]
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(["sequence", "frame", "target", "potential", *(f"agent_{i}" for i in range(dim)),
                    *(f"target_{i}" for i in range(dim))])
        for s in range(self.potential.shape[0]):
            for t in range(self.potential.shape[1]):
                w.writerow([s, t + 1, int(self.target_index[s, t]), f"{self.potential[s, t]:.6f}",
                            *(f"{x:.6f}" for x in self.agent[s, t]), *(f"{x:.6f}" for x in self.target[s, t])])
        atomic_write_text(path, buf.getvalue())


def tracking_inputs(policy) -> tuple[str, ...]:
    """The tracking keys (target velocity, history) ``policy`` reads; () for a still-target policy."""
    return tuple(k for k in policy.obs_keys if k in TRACKING_KEYS)


@torch.no_grad()
def evaluate_moving(policy, env: str = "reacher", env_kwargs: dict | None = None, moving: int = 1,
                    sequences: int = 100, sequence_set: str | Path = "test", seed: int = 1, threshold: float = 0.1,
                    potential: str = "euclidean", targets: str = "ground-truth", deterministic: bool = True,
                    understanding: str | Path | None = None, exact: bool = True,
                    progress: bool = False, render_size: int | None = None, on_frame=None,
                    wrap=None, lanes: int | None = None) -> TrackingEvaluation:
    """Follow the first ``sequences`` sequences of ``sequence_set``, a new pose every ``moving``
    frames; see the module docstring.

    Each sequence is one episode of T * ``moving`` frames in one env (the agent's start pose
    drawn from the env seeded with ``seed``, one reset per sequence). A still-target policy
    (no tracking input) is evaluated as the thesis did: on the moving target, reading what
    it always reads. ``exact``: the policy (and an understanding network) act in float64,
    each action rounded to float32, as :func:`mirrorlab.evaluation.still.evaluate_poses`.
    ``on_frame(env, s, t)``: called after every frame t of sequence s (with ``render_size``,
    the env renders: ``env.render()`` is agent and mirror side by side, for a video); ``wrap``: a
    wrapper for the mirror env (:func:`mirrorlab.evaluation.still.make_test_env`).

    ``lanes``: sequences followed side by side, each in its own env, so the policy acts on a batch
    (default :data:`MOVING_LANES`; 1 with ``on_frame`` or ``render_size``, whose videos show one env, and
    with a NAOqi backend, one robot).
    The agents' start poses are the one-env protocol's all the same: drawn first, one reset per
    sequence of an env seeded with ``seed``. In float64 a batch changes an action by ~1e-16, far under
    the float32 rounding each action gets, so the counts are the one-lane counts (tests/envs/test_moving.py).
    """
    n = check_moving(moving)[0]
    if n == float("inf") or n < 1:
        raise MirrorlabError(f"moving {moving}: give the frames per pose, a whole number of at least 1")
    if potential not in POTENTIALS:
        raise unknown_name("potential", potential, POTENTIALS)
    pool = sequence_pool(mirror_envs.get_agent(env), sequence_set)
    if not 1 <= sequences <= len(pool) or seed < 0:
        raise MirrorlabError(f"sequences {sequences}, seed {seed}: the sequence set holds {len(pool)} sequences; "
                             f"give 1 to {len(pool)} and a seed of 0 or more")
    frames = pool.frames * n
    dtype = torch.float64 if exact else torch.float32
    acting = as_exact(policy) if exact else policy
    kwargs = {**(env_kwargs or {}), "moving": n, "sequences": sequence_set, "episode_frames": frames}
    kwargs.pop("retry_missed", None)
    if render_size:
        kwargs.update(render_mode="rgb_array", render_size=int(render_size))
    one_robot = kwargs.get("backend", "pybullet") != "pybullet"  # a NAOqi backend drives one robot
    if lanes is None:
        lanes = 1 if on_frame is not None or render_size or one_robot else MOVING_LANES
    if lanes < 1:
        raise MirrorlabError(f"lanes {lanes} must be at least 1 (sequences followed side by side)")
    if lanes > 1 and one_robot:
        raise MirrorlabError(f"lanes {lanes}: the {kwargs['backend']} backend drives one robot, so its sequences "
                             f"run one at a time: give lanes=1")
    lanes = min(lanes, sequences)
    envs = [make_test_env(policy, env, kwargs, targets, understanding, exact=exact, wrap=wrap)]
    base = envs[0].unwrapped
    shape = (sequences, frames)
    pot, index = np.zeros(shape), np.zeros(shape, dtype=np.int64)
    agent_f, target_f = np.zeros(shape + (base.agent.feature_dim,)), np.zeros(shape + (base.agent.feature_dim,))
    q = np.zeros(shape + (base.agent.n_joints,))
    try:
        starts = []  # each sequence's start pose, drawn as one env trying them one after another draws them
        for s in range(sequences):
            base.reset(seed=seed if s == 0 else None, options={"sequence": s, "moving": n, "sequence_start": 0})
            starts.append(base.start_q.copy())
        if isinstance(envs[0], UnderstoodTargets):
            # every target picture the sequences will show (each shows all its poses), read in batches first
            envs[0].read_ahead(base.picture_at(q) for q in pool.q[:sequences].reshape(-1, base.agent.n_joints))
        while len(envs) < lanes:
            envs.append(make_test_env(policy, env, kwargs, targets, understanding, exact=exact, wrap=wrap))
        with tqdm(total=sequences, disable=not progress, desc="sequences", unit="sequence") as bar:
            for first in range(0, sequences, lanes):
                group = list(range(first, min(first + lanes, sequences)))
                obs = [envs[j].reset(options={"start_pose": starts[s], "sequence": s, "moving": n,
                                              "sequence_start": 0})[0] for j, s in enumerate(group)]
                for t in range(frames):
                    batch = {k: np.stack([np.asarray(o[k]) for o in obs]) for k in policy.obs_keys}
                    actions = acting.act(obs_to_tensors(batch, policy.obs_keys, "cpu", dtype), deterministic)
                    actions = actions.float().numpy()
                    for j, s in enumerate(group):
                        test_env = envs[j]
                        lane = test_env.unwrapped
                        target_f[s, t] = lane.target_features  # the target shown while the policy acts
                        obs[j], _, terminated, truncated, info = test_env.step(actions[j])
                        agent_f[s, t] = lane.features
                        q[s, t] = lane.world.joint_state()[0]
                        index[s, t] = info["target_index"]
                        pot[s, t] = info["potential"] if potential == "euclidean" else distance(
                            lane.features, target_f[s, t], potential)
                        if on_frame is not None:
                            on_frame(test_env, s, t)
                        if terminated or (truncated and t < frames - 1):
                            raise MirrorlabError(f"the env ended sequence {s} at frame {t + 1} of {frames}: a "
                                                 f"moving-target episode runs to the sequence's end")
                bar.update(len(group))
    finally:
        for e in envs:
            e.close()
    inputs = tracking_inputs(policy)
    settings = {
        "threshold": threshold, "potential": potential, "sequence_set": str(sequence_set), "seed": seed,
        "targets": targets, "deterministic": deterministic, "precision": "float64" if exact else "float32",
        "skip_frames": SKIP_FRAMES, "max_lag": MAX_LAG,
        "tracking_input": ", ".join(inputs) if inputs else (
            "none: a still-target policy, evaluated as the thesis did (Table 10): on the moving target, "
            "reading one target state at a time"),
    }
    if targets == "understand":
        settings["understanding"] = in_repo(understanding_checkpoint(env, understanding))
    return TrackingEvaluation(n, pot, agent_f, target_f, index, threshold, settings, q)
