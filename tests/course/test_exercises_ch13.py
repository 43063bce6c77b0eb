"""Chapter 13's checks: the lag curve and the target-velocity feature."""
import numpy as np
import pytest

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch13


def _curve(agent, target, max_lag):
    T = len(agent)
    return np.array([np.linalg.norm(agent[max_lag:] - target[max_lag - k:T - k], axis=1).mean()
                     for k in range(max_lag + 1)])


def _curve_in_place(agent, target, max_lag):
    agent -= agent.mean(0)  # centred in the learner's own array
    target -= target.mean(0)
    return _curve(agent, target, max_lag)


def _velocity_last_change(shown):
    changes = [t for t in range(1, len(shown)) if not np.array_equal(shown[t], shown[t - 1])]
    if not changes:
        return np.zeros(shown.shape[1])
    return shown[changes[-1]] - shown[changes[-1] - 1]


_VELOCITY = own_copy(ch13._written_target_velocity)  # the checks reject a call of the reference itself


def _velocity_flipped(shown):
    return -_VELOCITY(shown)


def _velocity_first_run(shown):
    changes = [t for t in range(1, len(shown)) if not np.array_equal(shown[t], shown[t - 1])]
    if not changes:
        return np.zeros(shown.shape[1])
    return (shown[changes[-1]] - shown[changes[-1] - 1]) / changes[0]


def _velocity_zero_until_the_second_move(shown):
    changes = [t for t in range(1, len(shown)) if not np.array_equal(shown[t], shown[t - 1])]
    if len(changes) < 2:
        return np.zeros(shown.shape[1])
    return (shown[changes[-1]] - shown[changes[-1] - 1]) / (changes[-1] - changes[-2])


WRONG = [
    ("lag_curve", lambda a, g, m: np.array([np.linalg.norm(a[k:] - g[:len(a) - k], axis=1).mean()
                                           for k in range(m + 1)]), "average the same frames"),
    ("lag_curve", lambda a, g, m: np.array([np.linalg.norm(a[m - k:len(a) - k] - g[m:], axis=1).mean()
                                           for k in range(m + 1)]), "the shift goes the wrong way"),
    ("lag_curve", lambda a, g, m: np.array([(np.linalg.norm(a[m:] - g[m - k:len(a) - k], axis=1) ** 2).mean()
                                           for k in range(m + 1)]), "the Euclidean norm"),
    ("lag_curve", lambda a, g, m: _curve(a, g, m)[:-1], "should return"),
    ("lag_curve", _curve_in_place, "changed its argument `agent` in place"),
    ("target_velocity", lambda s: s[-1] - s[-2], "the last two distinct states"),
    ("target_velocity", _velocity_last_change, "divide by the frames"),
    ("target_velocity", _velocity_flipped, "the sign is flipped"),
    ("target_velocity", lambda s: _VELOCITY(s)[:1], "shape"),
    ("target_velocity", _velocity_first_run, "divides by the first run's length"),
    ("target_velocity", lambda s: _VELOCITY(s).astype(np.float32), "returns float32 for float64 inputs"),
    ("lag_curve", lambda a, g, m: _curve(a, g, m).astype(np.float32), "returns float32 for float64 inputs"),
    ("target_velocity", _velocity_zero_until_the_second_move, "stays zero until the second move"),
    ("target_velocity", lambda s: ch13.REFERENCE["target_velocity"](s), "calls the reference answer"),
    ("target_velocity", lambda s: ch13.reference_target_velocity(s), "calls the reference answer"),
    ("lag_curve", lambda a, g, m: ch13.reference_lag_curve(a, g, m),
     "calls the reference answer `ch13.reference_lag_curve`"),
    ("lag_curve", lambda a, g, m: ch13.REFERENCE["lag_curve"](a, g, m), "calls the reference answer"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{n}-{w[:28]}" for n, _, w in WRONG])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch13.CHECKS[name], wrong, words, name)


def test_a_follower_k_frames_behind_has_its_minimum_at_k():
    rng = np.random.default_rng(0)
    for k in (0, 2, 6):
        agent, target = ch13._follower(150, k, rng)
        assert int(np.argmin(ch13.REFERENCE["lag_curve"](agent, target, 10))) == k


@pytest.mark.parametrize("name", list(ch13.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch13.CHECKS[name](own_copy(ch13.REFERENCE[name]))  # the reference itself is rejected
    assert capsys.readouterr().out.startswith(f"correct: {name}")
