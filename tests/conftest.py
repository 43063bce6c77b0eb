import contextlib
import io
import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
os.environ.setdefault("PYTHONWARNINGS", "ignore")

SMALL = {"num_envs": 2, "rollout_steps": 256, "minibatch_size": 128, "epochs": 4, "vector": "sync",
         "test_every": 1024, "test_episodes": 1, "test_poses": 0}
"""the settings of the tests' short training runs: two envs, small batches, no periodic pose test"""


LONGEST_FIRST = (
    "tests/training/test_training.py", "tests/results/test_retrain.py", "tests/evaluation/test_lead.py",
    "tests/dance/test_dance.py", "notebooks/09_understanding.ipynb", "tests/naoqi/test_naoqi.py",
    "notebooks/13_moving_targets.ipynb", "notebooks/12_pepper.ipynb", "notebooks/10_three_approaches.ipynb",
    "tests/results/test_reproduce.py", "tests/human/test_torso_path.py", "tests/dance/test_ceiling.py",
)
"""the modules and notebooks that take longest (about 40 s to 4 min each on one core), in that order. `make test`
runs each module or notebook on one of two workers (``--dist loadscope --no-loadscope-reorder``), in collection
order; started first, the long ones end before the short ones, and neither worker waits on the other's last"""


def pytest_collection_modifyitems(config, items):
    """Put the :data:`LONGEST_FIRST` modules' and notebooks' items first, keeping every item's order within its
    module (a notebook's cells run in order) and the rest in collection order."""
    rank = {path: k for k, path in enumerate(LONGEST_FIRST)}
    position = {id(item): k for k, item in enumerate(items)}
    items.sort(key=lambda item: (rank.get(item.nodeid.split("::")[0], len(rank)), position[id(item)]))


def run_cli(*args, timeout=300, check=False):
    """``python -m mirrorlab ARGS`` in a subprocess; returns the CompletedProcess."""
    p = subprocess.run([sys.executable, "-m", "mirrorlab", *map(str, args)], capture_output=True, text=True,
                       timeout=timeout, cwd=ROOT)
    if check and p.returncode != 0:
        raise AssertionError(f"exit {p.returncode}\n{p.stdout}\n{p.stderr}")
    return p


def run_in_process(*args, timeout=None, check=False):
    """``python -m mirrorlab ARGS`` as :func:`run_cli` reports it, run by ``mirrorlab.__main__.main`` in this
    process (from the checkout, its output captured): the command line's own behaviour, without a fresh
    interpreter's seconds of importing torch for every call. ``timeout`` is :func:`run_cli`'s, unused here."""
    from mirrorlab.__main__ import main

    out, err = io.StringIO(), io.StringIO()
    argv = [str(a) for a in args]
    with contextlib.chdir(ROOT), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as e:  # argparse's own errors and --help
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    p = subprocess.CompletedProcess(["python", "-m", "mirrorlab", *argv], code, out.getvalue(), err.getvalue())
    if check and p.returncode != 0:
        raise AssertionError(f"exit {p.returncode}\n{p.stdout}\n{p.stderr}")
    return p


@pytest.fixture
def cli():
    """A command line run in this process (:func:`run_in_process`); tests of a real process use :func:`run_cli`."""
    return run_in_process


def error_line(stderr: str) -> str:
    """The stderr lines mirrorlab wrote, without pybullet's banner."""
    lines = [l for l in stderr.strip().splitlines() if l.strip() and not l.startswith("pybullet build time")]
    return "\n".join(lines)


def rejects(check, wrong, words: str, name: str | None = None) -> str:
    """Feed ``wrong`` to an exercise's ``check``; assert it fails with one sentence containing ``words``."""
    from mirrorlab.course.exercises import ExerciseFailed

    if name and callable(wrong):
        wrong.__name__ = name  # as the learner's function would be called
    with pytest.raises(ExerciseFailed) as e:
        check(wrong)
    message = str(e.value)
    assert words in message, message
    assert "\n" not in message and message.count(". ") == 0, f"not one sentence: {message}"
    return message


def own_copy(fn):
    """A check's reference function as a function object of its own, for building wrong answers from it:
    the checks reject an answer that calls the reference itself."""
    if not isinstance(fn, types.FunctionType):  # a cached or built-in function: as it is
        return fn
    copied = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__, fn.__defaults__, fn.__closure__)
    copied.__kwdefaults__ = fn.__kwdefaults__
    return copied
