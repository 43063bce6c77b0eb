"""Checks for chapter 05, reinforcement learning and policy gradients (thesis 2.6-2.6.3).

Each ``check_NAME(fn)`` calls the learner's ``fn`` on a few inputs, compares it
with mirrorlab's reference (``mirrorlab.learning.ppo.compute_gae``, of which discounted
returns and TD errors are special cases, and autograd for the loss's
gradient), recognises the usual mistakes, and prints "correct: ..." or raises
:class:`~mirrorlab.course.exercises.ExerciseFailed`.

| exercise | the learner writes |
|---|---|
| ``discounted_returns(rewards, gamma)`` | R_t = sum_k gamma^k r_{t+k} for one episode (equation 12) |
| ``reinforce_loss(log_probs, returns, baseline)`` | the loss whose gradient is REINFORCE's with a baseline (equation 22) |
| ``td_errors(rewards, values, dones, next_value, gamma)`` | delta_t = r_t + gamma V(s_{t+1}) (1 - done_t) - V(s_t) |

The answers may not call ``compute_gae`` (the exercises are its special cases,
written by hand) nor the check's own answers, nor change their inputs in place,
and they keep the inputs' dtype (float64 in, float64 out).
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import numpy as np
import torch

from mirrorlab.course.exercises import Rules, call, expect_answer, expect_same_dtype, fail, passed, to_numpy
from mirrorlab.learning import ppo
from mirrorlab.learning.ppo import compute_gae

BY_HAND = Rules(forbidden_objects=((ppo.compute_gae, "write the recursion yourself, compute_gae is what the check "
                                                     "compares with"),))


def _gae_1d(rewards, values, dones, next_value, gamma: float, lam: float) -> np.ndarray:
    """``compute_gae`` on one sequence (T,) of float64 numbers; the advantages (T,)."""
    col = lambda x: torch.as_tensor(np.asarray(x, dtype=np.float64))[:, None]  # noqa: E731
    adv, _ = compute_gae(col(rewards), col(values), col(dones), torch.tensor([float(next_value)], dtype=torch.float64),
                         gamma, lam)
    return adv[:, 0].numpy()


def reference_returns(rewards, gamma: float) -> np.ndarray:
    """Discounted returns of one episode: ``compute_gae`` with V = 0 and lambda = 1."""
    zeros = np.zeros(len(rewards))
    return _gae_1d(rewards, zeros, zeros, 0.0, gamma, 1.0)


def reference_td_errors(rewards, values, dones, next_value, gamma: float) -> np.ndarray:
    """One-step TD errors: ``compute_gae`` with lambda = 0."""
    return _gae_1d(rewards, values, dones, next_value, gamma, 0.0)


# --- discounted returns ------------------------------------------------------

def _discount_matrix(T: int, gamma: float) -> np.ndarray:
    """M[t, j] = gamma^(j - t) for j >= t, else 0: returns = M @ rewards."""
    t, j = np.meshgrid(np.arange(T), np.arange(T), indexing="ij")
    return np.where(j >= t, gamma ** np.clip(j - t, 0, None).astype(float), 0.0)


def check_discounted_returns(discounted_returns) -> None:
    """``discounted_returns(rewards, gamma)``: rewards (T,) of one episode -> returns (T,)."""
    rng = np.random.default_rng(5)
    cases = [(np.array([1.0, 0.0, 0.0, 2.0]), 0.5), (rng.normal(size=7), 0.9), (rng.uniform(-1, 0, size=5), 0.99)]
    for rewards, gamma in cases:
        got = call(discounted_returns, rewards.copy(), gamma, name="discounted_returns", rules=BY_HAND,
                   references=_references("discounted_returns"))
        T = len(rewards)
        want = reference_returns(rewards, gamma)
        M = _discount_matrix(T, gamma)
        if np.ndim(to_numpy(got)) == 0:
            fail("discounted_returns returns one number: return one return per step, an array as long as rewards")
        _keeps_dtype(got, rewards, "discounted_returns")
        expect_answer(got, want, f"discounted_returns({np.round(rewards, 2).tolist()}, gamma={gamma})", [
            (np.cumsum(rewards[::-1])[::-1], "discounted_returns ignores gamma: the reward k steps ahead counts "
                                             "gamma**k times, not fully"),
            (np.full(T, want[0]), "every step gets the whole episode's return R_0: R_t starts at step t and "
                                  "sums only the rewards from t on"),
            (want[::-1], "the returns come out in reverse order: index 0 must hold R_0, the return from the "
                         "first step"),
            (M.T @ rewards, "discounted_returns sums the rewards before t; the return looks forward: "
                            "R_t = r_t + gamma r_{t+1} + gamma^2 r_{t+2} + ..."),
            (np.array([np.sum(gamma ** np.arange(t, T) * rewards[t:]) for t in range(T)]),
             "the discount's exponent counts from the episode's start; it must count from t, so that r_t has "
             "weight gamma**0 = 1"),
            (gamma * want, "the first reward r_t is discounted too: it must count fully (gamma**0 = 1), "
                           "the next one gamma, and so on"),
            (want - rewards, "discounted_returns leaves out r_t itself: R_t = r_t + gamma R_{t+1}"),
            (np.cumsum(rewards * gamma ** np.arange(T)), "discounted_returns adds up the discounted rewards from "
                                                          "the start; R_t sums the rewards from t to the end"),
            (np.r_[reference_returns(rewards[:-1], gamma), 0.0], "the loop skips the last step: R_{T-1} = r_{T-1}, "
             "so run t from T - 1 down to 0, reversed(range(T))"),
        ])
    passed("discounted_returns", "agrees with mirrorlab.learning.ppo.compute_gae with V = 0 and lambda = 1")


# --- REINFORCE's loss --------------------------------------------------------

def check_reinforce_loss(reinforce_loss) -> None:
    """``reinforce_loss(log_probs, returns, baseline)``: (B,) tensors -> a scalar tensor to minimise.

    Its gradient with respect to ``log_probs`` must be -(returns - baseline) / B,
    and none may reach ``baseline`` (a critic's output: it learns from its own loss).
    """
    g = torch.Generator().manual_seed(7)
    for B, critic in [(6, False), (9, True)]:
        log_probs = (-torch.rand(B, generator=g, dtype=torch.float64) * 3).requires_grad_(True)
        returns = torch.randn(B, generator=g, dtype=torch.float64) * 2 + 1
        baseline = torch.randn(B, generator=g, dtype=torch.float64)
        if critic:
            baseline.requires_grad_(True)
        got = call(reinforce_loss, log_probs, returns, baseline, name="reinforce_loss", rules=BY_HAND,
                   references=_references("reinforce_loss"))
        if critic and not baseline.requires_grad:
            fail("reinforce_loss detached the caller's baseline in place (detach_()): the critic can then not "
                 "learn from its own loss, so use (returns - baseline).detach(), which makes a new tensor")
        if not isinstance(got, torch.Tensor):
            fail(f"reinforce_loss returns a {type(got).__name__}: return a torch tensor computed from log_probs, "
                 f"so that autograd can take its gradient")
        if got.numel() != 1:
            fail(f"reinforce_loss returns a tensor of shape {tuple(got.shape)}: average over the samples "
                 f"to one number")
        expect_same_dtype(got, log_probs, "reinforce_loss")
        lp, R, b = log_probs.detach(), returns, baseline.detach()
        adv = R - b
        expect_answer(got.reshape(()), -(lp * adv).mean(), "reinforce_loss", [
            ((lp * adv).mean(), "reinforce_loss is the objective, not a loss: the optimiser minimises, so put a "
                                "minus sign in front of the mean"),
            (-(lp * R).mean(), "reinforce_loss does not subtract the baseline: weight each log-probability by "
                               "returns - baseline"),
            (-(lp * (R + b)).mean(), "reinforce_loss adds the baseline: subtract it (returns - baseline)"),
            (-(lp * adv).sum(), "reinforce_loss sums over the samples: take the mean, so that the step size "
                                "does not grow with the batch"),
            (-(lp.exp() * adv).mean(), "reinforce_loss weights the probabilities exp(log_probs): the policy "
                                       "gradient weights the log-probabilities themselves"),
            (-lp.mean() * adv.mean(), "reinforce_loss multiplies two means: multiply each sample's log-probability "
                                      "by its own advantage, then average"),
        ])
        if not got.requires_grad:
            fail("no gradient reaches log_probs: compute the loss from the log_probs tensor itself "
                 "(no .detach(), .item() or numpy on the way)")
        got.reshape(()).backward()
        if log_probs.grad is None or not np.allclose(log_probs.grad.numpy(), -(adv / B).numpy(), atol=1e-9):
            fail("the gradient of reinforce_loss with respect to log_probs is not -(returns - baseline) / B: "
                 "the advantage must enter as a constant weight")
        if critic and baseline.grad is not None and baseline.grad.abs().max() > 0:
            fail("gradient flows into the baseline: detach it, as in (returns - baseline).detach(), since the "
                 "critic learns from its own loss, not from the policy's")
    passed("reinforce_loss", "its value and its gradient are REINFORCE's with a baseline")


# --- TD errors ----------------------------------------------------------------

def check_td_errors(td_errors) -> None:
    """``td_errors(rewards, values, dones, next_value, gamma)``: (T,) arrays and a float -> deltas (T,)."""
    rng = np.random.default_rng(11)
    cases = [
        (np.array([1.0, 0.5, -1.0, 2.0]), np.array([0.5, 1.0, 0.2, 1.5]), np.array([0.0, 1.0, 0.0, 0.0]), 0.8, 0.9),
        (rng.normal(size=8), rng.normal(size=8), np.array([0, 0, 1, 0, 0, 0, 1, 0.0]), -1.3, 0.95),
        (rng.normal(size=5), rng.normal(size=5), np.array([0, 0, 0, 0, 1.0]), 2.0, 0.5),
    ]
    for rewards, values, dones, next_value, gamma in cases:
        got = call(td_errors, rewards.copy(), values.copy(), dones.copy(), next_value, gamma, name="td_errors",
                   rules=BY_HAND, references=_references("td_errors"))
        _keeps_dtype(got, rewards, "td_errors")
        v_next = np.append(values[1:], next_value)
        live = 1.0 - dones
        want = reference_td_errors(rewards, values, dones, next_value, gamma)
        expect_answer(got, want, "td_errors", [
            (rewards + gamma * v_next - values, "td_errors bootstraps across an episode's end: multiply "
                                                "gamma * V(s_{t+1}) by (1 - done_t), the next state belongs to a "
                                                "new episode"),
            (rewards + v_next * live - values, "td_errors forgets gamma in front of V(s_{t+1})"),
            (-want, "td_errors has the wrong sign: delta_t = r_t + gamma V(s_{t+1}) (1 - done_t) - V(s_t), "
                    "positive when things went better than expected"),
            (rewards + gamma * values * live - values, "td_errors bootstraps from V(s_t) where V(s_{t+1}) belongs: "
                                                       "the next state's value is values[t + 1], and next_value "
                                                       "after the last step"),
            (rewards + gamma * np.append(values[1:], 0.0) * live - values,
             "td_errors does not use next_value: after the last step, V(s_T) is next_value"),
            (rewards + gamma * v_next * live, "td_errors leaves out - V(s_t): r_t + gamma V(s_{t+1}) is the TD "
                                              "target, the error subtracts the current estimate"),
            (rewards + gamma * v_next * np.append(live[1:], 1.0) - values,
             "td_errors masks with dones[t + 1]: done_t says whether step t itself ended the episode"),
            ((rewards + gamma * v_next - values) * live, "td_errors masks the whole error: only the bootstrap "
                                                         "gamma V(s_{t+1}) stops at an episode's end, r_t - V(s_t) "
                                                         "still counts"),
        ])
    passed("td_errors", "agrees with mirrorlab.learning.ppo.compute_gae with lambda = 0")


def _keeps_dtype(got, like, what: str) -> None:
    """An array or tensor keeps the inputs' float64: float32 loses the digits the check compares (a list of
    Python floats is float64)."""
    dtype = str(getattr(got, "dtype", "float64")).replace("torch.", "")
    if dtype in ("float16", "bfloat16", "float32"):
        fail(f"{what} returns {dtype} for {like.dtype} inputs: keep the input's dtype")


def _reference_reinforce_loss(log_probs, returns, baseline):
    return -(log_probs * (returns - baseline).detach()).mean()


def _reference_discounted_returns(rewards, gamma):
    out, running = np.zeros(len(rewards)), 0.0
    for t in reversed(range(len(rewards))):
        running = rewards[t] + gamma * running
        out[t] = running
    return out


def _reference_td_errors(rewards, values, dones, next_value, gamma):
    v_next = np.append(values[1:], next_value)
    return rewards + gamma * v_next * (1 - dones) - values


REFERENCE = {
    "discounted_returns": _reference_discounted_returns,
    "reinforce_loss": _reference_reinforce_loss,
    "td_errors": _reference_td_errors,
}
"""exercise name -> a correct answer"""


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers and mirrorlab's function."""
    own = {"discounted_returns": {"ch05.reference_returns": reference_returns,
                                  "ch05._reference_discounted_returns": _reference_discounted_returns},
           "reinforce_loss": {"ch05._reference_reinforce_loss": _reference_reinforce_loss},
           "td_errors": {"ch05.reference_td_errors": reference_td_errors,
                         "ch05._reference_td_errors": _reference_td_errors}}
    return {"ch05._gae_1d": _gae_1d, "mirrorlab.learning.ppo.compute_gae": ppo.compute_gae, **own[name]}


CHECKS = {"discounted_returns": check_discounted_returns, "reinforce_loss": check_reinforce_loss,
          "td_errors": check_td_errors}
"""exercise name -> its check"""
