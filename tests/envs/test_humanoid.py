"""The humanoid torso (``mirrorlab/Humanoid-v0``): spaces, body, and the thesis's trouble with joint limits."""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mirrorlab  # noqa: F401  (registers the envs)
from mirrorlab.envs import get_agent, make
from mirrorlab.envs.humanoid import HUMANOID, HumanoidEnv
from mirrorlab.envs.world import PybulletWorld
from mirrorlab.learning.networks import count_parameters, make_network
from mirrorlab.envs.poses import pose_pool

STATE_ONLY = ("state", "target_state")
LOW, HIGH = HUMANOID.ranges[:, 0], HUMANOID.ranges[:, 1]
AT_STOP = 0.02
"""rad: a joint this close to a stop counts as at it"""
STOP_GIVE = 0.02
"""rad: how far a joint stop lets a fast joint past it (one physics step's motion)"""


def distance_to_stops(q):
    """Per joint, radians from the nearer of its two stops (negative: past it)."""
    return np.minimum(q - LOW, HIGH - q)


@pytest.fixture
def world():
    w = PybulletWorld(HUMANOID)
    yield w
    w.close()


# --- the gymnasium interface -------------------------------------------------
def test_check_env_passes_unwrapped_and_made():
    env = HumanoidEnv(render_mode="rgb_array")
    check_env(env)
    env.close()
    env = gym.make("mirrorlab/Humanoid-v0", render_mode="rgb_array", image_size=64)
    with pytest.warns(UserWarning, match="wrapper"):  # the checker prefers raw envs, and says so
        check_env(env)
    env.close()


def test_short_name_and_spec():
    assert get_agent("humanoid") is HUMANOID
    env = make("humanoid", obs_keys=STATE_ONLY)
    assert isinstance(env.unwrapped, HumanoidEnv)
    env.close()


@pytest.mark.parametrize("image_size", [40, 64])
def test_observation_layout(image_size):
    env = make("humanoid", image_size=image_size)
    obs, _ = env.reset(seed=0)
    assert obs["state"].shape == (18,) and obs["state"].dtype == np.float32
    assert obs["target_state"].shape == (12,) and obs["target_state"].dtype == np.float32
    for key in ("image", "target_image"):
        assert obs[key].shape == (3, image_size, image_size) and obs[key].dtype == np.uint8
    assert env.action_space.shape == (6,)
    obs, *_ = env.step(env.action_space.sample())
    assert obs["state"].shape == (18,) and obs["image"].shape == (3, image_size, image_size)
    env.close()


def test_coordination_network_has_the_thesis_parameter_count():
    env = make("humanoid", obs_keys=STATE_ONLY)
    net = make_network("modular", env.observation_space, env.action_space)
    assert count_parameters(net) == 75_527  # Table 5
    env.close()


# --- the body ----------------------------------------------------------------
def test_key_points_of_the_hanging_arms(world):
    # all angles zero: arms straight down from the shoulders at y = -+0.17,
    # elbows 0.28 m and hands 0.53 m below them; order right elbow, right hand, left elbow, left hand
    world.set_pose(np.zeros(6))
    expected = [[0, -0.17, -0.28], [0, -0.17, -0.53], [0, 0.17, -0.28], [0, 0.17, -0.53]]
    assert world.key_points() == pytest.approx(np.array(expected), abs=1e-6)


@pytest.mark.parametrize("joint, moves", [
    (0, lambda hand: hand[0] > 0.5),                     # pitch + raises the arm forward
    (1, lambda hand: hand[1] < -0.17 - 0.5),             # roll + raises the (right) arm sideways, outwards
    (2, lambda hand: hand[0] > 0.2 and hand[2] > -0.3),  # elbow + bends the forearm forward
])
def test_positive_angles_move_the_arm_as_documented(world, joint, moves):
    q = np.zeros(6)
    q[joint] = np.pi / 2
    world.set_pose(q)
    assert moves(world.key_points()[1]), world.key_points()[1]


