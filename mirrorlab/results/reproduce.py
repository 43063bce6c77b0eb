"""``make reproduce``: evaluate every shipped result and write the results.

Every row of the tables (:data:`mirrorlab.results.recipes.ROWS`) is one recipe's result, and ``data/<recipe>/``
ships it: seed 0's checkpoint, put there by ``reproduce --retrain --ship`` with its log, run.json,
stage.json and ``recipe.json`` (the stages that made it, their commits and CPU time). Writes to
``figures/``:

- ``results.md`` and ``results.json``: thesis vs mirrorlab, row by row;
- ``<row>_training.png``: the result's training log (test poses reached, reward);
- ``<row>_potential.png``: the potential per frame over the first poses (Figure 25's kind);
- ``<row>_frames.png``: agent and target side by side at the start and end of a pose;
- ``<row>_episode.gif``: one pose, frame by frame (the thesis's videos, Tables 7 and 9);
- ``reacher-tracking_episode.gif``: the still-target and the tracking policy on one moving target (Table 10).

:func:`evaluate_runs` evaluates the same rows on every retrained seed under ``runs/`` instead.
"""
from __future__ import annotations

import json
import multiprocessing
import time
from pathlib import Path

import numpy as np

from mirrorlab.core.checkpoint import atomic_write_text
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.core.paths import in_repo
from mirrorlab.results.retrain import RECIPE_FILE


def pose_frames(policy, ckpt: dict, path: Path, seed: int, targets: str = "ground-truth", poses: int = 3) -> None:
    """A strip of render() pictures: for a few poses, the start and the frame 150 frames later."""
    import cv2

    from mirrorlab.evaluation.still import make_test_env
    from mirrorlab.learning.ppo import act_on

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


def episode_gif(policy, ckpt: dict, path: Path, seed: int, targets: str = "ground-truth", frames: int = 150,
                every: int = 3, size: int = 140) -> None:
    """An animated GIF of one test pose: agent and mirror side by side, every ``every``-th of ``frames`` frames
    (at the env's own pace: 0.0165 s frames play at 0.05 s for ``every=3``)."""
    from PIL import Image

    from mirrorlab.evaluation.still import make_test_env
    from mirrorlab.learning.ppo import act_on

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
    import cv2
    from PIL import Image

    from mirrorlab.envs import make
    from mirrorlab.learning.ppo import act_on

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
    from mirrorlab.learning.loaders import load_policy
    from mirrorlab.evaluation.tracking import TABLE_10_POLICIES

    reacher = [(title, data / ckpt) for agent, title, ckpt, lead in TABLE_10_POLICIES
               if agent == "reacher" and lead is None]
    if all(path.exists() for _, path in reacher):
        tracking_gif([(title.split(" (")[0], load_policy(path)[0]) for title, path in reacher],
                     figures / "reacher-tracking_episode.gif")


def table_10_group(data: Path, rows, at_most: int | None = None) -> list[dict]:
    """Some of Table 10's rows (:func:`mirrorlab.evaluation.tracking.table_10`), for one job of ``reproduce``."""
    from mirrorlab.envs.mirror import shared_target_pictures
    from mirrorlab.evaluation.tracking import TABLE_10_SEED, table_10

    with shared_target_pictures():  # the group's policies follow the same sequences: one picture per target pose
        return table_10(rows, data=data, seed=TABLE_10_SEED, at_most=at_most)


def _run_job(job):
    """(index, fn(*args), seconds it took) for a job (index, fn, args) of ``reproduce``'s pool."""
    i, fn, args = job
    t0 = time.perf_counter()
    result = fn(*args)
    return i, result, time.perf_counter() - t0


def _one_thread() -> None:
    import torch

    torch.set_num_threads(1)


