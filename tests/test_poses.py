import numpy as np
import pytest

from mirrorlab.envs import get_agent
from mirrorlab.errors import MirrorlabError
from mirrorlab.poses import PoseSet, pose_pool, random_movement


def test_random_movement_is_deterministic_by_seed():
    agent = get_agent("reacher")
    a, b, c = (random_movement(agent, 50, s) for s in (3, 3, 4))
    assert np.array_equal(a.q, b.q) and not np.array_equal(a.q, c.q)
    assert a.q.shape == (50, 2) and a.features.shape == (50, 4)


def test_train_and_test_pools_differ():
    agent = get_agent("reacher")
    train, test = pose_pool(agent, "train"), pose_pool(agent, "test")
    assert not np.array_equal(train.q[:10], test.q[:10])


def test_save_load_roundtrip_and_errors(tmp_path):
    agent = get_agent("reacher")
    poses = random_movement(agent, 20, 0)
    poses.save(tmp_path / "p.npz")
    back = PoseSet.load(tmp_path / "p.npz", agent)
    assert np.array_equal(back.q, poses.q) and back.meta["seed"] == 0
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(MirrorlabError, match="not a readable mirrorlab pose file"):
        PoseSet.load(tmp_path / "bad.npz")
    with pytest.raises(MirrorlabError, match="does not exist"):
        PoseSet.load(tmp_path / "missing.npz")


def test_features_match_the_stored_pose():
    from mirrorlab.envs.world import PybulletWorld

    agent = get_agent("reacher")
    poses = random_movement(agent, 5, 7)
    world = PybulletWorld(agent)
    for q, f in zip(poses.q, poses.features):
        world.set_pose(q)
        assert np.allclose(world.features(), f, atol=1e-6)
        # planar forward kinematics by hand: elbow = 0.2 (cos q0, sin q0), hand = elbow + 0.2 (cos, sin)(q0 + q1)
        elbow = 0.2 * np.array([np.cos(q[0]), np.sin(q[0])])
        hand = elbow + 0.2 * np.array([np.cos(q[0] + q[1]), np.sin(q[0] + q[1])])
        assert np.allclose(f, np.concatenate([elbow, hand]), atol=1e-5)
    world.close()