def test_key_points_make_sense_in_the_start_pose(world):
    world.set_pose(np.array(HUMANOID.start_pose))
    kp = world.key_points()
    for elbow, hand, shoulder in ((kp[0], kp[1], (0, -0.17, 0)), (kp[2], kp[3], (0, 0.17, 0))):
        assert np.linalg.norm(elbow - shoulder) == pytest.approx(0.28, abs=1e-6)
        assert np.linalg.norm(hand - shoulder) > np.linalg.norm(elbow - shoulder)
        assert np.linalg.norm(hand - elbow) == pytest.approx(0.25, abs=1e-6)
    # equal angles on both sides give mirror images: left = right with y negated
    mirrored = kp[:2] * np.array([1.0, -1.0, 1.0])
    assert kp[2:] == pytest.approx(mirrored, abs=1e-6)
    assert np.abs(kp).max() < HUMANOID.feature_bound


def test_arms_and_torso_collide(world):
    # hanging arms pushed inwards at full torque: the torso stops them long before the roll's stop (-0.4)
    world.set_pose(np.zeros(6))
    for _ in range(60):
        HUMANOID.actuator.frame(world, np.array([0, -1.0, 0, 0, -1.0, 0]), HUMANOID.physics.frame_skip)
    roll = world.joint_state()[0][[1, 4]]
    assert (roll > -0.15).all(), roll
    # arms stretched forward and crossed: the hands and forearms touch each other
    world.set_pose(np.array([1.57, -0.4, 0.0, 1.57, -0.4, 0.0]))
    world.c.performCollisionDetection()
    links = {c[3] for c in world.c.getContactPoints(world.body, world.body)}
    links |= {c[4] for c in world.c.getContactPoints(world.body, world.body)}
    left_hand = world.key_point_ids[3]
    right_hand = world.key_point_ids[1]
    assert {left_hand, right_hand} <= links


def test_explicit_damping_is_stable_in_every_pose(world):
    # TorqueActuator damps one physics step late (explicit Euler), which diverges where
    # damping * timestep * the largest eigenvalue of the inverse mass matrix exceeds 2
    rng = np.random.default_rng(0)
    b, dt = HUMANOID.actuator.damping, HUMANOID.physics.timestep
    worst = 0.0
    for _ in range(300):
        q = HUMANOID.sample_uniform(rng)
        mass = np.array(world.c.calculateMassMatrix(world.body, [float(x) for x in q]))
        worst = max(worst, b * dt * np.linalg.eigvalsh(np.linalg.inv(mass)).max())
    assert worst < 1.2  # measured 0.97: a factor 1.7 from divergence


def test_pictures_show_the_arms(world):
    # each key point is drawn on a coloured arm, not on the white background,
    # and the two arms' colours differ (left and right must be told apart)
    for q in (np.zeros(6), np.array(HUMANOID.start_pose), np.array([2.0, 0.3, 1.0, 0.5, 1.5, 0.2])):
        world.set_pose(q)
        img = world.render(64).astype(int)
        px = world.project(world.key_points(), 64).round().astype(int)
        colours = []
        for col, row in px:
            patch = img[:, row - 1:row + 2, col - 1:col + 2].reshape(3, -1)
            assert patch.mean() < 200, (q, col, row)
            colours.append(patch.mean(1))
        assert np.abs(colours[1] - colours[3]).max() > 40  # the right hand (red) vs the left (yellow)
    assert world.render(40).shape == (3, 40, 40)


# --- joint limits: the thesis's trouble ----------------------------------------
def test_start_poses_are_well_inside_the_ranges():
    assert (distance_to_stops(np.array(HUMANOID.start_pose)) > 0.5).all()
    env = make("humanoid", obs_keys=STATE_ONLY).unwrapped
    for seed in range(20):
        env.reset(seed=seed)
        assert (distance_to_stops(env.world.joint_state()[0]) > 0.3).all()
    env.close()


