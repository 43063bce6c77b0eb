"""Shipping: a finished recipe's result, from its run folders under ``runs/`` into ``data/``.

``reproduce --retrain --ship`` puts each recipe's result at each training seed into :func:`shipped_folder`:
the checkpoint the tables evaluate, slim (:func:`~mirrorlab.core.checkpoint.slim`: the weights, normalisation
statistics and settings, without the optimiser's and the random generators' state, which only resuming needs),
its training log, its ``run.json`` and :data:`RECIPE_FILE`; then it rewrites ``data/manifest.json``
(:mod:`mirrorlab.results.manifest`).
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from mirrorlab.core.checkpoint import atomic_save, atomic_write_text, load_checkpoint, slim
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.learning.policies import EVALUATION_ONLY, evaluation_only
from mirrorlab.results.manifest import write_manifest
from mirrorlab.results.recipes import RECIPES, recipe_frames, seeds_of, stage_folder
from mirrorlab.results.retrain import DONE_FILE, TASK_FILE, _portable

SHIPPED_FILES = ("log.csv", "run.json")
"""what a shipped result keeps besides its checkpoint and :data:`RECIPE_FILE`: the log behind its curve and the
run's settings (the stages' stage.json stay under runs/: recipe.json holds each one's spec, commit and times)"""
SEED_0_ONLY = ("log.csv",)
"""what only seed 0 ships: the training curves and frames-to-95 % are drawn for seed 0, and ``reproduce --seeds``
reads the other seeds' checkpoints and recipe.json only (their policies without the critic,
:func:`~mirrorlab.learning.policies.evaluation_only`)"""


def _check_not_foreign(target: Path, recipe: str) -> None:
    """A data/ folder that holds another run (no recipe in its run.json, or another one) is never overwritten."""
    record = target / "run.json"
    if not record.exists():
        return
    made_by = (json.loads(record.read_text()).get("recipe") or {}).get("recipe")
    if made_by != recipe:
        raise MirrorlabError(f"{target} holds a run that recipe {recipe} did not make ({'recipe ' + made_by if made_by else 'no recipe'} "
                             f"in its run.json): rename that folder (and what reads it) before --ship puts {recipe} there")


RECIPE_FILE = "recipe.json"
"""what a shipped result records of the recipe that made it: its stages, their commits, CPU and wall time"""


def _stage_record(runs: Path, recipe, seed: int, stage) -> dict | None:
    """What ``stage.json`` records of ``stage`` at ``seed`` (its spec, commit, CPU and wall seconds), or None when
    it has not finished. A dataset stage whose folder was deleted once its reader finished (1.4 GB of pictures,
    remade identically by its command) is recovered from the reader's ``run.json``, which keeps the dataset's
    own record: its commit is known, its CPU time is not (None)."""
    done = stage_folder(runs, recipe.name, seed, stage.name) / DONE_FILE
    if done.exists():
        return json.loads(done.read_text())
    if stage.command != "dataset":
        return None
    task = stage_folder(runs, recipe.name, seed, stage.name) / TASK_FILE
    for reader in recipe.stages:
        run = stage_folder(runs, recipe.name, seed, reader.name) / "run.json"
        if (reader is not stage and (stage_folder(runs, recipe.name, seed, reader.name) / DONE_FILE).exists()
                and task.exists() and run.exists()):
            meta = json.loads(run.read_text()).get("dataset_meta")
            if meta and meta.get("seed") == seed:
                return {"spec": json.loads(task.read_text()), "git_commit": meta["git_commit"], "cpu_s_total": None,
                        "wall_s": None}
    return None


def recipe_record(runs: str | Path, recipe, seed: int) -> dict:
    """The :data:`RECIPE_FILE` of ``recipe``'s result at ``seed``: each stage's spec, commit and times (from its
    ``stage.json``, :func:`_stage_record`), the CPU seconds of them all (of those recorded) and the frames they
    trained."""
    stages = []
    for s in recipe.stages:
        done = _stage_record(Path(runs), recipe, seed, s)
        # the paths into the runs folder as a plan of runs="runs" names them, wherever the stages ran
        settings = json.loads(json.dumps(_portable(done["spec"]["settings"], Path(runs))).replace('"<runs>/', '"runs/'))
        stages.append({"stage": s.name, "command": s.command, "settings": settings,
                       "git_commit": done["git_commit"], "cpu_s": done["cpu_s_total"], "wall_s": done["wall_s"]})
    return {"recipe": recipe.name, "seed": seed, "about": recipe.about, "checkpoint": recipe.checkpoint,
            "frames": recipe_frames(recipe), "cpu_s": round(sum(s["cpu_s"] or 0 for s in stages), 1),
            "stages": stages,
            "command": f"python -m mirrorlab reproduce --retrain --only {recipe.name}" + (f" --seeds {seed + 1}" if seed else "")}


