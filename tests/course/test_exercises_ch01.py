"""Chapter 01's checks name the plausible mistakes (references and stubs: test_exercises_checks.py)."""
import pytest

from conftest import rejects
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


def _reward_that_pops(potentials):
    first = potentials.pop(0)  # the right value, but the learner's list loses its first potential
    return first - potentials[-1]


@pytest.mark.parametrize("name, wrong, words", [
    ("episode_reward", lambda d: d[-1] - d[0], "getting closer must pay"),
    ("episode_reward", _reward_that_pops, "changed its argument `potentials` in place"),
    ("reached_at", _at_or_under, "not under it"),
    ("reached_at", _never_restarts, "restart the count"),
], ids=["reward-sign", "reward-in-place", "at-or-under", "never-restarts"])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch01.CHECKS[name], wrong, words, name)
