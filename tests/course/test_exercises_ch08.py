"""Chapter 08's checks name the plausible mistakes, and rule out mirrorlab's reward functions (references and
stubs: test_exercises_checks.py)."""
import numpy as np
import pytest

from mirrorlab.course.exercises import ExerciseFailed, ch08
from mirrorlab.envs.rewards import COST_WEIGHT


def _velocity_for_all(d, a, kind):
    d = np.asarray(d)
    return d[:-1] - d[1:]


def _cost_added(d, a, kind):
    d, a = np.asarray(d), np.asarray(a)
    r = -d[1:] if kind == "absolute" else d[:-1] - d[1:]
    return r + COST_WEIGHT * np.linalg.norm(a, axis=1) if kind == "velocity-costs" else r


def _absolute_before(d, a, kind):
    d, a = np.asarray(d), np.asarray(a)
    return -d[:-1] if kind == "absolute" else ch08.reference_rewards_from_trace(d, a, kind)


def _one_too_many(d, a, kind):
    d = np.asarray(d)
    return -d if kind == "absolute" else np.r_[0.0, d[:-1] - d[1:]]


@pytest.mark.parametrize("wrong, message", [
    (_velocity_for_all, "this is the velocity reward; kind 'absolute'"),
    (_cost_added, "the movement cost is added"),
    (_absolute_before, "not before it"),
    (_one_too_many, "D_0 is measured before the first action"),
])
def test_rewards_from_trace_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=message):
        ch08.check_rewards_from_trace(wrong)


@pytest.mark.parametrize("wrong, message", [
    (lambda n, f: 0.1 * n, "divide by the frame's duration"),
    (lambda n, f: 0.1 * n * f, "don't multiply"),
    (lambda n, f: n / f, "not \\|a\\|"),
])
def test_break_even_speed_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=message):
        ch08.check_break_even_speed(wrong)


def test_rewards_from_trace_may_not_call_mirrorlab():
    from mirrorlab.envs.rewards import episode_rewards

    with pytest.raises(ExerciseFailed, match="calls mirrorlab.envs.rewards.episode_rewards, which this exercise asks you"):
        ch08.check_rewards_from_trace(lambda d, a, kind: episode_rewards(d, a, kind))
