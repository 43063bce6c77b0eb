import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import TimeLimit

import mirrorlab  # noqa: F401  (registers the envs)
from mirrorlab.training.curricula import RetryMissed
from mirrorlab.envs import make
from mirrorlab.core.errors import MirrorlabError

STATE_ONLY = ("state", "target_state")


def test_check_env_passes_with_images():
    env = gym.make("mirrorlab/Reacher-v0", render_mode="rgb_array")
    check_env(env.unwrapped)
    env.close()


def test_observation_layout():
    env = make("reacher", image_size=24)
    obs, info = env.reset(seed=0)
    assert obs["state"].shape == (6,) and obs["state"].dtype == np.float32
    assert obs["target_state"].shape == (4,)
    assert obs["image"].shape == (3, 24, 24) and obs["image"].dtype == np.uint8
    assert obs["target_image"].shape == (3, 24, 24)
    # the start pose is the arm stretched along x: elbow at (0.2, 0), hand at (0.4, 0)
    assert np.allclose(obs["state"][:4], [0.2, 0.0, 0.4, 0.0], atol=0.01)
    # the images show something: the arm is not the background colour everywhere
    assert obs["image"].std() > 5 and not np.array_equal(obs["image"], obs["target_image"])
    env.close()


def test_render_shows_agent_and_target_side_by_side():
    env = make("reacher", render_mode="rgb_array", render_size=100)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (100, 204, 3) and frame.dtype == np.uint8
    env.close()


def test_images_are_rendered_only_when_asked(monkeypatch):
    from mirrorlab.envs.world import PybulletWorld

    calls = []
    original = PybulletWorld.render
    monkeypatch.setattr(PybulletWorld, "render", lambda self, size: calls.append(size) or original(self, size))
    env = make("reacher", obs_keys=STATE_ONLY)
    env.reset(seed=0)
    for _ in range(20):
        env.step(env.action_space.sample())
    assert calls == []
    env.close()
    env = make("reacher")
    env.reset(seed=0)
    for _ in range(20):
        env.step(env.action_space.sample())
    # one agent image per frame, and the target image only once for its target
    assert len(calls) == 21 + 1
    env.close()


def test_the_first_reward_is_measured_against_the_new_target():
    env = make("reacher", obs_keys=STATE_ONLY, reward="velocity")
    _, info = env.reset(seed=1)
    d0 = info["potential"]
    d_direct = float(np.linalg.norm(env.unwrapped.world.features() - env.unwrapped.target_features))
    assert d0 == pytest.approx(d_direct)
    _, r, _, _, info = env.step(np.zeros(2))
    assert r == pytest.approx(d0 - info["potential"])
    env.close()


def test_episode_is_truncated_after_episode_frames():
    env = make("reacher", obs_keys=STATE_ONLY, episode_frames=7)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2))[3] for _ in range(7)]
    assert flags == [False] * 6 + [True]
    env.close()


def test_same_seed_same_episode():
    def rollout():
        env = make("reacher", obs_keys=STATE_ONLY)
        obs, _ = env.reset(seed=42)
        out = [obs["target_state"]]
        for a in np.linspace(-1, 1, 30):
            out.append(env.step(np.array([a, -a]))[0]["state"])
        env.close()
        return np.concatenate(out)

    assert np.array_equal(rollout(), rollout())


def test_uniform_and_visited_targets_differ_and_stay_in_reach():
    for targets in ("visited", "uniform"):
        env = make("reacher", obs_keys=STATE_ONLY, targets=targets)
        ts = np.array([env.reset(seed=i)[0]["target_state"] for i in range(30)])
        env.close()
        hands = np.linalg.norm(ts[:, 2:], axis=1)
        assert hands.max() <= 0.4 + 1e-6
        assert ts.std(0).min() > 0.05  # spread over the workspace, not near the start pose


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs(mode):
    envs = gym.make_vec("mirrorlab/Reacher-v0", num_envs=2, vectorization_mode=mode, obs_keys=STATE_ONLY)
    obs, _ = envs.reset(seed=0)
    assert obs["state"].shape == (2, 6)
    for _ in range(5):
        obs, r, term, trunc, _ = envs.step(envs.action_space.sample())
    assert r.shape == (2,)
    envs.close()


def test_stable_baselines3_trains_with_multi_input_policy():
    sb3 = pytest.importorskip("stable_baselines3")
    env = gym.make("mirrorlab/Reacher-v0", image_size=36)
    model = sb3.PPO("MultiInputPolicy", env, n_steps=64, batch_size=32, n_epochs=1, verbose=0, device="cpu")
    model.learn(total_timesteps=128)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert action.shape == (2,)
    env.close()


@pytest.mark.parametrize("action, message", [
    (np.zeros(3), r"action of shape \(3,\) for reacher: expected shape \(2,\)"),
    (np.array([np.nan, 0.0]), "holds NaN or inf"),
])
def test_bad_actions_give_one_line_errors(action, message):
    env = make("reacher", obs_keys=STATE_ONLY)
    env.reset(seed=0)
    with pytest.raises(MirrorlabError, match=message) as e:
        env.unwrapped.step(action)
    assert "\n" not in str(e.value)
    env.close()


def test_bad_env_options():
    with pytest.raises(MirrorlabError, match="unknown env 'pendulum'"):
        make("pendulum")
    with pytest.raises(MirrorlabError, match="unknown target sampling"):
        make("reacher", targets="random")
    with pytest.raises(MirrorlabError, match="unknown observation keys"):
        make("reacher", obs_keys=("depth",))
    with pytest.raises(MirrorlabError, match="unknown reward"):
        make("reacher", reward="distance")


