"""The understanding dataset: pictures of the agent's own poses and the states behind them (thesis 3.7).

The agent moves at random in front of the mirror (see :func:`mirrorlab.envs.poses.random_movement`)
and each visited pose is photographed by the agent's camera. No human labels: the
label of a picture is the pose the agent itself was in.

Format: a folder holding, for each split (``train``, ``val``),

- ``{split}_images.npy``: uint8 (N, 3, H, W) RGB pictures;
- ``{split}_states.npy``: float32 (N, feature_dim) the pose features the
  understanding network predicts (the target state: reacher elbow x, y and
  hand x, y in metres);
- ``{split}_q.npy``: float32 (N, n_joints) joint angles in radians, so any
  picture can be re-rendered and checked;

and ``dataset.json`` (agent, image size, seed, sizes, the command and commit),
written last: a folder without it is incomplete. Plain ``.npy`` files load
with ``numpy.load(..., mmap_mode="r")`` without reading 1 GB into memory.

Generation is split into fixed chunks of :data:`CHUNK` pictures, each with a
seed derived from (seed, split, chunk index); chunks are made in parallel
processes, so the result depends on the seed only, never on the worker count.
Arrays are written to temporary files and renamed into place when complete.
"""
from __future__ import annotations

import json
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mirrorlab.core.checkpoint import command_line, git_commit
from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.envs import get_agent
from mirrorlab.envs.poses import random_movement
from mirrorlab.envs.world import PybulletWorld
from mirrorlab.human import motion
from mirrorlab.human.arms import GEOMETRY
from mirrorlab.human.render import HumanWorld

FORMAT = "mirrorlab-understanding-dataset"
VERSION = 1
SPLITS = ("train", "val")
CHUNK = 5000
"""pictures per generation chunk (fixed: it is part of what the seed determines)"""
EVERY = 5
"""frames of random movement between two recorded pictures"""


@dataclass
class Split:
    """One split: ``images`` (N, 3, H, W) uint8, ``states`` (N, feature_dim), ``q`` (N, n_joints)."""

    images: np.ndarray
    states: np.ndarray
    q: np.ndarray

    def __len__(self) -> int:
        return len(self.states)


def chunk_seed(seed: int, split: str, index: int) -> int:
    """The random-movement seed of one chunk, derived from the dataset seed."""
    return int(np.random.SeedSequence((seed, SPLITS.index(split), index)).generate_state(1)[0])


def _make_chunk(task) -> int:
    """Worker: random movement for one chunk, each pose rendered, written into the open arrays."""
    agent_name, image_size, seed, split, index, start, n, paths, source = task
    agent = get_agent(agent_name)
    poses = random_movement(agent, n, chunk_seed(seed, split, index), every=EVERY)
    images, states, q = (np.load(p, mmap_mode="r+") for p in paths)
    labels_q, labels = poses.q, poses.features
    if source == "human":  # the human in the mirror, mimicking each pose the agent visited
        world, arm = HumanWorld(agent), motion.arm_from_agent(agent, poses.q)
        # the label is the pose the human shows, retargeted: where a pose of the agent cannot be shown (the
        # torso's elbow bent backwards; the other of two shoulder solutions), what the agent should take there
        labels_q = motion.retarget(arm, agent).q
        body, labels = PybulletWorld(agent), []
        try:
            for pose in labels_q:
                body.set_pose(pose)
                labels.append(body.features())
        finally:
            body.close()
        picture = lambda i, pose: world.picture(arm, i, image_size)  # noqa: E731
    else:
        world = PybulletWorld(agent)

        def picture(i, pose):
            world.set_pose(pose)
            return world.render(image_size)
    try:
        for i, pose in enumerate(poses.q):
            images[start + i] = picture(i, pose)
    finally:
        world.close()
    states[start:start + n] = labels
    q[start:start + n] = labels_q
    for a in (images, states, q):
        a.flush()
    return n


SOURCES = ("self", "human")
"""whose picture the mirror shows: the agent's own body, or the human (DeepMimic's humanoid) mimicking
the agent's pose (:func:`mirrorlab.human.motion.arm_from_agent`; the humanoid torso and Pepper only)"""


