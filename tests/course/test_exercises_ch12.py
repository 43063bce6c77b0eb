"""Chapter 12's checks: Pepper's command and the mean that is zero at the target."""
import numpy as np
import pytest

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch12
from mirrorlab.learning import zero_at_target
from mirrorlab.learning.zero_at_target import ZeroAtTargetPolicy


def _command_in_place(c, a, lo, hi, v, f):
    c += np.clip(0.05 * (hi - lo) * a, -0.1 * v * f, 0.1 * v * f)
    return np.clip(c, lo, hi)


def _zero_by_overwriting(net, obs):
    mean = net(obs)[0]
    obs["target_state"] = obs["state"][:, :12]  # the still observation, made in the learner's own obs
    return mean - net(obs)[0]


def _zero_by_wrapping(net, obs):
    policy = ZeroAtTargetPolicy(net, 12, std=0.1, learned_std=False)
    return policy(obs)[0]


class _Wrapped(ZeroAtTargetPolicy):
    pass


WRONG = [
    ("zero_at_target_mean", _zero_by_wrapping,
     "calls the reference answer `mirrorlab.learning.zero_at_target.ZeroAtTargetPolicy`"),
    ("zero_at_target_mean", lambda net, obs: _Wrapped(net, 12, std=0.1, learned_std=False)(obs)[0],
     "calls the reference answer `mirrorlab.learning.zero_at_target.ZeroAtTargetPolicy`"),
    ("zero_at_target_mean", lambda net, obs: ch12.reference_zero_at_target_mean(net, obs), "calls the reference answer"),
    ("zero_at_target_mean", lambda net, obs: ch12.REFERENCE["zero_at_target_mean"](net, obs),
     "calls the reference answer"),
    ("next_command", lambda *a: ch12.reference_next_command(*a), "calls the reference answer"),
    ("zero_at_target_mean", lambda net, obs: net(obs)[0] - net(getattr(zero_at_target, "at_target")(obs))[0],
     "calls the reference answer `mirrorlab.learning.zero_at_target.at_target`"),
    ("next_command", lambda c, a, lo, hi, v, f: np.clip(c + np.clip(0.05 * (hi - lo) * a, -0.1 * v * f, 0.1 * v * f),
                                                        lo, hi).astype(np.float32),
     "returns float32 for float64 inputs: keep the input's dtype"),
    ("next_command", lambda c, a, lo, hi, v, f: np.clip(c + 0.05 * (hi - lo) * a, lo, hi), "10 % of max speed cannot move"),
    ("next_command", lambda c, a, lo, hi, v, f: c + np.clip(0.05 * (hi - lo) * a, -0.1 * v * f, 0.1 * v * f),
     "inside the joint limits"),
    ("next_command", lambda c, a, lo, hi, v, f: np.clip(c + np.clip(0.05 * (hi - lo) * a, -v * f, v * f), lo, hi),
     "at 10 % of max speed"),
    ("next_command", _command_in_place, "changed its argument `c` in place"),
    ("zero_at_target_mean", lambda net, obs: net(obs)[0], "returns the network's mean as it is"),
    ("zero_at_target_mean", lambda net, obs: net(obs)[0] - net({**obs, "target_state": 0 * obs["target_state"]})[0],
     "not zero"),
    ("zero_at_target_mean", lambda net, obs: net({**obs, "target_state": obs["state"][:, :12]})[0] - net(obs)[0],
     "the sign is flipped"),
    ("zero_at_target_mean", _zero_by_overwriting, "changed its argument `obs` in place"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{n}-{w[:28]}" for n, _, w in WRONG])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch12.CHECKS[name], wrong, words, name)


@pytest.mark.parametrize("name", list(ch12.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch12.CHECKS[name](own_copy(ch12.REFERENCE[name]))  # the reference itself is rejected
    assert capsys.readouterr().out.startswith(f"correct: {name}")
