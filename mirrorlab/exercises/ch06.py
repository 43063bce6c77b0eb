"""Checks for chapter 06, Proximal Policy Optimization (thesis 2.6.4, 3.1).

Each ``check_NAME(fn)`` calls the learner's ``fn`` on a few inputs, compares it
with the function of ``mirrorlab.ppo`` that PPO trains with, recognises the
usual mistakes, and prints "correct: ..." or raises
:class:`~mirrorlab.exercises.ExerciseFailed`.

| exercise | the learner writes | reference |
|---|---|---|
| ``gaussian_log_prob(actions, mean, log_std)`` | log N(a; mean, exp(log_std)) summed over action dimensions | ``mirrorlab.ppo.gaussian_log_prob`` |
| ``clipped_surrogate(ratio, advantages, clip)`` | -mean(min(r A, clip(r, 1 - eps, 1 + eps) A)) | ``mirrorlab.ppo.clipped_surrogate`` |
| ``gae(rewards, values, dones, next_value, gamma, lam)`` | the advantages (T, N) of GAE(gamma, lambda) | ``mirrorlab.ppo.compute_gae`` |

``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import math

import torch

from mirrorlab import ppo
from mirrorlab.exercises import call, expect_answer, fail, passed


# --- the Gaussian policy's log-probability -------------------------------------

def check_gaussian_log_prob(gaussian_log_prob) -> None:
    """``gaussian_log_prob(actions, mean, log_std)``: actions, mean (B, A), log_std (A,) -> (B,)."""
    g = torch.Generator().manual_seed(3)
    for B, A in [(5, 2), (4, 3)]:
        actions = torch.randn(B, A, generator=g, dtype=torch.float64)
        mean = torch.randn(B, A, generator=g, dtype=torch.float64) * 0.5
        log_std = (torch.rand(A, generator=g, dtype=torch.float64) * 1.5 - 1.2).requires_grad_(True)
        got = call(gaussian_log_prob, actions, mean, log_std, name="gaussian_log_prob")
        if isinstance(got, torch.Tensor) and tuple(got.shape) == (B, A):
            fail("gaussian_log_prob returns one log-probability per action dimension, shape (B, A): sum over the "
                 "last axis (the dimensions are independent, so their log-probabilities add)")
        if isinstance(got, torch.Tensor) and got.numel() == 1:
            fail("gaussian_log_prob sums over the batch too: return one log-probability per sample, shape (B,)")
        ls = log_std.detach()
        std, var = ls.exp(), (2 * ls).exp()
        z2 = (actions - mean) ** 2
        const = 0.5 * math.log(2 * math.pi)
        want = ppo.gaussian_log_prob(actions, mean, ls)
        expect_answer(got, want, "gaussian_log_prob", [
            ((-z2 / (2 * var) - ls - const).mean(-1), "gaussian_log_prob averages over the action dimensions: "
                                                      "sum them"),
            ((-z2 / (2 * std) - ls - const).sum(-1), "gaussian_log_prob divides by 2 std where the variance "
                                                     "belongs: -(a - mean)^2 / (2 std^2)"),
            ((-z2 / (2 * ls ** 2) - torch.log(ls.abs()) - const).sum(-1),
             "gaussian_log_prob treats log_std as the standard deviation: std = exp(log_std)"),
            ((-z2 / (2 * var) - const).sum(-1), "gaussian_log_prob leaves out -log_std, the normalisation that "
                                                "makes a wider Gaussian lower"),
            ((-z2 / (2 * var) - ls).sum(-1), "gaussian_log_prob leaves out the constant -0.5 log(2 pi) of each "
                                             "dimension"),
            ((-z2 / var - ls - const).sum(-1), "gaussian_log_prob forgets the 1/2 in -(a - mean)^2 / (2 std^2)"),
            (-want, "gaussian_log_prob has the wrong sign: a log-probability density is highest (least negative) "
                    "at the mean"),
            ((-z2 / (2 * var) - ls - const).sum(-1).exp(), "gaussian_log_prob returns the density itself: "
                                                           "return its logarithm"),
        ])
        if not (isinstance(got, torch.Tensor) and got.requires_grad):
            fail("no gradient reaches log_std: compute with torch operations on the tensors you are given "
                 "(PPO learns log_std through this function)")
    passed("gaussian_log_prob", "agrees with mirrorlab.ppo.gaussian_log_prob")


# --- the clipped surrogate ------------------------------------------------------

def check_clipped_surrogate(clipped_surrogate) -> None:
    """``clipped_surrogate(ratio, advantages, clip)``: (B,) tensors and a float -> the scalar loss."""
    ratios = torch.tensor([0.5, 0.7, 0.85, 1.0, 1.1, 1.3, 1.6], dtype=torch.float64)
    cases = [
        (ratios, torch.tensor([1.0, -1.0, 2.0, 0.5, -0.5, 1.5, -2.0], dtype=torch.float64), 0.2),
        (ratios, torch.tensor([-1.0, 1.0, -2.0, -0.5, 0.5, -1.5, 2.0], dtype=torch.float64), 0.1),
        (ratios.flip(0), torch.tensor([0.3, 1.2, -0.7, 0.9, -1.1, 2.0, 0.4], dtype=torch.float64), 0.25),
    ]
    for ratio, adv, clip in cases:
        got = call(clipped_surrogate, ratio.clone(), adv.clone(), clip, name="clipped_surrogate")
        if isinstance(got, torch.Tensor) and got.numel() == len(ratio) and len(ratio) > 1:
            fail("clipped_surrogate returns one value per sample: average them to one number (the loss)")
        want = ppo.clipped_surrogate(ratio, adv, clip)
        lo, hi = 1.0 - clip, 1.0 + clip
        clipped = torch.clamp(ratio, lo, hi)
        expect_answer(got, want, f"clipped_surrogate(clip={clip})", [
            (-(ratio * adv).mean(), "clipped_surrogate never clips: the second term uses the ratio clamped to "
                                    "[1 - clip, 1 + clip]"),
            (-(clipped * adv).mean(), "clipped_surrogate takes only the clipped term: the min with the unclipped "
                                      "r A is what keeps the objective pessimistic"),
            (-torch.max(ratio * adv, clipped * adv).mean(), "clipped_surrogate takes the max of the two terms "
                                                            "where PPO takes the min"),
            (torch.min(ratio * adv, clipped * adv).mean(), "clipped_surrogate returns the objective, not the "
                                                           "loss: put a minus sign in front, the optimiser "
                                                           "minimises"),
            (-torch.min(ratio * adv, torch.clamp(ratio, -clip, clip) * adv).mean(),
             "clipped_surrogate clamps the ratio to [-clip, clip]: the range is [1 - clip, 1 + clip], around 1"),
            (-torch.min(ratio * adv, ratio * torch.clamp(adv, lo, hi)).mean(),
             "clipped_surrogate clips the advantages: it is the ratio that is clipped"),
            (-(torch.min(ratio, clipped) * adv).mean(), "clipped_surrogate takes the min of the ratios before "
                                                        "multiplying: take the min of the products r A and "
                                                        "clip(r) A (for A < 0 the order flips)"),
            (-torch.min(ratio * adv, clipped * adv).sum(), "clipped_surrogate sums over the samples: take the mean"),
        ])
    # the gradient: zero where the clipped term is the smaller one, so a ratio far outside stops moving
    ratio = torch.tensor([0.5, 1.05, 1.5, 0.5, 0.95, 1.5], dtype=torch.float64, requires_grad=True)
    adv = torch.tensor([1.0, 1.0, 1.0, -1.0, -1.0, -1.0], dtype=torch.float64)
    got = call(clipped_surrogate, ratio, adv, 0.2, name="clipped_surrogate")
    if not (isinstance(got, torch.Tensor) and got.requires_grad):
        fail("no gradient reaches the ratio: compute the loss with torch operations on the ratio tensor "
             "(no .item(), numpy or .detach())")
    got.backward()
    want = torch.tensor([-1.0, -1.0, 0.0, 0.0, 1.0, 1.0], dtype=torch.float64) / 6
    expect_answer(ratio.grad, want, "the gradient of clipped_surrogate with respect to the ratio")
    passed("clipped_surrogate", "agrees with mirrorlab.ppo.clipped_surrogate, value and gradient")


# --- generalised advantage estimation ------------------------------------------------

def _gae_variant(rewards, values, dones, next_value, gamma, lam, *, delta_gamma=None, rec_factor=None,
                 cut_delta=True, cut_rec=True, use_next=True, forward=False):
    """GAE with one thing changed, to recognise a mistake (the arguments say which)."""
    T = rewards.shape[0]
    delta_gamma = gamma if delta_gamma is None else delta_gamma
    rec_factor = gamma * lam if rec_factor is None else rec_factor
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(next_value)
    order = range(T) if forward else reversed(range(T))
    for t in order:
        v_next = (next_value if use_next else torch.zeros_like(next_value)) if t == T - 1 else values[t + 1]
        live = 1.0 - dones[t]
        delta = rewards[t] + delta_gamma * v_next * (live if cut_delta else 1.0) - values[t]
        last = delta + rec_factor * (live if cut_rec else 1.0) * last
        adv[t] = last
    return adv


def check_gae(gae) -> None:
    """``gae(rewards, values, dones, next_value, gamma, lam)``: (T, N) tensors, next_value (N,) -> advantages (T, N)."""
    g = torch.Generator().manual_seed(13)
    cases = []
    for T, N, gamma, lam in [(6, 3, 0.99, 0.95), (7, 2, 0.9, 0.5), (5, 4, 0.8, 0.3)]:
        rewards = torch.randn(T, N, generator=g, dtype=torch.float64)
        values = torch.randn(T, N, generator=g, dtype=torch.float64)
        dones = (torch.rand(T, N, generator=g) < 0.3).double()
        dones[T // 2, 0] = 1.0  # every case ends an episode mid-rollout
        dones[1, -1] = 0.0
        next_value = torch.randn(N, generator=g, dtype=torch.float64)
        cases.append((rewards, values, dones, next_value, gamma, lam))
    for rewards, values, dones, next_value, gamma, lam in cases:
        got = call(gae, rewards.clone(), values.clone(), dones.clone(), next_value.clone(), gamma, lam, name="gae")
        if isinstance(got, tuple):
            fail("gae returns a tuple: return only the advantages, a (T, N) tensor (the returns are "
                 "advantages + values)")
        want, returns = ppo.compute_gae(rewards, values, dones, next_value, gamma, lam)
        args = (rewards, values, dones, next_value, gamma, lam)
        expect_answer(got, want, f"gae(gamma={gamma}, lam={lam})", [
            (_gae_variant(*args, cut_delta=False, cut_rec=False),
             "gae ignores dones: an episode's end must cut both the bootstrap gamma * V_{t+1} and the recursion "
             "gamma * lam * A_{t+1}, multiply each by (1 - done_t)"),
            (_gae_variant(*args, cut_rec=False),
             "gae cuts the bootstrap at an episode's end but not the recursion: multiply gamma * lam * A_{t+1} by "
             "(1 - done_t) too, the next episode's advantages are not this one's"),
            (_gae_variant(*args, cut_delta=False),
             "gae cuts the recursion at an episode's end but still bootstraps from the next episode's first state: "
             "multiply gamma * V_{t+1} by (1 - done_t) too"),
            (_gae_variant(*args, delta_gamma=lam),
             "gae uses lam where gamma belongs: delta_t = r_t + gamma * V_{t+1} * (1 - done_t) - V_t"),
            (_gae_variant(*args, delta_gamma=lam, rec_factor=gamma * lam),
             "gae uses lam where gamma belongs: delta_t = r_t + gamma * V_{t+1} * (1 - done_t) - V_t"),
            (_gae_variant(*args, delta_gamma=gamma * lam),
             "gae discounts the bootstrap by gamma * lam: delta_t = r_t + gamma * V_{t+1} * (1 - done_t) - V_t "
             "has gamma alone"),
            (_gae_variant(*args, rec_factor=gamma), "the recursion lacks lam: "
                                                    "A_t = delta_t + gamma * lam * (1 - done_t) * A_{t+1}"),
            (_gae_variant(*args, rec_factor=lam), "the recursion lacks gamma: "
                                                  "A_t = delta_t + gamma * lam * (1 - done_t) * A_{t+1}"),
            (_gae_variant(*args, use_next=False), "gae does not bootstrap from next_value after the last step: "
                                                  "V_T is next_value, not 0"),
            (_gae_variant(*args, forward=True), "gae runs forward in time: A_t sums the deltas from t on, so "
                                                "loop t from T - 1 down to 0"),
            (_gae_variant(*args, rec_factor=0.0), "gae returns the one-step deltas: add "
                                                  "gamma * lam * (1 - done_t) * A_{t+1}"),
            (returns, "gae returns advantages + values (the returns): return the advantages"),
        ])
    passed("gae", "agrees with mirrorlab.ppo.compute_gae")


def _reference_gae(rewards, values, dones, next_value, gamma, lam):
    T = rewards.shape[0]
    advantages = torch.zeros_like(rewards)
    last = torch.zeros_like(next_value)
    for t in reversed(range(T)):
        v_next = next_value if t == T - 1 else values[t + 1]
        live = 1.0 - dones[t]
        last = rewards[t] + gamma * v_next * live - values[t] + gamma * lam * live * last
        advantages[t] = last
    return advantages


REFERENCE = {
    "gaussian_log_prob": lambda actions, mean, log_std: (
        -((actions - mean) ** 2) / (2 * torch.exp(2 * log_std)) - log_std - 0.5 * math.log(2 * math.pi)).sum(-1),
    "clipped_surrogate": lambda ratio, advantages, clip: -torch.min(
        ratio * advantages, torch.clamp(ratio, 1 - clip, 1 + clip) * advantages).mean(),
    "gae": _reference_gae,
}
"""exercise name -> a correct answer"""

CHECKS = {"gaussian_log_prob": check_gaussian_log_prob, "clipped_surrogate": check_clipped_surrogate,
          "gae": check_gae}
"""exercise name -> its check"""