@pytest.mark.parametrize("split", ["train", "test"])
def test_target_poses_are_inside_the_ranges(split):
    pool = pose_pool(HUMANOID, split)
    assert pool.q.shape == (2000, 6)
    # the recorded poses: inside, up to the stops' give
    assert (distance_to_stops(pool.q) > -STOP_GIVE).all()
    # and they spread over the ranges rather than piling up at the rest pose
    assert (pool.q.std(0) > 0.3).all()
    # the targets the env sets: inside, exactly
    env = make("humanoid", obs_keys=STATE_ONLY, poses=split).unwrapped
    for seed in range(50):
        env.reset(seed=seed)
        assert (distance_to_stops(env.target_q) >= 0).all()
    env.close()


def test_visited_targets_are_poses_the_body_can_take(world):
    # no arm inside the torso or the other arm (a uniform target can be: about 1 in 8)
    pool = pose_pool(HUMANOID, "train")
    for q in pool.q[:300]:
        world.set_pose(np.clip(q, LOW, HIGH))
        world.c.performCollisionDetection()
        depth = [c[8] for c in world.c.getContactPoints(world.body, world.body)]
        assert min(depth, default=0.0) > -0.005, q  # metres of penetration


def test_zero_action_lets_the_arms_hang_clear_of_the_stops():
    # from the start pose gravity lowers the arms to hanging straight down,
    # which lies inside every range: no joint comes near a stop on the way
    env = make("humanoid", obs_keys=STATE_ONLY).unwrapped
    env.reset(seed=0, options={"start_pose": np.array(HUMANOID.start_pose)})
    closest = np.inf
    for _ in range(300):
        env.step(np.zeros(6))
        closest = min(closest, distance_to_stops(env.world.joint_state()[0]).min())
    q, qd = env.world.joint_state()
    assert closest > 0.2
    assert np.abs(q).max() < 0.2 and np.abs(qd).max() < 0.05  # at rest, hanging
    env.close()


@pytest.mark.parametrize("joint", range(6))
@pytest.mark.parametrize("stop", [0, 1])
def test_full_torque_leaves_every_stop(world, joint, stop):
    # torque margin: gravity cannot pin a joint on a stop
    q = np.array(HUMANOID.start_pose)
    q[joint] = HUMANOID.ranges[joint, stop]
    world.set_pose(q)
    a = np.zeros(6)
    a[joint] = 1.0 if stop == 0 else -1.0
    for _ in range(10):
        HUMANOID.actuator.frame(world, a, HUMANOID.physics.frame_skip)
    assert abs(world.joint_state()[0][joint] - HUMANOID.ranges[joint, stop]) > 0.3


@pytest.mark.parametrize("hold", [1, 10])
def test_random_actions_do_not_pin_joints_on_their_stops(hold):
    """300 frames of random actions, new every frame (a random policy) or held
    for 10 frames (how the pose pools are made): every joint spends little
    time at a stop, never long in a row, and the observations stay inside the
    observation space."""
    env = make("humanoid", obs_keys=STATE_ONLY).unwrapped
    space = env.observation_space
    worst_fraction, worst_run, fastest = np.zeros(6), np.zeros(6), 0.0
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        at_stop, run = np.zeros(6), np.zeros(6)
        for frame in range(300):
            if frame % hold == 0:
                action = rng.uniform(-1, 1, 6)
            obs, *_ = env.step(action)
            assert space.contains(obs), obs
            at = distance_to_stops(env.world.joint_state()[0]) < AT_STOP
            at_stop += at
            run = (run + 1) * at
            worst_run = np.maximum(worst_run, run)
            fastest = max(fastest, np.abs(obs["state"][12:]).max())
        worst_fraction = np.maximum(worst_fraction, at_stop / 300)
    # measured: at most 2 % (new every frame) and 19 % (held, the straight elbow's stop)
    assert (worst_fraction < (0.1 if hold == 1 else 0.3)).all(), worst_fraction
    assert (worst_run < 100).all(), worst_run  # measured at most 58 frames in a row
    assert fastest < HUMANOID.max_joint_speed / 2
    env.close()


