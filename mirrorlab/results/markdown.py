"""The results' Markdown and JSON: ``results.md`` and ``results.json``, from the rows' dicts.

``make reproduce`` writes :func:`results_markdown` (thesis vs mirrorlab: Tables 8, 7 and 6, Table 5, the
understanding networks, Table 10, the recipes) to ``figures/``; ``reproduce --retrain`` writes
:func:`seeds_markdown` (every training seed's count) with the CPU table (:func:`mirrorlab.results.cpu.cpu_markdown`)
to ``runs/``. :func:`compare_counts` says which counts a new ``results.json`` changes.
"""
from __future__ import annotations

import json
from pathlib import Path
from statistics import median

from mirrorlab.core.checkpoint import atomic_write_text
from mirrorlab.evaluation.intervals import bootstrap_interval
from mirrorlab.evaluation.tracking import SKIP_FRAMES
from mirrorlab.results.dance_table import dance_lines
from mirrorlab.results.table_10 import table_10_markdown
from mirrorlab.results.cpu import cpu_hours
from mirrorlab.results.provenance import controller_help, named
from mirrorlab.results.recipes import RECIPES

TABLE_TITLES = {"8": "Table 8: poses reached", "7": "Table 7: the reward functions on the reacher",
                "6": "Table 6: Pepper"}
"""the pose tables by their number, in the order results.md gives them"""


def _by_table(results: list[dict]):
    """(table, its title, its rows) for each table of :data:`TABLE_TITLES` that ``results`` has rows of, in order."""
    for table, title in TABLE_TITLES.items():
        rows = [r for r in results if r["table"] == table]
        if rows:
            yield table, title, rows


def _percent(rate) -> str:
    return "-" if rate is None else f"{100 * rate:.1f} %"


def _reads(understanding: dict) -> str:
    """What an understanding network reads: the agent's own pictures, or the human in its mirror (the dance's)."""
    return "the human in its mirror" if understanding.get("source") == "human" else "its own body"


def _frames(n) -> str:
    return f"{n:,}" if n is not None else "never"


def _count(r: dict) -> str:
    return f"{r['reached']}/{r['attempted']} ({100 * r['success_rate']:.1f} %)"


def _table_8_lines(rows: list[dict], alone: dict[str, dict]) -> list[str]:
    """Table 8 in two columns: each row's reward-alone result (``alone``, by the title of the row it belongs to)
    and its own, kickstarted by the body's controller where one helped make it (named in the cell). A row whose
    own recipe is learned from the reward alone (the humanoid's reward comparison) fills the first column."""
    lines = ["| row | thesis | mirrorlab, the reward alone | mirrorlab, kickstarted by the body's controller | "
             "frames (with what it builds on) | CPU h |", "|---|---|---|---|---|---|"]
    for r in rows:
        helper = controller_help(r["recipe"])
        if helper is None:
            first, second = _count(r), "-"
        else:
            made = alone.get(r["title"])
            first = _count(made) if made else (f"not yet (`{r['reward_alone']}`)" if r.get("reward_alone") else "-")
            second = f"{_count(r)}, by {helper}"
        frames = [_frames_cell(x) for x in (alone.get(r["title"]), r) if x]
        cpu = [cpu_hours(x["cpu_s"]) for x in (alone.get(r["title"]), r) if x]
        lines.append(f"| {r['title']} | {r['thesis']} | {first} | {second} | {' / '.join(frames)} | {' / '.join(cpu)} |")
    return lines


def _frames_cell(r: dict) -> str:
    own, total = r["recipe_frames"], r["frames_with_dependencies"]
    return f"{own:,}" + (f" ({total:,})" if total != own else "")


def rows_markdown(results: list[dict]) -> list[str]:
    """Tables 8, 7 and 6 (:data:`TABLE_TITLES`): one line per row of :func:`evaluate_shipped`; Table 8's
    reward-alone rows (``alone_of``) as its first column of mirrorlab's."""
    alone = {r["alone_of"]: r for r in results if r.get("alone_of")}
    lines = []
    for table, title, rows in _by_table([r for r in results if not r.get("alone_of")]):
        if table == "8":
            lines += ["", f"## {title}", "",
                      "Two columns of mirrorlab's: the reward alone, the thesis's method, with no hand-written "
                      "controller anywhere in the recipe's chain; and kickstarted, where the body's controller "
                      "taught the policy on every frame in training (it reads the privileged joint angles; the "
                      "policy acts on its observation alone). Where both are given, frames and CPU are the reward "
                      "alone's / the kickstarted one's.", "", *_table_8_lines(rows, alone)]
            continue
        hurray = table == "6"
        lines += ["", f"## {title}", "",
                  "| row | thesis | mirrorlab | frames (with what it builds on) | frames to 95 % (training log) | "
                  "CPU h" + (" | hurray held |" if hurray else " |"), "|---|---|---|---|---|---|" + "---|" * hurray]
        for r in rows:
            line = (f"| {named(r['title'], r['recipe'])} | {r['thesis']} | {_count(r)} | {_frames_cell(r)} | "
                    f"{_frames(r['frames_to_95_percent'])} | {cpu_hours(r['cpu_s'])} |")
            if hurray:
                h = r["hurray"]
                line += f" {h['reached']}/{h['attempted']} (median final potential {h['median_final_potential']} rad) |"
            lines.append(line)
    return lines


