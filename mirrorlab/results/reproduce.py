"""``make reproduce``: evaluate every shipped result and write the results.

Every row of the tables (:data:`mirrorlab.results.rows.EVALUATED_ROWS`) is one recipe's result, and ``data/<recipe>/``
ships it: seed 0's checkpoint, put there by ``reproduce --retrain --ship`` with its log, run.json,
stage.json and ``recipe.json`` (the stages that made it, their commits and CPU time). :func:`reproduce` runs
every row as a job on a pool of processes and writes to ``figures/``:

- ``results.md`` and ``results.json``: thesis vs mirrorlab, row by row (:mod:`mirrorlab.results.markdown`,
  from the rows of :mod:`mirrorlab.results.tables`);
- each row's training curve, potential plot, frames and episode GIF, and Table 10's GIF
  (:mod:`mirrorlab.results.figures`).

:func:`evaluate_runs` evaluates the same rows on every retrained seed under ``runs/`` instead, with each
recipe's CPU time (:mod:`mirrorlab.results.cpu`).
"""
from __future__ import annotations

import json
import multiprocessing
import time
from dataclasses import replace
from pathlib import Path
from statistics import mean

import torch

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.core.paths import DATA, FIGURES, in_repo
from mirrorlab.results.dance_table import DANCE_ROWS, dance_table
from mirrorlab.results.table_10 import TABLE_10
from mirrorlab.results.cpu import cpu_markdown, recipe_cpu_s, shipped_cpu_s
from mirrorlab.results.figures import tracking_figure
from mirrorlab.results.manifest import sha256
from mirrorlab.results.markdown import compare_counts, results_markdown, seeds_markdown, write_results
from mirrorlab.results.recipes import RECIPES, recipe_env, seeds_of, stage_folder
from mirrorlab.results.rows import EVALUATED_ROWS, UNDERSTANDING
from mirrorlab.results.retrain import DONE_FILE
from mirrorlab.results.ship import RECIPE_FILE, shipped_folder
from mirrorlab.results.tables import (HURRAY_START_NOISE, evaluate_row, evaluate_shipped, row_name, table_5, table_10_group,
                                      understanding_errors)


def _run_job(job):
    """(index, fn(*args), seconds it took) for a job (index, fn, args) of ``reproduce``'s pool."""
    i, fn, args = job
    t0 = time.perf_counter()
    result = fn(*args)
    return i, result, time.perf_counter() - t0


def _one_thread() -> None:
    """A pool worker's initializer: torch on one thread, as the pool has a worker per core."""
    torch.set_num_threads(1)


