import numpy as np
import pytest
import torch

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.evaluation.still import evaluate_poses


class StillPolicy:
    """Never moves: a duck-typed stand-in for a trained policy."""

    obs_keys = ("state", "target_state")

    def act(self, obs, deterministic=True):
        return torch.zeros(obs["state"].shape[0], 2)


def test_a_pose_counts_after_hold_consecutive_frames_under_the_threshold():
    r = evaluate_poses(StillPolicy(), poses=4, seed=0, threshold=10.0, hold=50)
    assert (r.reached, r.attempted) == (4, 4)
    assert r.frames_to_reach == [50, 50, 50, 50]  # the target changes as soon as it is reached


def test_an_unreached_pose_is_tried_for_max_frames():
    r = evaluate_poses(StillPolicy(), poses=3, seed=0, threshold=1e-6, max_frames=40)
    assert r.reached == 0 and r.frames_to_reach == [None] * 3
    assert [len(t) for t in r.traces] == [40, 40, 40]


def test_sum_abs_potential_is_never_below_the_euclidean_one():
    e = evaluate_poses(StillPolicy(), poses=3, seed=2, max_frames=5)
    s = evaluate_poses(StillPolicy(), poses=3, seed=2, max_frames=5, potential="sum-abs")
    assert all(np.all(np.array(a) >= np.array(b) - 1e-12) for a, b in zip(s.traces, e.traces))


def test_same_seed_same_targets_and_other_seed_other_targets():
    a = evaluate_poses(StillPolicy(), poses=3, seed=4, max_frames=2)
    b = evaluate_poses(StillPolicy(), poses=3, seed=4, max_frames=2)
    c = evaluate_poses(StillPolicy(), poses=3, seed=5, max_frames=2)
    assert a.traces == b.traces and a.traces != c.traces


def test_unknown_potential_and_target_source():
    with pytest.raises(MirrorlabError, match="unknown potential"):
        evaluate_poses(StillPolicy(), poses=1, potential="manhattan")
    with pytest.raises(MirrorlabError, match="unknown target source"):
        evaluate_poses(StillPolicy(), poses=1, targets="oracle")


def test_lanes_try_the_same_poses_as_one_pose_at_a_time():
    # a trained policy, so poses end at different frames and the lanes fall out of step
    from mirrorlab.core.paths import DATA
    from mirrorlab.learning.loaders import load_policy

    policy, ckpt = load_policy(DATA / "reacher-modular" / "last.pt")
    one = evaluate_poses(policy, "reacher", ckpt["env_kwargs"], poses=12, seed=7, lanes=1)
    five = evaluate_poses(policy, "reacher", ckpt["env_kwargs"], poses=12, seed=7, lanes=5)
    assert len(set(f for f in one.frames_to_reach)) > 3  # the lanes did fall out of step
    assert five.frames_to_reach == one.frames_to_reach
    assert np.allclose(np.concatenate(five.traces), np.concatenate(one.traces), atol=1e-5)


def test_lanes_must_be_positive():
    with pytest.raises(MirrorlabError, match="lanes 0 must be at least 1"):
        evaluate_poses(StillPolicy(), poses=1, lanes=0)


def test_pixel_and_exact_policies_run_in_lanes_by_default_and_stand_ins_one_pose_at_a_time(monkeypatch):
    from mirrorlab.evaluation import still as evaluation

    class StillPixelPolicy(StillPolicy):
        obs_keys = ("state", "target_state", "image", "target_image")

    made = []
    real = evaluation.make_test_env
    monkeypatch.setattr(evaluation, "make_test_env", lambda *a, **k: made.append(1) or real(*a, **k))
    evaluate_poses(StillPolicy(), poses=3, max_frames=2)
    assert len(made) == 1
    made.clear()
    r = evaluate_poses(StillPixelPolicy(), poses=evaluation.PIXEL_LANES + 2, max_frames=2)
    assert len(made) == evaluation.PIXEL_LANES and r.attempted == evaluation.PIXEL_LANES + 2
    made.clear()  # a torch state policy evaluated exactly (float64): in lanes too
    from mirrorlab.learning.loaders import load_policy
    from mirrorlab.core.paths import DATA

    policy, ckpt = load_policy(DATA / "reacher-modular" / "last.pt")
    evaluate_poses(policy, "reacher", ckpt["env_kwargs"], poses=4, max_frames=2)
    assert len(made) == 4
    made.clear()  # ... and one pose at a time in float32, where a batch would move some counts
    evaluate_poses(policy, "reacher", ckpt["env_kwargs"], poses=4, max_frames=2, exact=False)
    assert len(made) == 1


@pytest.mark.parametrize("run, kwargs", [
    ("pepper-run1/best.pt", {"pose_set": "hurray", "poses": 2}),  # hovers at the threshold
    ("reacher-semi-modular/best.pt", {"poses": 3}),  # convolutions, 3 poses side by side
])
def test_an_evaluation_is_the_same_with_another_thread_count(run, kwargs):
    """Exact (float64) evaluation: the count and every frame's potential do not depend on the threads."""
    import torch

    from mirrorlab.evaluation.still import evaluate_poses
    from mirrorlab.core.paths import DATA
    from mirrorlab.learning.loaders import load_policy

    policy, ckpt = load_policy(DATA / run)
    threads = torch.get_num_threads()
    results = []
    try:
        for n in (1, 2):
            torch.set_num_threads(n)
            results.append(evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], seed=2026, **kwargs))
    finally:
        torch.set_num_threads(threads)
    one, two = results
    assert one.reached == two.reached and one.frames_to_reach == two.frames_to_reach
    assert one.traces == two.traces  # bit for bit
    assert one.settings["precision"] == "float64"


class StillPepper(StillPolicy):
    def act(self, obs, deterministic=True):
        return torch.zeros(obs["state"].shape[0], 12)


def test_start_noise_moves_each_start_within_the_ranges_and_keeps_the_targets():
    from mirrorlab import envs
    from mirrorlab.envs.pepper import STAND_INIT
    from mirrorlab.evaluation.still import pose_schedule

    env = envs.make("pepper", obs_keys=("state", "target_state"))
    try:
        plain, moved = pose_schedule(env, 4, 3), pose_schedule(env, 4, 3, start_noise=0.1)
    finally:
        env.close()
    low, high = envs.get_agent("pepper").ranges.T
    for (s0, t0), (s1, t1) in zip(plain, moved):
        assert np.array_equal(s0, STAND_INIT) and np.array_equal(t0, t1)  # Pepper starts at StandInit exactly
        assert np.all(np.abs(s1 - s0) <= 0.1 + 1e-12) and np.all((low <= s1) & (s1 <= high)) and np.any(s1 != s0)
    assert len({tuple(s) for s, _ in moved}) == 4


def test_tries_at_a_named_pose_differ_only_with_start_noise():
    same = evaluate_poses(StillPepper(), "pepper", poses=3, seed=1, max_frames=3, pose_set="hurray")
    moved = evaluate_poses(StillPepper(), "pepper", poses=3, seed=1, max_frames=3, pose_set="hurray",
                           start_noise=0.1)
    assert same.traces[0] == same.traces[1] == same.traces[2]  # one episode, three times
    assert len({t[0] for t in moved.traces}) == 3 and moved.settings["start_noise"] == 0.1
    with pytest.raises(MirrorlabError, match="start_noise -0.1"):
        evaluate_poses(StillPepper(), "pepper", poses=1, start_noise=-0.1)
