"""reproduce --retrain: recipes as data, a plan run locally and on Ray, killed and resumed."""
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from conftest import ROOT, SMALL, error_line
from mirrorlab import envs as mirror_envs
from mirrorlab.core.checkpoint import RESUME_KEYS
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.learning.loaders import load_policy
from mirrorlab.learning.policies import CRITIC_PARTS, EVALUATION_ONLY
from mirrorlab.learning.networks import NETWORKS
from mirrorlab.learning.ppo import act_on
from mirrorlab.results.manifest import check_manifest
from mirrorlab.results.recipes import RECIPES, Recipe, Stage, check_recipes, plan
from mirrorlab.results.retrain import DONE_FILE, connect_ray, retrain
from mirrorlab.training.loop import train

TINY = {"vector": "sync", "num_envs": 2, "rollout_steps": 256, "minibatch_size": 128, "epochs": 2,
        "test_every": 10**9, "test_episodes": 1, "test_poses": 0}


def tiny_recipes(frames_b: int = 2048) -> dict:
    """Two stages of two recipes: b fine-tunes a's policy (a graft's kind of dependency)."""
    def settings(frames):
        return {"env": "reacher", "approach": "modular", "preset": "tuned", "frames": frames, "overrides": TINY}

    a = Recipe("tiny-a", (Stage("policy", "train", settings(1024)),), checkpoint="last.pt", seeds=(0,))
    b = Recipe("tiny-b", (Stage("policy", "train", settings(frames_b), {"init_policy": "tiny-a/policy/last.pt"}),),
               seeds=(0,))
    return {"tiny-a": a, "tiny-b": b}


def test_shipped_recipes_are_consistent_and_plan_in_dependency_order():
    check_recipes(RECIPES)
    tasks = plan(runs="runs")
    seen = set()
    for t in tasks:
        assert set(t.needs) <= seen, f"{t.id} planned before what it needs"
        seen.add(t.id)
    semi = next(t for t in tasks if t.id == "reacher-semi-modular/seed1/policy")
    assert semi.settings["overrides"]["init_policy"] == "runs/reacher-modular/seed1/policy/last.pt"
    assert semi.needs == ("reacher-modular/seed1/policy",)
    # the headline recipes on three seeds, the thesis replications on one
    assert RECIPES["reacher-combined"].seeds == (0, 1, 2) and RECIPES["pepper-run1"].seeds == (0,)
    assert [t.seed for t in tasks] == sorted(t.seed for t in tasks)  # seed 0's results first


def test_plan_refuses_bad_input_in_one_line(tmp_path):
    with pytest.raises(MirrorlabError, match="unknown recipe 'nope'"):
        plan(only=["nope"], runs=tmp_path)
    with pytest.raises(MirrorlabError, match="needs tiny-a/seed0/policy.*add --only tiny-a"):
        plan(only=["tiny-b"], runs=tmp_path, recipes=tiny_recipes())
    with pytest.raises(MirrorlabError, match="--seeds 0"):
        plan(seeds=0, runs=tmp_path, recipes=tiny_recipes())
    broken = {"x": Recipe("x", (Stage("p", "train", {}, {"teacher": "ghost/policy/best.pt"}),))}
    with pytest.raises(MirrorlabError, match="unknown recipe 'ghost'"):
        plan(runs=tmp_path, recipes=broken)
    with pytest.raises(MirrorlabError, match="--jobs 0"):
        retrain([], jobs=0)


def test_unreachable_ray_address_is_one_line():
    with pytest.raises(MirrorlabError, match=r"--ray ray://127.0.0.1:9: cannot reach a Ray cluster"):
        connect_ray("ray://127.0.0.1:9")


def test_cli_errors_are_one_line(cli):
    p = cli("reproduce", "--retrain", "--only", "nope")
    assert p.returncode == 2 and "unknown recipe 'nope'" in error_line(p.stderr)
    assert len(error_line(p.stderr).splitlines()) == 1
    p = cli("reproduce", "--seeds", "2", "--plan")
    assert p.returncode == 2 and error_line(p.stderr) == ("mirrorlab: error: --plan is for retraining, not for "
                                                          "--seeds alone: add --retrain")
    p = cli("reproduce", "--only", "reacher-modular")
    assert p.returncode == 2 and error_line(p.stderr) == "mirrorlab: error: --only is for retraining: add --retrain"


