import gymnasium as gym
import pytest
import torch

from mirrorlab.envs import make
from mirrorlab.errors import MirrorlabError
from mirrorlab.networks import CoordinationNet, count_parameters, make_network
from mirrorlab.ppo import get_preset
from mirrorlab.training import build_policy


def test_reacher_coordination_has_table_5_count():
    env = make("reacher", obs_keys=("state", "target_state"))
    net = make_network("modular", env.observation_space, env.action_space)
    env.close()
    assert count_parameters(net) == 69_379


@pytest.mark.parametrize("state, target, actions, count", [(18, 12, 6, 75_527), (24, 12, 12, 78_605)])
def test_table_5_counts_for_the_other_agents(state, target, actions, count):
    assert count_parameters(CoordinationNet(state, target, actions)) == count


def test_thesis_policy_adds_no_parameters_but_tuned_learns_its_std():
    env = make("reacher", obs_keys=("state", "target_state"))
    thesis = build_policy("modular", env.observation_space, env.action_space, get_preset("thesis"))
    tuned = build_policy("modular", env.observation_space, env.action_space, get_preset("tuned"))
    env.close()
    assert count_parameters(thesis) == 69_379
    assert tuned.log_std.requires_grad and not thesis.log_std.requires_grad


def test_shapes():
    net = CoordinationNet(6, 4, 2)
    mean, value = net({"state": torch.zeros(5, 6), "target_state": torch.zeros(5, 4)})
    assert mean.shape == (5, 2) and value.shape == (5,)


def test_unknown_approach_and_missing_keys():
    env = make("reacher", obs_keys=("state",))
    with pytest.raises(MirrorlabError, match="unknown approach 'holistic'"):
        make_network("holistic", env.observation_space, env.action_space)
    with pytest.raises(MirrorlabError, match="needs observation keys"):
        make_network("modular", env.observation_space, env.action_space)
    env.close()