def reproduce(data: str | Path | None = None, figures: str | Path | None = None, poses: int | None = None,
              seed: int = 2026, hurray_tries: int | None = None, tracking_sequences: int | None = None,
              tracking_rows=None, rows=None, workers: int = 2, dance_rows=None) -> list[dict]:
    """Evaluate the shipped results and write ``results.md``, ``results.json`` and the figures:
    each row of ``rows`` (default :data:`mirrorlab.results.rows.EVALUATED_ROWS`) on its own number of test poses
    (``poses``, ``hurray_tries``: that many instead, for a quick run), and Table 10's rows on their
    sequence counts (``tracking_sequences``: at most that many, ``tracking_rows``: only these rows), and the
    dance's rows (``dance_rows``, default :data:`mirrorlab.results.dance_table.DANCE_ROWS`), on ``workers``
    processes."""
    if (poses is not None and poses < 1) or (hurray_tries is not None and hurray_tries < 1):
        raise MirrorlabError(f"reproduce needs at least one pose and one hurray try (got --poses {poses}, "
                             f"--hurray-tries {hurray_tries})")
    data, figures = Path(data or DATA), Path(figures or FIGURES)
    rows = [replace(r, poses=poses or r.poses, hurray=(hurray_tries or r.hurray) if r.hurray else 0)
            for r in (EVALUATED_ROWS if rows is None else rows)]
    shipped = [r for r in rows if (data / r.recipe / RECIPES[r.recipe].checkpoint).exists()]
    if not shipped:
        first = RECIPES[rows[0].recipe]
        raise MirrorlabError(f"no shipped results under {data}/: expected {data}/{first.name}/{first.checkpoint} "
                             f"(put them there with `python -m mirrorlab reproduce --retrain --ship`)")
    figures.mkdir(parents=True, exist_ok=True)
    # every row is a job of its own, on a pool of `workers` processes of one thread each (make reproduce has
    # two cores). Table 10's rows go first, one job per policy and target source: they are the longest, and
    # the short pose rows after them fill the gaps. A Pool, not an executor: leaving the block on an error
    # or Ctrl-C terminates its workers instead of waiting for them.
    rows_10 = TABLE_10 if tracking_rows is None else tracking_rows
    groups: dict = {}
    for row in rows_10:
        # one job per policy; the rows that read their targets with the understanding network share one, as
        # every policy follows the same sequences and a picture read once is not read again
        # (evaluation.shared_guesses)
        key = ("understand", row.agent) if row.targets == "understand" else (row.checkpoint, row.lead)
        groups.setdefault(key, []).append(row)
    # the pictures read by the understanding network first, then Pepper's rows (its physics is the slowest)
    by_cost = sorted(groups.values(), key=lambda g: (g[0].targets == "ground-truth", "pepper" not in g[0].title))
    jobs = [("10", f"Table 10: {g[0].agent}, understood targets" if g[0].targets == "understand" else
             f"Table 10: {g[0].title}", table_10_group, (data, g, tracking_sequences)) for g in by_cost]
    jobs.append(("gif", "Table 10's GIF", tracking_figure, (data, figures)))
    # the dance's table: one job per tracker (its rows share the body's path and controller)
    trackers = {}
    for row in DANCE_ROWS if dance_rows is None else dance_rows:
        trackers.setdefault(row.checkpoint, []).append(row)
    jobs += [("dance", f"the dance: {g[0].title}", dance_table, (tuple(g), data)) for g in trackers.values()]
    # the 1,000-pose rows first, the slowest (pictures, Pepper) before the others
    by_poses = sorted(shipped, key=lambda r: (-r.poses, r.targets == "ground-truth", "pepper" not in r.recipe))
    # a result evaluated by two rows (Table 8's ground-truth and understanding rows) draws its figures once,
    # in the first row's job: two jobs must not write one file
    first = {}
    for r in shipped:
        first.setdefault(row_name(r), r.title)
    jobs += [("row", f"Table {r.table}: {r.title}", evaluate_shipped,
              (r, data, figures if first[row_name(r)] == r.title else None, seed)) for r in by_poses]
    out: list = [None] * len(jobs)
    t0 = time.perf_counter()
    with multiprocessing.get_context("spawn").Pool(max(1, workers), initializer=_one_thread) as pool:
        for k, (i, result, seconds) in enumerate(pool.imap_unordered(
                _run_job, [(i, fn, args) for i, (_, _, fn, args) in enumerate(jobs)])):
            out[i] = result
            print(f"[{k + 1}/{len(jobs)}, {time.perf_counter() - t0:.0f} s] {jobs[i][1]} ({seconds:.0f} s)", flush=True)
    done = {(r["title"], r["targets"]): r for (kind, _, _, _), r in zip(jobs, out) if kind == "row"}
    results = [done[(r.title, r.targets)] for r in shipped]  # in the tables' order
    order = {(row.title, row.targets, row.moving): i for i, row in enumerate(rows_10)}
    moving = sorted((r for (kind, _, _, _), group in zip(jobs, out) if kind == "10" for r in group),
                    key=lambda r: order[(r["title"], r["targets"], r["moving"])])
    danced = [r for (kind, _, _, _), group in zip(jobs, out) if kind == "dance" for r in group]
    counts, understanding = table_5(), understanding_errors(data)
    md = results_markdown(results, seed, counts, understanding, moving, danced)
    report = {"eval_seed": seed, "rows": results, "table_5": counts, "table_10": moving, "dance": danced,
              "understanding": understanding}
    before = figures / "results.json"
    differences = compare_counts(json.loads(before.read_text()), report) if before.exists() else []
    write_results(figures, md, report)
    print()
    print(md)
    print(f"wrote {figures}/results.md, results.json and the figures")
    if before.exists():
        print("every count as in the results this replaced" if not differences else
              "counts that differ from the results this replaced:\n" + "\n".join(f"  {d}" for d in differences))
    return results


# --- the retrained recipes, on every seed (reproduce --retrain) ------------------------------------------------

def _earlier_results(out: Path, seed: int) -> dict[str, dict]:
    """The rows an earlier :func:`evaluate_runs` wrote to ``out/results.json`` at the same evaluation seed, by
    title ({} when there are none)."""
    path = out / "results.json"
    if not path.exists():
        return {}
    earlier = json.loads(path.read_text())
    return {r["title"]: r for r in earlier.get("rows", [])} if earlier.get("eval_seed") == seed else {}


def _same_evaluation(entry: dict, row, fingerprint: dict, checkpoint: Path) -> bool:
    """Whether an earlier row's ``entry`` evaluated this checkpoint (and understanding network: their
    ``fingerprint``) as ``row`` asks. An entry from before checksums were recorded counts when its checkpoint's
    git commit and frames match."""
    if entry.get("attempted") != row.poses or entry.get("targets", "ground-truth") != row.targets:
        return False
    if row.hurray and (entry.get("hurray") or {}).get("start_noise", 0.0) != HURRAY_START_NOISE:
        return False  # the hurray tries from one start (one episode repeated), before they started apart
    if "checkpoint_sha256" in entry:
        return all(entry.get(k) == fingerprint.get(k) for k in ("checkpoint_sha256", "understanding_sha256"))
    meta = torch.load(checkpoint, map_location="cpu", weights_only=True)
    return (entry.get("git_commit"), entry.get("trained_frames")) == (meta["git_commit"], meta["frames"])


