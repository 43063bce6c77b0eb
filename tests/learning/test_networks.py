import gymnasium as gym
import pytest
import torch

from mirrorlab.envs import make
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.learning.networks import CoordinationNet, count_parameters, make_network
from mirrorlab.learning.settings import get_preset
from mirrorlab.learning.policies import build_policy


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


def test_understanding_semi_modular_and_combined_have_table_5_counts():
    from mirrorlab.learning.networks import PixelPolicyNet
    from mirrorlab.learning.understanding import UnderstandingNet

    assert count_parameters(UnderstandingNet(4, image_size=40)) == 243_204
    assert count_parameters(PixelPolicyNet(6, 4, 2, image_size=40)) == 265_507
    assert count_parameters(PixelPolicyNet(6, 4, 2, image_size=40, use_target_state=False)) == 264_483


@pytest.mark.parametrize("size", [32, 40, 64])
def test_pixel_networks_take_other_image_sizes(size):
    from mirrorlab.learning.networks import PixelPolicyNet
    from mirrorlab.learning.understanding import UnderstandingNet

    images = torch.randint(0, 256, (3, 3, size, size), dtype=torch.uint8)
    assert UnderstandingNet(12, image_size=size)(images).shape == (3, 12)
    obs = {"image": images, "target_image": images, "state": torch.zeros(3, 18), "target_state": torch.zeros(3, 12)}
    mean, value = PixelPolicyNet(18, 12, 6, image_size=size)(obs)
    assert mean.shape == (3, 6) and value.shape == (3,)


@pytest.mark.parametrize("approach, count", [("semi-modular", 265_507), ("combined", 264_483)])
def test_registered_pixel_approaches_have_table_5_counts_on_the_env(approach, count):
    from mirrorlab.learning.networks import APPROACHES

    env = make("reacher", obs_keys=APPROACHES[approach].obs_keys)
    net = make_network(approach, env.observation_space, env.action_space)
    thesis = build_policy(approach, env.observation_space, env.action_space, get_preset("thesis"))
    env.close()
    assert count_parameters(net) == count
    assert count_parameters(thesis) == count  # the thesis policy adds nothing to the network