def table_10_lines(results: list[dict]) -> list[str]:
    from mirrorlab.evaluation.tracking import SKIP_FRAMES, table_10_markdown

    return ["", "## Table 10: moving targets", "",
            "The first test sequences (300 poses of the agent's own random movement, never trained on), a new "
            "target pose every n frames, agents starting from seed 1, exact. Under 0.1 and the mean potential: "
            f"frames after each sequence's first {SKIP_FRAMES}; lag: the shift k minimising the mean distance "
            "between agent(t) and target(t - k); targets reached (n >= 10): under 0.1 within their n frames. "
            "Units: metres (reacher, humanoid), radians (Pepper). The thesis (Table 10) gave no numbers: the "
            "still-target policy \"can not follow the targets at all\" at n = 1 and 3, and \"reached the "
            "targets\" at n = 10.", "", *table_10_markdown(results).rstrip("\n").splitlines(), "",
            "Each row is printed by `python -m mirrorlab evaluate data/CHECKPOINT --moving N --sequences K --seed 1"
            " [--targets understand] [--lead K]` (K: the frames the row leads by), with the checkpoints " + ", ".join(
                f"`data/{c}`" for c in dict.fromkeys(r["checkpoint"] for r in results)) + "."]


def frames_to_reach(rows: list[dict], rate: float = 0.95) -> int | None:
    """Frames of training until the periodic pose test first reached ``rate`` of its poses (None: never)."""
    for r in rows:
        if r.get("test_poses_reached", float("nan")) >= rate:
            return int(r["frames"])
    return None


def row_name(row) -> str:
    """The figures' name of a row: its recipe, ``-understand`` added for understood targets."""
    return row.recipe + ("-understand" if row.targets == "understand" else "")


def evaluate_row(row, checkpoint: Path, understanding: Path | None, seed: int, progress: bool = False):
    """One row on one checkpoint: (policy, ckpt, its pose evaluation, its summary with the hurray tries', the hurray
    tries' evaluation or None)."""
    from mirrorlab.evaluation.still import evaluate_poses
    from mirrorlab.learning.loaders import load_policy

    policy, ckpt = load_policy(checkpoint)
    result = evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], poses=row.poses, seed=seed, targets=row.targets,
                            understanding=understanding, progress=progress)
    summary, hurray = result.summary(), None
    if row.hurray:
        hurray = evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], poses=row.hurray, seed=seed,
                                pose_set="hurray")
        summary["hurray"] = hurray.summary()
    return policy, ckpt, result, summary, hurray


def shipped_understanding(row, env: str, data: Path) -> Path | None:
    """The shipped understanding network a row reads its targets with (None: ground-truth targets)."""
    from mirrorlab.results.recipes import RECIPES, UNDERSTANDING

    if row.targets != "understand":
        return None
    return data / UNDERSTANDING[env] / RECIPES[UNDERSTANDING[env]].checkpoint


def evaluate_shipped(row, data: Path, figures: Path | None, seed: int) -> dict:
    """A row of ``make reproduce``: its recipe's shipped result (``data/<recipe>/``), evaluated on
    ``row.poses`` test poses of ``seed``, with its figures (``figures=None``: none, for a row whose result
    and targets an earlier row already drew)."""
    from mirrorlab.results.plots import potential_plot, training_curve
    from mirrorlab.results.recipes import RECIPES, recipe_env, recipe_frames
    from mirrorlab.training.runfolder import read_log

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
    made = json.loads((folder / RECIPE_FILE).read_text()) if (folder / RECIPE_FILE).exists() else {}
    return {"table": row.table, "title": row.title, "recipe": row.recipe, "thesis": row.thesis,
            "targets": row.targets, **summary, "checkpoint": in_repo(checkpoint), "trained_frames": ckpt["frames"],
            "recipe_frames": recipe_frames(recipe), "frames_with_dependencies": recipe_frames(recipe, True),
            "frames_to_95_percent": frames_to_reach(log), "eval_seconds": round(seconds, 1),
            "cpu_s": made.get("cpu_s"), "training_seed": made.get("seed"), "git_commit": ckpt["git_commit"]}


def table_5() -> list[dict]:
    """Table 5: the parameter counts of mirrorlab's networks next to the thesis's."""
    from mirrorlab import envs as mirror_envs
    from mirrorlab.results.experiments import TABLE_5
    from mirrorlab.learning.networks import APPROACHES, count_parameters, make_network
    from mirrorlab.learning.understanding import UnderstandingNet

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
    from mirrorlab.learning.loaders import load_understanding

    out = []
    for path in sorted(data.glob("*-understanding/best.pt")):
        _, ckpt = load_understanding(path)
        out.append({"env": ckpt["env"], "source": ckpt.get("source", "self"), "epoch": ckpt["epoch"],
                    "val_mse": ckpt["val_mse"],
                    "val_errors": ckpt["val_errors"], "unit": ckpt["unit"], "command": ckpt["command"],
                    "git_commit": ckpt["git_commit"], "checkpoint": in_repo(path)})
    return out


