import numpy as np
import pytest

from mirrorlab.envs import get_agent
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs.poses import (POOL_EVERY, POOL_HOLD, POOL_SEEDS, POOL_SIZE, PoseSet, _named_pool, balanced_weights,
                             pool_meta, pool_path, pose_pool, random_movement)


def test_random_movement_is_deterministic_by_seed():
    agent = get_agent("reacher")
    a, b, c = (random_movement(agent, 50, s) for s in (3, 3, 4))
    assert np.array_equal(a.q, b.q) and not np.array_equal(a.q, c.q)
    assert a.q.shape == (50, 2) and a.features.shape == (50, 4)


def test_train_and_test_pools_differ():
    agent = get_agent("reacher")
    train, test = pose_pool(agent, "train"), pose_pool(agent, "test")
    assert not np.array_equal(train.q[:10], test.q[:10])


@pytest.mark.parametrize("split", ["train", "test"])
@pytest.mark.parametrize("name", ["reacher", "humanoid", "pepper"])
def test_the_shipped_pose_pools_are_what_random_movement_makes_today(name, split):
    # the shipped file spares every process 20,000 frames of physics; if a body or its physics changed,
    # its poses would be stale: the first 40 poses made afresh (400 frames) must be the file's
    agent = get_agent(name)
    shipped = PoseSet.load(pool_path(name, split), agent)
    assert len(shipped) == POOL_SIZE and shipped.meta == pool_meta(split)
    fresh = random_movement(agent, 40, POOL_SEEDS[split], hold=POOL_HOLD, every=POOL_EVERY)
    np.testing.assert_allclose(shipped.q[:40], fresh.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(shipped.features[:40], fresh.features, rtol=0, atol=1e-9)
    assert np.array_equal(pose_pool(agent, split).q, shipped.q)  # and it is the pool training and evaluation use


def test_a_pose_pool_file_made_with_other_settings_is_refused(tmp_path, monkeypatch):
    agent = get_agent("reacher")
    random_movement(agent, 30, POOL_SEEDS["test"]).save(tmp_path / "reacher-test.npz")  # 30 poses, not 2,000
    monkeypatch.setattr("mirrorlab.envs.poses.pool_path", lambda name, split: tmp_path / f"{name}-{split}.npz")
    with pytest.raises(MirrorlabError, match=r"reacher-test.npz was made with other settings .*"
                                             r"python -m mirrorlab poses --pool test --env reacher"):
        _named_pool(get_agent("reacher"), "test")  # past the per-process cache
    # without a file, the pool is made afresh: the same poses as the shipped one
    made = _named_pool(get_agent("reacher"), "train")
    assert len(made) == POOL_SIZE and np.array_equal(made.q, pose_pool(agent, "train").q)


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


def test_balanced_weights_favour_the_rare_region():
    # 900 poses crowded near 0, 100 spread out: a crowded pose must weigh less
    rng = np.random.default_rng(0)
    q = np.concatenate([rng.normal(0.0, 0.05, (900, 2)), rng.uniform(-1.0, 1.0, (100, 2))])
    ranges = np.array([[-1.0, 1.0], [-1.0, 1.0]])
    w = balanced_weights(q, ranges)
    assert w.shape == (1000,) and np.isclose(w.sum(), 1.0) and (w > 0).all()
    assert w[900:].sum() > 0.3  # the sparse tenth of the set gets far more than a tenth of the draws
    assert np.array_equal(w, balanced_weights(q, ranges))  # no randomness inside
    # blocks of 2,048 rows give the same weights as one block would
    big = rng.uniform(-1.0, 1.0, (2100, 2))
    wb = balanced_weights(big, ranges)
    d = np.linalg.norm(big[:, None] - big[None], axis=2) / 2.0
    r = np.median(np.sort(d, axis=1)[:, 20])
    ref = 1.0 / (d <= r).sum(1)
    assert np.allclose(wb, ref / ref.sum())


def test_balanced_targets_draw_rare_humanoid_poses_more_often():
    from mirrorlab.envs import make

    agent = get_agent("humanoid")
    pool = pose_pool(agent, "train").q
    elbow = 2  # the first arm's elbow: a fully bent one is rare under random movement
    lo, hi = agent.ranges[elbow]
    bent_at = lo + 0.85 * (hi - lo)
    assert (pool[:, elbow] > bent_at).mean() < 0.05  # rare in the pool the targets come from
    shares = {}
    for targets in ("visited", "balanced"):
        env = make("humanoid", obs_keys=("state",), targets=targets)
        env.reset(seed=0)
        draws = np.array([env.unwrapped.sample_target() for _ in range(2000)])
        env.close()
        inside = np.all((draws >= agent.ranges[:, 0] - 1e-9) & (draws <= agent.ranges[:, 1] + 1e-9), axis=1)
        assert inside.all()
        shares[targets] = (draws[:, elbow] > bent_at).mean()
    assert shares["balanced"] > 1.5 * shares["visited"]
