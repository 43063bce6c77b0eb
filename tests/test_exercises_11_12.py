"""Chapters 11-12's checks pass the reference and name plausible mistakes."""
import math

import numpy as np
import pytest

from mirrorlab.exercises import ExerciseFailed, ch11, ch12


@pytest.mark.parametrize("module", [ch11, ch12], ids=["ch11", "ch12"])
def test_references_pass_and_stubs_are_not_written_yet(module, capsys):
    for name, check in module.CHECKS.items():
        check(module.REFERENCE[name])
        assert capsys.readouterr().out.startswith(f"correct: {name}")

        def stub(*args):
            raise NotImplementedError()

        with pytest.raises(ExerciseFailed, match="not written yet"):
            check(stub)


@pytest.mark.parametrize("wrong, message", [
    (lambda m, r, a: sum(x * 9.81 * y * math.cos(a) for x, y in zip(m, r)), "not r cos"),
    (lambda m, r, a: sum(x * y * math.sin(a) for x, y in zip(m, r)), "multiply the masses by g"),
])
def test_gravity_torque_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=message):
        ch11.check_gravity_torque(wrong)


@pytest.mark.parametrize("wrong, message", [
    (lambda dp, d, a: dp - d + 0.1 * np.linalg.norm(a), "the cost is added"),
    (lambda dp, d, a: dp - d - 0.1 * np.abs(a).sum(), "Euclidean norm"),
    (lambda dp, d, a: dp - d, "cost 0.1"),
])
def test_velocity_costs_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=message):
        ch11.check_velocity_costs_reward(wrong)


@pytest.mark.parametrize("wrong, message", [
    (lambda c, a, lo, hi, v, f: np.clip(c + 0.05 * (hi - lo) * a, lo, hi), "10 % of max speed cannot move"),
    (lambda c, a, lo, hi, v, f: c + np.clip(0.05 * (hi - lo) * a, -0.1 * v * f, 0.1 * v * f), "inside the joint limits"),
    (lambda c, a, lo, hi, v, f: np.clip(c + np.clip(0.05 * (hi - lo) * a, -v * f, v * f), lo, hi), "at 10 % of max speed"),
])
def test_next_command_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=message):
        ch12.check_next_command(wrong)


def test_joint_distance_mistakes():
    with pytest.raises(ExerciseFailed, match="sum of absolute differences"):
        ch12.check_joint_distance(lambda q, t: float(np.abs(np.asarray(q) - t).sum()))
    with pytest.raises(ExerciseFailed, match="square root"):
        ch12.check_joint_distance(lambda q, t: float(((np.asarray(q) - t) ** 2).sum()))
