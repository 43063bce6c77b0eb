"""Bad input, everywhere: every flag of every command, given a negative, zero, NaN,
wrong-type or unknown-name value (where the kind applies), ends in exit code 2 and one
line on stderr that names the flag and the fix, before the command makes a physics
world or a folder.

The commands run in this process (``main([...])``), under a guard that turns the first
physics world or folder into :class:`WorkStarted`: a value refused only after work
started fails its test. ``test_what_each_command_needs_alone_starts_work`` shows that each
command's needed arguments alone do start work, so each refusal comes from its bad value.
"""
import argparse
import re
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import matplotlib.figure  # noqa: F401  imported before the guard: its first import makes its config folder
import numpy as np
import pytest

from conftest import ROOT
from mirrorlab.__main__ import build_parser, main
from mirrorlab.envs.world import PybulletWorld
from mirrorlab.core.errors import MirrorlabError

REACHER = str(ROOT / "data" / "reacher-modular" / "last.pt")
PEPPER = str(ROOT / "data" / "pepper-random" / "best.pt")
UNDERSTANDING = str(ROOT / "data" / "reacher-understanding" / "best.pt")
HUMANOID_SEQUENCES = str(ROOT / "data" / "sequences" / "humanoid-test.npz")
POSES_FILE = str(ROOT / "data" / "poses" / "reacher-test.npz")
TRACKER = str(ROOT / "data" / "reacher-tracking" / "last.pt")
HUMANOID = str(ROOT / "data" / "humanoid-modular" / "best.pt")

# bad values by kind ({tmp}: a fresh folder, {file}: an existing file, {dataset}: a valid dataset)
COUNT = ["-1", "0", "nan", "1.5", "abc"]  # for a whole number of 1 or more
SEED = ["-1", "nan", "1.5", "abc", str(2**32)]
POSITIVE = ["-1", "0", "nan", "inf", "abc"]
NAME = ["nope", "-1", "0", "nan"]  # names no command knows
SWITCH = ["=yes"]  # a flag that takes no value, given one (appended to the flag)

# what each command needs besides the flag under test: with these alone it starts work
NEEDS = {
    "train": ["--out", "{tmp}/run"],
    "evaluate": [REACHER],
    "dataset": ["--out", "{tmp}/dataset"],
    "understand": ["--dataset", "{dataset}", "--out", "{tmp}/run"],
    "poses": ["--out", "{tmp}/poses.npz"],
    "reproduce": [],
    "student-copy": ["{tmp}/student"],
    "serve-pepper": ["--listen", "tcp://127.0.0.1:0"],
    "drive": [PEPPER, "--url", "tcp://127.0.0.1:9"],
    "clip": ["dance_a"],
    "dance": [HUMANOID],
}

