"""The ``understand`` command: training the understanding network, supervised (thesis 3.7).

MSE between the predicted and the true target state, Adam (lr 3e-4), minibatches
of 1024, as the thesis; ``anneal=True`` takes the learning rate linearly from ``lr``
to 0 over the run's minibatch steps, as PPO's ``anneal_lr`` does (mirrorlab's recipes
use it: a quarter of the thesis's epochs to the same error, docs/decisions.md,
"The understanding networks' schedule"). After every epoch the whole validation split is scored;
the checkpoint with the lowest validation MSE is kept as ``best.pt``. The error
is also reported the way a person reads it: the mean distance in metres between
each predicted key point and the true one (radians per joint for agents whose
state is joint angles).

A run folder (:class:`mirrorlab.training.runfolder.RunFolder`, as ``train``'s) holds ``log.csv`` (one row
per epoch), ``best.pt``, ``last.pt`` (for ``--resume``) and ``run.json``; all are written atomically.

``network="pixels"`` trains a :class:`mirrorlab.learning.understanding.PixelReader` instead:
the semi-modular and combined networks' pixel embedding, reading pairs (image i,
target image j) of the same dataset (j a fresh random partner each epoch) into both
poses. Its logged errors are those of reading the *target* pose; a pixel policy
starts from it with ``train --set init_pixels=PATH/best.pt``. ``network="target-pixels"``
trains a reader of the target pose alone (``PixelReader(reads="target")``): the one a
combined policy is grafted from (:func:`mirrorlab.training.graft.graft_readout`).
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mirrorlab.core.checkpoint import FORMAT, VERSION, command_line, git_commit
from mirrorlab.training.dataset import load_split
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.training.runfolder import RunFolder
from mirrorlab.learning.understanding import KINDS, READS, PixelReader, UnderstandingNet
from mirrorlab.envs import get_agent
from mirrorlab.human.arms import GEOMETRY, KEY_POINT_SIDES
from mirrorlab.human.motion import arm_key_points
from mirrorlab.training.loop import cpu_seconds, device



def point_errors(pred: np.ndarray, true: np.ndarray, agent) -> dict[str, float]:
    """Mean error per key point in metres (Euclidean), or per joint in radians.

    ``pred``, ``true``: (N, feature_dim) pose features.
    Returns ``{"hand": 0.004, ...}`` plus ``"mean"`` over all points.
    """
    if agent.features == "key_points":
        k = len(agent.key_points)
        d = np.linalg.norm((pred - true).reshape(len(pred), k, -1), axis=-1)  # (N, k)
        names = agent.key_points
    else:
        d, names = np.abs(pred - true), agent.joints
    errors = {name: float(d[:, i].mean()) for i, name in enumerate(names)}
    errors["mean"] = float(d.mean())
    return errors


ARM_POINT_NAMES = {agent: tuple(f"{side}_{part}" for side, part in zip(sides, ("elbow", "wrist") * 2))
                   for agent, sides in KEY_POINT_SIDES.items()}
"""each agent's elbows and wrists by name, in its key-point order: the points of :func:`arm_point_errors_mm`"""


def _points_in_mm(agent) -> tuple[str, ...]:
    """The elbows and wrists a reader of ``agent`` is scored on in mm: an agent whose state is joint angles and
    who has arms (Pepper); none for one measured in key points already, or without arms."""
    return () if agent.features == "key_points" or agent.name not in GEOMETRY else ARM_POINT_NAMES[agent.name]


def arm_point_errors_mm(pred: np.ndarray, true: np.ndarray, agent) -> dict[str, float] | None:
    """For an agent whose state is joint angles and who has arms (Pepper): the mean error per elbow and wrist
    in millimetres between the poses at ``pred`` and at ``true`` (N, n_joints, radians), plus ``"mean"``, by the
    arms' forward kinematics (:func:`mirrorlab.human.motion.arm_key_points`). An angle's error says little
    near a singularity (ElbowYaw with the elbow straight moves no point); the points' say what a reader gets
    wrong in space. None for an agent measured in key points already, or without arms."""
    names = _points_in_mm(agent)
    if not names:
        return None
    d = np.linalg.norm(arm_key_points(agent, pred) - arm_key_points(agent, true), axis=-1) * 1000.0  # (N, 4)
    errors = {name: float(d[:, i].mean()) for i, name in enumerate(names)}
    errors["mean"] = float(d.mean())
    return errors


