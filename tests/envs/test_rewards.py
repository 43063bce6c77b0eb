import numpy as np
import pytest

from mirrorlab.envs import rewards
from mirrorlab.core.errors import MirrorlabError


def test_absolute_is_minus_distance():
    assert rewards.absolute(0.7, 0.25, np.zeros(2)) == -0.25


def test_velocity_is_distance_covered():
    assert rewards.velocity(0.7, 0.25, np.ones(2)) == pytest.approx(0.45)
    assert rewards.velocity(0.25, 0.7, np.ones(2)) == pytest.approx(-0.45)


def test_velocity_costs_subtracts_a_tenth_of_the_action_norm():
    # |(0.6, 0.8)| = 1, so the cost is 0.1 (subtracted: the thesis text, not its code's bonus)
    assert rewards.velocity_costs(0.7, 0.25, np.array([0.6, 0.8])) == pytest.approx(0.45 - 0.1)
    assert rewards.velocity_costs(0.7, 0.25, np.zeros(2)) == pytest.approx(0.45)


def test_velocity_hold_pays_a_bonus_only_within_the_threshold():
    assert rewards.velocity_hold(0.12, 0.11, np.ones(2)) == pytest.approx(0.01)  # approach only
    assert rewards.velocity_hold(0.10, 0.09, np.ones(2)) == pytest.approx(0.01 + 0.01)  # approach and bonus
    assert rewards.velocity_hold(0.05, 0.05, np.zeros(2)) == pytest.approx(0.01)  # holding still pays
    assert "velocity-hold" not in rewards.REWARDS  # the thesis's three stay three (Table 7)
    assert rewards.get_reward("velocity-hold") is rewards.velocity_hold


def test_velocity_distance_is_the_velocity_reward_minus_a_tenth_of_the_distance():
    assert rewards.velocity_distance(0.5, 0.3, np.ones(2)) == pytest.approx(0.2 - 0.03)
    assert rewards.velocity_distance(0.0, 0.0, np.ones(2)) == 0.0  # on the target: nothing to pay
    assert "velocity-distance" not in rewards.REWARDS and rewards.get_reward("velocity-distance") is \
        rewards.velocity_distance


def test_on_a_moving_target_the_velocity_reward_pays_a_follower_as_much_as_a_tracker():
    # why velocity-distance: a target moving v per frame along a line; an agent k frames behind it, moving
    # with it, is paid D(s_{t-1}, g_t) - D(s_t, g_t) = (k + 1) v - k v = v a frame whatever k is; the
    # distance term makes the lag cost
    v, frames = 0.005, 50
    target = np.arange(frames + 1) * v

    def paid(k, name):
        agent = target - k * v
        return sum(rewards.get_reward(name)(abs(agent[t - 1] - target[t]), abs(agent[t] - target[t]), np.zeros(2))
                   for t in range(1, frames + 1))

    assert paid(0, "velocity") == pytest.approx(paid(9, "velocity"))  # lag 9 and lag 0 earn the same
    assert paid(0, "velocity-distance") - paid(9, "velocity-distance") == pytest.approx(0.1 * 9 * v * frames)


def test_get_reward_by_name_and_one_line_error():
    assert rewards.get_reward("velocity") is rewards.velocity
    with pytest.raises(MirrorlabError, match="unknown reward 'speed': choose one of absolute, velocity, velocity-costs, velocity-distance, "
                                           "velocity-hold"):
        rewards.get_reward("speed")


def test_velocity_rewards_of_an_episode_sum_to_d0_minus_dT():
    from mirrorlab.envs import make

    env = make("reacher", obs_keys=("state", "target_state"), reward="velocity", episode_frames=60)
    _, info = env.reset(seed=3)
    d0, total, done = info["potential"], 0.0, False
    rng = np.random.default_rng(0)
    while not done:
        _, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2))
        total += r
        done = term or trunc
    env.close()
    assert total == pytest.approx(d0 - info["potential"], abs=1e-9)
    assert abs(total) > 1e-3  # the arm did move


@pytest.mark.parametrize("name", ["absolute", "velocity", "velocity-costs", "velocity-hold", "velocity-distance"])
def test_episode_rewards_match_what_the_environment_paid(name):
    from mirrorlab.envs import make

    env = make("reacher", obs_keys=("state", "target_state"), reward=name, episode_frames=40)
    _, info = env.reset(seed=5)
    potentials, actions, paid = [info["potential"]], [], []
    rng = np.random.default_rng(1)
    for _ in range(40):
        a = rng.uniform(-1.2, 1.2, 2)  # some outside [-1, 1]: the env clips them before the cost
        _, r, _, _, info = env.step(a)
        potentials.append(info["potential"])
        actions.append(np.clip(a, -1, 1))
        paid.append(r)
    env.close()
    np.testing.assert_allclose(rewards.episode_rewards(potentials, actions, name), paid, atol=1e-12)


def test_episode_rewards_wants_one_more_potential_than_actions():
    with pytest.raises(ValueError, match="T\\+1 potentials and T actions"):
        rewards.episode_rewards([0.3, 0.2], np.zeros((2, 2)), "velocity")