# (command, flag, bad values[, what it needs instead of NEEDS]); a value is given as `flag value`,
# a tuple as those arguments, a SWITCH value as `flag=yes`; a positional's value alone
TABLE = [
    ("train", "--env", NAME),
    ("train", "--approach", NAME),
    ("train", "--preset", NAME),
    ("train", "--frames", COUNT),
    ("train", "--threads", COUNT),
    ("train", "--seed", SEED),
    ("train", "--reward", NAME),
    ("train", "--targets", NAME + ["hurray"]),  # Pepper's named pose, not the reacher's
    ("train", "--features", NAME),
    ("train", "--body", ["dance"]),  # the reacher has one body
    ("train", "--body", NAME, ["--env", "humanoid", "--out", "{tmp}/run"]),
    ("train", "--out", ["{file}", "{file}/run"]),
    ("train", "--resume", SWITCH + [("--resume",)]),  # nothing to resume in --out
    ("train", "--set", ["lr=-1", "lr=0", "lr=nan", "lr=inf", "lr=abc", "epochs=0", "num_envs=-1", "gamma=2",
                        "rollout_steps=0", "minibatch_size=0", "test_every=0", "retry_missed=1",
                        "anneal_lr=maybe", "vector=nope", "best_by=nope", "teacher=no/such.pt", "nope=1", "lr", "moving=0",
                        "moving=1.5", "moving=inf,0", "moving=fast"]),
    ("train", "--no-progress", SWITCH),
    ("evaluate", "checkpoint", ["no/such.pt", "{tmp}", "{file}", UNDERSTANDING], []),
    ("evaluate", "--poses", COUNT),
    ("evaluate", "--seed", SEED),
    ("evaluate", "--threshold", POSITIVE),
    ("evaluate", "--hold", COUNT + ["301"]),  # longer than --max-frames' 300
    ("evaluate", "--max-frames", COUNT + ["10"]),  # shorter than --hold's 50
    ("evaluate", "--potential", NAME),
    ("evaluate", "--pose-set", NAME + ["hurray", "no/such.npz"]),
    ("evaluate", "--targets", NAME),
    ("evaluate", "--targets", ["understand"], [PEPPER]),  # Pepper has no understanding network
    ("evaluate", "--understanding", [("--targets", "understand", "--understanding", "no/such.pt"),
                                     ("--targets", "understand", "--understanding", REACHER),
                                     UNDERSTANDING]),  # read only with --targets understand
    ("evaluate", "--stochastic", SWITCH),
    ("evaluate", "--trace", ["{tmp}", "{file}/trace.csv"]),
    ("evaluate", "--plot", ["{tmp}", "{tmp}/plot.txt"]),
    ("evaluate", "--json", SWITCH),
    ("evaluate", "--moving", COUNT + [("--moving", "1", "--poses", "5"), ("--moving", "1", "--hold", "10"),
                                      ("--moving", "1", "--max-frames", "100"), ("--moving", "1", "--pose-set", "train")]),
    ("evaluate", "--sequences", COUNT + ["101"], [REACHER, "--moving", "1"]),  # the pool holds 100
    ("evaluate", "--sequences", ["5"]),  # read only with --moving
    ("evaluate", "--sequence-set", NAME + ["no/such.npz", HUMANOID_SEQUENCES, POSES_FILE, "{file}"],
     [REACHER, "--moving", "1"]),  # another agent's pool; a pose set; not a sequence file
    ("evaluate", "--sequence-set", ["test"]),  # read only with --moving
    ("evaluate", "--lead", ["-1", "nan", "abc"], [TRACKER, "--moving", "1"]),
    ("evaluate", "--lead", ["2"], [REACHER, "--moving", "1"]),  # a still-target policy cannot lead
    ("evaluate", "--lead", ["2"]),  # read only with --moving
    ("dataset", "--env", NAME),
    ("dataset", "--train", COUNT),
    ("dataset", "--val", COUNT),
    ("dataset", "--seed", SEED),
    ("dataset", "--image-size", COUNT + ["7"]),
    ("dataset", "--workers", COUNT),
    ("dataset", "--out", ["{file}"]),
    ("dataset", "--source", NAME + ["human"]),  # the reacher has no arms for a human
    ("understand", "--dataset", ["no/such", "{tmp}", "{file}"]),
    ("understand", "--epochs", COUNT),
    ("understand", "--batch", COUNT),
    ("understand", "--lr", POSITIVE),
    ("understand", "--seed", SEED),
    ("understand", "--out", ["{file}"]),
    ("understand", "--resume", SWITCH + [("--resume",)]),
    ("understand", "--network", NAME),
    ("understand", "--anneal", SWITCH),
    ("understand", "--no-progress", SWITCH),
    ("poses", "--env", NAME),
    ("poses", "--n", COUNT),
    ("poses", "--seed", SEED),
    ("poses", "--hold", COUNT),
    ("poses", "--pool", NAME),
    ("poses", "--sequences", NAME + [("--sequences", "test", "--pool", "test")]),
    ("poses", "--out", ["{tmp}", "{tmp}/poses.txt", "{file}/poses.npz"]),
    ("reproduce", "--data", ["no/such", "{file}"]),
    ("reproduce", "--figures", ["{file}"]),
    ("reproduce", "--poses", COUNT),
    ("reproduce", "--seed", SEED),
    ("reproduce", "--hurray-tries", COUNT),
    ("reproduce", "--retrain", SWITCH),
    ("reproduce", "--only", NAME, ["--retrain"]),
    ("reproduce", "--only", ["reacher-modular"]),  # a retraining flag without --retrain
    ("reproduce", "--seeds", COUNT, ["--retrain"]),
    ("reproduce", "--jobs", COUNT, ["--retrain"]),
    ("reproduce", "--ray", ["-1", "nope:abc", "127.0.0.1:9"], ["--retrain"]),  # HOST:PORT, answering
    ("reproduce", "--runs", ["{file}"], ["--retrain"]),
    ("reproduce", "--no-progress", SWITCH),
    ("reproduce", "--plan", SWITCH + [("--plan",)]),  # a retraining flag without --retrain
    ("reproduce", "--ship", SWITCH + [("--ship",)]),
    ("serve-pepper", "--listen", ["nope", "tcp://127.0.0.1:abc", "tcp://127.0.0.1:-1"]),
    ("serve-pepper", "--gui", SWITCH),
    ("serve-pepper", "--lockstep", SWITCH),
    ("drive", "checkpoint", ["no/such.pt", "{file}", REACHER], []),
    ("drive", "--url", ["nope", "tcp://127.0.0.1:abc"]),
    ("drive", "--pose", NAME),
    ("drive", "--clip", ["nope"]),
    ("drive", "--speed", POSITIVE),
    ("drive", "--frames", COUNT),
    ("drive", "--camera", ["no/such.mp4"]),
    ("drive", "--crop", [("--crop", "-1", "0", "10", "10"), ("--crop", "0", "0", "abc", "10")]),
    ("drive", "--timeout", POSITIVE),
    ("drive", "--user", [("--user", "")]),
    ("drive", "--rest", SWITCH),
    ("drive", "--json", SWITCH),
    ("clip", "clip", ["nope", "{file}", "{tmp}", "no/such.txt"], []),  # {file}: not JSON
    ("clip", "--env", NAME + ["reacher"]),  # the reacher has no arms
    ("clip", "--speed", POSITIVE),
    ("clip", "--hz", POSITIVE),
    ("clip", "--out", ["{tmp}", "{tmp}/seq.txt", "{file}/seq.npz"]),
    ("clip", "--json", SWITCH),
    ("dance", "checkpoint", ["no/such.pt", "{file}", REACHER], []),  # a reacher has no arms
    ("dance", "--clip", NAME + ["{file}"]),
    ("dance", "--speed", POSITIVE),
    ("dance", "--cycles", COUNT),
    ("dance", "--targets", NAME),
    ("dance", "--path", NAME),
    ("dance", "--understanding", ["no/such.pt", UNDERSTANDING], [HUMANOID, "--targets", "understand"]),
    ("dance", "--understanding", [UNDERSTANDING]),  # read only with --targets understand
    ("dance", "--seed", SEED),
    ("dance", "--lead", ["-1", "nan", "abc", "2"]),  # 2: a still-target policy cannot lead
    ("dance", "--video", ["{tmp}/dance.avi", "{file}/dance.mp4"]),
    ("dance", "--json", SWITCH),
    ("student-copy", "OUT_DIR", ["{file}", str(ROOT / "notebooks")], []),
    ("student-copy", "--notebooks", ["no/such", "{file}"]),
]
FUTURE: set = set()
"""flags the table holds before the parser has them: their rows skip until then"""
FIX = re.compile(r"\b(give|choose|use|add|make|start|put|pass|check|retrain)\b")
"""a fix: what to do instead"""


