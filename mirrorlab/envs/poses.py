"""Target poses: the agent's own, visited while it moves at random.

The thesis code did not draw targets as random joint angles: it let the agent
move under uniform random actions and stored the poses it passed through
(section 3.7). :func:`random_movement` does the same in a world of its own.
One difference, on purpose: each random action is held for ``hold`` frames.
Resampled every frame (``hold=1``, the thesis code) the damped reacher
jitters near its start pose and the "random" targets barely differ; held for
10 frames (0.165 s) the visited poses cover the workspace.

Two named pools per agent: the ``train`` pool (seed 0) serves training, the
``test`` pool (seed 1) serves pose evaluation, so evaluation poses are never
training targets. They ship in ``data/poses/<agent>-<pool>.npz``, because
making one costs 20,000 frames of physics (about 30 s for Pepper) in every
process that trains or evaluates; ``python -m mirrorlab poses --pool test
--env pepper`` remakes one, and a test checks that the shipped files are what
random movement makes today. Without the file a pool is made on demand; either
way it is cached per process. A pool can be saved as ``.npz`` (arrays ``q``
and ``features``, plus metadata) and loaded back.
"""
from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mirrorlab.envs.body import AgentSpec
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.core.paths import DATA
from mirrorlab.envs.world import PybulletWorld

POOL_SEEDS = {"train": 0, "test": 1}
"""the random-movement seed behind each named pool"""
POOL_SIZE = 2000
"""poses per named pool"""
POOL_HOLD = POOL_EVERY = 10
"""a named pool's random actions are held 10 frames, and a pose is recorded every 10 frames"""


@dataclass
class PoseSet:
    """Poses of one agent.

    ``q``: joint angles, shape (N, n_joints), radians.
    ``features``: the matching pose features, shape (N, feature_dim)
    (metres for key points, radians for joint angles).
    """

    agent: str
    q: np.ndarray
    features: np.ndarray
    meta: dict

    def __len__(self) -> int:
        return len(self.q)

    def save(self, path: str | Path) -> None:
        """Write atomically: a crash leaves the old file or the new one, never half."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, q=self.q, features=self.features,
                     meta=np.array(json.dumps({"agent": self.agent, **self.meta})))
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str | Path, agent: AgentSpec | None = None) -> "PoseSet":
        path = Path(path)
        if not path.is_file():
            raise MirrorlabError(f"pose set {path} does not exist: make one with `python -m mirrorlab poses`")
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                q, features = z["q"], z["features"]
        except Exception as e:  # noqa: BLE001 - any failure to read means a bad file
            raise MirrorlabError(f"pose set {path} is not a readable mirrorlab pose file ({e})") from None
        name = meta.pop("agent")
        if agent is not None and (name != agent.name or q.shape[1] != agent.n_joints):
            raise MirrorlabError(f"pose set {path} is for agent {name!r}, not {agent.name!r}")
        return cls(name, q, features, meta)


def balanced_weights(q: np.ndarray, ranges: np.ndarray, k: int = 20) -> np.ndarray:
    """Sampling weights that flatten a pose set's density over the joint space.

    Random movement visits some regions often (the middle of the ranges) and
    some rarely (a fully bent elbow: 3 % of the humanoid's visited poses).
    Each pose is weighted by 1 / (number of poses within r of it), with r the
    median distance to the ``k``-th nearest neighbour and distances measured
    in joint angles divided by each joint's range (so every joint counts
    alike). The rare regions come up about as often as the common ones, and
    every target is still a pose the body took.

    ``q``: (N, n_joints) radians; ``ranges``: (n_joints, 2) radians.
    Returns (N,) weights summing to 1.
    """
    x = q / (ranges[:, 1] - ranges[:, 0])
    sq = (x * x).sum(1)
    k = min(k, len(x) - 1)

    def distances(rows: slice) -> np.ndarray:
        # squared distances by the Gram trick, a block of rows at a time, so memory
        # stays (block, N) for a big pose file, never (N, N, n_joints)
        d2 = sq[rows, None] + sq[None, :] - 2.0 * x[rows] @ x.T
        return np.sqrt(np.maximum(d2, 0.0))

    blocks = [slice(i, i + 2048) for i in range(0, len(x), 2048)]
    r = float(np.median(np.concatenate([np.sort(distances(b), axis=1)[:, k] for b in blocks])))
    counts = np.concatenate([(distances(b) <= r).sum(1) for b in blocks])
    w = 1.0 / counts  # each pose counts itself: never a division by 0
    return w / w.sum()


def random_movement(agent: AgentSpec, n: int, seed: int, hold: int = 10, every: int = 10) -> PoseSet:
    """``n`` poses visited by ``agent`` under uniform random actions.

    The body starts at its start pose and moves continuously for ``n * every``
    frames; each action is uniform in [-1, 1]^n_joints and held for ``hold``
    frames; a pose is recorded every ``every`` frames. Deterministic by seed.
    """
    rng = np.random.default_rng(seed)
    world = PybulletWorld(agent)
    try:
        world.set_pose(agent.sample_start(rng))
        qs, fs = [], []
        action = np.zeros(agent.n_joints)
        for frame in range(n * every):
            if frame % hold == 0:
                action = rng.uniform(-1.0, 1.0, agent.n_joints)
            agent.actuator.frame(world, action, agent.physics.frame_skip)
            if frame % every == every - 1:
                qs.append(world.joint_state()[0])
                fs.append(world.features())
    finally:
        world.close()
    meta = {"seed": seed, "hold": hold, "every": every, "source": "random movement"}
    return PoseSet(agent.name, np.array(qs), np.array(fs), meta)


def pool_meta(split: str) -> dict:
    """The metadata a named pool's file must carry (what :func:`random_movement` records)."""
    return {"seed": POOL_SEEDS[split], "hold": POOL_HOLD, "every": POOL_EVERY, "source": "random movement"}