def results_markdown(results: list[dict], seed: int, counts: list[dict], understanding: list[dict],
                     moving: list[dict] = (), danced: list[dict] = ()) -> str:
    """``figures/results.md``: the rows of :func:`mirrorlab.results.tables.evaluate_shipped` (evaluation seed
    ``seed``), Table 5's parameter ``counts``, the ``understanding`` networks' errors, Table 10's ``moving`` rows
    the dance's rows (``danced``) and the recipes with their checkpoints' commits."""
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
        "the recipe's own stages on seed 0. Every shipped training seed of the headline recipes: [seeds/results.md](seeds/results.md) (`python -m mirrorlab reproduce --seeds 3`).",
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
    if danced:
        lines += dance_lines(danced)
    lines += ["", "## The recipes", "",
              "Each result is remade from scratch by `python -m mirrorlab reproduce --retrain --only RECIPE` (with "
              "the recipes it builds on, if they are not under `runs/` yet); the commit is its checkpoint's.", ""]
    commits = {r["recipe"]: r["git_commit"] for r in results}
    commits.update({u["checkpoint"].split("/")[1]: u["git_commit"] for u in understanding})
    for name, commit in commits.items():
        lines.append(f"- `{name}`: {RECIPES[name].about} (commit {commit[:7] if commit else '?'})"
                     if name in RECIPES else f"- `{name}` (commit {commit[:7] if commit else '?'})")
    return "\n".join(lines) + "\n"


def table_10_lines(results: list[dict]) -> list[str]:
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


def seeds_markdown(results: list[dict], seed: int, shipped: bool = False) -> str:
    """The retrained tables: each seed's count, the mean and the min-max over seeds, and each recipe's CPU time;
    ``shipped``: of the shipped seeds (``reproduce --seeds``), not of a runs folder."""
    width = max((len(r["seeds"]) + len(r["missing_seeds"]) for r in results), default=1)
    if shipped:
        heading = "every shipped training seed"
        made = ("Written by `python -m mirrorlab reproduce --seeds 3` from the shipped results (`data/<recipe>/` for "
                "seed 0, `data/seed<N>/<recipe>/` for the others), without retraining; \"not yet\": a seed that "
                "does not ship. ")
    else:
        heading, made = "every recipe retrained from scratch", "Written by `python -m mirrorlab reproduce --retrain`. "
    lines = [f"# Results: {heading}", "", f"{made}Pose evaluation by the thesis code's protocol, "
             f"exact (float64), test poses of evaluation seed {seed}; each training seed's count, then the mean, "
             f"the range over seeds and a 95 % bootstrap confidence interval over seeds and poses (stratified, "
             f"as rliable reports; `mirrorlab.evaluation.intervals`). Table 8's rows \"the reward alone\": "
             f"learned from the reward with no hand-written controller in the recipe's chain. CPU time: the recipe's own stages on that seed (its dependencies' are "
             f"theirs), in hours."]
    lines += ["", HEADLINE_TITLE, "", "Each cell: the mean over the training seeds, the lowest seed, the 95 % "
              "interval, and how far off the policy ends (the seeds' median of the median final potential, metres "
              "of key points). README.md's headline is this table.", "", *headline_markdown(results)]
    for table, title, rows in _by_table(results):
        hurray = table == "6"
        lines += ["", f"## {title}", "",
                  "| row | recipe | thesis | " + " | ".join(f"seed {i}" for i in range(width))
                  + " | mean | min-max | 95 % CI | CPU h (seed 0) |" + (" hurray held |" if hurray else ""),
                  "|" + "---|" * (7 + width + hurray)]
        for r in _alone_after_own(rows):
            by_seed = {e["training_seed"]: e for e in r["seeds"]}
            cells = [f"{by_seed[i]['reached']}/{by_seed[i]['attempted']}" if i in by_seed
                     else ("not yet" if i in r["missing_seeds"] else "") for i in range(width)]
            span = "-" if r["min"] is None else f"{_percent(r['min'])} - {_percent(r['max'])}"
            cpu = by_seed.get(0, {}).get("cpu_s")
            line = (f"| {named(r['title'], r['recipe'])} | `{r['recipe']}` | {r['thesis']} | " + " | ".join(cells)
                    + f" | {_percent(r['mean'])} | {span} | {_interval(r['seeds'])} | {cpu_hours(cpu)} |")
            if hurray:
                line += " " + ", ".join(f"{e['hurray']['reached']}/{e['hurray']['attempted']}" for e in r["seeds"]) + " |"
            lines.append(line)
    return "\n".join(lines) + "\n"