def test_reacher_joints_follow_the_thesis_armature_law():
    # A dq/dt = 2.5 a - b dq with A = b = 1 (the thesis's model): from rest under
    # constant torque, dq(T) = 2.5 a (1 - e^-T) and q(T) = 2.5 a (T - (1 - e^-T))
    import math

    env = make("reacher", obs_keys=STATE_ONLY, armature=1.0).unwrapped
    env.reset(seed=0)
    env.world.set_pose(np.zeros(2))
    for _ in range(60):
        env.step(np.array([1.0, -0.5]))
    q, qd = env.world.joint_state()
    T = 60 * 0.0165
    w = np.array([2.5, -1.25])
    assert qd == pytest.approx(w * (1 - math.exp(-T)), rel=1e-6)
    assert q == pytest.approx(w * (T - (1 - math.exp(-T))), rel=1e-6)
    env.close()


def test_project_puts_key_points_on_the_drawn_arm():
    """world.project (used to draw key points on pictures) agrees with what render draws."""
    import numpy as np

    from mirrorlab.envs import get_agent
    from mirrorlab.envs.world import PybulletWorld

    world = PybulletWorld(get_agent("reacher"))
    try:
        world.set_pose(np.array([0.7, -1.2]))
        img = world.render(80)
        px = world.project(world.key_points(), 80).round().astype(int)
        for col, row in px:
            assert img[:, row - 1:row + 2, col - 1:col + 2].mean() < 200  # on the arm, not the white background
        assert world.project(np.zeros((1, 3)), 80).round().tolist() == [[40, 40]]  # the base is in the middle
    finally:
        world.close()


def test_retry_missed_hands_a_missed_target_to_the_next_episode():
    def targets(retry, steer):
        """Targets of 12 short episodes; steer=True drives the arm onto its target before the end."""
        env = RetryMissed(TimeLimit(make("reacher", obs_keys=STATE_ONLY), max_episode_steps=3), retry)
        env.reset(seed=3)
        out = []
        for _ in range(12):
            out.append(env.unwrapped.target_q.copy())
            for _ in range(3):
                if steer:  # put the arm on the target: the episode ends with its target reached
                    env.unwrapped.world.set_pose(env.unwrapped.target_q)
                env.step(np.zeros(2))
            env.reset()
        env.close()
        return np.array(out)

    def repeats(ts):
        return int(np.sum(np.all(np.isclose(ts[1:], ts[:-1]), axis=1)))

    assert repeats(targets(0.0, steer=False)) == 0  # the default: a new target every episode
    assert repeats(targets(0.9, steer=True)) == 0  # reached targets are never retried
    assert repeats(targets(0.9, steer=False)) >= 7  # missed ones come back (about 9 in 10)
    with pytest.raises(MirrorlabError, match="retry_missed 1.0 must be a probability in"):
        RetryMissed(make("reacher"), 1.0)


def test_retry_missed_draws_what_the_env_would_draw_without_it():
    """A curriculum must not change the episodes it does not retry: the wrapped env's targets are
    the plain env's until the first retry, and its draws come from the env's own generator."""
    def targets(env):
        env.reset(seed=5)
        out = []
        for _ in range(6):
            out.append(env.unwrapped.target_q.copy())
            for _ in range(2):
                env.unwrapped.world.set_pose(env.unwrapped.target_q)  # every target reached: no retry
                env.step(np.zeros(2))
            env.reset()
        env.close()
        return np.array(out)

    plain = targets(TimeLimit(make("reacher", obs_keys=STATE_ONLY), max_episode_steps=2))
    wrapped = targets(RetryMissed(TimeLimit(make("reacher", obs_keys=STATE_ONLY), max_episode_steps=2), 0.9))
    assert np.array_equal(plain, wrapped)


def test_retarget_gives_the_episode_just_reset_another_target():
    env = make("reacher", obs_keys=("state", "target_state")).unwrapped
    obs, info = env.reset(seed=0)
    q = env.sample_target()
    obs2, info2 = env.retarget(q)
    assert np.array_equal(env.target_q, q) and not np.array_equal(obs["target_state"], obs2["target_state"])
    assert info2["potential"] == pytest.approx(np.linalg.norm(env.features - env.target_features))
    env.close()


@pytest.mark.parametrize("name", ["reacher", "humanoid", "pepper"])
def test_an_episode_does_not_depend_on_the_one_before(name):
    # pose evaluation relies on it: a pose's outcome is its start, target and actions', whichever
    # episodes its world ran before (the lanes run poses in other worlds than one-at-a-time does)
    def episode(env, actions):
        env.reset(options={"start_pose": start, "target_pose": target})
        for a in actions:
            env.step(a)
        return env.world.joint_state()

    env = make(name, obs_keys=("state", "target_state"), targets="uniform").unwrapped  # no pose pool to build
    env.reset(seed=0)
    start, target = env.start_q.copy(), env.target_q.copy()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (40, env.agent.n_joints))
    first = episode(env, actions)
    env.reset(seed=5)
    for a in rng.uniform(-1, 1, (60, env.agent.n_joints)):
        env.step(a)
    again = episode(env, actions)
    fresh = make(name, obs_keys=("state", "target_state"), targets="uniform").unwrapped
    elsewhere = episode(fresh, actions)
    for q in (again, elsewhere):
        assert all(np.array_equal(x, y) for x, y in zip(first, q))