def error_unit(agent) -> str:
    return "m" if agent.features == "key_points" else "rad"


@torch.no_grad()
def predict(net: UnderstandingNet, images: np.ndarray, batch: int = 4096, partners: np.ndarray | None = None) -> np.ndarray:
    """Predicted states (N, feature_dim) float32 for uint8 images (N, 3, H, W).

    For a :class:`PixelReader` pass ``partners`` (N,) int: sample i is the pair
    (images[i], images[partners[i]]) and the result is (N, 2 * feature_dim)."""
    net.eval()

    def one(i):
        x = torch.from_numpy(np.ascontiguousarray(images[i:i + batch]))
        if partners is None:
            return net(x).numpy()
        return net(x, torch.from_numpy(np.ascontiguousarray(images[partners[i:i + batch]]))).numpy()

    out = [one(i) for i in range(0, len(images), batch)]
    dim = net.readout.out_features if partners is not None else net.head[-1].out_features
    return np.concatenate(out) if out else np.zeros((0, dim), np.float32)


def log_columns(agent) -> list[str]:
    unit = error_unit(agent)
    names = agent.key_points if agent.features == "key_points" else agent.joints
    in_mm = [f"val_error_{n}_mm" for n in (*_points_in_mm(agent), "mean")] if _points_in_mm(agent) else []
    return (["epoch", "time_s", "train_mse", "val_mse"] + [f"val_error_{n}_{unit}" for n in names]
            + [f"val_error_mean_{unit}"] + in_mm)