def _reads(understanding: dict) -> str:
    """What an understanding network reads: the agent's own pictures, or the human in its mirror (the dance's)."""
    return "the human in its mirror" if understanding.get("source") == "human" else "its own body"


def _frames(n) -> str:
    return f"{n:,}" if n is not None else "never"


def _cpu_hours(seconds) -> str:
    return "-" if seconds is None else f"{seconds / 3600:.2f}"


def _count(r: dict) -> str:
    return f"{r['reached']}/{r['attempted']} ({100 * r['success_rate']:.1f} %)"


def rows_markdown(results: list[dict]) -> list[str]:
    """Tables 8, 7 and 6 (:data:`TABLE_TITLES`): one line per row of :func:`evaluate_shipped`."""
    lines = []
    for table, title, rows in _by_table(results):
        hurray = table == "6"
        lines += ["", f"## {title}", "",
                  "| row | thesis | mirrorlab | frames (with what it builds on) | frames to 95 % (training log) | "
                  "CPU h" + (" | hurray held |" if hurray else " |"), "|---|---|---|---|---|---|" + "---|" * hurray]
        for r in rows:
            own, total = r["recipe_frames"], r["frames_with_dependencies"]
            frames = f"{own:,}" + (f" ({total:,})" if total != own else "")
            line = (f"| {r['title']} | {r['thesis']} | {_count(r)} | {frames} | {_frames(r['frames_to_95_percent'])} "
                    f"| {_cpu_hours(r['cpu_s'])} |")
            if hurray:
                h = r["hurray"]
                line += f" {h['reached']}/{h['attempted']} (median final potential {h['median_final_potential']} rad) |"
            lines.append(line)
    return lines


def results_markdown(results: list[dict], seed: int, counts: list[dict], understanding: list[dict],
                     moving: list[dict] = ()) -> str:
    from mirrorlab.results.recipes import RECIPES

    lines = [
        "# Results: the thesis vs mirrorlab",
        "",
        "Every row is one recipe's result (`mirrorlab/results/recipes.py`), trained from scratch by "
        "`python -m mirrorlab reproduce --retrain` on training seed 0 and shipped in `data/<recipe>/`. Pose "
        "evaluation by the thesis code's protocol (Euclidean potential under 0.1 for 50 consecutive frames, at "
        "most 300 frames per pose, agent reset at each target), on poses from the test pool, evaluation seed "
        f"{seed} (never used in training or to choose anything), exact (the policies act in float64: the same "
        "counts on any x86 CPU and thread count). Written by `make reproduce`. Frames: the recipe's own stages, "
        "and in brackets with the recipes it builds on (a policy it starts from, a teacher, a dataset); CPU h: "
        "the recipe's own stages on seed 0. Every training seed of the headline recipes, as far as the retrain has got: `runs/results.md`.",
        *rows_markdown(results),
        "",
        "## Table 5: parameters", "", "| network | thesis | mirrorlab |", "|---|---|---|"]
    for c in counts:
        lines.append(f"| {c['network']} | {c['thesis']:,} | {c['mirrorlab']:,} |")
    if understanding:
        lines += ["", "## Understanding networks: validation error", "",
                  "| env | reads | epoch kept | mean error per key point | per key point |", "|---|---|---|---|---|"]
        for u in understanding:
            scale, unit = (1000, "mm") if u["unit"] == "m" else (1, u["unit"])
            per = ", ".join(f"{k} {scale * v:.1f} {unit}" for k, v in u["val_errors"].items() if k != "mean")
            lines.append(f"| {u['env']} | {_reads(u)} | {u['epoch']} | {scale * u['val_errors']['mean']:.1f} {unit} "
                         f"| {per} |")
    if moving:
        lines += table_10_lines(moving)
    lines += ["", "## The recipes", "",
              "Each result is remade from scratch by `python -m mirrorlab reproduce --retrain --only RECIPE` (with "
              "the recipes it builds on, if they are not under `runs/` yet); the commit is its checkpoint's.", ""]
    commits = {r["recipe"]: r["git_commit"] for r in results}
    commits.update({u["checkpoint"].split("/")[1]: u["git_commit"] for u in understanding})
    for name, commit in commits.items():
        lines.append(f"- `{name}`: {RECIPES[name].about} (commit {commit[:7] if commit else '?'})"
                     if name in RECIPES else f"- `{name}` (commit {commit[:7] if commit else '?'})")
    return "\n".join(lines) + "\n"