def make_dataset(env: str, out: str | Path, train: int, val: int, seed: int, image_size: int = 40,
                 workers: int | None = None, progress: bool = True, chunk: int = CHUNK, source: str = "self") -> Path:
    """Generate the dataset into folder ``out`` (see the module docstring) and return its path.

    ``source="human"``: each picture shows the human in the mirror mimicking the pose the agent
    visited, labelled with the agent's pose features there (the labels still come from the simulator:
    for the humanoid torso, its elbows and wrists, which the human's arms point the same way)."""
    agent = get_agent(env)
    if source not in SOURCES:
        raise unknown_name("picture source", source, SOURCES)
    if source == "human":
        if agent.name not in GEOMETRY:
            raise MirrorlabError(f"--source human: {env} has no arms for a human to mimic: use humanoid or pepper")
    if train < 1 or val < 1:
        raise MirrorlabError(f"dataset sizes --train {train} --val {val}: both must be at least 1")
    if image_size < 8:
        raise MirrorlabError(f"image size {image_size} is too small: use 8 pixels or more (default 40)")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "dataset.json").unlink(missing_ok=True)  # incomplete until rewritten at the end
    sizes = {"train": train, "val": val}
    tasks, finals = [], []
    for split, size in sizes.items():
        shapes = {"images": ((size, 3, image_size, image_size), np.uint8),
                  "states": ((size, agent.feature_dim), np.float32),
                  "q": ((size, agent.n_joints), np.float32)}
        paths = []
        for name, (shape, dtype) in shapes.items():
            tmp = out / f"{split}_{name}.npy.tmp"
            np.lib.format.open_memmap(tmp, mode="w+", dtype=dtype, shape=shape).flush()
            paths.append(str(tmp))
            finals.append((tmp, out / f"{split}_{name}.npy"))
        for index, start in enumerate(range(0, size, chunk)):
            tasks.append((env, image_size, seed, split, index, start, min(chunk, size - start), paths, source))
    workers = workers or min(len(tasks), os.cpu_count() or 1)
    bar = _progress(sum(sizes.values()), progress)
    # spawn, not fork: each worker opens its own pybullet worlds
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        for n in pool.map(_make_chunk, tasks):
            bar.update(n)
    bar.close()
    for tmp, final in finals:
        os.replace(tmp, final)
    meta = {"format": FORMAT, "version": VERSION, "env": env, "source": source, "image_size": image_size, "seed": seed,
            "sizes": sizes, "chunk": chunk, "every": EVERY, "feature_dim": agent.feature_dim,
            "n_joints": agent.n_joints, "states": f"{agent.features} of {', '.join(agent.key_points)}",
            "command": command_line(), "git_commit": git_commit()}
    tmp = out / "dataset.json.tmp"
    tmp.write_text(json.dumps(meta, indent=2) + "\n")
    os.replace(tmp, out / "dataset.json")
    return out


def _progress(total: int, enabled: bool):
    return tqdm(total=total, unit="pictures", desc="dataset", disable=not enabled)


def read_meta(folder: str | Path) -> dict:
    """The ``dataset.json`` of a dataset folder, with one-line errors for what is missing."""
    folder = Path(folder)
    path = folder / "dataset.json"
    if not path.is_file():
        hint = ("it is incomplete (generation was interrupted)" if folder.is_dir() else
                "it is a file, not a dataset folder" if folder.exists() else "it does not exist")
        raise MirrorlabError(f"dataset {folder}: {hint}; make it with `python -m mirrorlab dataset --out {folder}`")
    try:
        meta = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise MirrorlabError(f"dataset {path} is not valid JSON ({e}): regenerate the dataset") from None
    if meta.get("format") != FORMAT:
        raise MirrorlabError(f"{folder} is not a mirrorlab understanding dataset (format {meta.get('format')!r})")
    return meta


def load_split(folder: str | Path, split: str, expect_env: str | None = None,
               expect_image_size: int | None = None, mmap: bool = False) -> tuple[Split, dict]:
    """(split arrays, dataset metadata); checks the agent and image size when given."""
    if split not in SPLITS:
        raise MirrorlabError(f"unknown dataset split {split!r}: choose {' or '.join(SPLITS)}")
    meta = read_meta(folder)
    if expect_env is not None and meta["env"] != expect_env:
        raise MirrorlabError(f"dataset {folder} is of agent {meta['env']!r}, not {expect_env!r}: make one with --env {expect_env}")
    if expect_image_size is not None and meta["image_size"] != expect_image_size:
        raise MirrorlabError(f"dataset {folder} has {meta['image_size']}-pixel images, not {expect_image_size}: "
                             f"make one with --image-size {expect_image_size}")
    folder = Path(folder)
    arrays = [np.load(folder / f"{split}_{name}.npy", mmap_mode="r" if mmap else None)
              for name in ("images", "states", "q")]
    return Split(*arrays), meta
