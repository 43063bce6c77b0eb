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
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from mirrorlab.core.errors import MirrorlabError, unknown_name

SKIP_FRAMES = 20
"""frames at the start of each sequence left out of the fractions and the mean (the approach)"""
MAX_LAG = 30
"""the largest shift, in frames, :func:`lag` tries"""
REACHED_FROM = 10
"""the rate n from which the fraction of targets reached in their n frames is reported"""
POTENTIALS = ("euclidean", "sum-abs")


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
        from mirrorlab.core.checkpoint import atomic_write_text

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
    from mirrorlab.envs.moving import TRACKING_KEYS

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
    the float32 rounding each action gets, so the counts are the one-lane counts (tests/test_tracking.py).
    """
    from tqdm import tqdm

    from mirrorlab import envs as mirror_envs
    from mirrorlab.evaluation.still import as_exact, make_test_env, understanding_checkpoint
    from mirrorlab.envs.moving import check_moving
    from mirrorlab.core.paths import in_repo
    from mirrorlab.learning.ppo import obs_to_tensors
    from mirrorlab.envs.sequences import sequence_pool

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


# --- Table 10: the still-target policy and the tracking policy, at n = 10, 3 and 1 ----------------------------

@dataclass(frozen=True)
class TrackingRow:
    """One row of Table 10: a shipped policy following the first ``sequences`` test sequences at one rate."""

    title: str
    checkpoint: str
    """under ``data/``: ``reacher-tracking/last.pt``"""
    moving: int
    targets: str = "ground-truth"
    """"understand": the target states the understanding network reads from every target image"""
    sequences: int = 100
    lead: float | None = None
    """frames the policy leads its target by (:class:`mirrorlab.evaluation.lead.Lead`); None: it acts as trained"""

    @property
    def agent(self) -> str:
        """"reacher", "humanoid" or "pepper": the title's first word"""
        return self.title.split(",")[0]

    def command(self, seed: int = 1) -> str:
        """The command that prints this row, agents starting from ``seed``."""
        return (f"python -m mirrorlab evaluate data/{self.checkpoint} --moving {self.moving} --sequences "
                f"{self.sequences} --seed {seed}" + (" --targets understand" if self.targets == "understand" else "")
                + (f" --lead {self.lead:g}" if self.lead is not None else ""))


MOVING_LANES = 25
"""sequences :func:`evaluate_moving` follows side by side by default"""

TABLE_10_SEED = 1
"""the agents' start poses in Table 10 (the test sequences are the test pool's first)"""
TABLE_10_SEQUENCES = {1: 100, 3: 10, 10: 3}
"""test sequences per rate (a sequence is 300 poses, each shown n frames): 30,000, 9,000 and 9,000 frames a row"""
TABLE_10_UNDERSTOOD_SEQUENCES = {1: 30, 3: 10, 10: 3}
"""the same on understood targets: 9,000 frames at every rate. Every target picture is read by the float64
understanding network, and n = 1 shows a new one every frame: 100 sequences made that group of rows the
longest job of ``make reproduce`` (168 s of its 657)"""
LEAD_VALIDATION_SEED = 12
"""the seed of the random movement recorded as the lead's validation sequences (never trained on or reported)"""
LEAD_VALIDATION_SEQUENCES = 30
LEAD_VALIDATION_START_SEED = 10001
"""the agents' start poses on the validation sequences"""


LAG_BOUND = 2
"""frames: the most a tracker may lag its target at n = 1 (the lag :func:`choose_lead` holds a lead to). A tracker
"follows" a target when it is where the target was at most this many frames ago; the mean potential alone
would trade frames of lag for a millimetre (docs/decisions.md, "Tracking")"""