def reproduce(data: str | Path | None = None, figures: str | Path | None = None, poses: int | None = None,
              seed: int = 2026, hurray_tries: int | None = None, tracking_sequences: int | None = None,
              tracking_rows=None, rows=None, workers: int = 2) -> list[dict]:
    """Evaluate the shipped results and write ``results.md``, ``results.json`` and the figures:
    each row of ``rows`` (default :data:`mirrorlab.results.recipes.ROWS`) on its own number of test poses
    (``poses``, ``hurray_tries``: that many instead, for a quick run), and Table 10's rows on their
    sequence counts (``tracking_sequences``: at most that many, ``tracking_rows``: only these rows),
    on ``workers`` processes."""
    from dataclasses import replace

    from mirrorlab.core.paths import DATA, FIGURES
    from mirrorlab.results.recipes import RECIPES, ROWS

    if (poses is not None and poses < 1) or (hurray_tries is not None and hurray_tries < 1):
        raise MirrorlabError(f"reproduce needs at least one pose and one hurray try (got --poses {poses}, "
                             f"--hurray-tries {hurray_tries})")
    data, figures = Path(data or DATA), Path(figures or FIGURES)
    rows = [replace(r, poses=poses or r.poses, hurray=(hurray_tries or r.hurray) if r.hurray else 0)
            for r in (ROWS if rows is None else rows)]
    shipped = [r for r in rows if (data / r.recipe / RECIPES[r.recipe].checkpoint).exists()]
    if not shipped:
        first = RECIPES[rows[0].recipe]
        raise MirrorlabError(f"no shipped results under {data}/: expected {data}/{first.name}/{first.checkpoint} "
                             f"(put them there with `python -m mirrorlab reproduce --retrain --ship`)")
    figures.mkdir(parents=True, exist_ok=True)
    from mirrorlab.evaluation.tracking import TABLE_10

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
    counts, understanding = table_5(), understanding_errors(data)
    md = results_markdown(results, seed, counts, understanding, moving)
    report = {"eval_seed": seed, "rows": results, "table_5": counts, "table_10": moving,
              "understanding": understanding}
    before = figures / "results.json"
    differences = compare_counts(json.loads(before.read_text()), report) if before.exists() else []
    atomic_write_text(figures / "results.md", md)
    atomic_write_text(figures / "results.json", json.dumps(report, indent=2) + "\n")
    print()
    print(md)
    print(f"wrote {figures}/results.md, results.json and the figures")
    if before.exists():
        print("every count as in the results this replaced" if not differences else
              "counts that differ from the results this replaced:\n" + "\n".join(f"  {d}" for d in differences))
    return results


def compare_counts(old: dict, new: dict) -> list[str]:
    """The counts (poses reached, hurray held, parameters, Table 10's numbers) of ``new`` results that differ from
    ``old``'s, row by row, one line each ("row: 99/100 before, 98/100 now"); rows in only one of them are named too."""
    def counts(report: dict) -> dict:
        out = {}
        for r in report.get("rows", []):
            out[f"Table {r['table']}, {r['title']}"] = f"{r['reached']}/{r['attempted']}"
            if "hurray" in r:
                out[f"Table {r['table']}, {r['title']} (hurray)"] = (f"{r['hurray']['reached']}/"
                                                                     f"{r['hurray']['attempted']}")
        for r in report.get("table_5", []):
            out[f"{r['network']} (parameters)"] = f"{r['mirrorlab']:,}"
        for r in report.get("table_10") or []:
            out[f"Table 10, {r['title']}, {r['targets']}, n = {r['moving']}"] = (
                f"{r['fraction_under_threshold']} under the threshold, mean potential {r['mean_potential']}, "
                f"lag {r['lag_frames']}")
        return out

    a, b = counts(old), counts(new)
    lines = [f"{k}: {a[k]} before, {b[k]} now" for k in a if k in b and a[k] != b[k]]
    lines += [f"{k}: only before ({a[k]})" for k in a if k not in b]
    lines += [f"{k}: new ({b[k]})" for k in b if k not in a]
    return lines


