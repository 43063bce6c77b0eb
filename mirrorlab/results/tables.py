"""The tables' rows: each evaluated into the dict that ``results.json`` keeps and ``results.md`` prints.

A row of Tables 8, 7 or 6 (:data:`mirrorlab.results.recipes.ROWS`) is one recipe's result on its test poses
(:func:`evaluate_row`); :func:`evaluate_shipped` evaluates the shipped one (``data/<recipe>/``) and draws its
figures. Table 5 (:func:`table_5`) counts the networks' parameters, :func:`understanding_errors` reads the
understanding networks' validation errors, and :func:`table_10_group` runs some of Table 10's rows.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from mirrorlab import envs as mirror_envs
from mirrorlab.core.paths import in_repo
from mirrorlab.envs.mirror import shared_target_pictures
from mirrorlab.evaluation.still import evaluate_poses
from mirrorlab.results.table_10 import TABLE_10_SEED, table_10
from mirrorlab.learning.loaders import load_policy, load_understanding
from mirrorlab.learning.networks import APPROACHES, count_parameters, make_network
from mirrorlab.learning.understanding import UnderstandingNet
from mirrorlab.results.experiments import TABLE_5
from mirrorlab.results.figures import row_figures
from mirrorlab.results.recipes import RECIPES, recipe_env, recipe_frames
from mirrorlab.results.rows import UNDERSTANDING
from mirrorlab.results.ship import RECIPE_FILE
from mirrorlab.training.runfolder import read_log


def frames_to_reach(rows: list[dict], rate: float = 0.95) -> int | None:
    """Frames of training until the periodic pose test first reached ``rate`` of its poses (None: never)."""
    for r in rows:
        if r.get("test_poses_reached", float("nan")) >= rate:
            return int(r["frames"])
    return None


def row_name(row) -> str:
    """The figures' name of a row: its recipe, ``-understand`` added for understood targets."""
    return row.recipe + ("-understand" if row.targets == "understand" else "")


HURRAY_START_NOISE = 0.1
"""rad: each of Table 6's tries at the hurray pose starts from the start pose with every joint moved by up to
this much (its own draw of ``seed``'s noise): a deterministic policy from one start would repeat one episode"""


def evaluate_row(row, checkpoint: Path, understanding: Path | None, seed: int, progress: bool = False):
    """One row on one checkpoint: (policy, ckpt, its pose evaluation, its summary with the hurray tries', the hurray
    tries' evaluation or None)."""
    policy, ckpt = load_policy(checkpoint)
    result = evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], poses=row.poses, seed=seed, targets=row.targets,
                            understanding=understanding, progress=progress)
    summary, hurray = result.summary(), None
    if row.hurray:
        hurray = evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], poses=row.hurray, seed=seed,
                                pose_set="hurray", start_noise=HURRAY_START_NOISE)
        summary["hurray"] = hurray.summary()
    return policy, ckpt, result, summary, hurray


def shipped_understanding(row, env: str, data: Path) -> Path | None:
    """The shipped understanding network a row reads its targets with (None: ground-truth targets)."""
    if row.targets != "understand":
        return None
    return data / UNDERSTANDING[env] / RECIPES[UNDERSTANDING[env]].checkpoint


def evaluate_shipped(row, data: Path, figures: Path | None, seed: int) -> dict:
    """A row of ``make reproduce``: its recipe's shipped result (``data/<recipe>/``), evaluated on
    ``row.poses`` test poses of ``seed``, with its figures (``figures=None``: none, for a row whose result
    and targets an earlier row already drew)."""
    recipe = RECIPES[row.recipe]
    folder = data / recipe.name
    checkpoint = folder / recipe.checkpoint
    t0 = time.perf_counter()
    policy, ckpt, result, summary, hurray = evaluate_row(row, checkpoint,
                                                         shipped_understanding(row, recipe_env(recipe), data), seed)
    seconds = time.perf_counter() - t0
    name = row_name(row)
    log = read_log(folder / "log.csv") if (folder / "log.csv").exists() else []
    if figures is not None:
        row_figures(row, name, log, policy, ckpt, result, hurray, figures, seed)
    made = json.loads((folder / RECIPE_FILE).read_text()) if (folder / RECIPE_FILE).exists() else {}
    return {"table": row.table, "title": row.title, "recipe": row.recipe, "thesis": row.thesis,
            "targets": row.targets, "reward_alone": row.reward_alone, "alone_of": row.alone_of, **summary, "checkpoint": in_repo(checkpoint), "trained_frames": ckpt["frames"],
            "recipe_frames": recipe_frames(recipe), "frames_with_dependencies": recipe_frames(recipe, True),
            "frames_to_95_percent": frames_to_reach(log), "eval_seconds": round(seconds, 1),
            "cpu_s": made.get("cpu_s"), "training_seed": made.get("seed"), "git_commit": ckpt["git_commit"]}


def table_5() -> list[dict]:
    """Table 5: the parameter counts of mirrorlab's networks next to the thesis's."""
    rows = []
    for title, approach, env_name, thesis in TABLE_5:
        if approach == "understanding":
            count = count_parameters(UnderstandingNet(mirror_envs.get_agent(env_name).feature_dim))
        else:
            env = mirror_envs.make(env_name, obs_keys=APPROACHES[approach].obs_keys)
            count = count_parameters(make_network(approach, env.observation_space, env.action_space))
            env.close()
        rows.append({"network": title, "thesis": thesis, "mirrorlab": count})
    return rows


def understanding_errors(data: Path) -> list[dict]:
    """The shipped understanding networks' validation errors, from their checkpoints."""
    out = []
    for path in sorted(data.glob("*-understanding/best.pt")):
        _, ckpt = load_understanding(path)
        out.append({"env": ckpt["env"], "source": ckpt.get("source", "self"), "epoch": ckpt["epoch"],
                    "val_mse": ckpt["val_mse"],
                    "val_errors": ckpt["val_errors"], "unit": ckpt["unit"], "command": ckpt["command"],
                    "git_commit": ckpt["git_commit"], "checkpoint": in_repo(path)})
    return out


def table_10_group(data: Path, rows, at_most: int | None = None) -> list[dict]:
    """Some of Table 10's rows (:func:`mirrorlab.results.table_10.table_10`), for one job of ``reproduce``."""
    with shared_target_pictures():  # the group's policies follow the same sequences: one picture per target pose
        return table_10(rows, data=data, seed=TABLE_10_SEED, at_most=at_most)

