"""Target sequences: the agent's own continuous movement, for moving targets (thesis 3.7, Table 10).

The thesis made its dynamic targets by "storing a sequence of connected poses" of the
agent moving, then showed them in order, a new one every n frames. A sequence here is
the same random movement the pose pools come from (:func:`mirrorlab.envs.poses.random_movement`:
uniform random actions, each held ``hold`` = 10 frames), recorded at *every* frame, so
consecutive poses are connected and the target shown at n = 1 moves exactly as fast as
the body itself moved: a motion the agent can make.

Each sequence starts from the agent's start pose (with its noise) and has its own
seed, ``(pool seed, index)``, so any sequence, or the first frames of one, can be made
again alone. Two named pools per agent, like the pose pools: ``train`` (seed 10) for
training, ``test`` (seed 11) for the tracking evaluation, which training never sees.
The test pools ship in ``data/sequences/<agent>-test.npz``, which the tables read; ``python
-m mirrorlab poses --sequences test --env reacher`` remakes one, and a test checks the shipped
files against fresh recordings. The train pools do not ship: only a tracker's training reads
one, and it is made on demand, once per process (1 s of physics for the reacher, 4 s for the
humanoid, 16 s for Pepper, against 2.1 MB in every clone).

Only the joint angles are stored, in float32 (the mirror computes a target's features
when it takes the pose): 100 sequences x 300 frames are 0.24 MB for the reacher,
0.72 MB for the humanoid and 1.44 MB for Pepper.
"""
from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mirrorlab.envs import get_agent
from mirrorlab.envs.body import AgentSpec
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs.poses import once
from mirrorlab.core.paths import DATA
from mirrorlab.envs.synthetic_motion import DANCE_SPEED, HOLD, synthetic_sequence
from mirrorlab.envs.world import PybulletWorld

SEQUENCE_SEEDS = {"train": 10, "test": 11}
"""the random-movement seed behind each named sequence pool (the pose pools use 0 and 1)"""
SEQUENCE_COUNT = 100
"""sequences per named pool"""
SEQUENCE_FRAMES = 300
"""poses (frames of movement) per sequence of a named pool"""
SEQUENCE_HOLD = 10
"""frames each random action is held (as in the pose pools)"""
SYNTHETIC = "synthetic"
"""the pool of synthetic motion at a dance's speed (:mod:`mirrorlab.envs.synthetic_motion`), for training only:
:data:`SEQUENCE_COUNT` sequences of :data:`SEQUENCE_FRAMES` poses, seed :data:`SYNTHETIC_SEED`, made on demand"""
SYNTHETIC_SEED = 13
"""the synthetic pool's seed (12 is the lead rule's validation movement)"""
BOTH = "train+synthetic"
"""the train pool and the synthetic pool together, a tracker's practice at both the body's speed and a dance's"""


@dataclass
class SequenceSet:
    """Sequences of connected poses of one agent.

    ``q``: joint angles, shape (S, T, n_joints), radians, float32: sequence s's pose at
    frame t of its movement (one frame = 0.0165 s of physics).
    """

    agent: str
    q: np.ndarray
    meta: dict

    def __len__(self) -> int:
        return len(self.q)

    @property
    def frames(self) -> int:
        """T, the poses per sequence."""
        return self.q.shape[1]

    def save(self, path: str | Path) -> None:
        """Write atomically (compressed): a crash leaves the old file or the new one, never half."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, q=self.q, meta=np.array(json.dumps({"agent": self.agent, **self.meta})))
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str | Path, agent: AgentSpec | None = None) -> "SequenceSet":
        """Read a sequence file; with ``agent``, refuse one made for another agent."""
        path = Path(path)
        if not path.is_file():
            raise MirrorlabError(f"sequence set {path} does not exist: make one with "
                                 f"`python -m mirrorlab poses --sequences test --env AGENT`")
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                q = z["q"]
            name = meta.pop("agent")
        except Exception as e:  # noqa: BLE001 - any failure to read means a bad file
            raise MirrorlabError(f"sequence set {path} is not a readable mirrorlab sequence file ({e}): give a "
                                 f"file made by `python -m mirrorlab poses --sequences`") from None
        if q.ndim != 3:
            raise MirrorlabError(f"{path} holds arrays of shape {q.shape}, not sequences (S, T, joints): it may be a "
                                 f"pose set; give a file made by `python -m mirrorlab poses --sequences`")
        if agent is not None and (name != agent.name or q.shape[2] != agent.n_joints):
            raise MirrorlabError(f"sequence set {path} is for agent {name!r}, not {agent.name!r}: give a "
                                 f"{agent.name} sequence set (test, train or data/sequences/{agent.name}-test.npz)")
        return cls(name, q, meta)


def record_sequence(agent: AgentSpec, frames: int, seed, hold: int = SEQUENCE_HOLD, world=None) -> np.ndarray:
    """One sequence: (frames, n_joints) joint angles in radians (float64), the pose after each frame.

    The body starts at its start pose (noise drawn from ``seed``) at rest and moves under
    uniform random actions in [-1, 1]^n_joints, each held ``hold`` frames. Deterministic by
    ``seed`` (anything ``numpy.random.default_rng`` takes); the first k frames of a longer
    recording are the recording of k frames. ``world``: a :class:`PybulletWorld` to reuse.
    """
    rng = np.random.default_rng(seed)
    own = world is None
    world = PybulletWorld(agent) if own else world
    try:
        world.set_pose(agent.sample_start(rng))  # speeds 0: every sequence starts at rest
        qs, action = [], np.zeros(agent.n_joints)
        for frame in range(frames):
            if frame % hold == 0:
                action = rng.uniform(-1.0, 1.0, agent.n_joints)
            agent.actuator.frame(world, action, agent.physics.frame_skip)
            qs.append(world.joint_state()[0])
    finally:
        if own:
            world.close()
    return np.array(qs)


def record_sequences(agent: AgentSpec, count: int, frames: int, seed: int, hold: int = SEQUENCE_HOLD) -> SequenceSet:
    """``count`` sequences of ``frames`` poses; sequence i is :func:`record_sequence` with seed ``(seed, i)``."""
    world = PybulletWorld(agent)
    try:
        q = np.stack([record_sequence(agent, frames, (seed, i), hold, world) for i in range(count)])
    finally:
        world.close()
    meta = {"seed": seed, "hold": hold, "frames": frames, "source": "random movement, every frame"}
    return SequenceSet(agent.name, q.astype(np.float32), meta)


def synthetic_sequences(agent: AgentSpec, count: int, frames: int, seed: int, speed: float = DANCE_SPEED,
                        hold: int = HOLD) -> SequenceSet:
    """``count`` synthetic sequences of ``frames`` poses at a mean joint speed of about ``speed`` rad/s; sequence i
    is :func:`mirrorlab.envs.synthetic_motion.synthetic_sequence` with seed ``(seed, i)``."""
    q = np.stack([synthetic_sequence(agent, frames, (seed, i), speed, hold) for i in range(count)])
    meta = {"seed": seed, "hold": hold, "frames": frames, "speed": speed,
            "source": "synthetic: smooth random joint paths at a dance's speed"}
    return SequenceSet(agent.name, q.astype(np.float32), meta)


def sequence_meta(split: str) -> dict:
    """The metadata a named sequence pool's file must carry."""
    return {"seed": SEQUENCE_SEEDS[split], "hold": SEQUENCE_HOLD, "frames": SEQUENCE_FRAMES,
            "source": "random movement, every frame"}


