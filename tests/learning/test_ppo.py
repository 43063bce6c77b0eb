import math

import numpy as np
import pytest
import torch

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.learning.ppo import PPO, clipped_surrogate, compute_gae, gaussian_log_prob
from mirrorlab.learning.settings import get_preset
from mirrorlab.learning.policies import build_policy
from mirrorlab.training.loop import make_envs

STATE_ONLY = ("state", "target_state")


def test_gae_by_hand():
    # gamma 0.9, lambda 0.8; the episode ends with step 1, so step 0 does not see step 2
    rewards = torch.tensor([[1.0], [2.0], [3.0]])
    values = torch.tensor([[0.5], [1.0], [1.5]])
    dones = torch.tensor([[0.0], [1.0], [0.0]])
    adv, ret = compute_gae(rewards, values, dones, torch.tensor([2.0]), gamma=0.9, lam=0.8)
    # delta_2 = 3 + 0.9 * 2 - 1.5 = 3.3          A_2 = 3.3
    # delta_1 = 2 + 0 - 1 = 1 (episode over)     A_1 = 1
    # delta_0 = 1 + 0.9 * 1 - 0.5 = 1.4          A_0 = 1.4 + 0.9 * 0.8 * 1 = 2.12
    assert adv[:, 0].tolist() == pytest.approx([2.12, 1.0, 3.3])
    assert ret[:, 0].tolist() == pytest.approx([2.62, 2.0, 4.8])


def test_gae_with_lambda_one_is_the_discounted_return_minus_value():
    r = torch.rand(6, 2)
    v = torch.rand(6, 2)
    adv, _ = compute_gae(r, v, torch.zeros(6, 2), torch.zeros(2), gamma=0.5, lam=1.0)
    g = sum(0.5 ** k * r[k] for k in range(6))
    assert torch.allclose(adv[0], g - v[0])


def test_clipped_surrogate():
    ratio = torch.tensor([0.5, 1.0, 1.5])
    adv = torch.tensor([1.0, 1.0, 1.0])
    # min(r A, clip(r) A): 0.5 (unclipped is smaller), 1.0, 1.2 (clipped at 1 + 0.2)
    assert clipped_surrogate(ratio, adv, 0.2).item() == pytest.approx(-(0.5 + 1.0 + 1.2) / 3)
    # negative advantages: min(-1.5, -1.2) = -1.5 keeps the ratio's full penalty
    assert clipped_surrogate(torch.tensor([1.5]), torch.tensor([-1.0]), 0.2).item() == pytest.approx(1.5)


def test_gaussian_log_prob_matches_torch():
    mean, log_std, a = torch.randn(4, 3), torch.randn(3), torch.randn(4, 3)
    expected = torch.distributions.Normal(mean, log_std.exp()).log_prob(a).sum(-1)
    assert torch.allclose(gaussian_log_prob(a, mean, log_std), expected, atol=1e-5)


def _ppo(seed=0, preset="tuned", **overrides):
    config = get_preset(preset, num_envs=2, rollout_steps=64, minibatch_size=32, epochs=2, vector="sync",
                        **overrides)
    envs = make_envs("reacher", config.num_envs, "sync", obs_keys=STATE_ONLY)
    torch.manual_seed(seed)
    policy = build_policy("modular", envs.single_observation_space, envs.single_action_space, config)
    return PPO(envs, policy, config.ppo, total_frames=10_000, seed=seed)


@pytest.mark.parametrize("preset", ["thesis", "tuned"])
def test_ratio_is_exactly_one_on_the_first_minibatch(preset):
    ppo = _ppo(preset=preset)
    for _ in range(2):  # the second update runs with observation statistics from the first rollout
        ppo._set_schedules()
        ppo.update(ppo.collect())
        assert torch.allclose(ppo.first_minibatch_ratio, torch.ones_like(ppo.first_minibatch_ratio), atol=1e-6)
    ppo.envs.close()


def test_observation_statistics_are_learned_and_saved():
    ppo = _ppo(preset="tuned")
    ppo.update(ppo.collect())
    norm = ppo.policy.norms["state"]
    assert norm.count > 100 and not torch.allclose(norm.mean, torch.zeros_like(norm.mean))
    assert "norms.state.mean" in ppo.policy.state_dict()
    ppo.envs.close()


def test_same_seed_same_rollout_and_update():
    def run(seed):
        ppo = _ppo(seed)
        ro = ppo.collect()
        stats = ppo.update(ro)
        ppo.envs.close()
        return ro, stats, [p.detach().clone() for p in ppo.policy.parameters()]

    a, b, c = run(0), run(0), run(1)
    assert torch.equal(a[0].actions, b[0].actions) and torch.equal(a[0].rewards, b[0].rewards)
    assert a[1] == b[1]
    assert all(torch.equal(x, y) for x, y in zip(a[2], b[2]))
    assert not torch.equal(a[0].actions, c[0].actions)


def test_thesis_std_schedule_counts_total_frames():
    ppo = _ppo(preset="thesis")
    ppo.frames = 0
    assert ppo.std() == pytest.approx(math.exp(-0.6))
    ppo.frames = 5_000
    assert ppo.std() == pytest.approx((math.exp(-0.6) + math.exp(-1.7)) / 2)
    ppo.frames = 10_000
    assert ppo.std() == pytest.approx(math.exp(-1.7))
    ppo.envs.close()


