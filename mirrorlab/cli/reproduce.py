"""``reproduce``: evaluate the shipped checkpoints and write the results table and figures; --retrain: remake
every result from its recipe (locally or on Ray), evaluate it and, with --ship, put it into data/."""
from __future__ import annotations

from pathlib import Path

from mirrorlab.cli.validate import POSES, SEED, existing, whole, writable
from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.core.paths import DATA, FIGURES
from mirrorlab.results.recipes import RECIPES, plan
from mirrorlab.results.rows import EVALUATED_ROWS
from mirrorlab.results.reproduce import evaluate_runs, reproduce
from mirrorlab.results.retrain import check_ray_address, describe, retrain
from mirrorlab.results.ship import ship


def add_parser(sub) -> None:
    p = sub.add_parser("reproduce", help="evaluate shipped checkpoints, write results and figures")
    p.add_argument("--data", default=None, help="folder of shipped runs (default: the checkout's data/)")
    p.add_argument("--figures", default=None, help="folder for the results table and figures (default: figures/)")
    p.add_argument("--poses", type=POSES, default=None,
                   help="test poses per row instead of each row's own (1,000 for a headline row, else 100)")
    p.add_argument("--seed", type=SEED, default=2026, help="evaluation seed (not used in training)")
    p.add_argument("--hurray-tries", type=whole(1, "tries"), default=None,
                   help="tries at Pepper's hurray pose per Table 6 row instead of its own (10)")
    p.add_argument("--retrain", action="store_true",
                   help="retrain the recipes from scratch under --runs (finished stages are skipped, a partly "
                        "trained one resumes), then evaluate them on every seed")
    p.add_argument("--only", nargs="+", metavar="NAME", default=None,
                   help="with --retrain: only these recipes (--plan lists them)")
    p.add_argument("--seeds", type=whole(1, "seeds"), default=None,
                   help="the first N training seeds of each recipe (default: each recipe's own, 3 for the headline "
                        "rows); without --retrain: evaluate the shipped seeds (data/seed<N>/) into figures/seeds/")
    p.add_argument("--jobs", type=whole(1, "jobs"), default=1, help="with --retrain: stages run at once, one core each (1)")
    p.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="with --retrain: run each stage as a Ray task, on a local Ray instance or on the cluster "
                        "at ADDRESS (auto, ray://HOST:10001); the runs folder must be shared by every node")
    p.add_argument("--runs", default="runs", help="with --retrain: the folder of the retrained runs (runs/)")
    p.add_argument("--no-progress", action="store_true", help="with --retrain: no progress bars")
    p.add_argument("--plan", action="store_true",
                   help="with --retrain: list the recipes and the plan's stages, finished or not, and stop")
    p.add_argument("--ship", action="store_true",
                   help="with --retrain: then copy seed 0's results (the checkpoints the tables evaluate, their "
                        "logs and provenance) into --data (data/), which `make reproduce` evaluates")


def run(a) -> int:
    return _retrain(a) if a.retrain else _seeds(a) if a.seeds is not None else _reproduce(a)


def _seeds(a) -> int:
    """``--seeds N``: every table row on each of the first N shipped training seeds, into figures/seeds/."""
    given = [f for f, v in (("--ray", a.ray), ("--poses", a.poses), ("--hurray-tries", a.hurray_tries))
             if v is not None]
    given += [f for f, v in (("--jobs", a.jobs != 1), ("--runs", a.runs != "runs"), ("--plan", a.plan),
                             ("--ship", a.ship)) if v]
    if given:
        raise MirrorlabError(f"{given[0]} is for retraining, not for --seeds alone: add --retrain")
    for name in a.only or []:
        if name not in RECIPES:
            raise MirrorlabError(f"--only: {unknown_name('recipe', name, RECIPES)}")
    if a.data:
        existing("--data", a.data, "folder", "give the folder of shipped runs (default: the checkout's data/)")
    out = Path(a.figures or FIGURES) / "seeds"
    writable("--figures", out.parent, "folder")
    chosen = [r for r in EVALUATED_ROWS if a.only is None or r.recipe in a.only]
    evaluate_runs(a.data or DATA, rows=chosen, seeds=a.seeds, seed=a.seed, out=out, progress=not a.no_progress,
                  shipped=True)
    return 0


def _reproduce(a) -> int:
    """The shipped checkpoints evaluated into the results table and figures."""
    given = [f for f, v in (("--only", a.only), ("--seeds", a.seeds), ("--ray", a.ray)) if v is not None]
    given += [f for f, v in (("--jobs", a.jobs != 1), ("--runs", a.runs != "runs"), ("--plan", a.plan),
                             ("--no-progress", a.no_progress), ("--ship", a.ship)) if v]
    if given:
        raise MirrorlabError(f"{given[0]} is for retraining: add --retrain")
    if a.data:
        existing("--data", a.data, "folder", "give the folder of shipped runs (default: the checkout's data/)")
    if a.figures:
        writable("--figures", a.figures, "folder")
    reproduce(data=a.data, figures=a.figures, poses=a.poses, seed=a.seed, hurray_tries=a.hurray_tries)
    return 0


def _retrain(a) -> int:
    """``--retrain``: the plan's unfinished stages run, its rows evaluated, seed 0 shipped with ``--ship``."""
    for name in a.only or []:
        if name not in RECIPES:
            raise MirrorlabError(f"--only: {unknown_name('recipe', name, RECIPES)}")
    writable("--runs", a.runs, "folder")
    if a.ray:
        check_ray_address(a.ray)
    tasks = plan(only=a.only, seeds=a.seeds, runs=a.runs)
    if a.plan:
        print(describe(tasks))
        return 0
    retrain(tasks, jobs=a.jobs, ray=a.ray, progress=not a.no_progress)
    chosen = [r for r in EVALUATED_ROWS if a.only is None or r.recipe in a.only]
    if chosen:
        print(f"all {len(tasks)} stages finished under {a.runs}/; evaluating")
        evaluate_runs(a.runs, rows=chosen, seeds=a.seeds, seed=a.seed, out=a.figures or a.runs,
                      progress=not a.no_progress)
    else:
        print(f"all {len(tasks)} stages finished under {a.runs}/; no row of the pose tables reads "
              f"{', '.join(a.only)}: nothing to evaluate")
    if a.ship:
        shipped = ship(a.runs, a.data or DATA, {n: r for n, r in RECIPES.items() if a.only is None or n in a.only},
                       a.seeds)
        print(f"shipped {len(shipped)} results into {a.data or DATA}/: "
              f"{', '.join(p.relative_to(a.data or DATA).as_posix() for p in shipped)}")
    return 0
