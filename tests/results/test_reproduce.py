"""make reproduce's pieces: the shipped results, Table 5, the results table."""
import json
import math

import pytest
import torch

from mirrorlab.core.checkpoint import RESUME_KEYS
from mirrorlab.results.experiments import TABLE_5
from mirrorlab.core.paths import DATA
from mirrorlab.results.recipes import RECIPES, plan
from mirrorlab.results.rows import EVALUATED_ROWS, ROWS
from mirrorlab.results.ship import RECIPE_FILE, shipped_folder


def test_table_5_counts_match_the_thesis():
    from mirrorlab.results.tables import table_5

    rows = table_5()
    assert len(rows) == len(TABLE_5)
    assert all(r["mirrorlab"] == r["thesis"] for r in rows), rows


def test_table_8_has_the_five_reacher_rows():
    reacher = [(r.recipe, r.targets) for r in ROWS if r.table == "8" and r.recipe.startswith("reacher")]
    assert reacher == [("reacher-modular", "ground-truth"), ("reacher-modular", "understand"),
                       ("reacher-semi-modular", "ground-truth"), ("reacher-semi-modular", "understand"),
                       ("reacher-combined", "ground-truth")]
    assert all(r.poses == 1000 for r in ROWS if r.table == "8" and r.title.startswith("Reacher"))


SHIPPED = sorted({r.recipe for r in EVALUATED_ROWS} | {"reacher-understanding", "reacher-tracking", "humanoid-tracking",
                                             "pepper-tracking", "humanoid-human-understanding",
                                             "pepper-human-understanding", "humanoid-dance-tracking"})


SHIPPED_SEEDS = [(name, seed) for name in SHIPPED for seed in RECIPES[name].seeds
                 if shipped_folder(DATA, name, seed).exists()]


@pytest.mark.parametrize("name, seed", SHIPPED_SEEDS)
def test_every_shipped_result_is_its_recipe_at_its_seed_as_the_code_says_now(name, seed):
    """data/<recipe>/ (seed 0) and data/seed<N>/<recipe>/ hold what `reproduce --retrain --ship` put there, made by
    the recipe as it stands: a recipe changed since its result shipped fails here until it is retrained and
    shipped again. The checkpoint is slim: the resume state stays under runs/."""
    recipe = RECIPES[name]
    folder = shipped_folder(DATA, name, seed)
    ckpt = torch.load(folder / recipe.checkpoint, weights_only=True, map_location="cpu")
    assert ckpt["git_commit"] and (folder / "run.json").exists() and (folder / "log.csv").exists() == (seed == 0)
    assert not set(RESUME_KEYS) & set(ckpt), f"{folder / recipe.checkpoint} holds the resume state"
    made = json.loads((folder / RECIPE_FILE).read_text())
    assert made["recipe"] == name and made["seed"] == seed and made["cpu_s"] > 0
    tasks = [t for t in plan(only=[name], runs="runs", recipes=RECIPES, check_inputs=False) if t.seed == seed]
    assert [s["stage"] for s in made["stages"]] == [t.stage for t in tasks]
    for stage, task in zip(made["stages"], tasks):
        # as JSON has them (a tuple of the recipe is a list there)
        assert stage["settings"] == json.loads(json.dumps(task.settings)), f"{name}/{task.stage}: shipped from " \
                                                                           f"other settings"
    for ref in recipe.also_ships:
        assert (folder / ref).exists(), ref


def test_seed_0_of_every_recipe_ships():
    assert all((name, 0) in SHIPPED_SEEDS for name in SHIPPED)


def test_no_shipped_file_is_left_out_of_git():
    """A clone gets what the tables evaluate: no file under data/ is ignored by git (a checkout without git, an
    unpacked archive, has nothing to check)."""
    import subprocess

    from mirrorlab.core.paths import REPO

    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    files = [str(p.relative_to(REPO)) for p in DATA.rglob("*") if p.is_file()]
    ignored = subprocess.run(["git", "check-ignore", "--no-index", *files], cwd=REPO, capture_output=True,
                             text=True).stdout.split()
    assert not ignored, f"ignored by git, so missing from every clone: {ignored}"


def test_frames_to_reach_reads_the_first_row_over_the_rate():
    from mirrorlab.results.tables import frames_to_reach

    rows = [{"frames": 100, "test_poses_reached": math.nan}, {"frames": 200, "test_poses_reached": 0.9},
            {"frames": 300, "test_poses_reached": 0.95}, {"frames": 400, "test_poses_reached": 1.0}]
    assert frames_to_reach(rows) == 300
    assert frames_to_reach(rows[:2]) is None
    assert frames_to_reach([{"frames": 5}]) is None


