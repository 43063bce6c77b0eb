"""make reproduce's pieces: Table 5, Table 8's rows, the results table."""
import math

import pytest

from mirrorlab.experiments import (COMBINED_GRAFTED, COMBINED_RETRY, COMBINED_TEACHER, MODULAR_GAMMA99, MODULAR_RETRY,
                                   SEMI_MODULAR_GRAFTED, SEMI_MODULAR_RETRY, SEMI_MODULAR_TEACHER, TABLE_5, TABLE_7,
                                   TABLE_8)


def test_table_5_counts_match_the_thesis():
    from mirrorlab.reproduce import table_5

    rows = table_5()
    assert len(rows) == len(TABLE_5)
    assert all(r["mirrorlab"] == r["thesis"] for r in rows), rows


def test_table_8_has_the_five_reacher_rows_and_every_row_ships():
    from mirrorlab.paths import DATA

    reacher = [e for e in TABLE_8 if e.env == "reacher"]
    assert [(e.approach, e.targets) for e in reacher] == [
        ("modular", "ground-truth"), ("modular", "understand"), ("semi-modular", "ground-truth"),
        ("semi-modular", "understand"), ("combined", "ground-truth")]
    for e in TABLE_8:
        assert (DATA / e.folder / e.checkpoint).exists(), e.folder
        assert (DATA / e.folder / "log.csv").exists(), e.folder
    assert (DATA / "reacher-understanding" / "best.pt").exists()


def test_frames_to_reach_reads_the_first_row_over_the_rate():
    from mirrorlab.reproduce import frames_to_reach

    rows = [{"frames": 100, "test_poses_reached": math.nan}, {"frames": 200, "test_poses_reached": 0.9},
            {"frames": 300, "test_poses_reached": 0.95}, {"frames": 400, "test_poses_reached": 1.0}]
    assert frames_to_reach(rows) == 300
    assert frames_to_reach(rows[:2]) is None
    assert frames_to_reach([{"frames": 5}]) is None


def test_reproduce_writes_every_row_and_table_5(tmp_path):
    from mirrorlab.experiments import TABLE_6
    from mirrorlab.reproduce import reproduce

    # 2 poses and 2 hurray tries: every row, table and figure, not the numbers (Pepper's hurray
    # evaluations at 10 tries were most of this test's time)
    # Table 10: one sequence of each n = 1 row on true targets (all 30 rows were a minute more)
    from mirrorlab.tracking import TABLE_10

    quick = [row for row in TABLE_10 if row.moving == 1 and row.targets == "ground-truth"]
    results = reproduce(figures=tmp_path, poses=2, seed=2026, hurray_tries=2, tracking_sequences=1,
                        tracking_rows=quick)
    assert [r["name"] for r in results] == [e.name for e in TABLE_8]
    md = (tmp_path / "results.md").read_text()
    assert "Table 5" in md and "265,507" in md and "Understanding networks" in md
    assert (tmp_path / "reacher-combined_frames.png").exists()
    from PIL import Image

    with Image.open(tmp_path / "reacher-modular_episode.gif") as gif:  # the episode, animated
        # 51 pictures of 50 ms; the GIF writer merges identical neighbours (an arm holding still)
        # into one longer frame, so the total time is what is fixed
        total = 0
        for i in range(gif.n_frames):
            gif.seek(i)
            total += gif.info["duration"]
        assert gif.n_frames > 10 and total == 51 * 50 and gif.size[0] > gif.size[1]
    assert "Table 7: the reward functions" in md and (tmp_path / "reward-absolute_potential.png").exists()
    assert "Table 6: Pepper" in md and "hurray held (2 tries)" in md
    assert "Table 10: moving targets" in md and "| reacher, tracking | ground-truth | 1 | 1 |" in md
    assert (tmp_path / "reacher-tracking_episode.gif").exists()
    assert (tmp_path / "pepper-velocity-random_hurray_potential.png").exists()
    # results.json names the shipped files as every clone has them, not by this machine's folders
    import json

    saved = json.loads((tmp_path / "results.json").read_text())
    paths = [r["mirrorlab"]["checkpoint"] for r in saved["table_8"]]
    paths += [r["mirrorlab"]["understanding"] for r in saved["table_8"] if "understanding" in r["mirrorlab"]]
    assert paths and all(p.startswith("data/") for p in paths), paths
    # the rows ran as jobs on two processes, and come back in the table's order
    assert [(r["title"], r["moving"]) for r in saved["table_10"]] == [(row.title, row.moving) for row in quick]
    assert [r["name"] for r in saved["table_6"]] == [run.name for run in TABLE_6]


