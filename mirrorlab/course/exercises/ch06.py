"""Checks for chapter 06, Proximal Policy Optimization (thesis 2.6.4, 3.1).

Each ``check_NAME(fn)`` calls the learner's ``fn`` on a few inputs, compares it
with the function of ``mirrorlab.learning.ppo`` that PPO trains with, recognises the
usual mistakes, and prints "correct: ..." or raises
:class:`~mirrorlab.course.exercises.ExerciseFailed`.

| exercise | the learner writes | reference |
|---|---|---|
| ``gaussian_log_prob(actions, mean, log_std)`` | log N(a; mean, exp(log_std)) summed over action dimensions | ``mirrorlab.learning.ppo.gaussian_log_prob`` |
| ``gae(rewards, values, dones, next_value, gamma, lam)`` | the advantages (T, N) of GAE(gamma, lambda) | ``mirrorlab.learning.ppo.compute_gae`` |
| ``ppo_update(policy, optimizer, batch, epochs, minibatch_size, clip, value_coef, max_grad_norm, generator)`` | the minibatch loop and the clipped loss of one update | ``PPO.update`` (the ``thesis`` preset's options) |

The answers may not call the reference they are compared with (``mirrorlab.learning.ppo``'s
function, or ``clipped_surrogate`` inside the update), nor change their inputs in place.

``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import copy
import math
import types

import torch

from torch import nn

from mirrorlab.learning import ppo
from mirrorlab.course.exercises import Rules, call, expect_answer, expect_same_dtype, fail, is_close, passed
from mirrorlab.learning.networks import CoordinationNet

LOG_PROB_RULES = Rules(forbidden_objects=((ppo.gaussian_log_prob, "write the log-density with torch operations"),))
GAE_RULES = Rules(forbidden_objects=((ppo.compute_gae, "write the backward recursion yourself"),))
UPDATE_RULES = Rules(forbidden_objects=((ppo.clipped_surrogate, "write the clipped loss inside the update"),
                                        (ppo.PPO.update, "write the minibatch loop yourself")),
                     keep=("batch",))


# --- the Gaussian policy's log-probability -------------------------------------

def check_gaussian_log_prob(gaussian_log_prob) -> None:
    """``gaussian_log_prob(actions, mean, log_std)``: actions, mean (B, A), log_std (A,) -> (B,)."""
    g = torch.Generator().manual_seed(3)
    for B, A in [(5, 2), (4, 3)]:
        actions = torch.randn(B, A, generator=g, dtype=torch.float64)
        mean = torch.randn(B, A, generator=g, dtype=torch.float64) * 0.5
        log_std = (torch.rand(A, generator=g, dtype=torch.float64) * 1.5 - 1.2).requires_grad_(True)
        got = call(gaussian_log_prob, actions, mean, log_std, name="gaussian_log_prob", rules=LOG_PROB_RULES,
                   references=_references("gaussian_log_prob"))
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
        expect_same_dtype(got, actions, "gaussian_log_prob")
        if not (isinstance(got, torch.Tensor) and got.requires_grad):
            fail("no gradient reaches log_std: compute with torch operations on the tensors you are given "
                 "(PPO learns log_std through this function)")
    passed("gaussian_log_prob", "agrees with mirrorlab.learning.ppo.gaussian_log_prob")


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
        got = call(gae, rewards.clone(), values.clone(), dones.clone(), next_value.clone(), gamma, lam, name="gae",
                   rules=GAE_RULES, references=_references("gae"))
        if isinstance(got, tuple):
            fail("gae returns a tuple: return only the advantages, a (T, N) tensor (the returns are "
                 "advantages + values)")
        expect_same_dtype(got, rewards, "gae")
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
    passed("gae", "agrees with mirrorlab.learning.ppo.compute_gae")


# --- one update: the minibatch loop and the clipped loss --------------------------------------

def reference_update(policy, optimizer, batch, epochs, minibatch_size, clip, value_coef, max_grad_norm, generator,
                     *, clipping="min", sign=-1.0, reduce="mean", norm_adv="minibatch", grad_clip=True,
                     shuffle="epoch", zero_grad=True, use_value_coef=True, ratio_sign=1.0, report="policy",
                     value_sign=1.0, detach_new=False, unbiased=True, fixed_value_coef=None):
    """``PPO.update`` with the ``thesis`` preset's options (no teacher, no value clipping, no
    entropy), on a flat batch; the keyword options are the ways to get it wrong."""
    B = batch["actions"].shape[0]
    losses = []
    all_adv = batch["advantages"]
    if norm_adv == "batch":
        all_adv = (all_adv - all_adv.mean()) / (all_adv.std(correction=int(unbiased)) + 1e-8)
    order = torch.randperm(B, generator=generator) if shuffle == "once" else None
    for _ in range(epochs):
        if shuffle == "epoch":
            order = torch.randperm(B, generator=generator)
        for start in range(0, B, minibatch_size):
            mb = order[start:start + minibatch_size]
            mean, value = policy({k: v[mb] for k, v in batch["obs"].items()})
            log_prob = ppo.gaussian_log_prob(batch["actions"][mb], mean, policy.log_std)
            if detach_new:
                log_prob = log_prob.detach()
            ratio = torch.exp(ratio_sign * (log_prob - batch["log_probs"][mb]))
            adv = all_adv[mb]
            if norm_adv == "minibatch":
                adv = (adv - adv.mean()) / (adv.std(correction=int(unbiased)) + 1e-8)
            low, high = (1.0 - clip, 1.0 + clip) if clipping != "range" else (-clip, clip)
            clipped = torch.clamp(ratio, low, high) * adv
            per_sample = {"min": torch.min(ratio * adv, clipped), "range": torch.min(ratio * adv, clipped),
                          "none": ratio * adv, "clipped": clipped, "max": torch.max(ratio * adv, clipped),
                          "ratios": torch.min(ratio, torch.clamp(ratio, low, high)) * adv}[clipping]
            policy_loss = sign * (per_sample.mean() if reduce == "mean" else per_sample.sum())
            value_loss = value_sign * ((value - batch["returns"][mb]) ** 2).mean()
            coef = fixed_value_coef if fixed_value_coef is not None else (value_coef if use_value_coef else 1.0)
            loss = policy_loss + coef * value_loss
            if zero_grad:
                optimizer.zero_grad()
            loss.backward()
            if grad_clip:
                nn.utils.clip_grad_norm_(policy.parameters(), max_grad_norm)
            optimizer.step()
            losses.append((policy_loss if report == "policy" else loss).item())
    return losses


_UPDATE_MISTAKES = [
    (dict(clipping="none"), "the update never clips: the second term uses the ratio clamped to [1 - clip, 1 + clip]"),
    (dict(clipping="clipped"), "the update takes only the clipped term: the min with the unclipped r A is what keeps "
                               "the objective pessimistic"),
    (dict(clipping="max"), "the update takes the max of the two terms where PPO takes the min"),
    (dict(sign=1.0), "the policy loss is the objective, not the loss: put a minus sign in front, the optimiser "
                     "minimises"),
    (dict(clipping="range"), "the ratio is clamped to [-clip, clip]: the range is [1 - clip, 1 + clip], around 1"),
    (dict(clipping="ratios"), "the update takes the min of the ratios before multiplying: take the min of the "
                              "products r A and clip(r) A (for A < 0 the order flips)"),
    (dict(reduce="sum"), "the policy loss sums over the minibatch: take the mean"),
    (dict(ratio_sign=-1.0), "the ratio is inverted: r = pi_new / pi_old = exp(new log-prob - stored log-prob)"),
    (dict(norm_adv="none"), "the advantages are not normalised: in each minibatch use (adv - adv.mean()) / "
                            "(adv.std() + 1e-8), as PPO.update does (norm_adv)"),
    (dict(norm_adv="batch"), "the advantages are normalised over the whole batch: normalise each minibatch's own, "
                             "as PPO.update does (norm_adv)"),
    (dict(grad_clip=False), "the gradient norm is not clipped: call nn.utils.clip_grad_norm_(policy.parameters(), "
                            "max_grad_norm) between backward and step"),
    (dict(shuffle="once"), "every epoch visits the minibatches in the same order: draw a new "
                           "torch.randperm(B, generator=generator) at the start of each epoch"),
    (dict(shuffle="once", norm_adv="batch"), "the advantages are normalised over the whole batch and every epoch "
                                             "uses the same order: normalise per minibatch, and shuffle each epoch"),
    (dict(zero_grad=False), "the gradients of earlier minibatches add up: call optimizer.zero_grad() before each "
                            "backward"),
    (dict(use_value_coef=False), "the value loss is not weighted: the loss is policy loss + value_coef * value loss"),
    (dict(value_sign=-1.0), "the value loss has the wrong sign: add + value_coef * ((value - returns) ** 2).mean(), "
                            "the optimiser minimises the critic's error"),
    (dict(detach_new=True), "the new log-probability is detached, so no gradient reaches the policy through the "
                            "ratio: compute it from the policy's mean and log_std without .detach() or no_grad"),
    (dict(detach_new=True, value_sign=-1.0), "the new log-probability is detached and the value loss has the "
                                             "wrong sign: keep the ratio's gradient, add + value_coef * value loss"),
    (dict(fixed_value_coef=0.5), "the value loss is weighted by 0.5 where the argument value_coef belongs: use "
                                 "value_coef"),
    (dict(unbiased=False), "the advantages are normalised with std(unbiased=False): use adv.std(), the unbiased "
                           "standard deviation, as PPO.update does"),
    (dict(unbiased=False, norm_adv="batch"), "the advantages are normalised over the whole batch with "
                                             "std(unbiased=False): normalise each minibatch with adv.std()"),
    (dict(report="total"), "ppo_update returns the total loss of each minibatch: return the policy loss (the "
                           "clipped surrogate) alone"),
]


def _update_case():
    """A small modular policy and a fixed batch of 192 samples whose stored log-probs differ from
    the policy's (so that ratios leave [0.8, 1.2] from the first minibatch on)."""
    torch.manual_seed(6)
    policy = ppo.Policy(CoordinationNet(6, 4, 2, hidden=32), 2, std=math.exp(-0.6), learned_std=False)
    g = torch.Generator().manual_seed(6)
    B = 192
    obs = {"state": torch.randn(B, 6, generator=g), "target_state": torch.randn(B, 4, generator=g) * 0.2}
    with torch.no_grad():
        mean, value = policy(obs)
        actions = mean + policy.log_std.exp() * torch.randn(B, 2, generator=g)
        log_probs = ppo.gaussian_log_prob(actions, mean, policy.log_std) + 0.3 * torch.randn(B, generator=g)
    batch = {"obs": obs, "actions": actions, "log_probs": log_probs,
             "advantages": torch.randn(B, generator=g) * 2 + 0.5, "returns": value + torch.randn(B, generator=g)}
    settings = dict(epochs=3, minibatch_size=64, clip=0.2, value_coef=0.8, max_grad_norm=0.5)
    return policy, batch, settings