@pytest.mark.filterwarnings("ignore:.*infinity:UserWarning")  # angles are unbounded: a joint may wind
def test_the_humanoid_in_joint_angles_is_the_same_body_described_by_angles():
    """features="joint_angles" (the privileged teacher's task): state = angles + speeds,
    target = the target's angles, potential = their distance (rad); the privileged keys
    of a key-point env hold the same numbers."""
    keys = ("state", "target_state", "joint_state", "target_joints")
    angles = make("humanoid", features="joint_angles", obs_keys=keys).unwrapped
    points = make("humanoid", obs_keys=keys).unwrapped
    obs_a, info_a = angles.reset(seed=5)
    obs_p, info_p = points.reset(seed=5)
    q, qd = angles.world.joint_state()
    assert obs_a["state"].shape == (12,) and obs_a["target_state"].shape == (6,)
    np.testing.assert_allclose(obs_a["state"], np.concatenate([q, qd]), atol=1e-6)
    np.testing.assert_allclose(obs_a["target_state"], angles.target_q, atol=1e-6)
    assert info_a["potential"] == pytest.approx(np.linalg.norm(q - angles.target_q))
    # the same seed draws the same start and target: the key-point env's privileged keys are the angles
    assert obs_p["state"].shape == (18,)
    np.testing.assert_allclose(obs_p["joint_state"], obs_a["state"], atol=1e-6)
    np.testing.assert_allclose(obs_p["target_joints"], obs_a["target_state"], atol=1e-6)
    assert info_p["potential"] != pytest.approx(info_a["potential"])  # metres of key points, not radians
    a = np.full(6, 0.3, dtype=np.float32)
    obs_a, *_ = angles.step(a)
    obs_p, *_ = points.step(a)
    np.testing.assert_allclose(obs_p["joint_state"], obs_a["state"], atol=1e-5)
    check_env(angles)
    assert get_agent("humanoid").features == "key_points"  # the override is the env's, not the agent's


def test_privileged_keys_only_when_asked_and_bad_features_named():
    from mirrorlab.core.errors import MirrorlabError

    assert set(make("humanoid").observation_space.spaces) == {"state", "target_state", "image", "target_image"}
    with pytest.raises(MirrorlabError, match="unknown features 'angles': choose one of joint_angles, key_points"):
        make("humanoid", features="angles")


def test_the_dance_body_has_four_times_the_torque_and_is_named_in_the_env_kwargs():
    """body="dance": 64 N m against the thesis's 16, the same damping, so a free joint runs at 16 rad/s; a full
    action from rest spins an elbow faster within a frame. A run on it records the body in its env_kwargs (what
    every checkpoint and evaluation rebuild the env from); the thesis's body records nothing, as before."""
    from mirrorlab.envs.humanoid_body import HUMANOID_DANCE, humanoid_body
    from mirrorlab.training.spec import RunSpec

    assert humanoid_body("dance") is HUMANOID_DANCE and HUMANOID_DANCE.actuator.free_speed == 16.0
    assert humanoid_body().actuator.free_speed == 4.0
    speed = {}
    for body in ("thesis", "dance"):
        env = make("humanoid", obs_keys=("state", "target_state"), body=body).unwrapped
        env.reset(seed=0)
        obs, *_ = env.step(np.array([0, 0, 1.0, 0, 0, 0], dtype=np.float32))
        speed[body] = float(obs["state"][12 + 2])  # the right elbow's speed after one frame
        env.close()
    assert speed["dance"] > 2.5 * speed["thesis"] > 0
    assert RunSpec.build(env="humanoid", body="dance", out="/tmp/x").env_kwargs["body"] == "dance"
    assert "body" not in RunSpec.build(env="humanoid", out="/tmp/x").env_kwargs