def _check_finished(runs: Path):
    a, b = runs / "tiny-a/seed0/policy", runs / "tiny-b/seed0/policy"
    for folder in (a, b):
        done = json.loads((folder / DONE_FILE).read_text())
        assert done["spec"]["recipe"] in ("tiny-a", "tiny-b") and done["git_commit"] and done["cpu_s_total"] > 0
    ckpt = torch.load(b / "last.pt", weights_only=True)
    assert ckpt["ppo"]["init_policy"] == str(a / "last.pt")  # b started from what a made
    assert ckpt["recipe"]["recipe"] == "tiny-b" and ckpt["recipe"]["seed"] == 0
    assert ckpt["frames"] == 2048
    return ckpt


def test_tiny_plan_runs_locally_in_order(tmp_path, monkeypatch):
    tasks = plan(runs=tmp_path, recipes=tiny_recipes())
    retrain(tasks, jobs=2, progress=False, poll_s=0.2)
    _check_finished(tmp_path)
    before = (tmp_path / "tiny-b/seed0/policy" / DONE_FILE).stat().st_mtime_ns
    retrain(plan(runs=tmp_path, recipes=tiny_recipes()), jobs=2, progress=False, poll_s=0.2)  # all skipped
    assert (tmp_path / "tiny-b/seed0/policy" / DONE_FILE).stat().st_mtime_ns == before
    # the same runs folder named relative to the working directory: b's dependency is the same file
    monkeypatch.chdir(tmp_path.parent)
    retrain(plan(runs=Path(tmp_path.name), recipes=tiny_recipes()), jobs=2, progress=False, poll_s=0.2)
    assert (tmp_path / "tiny-b/seed0/policy" / DONE_FILE).stat().st_mtime_ns == before
    # a recipe changed since: its finished stage is stale, and the plan says so rather than mixing them
    with pytest.raises(MirrorlabError, match="made by another version of recipe tiny-b"):
        retrain(plan(runs=tmp_path, recipes=tiny_recipes(frames_b=4096)), progress=False)


SCRIPT = """
import sys
sys.path[:0] = [{here!r}, {tests!r}]  # this test's folder, and tests/ for conftest
from test_retrain import tiny_recipes
from mirrorlab.results.recipes import plan
from mirrorlab.results.retrain import retrain
retrain(plan(runs={runs!r}, recipes=tiny_recipes({frames})), jobs=1, progress=False, poll_s=0.2)
"""


def test_a_stage_finished_after_the_plan_was_made_is_not_run_again(tmp_path, capsys):
    """Two plans on one runs folder: a stage the other one finished while this one waited is skipped."""
    from mirrorlab.results.retrain import Progress, _local

    recipes = tiny_recipes()
    tasks = plan(runs=tmp_path, recipes=recipes)
    retrain(tasks[:1], progress=False, poll_s=0.2)  # "another run" finishes tiny-a
    log = (tasks[0].folder / "log.csv").read_text()
    _local(tasks, Progress(tasks, False), jobs=1, poll_s=0.2)  # this plan still lists tiny-a as to do
    assert (tasks[0].folder / "log.csv").read_text() == log  # not trained again
    assert (tasks[1].folder / DONE_FILE).exists()
    assert "finished meanwhile, skipped: tiny-a/seed0/policy" in capsys.readouterr().out


