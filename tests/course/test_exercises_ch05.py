"""Chapter 05's checks name the mistakes and reject in-place changes of the inputs, float32 results, and calls of
compute_gae or of the check's own answers."""

import numpy as np
import pytest
import torch

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch05

_RETURNS = own_copy(ch05._reference_discounted_returns)  # the checks reject a call of the reference itself
_TD = own_copy(ch05._reference_td_errors)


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


def _returns_by_gae(rewards, gamma):
    from mirrorlab.learning.ppo import compute_gae

    col = torch.as_tensor(rewards)[:, None]
    z = torch.zeros_like(col)
    return compute_gae(col, z, z, torch.zeros(1, dtype=col.dtype), gamma, 1.0)[0][:, 0].numpy()


def _td_by_gae(r, v, d, nv, gamma):
    from mirrorlab.learning import ppo

    col = lambda x: torch.as_tensor(x)[:, None]  # noqa: E731
    return ppo.compute_gae(col(r), col(v), col(d), torch.tensor([nv]), gamma, 0.0)[0][:, 0].numpy()


def _returns_float32(rewards, gamma):
    out, run = np.zeros(len(rewards), dtype=np.float32), 0.0
    for t in reversed(range(len(rewards))):
        run = rewards[t] + gamma * run
        out[t] = run
    return out


def _returns_skip_last(rewards, gamma):
    out, run = np.zeros(len(rewards)), 0.0
    for t in reversed(range(len(rewards) - 1)):
        run = rewards[t] + gamma * run
        out[t] = run
    return out


def _returns_as_list(rewards, gamma):
    return list(_RETURNS(rewards, gamma))  # a list of float64 numbers: the right values


def _loss_detaching_in_place(lp, R, b):
    return -(lp * (R - b.detach_())).mean()  # the caller's critic output loses its graph


def _loss_float32(lp, R, b):
    return -(lp.float() * (R - b).detach().float()).mean()


def _loss_probabilities(lp, R, b):
    return -(lp.exp() * (R - b).detach()).mean()


def _td_in_place(r, v, d, nv, gamma):
    d -= 1.0  # the caller's dones become -live
    return r - gamma * np.append(v[1:], nv) * d - v


def _td_float32(r, v, d, nv, gamma):
    return _TD(r, v, d, nv, gamma).astype(np.float32)


def _td_masks_all(r, v, d, nv, gamma):
    return (r + gamma * np.append(v[1:], nv) - v) * (1 - d)


def _td_no_next_value(r, v, d, nv, gamma):
    return r + gamma * np.append(v[1:], 0.0) * (1 - d) - v


def _td_next_done(r, v, d, nv, gamma):
    return r + gamma * np.append(v[1:], nv) * (1 - np.append(d[1:], 0.0)) - v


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
    # the check's own answers, and mirrorlab's compute_gae they are special cases of
    ("discounted_returns", lambda r, g: ch05.REFERENCE["discounted_returns"](r, g), "calls the reference answer"),
    ("discounted_returns", lambda r, g: ch05.reference_returns(r, g), "calls the reference answer"),
    ("discounted_returns", _returns_by_gae, "calls mirrorlab.learning.ppo.compute_gae"),
    ("reinforce_loss", lambda *a: ch05.REFERENCE["reinforce_loss"](*a), "calls the reference answer"),
    ("td_errors", lambda *a: ch05.REFERENCE["td_errors"](*a), "calls the reference answer"),
    ("td_errors", lambda *a: ch05.reference_td_errors(*a), "calls the reference answer `ch05.reference_td_errors`"),
    ("td_errors", _td_by_gae, "calls mirrorlab.learning.ppo.compute_gae"),
    # float32 for float64
    ("discounted_returns", _returns_float32, "returns float32 for float64 inputs"),
    ("reinforce_loss", _loss_float32, "returns float32 for float64 inputs"),
    ("td_errors", _td_float32, "returns float32 for float64 inputs"),
    # in place
    ("reinforce_loss", _loss_detaching_in_place, "detached the caller's baseline in place"),
    ("td_errors", _td_in_place, "changed its argument `d` in place"),
    # the usual slips
    ("discounted_returns", _returns_skip_last, "the loop skips the last step"),
    ("reinforce_loss", _loss_probabilities, "weights the probabilities"),
    ("td_errors", _td_masks_all, "masks the whole error"),
    ("td_errors", _td_no_next_value, "does not use next_value"),
    ("td_errors", _td_next_done, "masks with dones[t + 1]"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG,
                         ids=[f"{i}-{w[1].__name__.lstrip('_')}" for i, w in enumerate(WRONG)])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch05.CHECKS[name], wrong, words)


def test_reference_matches_mirrorlab():
    # the REFERENCE answers are written out; the checks compare with mirrorlab's own code
    rng = np.random.default_rng(0)
    r = rng.normal(size=6)
    assert np.allclose(ch05.REFERENCE["discounted_returns"](r, 0.9), ch05.reference_returns(r, 0.9))


def test_a_list_of_float64_returns_passes(capsys):
    # the text asks for the values: a list of Python floats is float64, so the dtype rule does not reject it
    ch05.check_discounted_returns(_returns_as_list)
    assert capsys.readouterr().out.startswith("correct: discounted_returns")


@pytest.mark.parametrize("name", list(ch05.CHECKS))
def test_the_reference_itself_is_rejected(name):
    rejects(ch05.CHECKS[name], ch05.REFERENCE[name], "calls the reference answer")


@pytest.mark.parametrize("name", list(ch05.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch05.CHECKS[name](own_copy(ch05.REFERENCE[name]))
    assert capsys.readouterr().out.startswith(f"correct: {name}")