def choose_lead(policy, env: str, env_kwargs: dict, leads,
                sequences: int = LEAD_VALIDATION_SEQUENCES, lag_bound: int = LAG_BOUND) -> tuple[int, list]:
    """The rule that sets a tracker's lead, on ``sequences`` validation sequences at n = 1 (random movement of
    :data:`LEAD_VALIDATION_SEED`, recorded here, exact evaluation): of the ``leads`` (frames) whose led policy
    lags at most ``lag_bound`` frames, the one with the smallest mean potential; when none does, the one with the
    smallest lag (then the smallest mean potential). A tie goes to the smaller lead.
    Returns (that lead, each lead's summary)."""
    import tempfile

    from mirrorlab.envs import get_agent
    from mirrorlab.evaluation.lead import Lead
    from mirrorlab.envs.sequences import record_sequences

    with tempfile.TemporaryDirectory() as tmp:
        validation = Path(tmp) / "validation-sequences.npz"
        record_sequences(get_agent(env), sequences, 300, seed=LEAD_VALIDATION_SEED).save(validation)
        swept = [evaluate_moving(Lead(policy, k), env, env_kwargs, moving=1, sequences=sequences,
                                 sequence_set=validation, seed=LEAD_VALIDATION_START_SEED).summary() for k in leads]
    following = [i for i in range(len(leads)) if swept[i]["lag_frames"] <= lag_bound]
    if following:
        best = min(following, key=lambda i: swept[i]["mean_potential"])  # a tie: the first, the smaller lead
    else:
        best = min(range(len(leads)), key=lambda i: (swept[i]["lag_frames"], swept[i]["mean_potential"]))
    return leads[best], swept


TRACKING_LEAD = 1
"""frames the reacher's tracking policy leads its target by in Table 10, :func:`choose_lead`'s pick
(a test checks it): on the 30 validation sequences (seed 12, never reported) at n = 1 leads of 0, 1, 2, 3, 4 frames
gave lags of 2, 2, 1, 1, 0 and mean potentials of 0.0212, 0.0204, 0.0213, 0.0240, 0.0279 m: every lead lags at most
:data:`LAG_BOUND` frames, and 1 has the smallest mean (docs/decisions.md, "Tracking")"""
HUMANOID_LEAD = 1
"""frames the humanoid's tracking policy leads its target by, :func:`choose_lead`'s pick (a test
checks it): on 30 validation sequences of the torso's random movement (seed 12, never reported) at n = 1, leads of
0, 1, 2, 3, 4, 5, 6 frames gave 97.7, 98.3, 98.2, 97.4, 88.5, 69.3, 49.8 % of frames under 0.1, mean potentials of
0.0437, 0.0241, 0.0300, 0.0492, 0.0695, 0.0880, 0.1054 m and lags of 1, 0, 0, 0, 0, 0, 0: 1 is the smallest mean of
those lagging at most :data:`LAG_BOUND` frames"""
TABLE_10_POLICIES = (("reacher", "static, the reward alone (Table 7's velocity run)", "reacher-velocity/best.pt", None),
                     ("reacher", "static modular (Table 8's, taught by its controller)", "reacher-modular/last.pt",
                      None),
                     ("reacher", "tracking", "reacher-tracking/last.pt", None),
                     *((("reacher", f"tracking, leading by {TRACKING_LEAD} frame{'s' * (TRACKING_LEAD != 1)}",
                         "reacher-tracking/last.pt", TRACKING_LEAD),) if TRACKING_LEAD else ()),
                     ("humanoid", "static (Table 8's humanoid row)", "humanoid-modular/best.pt", None),
                     ("humanoid", "tracking", "humanoid-tracking/last.pt", None),
                     ("humanoid", f"tracking, leading by {HUMANOID_LEAD} frame{'s' * (HUMANOID_LEAD != 1)}",
                      "humanoid-tracking/last.pt",
                      HUMANOID_LEAD),
                     ("pepper", "static (mean zero at the target)", "pepper-random/best.pt", None),
                     ("pepper", "tracking", "pepper-tracking/last.pt", None))
"""the policies Table 10 compares: (agent, title, checkpoint under data/, lead in frames or None); a tracker whose
rule picks no lead has no led row. The reacher's still-target policy is there twice: as the thesis trained it (the
reward alone) and as Table 8's row is trained (kickstarted by the controller that closes the gap within a frame,
which makes it follow a moving target too)"""


