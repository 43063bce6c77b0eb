"""The pictures of ``make reproduce``, written to ``figures/``.

Each row's (:func:`row_figures`):

- ``<row>_training.png``: the result's training log (test poses reached, reward);
- ``<row>_potential.png``: the potential per frame over the first poses (Figure 25's kind);
- ``<row>_frames.png``: agent and target side by side at the start and end of a pose;
- ``<row>_episode.gif``: one pose, frame by frame (the thesis's videos, Tables 7 and 9);

and ``reacher-tracking_episode.gif``: the still-target and the tracking policy on one moving target
(:func:`tracking_figure`, Table 10). The plots are drawn by :mod:`mirrorlab.results.plots`; the pictures here
are the env's own ``render()`` on test poses and sequences.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from mirrorlab.envs import make
from mirrorlab.evaluation.still import make_test_env
from mirrorlab.results.table_10 import TABLE_10_POLICIES
from mirrorlab.learning.loaders import load_policy
from mirrorlab.learning.ppo import act_on
from mirrorlab.results.plots import compact_png, potential_plot, training_curve


def pose_frames(policy, ckpt: dict, path: Path, seed: int, targets: str = "ground-truth", poses: int = 3) -> None:
    """A strip of render() pictures: for a few poses, the start and the frame 150 frames later."""
    env = make_test_env(policy, ckpt["env"], ckpt["env_kwargs"], targets, render_mode="rgb_array", render_size=200,
                        poses="test")
    rows = []
    try:
        for i in range(poses):
            obs, _ = env.reset(seed=seed + i)
            first = env.render()
            for _ in range(150):
                obs, *_ = env.step(act_on(policy, obs))
            rows.append(np.concatenate([first, np.full((first.shape[0], 12, 3), 255, np.uint8), env.render()], 1))
    finally:
        env.close()
    img = np.concatenate(rows, 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img[:, :, ::-1])
    compact_png(path)


def episode_gif(policy, ckpt: dict, path: Path, seed: int, targets: str = "ground-truth", frames: int = 150,
                every: int = 3, size: int = 140) -> None:
    """An animated GIF of one test pose: agent and mirror side by side, every ``every``-th of ``frames`` frames
    (at the env's own pace: 0.0165 s frames play at 0.05 s for ``every=3``)."""
    env = make_test_env(policy, ckpt["env"], ckpt["env_kwargs"], targets, render_mode="rgb_array", render_size=size,
                        poses="test")
    pictures = []
    try:
        obs, _ = env.reset(seed=seed)
        for t in range(frames + 1):
            if t % every == 0:
                # a palette per picture by fast octree: Pillow's default (median cut) took 26 ms a picture,
                # most of a Pepper GIF's time; this one 6 ms, at about 1/255 mean colour error
                pictures.append(Image.fromarray(env.render()).quantize(256, method=Image.Quantize.FASTOCTREE))
            obs, *_ = env.step(act_on(policy, obs))
    finally:
        env.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".gif.tmp")
    pictures[0].save(tmp, format="GIF", save_all=True, append_images=pictures[1:], duration=50, loop=0)
    tmp.replace(path)  # atomic: a crash leaves the old GIF or the new one


def tracking_gif(policies, path: Path, sequence: int = 0, moving: int = 1, frames: int = 240, every: int = 3,
                 size: int = 160, seed: int = 1) -> None:
    """An animated GIF of reacher policies following one test sequence (a new pose every ``moving`` frames):
    one row per (title, policy) in ``policies``, each agent beside its mirror, every ``every``-th frame."""
    rows = []
    for title, policy in policies:
        env = make("reacher", obs_keys=policy.obs_keys, moving=moving, sequences="test", episode_frames=frames,
                   render_mode="rgb_array", render_size=size)
        try:
            obs, _ = env.reset(seed=seed, options={"sequence": sequence, "sequence_start": 0})
            pictures = []
            for t in range(1, frames + 1):
                obs, *_ = env.step(act_on(policy, obs))
                if t % every == 0:
                    img = env.render()
                    cv2.putText(img, title, (8, size - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (20, 20, 20), 1,
                                cv2.LINE_AA)
                    pictures.append(img)
        finally:
            env.close()
        rows.append(pictures)
    gap = np.full((6, rows[0][0].shape[1], 3), 255, np.uint8)
    stacked = [np.concatenate([r[i] if j == 0 else np.concatenate([gap, r[i]]) for j, r in enumerate(rows)])
               for i in range(len(rows[0]))]
    pictures = [Image.fromarray(img).quantize(256, method=Image.Quantize.FASTOCTREE) for img in stacked]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".gif.tmp")
    pictures[0].save(tmp, format="GIF", save_all=True, append_images=pictures[1:], duration=50, loop=0)
    tmp.replace(path)


def tracking_figure(data: Path, figures: Path) -> None:
    """``reacher-tracking_episode.gif``: the reacher's Table 10 policies on one moving target."""
    reacher = [(title, data / ckpt) for agent, title, ckpt, lead in TABLE_10_POLICIES
               if agent == "reacher" and lead is None]
    if all(path.exists() for _, path in reacher):
        tracking_gif([(title.split(" (")[0], load_policy(path)[0]) for title, path in reacher],
                     figures / "reacher-tracking_episode.gif")


def row_figures(row, name: str, log: list[dict], policy, ckpt: dict, result, hurray, figures: Path,
                seed: int) -> None:
    """A row's figures in ``figures``, named ``<name>_...``: its training curve (``log``, the rows of its
    log.csv; a ground-truth row's only, as its understand row shares the result), the potential plots of its pose
    evaluation ``result`` and hurray tries ``hurray`` (None: none), its frames and its episode GIF."""
    if log and row.targets == "ground-truth":  # one curve per result (its understand row shares it)
        training_curve(log, figures / f"{name}_training.png", title=f"{row.title}: training")
    unit = "rad" if ckpt["env"] == "pepper" else "m"
    potential_plot(result, figures / f"{name}_potential.png", title=f"{row.title}: potential per pose", unit=unit)
    if hurray is not None:  # Figure 29
        potential_plot(hurray, figures / f"{name}_hurray_potential.png", unit=unit,
                       title=f"Pepper {row.title}: potential on the hurray pose (Figure 29)")
    pose_frames(policy, ckpt, figures / f"{name}_frames.png", seed=seed, targets=row.targets)
    slow = ckpt["env"] == "pepper"  # Pepper moves slower: more frames, each second one
    episode_gif(policy, ckpt, figures / f"{name}_episode.gif", seed=seed, targets=row.targets,
                frames=200 if slow else 150, every=2 if slow else 3)