def _run_update(fn, policy, batch, settings, name=None, **options):
    mine = copy.deepcopy(policy)
    optimizer = torch.optim.Adam(mine.parameters(), lr=3e-3)
    generator = torch.Generator().manual_seed(7)
    args = (mine, optimizer, {**batch, "obs": dict(batch["obs"])}, settings["epochs"], settings["minibatch_size"],
            settings["clip"], settings["value_coef"], settings["max_grad_norm"], generator)
    if name is None:
        losses = fn(*args, **options)
    else:
        losses = call(fn, *args, name=name, rules=UPDATE_RULES, references=_references("ppo_update"))
    return losses, torch.cat([p.detach().reshape(-1) for p in mine.parameters()])


def check_ppo_update(ppo_update) -> None:
    """``ppo_update(policy, optimizer, batch, epochs, minibatch_size, clip, value_coef, max_grad_norm, generator)``
    -> the policy loss of every minibatch (a list of floats), the policy trained in place."""
    policy, batch, s = _update_case()
    want, want_params = _run_update(reference_update, policy, batch, s)
    got, got_params = _run_update(ppo_update, policy, batch, s, name="ppo_update")
    n = len(want)
    try:
        got = [float(x) for x in got]
    except (TypeError, ValueError):
        fail(f"ppo_update should return a list of floats, the policy loss of each minibatch, not a "
             f"{type(got).__name__}")
    if len(got) != n:
        fail(f"ppo_update returned {len(got)} losses: it makes one step per minibatch, epochs x ceil(B / "
             f"minibatch_size) = {s['epochs']} x {n // s['epochs']} = {n}")
    if is_close(got, want, rtol=1e-4, atol=1e-6) and is_close(got_params, want_params, rtol=1e-3, atol=1e-5):
        passed("ppo_update", f"{n} minibatch steps agree with PPO.update's loop, losses and weights")
        return
    for options, sentence in _UPDATE_MISTAKES:
        wrong, wrong_params = _run_update(reference_update, policy, batch, s, **options)
        if is_close(got, wrong, rtol=1e-4, atol=1e-6):
            fail(sentence)
    if is_close(got, want, rtol=1e-4, atol=1e-6):
        fail("ppo_update reports the right losses but leaves the policy's weights elsewhere than PPO.update: make "
             "one optimizer step per minibatch on the policy you are given")
    k = next(i for i, (a, b) in enumerate(zip(got, want)) if not is_close(a, b, rtol=1e-4, atol=1e-6))
    fail(f"the policy loss of minibatch {k + 1} (epoch {k // (n // s['epochs']) + 1}) is {got[k]:.6g}, expected "
         f"{want[k]:.6g}")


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