def test_killed_plan_resumes_and_skips_the_finished_stage(tmp_path):
    frames = 40_960
    script = tmp_path / "plan.py"
    script.write_text(SCRIPT.format(here=str(Path(__file__).parent), tests=str(ROOT / "tests"), runs=str(tmp_path / "runs"), frames=frames))
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, str(script)], cwd=ROOT, env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    b = tmp_path / "runs/tiny-b/seed0/policy"
    deadline = time.time() + 120
    while time.time() < deadline:  # kill it once b has trained a few updates
        if (b / "log.csv").exists() and len((b / "log.csv").read_text().splitlines()) >= 4:
            break
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(30)
    a_done = tmp_path / "runs/tiny-a/seed0/policy" / DONE_FILE
    assert a_done.exists() and not (b / DONE_FILE).exists()
    a_time = a_done.stat().st_mtime_ns
    killed_at = torch.load(b / "last.pt", weights_only=True)["frames"]
    assert 0 < killed_at < frames

    out = subprocess.run([sys.executable, str(script)], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "finished before, skipped: tiny-a/seed0/policy" in out.stdout
    assert a_done.stat().st_mtime_ns == a_time
    done = json.loads((b / DONE_FILE).read_text())
    assert done["resumed"] is True
    rows = [int(line.split(",")[0]) for line in (b / "log.csv").read_text().splitlines()[1:]]
    assert rows == list(range(512, frames + 1, 512))  # each update once: resumed, not restarted


def test_written_tables_equal_what_evaluate_prints(tmp_path, cli):
    from mirrorlab.results.rows import Row
    from mirrorlab.results.reproduce import evaluate_runs

    recipes = tiny_recipes()
    retrain(plan(runs=tmp_path, recipes=recipes), progress=False, poll_s=0.2)
    rows = [Row("8", "tiny b", "tiny-b", "-", poses=4), Row("8", "tiny a", "tiny-a", "-", poses=4)]
    results = evaluate_runs(tmp_path, rows=rows, recipes=recipes, seed=7, progress=False)
    written = json.loads((tmp_path / "results.json").read_text())["rows"]
    assert [r["title"] for r in written] == ["tiny b", "tiny a"] and written == json.loads(json.dumps(results))
    for row, recipe in zip(written, ("tiny-b", "tiny-a")):
        ckpt = tmp_path / recipe / "seed0/policy" / recipes[recipe].checkpoint
        p = cli("evaluate", ckpt, "--poses", 4, "--seed", 7, "--json")
        printed = json.loads(p.stdout)
        seed0 = row["seeds"][0]
        for key in ("reached", "attempted", "mean_frames_to_reach", "median_final_potential"):
            assert seed0[key] == printed[key], key
    md = (tmp_path / "results.md").read_text()
    assert f"| tiny b | `tiny-b` | - | {written[0]['seeds'][0]['reached']}/4 |" in md
    # the CPU budget: every recipe's seed-0 CPU, from its stage.json, and their sum
    cpu = {r: json.loads((tmp_path / r / "seed0/policy/stage.json").read_text())["cpu_s_total"] for r in recipes}
    for r, seconds in cpu.items():
        assert f"| `{r}` | {recipes[r].stages[0].settings['frames']:,} | {seconds / 3600:.2f} |" in md
    assert f"| the 2 finished | | {sum(cpu.values()) / 3600:.2f} |" in md


def test_ship_puts_each_seed_slim_into_data(tmp_path):
    """Seed 0 ships to data/<recipe>/, seed 1 to data/seed1/<recipe>/; the checkpoint without the resume state,
    acting exactly as the full one under runs/."""
    from mirrorlab.results.ship import RECIPE_FILE, ship

    recipes = tiny_recipes()
    recipes["tiny-a"] = dataclasses.replace(recipes["tiny-a"], seeds=(0, 1), trained_on=True)
    retrain(plan(runs=tmp_path / "runs", recipes=recipes), progress=False, poll_s=0.2)
    (tmp_path / "data/tiny-a").mkdir(parents=True)
    (tmp_path / "data/tiny-a/run.json").write_text(json.dumps({"recipe": {"recipe": "tiny-a"}}))
    (tmp_path / "data/tiny-a/best.pt").write_text("an earlier result of the recipe")  # replaced, not kept beside
    shipped = ship(tmp_path / "runs", tmp_path / "data", recipes)
    assert [p.relative_to(tmp_path / "data").as_posix() for p in shipped] == ["tiny-a", "seed1/tiny-a", "tiny-b"]
    assert sorted(p.name for p in (tmp_path / "data/tiny-a").iterdir()) == ["last.pt", "log.csv", RECIPE_FILE,
                                                                           "run.json"]
    # nothing left half-made, and the manifest lists what shipped
    assert sorted(p.name for p in (tmp_path / "data").iterdir()) == ["manifest.json", "seed1", "tiny-a", "tiny-b"]
    assert check_manifest(tmp_path / "data") == []
    assert sorted(p.name for p in (tmp_path / "data/seed1/tiny-a").iterdir()) == ["last.pt", RECIPE_FILE, "run.json"]
    full = torch.load(tmp_path / "runs/tiny-a/seed1/policy/last.pt", weights_only=True)
    a = torch.load(tmp_path / "data/seed1/tiny-a/last.pt", weights_only=True)
    assert set(full) - set(a) == set(RESUME_KEYS) and set(a) - set(full) == {EVALUATION_ONLY} and a["recipe"]["recipe"] == "tiny-a"
    assert a["git_commit"] and a[EVALUATION_ONLY] is True
    # seed 1 is evaluated, never trained on: its critic stays under runs/, and seed 0 keeps its own
    assert {k for k in full["policy"] if k not in a["policy"]} == {k for k in full["policy"] if k.startswith(CRITIC_PARTS)} != set()
    assert all(torch.equal(a["policy"][k], full["policy"][k]) for k in a["policy"])
    assert any(k.startswith(CRITIC_PARTS) for k in torch.load(tmp_path / "data/tiny-a/last.pt", weights_only=True)["policy"])
    with pytest.raises(MirrorlabError, match="ships without its critic, for evaluation only: train on from a run folder"):
        train(frames=2048, out=tmp_path / "fine-tune", overrides={**SMALL, "init_policy": str(tmp_path / "data/seed1/tiny-a/last.pt")},
              progress=False, command="pytest")
    env = mirror_envs.make("reacher", obs_keys=NETWORKS["modular"].obs_keys, **full["env_kwargs"])
    obs, _ = env.reset(seed=5)
    env.close()
    actions = [act_on(load_policy(f)[0], obs) for f in (tmp_path / "runs/tiny-a/seed1/policy/last.pt",
                                                         tmp_path / "data/seed1/tiny-a/last.pt")]
    assert np.array_equal(*actions)
    made = json.loads((tmp_path / "data/tiny-b" / RECIPE_FILE).read_text())
    [stage] = made["stages"]
    assert made["recipe"] == "tiny-b" and made["frames"] == 2048 and made["cpu_s"] == stage["cpu_s"] > 0
    assert stage["settings"]["overrides"]["init_policy"] == "runs/tiny-a/seed0/policy/last.pt"


def test_a_result_nothing_trains_on_from_ships_seed_0_without_its_critic_too(tmp_path):
    """Seed 0 keeps its critic only where a chapter or a test trains on from it (Recipe.trained_on); every other
    shipped policy is slim, acting as the full checkpoint does, and --ship makes one shipped earlier with its
    critic so too (drop_critics)."""
    from mirrorlab.results.ship import drop_critics, ship

    recipes = {"tiny-a": dataclasses.replace(tiny_recipes()["tiny-a"], trained_on=False)}
    retrain(plan(runs=tmp_path / "runs", recipes=recipes), progress=False, poll_s=0.2)
    ship(tmp_path / "runs", tmp_path / "data", recipes)
    full = torch.load(tmp_path / "runs/tiny-a/seed0/policy/last.pt", weights_only=True)
    a = torch.load(tmp_path / "data/tiny-a/last.pt", weights_only=True)
    assert a[EVALUATION_ONLY] is True and not any(k.startswith(CRITIC_PARTS) for k in a["policy"])
    assert all(torch.equal(a["policy"][k], full["policy"][k]) for k in a["policy"])
    # shipped with its critic by an earlier rule: --ship (or drop_critics alone) rewrites it, once
    torch.save({k: v for k, v in full.items() if k not in RESUME_KEYS}, tmp_path / "data/tiny-a/last.pt")
    assert drop_critics(tmp_path / "data", recipes, ()) == [tmp_path / "data/tiny-a/last.pt"]
    assert drop_critics(tmp_path / "data", recipes, ()) == []
    # a shipped run of a chapter's that is no recipe's result, named in runs: the same
    torch.save({k: v for k, v in full.items() if k not in RESUME_KEYS}, tmp_path / "data/run.pt")
    assert drop_critics(tmp_path / "data", recipes, ("run.pt",)) == [tmp_path / "data/run.pt"]
    assert drop_critics(tmp_path / "data", recipes, ("run.pt",)) == []
    assert torch.load(tmp_path / "data/tiny-a/last.pt", weights_only=True)[EVALUATION_ONLY] is True


def test_data_ships_critics_only_where_a_chapter_or_test_trains_on():
    """What data/ holds follows Recipe.trained_on: seed 0 of reacher-modular (chapter 10 grafts from it) keeps
    its critic; the reward-alone results, the reward comparison and the trackers do not."""
    from mirrorlab.core.paths import DATA
    from mirrorlab.results.ship import shipped_folder

    for name, r in RECIPES.items():
        path = shipped_folder(DATA, name, 0) / r.checkpoint
        if not path.exists() or torch.load(path, weights_only=True).get("kind", "policy") != "policy":
            continue
        policy = torch.load(path, weights_only=True)["policy"]
        assert any(k.startswith(CRITIC_PARTS) for k in policy) == r.trained_on, path
    assert RECIPES["reacher-modular"].trained_on and not RECIPES["reacher-modular-reward-alone"].trained_on
    # chapter 10's from-scratch runs, no recipe's, are only evaluated: they ship without theirs as well
    from mirrorlab.results.ship import CHAPTER_RUNS_EVALUATED

    for rel in CHAPTER_RUNS_EVALUATED:
        ckpt = torch.load(DATA / rel, weights_only=True)
        assert ckpt[EVALUATION_ONLY] is True and not any(k.startswith(CRITIC_PARTS) for k in ckpt["policy"]), rel


def test_the_shipped_seeds_are_evaluated_without_retraining(tmp_path):
    """reproduce --seeds: each shipped seed of a row evaluated from data/, a seed that does not ship said so."""
    from mirrorlab.results.rows import Row
    from mirrorlab.results.reproduce import evaluate_runs
    from mirrorlab.results.ship import ship

    recipes = tiny_recipes()
    recipes["tiny-a"] = dataclasses.replace(recipes["tiny-a"], seeds=(0, 1, 2))
    retrain(plan(runs=tmp_path / "runs", recipes=recipes, seeds=2), progress=False, poll_s=0.2)
    ship(tmp_path / "runs", tmp_path / "data", recipes)
    from mirrorlab.evaluation.intervals import bootstrap_interval
    from mirrorlab.results.rows import reward_alone_rows

    row = Row("8", "tiny", "tiny-a", "-", poses=3, reward_alone="tiny-b")
    [result, alone] = evaluate_runs(tmp_path / "data", rows=[row, *reward_alone_rows([row])], recipes=recipes,
                                    seed=2026, out=tmp_path / "seeds", progress=False, shipped=True)
    assert [e["training_seed"] for e in result["seeds"]] == [0, 1] and result["missing_seeds"] == [2]
    assert result["seeds"][1]["checkpoint"].endswith("data/seed1/tiny-a/last.pt")
    assert result["seeds"][1]["cpu_s"] > 0  # from its recipe.json
    assert alone["recipe"] == "tiny-b" and alone["alone_of"] == "tiny"
    lines = [line for line in (tmp_path / "seeds/results.md").read_text().splitlines()
             if line.startswith("| tiny") and "| `tiny-" in line]  # the per-seed table's rows, not the headline's
    # the reward-alone row right after its own, each with its bootstrap interval over seeds and poses
    assert [line.split(" | ")[0] for line in lines] == ["| tiny", "| tiny, the reward alone"]
    low, high = bootstrap_interval([(e["reached"], e["attempted"]) for e in result["seeds"]])
    assert f"| {100 * low:.1f} % - {100 * high:.1f} % |" in lines[0]
    # the headline: the row once, its mean, lowest seed and interval over the two shipped seeds
    lowest = min(e["success_rate"] for e in result["seeds"])
    off = sorted(e["median_final_potential"] for e in result["seeds"])
    assert (f"| tiny | - | {100 * result['mean']:.1f} % (lowest {100 * lowest:.1f} %; {100 * low:.1f} % - "
            f"{100 * high:.1f} %; 2 seeds), ends {(off[0] + off[1]) / 2:.4f} off | - |") in (
        tmp_path / "seeds/results.md").read_text()


def test_ship_never_overwrites_a_folder_another_run_made(tmp_path):
    from mirrorlab.results.ship import ship

    recipes = tiny_recipes()
    retrain(plan(runs=tmp_path / "runs", only=["tiny-a"], recipes=recipes), progress=False, poll_s=0.2)
    (tmp_path / "data/tiny-a").mkdir(parents=True)
    (tmp_path / "data/tiny-a/run.json").write_text(json.dumps({"env": "reacher"}))  # made by hand, no recipe
    with pytest.raises(MirrorlabError, match="did not make.*rename that folder"):
        ship(tmp_path / "runs", tmp_path / "data", recipes)


def test_a_dataset_every_reader_has_finished_without_is_not_made_again(tmp_path, capsys):
    """A copy of runs/ keeps the understanding network but not its images: the dataset is not remade for it."""
    from mirrorlab.results.retrain import _jsonable

    recipes = {"tiny-u": Recipe("tiny-u", (Stage("dataset", "dataset", {"env": "reacher", "train": 64, "val": 32}),
                                           Stage("network", "understand", {"epochs": 1}, {"dataset": "dataset"})),
                                seeds=(0,))}
    dataset, network = plan(runs=tmp_path, recipes=recipes)
    network.folder.mkdir(parents=True)
    (network.folder / DONE_FILE).write_text(json.dumps({"spec": _jsonable(network.spec())}))
    retrain([dataset, network], progress=False, poll_s=0.2)
    assert not (dataset.folder / DONE_FILE).exists()  # nothing ran
    out = capsys.readouterr().out
    assert "not needed (every stage that reads it is finished), skipped: tiny-u/seed0/dataset" in out
    assert "finished before, skipped: tiny-u/seed0/network" in out


def test_a_row_evaluated_before_is_kept_and_a_changed_checkpoint_is_evaluated_again(tmp_path, monkeypatch):
    """evaluate_runs reuses results.json's entry for the same checkpoint file; other rows of it are kept."""
    import mirrorlab.results.reproduce as reproduce
    from mirrorlab.results.rows import Row

    recipes = tiny_recipes()
    retrain(plan(runs=tmp_path, recipes=recipes), progress=False, poll_s=0.2)
    row_a, row_b = Row("8", "tiny a", "tiny-a", "-", poses=4), Row("8", "tiny b", "tiny-b", "-", poses=4)
    first = reproduce.evaluate_runs(tmp_path, rows=[row_a, row_b], recipes=recipes, seed=7, progress=False)
    calls = []
    real = reproduce.evaluate_row
    monkeypatch.setattr(reproduce, "evaluate_row", lambda row, *a, **k: calls.append(row.title) or real(row, *a, **k))
    again = reproduce.evaluate_runs(tmp_path, rows=[row_b], recipes=recipes, seed=7, progress=False)
    assert calls == []  # nothing evaluated again
    assert [r["title"] for r in again] == ["tiny a", "tiny b"] and again == json.loads(json.dumps(first))
    ckpt = tmp_path / "tiny-b/seed0/policy" / recipes["tiny-b"].checkpoint
    saved = torch.load(ckpt, weights_only=True)
    saved["frames"] += 1  # another checkpoint file
    torch.save(saved, ckpt)
    reproduce.evaluate_runs(tmp_path, rows=[row_b], recipes=recipes, seed=7, progress=False)
    assert calls == ["tiny b"]
    reproduce.evaluate_runs(tmp_path, rows=[row_b], recipes=recipes, seed=8, progress=False)  # another eval seed
    assert calls == ["tiny b", "tiny b"]
