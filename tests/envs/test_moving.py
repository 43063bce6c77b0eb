"""Moving targets: the sequence pools, the moving-target mode, the tracking inputs and metrics,
and ``evaluate --moving``."""
import csv
import json
import math

import numpy as np
import pytest
import torch

from conftest import ROOT
from mirrorlab import envs as mirror_envs
from mirrorlab.__main__ import main
from mirrorlab.training.curricula import RetryMissed
from mirrorlab.envs import get_agent
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs.moving import HISTORY_FRAMES, MOVING_SCHEDULE, TargetMotion, check_moving
from mirrorlab.envs.sequences import (SEQUENCE_COUNT, SEQUENCE_FRAMES, SEQUENCE_HOLD, SEQUENCE_SEEDS, SequenceSet,
                                 record_sequence, sequence_meta, sequence_path, sequence_pool)
from mirrorlab.evaluation.tracking import (distance, fraction_under, lag, lag_curve, mean_potential, targets_reached)

STATIC = str(ROOT / "data" / "reacher-modular" / "last.pt")  # Table 8's modular reacher


def _features(env, q):
    """The pose features (F,) of joint angles ``q``, as the mirror computes them."""
    env.mirror.set_pose(np.asarray(q, np.float64))
    return env.mirror.features()


# --- the sequence pools -----------------------------------------------------

def test_only_the_test_sequence_pools_ship_and_a_train_pool_is_made_on_demand():
    agent = get_agent("reacher")
    for name in ("reacher", "humanoid", "pepper"):
        assert sequence_path(name, "test").is_file() and not sequence_path(name, "train").exists()
    train = sequence_pool(agent, "train")
    assert train.q.shape == (SEQUENCE_COUNT, SEQUENCE_FRAMES, agent.n_joints) and train.meta == sequence_meta("train")
    np.testing.assert_allclose(train.q[3, :40], record_sequence(agent, 40, (SEQUENCE_SEEDS["train"], 3), SEQUENCE_HOLD),
                               rtol=0, atol=1e-6)


@pytest.mark.parametrize("split", ["test"])
@pytest.mark.parametrize("name", ["reacher", "humanoid", "pepper"])
def test_the_shipped_sequence_pools_are_remade_from_their_seed(name, split):
    # sequence i is recorded alone from seed (pool seed, i): its first 40 frames made afresh must be the file's
    agent = get_agent(name)
    shipped = SequenceSet.load(sequence_path(name, split), agent)
    assert shipped.q.shape == (SEQUENCE_COUNT, SEQUENCE_FRAMES, agent.n_joints) and shipped.q.dtype == np.float32
    assert shipped.meta == sequence_meta(split)
    for i in (0, 57):
        fresh = record_sequence(agent, 40, (SEQUENCE_SEEDS[split], i), SEQUENCE_HOLD)
        np.testing.assert_allclose(shipped.q[i, :40], fresh, rtol=0, atol=1e-6)
    other = record_sequence(agent, 40, (SEQUENCE_SEEDS[split] + 1, 0), SEQUENCE_HOLD)
    assert np.abs(shipped.q[0, :40] - other).max() > 1e-3  # another seed is another movement
    assert sequence_pool(agent, split).q is not None and np.array_equal(sequence_pool(agent, split).q, shipped.q)


def test_the_train_and_test_pools_differ_and_a_sequence_is_connected():
    agent = get_agent("reacher")
    train, test = sequence_pool(agent, "train"), sequence_pool(agent, "test")
    assert np.abs(train.q[:, :50] - test.q[:, :50]).max() > 0.1
    # connected poses: one frame of movement apart, never a jump (the reacher's joints move < 0.2 rad a frame)
    assert np.abs(np.diff(test.q, axis=1)).max() < 0.2


def test_a_sequence_file_of_another_agent_or_a_pose_file_is_refused(tmp_path):
    with pytest.raises(MirrorlabError, match="is for agent 'humanoid', not 'reacher'"):
        SequenceSet.load(sequence_path("humanoid", "test"), get_agent("reacher"))
    with pytest.raises(MirrorlabError, match="not sequences"):
        SequenceSet.load(ROOT / "data" / "poses" / "reacher-test.npz", get_agent("reacher"))
    with pytest.raises(MirrorlabError, match="unknown sequence set"):
        sequence_pool(get_agent("reacher"), "nope")


# --- the moving-target mode ---------------------------------------------------

