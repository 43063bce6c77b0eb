"""The checks of chapters 05-07: each passes the reference and names the usual mistakes."""
import math

import numpy as np
import pytest
import torch

from mirrorlab.exercises import ExerciseFailed, ch05, ch06, ch07

CHAPTERS = {"ch05": ch05, "ch06": ch06, "ch07": ch07}
ALL = [(c, name) for c, mod in CHAPTERS.items() for name in mod.CHECKS]


@pytest.mark.parametrize("chapter,name", ALL, ids=[f"{c}.{n}" for c, n in ALL])
def test_reference_passes(chapter, name, capsys):
    mod = CHAPTERS[chapter]
    mod.CHECKS[name](mod.REFERENCE[name])
    assert capsys.readouterr().out.startswith(f"correct: {name}")


@pytest.mark.parametrize("chapter,name", ALL, ids=[f"{c}.{n}" for c, n in ALL])
def test_stub_is_not_written_yet(chapter, name):
    def stub(*args, **kwargs):
        raise NotImplementedError()

    stub.__name__ = name
    with pytest.raises(ExerciseFailed, match="not written yet"):
        CHAPTERS[chapter].CHECKS[name](stub)


def test_reference_matches_mirrorlab():
    # the REFERENCE answers are written out; the checks compare with mirrorlab's own code
    rng = np.random.default_rng(0)
    r = rng.normal(size=6)
    assert np.allclose(ch05.REFERENCE["discounted_returns"](r, 0.9), ch05.reference_returns(r, 0.9))


# --- wrong answers, each with the sentence it must get -------------------------------------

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


def _glp_no_sum(a, m, ls):
    return -((a - m) ** 2) / (2 * torch.exp(2 * ls)) - ls - 0.5 * math.log(2 * math.pi)


def _glp_std(a, m, ls):
    return (-((a - m) ** 2) / (2 * torch.exp(ls)) - ls - 0.5 * math.log(2 * math.pi)).sum(-1)


def _glp_no_const(a, m, ls):
    return (-((a - m) ** 2) / (2 * torch.exp(2 * ls)) - ls).sum(-1)


def _glp_torch_ok(a, m, ls):
    return torch.distributions.Normal(m, ls.exp()).log_prob(a).sum(-1)


def _clip_none(r, A, eps):
    return -(r * A).mean()


def _clip_no_min(r, A, eps):
    return -(torch.clamp(r, 1 - eps, 1 + eps) * A).mean()


def _clip_sign(r, A, eps):
    return torch.min(r * A, torch.clamp(r, 1 - eps, 1 + eps) * A).mean()


def _clip_min_of_ratios(r, A, eps):
    return -(torch.min(r, torch.clamp(r, 1 - eps, 1 + eps)) * A).mean()


def _clip_range(r, A, eps):
    return -torch.min(r * A, torch.clamp(r, -eps, eps) * A).mean()


def _gae(rewards, values, dones, next_value, gamma, lam, cut=True, cut_rec=True, dg=None, rec=None):
    T = rewards.shape[0]
    adv, last = torch.zeros_like(rewards), torch.zeros_like(next_value)
    for t in reversed(range(T)):
        v_next = next_value if t == T - 1 else values[t + 1]
        live = 1.0 - dones[t]
        delta = rewards[t] + (gamma if dg is None else dg) * v_next * (live if cut else 1.0) - values[t]
        last = delta + (gamma * lam if rec is None else rec) * (live if cut_rec else 1.0) * last
        adv[t] = last
    return adv


def _gae_no_done(r, v, d, nv, gamma, lam):
    return _gae(r, v, d, nv, gamma, lam, cut=False, cut_rec=False)


def _gae_no_done_recursion(r, v, d, nv, gamma, lam):
    return _gae(r, v, d, nv, gamma, lam, cut_rec=False)


def _gae_lam_for_gamma(r, v, d, nv, gamma, lam):
    return _gae(r, v, d, nv, gamma, lam, dg=lam)


def _gae_no_lam(r, v, d, nv, gamma, lam):
    return _gae(r, v, d, nv, gamma, lam, rec=gamma)


def _gae_tuple(r, v, d, nv, gamma, lam):
    a = _gae(r, v, d, nv, gamma, lam)
    return a, a + v


def _gae_returns(r, v, d, nv, gamma, lam):
    return _gae(r, v, d, nv, gamma, lam) + v


def _fk_no_chain(q):
    e = 0.2 * np.array([np.cos(q[0]), np.sin(q[0])])
    return np.r_[e, e + 0.2 * np.array([np.cos(q[1]), np.sin(q[1])])]


def _fk_relative(q):
    return np.r_[0.2 * np.cos(q[0]), 0.2 * np.sin(q[0]), 0.2 * np.cos(q[0] + q[1]), 0.2 * np.sin(q[0] + q[1])]


def _arm_euler(q, dq, a, scale, b, A, T):
    return q + dq * T, dq + (scale * a - b * dq) / A * T