def test_table_7_has_the_three_rewards_and_each_checkpoint_was_trained_with_its_own():
    import torch

    from mirrorlab.paths import DATA
    from mirrorlab.rewards import REWARDS

    assert sorted(r.reward for r in TABLE_7) == sorted(REWARDS)
    for run in TABLE_7:
        ckpt = torch.load(DATA / run.name / "best.pt", weights_only=True)
        assert ckpt["env_kwargs"]["reward"] == run.reward, run.name
        assert (DATA / run.name / "log.csv").exists(), run.name
        # the rows differ only in their reward: the same command otherwise
        assert ckpt["command"].replace(f"--reward {run.reward} ", "").replace(run.name, "X").startswith(
            TABLE_7[1].train.replace(TABLE_7[1].name, "X")), ckpt["command"]


def test_a_reward_run_trained_with_another_reward_is_refused(tmp_path):
    import shutil

    import pytest

    from mirrorlab.errors import MirrorlabError
    from mirrorlab.paths import DATA
    from mirrorlab.reproduce import evaluate_reward_run

    shutil.copytree(DATA / "reacher-modular", tmp_path / "reacher-absolute")  # a velocity run in the absolute slot
    with pytest.raises(MirrorlabError, match="trained with the 'velocity' reward, not 'absolute'"):
        evaluate_reward_run(TABLE_7[0], tmp_path, tmp_path, poses=1, seed=0)


def test_every_row_names_the_command_that_made_its_checkpoint():
    import torch

    from mirrorlab.experiments import TABLE_6
    from mirrorlab.paths import DATA

    same = lambda c: c.replace(" --no-progress", "")  # noqa: E731  (a progress bar changes no result)
    for row in [*TABLE_8, *TABLE_6]:
        folder = getattr(row, "folder", None) or row.name
        ckpt = torch.load(DATA / folder / row.checkpoint, weights_only=True)
        assert same(ckpt["command"]) == same(row.train), row.name


def test_a_fine_tunes_frames_add_to_those_of_the_run_it_started_from(tmp_path):
    import shutil

    import torch

    from mirrorlab.paths import DATA
    from mirrorlab.reproduce import chain_frames_to_reach, training_chain
    from mirrorlab.runfolder import read_log

    ckpt = torch.load(DATA / "reacher-modular-retry" / "last.pt", weights_only=True)
    start = torch.load(DATA / "reacher-modular" / "best.pt", weights_only=True)
    assert ckpt["ppo"]["init_policy"] == "data/reacher-modular/best.pt"
    chain = training_chain(ckpt, DATA / "reacher-modular-retry", DATA)
    assert [f for f, _ in chain] == [start["frames"], ckpt["frames"]]
    first = next(r["frames"] for r in read_log(DATA / "reacher-modular" / "log.csv")
                 if r["test_poses_reached"] >= 0.95)
    assert chain_frames_to_reach(chain) == first  # reached in the first run already
    # a start that never reached 95 %: the fine-tune's own frames count on top of the start's
    never = [(f, [{**r, "test_poses_reached": 0.5} for r in rows]) for f, rows in chain[:1]] + chain[1:]
    fine = next(r["frames"] for r in chain[1][1] if r["test_poses_reached"] >= 0.95)
    assert chain_frames_to_reach(never) == start["frames"] + fine
    # a start that did not ship: the chain is what is there
    shutil.copytree(DATA / "reacher-modular-retry", tmp_path / "reacher-modular-retry")
    assert len(training_chain(ckpt, tmp_path / "reacher-modular-retry", tmp_path)) == 1


def test_the_humanoid_rows_teacher_ships_with_its_command():
    """The joint-space teacher is not a Table 8 row, but its student is: the teacher the student's
    checkpoint names ships, made by the command the experiments record."""
    import torch

    from mirrorlab.experiments import HUMANOID_JOINT_TEACHER
    from mirrorlab.paths import DATA

    row = next(e for e in TABLE_8 if e.name == "humanoid-teacher")
    student = torch.load(DATA / row.folder / row.checkpoint, weights_only=True)
    assert student["ppo"]["teacher"] == "data/humanoid-joints-teacher/best.pt"
    teacher = torch.load(DATA / "humanoid-joints-teacher" / "best.pt", weights_only=True)
    assert teacher["env_kwargs"]["features"] == "joint_angles" and "features" not in student["env_kwargs"]
    assert teacher["command"].replace(" --no-progress", "") == HUMANOID_JOINT_TEACHER.replace(" --no-progress", "")


def test_a_taught_rows_teacher_and_its_frames_are_reported():
    import torch

    from mirrorlab.paths import DATA
    from mirrorlab.reproduce import teacher_of

    taught = torch.load(DATA / "humanoid-teacher-scratch" / "best.pt", weights_only=True)
    teacher = torch.load(DATA / "humanoid-joints-teacher" / "best.pt", weights_only=True)
    assert teacher_of(taught, DATA) == {"teacher": "data/humanoid-joints-teacher/best.pt",
                                        "teacher_frames": teacher["frames"], "teacher_in_chain": False}
    assert teacher_of(teacher, DATA) == {}  # the teacher itself learned alone


