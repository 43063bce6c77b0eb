"""Chapter 06's checks name the mistakes: the log-probability, GAE and the whole update, whose mistakes
include the clipped loss's; none may call the mirrorlab function it is compared with."""
import math

import numpy as np
import pytest
import torch

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ExerciseFailed, ch06


def _glp_no_sum(a, m, ls):
    return -((a - m) ** 2) / (2 * torch.exp(2 * ls)) - ls - 0.5 * math.log(2 * math.pi)


def _glp_std(a, m, ls):
    return (-((a - m) ** 2) / (2 * torch.exp(ls)) - ls - 0.5 * math.log(2 * math.pi)).sum(-1)


def _glp_no_const(a, m, ls):
    return (-((a - m) ** 2) / (2 * torch.exp(2 * ls)) - ls).sum(-1)


def _glp_torch_ok(a, m, ls):
    return torch.distributions.Normal(m, ls.exp()).log_prob(a).sum(-1)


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

def _glp_by_mirrorlab(a, m, ls):
    from mirrorlab.learning import ppo

    return ppo.gaussian_log_prob(a, m, ls)


def _gae_by_mirrorlab(r, v, d, nv, gamma, lam):
    from mirrorlab.learning.ppo import compute_gae

    return compute_gae(r, v, d, nv, gamma, lam)[0]


def _glp_float32(a, m, ls):
    return _glp_torch_ok(a.float(), m.float(), ls.float())


def _gae_float32(r, v, d, nv, gamma, lam):
    return _gae(r.float(), v.float(), d.float(), nv.float(), gamma, lam)


def _gae_catching_the_reference(r, v, d, nv, gamma, lam):
    try:
        return ch06._reference_gae(r, v, d, nv, gamma, lam)
    except Exception:  # noqa: BLE001 - an answer that hides the failure is still caught
        return _gae(r, v, d, nv, gamma, lam)