def pool_path(agent_name: str, split: str) -> Path:
    """Where the named pool ``split`` of ``agent_name`` ships: ``data/poses/<agent>-<split>.npz``."""
    return DATA / "poses" / f"{agent_name}-{split}.npz"


def make_named_pool(agent: AgentSpec, split: str) -> PoseSet:
    """The named pool made afresh by random movement (what the shipped file holds)."""
    return random_movement(agent, POOL_SIZE, POOL_SEEDS[split], hold=POOL_HOLD, every=POOL_EVERY)


_NAMED: dict[tuple, object] = {}


def once(key: tuple, make):
    """What ``make()`` returns, made once per ``key`` in this process (the named pools, read once)."""
    if key not in _NAMED:
        _NAMED[key] = make()
    return _NAMED[key]


def _named_pool(agent: AgentSpec, split: str) -> PoseSet:
    agent_name, path = agent.name, pool_path(agent.name, split)
    if not path.is_file():
        return make_named_pool(agent, split)
    pool = PoseSet.load(path, agent)
    if len(pool) != POOL_SIZE or pool.meta != pool_meta(split):
        # a pool made with other settings would silently change every target: refuse it
        raise MirrorlabError(f"pose pool {path} was made with other settings ({len(pool)} poses, {pool.meta}): "
                             f"remake it with `python -m mirrorlab poses --pool {split} --env {agent_name}`")
    return pool


def pose_pool(agent: AgentSpec, poses: str | Path) -> PoseSet:
    """The pose set named ``"train"`` or ``"test"``, or loaded from an ``.npz`` path."""
    if isinstance(poses, str) and poses in POOL_SEEDS:
        return once(("poses", agent.name, poses), lambda: _named_pool(agent, poses))
    if isinstance(poses, (str, Path)) and str(poses).endswith(".npz"):
        return PoseSet.load(poses, agent)
    raise MirrorlabError(f"unknown pose set {poses!r}: use 'train', 'test' or a path to a .npz pose file")