def shipped_folder(data: str | Path, recipe: str, seed: int = 0) -> Path:
    """Where ``recipe``'s result at training ``seed`` ships: ``data/<recipe>/`` for seed 0 (what the tables,
    chapters and tests read) and ``data/seed<N>/<recipe>/`` for the other seeds (what ``reproduce --seeds``
    evaluates)."""
    return Path(data) / recipe if seed == 0 else Path(data) / f"seed{seed}" / recipe


def ship(runs: str | Path, data: str | Path, recipes=None, seeds: int | None = None) -> list[Path]:
    """Put each finished recipe's result at each of its training seeds (or its first ``seeds``) from ``runs``
    into :func:`shipped_folder`: the
    checkpoint the tables evaluate, :func:`~mirrorlab.core.checkpoint.slim` (without the optimiser's and the
    random generators' state, which resuming needs and evaluation does not), its log, run.json and stage.json, and
    :data:`RECIPE_FILE` (``reproduce --retrain --ship``). The folder is built beside its place and swapped in
    whole, so a crash leaves the old one or the new one; a recipe not finished at that seed is left as it is."""
    shipped = []
    for r, seed in ((r, s) for r in (recipes or RECIPES).values() for s in seeds_of(r, seeds)):
        folder = stage_folder(runs, r.name, seed, r.result.name)
        if any(_stage_record(Path(runs), r, seed, s) is None for s in r.stages):
            continue
        target = shipped_folder(data, r.name, seed)
        _check_not_foreign(target, r.name)
        fresh, old = target.with_name(f".{r.name}.shipping"), target.with_name(f".{r.name}.old")
        shutil.rmtree(fresh, ignore_errors=True)
        fresh.mkdir(parents=True)
        ckpt = slim(load_checkpoint(folder / r.checkpoint))
        if _without_critic(r, seed, ckpt):
            ckpt = evaluation_only(ckpt)
        atomic_save(ckpt, fresh / r.checkpoint)
        for name in SHIPPED_FILES:
            if (folder / name).exists() and (seed == 0 or name not in SEED_0_ONLY):
                shutil.copyfile(folder / name, fresh / name)
        for ref in r.also_ships:  # "teacher/best.pt": a file of another stage, in a folder of that name
            stage, file = ref.split("/")
            (fresh / stage).mkdir(exist_ok=True)
            atomic_save(slim(load_checkpoint(stage_folder(runs, r.name, seed, stage) / file)), fresh / stage / file)
        atomic_write_text(fresh / RECIPE_FILE, json.dumps(recipe_record(runs, r, seed), indent=2) + "\n")
        shutil.rmtree(old, ignore_errors=True)
        if target.exists():
            os.replace(target, old)
        os.replace(fresh, target)
        shutil.rmtree(old, ignore_errors=True)
        shipped.append(target)
    if shipped or drop_critics(data, recipes or RECIPES):
        write_manifest(data)
    return shipped


def _without_critic(r, seed: int, ckpt: dict) -> bool:
    """A shipped policy is evaluated (and read as a teacher, which reads action means only), never trained on,
    unless it is seed 0 of a recipe that a chapter or a test trains on from (:attr:`Recipe.trained_on`)."""
    return ckpt.get("kind", "policy") == "policy" and (seed != 0 or not r.trained_on) and not ckpt.get(EVALUATION_ONLY)


CHAPTER_RUNS_EVALUATED = ("reacher-scratch/modular/best.pt", "reacher-scratch/semi-modular/best.pt",
                          "reacher-scratch/combined/best.pt")
"""shipped runs that are no recipe's result and that nothing trains on from (chapter 10's from-scratch runs, which
it evaluates and whose logs it draws): they ship without their critic too"""


def drop_critics(data: str | Path, recipes=None, runs: tuple[str, ...] = CHAPTER_RUNS_EVALUATED) -> list[Path]:
    """Rewrite each shipped checkpoint under ``data`` that :func:`_without_critic` says goes without its critic,
    and each of ``runs`` (paths under ``data``), that still has it, as
    :func:`~mirrorlab.learning.policies.evaluation_only` (atomically; the acting weights unchanged). ``--ship``
    ends with it, so data/ follows :attr:`Recipe.trained_on` also for the results a rule made earlier shipped
    with their critic. Returns the checkpoints rewritten."""
    # (path, whether a checkpoint there goes without its critic): each recipe's shipped results, then ``runs``
    checked = [(shipped_folder(data, r.name, seed) / r.checkpoint,
                lambda ckpt, r=r, seed=seed: _without_critic(r, seed, ckpt))
               for r in (recipes or RECIPES).values() for seed in r.seeds]
    checked += [(Path(data) / rel, lambda ckpt: not ckpt.get(EVALUATION_ONLY)) for rel in runs]
    rewritten = []
    for path, without in checked:
        if path.exists() and without(ckpt := load_checkpoint(path)):
            atomic_save(evaluation_only(ckpt), path)
            rewritten.append(path)
    return rewritten