class WorkStarted(Exception):
    """The command made a physics world or a folder: it took the bad value for a good one."""


def _work_started(*args, **kwargs):
    raise WorkStarted("the command started work: a physics world or a folder")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """A valid understanding dataset of four reacher pictures, written directly (no rendering)."""
    from mirrorlab.training.dataset import FORMAT, VERSION
    from mirrorlab.envs import get_agent

    agent, folder = get_agent("reacher"), tmp_path_factory.mktemp("dataset")
    for split in ("train", "val"):
        np.save(folder / f"{split}_images.npy", np.zeros((4, 3, 40, 40), np.uint8))
        np.save(folder / f"{split}_states.npy", np.zeros((4, agent.feature_dim), np.float32))
        np.save(folder / f"{split}_q.npy", np.zeros((4, agent.n_joints), np.float32))
    (folder / "dataset.json").write_text(f'{{"format": "{FORMAT}", "version": {VERSION}, "env": "reacher", '
                                         f'"image_size": 40, "seed": 0}}')
    return folder


@pytest.fixture
def run(tmp_path, dataset, monkeypatch, capsys):
    """run(argv) -> (exit code, stderr) of ``main(argv)``, the placeholders filled in, work refused."""
    file = tmp_path / "a-file"
    file.write_text("not a checkpoint, a dataset or a folder\n")
    fill = {"{tmp}": str(tmp_path), "{file}": str(file), "{dataset}": str(dataset)}

    def run(argv):
        for token, path in fill.items():
            argv = [arg.replace(token, path) for arg in argv]
        with monkeypatch.context() as m:
            m.setattr(PybulletWorld, "__init__", _work_started)
            m.setattr(Path, "mkdir", _work_started)
            code = main(argv)
        return code, capsys.readouterr().err

    return run