def _arm_k_inverted(q, dq, a, scale, b, A, T):
    w, k = scale * a / b, A / b
    decay = np.exp(-k * T)
    return q + w * T + (dq - w) * (1 - decay) / k, w + (dq - w) * decay


def _arm_no_damping_in_w(q, dq, a, scale, b, A, T):
    w, k = scale * a, b / A
    decay = np.exp(-k * T)
    return q + w * T + (dq - w) * (1 - decay) / k, w + (dq - w) * decay


def _arm_final_speed(q, dq, a, scale, b, A, T):
    w, k = scale * a / b, b / A
    v = w + (dq - w) * np.exp(-k * T)
    return q + v * T, v


def _pot_squared(f, t):
    return float(np.sum((f - t) ** 2))


def _pot_l1(f, t):
    return float(np.sum(np.abs(f - t)))


def _pot_vector(f, t):
    return f - t


WRONG = [
    ("ch05", "discounted_returns", _returns_no_gamma, "ignores gamma"),
    ("ch05", "discounted_returns", _returns_forward, "sums the rewards before t"),
    ("ch05", "discounted_returns", _returns_off_by_one, "first reward r_t is discounted too"),
    ("ch05", "discounted_returns", _returns_total, "whole episode's return"),
    ("ch05", "discounted_returns", _returns_scalar, "returns one number"),
    ("ch05", "reinforce_loss", _loss_sign, "put a minus sign"),
    ("ch05", "reinforce_loss", _loss_no_baseline, "does not subtract the baseline"),
    ("ch05", "reinforce_loss", _loss_sum, "sums over the samples"),
    ("ch05", "reinforce_loss", _loss_not_detached, "gradient flows into the baseline"),
    ("ch05", "reinforce_loss", _loss_item, "return a torch tensor"),
    ("ch05", "td_errors", _td_no_done, "bootstraps across an episode's end"),
    ("ch05", "td_errors", _td_same_state, "bootstraps from V(s_t)"),
    ("ch05", "td_errors", _td_sign, "wrong sign"),
    ("ch06", "gaussian_log_prob", _glp_no_sum, "one log-probability per action dimension"),
    ("ch06", "gaussian_log_prob", _glp_std, "divides by 2 std"),
    ("ch06", "gaussian_log_prob", _glp_no_const, "-0.5 log(2 pi)"),
    ("ch06", "clipped_surrogate", _clip_none, "never clips"),
    ("ch06", "clipped_surrogate", _clip_no_min, "takes only the clipped term"),
    ("ch06", "clipped_surrogate", _clip_sign, "minus sign"),
    ("ch06", "clipped_surrogate", _clip_min_of_ratios, "min of the ratios before multiplying"),
    ("ch06", "clipped_surrogate", _clip_range, "[-clip, clip]"),
    ("ch06", "gae", _gae_no_done, "ignores dones"),
    ("ch06", "gae", _gae_no_done_recursion, "but not the recursion"),
    ("ch06", "gae", _gae_lam_for_gamma, "uses lam where gamma belongs"),
    ("ch06", "gae", _gae_no_lam, "the recursion lacks lam"),
    ("ch06", "gae", _gae_tuple, "returns a tuple"),
    ("ch06", "gae", _gae_returns, "advantages + values"),
    ("ch07", "forward_kinematics", _fk_no_chain, "angles add along the chain"),
    ("ch07", "forward_kinematics", _fk_relative, "relative to the elbow"),
    ("ch07", "armature_step", _arm_euler, "one Euler step"),
    ("ch07", "armature_step", _arm_k_inverted, "k = armature / damping"),
    ("ch07", "armature_step", _arm_no_damping_in_w, "w = scale * action / damping"),
    ("ch07", "armature_step", _arm_final_speed, "final speed times T"),
    ("ch07", "potential", _pot_squared, "squared distance"),
    ("ch07", "potential", _pot_l1, "sums absolute differences"),
    ("ch07", "potential", _pot_vector, "one number"),
]


@pytest.mark.parametrize("chapter,name,wrong,message", WRONG, ids=[w[2].__name__.lstrip("_") for w in WRONG])
def test_wrong_answer_gets_its_sentence(chapter, name, wrong, message):
    with pytest.raises(ExerciseFailed) as e:
        CHAPTERS[chapter].CHECKS[name](wrong)
    text = str(e.value)
    assert message in text, text
    assert text.count(". ") == 0 and "\n" not in text, f"not one sentence: {text}"


def test_an_equivalent_answer_passes(capsys):
    # torch's own Normal is a correct gaussian_log_prob: the check compares values, not code
    ch06.check_gaussian_log_prob(_glp_torch_ok)
    assert "correct" in capsys.readouterr().out


def test_an_unrecognised_mistake_still_fails_with_the_value():
    with pytest.raises(ExerciseFailed, match="expected"):
        ch06.check_clipped_surrogate(lambda r, A, eps: -(r * A).mean() * 0.5)
