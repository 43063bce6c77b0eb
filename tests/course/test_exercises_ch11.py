"""Chapter 11's checks: the gravity torque's mistakes (degrees, any shape, the angles' dtype), and the bug hunt: the buggy script is rejected with
what the bug does, an unrelated change with where it departs, the fixed script passes."""
import math

import numpy as np
import pytest

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch11


_TRAIN = own_copy(ch11.reference_train)  # the checks reject a call of ch11.reference_train itself


def _torque_not_written(masses, centres, angles):
    raise NotImplementedError()


def _torque_in_place(masses, centres, angles):
    angles *= math.pi / 180  # the right torques, with the caller's angles turned into radians
    return 9.81 * float(np.sum(masses * centres)) * np.sin(angles)


def _torque_float64(masses, centres, angles):
    return 9.81 * np.sum(masses * centres) * np.sin(np.radians(angles))  # a numpy float64 makes float32 angles float64


@pytest.mark.parametrize("wrong, message", [
    (_torque_not_written, "gravity_torque is not written yet"),
    (lambda m, r, a: ch11.reference_gravity_torque(m, r, a), "calls the reference answer `ch11.reference_gravity_torque`"),
    (lambda m, r, a: ch11.REFERENCE["gravity_torque"](m, r, a), "calls the reference answer `ch11._written_gravity_torque`"),
    (lambda m, r, a: 9.81 * float(np.sum(m * r)) * np.sin(a), "np.sin takes radians"),
    (lambda m, r, a: 9.81 * float(np.sum(m * r)) * np.cos(np.radians(a)), "not r cos"),
    (lambda m, r, a: float(np.sum(m * r)) * np.sin(np.radians(a)), "multiply the masses by g"),
    (lambda m, r, a: 9.81 * float(m.sum() * r.max()) * np.sin(np.radians(a)), "at its own centre"),
    (lambda m, r, a: np.sum(9.81 * np.multiply.outer(m * r, np.sin(np.radians(a)))), "one torque per angle"),
    (lambda m, r, a: sum(x * 9.81 * y * math.sin(math.radians(a)) for x, y in zip(m, r)), "raised TypeError"),
    (_torque_float64, "returns float64 for float32 inputs: keep the input's dtype"),
    (_torque_in_place, "changed its argument `angles` in place"),
])
def test_gravity_torque_mistakes(wrong, message):
    rejects(ch11.check_gravity_torque, wrong, message, "gravity_torque")


def test_the_torque_reference_is_the_lever_formula():
    masses, centres = ch11.ARM
    want = sum(m * 9.81 * r * math.sin(math.radians(30.0)) for m, r in zip(masses, centres))
    assert math.isclose(float(ch11.reference_gravity_torque(masses, centres, np.array(30.0))), want, rel_tol=1e-12)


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