def test_thesis_preset_values():
    c = get_preset("thesis")
    assert (c.clip, c.rollout_steps, c.epochs, c.minibatch_size, c.gamma, c.gae_lambda) == (0.2, 2048, 8, 256, 0.99, 0.95)
    assert (c.lr, c.adam_eps, c.value_coef, c.entropy_coef, c.max_grad_norm) == (3e-4, 1e-8, 1.0, 0.0, 5.0)
    assert c.num_envs * c.rollout_steps == 8192


def test_unknown_preset_and_setting():
    with pytest.raises(MirrorlabError, match="unknown preset 'quick'"):
        get_preset("quick")
    with pytest.raises(MirrorlabError, match="unknown PPO setting 'learning_rate'"):
        get_preset("tuned", learning_rate=1.0)


def test_a_retired_setting_is_refused_in_one_line_and_old_records_still_load():
    from mirrorlab.learning.settings import Settings

    assert Settings.from_flat({"target_offset": False, "gamma": 0.9}).ppo.gamma == 0.9
    with pytest.raises(MirrorlabError, match="target_offset=True, a setting mirrorlab no longer has"):
        Settings.from_flat({"target_offset": True})
    with pytest.raises(MirrorlabError, match="unknown PPO setting 'target_offset'"):
        get_preset("tuned", target_offset=True)


def test_each_setting_lives_in_one_config_and_ppo_takes_only_its_own():
    from mirrorlab.learning.settings import GROUPS, OWNER, Settings

    names = [f for cls in GROUPS.values() for f in cls.__dataclass_fields__]
    assert len(names) == len(set(names)) == len(OWNER)  # one config per setting
    tuned = get_preset("tuned", teacher_coef=2.0, retry_missed=0.5)
    assert tuned.extensions.teacher_coef == 2.0 and tuned.curriculum.retry_missed == 0.5
    assert tuned.gamma == tuned.ppo.gamma == 0.95  # any setting by its own name
    assert Settings.from_flat(tuned.flat()) == tuned  # what a checkpoint records rebuilds the same settings
    assert "teacher" not in type(tuned.ppo).__dataclass_fields__
    with pytest.raises(TypeError, match="PPO takes a PPOConfig"):
        PPO(None, None, tuned, total_frames=1)


def test_zero_at_target_makes_the_mean_zero_at_the_target_and_adds_no_parameter():
    from mirrorlab.envs import make
    from mirrorlab.learning.networks import count_parameters
    from mirrorlab.learning.ppo import Policy
    from mirrorlab.learning.zero_at_target import with_zero_at_target

    env = make("pepper", obs_keys=("state", "target_state"))
    torch.manual_seed(0)
    plain = build_policy("modular", env.observation_space, env.action_space, get_preset("thesis"))
    torch.manual_seed(0)
    zero = build_policy("modular", env.observation_space, env.action_space, get_preset("thesis", zero_at_target=True))
    assert count_parameters(zero.net) == count_parameters(plain.net) == 78_605  # Table 5
    obs, _ = env.reset(seed=0)
    env.close()
    batch = {k: torch.as_tensor(v)[None] for k, v in obs.items()}
    there = {**batch, "target_state": batch["state"][:, :12]}  # Pepper: state = 12 angles, then 12 speeds
    with torch.no_grad():
        assert zero(there)[0].abs().max() == 0  # exactly: the same network, the same input, subtracted
        assert plain(there)[0].abs().max() > 1e-3  # the plain network's bias is not zero there
        want = plain(batch)[0] - plain(there)[0]
        torch.testing.assert_close(zero(batch)[0], want)
        torch.testing.assert_close(zero(batch)[1], plain(batch)[1])  # the value is the network's own
        # a policy trained without the switch, tried with it: the same modules, the mean made zero there
        switched = with_zero_at_target(plain)
        assert switched.net is plain.net and type(plain) is Policy
        assert switched(there)[0].abs().max() == 0
        torch.testing.assert_close(switched(batch)[0], want)


@pytest.mark.parametrize("approach", ["semi-modular", "combined"])
def test_zero_at_target_on_pixels_looks_at_itself_as_the_target(approach):
    from mirrorlab.envs import make
    from mirrorlab.learning.networks import APPROACHES

    keys = APPROACHES[approach].obs_keys
    env = make("reacher", obs_keys=keys)
    policy = build_policy(approach, env.observation_space, env.action_space, get_preset("tuned", zero_at_target=True))
    obs, _ = env.reset(seed=0)
    env.close()
    batch = {k: torch.as_tensor(v)[None] for k, v in obs.items()}
    there = {**batch, "target_image": batch["image"]}
    if "target_state" in keys:
        there["target_state"] = batch["state"][:, :4]  # the reacher: 4 key-point coordinates, then 2 speeds
    with torch.no_grad():
        assert policy(there)[0].abs().max() == 0
        assert policy(batch)[0].abs().max() > 0  # the target pose is not the start pose
