"""Synthetic motion at a dance's speed (mirrorlab.envs.synthetic_motion) and the training pools it joins."""
import numpy as np
import pytest

from mirrorlab import envs as mirror_envs
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs import get_agent
from mirrorlab.envs import sequences as seqs
from mirrorlab.envs.humanoid_body import humanoid_body
from mirrorlab.envs.moving import training_env_kwargs
from mirrorlab.envs.synthetic_motion import DANCE_SPEED, MARGIN, synthetic_sequence


def _speeds(agent, q):
    """|dq/dt| (rad/s) between consecutive frames of sequences q (S, T, n)."""
    return np.abs(np.diff(q, axis=1)) / (agent.physics.timestep * agent.physics.frame_skip)


@pytest.mark.parametrize("name", ["humanoid", "pepper", "reacher"])
def test_the_synthetic_pool_moves_at_a_dances_speed_inside_the_limits(name):
    agent = get_agent(name)
    pool = seqs.sequence_pool(agent, seqs.SYNTHETIC)
    assert pool.q.shape == (seqs.SEQUENCE_COUNT, seqs.SEQUENCE_FRAMES, agent.n_joints)
    low, high = agent.ranges[:, 0], agent.ranges[:, 1]
    inner = MARGIN * (high - low) / 2 - 1e-6
    assert (pool.q >= low + inner).all() and (pool.q <= high - inner).all()
    speed = _speeds(agent, pool.q)
    assert speed.mean() == pytest.approx(DANCE_SPEED, rel=0.05)
    # the random movement of the tracking test pool (shipped: nothing to record) is much slower
    assert speed.mean() > 3 * _speeds(agent, seqs.sequence_pool(agent, "test").q).mean()
    dt = agent.physics.timestep * agent.physics.frame_skip
    acceleration = np.abs(np.diff(pool.q.astype(np.float64), 2, axis=1)) / dt ** 2
    assert acceleration.max() < 600.0  # rad/s^2: smooth; a jump of 0.3 rad in one of the torso's frames is 1,100


def test_a_synthetic_sequence_is_made_again_from_its_seed_alone():
    agent = get_agent("humanoid")
    pool = seqs.sequence_pool(agent, seqs.SYNTHETIC)
    again = synthetic_sequence(agent, 50, (seqs.SYNTHETIC_SEED, 7)).astype(np.float32)
    np.testing.assert_array_equal(again, pool.q[7, :50])
    with pytest.raises(MirrorlabError, match="give a speed above 0"):
        synthetic_sequence(agent, 10, 0, speed=0.0)


def test_training_draws_moving_targets_from_the_pool_it_names():
    """train_sequences picks the moving targets' pool; both pools together hold each one's sequences; a pool named
    without moving targets, or an unknown one, is a one-line error."""
    agent = get_agent("humanoid")
    kwargs = training_env_kwargs(1, 0.0, seqs.SYNTHETIC)
    env = mirror_envs.make("humanoid", **kwargs)
    try:
        np.testing.assert_array_equal(env.unwrapped.sequences.q, seqs.sequence_pool(agent, seqs.SYNTHETIC).q)
    finally:
        env.close()
    both = seqs.sequence_pool(agent, seqs.BOTH).q
    assert len(both) == 2 * seqs.SEQUENCE_COUNT
    np.testing.assert_array_equal(both[seqs.SEQUENCE_COUNT:], seqs.sequence_pool(agent, seqs.SYNTHETIC).q)
    with pytest.raises(MirrorlabError, match="set moving too"):
        training_env_kwargs(None, 0.0, seqs.SYNTHETIC)
    with pytest.raises(MirrorlabError, match="train_sequences"):
        training_env_kwargs(1, 0.0, "clips")


def test_the_named_pools_are_the_thesis_bodys_whichever_body_asks_first(monkeypatch):
    """A pool is made once per process and name: the dance's torso asking first must not make the train pool
    its own (faster) movement for every later run of the thesis's."""
    monkeypatch.setattr(seqs, "once", lambda key, make: make())  # no process cache: make each afresh
    dance = seqs.sequence_pool(humanoid_body("dance"), "train").q[:3]
    thesis = seqs.record_sequences(get_agent("humanoid"), 3, seqs.SEQUENCE_FRAMES, seqs.SEQUENCE_SEEDS["train"]).q
    np.testing.assert_array_equal(dance, thesis)
