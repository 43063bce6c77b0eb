import json

import pytest
import torch

from conftest import ROOT, error_line

SHIPPED = ROOT / "data" / "reacher-modular" / "last.pt"


@pytest.mark.parametrize("args, message", [
    (["train", "--env", "pendulum", "--out", "x"], "unknown env 'pendulum': choose one of humanoid, pepper, reacher"),
    (["train", "--approach", "holistic", "--out", "x"], "unknown approach 'holistic': choose one of combined, modular, semi-modular"),
    (["evaluate", str(SHIPPED), "--targets", "guess"], "unknown target source 'guess'"),
    (["evaluate", str(SHIPPED), "--targets", "understand", "--understanding", str(SHIPPED)], "not an understanding network"),
    (["understand", "--dataset", "no/such", "--out", "x"], "dataset no/such: it does not exist"),
    (["train", "--reward", "speed", "--out", "x"], "unknown reward 'speed': choose one of absolute, velocity, velocity-costs, velocity-distance, velocity-hold"),
    (["train", "--preset", "quick", "--out", "x"], "unknown preset 'quick'"),
    (["train", "--set", "lr=fast", "--out", "x"], "--set lr=fast: 'fast' is not a number"),
    (["evaluate", "no/such.pt"], "checkpoint no/such.pt does not exist"),
    (["poses", "--env", "reacher"], "poses needs --out FILE.npz (or --pool train|test for a named pool)"),
    (["reproduce", "--hurray-tries", "0"], "--hurray-tries: 0 is too small: give 1 or more tries"),
])
def test_bad_input_gives_one_line(cli, args, message):
    p = cli(*args)
    line = error_line(p.stderr)
    assert p.returncode == 2
    assert "\n" not in line and "Traceback" not in line
    assert message in line


def test_corrupt_and_foreign_checkpoints(cli, tmp_path):
    bad = tmp_path / "corrupt.pt"
    bad.write_bytes(b"\x00garbage" * 10)
    p = cli("evaluate", bad)
    assert p.returncode == 2 and f"checkpoint {bad} is corrupt" in error_line(p.stderr)
    assert "\n" not in error_line(p.stderr)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    p = cli("evaluate", foreign)
    assert p.returncode == 2 and "is not a mirrorlab checkpoint" in error_line(p.stderr)


def test_truncated_checkpoint(cli, tmp_path):
    if not SHIPPED.exists():
        pytest.skip("no shipped checkpoint")
    cut = tmp_path / "cut.pt"
    cut.write_bytes(SHIPPED.read_bytes()[:5000])
    p = cli("evaluate", cut)
    assert p.returncode == 2 and "is corrupt" in error_line(p.stderr)


def test_evaluate_json_on_the_shipped_checkpoint(cli, tmp_path):
    if not SHIPPED.exists():
        pytest.skip("no shipped checkpoint")
    p = cli("evaluate", SHIPPED, "--poses", "10", "--seed", "7", "--json", "--trace", tmp_path / "t.csv", check=True)
    out = json.loads(p.stdout)
    assert out["attempted"] == 10 and 0 <= out["reached"] <= 10
    assert out["reached"] >= 9  # the shipped agent reaches its poses
    assert (tmp_path / "t.csv").read_text().startswith("pose,frame,potential,reached")
    table = cli("evaluate", SHIPPED, "--poses", "3", check=True).stdout
    assert "reached" in table and "{" not in table


def test_poses_pool_remakes_the_shipped_pool(cli, tmp_path):
    import numpy as np

    from mirrorlab.envs.poses import PoseSet

    cli("poses", "--pool", "test", "--env", "reacher", "--out", tmp_path / "p.npz", check=True)
    made, shipped = PoseSet.load(tmp_path / "p.npz"), PoseSet.load(ROOT / "data" / "poses" / "reacher-test.npz")
    assert np.array_equal(made.q, shipped.q) and made.meta == shipped.meta