def _own_copy(fn, name):
    """``fn`` as a function object of its own: a correct answer that calls no reference."""
    copied = types.FunctionType(fn.__code__, fn.__globals__, name, fn.__defaults__, fn.__closure__)
    copied.__kwdefaults__ = fn.__kwdefaults__
    return copied


REFERENCE = {
    "gaussian_log_prob": lambda actions, mean, log_std: (
        -((actions - mean) ** 2) / (2 * torch.exp(2 * log_std)) - log_std - 0.5 * math.log(2 * math.pi)).sum(-1),
    "gae": _reference_gae,
    "ppo_update": _own_copy(reference_update, "ppo_update"),
}
"""exercise name -> a correct answer"""


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers and mirrorlab's function."""
    own = {"gaussian_log_prob": {"ch06.REFERENCE['gaussian_log_prob']": REFERENCE["gaussian_log_prob"],
                                 "mirrorlab.learning.ppo.gaussian_log_prob": ppo.gaussian_log_prob},
           "gae": {"_reference_gae": _reference_gae, "ch06._gae_variant": _gae_variant,
                   "mirrorlab.learning.ppo.compute_gae": ppo.compute_gae},
           "ppo_update": {"reference_update": reference_update, "ch06.REFERENCE['ppo_update']": REFERENCE["ppo_update"],
                          "mirrorlab.learning.ppo.clipped_surrogate": ppo.clipped_surrogate}}
    return own[name]

CHECKS = {"gaussian_log_prob": check_gaussian_log_prob, "gae": check_gae, "ppo_update": check_ppo_update}
"""exercise name -> its check"""
