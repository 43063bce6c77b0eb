"""The CPU table of ``reproduce --retrain``: each recipe's own CPU time on a training seed, from its stages.

A finished stage's ``stage.json`` records ``cpu_s_total``: the CPU seconds of every process that worked on it
(a stage resumed after a kill counts each). A recipe's time is the sum over its own stages; the recipes it builds
on count their own.
"""
from __future__ import annotations

import json
from pathlib import Path

from mirrorlab.results.recipes import recipe_frames, stage_folder
from mirrorlab.results.ship import RECIPE_FILE, shipped_folder


def recipe_cpu_s(runs: Path, recipe, seed: int) -> float | None:
    """The CPU seconds of a recipe's own stages at ``seed`` (its dependencies' are theirs), or None
    while a stage is unfinished."""
    total = 0.0
    for stage in recipe.stages:
        done = stage_folder(runs, recipe.name, seed, stage.name) / "stage.json"
        if not done.exists():
            return None
        total += json.loads(done.read_text())["cpu_s_total"]
    return round(total, 1)


def shipped_cpu_s(data: Path, recipe, seed: int) -> float | None:
    """The same from a shipped result's ``recipe.json`` (which copies its stages' records), or None when it does
    not ship at ``seed``."""
    made = shipped_folder(data, recipe.name, seed) / RECIPE_FILE
    return json.loads(made.read_text())["cpu_s"] if made.exists() else None


def cpu_hours(seconds) -> str:
    """CPU seconds as hours with two decimals ("-": none recorded)."""
    return "-" if seconds is None else f"{seconds / 3600:.2f}"


def cpu_markdown(runs: Path, recipes, cpu_of=recipe_cpu_s) -> str:
    """Every recipe's own CPU time on training seed 0 under ``runs`` (the retrain's budget, one line per recipe)
    and their sum; a recipe not finished there is listed as such and left out of the sum. ``cpu_of``:
    :func:`recipe_cpu_s` (a runs folder) or :func:`shipped_cpu_s` (a data folder)."""
    lines = ["", "## CPU time on training seed 0, every recipe", "",
             "The recipe's own stages (a stage resumed after a kill counts every process that worked on it).", "",
             "| recipe | frames | CPU h |", "|---|---|---|"]
    total, finished = 0.0, 0
    for name, recipe in recipes.items():
        if 0 not in recipe.seeds:
            continue
        cpu = cpu_of(runs, recipe, 0)
        finished += cpu is not None
        total += cpu or 0.0
        frames = recipe_frames(recipe)  # 0: no PPO stage (an understanding network)
        lines.append(f"| `{name}` | {f'{frames:,}' if frames else '-'} | "
                     f"{'not finished' if cpu is None else cpu_hours(cpu)} |")
    lines.append(f"| the {finished} finished | | {cpu_hours(total)} |")
    return "\n".join(lines) + "\n"

