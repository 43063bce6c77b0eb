"""Chapter 01's checks name the plausible mistakes (references and stubs: test_exercises_checks.py), and reject
an answer that calls the check's own answers or mirrorlab's reward functions, or changes the caller's list."""
import numpy as np
import pytest

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch01


def _at_or_under(d, threshold, hold):
    run = 0
    for t, x in enumerate(d):
        run = run + 1 if x <= threshold else 0
        if run >= hold:
            return t + 1
    return None


def _never_restarts(d, threshold, hold):
    count = 0
    for t, x in enumerate(d):
        count += x < threshold
        if count >= hold:
            return t + 1
    return None


def _reached(d, threshold, hold, under=lambda x, threshold: x < threshold, late=0, start=1):
    run = 0
    for t, x in enumerate(d):
        run = run + 1 if under(x, threshold) else 0
        if run >= hold + late:
            return t + start
    return None


def _reward_that_pops(potentials):
    first = potentials.pop(0)  # the right value, but the learner's list loses its first potential
    return first - potentials[-1]


def _reward_by_mirrorlab(potentials):
    from mirrorlab.envs.rewards import velocity

    return sum(velocity(potentials[t - 1], potentials[t], None) for t in range(1, len(potentials)))


def _reward_by_episode_rewards(potentials):
    from mirrorlab.envs import rewards

    return float(rewards.episode_rewards(potentials, np.zeros((len(potentials) - 1, 1)), "velocity").sum())


def _reward_by_get_reward(potentials):
    from mirrorlab.envs.rewards import get_reward

    r = get_reward("velocity")  # the function itself is never named in the answer
    return sum(r(potentials[t - 1], potentials[t], None) for t in range(1, len(potentials)))


def _reward_catching_the_reference(potentials):
    try:
        return ch01.reference_episode_reward(potentials)
    except Exception:  # noqa: BLE001 - an answer that hides the failure is still caught
        return potentials[0] - potentials[-1]


def _reward_sorting(potentials):
    potentials.sort(reverse=True)  # the caller's trace, reordered
    return potentials[0] - potentials[-1]


def _reached_popping(potentials, threshold, hold):
    out = _reached(potentials, threshold, hold)
    potentials.clear()  # the caller's trace is gone
    return out


WRONG = [
    ("episode_reward", lambda d: d[-1] - d[0], "getting closer must pay"),
    ("episode_reward", _reward_that_pops, "changed its argument `potentials` in place"),
    ("episode_reward", _reward_sorting, "changed its argument `potentials` in place"),
    ("episode_reward", lambda d: -float(np.sum(d[1:])), "absolute reward's sum"),
    ("episode_reward", lambda d: float(np.sum(d[:-1]) - np.sum(d[1:]) + d[0]), "D_0 itself is not a reward"),
    ("episode_reward", lambda d: d[1] - d[-1], "leaves out the first frame's reward"),
    ("episode_reward", lambda d: sum(d[t - 1] - d[t] for t in range(1, len(d) - 1)),
     "leaves out the last frame's reward"),
    ("episode_reward", lambda d: (d[0] - d[-1]) / (len(d) - 1), "averages the rewards"),
    ("episode_reward", lambda d: np.float32(d[0] - d[-1]), "returns float32 for float64 inputs"),
    ("episode_reward", lambda d: ch01.REFERENCE["episode_reward"](d), "calls the reference answer"),
    ("episode_reward", lambda d: ch01.reference_episode_reward(d),
     "calls the reference answer `ch01.reference_episode_reward`"),
    ("episode_reward", _reward_catching_the_reference, "calls the reference answer `ch01.reference_episode_reward`"),
    ("episode_reward", _reward_by_mirrorlab, "calls mirrorlab.envs.rewards.velocity"),
    ("episode_reward", _reward_by_episode_rewards, "calls mirrorlab.envs.rewards.episode_rewards"),
    ("episode_reward", _reward_by_get_reward, "calls mirrorlab.envs.rewards.get_reward"),
    ("reached_at", _at_or_under, "not under it"),
    ("reached_at", _never_restarts, "restart the count"),
    ("reached_at", lambda d, th, h: _reached(d, th, h, start=0), "one too early"),
    ("reached_at", lambda d, th, h: _reached(d, th, h, late=1), "one frame late"),
    ("reached_at", lambda d, th, h: _reached(d, 0.1, h), "ignores its `threshold` argument"),
    ("reached_at", lambda d, th, h: _reached(d, th, 50), "reached_at(potentials, 0.1, 30) is"),
    ("reached_at", lambda d, th, h: None if _reached(d, th, h) is None else float(_reached(d, th, h)),
     "return the frame number as an int"),
    ("reached_at", lambda d, th, h: -1 if _reached(d, th, h) is None else _reached(d, th, h), "return None"),
    ("reached_at", _reached_popping, "changed its argument `potentials` in place"),
    ("reached_at", lambda d, th, h: ch01.REFERENCE["reached_at"](d, th, h),
     "calls the reference answer `ch01.reference_reached_at`"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{i}-{n}-{w[:24]}" for i, (n, _, w) in enumerate(WRONG)])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch01.CHECKS[name], wrong, words, name)


def test_answers_that_compute_the_same_pass(capsys):
    # the telescoped sum and a numpy spelling are correct: the check compares values, not code
    ch01.check_episode_reward(lambda d: d[0] - d[-1])
    ch01.check_episode_reward(lambda d: float(-np.diff(d).sum()))
    ch01.check_reached_at(own_copy(_reached))
    assert capsys.readouterr().out.count("correct") == 3


@pytest.mark.parametrize("name", list(ch01.CHECKS))
def test_the_reference_itself_is_rejected(name):
    rejects(ch01.CHECKS[name], ch01.REFERENCE[name], "calls the reference answer")


@pytest.mark.parametrize("name", list(ch01.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch01.CHECKS[name](own_copy(ch01.REFERENCE[name]))
    assert capsys.readouterr().out.startswith(f"correct: {name}")