def test_reproduce_writes_every_row_and_table_5(tmp_path):
    from PIL import Image

    from mirrorlab.results.provenance import named
    from mirrorlab.results.reproduce import reproduce
    from mirrorlab.results.dance_table import DANCE_ROWS
    from mirrorlab.results.table_10 import TABLE_10

    # 2 poses and 2 hurray tries: every row, table and figure, not the numbers
    # Table 10: one sequence of each n = 1 row on true targets (all 30 rows were a minute more)
    quick = [row for row in TABLE_10 if row.moving == 1 and row.targets == "ground-truth"]
    # the dance: one row of the dance's tracker, the shortest of its clips and speeds
    dance = [row for row in DANCE_ROWS if row.checkpoint.startswith("humanoid-dance") and row.clip == "dance_b"
             and row.speed == 1.0 and row.targets == "ground-truth"]
    results = reproduce(figures=tmp_path, poses=2, seed=2026, hurray_tries=2, tracking_sequences=1,
                        tracking_rows=quick, dance_rows=dance)
    assert [(r["title"], r["targets"]) for r in results] == [(r.title, r.targets) for r in EVALUATED_ROWS
                                                             if (DATA / r.recipe).exists()]
    assert all(r["attempted"] == 2 for r in results)
    md = (tmp_path / "results.md").read_text()
    assert "Table 5" in md and "265,507" in md and "Understanding networks" in md
    assert (tmp_path / "reacher-combined_frames.png").exists()
    assert (tmp_path / "reacher-modular-understand_potential.png").exists()
    with Image.open(tmp_path / "reacher-modular_episode.gif") as gif:  # the episode, animated
        # 51 pictures of 50 ms; the GIF writer merges identical neighbours (an arm holding still)
        # into one longer frame, so the total time is what is fixed
        total = 0
        for i in range(gif.n_frames):
            gif.seek(i)
            total += gif.info["duration"]
        assert gif.n_frames > 10 and total == 51 * 50 and gif.size[0] > gif.size[1]
    assert "Table 7: the reward functions" in md and (tmp_path / "reacher-absolute_potential.png").exists()
    assert "Table 6: Pepper" in md and "| 2/2 (median final potential" in md
    assert (tmp_path / "pepper-random_hurray_potential.png").exists()  # Figure 29
    assert "Table 10: moving targets" in md and f"| {named('reacher, tracking', 'reacher-tracking')} | ground-truth | 1 | 1 |" in md
    assert (tmp_path / "reacher-tracking_episode.gif").exists()
    for r in results:  # each row names its recipe, as `reproduce --retrain --only` takes it
        assert f"- `{r['recipe']}`: {RECIPES[r['recipe']].about}" in md
    # results.json names the shipped files as every clone has them, not by this machine's folders
    saved = json.loads((tmp_path / "results.json").read_text())
    assert all(r["checkpoint"].startswith("data/") for r in saved["rows"])
    # the rows ran as jobs on two processes, and come back in the table's order
    assert [(r["title"], r["moving"]) for r in saved["table_10"]] == [(row.title, row.moving) for row in quick]
    assert saved["rows"] == json.loads(json.dumps(results))
    # the dance's table: its row, named for the controller that helped make it, with its baseline beside it
    assert "## The dance" in md and [(r["clip"], r["speed"]) for r in saved["dance"]] == [("dance_b", 1.0)]
    assert named(dance[0].title, "humanoid-dance-tracking") in md and "computed-torque" in md
    assert saved["dance"][0]["one_frame_behind"]["wrist_error_mm"] > 0


def test_table_7s_rows_were_each_trained_with_their_own_reward():
    from mirrorlab.envs.rewards import REWARDS

    rows = [r for r in ROWS if r.table == "7"]
    rewards = {}
    for row in rows:
        recipe = RECIPES[row.recipe]
        ckpt = torch.load(DATA / row.recipe / recipe.checkpoint, weights_only=True, map_location="cpu")
        rewards[ckpt["env_kwargs"]["reward"]] = recipe
    assert sorted(rewards) == sorted(REWARDS)
    # the rows differ only in their reward: the same settings otherwise
    same = [{**r.result.settings, "reward": None} for r in rewards.values()]
    assert all(s == same[0] for s in same), same


def test_a_missing_shipped_result_is_a_one_line_error(tmp_path):
    from mirrorlab.core.errors import MirrorlabError
    from mirrorlab.results.reproduce import reproduce

    with pytest.raises(MirrorlabError, match="no shipped results under .*--retrain --ship"):
        reproduce(data=tmp_path, figures=tmp_path / "figures")


def test_compare_counts_names_every_row_that_moved():
    from mirrorlab.results.markdown import compare_counts

    def report(reached, hurray=10, rows=("a",)):
        return {"rows": [{"table": "8", "title": n, "reached": reached, "attempted": 100} for n in rows]
                + [{"table": "6", "title": "p", "reached": 50, "attempted": 100,
                    "hurray": {"reached": hurray, "attempted": 10}}],
                "table_5": [{"network": "n", "mirrorlab": 69379}]}

    assert compare_counts(report(99), report(99)) == []
    assert compare_counts(report(99, 10), report(98, 0)) == ["Table 8, a: 99/100 before, 98/100 now",
                                                             "Table 6, p (hurray): 10/10 before, 0/10 now"]
    assert compare_counts(report(99), report(99, rows=("b",))) == ["Table 8, a: only before (99/100)",
                                                                   "Table 8, b: new (99/100)"]