def _rows():
    rows = []
    for targets in ("ground-truth", "understand"):
        counts = TABLE_10_SEQUENCES if targets == "ground-truth" else TABLE_10_UNDERSTOOD_SEQUENCES
        for agent, title, ckpt, lead in TABLE_10_POLICIES:
            if targets == "understand" and agent != "reacher":
                continue  # the understanding networks of the humanoid and Pepper are not made yet
            for n in (10, 3, 1):
                rows.append(TrackingRow(f"{agent}, {title}", ckpt, n, targets, counts[n], lead))
    return tuple(rows)


TABLE_10 = _rows()
"""Table 10's rows: each policy at n = 10, 3, 1 on the true target states, and the reacher's on the
understood ones"""


def table_10(rows=TABLE_10, seed: int = TABLE_10_SEED, data: str | Path | None = None,
             progress: bool = False, at_most: int | None = None) -> list[dict]:
    """Evaluate every row (:func:`evaluate_moving` on its first ``row.sequences`` test sequences, exact;
    ``at_most``: no more than that many, for a quick look); one summary dict per row, with its ``title``,
    ``checkpoint`` and the command that prints it. Rows whose checkpoint did not ship are left out."""
    from dataclasses import replace

    from mirrorlab.core.paths import DATA
    from mirrorlab.learning.loaders import load_policy

    data = Path(data) if data is not None else DATA
    results, loaded = [], {}
    for row in rows:
        if not (data / row.checkpoint).exists():
            continue
        if at_most is not None:
            row = replace(row, sequences=min(row.sequences, at_most))
        if row.checkpoint not in loaded:  # a policy serves several rows: load it once
            loaded[row.checkpoint] = load_policy(data / row.checkpoint)
        policy, ckpt = loaded[row.checkpoint]
        if row.lead is not None:
            from mirrorlab.evaluation.lead import Lead

            policy = Lead(policy, row.lead)
        summary = evaluate_moving(policy, ckpt["env"], ckpt["env_kwargs"], moving=row.moving,
                                  sequences=row.sequences, seed=seed, targets=row.targets,
                                  progress=progress).summary()
        results.append({"title": row.title, "checkpoint": row.checkpoint, "command": row.command(seed), **summary})
    return results


def table_10_markdown(results: list[dict]) -> str:
    """Table 10's results (:func:`table_10`) as a markdown table, one line per row."""
    def pct(x):
        return "-" if x is None else f"{100 * x:.1f} %"

    lines = ["| policy | targets | n | sequences | under 0.1 | mean potential | lag (frames) | targets reached |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['title']} | {r['targets']} | {r['moving']} | {r['sequences']} | "
                     f"{pct(r['fraction_under_threshold'])} | {r['mean_potential']:.4f} | {r['lag_frames']} | "
                     f"{pct(r['targets_reached'])} |")
    return "\n".join(lines) + "\n"


# --- the dance's measures: a whole trajectory against its targets ----------------------------------------------
# Shapes: T frames; joint angles (T, n) in radians; key points (T, K, 3) in metres (the agents' frame). Every mean
# is over all frames given and all joints or points given. A frame's distance (frame_distances) is the mirror
# env's potential D, and the threshold 0.1 is the pose evaluation's. signed_lag, unlike lag above, also tries
# negative shifts (an agent ahead of its target) and uses every frame.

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


TEST_MOVING = 1
"""the rate of the periodic tracking test: a new pose every frame, the hardest"""
TEST_SEQUENCES = 4
"""sequences of the periodic tracking test (the first of the test pool: 1,200 frames, about 2 s)"""


def tracking_test(policy, env: str, env_kwargs: dict) -> dict:
    """The periodic tracking test of a run trained on moving targets: the first
    :data:`TEST_SEQUENCES` sequences of the test pool at n = :data:`TEST_MOVING`, exact;
    the log's ``test_tracking_under`` (fraction of frames under 0.1) and
    ``test_tracking_lag`` (frames). Logged only: best.pt is picked on still poses."""
    s = evaluate_moving(policy, env, env_kwargs, moving=TEST_MOVING, sequences=TEST_SEQUENCES, seed=0).summary()
    return {"test_tracking_under": s["fraction_under_threshold"], "test_tracking_lag": s["lag_frames"]}