WRONG = [
    ("gaussian_log_prob", lambda a, m, ls: ch06.REFERENCE["gaussian_log_prob"](a, m, ls),
     "calls the reference answer `ch06.REFERENCE['gaussian_log_prob']`"),
    ("gae", lambda *args: ch06.REFERENCE["gae"](*args), "calls the reference answer `_reference_gae`"),
    ("gae", lambda *args: ch06._reference_gae(*args), "calls the reference answer `_reference_gae`"),
    ("gae", _gae_catching_the_reference, "calls the reference answer `_reference_gae`"),
    ("gaussian_log_prob", _glp_float32, "returns float32 for float64 inputs: keep the input's dtype"),
    ("gae", _gae_float32, "returns float32 for float64 inputs: keep the input's dtype"),
    ("gaussian_log_prob", _glp_no_sum, "one log-probability per action dimension"),
    ("gaussian_log_prob", _glp_std, "divides by 2 std"),
    ("gaussian_log_prob", _glp_no_const, "-0.5 log(2 pi)"),
    ("gae", _gae_no_done, "ignores dones"),
    ("gae", _gae_no_done_recursion, "but not the recursion"),
    ("gae", _gae_lam_for_gamma, "uses lam where gamma belongs"),
    ("gae", _gae_no_lam, "the recursion lacks lam"),
    ("gae", _gae_tuple, "returns a tuple"),
    ("gae", _gae_returns, "advantages + values"),
    ("gaussian_log_prob", _glp_by_mirrorlab, "calls mirrorlab.learning.ppo.gaussian_log_prob"),
    ("gae", _gae_by_mirrorlab, "calls mirrorlab.learning.ppo.compute_gae"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{i}-{w[1].__name__.lstrip('_')}" for i, w in enumerate(WRONG)])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch06.CHECKS[name], wrong, words)


@pytest.mark.parametrize("name", list(ch06.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch06.CHECKS[name](own_copy(ch06.REFERENCE[name]))  # the reference itself is rejected
    assert capsys.readouterr().out.startswith(f"correct: {name}")


def test_an_equivalent_answer_passes(capsys):
    # torch's own Normal is a correct gaussian_log_prob: the check compares values, not code
    ch06.check_gaussian_log_prob(_glp_torch_ok)
    assert "correct" in capsys.readouterr().out


def test_an_unrecognised_mistake_still_fails_with_the_value():
    with pytest.raises(ExerciseFailed, match="expected"):
        ch06.check_gae(lambda r, v, d, nv, gamma, lam: 0.5 * _gae(r, v, d, nv, gamma, lam))


# --- the update: its mistakes are the reference loop with one thing changed ------------------------------

_UPDATE = own_copy(ch06.reference_update)  # the checks reject a call of ch06.reference_update itself


def _update_with(**options):
    def ppo_update(*args):
        return _UPDATE(*args, **options)
    return ppo_update


def _update_normalising_in_place(policy, optimizer, batch, *rest):
    adv = batch["advantages"]
    adv -= adv.mean()  # in the learner's batch: the next epoch normalises already-shifted advantages
    return _UPDATE(policy, optimizer, batch, *rest)


def _update_with_mirrorlab_loss(policy, optimizer, batch, epochs, minibatch_size, clip, value_coef, max_grad_norm,
                                generator):
    from mirrorlab.learning.ppo import clipped_surrogate, gaussian_log_prob

    B, losses = batch["actions"].shape[0], []
    for _ in range(epochs):
        order = torch.randperm(B, generator=generator)
        for start in range(0, B, minibatch_size):
            mb = order[start:start + minibatch_size]
            mean, value = policy({k: v[mb] for k, v in batch["obs"].items()})
            ratio = torch.exp(gaussian_log_prob(batch["actions"][mb], mean, policy.log_std) - batch["log_probs"][mb])
            adv = batch["advantages"][mb]
            loss = clipped_surrogate(ratio, (adv - adv.mean()) / (adv.std() + 1e-8), clip)
            optimizer.zero_grad()
            (loss + value_coef * ((value - batch["returns"][mb]) ** 2).mean()).backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), max_grad_norm)
            optimizer.step()
            losses.append(loss.item())
    return losses


UPDATE_WRONG = [
    (_update_with(clipping="none"), "never clips"),
    (_update_with(clipping="clipped"), "takes only the clipped term"),
    (_update_with(clipping="max"), "takes the max of the two terms"),
    (_update_with(sign=1.0), "put a minus sign in front"),
    (_update_with(clipping="ratios"), "min of the ratios before multiplying"),
    (_update_with(clipping="range"), "[-clip, clip]"),
    (_update_with(reduce="sum"), "sums over the minibatch"),
    (_update_with(norm_adv="none"), "the advantages are not normalised"),
    (_update_with(norm_adv="batch"), "normalised over the whole batch"),
    (_update_with(grad_clip=False), "the gradient norm is not clipped"),
    (_update_with(shuffle="once"), "same order"),
    (_update_with(zero_grad=False), "optimizer.zero_grad()"),
    (_update_with(use_value_coef=False), "not weighted"),
    (_update_with(ratio_sign=-1.0), "the ratio is inverted"),
    (_update_with(report="total"), "return the policy loss"),
    (lambda *args: _UPDATE(*args)[:-1], "epochs x ceil(B / minibatch_size) = 3 x 3 = 9"),
    (_update_normalising_in_place, "changed its argument `batch` in place"),
    (_update_with_mirrorlab_loss, "calls mirrorlab.learning.ppo.clipped_surrogate, which this exercise asks you to write"),
    (_update_with(value_sign=-1.0), "the value loss has the wrong sign"),
    (_update_with(detach_new=True), "the new log-probability is detached"),
    (_update_with(fixed_value_coef=0.5), "weighted by 0.5 where the argument value_coef belongs"),
    (_update_with(unbiased=False), "std(unbiased=False)"),
    (lambda *args: ch06.reference_update(*args), "calls the reference answer `reference_update`"),
    (lambda *args: ch06.REFERENCE["ppo_update"](*args), "calls the reference answer `ch06.REFERENCE['ppo_update']`"),
]


@pytest.mark.parametrize("wrong, words", UPDATE_WRONG, ids=[w for _, w in UPDATE_WRONG])
def test_ppo_update_mistakes_get_their_sentence(wrong, words):
    rejects(ch06.check_ppo_update, wrong, words, "ppo_update")


def test_the_reference_update_is_ppo_update():
    """On a real rollout (the thesis preset, 2 reacher envs), the check's reference loop and PPO.update
    make the same steps: the same minibatch losses and the same weights after."""
    import copy

    from mirrorlab.learning.ppo import PPO
    from mirrorlab.learning.settings import get_preset
    from mirrorlab.learning.policies import build_policy
    from mirrorlab.training.loop import make_envs, train_obs_keys

    config = get_preset("thesis", num_envs=2, rollout_steps=64, minibatch_size=32, epochs=2, vector="sync")
    envs = make_envs("reacher", config.num_envs, config.vector, obs_keys=train_obs_keys("modular", config))
    try:
        policy = build_policy("modular", envs.single_observation_space, envs.single_action_space, config)
        ppo = PPO(envs, policy, config.ppo, total_frames=10_000, seed=0)
        rollout = ppo.collect()
    finally:
        envs.close()
    B = config.num_envs * config.rollout_steps
    flat = lambda x: x.reshape((B,) + x.shape[2:])  # noqa: E731
    batch = {"obs": {k: flat(v) for k, v in rollout.obs.items()}, "actions": flat(rollout.actions),
             "log_probs": flat(rollout.log_probs), "advantages": flat(rollout.advantages),
             "returns": flat(rollout.returns)}
    mine = copy.deepcopy(policy)
    generator = torch.Generator()
    generator.set_state(ppo.generator.get_state())
    losses = ch06.reference_update(mine, torch.optim.Adam(mine.parameters(), lr=config.lr, eps=config.adam_eps),
                                   batch, config.epochs, config.minibatch_size, config.clip, config.value_coef,
                                   config.max_grad_norm, generator)
    stats = ppo.update(rollout)
    assert len(losses) == config.epochs * B // config.minibatch_size
    assert np.isclose(np.mean(losses), stats["policy_loss"], rtol=1e-5, atol=1e-8)
    for a, b in zip(mine.parameters(), policy.parameters()):
        assert torch.allclose(a, b, atol=1e-6)


@pytest.mark.parametrize("name", list(ch06.CHECKS))
def test_the_reference_itself_is_rejected(name):
    rejects(ch06.CHECKS[name], ch06.REFERENCE[name], "calls the reference answer")