HEADLINE_TITLE = "## The headline: Table 8 in two columns"


def headline_markdown(results: list[dict]) -> list[str]:
    """Table 8's rows over their shipped training seeds, in two columns: the reward alone (no hand-written
    controller in the recipe's chain) and kickstarted by the body's controller, each cell the mean over seeds,
    the lowest seed, the 95 % bootstrap interval and the median final potential (how far off it ends). ``results``: :func:`seeds_markdown`'s rows. The README's
    headline is these lines (a test holds it to ``figures/seeds/results.json``)."""
    rows = [r for r in results if r["table"] == "8"]
    alone = {r["alone_of"]: r for r in rows if r.get("alone_of")}

    def cell(r: dict | None) -> str:
        if r is None or not r["seeds"]:
            return "not yet" if r is not None else "-"
        lowest = min(e["reached"] / e["attempted"] for e in r["seeds"])
        # how close it ends: the seeds' median of each seed's median final potential (metres for the reacher and
        # the humanoid), where a target read from a picture shows even when the counts are all near 100 %
        off = median(e["median_final_potential"] for e in r["seeds"])
        return (f"{_percent(r['mean'])} (lowest {_percent(lowest)}; {_interval(r['seeds'])}; "
                f"{len(r['seeds'])} seed{'s' * (len(r['seeds']) > 1)}), ends {off:.4f} off")

    lines = ["| row | thesis | mirrorlab, the reward alone | mirrorlab, kickstarted by the body's controller |",
             "|---|---|---|---|"]
    for r in rows:
        if r.get("alone_of"):
            continue
        helper = controller_help(r["recipe"])
        first, second = (cell(r), "-") if helper is None else (cell(alone.get(r["title"])), f"{cell(r)}, by {helper}")
        lines.append(f"| {r['title']} | {r['thesis']} | {first} | {second} |")
    return lines


def _alone_after_own(rows: list[dict]) -> list[dict]:
    """``rows`` with each reward-alone row (``alone_of``) right after the row it belongs to."""
    alone = {r["alone_of"]: r for r in rows if r.get("alone_of")}
    out = []
    for r in rows:
        if not r.get("alone_of"):
            out += [r] + ([alone.pop(r["title"])] if r["title"] in alone else [])
    return out + list(alone.values())


def _interval(entries: list[dict]) -> str:
    """The 95 % bootstrap interval over the seeds and poses of a row's ``entries`` (one per training seed)."""
    if not entries:
        return "-"
    low, high = bootstrap_interval([(e["reached"], e["attempted"]) for e in entries])
    return f"{_percent(low)} - {_percent(high)}"


def compare_counts(old: dict, new: dict) -> list[str]:
    """The counts (poses reached, hurray held, parameters, Table 10's and the dance's numbers) of ``new`` results that differ from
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
        for r in report.get("dance") or []:
            out[f"The dance, {r['title']}, {r['clip']} at {r['speed']:g}x, {r['targets']}"] = (
                f"wrist {r['wrist_error_mm']} mm, lag {r['lag_frames']}")
        return out

    a, b = counts(old), counts(new)
    lines = [f"{k}: {a[k]} before, {b[k]} now" for k in a if k in b and a[k] != b[k]]
    lines += [f"{k}: only before ({a[k]})" for k in a if k not in b]
    lines += [f"{k}: new ({b[k]})" for k in b if k not in a]
    return lines


def write_results(folder: Path, md: str, report: dict) -> None:
    """``folder/results.md`` (``md``) and ``folder/results.json`` (``report``, indented by 2), each written
    atomically."""
    atomic_write_text(folder / "results.md", md)
    atomic_write_text(folder / "results.json", json.dumps(report, indent=2) + "\n")