def result_folder(runs: Path, recipe, seed: int, shipped: bool) -> Path:
    """The folder of ``recipe``'s result at ``seed``: its last stage's under a runs folder, or where it ships."""
    return shipped_folder(runs, recipe.name, seed) if shipped else stage_folder(runs, recipe.name, seed,
                                                                                recipe.result.name)


def evaluate_runs(runs: str | Path = "runs", rows=None, recipes=None, seeds: int | None = None, seed: int = 2026,
                  out: str | Path | None = None, progress: bool = True, shipped: bool = False) -> list[dict]:
    """Evaluate every row of ``rows`` (default :data:`mirrorlab.results.rows.EVALUATED_ROWS`) on each seed its recipe
    was retrained on under ``runs``; write ``results.md`` and ``results.json`` to ``out`` (default:
    ``runs``). A seed whose result is not finished yet is left out of its row, and said so. ``shipped``: ``runs``
    is a ``data/`` folder, each seed's result in its :func:`~mirrorlab.results.ship.shipped_folder`
    (``reproduce --seeds``: the shipped seeds, without retraining).

    A row and seed that ``out/results.json`` already holds for the same checkpoint file (its SHA-256, and the
    understanding network's), poses and evaluation seed is taken from there, not evaluated again: a retrain
    resumed for one more seed evaluates that seed only. The rows of ``results.json`` outside ``rows`` are kept."""
    rows, recipes, runs = EVALUATED_ROWS if rows is None else rows, recipes or RECIPES, Path(runs)
    out = Path(out or runs)
    earlier = _earlier_results(out, seed)
    results = []
    for row in rows:
        recipe = recipes[row.recipe]
        entries, missing = [], []
        for s in seeds_of(recipe, seeds):
            folder = result_folder(runs, recipe, s, shipped)
            if not (folder / (RECIPE_FILE if shipped else DONE_FILE)).exists():
                missing.append(s)
                continue
            path = folder / recipe.checkpoint
            understanding = None
            if row.targets == "understand":
                reader = recipes[UNDERSTANDING[recipe_env(recipe)]]
                understanding = result_folder(runs, reader, s, shipped) / reader.checkpoint
            fingerprint = {"checkpoint_sha256": sha256(path),
                           **({"understanding_sha256": sha256(understanding)} if understanding else {})}
            before = next((e for e in earlier.get(row.title, {}).get("seeds", []) if e["training_seed"] == s), None)
            if before is not None and _same_evaluation(before, row, fingerprint, path):
                if progress:
                    print(f"== {row.title}, seed {s}: evaluated before, kept")
                entries.append({**before, **fingerprint})
                continue
            if progress:
                print(f"== {row.title}, seed {s}")
            _, ckpt, _, summary, _ = evaluate_row(row, path, understanding, seed, progress=progress)
            entry = {"training_seed": s, **summary, "checkpoint": in_repo(path), "trained_frames": ckpt["frames"],
                     "cpu_s": (shipped_cpu_s if shipped else recipe_cpu_s)(runs, recipe, s), "git_commit": ckpt["git_commit"], **fingerprint}
            entries.append(entry)
        rates = [e["success_rate"] for e in entries]
        results.append({"table": row.table, "title": row.title, "recipe": row.recipe, "thesis": row.thesis,
                        "targets": row.targets, "reward_alone": row.reward_alone, "alone_of": row.alone_of, "poses": row.poses, "seeds": entries, "missing_seeds": missing,
                        "mean": round(mean(rates), 4) if rates else None,
                        "min": min(rates, default=None), "max": max(rates, default=None)})
    chosen = {r["title"] for r in results}
    # rows another --only evaluated, and a plan's own rows (a test's); a row of the tables' recipes under a title the
    # tables no longer have is a renamed row's old entry, and goes
    titles, ours = {r.title for r in EVALUATED_ROWS}, {r.recipe for r in EVALUATED_ROWS}
    kept = [r for title, r in earlier.items() if title not in chosen and (title in titles or r["recipe"] not in ours)]
    # the tables' own order; rows of no table (a test's) keep the order results.json had, new ones go last
    order = {r.title: i for i, r in enumerate(EVALUATED_ROWS)}
    order.update({t: len(EVALUATED_ROWS) + i for i, t in enumerate(earlier) if t not in order})
    results = sorted(results + kept, key=lambda r: order.get(r["title"], len(order)))
    out.mkdir(parents=True, exist_ok=True)
    md = seeds_markdown(results, seed, shipped) + cpu_markdown(runs, recipes, shipped_cpu_s if shipped else recipe_cpu_s)
    write_results(out, md, {"eval_seed": seed, "rows": results})
    if progress:
        print()
        print(md)
        print(f"wrote {out}/results.md and results.json")
    return results