@pytest.mark.parametrize("checkpoint, command, start, start_command", [
    ("reacher-semi-modular-retry/last.pt", SEMI_MODULAR_RETRY, "reacher-semi-modular-teacher/best.pt",
     SEMI_MODULAR_TEACHER),
    ("reacher-combined-retry-aux100/last.pt", COMBINED_RETRY, "reacher-combined-teacher3/best.pt", COMBINED_TEACHER),
    ("reacher-semi-modular-grafted/best.pt", SEMI_MODULAR_GRAFTED, "reacher-modular-retry/last.pt", MODULAR_RETRY),
    ("reacher-combined-grafted/best.pt", COMBINED_GRAFTED, "reacher-modular-retry/last.pt", MODULAR_RETRY),
], ids=["semi-modular", "combined", "semi-modular-grafted", "combined-grafted"])
def test_the_earlier_pixel_chains_ship_with_their_commands(checkpoint, command, start, start_command):
    """The pixel rows before the current ones, still shipped (the README and chapter 10 compare with them): each
    checkpoint and the one it went on from, made by the commands the experiments record."""
    import torch

    from mirrorlab.paths import DATA

    ckpt = torch.load(DATA / checkpoint, weights_only=True)
    assert ckpt["command"] == command
    assert ckpt["ppo"]["init_policy"] == f"data/{start}"
    assert torch.load(DATA / start, weights_only=True)["command"] == start_command


def test_the_grafted_rows_start_from_the_modular_rows_checkpoint():
    """A grafted pixel row's chain goes on from the modular rows' own checkpoint, and when that is
    also its teacher, the results say its frames are counted already."""
    import torch

    from mirrorlab.paths import DATA
    from mirrorlab.reproduce import teacher_of

    modular = next(e for e in TABLE_8 if e.name == "reacher-modular")
    for row in [e for e in TABLE_8 if e.env == "reacher" and e.approach != "modular"]:
        ckpt = torch.load(DATA / row.folder / row.checkpoint, weights_only=True)
        assert ckpt["ppo"]["init_policy"] == f"data/{modular.folder}/{modular.checkpoint}", row.name
        taught = teacher_of(ckpt, DATA)
        assert not taught or taught["teacher_in_chain"], row.name
    own = torch.load(DATA / modular.folder / modular.checkpoint, weights_only=True)
    assert own["command"] == MODULAR_GAMMA99
    # ...which went on from the modular rows before it
    assert own["ppo"]["init_policy"] == "data/reacher-modular-retry/last.pt" and own["ppo"]["gamma"] == 0.99
    before = torch.load(DATA / "reacher-modular-retry" / "last.pt", weights_only=True)
    assert before["command"] == MODULAR_RETRY


def test_a_teacher_the_chain_started_from_is_counted_once(tmp_path):
    import torch

    from mirrorlab.reproduce import teacher_of, training_chain

    def save(run, frames, **ppo):
        (tmp_path / run).mkdir()
        ckpt = {"frames": frames, "ppo": ppo}
        torch.save(ckpt, tmp_path / run / "best.pt")
        return ckpt

    save("teacher", 1000)
    save("other", 500)
    grafted = save("grafted", 200, init_policy="data/teacher/best.pt", teacher="data/teacher/best.pt")
    taught = save("taught", 200, init_policy="data/other/best.pt", teacher="data/teacher/best.pt")
    assert teacher_of(grafted, tmp_path) == {"teacher": "data/teacher/best.pt", "teacher_frames": 1000,
                                             "teacher_in_chain": True}
    assert sum(f for f, _ in training_chain(grafted, tmp_path / "grafted", tmp_path)) == 1200
    assert teacher_of(taught, tmp_path)["teacher_in_chain"] is False


def test_the_combined_rows_target_reader_ships_with_its_command():
    import torch

    from mirrorlab.experiments import TARGET_READER
    from mirrorlab.paths import DATA

    row = next(e for e in TABLE_8 if e.name == "reacher-combined")
    ckpt = torch.load(DATA / row.folder / row.checkpoint, weights_only=True)
    assert ckpt["ppo"]["init_pixels"] == "data/reacher-target-reader/best.pt"
    reader = torch.load(DATA / "reacher-target-reader" / "best.pt", weights_only=True)
    assert reader["command"] == TARGET_READER and reader["reads"] == "target"


def test_compare_counts_names_every_row_that_moved():
    from mirrorlab.reproduce import compare_counts

    def report(reached, hurray=10, rows=("a",)):
        return {"table_8": [{"name": n, "mirrorlab": {"reached": reached, "attempted": 100}} for n in rows],
                "table_6": [{"name": "p", "mirrorlab": {"random": {"reached": 50, "attempted": 100},
                                                        "hurray": {"reached": hurray, "attempted": 10}}}],
                "table_5": [{"network": "n", "mirrorlab": 69379}]}

    assert compare_counts(report(99), report(99)) == []
    assert compare_counts(report(99, 10), report(98, 0)) == ["a: 99/100 before, 98/100 now",
                                                             "p (hurray): 10/10 before, 0/10 now"]
    assert compare_counts(report(99), report(99, rows=("b",))) == ["a: only before (99/100)", "b: new (99/100)"]