def sequence_path(agent_name: str, split: str) -> Path:
    """Where the named pool ``split`` of ``agent_name`` ships: ``data/sequences/<agent>-<split>.npz``."""
    return DATA / "sequences" / f"{agent_name}-{split}.npz"


def make_named_sequences(agent: AgentSpec, split: str) -> SequenceSet:
    """The named sequence pool made afresh (what the shipped file holds)."""
    return record_sequences(agent, SEQUENCE_COUNT, SEQUENCE_FRAMES, SEQUENCE_SEEDS[split], SEQUENCE_HOLD)


def _named_sequences(agent: AgentSpec, split: str) -> SequenceSet:
    # the named pools are the thesis body's movement whichever body asks (the dance's torso included): a pool is
    # made once per process and name, so it must not depend on which body asked first
    agent = get_agent(agent.name)
    agent_name, path = agent.name, sequence_path(agent.name, split)
    if not path.is_file():
        return make_named_sequences(agent, split)
    pool = SequenceSet.load(path, agent)
    if pool.q.shape[:2] != (SEQUENCE_COUNT, SEQUENCE_FRAMES) or pool.meta != sequence_meta(split):
        # a pool made with other settings would silently change every moving target: refuse it
        raise MirrorlabError(f"sequence pool {path} was made with other settings ({pool.q.shape[:2]}, {pool.meta}): "
                             f"remake it with `python -m mirrorlab poses --sequences {split} --env {agent_name}`")
    return pool


def _synthetic_pool(agent: AgentSpec) -> SequenceSet:
    agent = get_agent(agent.name)  # joint ranges and frame time are every body's of that agent
    return synthetic_sequences(agent, SEQUENCE_COUNT, SEQUENCE_FRAMES, SYNTHETIC_SEED)


def sequence_pool(agent: AgentSpec, sequences: str | Path) -> SequenceSet:
    """The sequence pool named ``"train"`` or ``"test"`` (random movement), :data:`SYNTHETIC` or :data:`BOTH`
    (the train pool's sequences, then the synthetic pool's), or loaded from an ``.npz`` path."""
    if isinstance(sequences, str) and sequences in SEQUENCE_SEEDS:
        return once(("sequences", agent.name, sequences), lambda: _named_sequences(agent, sequences))
    if sequences == SYNTHETIC:
        return once(("sequences", agent.name, SYNTHETIC), lambda: _synthetic_pool(agent))
    if sequences == BOTH:  # made once a process, as its parts are: each training env asks for it
        return once(("sequences", agent.name, BOTH), lambda: SequenceSet(agent.name, np.concatenate(
            [sequence_pool(agent, "train").q, sequence_pool(agent, SYNTHETIC).q]), {"source": BOTH}))
    if isinstance(sequences, (str, Path)) and str(sequences).endswith(".npz"):
        return SequenceSet.load(sequences, agent)
    raise MirrorlabError(f"unknown sequence set {sequences!r}: use 'train', 'test', {SYNTHETIC!r}, {BOTH!r} or a "
                         f"path to a .npz sequence file")