def _commands() -> dict[str, argparse.ArgumentParser]:
    """Each command's parser (argparse has no public way to list them)."""
    parser = build_parser()
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def _flags(command: str) -> dict[str, argparse.Action]:
    """The flags (and positionals, by metavar) of ``command``'s parser."""
    return {(a.option_strings[-1] if a.option_strings else a.metavar or a.dest): a
            for a in _commands()[command]._actions if not isinstance(a, argparse._HelpAction)}


def _cases():
    for command, name, values, *needs in TABLE:
        for value in values:
            if isinstance(value, tuple):
                given = list(value)
            elif value in SWITCH:
                given = [name + value]
            else:
                given = [value] if not name.startswith("-") else [name, value]
            yield pytest.param(command, name, (needs[0] if needs else NEEDS[command]) + given,
                               id=f"{command} {' '.join(given)}")


def _assert_one_line_naming(name: str, code: int, err: str) -> str:
    lines = err.splitlines()
    assert code == 2 and len(lines) == 1, (code, err)
    line = lines[0]
    assert line.startswith("mirrorlab: error: ") and name in line and FIX.search(line), line
    return line


@pytest.mark.parametrize("command, name, argv", _cases())
def test_a_bad_value_gives_one_line_naming_the_flag_and_the_fix(run, command, name, argv):
    if (command, name) in FUTURE and name not in _flags(command):
        pytest.skip(f"{command} has no {name} yet")
    _assert_one_line_naming(name, *run([command, *argv]))


@pytest.mark.parametrize("command", NEEDS)
def test_what_each_command_needs_alone_starts_work(run, command):
    with pytest.raises(WorkStarted):
        run([command, *NEEDS[command]])


@pytest.mark.parametrize("command", NEEDS)
def test_a_flag_without_its_value_gives_one_line(run, command):
    for name, action in _flags(command).items():
        if name.startswith("-") and action.nargs is None:  # one value expected
            _assert_one_line_naming(name, *run([command, *NEEDS[command], name]))


def test_the_table_covers_every_flag_of_every_command():
    commands = set(_commands())
    assert commands == set(NEEDS) == {c for c, *_ in TABLE}
    in_table = {(c, f) for c, f, *_ in TABLE}
    for command in commands:
        flags = {(command, f) for f in _flags(command)}
        assert not flags - in_table, f"flags without bad values in TABLE: {sorted(flags - in_table)}"
        stale = {(c, f) for c, f in in_table if c == command} - flags - FUTURE
        assert not stale, f"TABLE rows for flags the parser no longer has: {sorted(stale)}"


def test_every_ppo_setting_has_its_check():
    from mirrorlab.learning.settings import GROUPS
    from mirrorlab.cli.validate import parse_overrides, ppo_settings

    config = {f.name: f.type for cls in GROUPS.values() for f in fields(cls)}
    assert set(ppo_settings()) == set(config)
    bad = {"int": ["-1", "nan", "1.5", "abc"], "float": ["-1", "nan", "inf", "abc"], "bool": ["maybe", "2"],
           "str": ["no/such.pt"], "float | tuple | None": ["0", "-1", "1.5", "nan", "abc", "inf,0"]}
    for name, kind in config.items():
        for value in bad[kind]:
            with pytest.raises(MirrorlabError, match=re.escape(f"--set {name}={value}: ")):
                parse_overrides([f"{name}={value}"])
    assert parse_overrides(["lr=1e-4", "epochs=3", "anneal_lr=true", "teacher=", "test_poses=0"]) == {
        "lr": 1e-4, "epochs": 3, "anneal_lr": True, "teacher": "", "test_poses": 0}


@pytest.mark.parametrize("argv, message", [
    ([], "no command given: choose one of train, evaluate"),
    (["nope"], "unknown command 'nope': choose one of "),
    (["evaluate", REACHER, "--nope"], "--nope: evaluate takes no such argument: use"),
    (["train"], "--out: missing: give --out"),
    (["evaluate", "--po", "3", REACHER], "--po: ambiguous: use one of --poses, --potential, --pose-set"),
])
def test_commands_and_flags_argparse_refuses_give_one_line(run, argv, message):
    code, err = run(argv)
    assert code == 2 and err.startswith("mirrorlab: error: ") and len(err.splitlines()) == 1
    assert message in err


def test_python_m_mirrorlab_without_or_with_an_unknown_command():
    for argv in ([], ["nope"]):
        p = subprocess.run([sys.executable, "-m", "mirrorlab", *argv], capture_output=True, text=True, cwd=ROOT,
                           timeout=120)
        assert p.returncode == 2 and len(p.stderr.splitlines()) == 1 and "choose one of" in p.stderr, p.stderr
