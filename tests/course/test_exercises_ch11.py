"""Chapter 11's checks: the gravity torque's mistakes, and the bug hunt: the buggy script is rejected with
what the bug does, an unrelated change with where it departs, the fixed script passes."""
import math

import pytest

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch11


_TRAIN = own_copy(ch11.reference_train)  # the checks reject a call of ch11.reference_train itself


@pytest.mark.parametrize("wrong, message", [
    (lambda m, r, a: ch11.reference_gravity_torque(m, r, a), "calls the reference answer"),
    (lambda m, r, a: sum(x * 9.81 * y * math.cos(a) for x, y in zip(m, r)), "not r cos"),
    (lambda m, r, a: sum(x * y * math.sin(a) for x, y in zip(m, r)), "multiply the masses by g"),
])
def test_gravity_torque_mistakes(wrong, message):
    rejects(ch11.check_gravity_torque, wrong, message, "gravity_torque")


def test_the_buggy_script_is_rejected_and_learns_measurably_less():
    fixed, buggy = ch11.reference_train(), ch11.reference_train(bug=True)
    assert fixed[-1] > 0.5 and buggy[-1] < 0.25, (fixed[-1], buggy[-1])  # metres an episode
    rejects(ch11.check_train_reach, lambda seed, updates: _TRAIN(seed, updates, bug=True),
            "the bug is still there", "train_reach")


def test_a_script_changed_elsewhere_is_rejected():
    rejects(ch11.check_train_reach, lambda seed, updates: _TRAIN(seed + 1, updates),
            "change nothing else", "train_reach")
    rejects(ch11.check_train_reach, lambda seed, updates: _TRAIN(seed, updates - 1),
            "returned 29 rewards for 30 updates", "train_reach")


def test_the_fixed_script_may_not_be_the_reference():
    rejects(ch11.check_train_reach, lambda seed, updates: ch11.reference_train(seed, updates),
            "calls the reference answer `ch11.reference_train`", "train_reach")


@pytest.mark.parametrize("name", list(ch11.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch11.CHECKS[name](own_copy(ch11.REFERENCE[name]))  # the reference itself is rejected
    assert capsys.readouterr().out.startswith(f"correct: {name}")