# --- the retrained recipes, on every seed (reproduce --retrain) ------------------------------------------------

def recipe_cpu_s(runs: Path, recipe, seed: int) -> float | None:
    """The CPU seconds of a recipe's own stages at ``seed`` (its dependencies' are theirs), or None
    while a stage is unfinished."""
    from mirrorlab.results.recipes import stage_folder

    total = 0.0
    for stage in recipe.stages:
        done = stage_folder(runs, recipe.name, seed, stage.name) / "stage.json"
        if not done.exists():
            return None
        total += json.loads(done.read_text())["cpu_s_total"]
    return round(total, 1)


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes, hex."""
    import hashlib

    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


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
    import torch

    if entry.get("attempted") != row.poses or entry.get("targets", "ground-truth") != row.targets:
        return False
    if "checkpoint_sha256" in entry:
        return all(entry.get(k) == fingerprint.get(k) for k in ("checkpoint_sha256", "understanding_sha256"))
    meta = torch.load(checkpoint, map_location="cpu", weights_only=True)
    return (entry.get("git_commit"), entry.get("trained_frames")) == (meta["git_commit"], meta["frames"])


def evaluate_runs(runs: str | Path = "runs", rows=None, recipes=None, seeds: int | None = None, seed: int = 2026,
                  out: str | Path | None = None, progress: bool = True) -> list[dict]:
    """Evaluate every row of ``rows`` (default :data:`mirrorlab.results.recipes.ROWS`) on each seed its recipe
    was retrained on under ``runs``; write ``results.md`` and ``results.json`` to ``out`` (default:
    ``runs``). A seed whose result is not finished yet is left out of its row, and said so.

    A row and seed that ``out/results.json`` already holds for the same checkpoint file (its SHA-256, and the
    understanding network's), poses and evaluation seed is taken from there, not evaluated again: a retrain
    resumed for one more seed evaluates that seed only. The rows of ``results.json`` outside ``rows`` are kept."""
    from statistics import mean

    from mirrorlab.results.recipes import RECIPES, ROWS, UNDERSTANDING, recipe_env, seeds_of, stage_folder

    rows, recipes, runs = ROWS if rows is None else rows, recipes or RECIPES, Path(runs)
    out = Path(out or runs)
    earlier = _earlier_results(out, seed)
    results = []
    for row in rows:
        recipe = recipes[row.recipe]
        entries, missing = [], []
        for s in seeds_of(recipe, seeds):
            folder = stage_folder(runs, recipe.name, s, recipe.result.name)
            if not (folder / "stage.json").exists():
                missing.append(s)
                continue
            path = folder / recipe.checkpoint
            understanding = None
            if row.targets == "understand":
                reader = recipes[UNDERSTANDING[recipe_env(recipe)]]
                understanding = stage_folder(runs, reader.name, s, reader.result.name) / reader.checkpoint
            fingerprint = {"checkpoint_sha256": file_sha256(path),
                           **({"understanding_sha256": file_sha256(understanding)} if understanding else {})}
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
                     "cpu_s": recipe_cpu_s(runs, recipe, s), "git_commit": ckpt["git_commit"], **fingerprint}
            entries.append(entry)
        rates = [e["success_rate"] for e in entries]
        results.append({"table": row.table, "title": row.title, "recipe": row.recipe, "thesis": row.thesis,
                        "targets": row.targets, "poses": row.poses, "seeds": entries, "missing_seeds": missing,
                        "mean": round(mean(rates), 4) if rates else None,
                        "min": min(rates, default=None), "max": max(rates, default=None)})
    chosen = {r["title"] for r in results}
    kept = [r for title, r in earlier.items() if title not in chosen]  # rows another --only evaluated
    # the tables' own order; rows of no table (a test's) keep the order results.json had, new ones go last
    order = {r.title: i for i, r in enumerate(ROWS)}
    order.update({t: len(ROWS) + i for i, t in enumerate(earlier) if t not in order})
    results = sorted(results + kept, key=lambda r: order.get(r["title"], len(order)))
    out.mkdir(parents=True, exist_ok=True)
    md = seeds_markdown(results, seed) + cpu_markdown(runs, recipes)
    atomic_write_text(out / "results.md", md)
    atomic_write_text(out / "results.json", json.dumps({"eval_seed": seed, "rows": results}, indent=2) + "\n")
    if progress:
        print()
        print(md)
        print(f"wrote {out}/results.md and results.json")
    return results


TABLE_TITLES = {"8": "Table 8: poses reached", "7": "Table 7: the reward functions on the reacher",
                "6": "Table 6: Pepper"}


def _by_table(results: list[dict]):
    """(table, its title, its rows) for each table of :data:`TABLE_TITLES` that ``results`` has rows of, in order."""
    for table, title in TABLE_TITLES.items():
        rows = [r for r in results if r["table"] == table]
        if rows:
            yield table, title, rows


def _percent(rate) -> str:
    return "-" if rate is None else f"{100 * rate:.1f} %"


def cpu_markdown(runs: Path, recipes) -> str:
    """Every recipe's own CPU time on training seed 0 under ``runs`` (the retrain's budget, one line per recipe)
    and their sum; a recipe not finished there is listed as such and left out of the sum."""
    from mirrorlab.results.recipes import recipe_frames

    lines = ["", "## CPU time on training seed 0, every recipe", "",
             "The recipe's own stages (a stage resumed after a kill counts every process that worked on it).", "",
             "| recipe | frames | CPU h |", "|---|---|---|"]
    total, finished = 0.0, 0
    for name, recipe in recipes.items():
        if 0 not in recipe.seeds:
            continue
        cpu = recipe_cpu_s(runs, recipe, 0)
        finished += cpu is not None
        total += cpu or 0.0
        frames = recipe_frames(recipe)  # 0: no PPO stage (an understanding network)
        lines.append(f"| `{name}` | {f'{frames:,}' if frames else '-'} | "
                     f"{'not finished' if cpu is None else _cpu_hours(cpu)} |")
    lines.append(f"| the {finished} finished | | {_cpu_hours(total)} |")
    return "\n".join(lines) + "\n"


def seeds_markdown(results: list[dict], seed: int) -> str:
    """The retrained tables: each seed's count, the mean and the min-max over seeds, and each recipe's CPU time."""
    width = max((len(r["seeds"]) + len(r["missing_seeds"]) for r in results), default=1)
    lines = ["# Results: every recipe retrained from scratch", "",
             f"Written by `python -m mirrorlab reproduce --retrain`. Pose evaluation by the thesis code's protocol, "
             f"exact (float64), test poses of evaluation seed {seed}; each training seed's count, then the mean "
             f"and the range over seeds. CPU time: the recipe's own stages on that seed (its dependencies' are "
             f"theirs), in hours."]
    for table, title, rows in _by_table(results):
        hurray = table == "6"
        lines += ["", f"## {title}", "",
                  "| row | recipe | thesis | " + " | ".join(f"seed {i}" for i in range(width))
                  + " | mean | min-max | CPU h (seed 0) |" + (" hurray held |" if hurray else ""),
                  "|" + "---|" * (6 + width + hurray)]
        for r in rows:
            by_seed = {e["training_seed"]: e for e in r["seeds"]}
            cells = [f"{by_seed[i]['reached']}/{by_seed[i]['attempted']}" if i in by_seed
                     else ("not yet" if i in r["missing_seeds"] else "") for i in range(width)]
            span = "-" if r["min"] is None else f"{_percent(r['min'])} - {_percent(r['max'])}"
            cpu = by_seed.get(0, {}).get("cpu_s")
            line = (f"| {r['title']} | `{r['recipe']}` | {r['thesis']} | " + " | ".join(cells)
                    + f" | {_percent(r['mean'])} | {span} | {_cpu_hours(cpu)} |")
            if hurray:
                line += " " + ", ".join(f"{e['hurray']['reached']}/{e['hurray']['attempted']}" for e in r["seeds"]) + " |"
            lines.append(line)
    return "\n".join(lines) + "\n"