def train_understanding(dataset: str | Path, out: str | Path, epochs: int = 20, batch: int = 1024,
                        lr: float = 3e-4, seed: int = 0, resume: bool = False, progress: bool = True,
                        command: str | None = None, network: str = "understanding", recipe: dict | None = None,
                        anneal: bool = False) -> Path:
    """Train the understanding network (or, ``network="pixels"``, the pixel reader) on
    ``dataset``; returns the run folder ``out``. ``recipe``: the task of :mod:`mirrorlab.results.recipes`
    that runs this training, recorded in run.json and the checkpoints."""
    if epochs < 1 or batch < 1 or not lr > 0:
        raise MirrorlabError(f"--epochs {epochs} --batch {batch} --lr {lr}: all must be positive")
    if network not in KINDS:
        raise MirrorlabError(f"unknown --network {network!r}: choose one of {', '.join(KINDS)}")
    kind, pairs = KINDS[network], network in READS
    target_only = READS.get(network) == "target"
    train_split, meta = load_split(dataset, "train")
    val_split, _ = load_split(dataset, "val")
    agent = get_agent(meta["env"])
    folder = RunFolder(out, resume, {"kind": kind, "env": meta["env"]})
    ckpt = folder.resumed
    command = command or command_line()
    settings = {"dataset": str(dataset), "epochs": epochs, "batch": batch, "lr": lr, "seed": seed, "network": network,
                **({"anneal": True} if anneal else {})}
    record = {**settings, "dataset_meta": meta, "command": command, "git_commit": git_commit(),
              **({"recipe": recipe} if recipe else {})}

    torch.manual_seed(seed)
    dev = device()
    f = agent.feature_dim
    net = (PixelReader(f, meta["image_size"], reads=READS[network]) if pairs
           else UnderstandingNet(f, meta["image_size"])).to(dev)
    # a reader's validation pairs are fixed, so its epochs are compared on the same pairs
    val_partners = np.random.default_rng(seed).permutation(len(val_split.states)) if pairs else None
    opt = torch.optim.Adam(net.parameters(), lr=lr, foreach=True)  # PPO's Adam: the same numbers, less time
    generator = torch.Generator().manual_seed(seed)
    epoch, best_val, elapsed0, cpu0 = 0, math.inf, 0.0, 0.0
    if ckpt is not None:
        net.load_state_dict(ckpt["network"])
        opt.load_state_dict(ckpt["optimizer"])
        generator.set_state(ckpt["rng"])
        epoch, best_val, elapsed0 = ckpt["epoch"], ckpt["best_val_mse"], ckpt["time_s"]
        cpu0 = ckpt.get("cpu_s", 0.0)  # the CPU of the runs before this resume (absent in older checkpoints)
    log = folder.start(record, log_columns(agent), "epoch", epoch)
    images = torch.from_numpy(train_split.images)  # uint8 until the network
    states = torch.from_numpy(train_split.states)
    n = len(states)
    steps_per_epoch, total_steps = math.ceil(n / batch), epochs * math.ceil(n / batch)
    commit = git_commit()
    start, cpu_start = time.perf_counter(), cpu_seconds()

    def checkpoint(extra: dict) -> dict:
        return {"format": FORMAT, "version": VERSION, "kind": kind, "env": meta["env"],
                "image_size": meta["image_size"], "feature_dim": agent.feature_dim, "dataset": str(dataset),
                "dataset_seed": meta["seed"], "source": meta.get("source", "self"), "epoch": epoch, "settings": settings,
                **({"maps": list(net.maps), "reads": net.reads} if pairs else {}),
                "time_s": elapsed0 + time.perf_counter() - start,
                "cpu_s": cpu0 + cpu_seconds() - cpu_start,  # over every resume, as train's checkpoints count it
                "network": {k: v.detach().cpu() for k, v in net.state_dict().items()},
                "command": command, "git_commit": commit, **({"recipe": recipe} if recipe else {}), **extra}

    bar = tqdm(total=epochs * n, initial=epoch * n, unit="img", unit_scale=True, disable=not progress,
               dynamic_ncols=True, desc=f"{network.replace('-', ' ') + ' reader' if pairs else 'understand'} {meta['env']}")
    try:
        with folder.running("epoch", lambda: f"in epoch {epoch + 1}"):
            while epoch < epochs:
                net.train()
                order = torch.randperm(n, generator=generator)
                partner = torch.randperm(n, generator=generator) if pairs else None
                total, count = 0.0, 0
                for step, i in enumerate(range(0, n, batch), start=epoch * steps_per_epoch):
                    if anneal:  # from the step count alone, so a resumed run goes on with the same rates
                        for group in opt.param_groups:
                            group["lr"] = lr * (1.0 - step / total_steps)
                    idx = order[i:i + batch]
                    if pairs:
                        jdx = partner[i:i + batch]
                        pred = net(images[idx].to(dev), images[jdx].to(dev))
                        want = states[jdx] if target_only else torch.cat([states[idx], states[jdx]], dim=1)
                    else:
                        pred, want = net(images[idx].to(dev)), states[idx]
                    loss = torch.nn.functional.mse_loss(pred, want.to(dev))
                    opt.zero_grad(set_to_none=True)
                    loss.backward()
                    opt.step()
                    total += loss.item() * len(idx)
                    count += len(idx)
                    bar.update(len(idx))
                epoch += 1
                val_pred = predict(net.cpu(), val_split.images, partners=val_partners)
                net.to(dev)
                val_own = None
                if pairs:  # (own pose, target pose): the target's is what a pixel policy must read
                    if not target_only:
                        val_own = point_errors(val_pred[:, :f], val_split.states, agent)
                    val_pred = val_pred[:, -f:]
                    val_true = val_split.states[val_partners]
                else:
                    val_true = val_split.states
                val_mse = float(np.mean((val_pred - val_true) ** 2))
                errors = point_errors(val_pred, val_true, agent)
                errors_mm = arm_point_errors_mm(val_pred, val_true, agent)
                unit = error_unit(agent)
                row = {"epoch": epoch, "time_s": round(elapsed0 + time.perf_counter() - start, 1),
                       "train_mse": total / count, "val_mse": val_mse,
                       **{f"val_error_{k}_{unit}": v for k, v in errors.items()},
                       **{f"val_error_{k}_mm": v for k, v in (errors_mm or {}).items()}}
                if val_mse < best_val:
                    best_val = val_mse
                    folder.save_best(checkpoint({"val_mse": val_mse, "val_errors": errors, "unit": unit,
                                                 **({"val_errors_mm": errors_mm} if errors_mm else {}),
                                                 **({"val_errors_own": val_own} if val_own is not None else {})}))
                folder.save_last(checkpoint({"optimizer": opt.state_dict(), "rng": generator.get_state(),
                                             "best_val_mse": best_val}))
                log.write(row)
                bar.set_postfix(val_mse=f"{val_mse:.2e}", error=f"{errors['mean'] * 1000:.1f}m{unit}", refresh=False)
    finally:
        bar.close()
    return folder.path