@pytest.mark.parametrize("n", [1, 3, 7])
def test_the_target_advances_exactly_every_n_frames_and_the_agent_is_never_reset(n):
    frames = 45
    env = mirror_envs.make("reacher", moving=n, sequences="test", episode_frames=frames).unwrapped
    seq = env.sequences.q[4]
    obs, info = env.reset(seed=0, options={"sequence": 4, "sequence_start": 2})
    assert info["target_index"] == 2 and np.allclose(env.target_q, seq[2])
    # a second body, moved only by the same actions: the env's body must stay with it (no reset, no teleport)
    from mirrorlab.envs.world import PybulletWorld

    shadow = PybulletWorld(env.agent)
    shadow.set_pose(*env.world.joint_state())
    rng = np.random.default_rng(0)
    for t in range(frames):
        action = rng.uniform(-1, 1, 2)
        obs, reward, terminated, truncated, info = env.step(action)
        env.agent.actuator.frame(shadow, action, env.agent.physics.frame_skip)
        # during frame t the target was pose 2 + t // n; after it, the next one if n frames have passed
        assert info["target_index"] == 2 + t // n
        assert np.array_equal(env.target_q, seq[2 + (t + 1) // n].astype(np.float64))
        assert np.allclose(obs["target_state"], _features(env, seq[2 + (t + 1) // n]), atol=1e-6)
        assert not terminated and truncated == (t == frames - 1)
        np.testing.assert_array_equal(env.world.joint_state()[0], shadow.joint_state()[0])
    shadow.close()
    env.close()


@pytest.mark.parametrize("n", [1, 3])
def test_the_privileged_target_joint_velocity_is_the_targets_last_step_per_frame(n):
    """target_joint_velocity (what a teacher that leads reads): the target's last change of joint angles over the
    frames the pose before it was shown, zero before the first change and once a new pose is overdue."""
    env = mirror_envs.make("humanoid", moving=n, sequences="test", episode_frames=12,
                           obs_keys=("state", "target_state", "target_joint_velocity")).unwrapped
    seq = env.sequences.q[3].astype(np.float64)
    obs, _ = env.reset(seed=0, options={"sequence": 3, "sequence_start": 0})
    assert np.array_equal(obs["target_joint_velocity"], np.zeros(6))
    for t in range(10):
        obs, *_ = env.step(np.zeros(6))
        shown = (t + 1) // n  # the pose shown after frame t
        want = (seq[shown] - seq[shown - 1]) / n if shown >= 1 else np.zeros(6)
        np.testing.assert_allclose(obs["target_joint_velocity"], want, atol=1e-6)
    env.close()


def test_a_shared_target_picture_is_the_picture_a_render_makes():
    """Inside shared_target_pictures a second env shown the same moving target gets the first one's pictures,
    and they equal what rendering the pose gives; outside it nothing is kept."""
    from mirrorlab.envs import mirror

    def pictures(env, k=12):
        obs, _ = env.reset(seed=0, options={"sequence": 3, "sequence_start": 0})
        out = [obs["target_image"]]
        for _ in range(k):
            obs, *_ = env.step(np.zeros(2))
            out.append(obs["target_image"])
        return out

    keys = ("state", "target_state", "target_image")
    fresh = pictures(mirror_envs.make("reacher", moving=1, sequences="test", obs_keys=keys).unwrapped)
    with mirror.shared_target_pictures():
        first = pictures(mirror_envs.make("reacher", moving=1, sequences="test", obs_keys=keys).unwrapped)
        assert len(mirror._PICTURES) == 13  # the first pose and the 12 it moved on to, one picture each
        again = pictures(mirror_envs.make("reacher", moving=1, sequences="test", obs_keys=keys).unwrapped)
    assert mirror._PICTURES is None
    for a, b, c in zip(fresh, first, again):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
    assert not np.array_equal(fresh[0], fresh[-1])  # the target moved: the pictures are of different poses


def test_a_still_target_never_moves_and_the_sequence_end_holds():
    env = mirror_envs.make("reacher", moving=math.inf, sequences="test", episode_frames=30).unwrapped
    env.reset(seed=0, options={"sequence": 1, "sequence_start": 100})
    for _ in range(30):
        _, _, _, _, info = env.step(np.zeros(2))
        assert info["target_index"] == 100
    env.close()
    env = mirror_envs.make("reacher", moving=1, sequences="test", episode_frames=10).unwrapped
    env.reset(seed=0, options={"sequence": 0, "sequence_start": SEQUENCE_FRAMES - 3})
    shown = [env.step(np.zeros(2))[4]["target_index"] for _ in range(10)]
    assert shown == [297, 298] + [299] * 8  # after the last pose the target stays


def test_training_draws_a_rate_per_episode_and_a_first_pose_that_keeps_the_target_moving():
    env = mirror_envs.make("reacher", moving=MOVING_SCHEDULE, sequences="train").unwrapped
    env.reset(seed=3)
    seen = {}
    for _ in range(60):
        env.reset()
        seen.setdefault(env.rate, set()).add(env.target_index)
    assert set(seen) == set(MOVING_SCHEDULE)
    assert seen[1] == {0}  # 300 frames at n = 1 need all 300 poses: the first one
    assert max(seen[math.inf]) > 100 and max(seen[10]) <= SEQUENCE_FRAMES - 30
    env.close()


@pytest.mark.parametrize("bad", [0, -1, 1.5, "fast", (), True])
def test_a_bad_rate_is_refused(bad):
    with pytest.raises(MirrorlabError, match="moving"):
        check_moving(bad)
    with pytest.raises(MirrorlabError, match="still targets"):
        RetryMissed(mirror_envs.make("reacher", moving=1), 0.5)


# --- the tracking inputs ------------------------------------------------------

def test_target_velocity_is_the_last_two_target_states_differenced_per_frame():
    n = 3
    env = mirror_envs.make("reacher", obs_keys=("state", "target_state", "target_velocity", "target_history"),
                           moving=n, sequences="test", episode_frames=20).unwrapped
    seq = env.sequences.q[0]
    obs, _ = env.reset(seed=0, options={"sequence": 0, "sequence_start": 0})
    assert not obs["target_velocity"].any()  # nothing moved yet
    f = [_features(env, q) for q in seq[:8]]  # (F,) per pose
    for t in range(1, 20):
        obs, *_ = env.step(np.zeros(2))
        j = t // n  # the pose shown now
        expected = (f[j] - f[j - 1]) / n if j >= 1 else np.zeros(4)
        np.testing.assert_allclose(obs["target_velocity"], expected, atol=1e-6)
        history = [f[max(t - k, 0) // n] for k in range(HISTORY_FRAMES)]
        np.testing.assert_allclose(obs["target_history"], np.concatenate(history), atol=1e-6)
    env.close()


def test_target_motion_counts_the_frames_between_changes_and_stops_when_the_target_does():
    m = TargetMotion(2)
    m.reset(np.array([0.0, 0.0]))
    for _ in range(4):
        m.step(np.array([0.0, 0.0]))
    m.step(np.array([1.0, 2.0]))  # shown for 5 frames before it changed
    np.testing.assert_allclose(m.velocity, [0.2, 0.4])
    for _ in range(5):
        m.step(np.array([1.0, 2.0]))
    np.testing.assert_allclose(m.velocity, [0.2, 0.4])  # 5 frames: the next pose is due, not late
    m.step(np.array([1.0, 2.0]))
    assert not m.velocity.any()  # overdue: the target stopped


def test_under_understanding_the_tracking_inputs_come_from_the_guesses():
    from mirrorlab.learning.understanding import UnderstoodTargets

    class MeanColour(torch.nn.Module):
        """A stand-in understanding network: the picture's mean colour, repeated (B, 4)."""

        def forward(self, image):
            return image.double().mean(dim=(1, 2, 3))[:, None].repeat(1, 4) / 255

    base = mirror_envs.make("reacher", obs_keys=("state", "target_image"), moving=1, sequences="test",
                            episode_frames=12)
    env = UnderstoodTargets(base, MeanColour(), tracking=("target_velocity",))
    obs, _ = env.reset(seed=0, options={"sequence": 0, "sequence_start": 150})
    shown, previous, changes = obs["target_state"].astype(np.float64), None, 0
    frames = 0  # frames the guess now shown has been shown
    for _ in range(12):
        obs, *_ = env.step(np.zeros(2))
        guess = obs["target_state"].astype(np.float64)
        frames += 1
        if not np.array_equal(guess, shown):
            changes += 1
            np.testing.assert_allclose(obs["target_velocity"], (guess - shown) / frames, atol=1e-6)
            shown, frames = guess, 0
        assert abs(obs["target_velocity"][0] - obs["target_velocity"][1]) < 1e-7  # the guess's, not the truth's
    assert changes >= 6  # the picture, and so the guess, changed as the target moved
    env.close()


def test_the_tracking_network_has_its_own_count_and_the_static_ones_keep_table_5():
    from mirrorlab.learning.networks import APPROACHES, NETWORKS, TrackingNet, count_parameters, make_network

    assert "tracking" not in APPROACHES and NETWORKS["tracking"] is TrackingNet
    counts = {}
    for name in ("reacher", "humanoid", "pepper"):
        env = mirror_envs.make(name, obs_keys=TrackingNet.obs_keys)
        counts[name] = (count_parameters(make_network("tracking", env.observation_space, env.action_space)),
                        count_parameters(make_network("modular", env.observation_space, env.action_space)))
        env.close()
    assert counts == {"reacher": (70_403, 69_379), "humanoid": (78_599, 75_527), "pepper": (81_677, 78_605)}


# --- the tracking metrics -----------------------------------------------------

def test_the_metrics_of_a_hand_made_trajectory():
    # a target on a circle, one step of 0.1 rad a frame; the agent exactly 3 frames behind it
    t = np.arange(120)
    target = np.stack([np.cos(0.1 * t), np.sin(0.1 * t)], axis=1)  # (120, 2) m
    agent = target[np.maximum(t - 3, 0)]
    assert lag(agent, target) == 3
    curve = lag_curve(agent, target, max_lag=10)
    assert curve[3] == 0.0 and curve[0] == pytest.approx(2 * np.sin(0.15))  # the chord of 0.3 rad
    assert lag(target, target) == 0 and lag(target[np.maximum(t - 12, 0)], target, max_lag=10) == 10

    # potential of one sequence at n = 10: 20 frames of approach (not counted), then targets 2..11
    potential = np.full(120, 0.5)
    potential[20:30] = 0.05  # target 2: under the threshold all its 10 frames
    potential[35] = 0.09  # target 3: under at one frame
    potential[40:50] = 0.1  # target 4: at the threshold, not under it
    potential[60:90] = 0.02  # targets 6, 7, 8
    # frames after 20: 100; under 0.1: 10 + 1 + 30 = 41
    assert fraction_under(potential) == pytest.approx(41 / 100)
    assert mean_potential(potential) == pytest.approx((10 * 0.05 + 0.09 + 10 * 0.1 + 30 * 0.02 + 49 * 0.5) / 100)
    assert targets_reached(potential, 10) == pytest.approx(5 / 10)  # 2, 3, 6, 7, 8 of targets 2..11
    # n = 7: targets 3..16 (frames 21..118); under at 3 (21-27), 4 (28-29), 5 (35), 8 (60-62), 9, 10, 11, 12 (84-89)
    assert targets_reached(potential, 7) == pytest.approx(8 / 14)
    both = np.stack([potential, np.zeros(120)])  # two sequences pooled: every frame weighs the same
    assert fraction_under(both) == pytest.approx((41 + 100) / 200)
    assert distance([3.0, -4.0], [0.0, 0.0]) == 5.0 and distance([3.0, -4.0], [0.0, 0.0], "sum-abs") == 7.0


# --- evaluate --moving --------------------------------------------------------

def test_evaluate_moving_reports_the_metrics_and_writes_a_trace_that_gives_them_again(tmp_path, capsys):
    code = main(["evaluate", STATIC, "--moving", "10", "--sequences", "2", "--json", "--trace",
                 str(tmp_path / "trace.csv"), "--plot", str(tmp_path / "plot.png")])
    out = capsys.readouterr().out
    assert code == 0
    summary = json.loads(out)
    assert summary["frames_per_sequence"] == SEQUENCE_FRAMES * 10 and summary["sequences"] == 2
    assert summary["precision"] == "float64" and summary["targets_reached"] is not None
    # a still-target network is evaluated as the thesis did, and the output says so
    assert summary["tracking_input"].startswith("none: a still-target policy, evaluated as the thesis did")
    with open(tmp_path / "trace.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 3000 and (tmp_path / "plot.png").stat().st_size > 0
    potential = np.array([float(r["potential"]) for r in rows]).reshape(2, 3000)
    agent = np.array([[float(r[f"agent_{i}"]) for i in range(4)] for r in rows]).reshape(2, 3000, 4)
    target = np.array([[float(r[f"target_{i}"]) for i in range(4)] for r in rows]).reshape(2, 3000, 4)
    assert [int(r["target"]) for r in rows[:25]] == [t // 10 for t in range(25)]
    assert fraction_under(potential) == pytest.approx(summary["fraction_under_threshold"], abs=1e-4)
    assert mean_potential(potential) == pytest.approx(summary["mean_potential"], abs=1e-4)
    assert targets_reached(potential, 10) == pytest.approx(summary["targets_reached"], abs=1e-4)
    assert lag(agent, target) == summary["lag_frames"]
    np.testing.assert_allclose(np.linalg.norm(agent - target, axis=2), potential, atol=1e-5)


def test_a_tracking_policy_is_evaluated_on_its_tracking_input_exactly():
    from mirrorlab.learning.settings import get_preset
    from mirrorlab.evaluation.tracking import evaluate_moving
    from mirrorlab.learning.policies import build_policy

    env = mirror_envs.make("reacher", obs_keys=("state", "target_state", "target_velocity"))
    torch.manual_seed(0)
    policy = build_policy("tracking", env.observation_space, env.action_space, get_preset("tuned"))
    env.close()
    runs = [evaluate_moving(policy, "reacher", {"reward": "velocity"}, moving=1, sequences=1) for _ in range(2)]
    assert runs[0].summary()["tracking_input"] == "target_velocity"
    assert np.array_equal(runs[0].potential, runs[1].potential)  # float64: the same every time
    assert runs[0].summary()["targets_reached"] is None  # reported from n = 10


def test_sequences_side_by_side_give_the_one_lane_numbers():
    # the shipped tracker, 3 sequences at n = 3 in one lane and in two (the second group holds one sequence):
    # the same start poses, every frame's potential the same to float64 rounding, the same summary
    from mirrorlab.learning.loaders import load_policy
    from mirrorlab.core.paths import DATA
    from mirrorlab.evaluation.tracking import evaluate_moving

    policy, ckpt = load_policy(DATA / "reacher-tracking" / "last.pt")
    one, two = (evaluate_moving(policy, "reacher", ckpt["env_kwargs"], moving=3, sequences=3, seed=4, lanes=k)
                for k in (1, 2))
    np.testing.assert_allclose(two.potential, one.potential, rtol=0, atol=1e-9)
    assert two.summary() == one.summary()
    with pytest.raises(MirrorlabError, match="lanes 0 must be at least 1"):
        evaluate_moving(policy, "reacher", ckpt["env_kwargs"], moving=3, sequences=1, lanes=0)


@pytest.mark.parametrize("argv, words", [
    (["--moving", "0"], "--moving: 0 is too small"),
    (["--moving", "1", "--sequence-set", str(sequence_path("humanoid", "test"))], "is for agent 'humanoid'"),
    (["--moving", "1", "--poses", "5"], "--poses: the pose protocol's"),
])
def test_bad_moving_input_is_one_line(argv, words, capsys):
    assert main(["evaluate", STATIC, *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and words in err, err


def test_a_short_tracking_training_run_lowers_the_mean_potential_at_n_1():
    # PPO (the tuned preset, 4 sync envs of 256 frames) on targets moving every frame, 16k frames: the mean
    # potential on 3 test sequences falls (measured with one torch thread, seed 1: 0.308 -> 0.184; seed 2:
    # 0.309 -> 0.244). One thread makes the run bit for bit the measured one.
    from mirrorlab.learning.networks import TrackingNet
    from mirrorlab.learning.ppo import PPO
    from mirrorlab.learning.settings import get_preset
    from mirrorlab.evaluation.tracking import evaluate_moving
    from mirrorlab.learning.policies import build_policy
    from mirrorlab.training.loop import make_envs

    torch.set_num_threads(1)
    torch.manual_seed(1)
    np.random.seed(1)
    config = get_preset("tuned", num_envs=4, rollout_steps=256, vector="sync")
    envs = make_envs("reacher", config.num_envs, "sync", obs_keys=TrackingNet.obs_keys, moving=1, sequences="train",
                     reward="velocity")
    policy = build_policy("tracking", envs.single_observation_space, envs.single_action_space, config)

    def mean_potential_at_1():
        return evaluate_moving(policy, "reacher", {"reward": "velocity"}, moving=1, sequences=3).summary()[
            "mean_potential"]

    before = mean_potential_at_1()
    try:
        PPO(envs, policy, config.ppo, total_frames=16_384, seed=1).learn()
    finally:
        envs.close()
    after = mean_potential_at_1()
    assert after < 0.75 * before, (before, after)
