"""Chapter 05's checks name the mistakes and reject in-place changes of the inputs."""

import numpy as np
import pytest

from conftest import rejects
from mirrorlab.course.exercises import ch05


def _returns_no_gamma(rewards, gamma):
    return np.cumsum(rewards[::-1])[::-1]


def _returns_forward(rewards, gamma):
    out, run = np.zeros(len(rewards)), 0.0
    for t in range(len(rewards)):
        run = rewards[t] + gamma * run
        out[t] = run
    return out


def _returns_off_by_one(rewards, gamma):
    out, run = np.zeros(len(rewards)), 0.0
    for t in reversed(range(len(rewards))):
        run = gamma * (rewards[t] + run)
        out[t] = run
    return out


def _returns_total(rewards, gamma):
    return np.full(len(rewards), np.sum(gamma ** np.arange(len(rewards)) * rewards))


def _returns_scalar(rewards, gamma):
    return float(np.sum(gamma ** np.arange(len(rewards)) * rewards))


def _loss_sign(lp, R, b):
    return (lp * (R - b).detach()).mean()


def _loss_no_baseline(lp, R, b):
    return -(lp * R).mean()


def _loss_sum(lp, R, b):
    return -(lp * (R - b).detach()).sum()


def _loss_not_detached(lp, R, b):
    return -(lp * (R - b)).mean()


def _loss_item(lp, R, b):
    return -(lp * (R - b)).mean().item()


def _td_no_done(r, v, d, nv, gamma):
    return r + gamma * np.append(v[1:], nv) - v


def _td_same_state(r, v, d, nv, gamma):
    return r + gamma * v * (1 - d) - v


def _td_sign(r, v, d, nv, gamma):
    return v - r - gamma * np.append(v[1:], nv) * (1 - d)

def _returns_in_place(rewards, gamma):
    for t in reversed(range(len(rewards) - 1)):
        rewards[t] += gamma * rewards[t + 1]  # the right returns, written over the rewards
    return rewards


def _loss_in_place(lp, R, b):
    R -= b.detach()
    return -(lp * R).mean()


WRONG = [
    ("discounted_returns", _returns_no_gamma, "ignores gamma"),
    ("discounted_returns", _returns_forward, "sums the rewards before t"),
    ("discounted_returns", _returns_off_by_one, "first reward r_t is discounted too"),
    ("discounted_returns", _returns_total, "whole episode's return"),
    ("discounted_returns", _returns_scalar, "returns one number"),
    ("reinforce_loss", _loss_sign, "put a minus sign"),
    ("reinforce_loss", _loss_no_baseline, "does not subtract the baseline"),
    ("reinforce_loss", _loss_sum, "sums over the samples"),
    ("reinforce_loss", _loss_not_detached, "gradient flows into the baseline"),
    ("reinforce_loss", _loss_item, "return a torch tensor"),
    ("td_errors", _td_no_done, "bootstraps across an episode's end"),
    ("td_errors", _td_same_state, "bootstraps from V(s_t)"),
    ("td_errors", _td_sign, "wrong sign"),
    ("discounted_returns", _returns_in_place, "changed its argument `rewards` in place"),
    ("reinforce_loss", _loss_in_place, "changed its argument `R` in place"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[w[1].__name__.lstrip("_") for w in WRONG])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch05.CHECKS[name], wrong, words)


def test_reference_matches_mirrorlab():
    # the REFERENCE answers are written out; the checks compare with mirrorlab's own code
    rng = np.random.default_rng(0)
    r = rng.normal(size=6)
    assert np.allclose(ch05.REFERENCE["discounted_returns"](r, 0.9), ch05.reference_returns(r, 0.9))
