"""Chapter 08's checks name the plausible mistakes, and rule out mirrorlab's reward functions however they are
reached, the check's own answers, float32 results and in-place changes (stubs: test_exercises_checks.py)."""
import numpy as np
import pytest

from conftest import own_copy, rejects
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


# --- every loophole a learner might try, as a regression test --------------------------------------------------

_TRACE = own_copy(ch08._written_rewards_from_trace)  # the checks reject a call of the reference itself


def _trace_by_get_reward(d, a, kind):
    from mirrorlab.envs.rewards import get_reward

    r = get_reward(kind)  # the reward function itself is never named in the answer
    return np.array([r(d[t - 1], d[t], a[t - 1]) for t in range(1, len(d))])


def _trace_by_the_table(d, a, kind):
    from mirrorlab.envs import rewards

    table = rewards.REWARDS  # a dict of mirrorlab's functions, reached by key
    return np.array([table[kind](d[t - 1], d[t], a[t - 1]) for t in range(1, len(d))])


def _trace_in_place(d, a, kind):
    d = np.asarray(d)  # no copy: d is still the caller's array
    if kind == "absolute":
        d *= -1.0
        return d[1:]
    return _TRACE(d, a, kind)


def _trace_sum_abs(d, a, kind):
    r = _TRACE(d, a, "velocity")
    return r - COST_WEIGHT * np.abs(a).sum(1) if kind == "velocity-costs" else _TRACE(d, a, kind)


def _trace_cost_everywhere(d, a, kind):
    return _TRACE(d, a, kind) - (0.0 if kind == "velocity-costs" else COST_WEIGHT * np.linalg.norm(a, axis=1))


LOOPHOLES = [
    ("rewards_from_trace", lambda *a: ch08.REFERENCE["rewards_from_trace"](*a), "calls the reference answer"),
    ("rewards_from_trace", lambda *a: ch08.reference_rewards_from_trace(*a),
     "calls the reference answer `ch08.reference_rewards_from_trace`"),
    ("rewards_from_trace", _trace_by_get_reward, "calls mirrorlab.envs.rewards.get_reward"),
    ("rewards_from_trace", _trace_by_the_table, "calls the reference answer `mirrorlab.envs.rewards.absolute`"),
    ("rewards_from_trace", lambda *a: _TRACE(*a).astype(np.float32), "returns float32 for float64 inputs"),
    ("rewards_from_trace", _trace_in_place, "changed its argument `d` in place"),
    ("rewards_from_trace", _trace_sum_abs, "not the sum of absolute values"),
    ("rewards_from_trace", _trace_cost_everywhere, "belongs to 'velocity-costs' only"),
    ("rewards_from_trace", lambda d, a, kind: -np.asarray(d)[1:] - COST_WEIGHT * np.linalg.norm(a, axis=1)
     if kind == "velocity-costs" else _TRACE(d, a, kind), "not from -D_t"),
    ("break_even_speed", lambda n, f: ch08.REFERENCE["break_even_speed"](n, f), "calls the reference answer"),
    ("break_even_speed", lambda n, f: ch08.reference_break_even_speed(n, f),
     "calls the reference answer `ch08.reference_break_even_speed`"),
    ("break_even_speed", lambda n, f: f / (COST_WEIGHT * n), "upside down"),
    ("break_even_speed", lambda n, f: COST_WEIGHT * n ** 2 / f, "not its square"),
]


@pytest.mark.parametrize("name, wrong, words", LOOPHOLES, ids=[f"{i}-{n}-{w[:24]}" for i, (n, _, w) in
                                                               enumerate(LOOPHOLES)])
def test_loophole_gets_its_sentence(name, wrong, words):
    rejects(ch08.CHECKS[name], wrong, words, name)


@pytest.mark.parametrize("name", list(ch08.CHECKS))
def test_the_reference_itself_is_rejected(name):
    rejects(ch08.CHECKS[name], ch08.REFERENCE[name], "calls the reference answer")


@pytest.mark.parametrize("name", list(ch08.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch08.CHECKS[name](own_copy(ch08.REFERENCE[name]))
    assert capsys.readouterr().out.startswith(f"correct: {name}")
