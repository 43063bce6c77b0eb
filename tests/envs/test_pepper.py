"""Pepper (``mirrorlab/Pepper-v0``): the model against Pepper's published numbers, and its actions.

The reference numbers below are copied from Aldebaran/SoftBank's Pepper URDF
and NAOqi documentation (as summarised in the course's notes on Pepper), on
purpose separately from ``mirrorlab/envs/pepper.py`` and the model file: a
typo in either shows up as a mismatch here.
"""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mirrorlab  # noqa: F401  (registers the envs)
from mirrorlab.envs import get_agent, make
from mirrorlab.envs.pepper import HURRAY, HURRAY_THESIS, PEPPER, STAND_INIT, PepperEnv
from mirrorlab.envs.world import PybulletWorld, pybullet
from mirrorlab.core.errors import MirrorlabError

STATE_ONLY = ("state", "target_state")

# --- Pepper's numbers (radians, metres, rad/s, N m, kg) ------------------------
NAOQI_ORDER = (
    "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw", "LHand",
    "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw", "RHand",
)
# joint: (parent link, child link, origin xyz, origin rpy, axis)
LINKS = {
    "LShoulderPitch": ("torso", "LShoulder", (-0.057, 0.14974, 0.08682), (0, 0, 0), (0, 1, 0)),
    "LShoulderRoll": ("LShoulder", "LBicep", (0, 0, 0), (0, 0, 0), (0, 0, 1)),
    "LElbowYaw": ("LBicep", "LElbow", (0.1812, 0.015, 0.00013), (0, -0.157079, 0), (1, 0, 0)),
    "LElbowRoll": ("LElbow", "LForeArm", (0, 0, 0), (0, 0, 0), (0, 0, 1)),
    "LWristYaw": ("LForeArm", "l_wrist", (0.15, 0, 0), (0, 0, 0), (1, 0, 0)),
    "LHand": ("l_wrist", "l_gripper", (0.025, 0, 0), (0, 0, 0), None),  # axis: mirrorlab's finger hinge
    "RShoulderPitch": ("torso", "RShoulder", (-0.057, -0.14974, 0.08682), (0, 0, 0), (0, 1, 0)),
    "RShoulderRoll": ("RShoulder", "RBicep", (0, 0, 0), (0, 0, 0), (0, 0, 1)),
    "RElbowYaw": ("RBicep", "RElbow", (0.1812, -0.015, 0.00013), (0, -0.157079, 0), (1, 0, 0)),
    "RElbowRoll": ("RElbow", "RForeArm", (0, 0, 0), (0, 0, 0), (0, 0, 1)),
    "RWristYaw": ("RForeArm", "r_wrist", (0.15, 0, 0), (0, 0, 0), (1, 0, 0)),
    "RHand": ("r_wrist", "r_gripper", (0.025, 0, 0), (0, 0, 0), None),
    "HeadYaw": ("torso", "Neck", (-0.038, 0, 0.1699), (0, 0, 0), None),  # fixed in the model
    "HipRoll": ("torso", "Hip", (2e-5, 0, -0.139), (0, 0, 0), None),
    "HipPitch": ("Hip", "Pelvis", (0, 0, -0.079), (0, 0, 0), None),
    "KneePitch": ("Pelvis", "Tibia", (0, 0, -0.268), (0, 0, 0), None),
}
# joint: (low, high, max speed, effort)
LIMITS = {
    "LShoulderPitch": (-2.08567, 2.08567, 7.33998, 5.428),
    "LShoulderRoll": (0.00872665, 1.56207, 9.22756, 2.666),
    "LElbowYaw": (-2.08567, 2.08567, 7.33998, 5.428),
    "LElbowRoll": (-1.56207, -0.00872665, 9.22756, 2.666),
    "LWristYaw": (-1.82387, 1.82387, 17.3835, 0.2014),
    "LHand": (0.02, 0.98, 12.56, 0.144),
    "RShoulderPitch": (-2.08567, 2.08567, 7.33998, 5.428),
    "RShoulderRoll": (-1.56207, -0.00872665, 9.22756, 2.666),
    "RElbowYaw": (-2.08567, 2.08567, 7.33998, 5.428),
    "RElbowRoll": (0.00872665, 1.56207, 9.22756, 2.666),
    "RWristYaw": (-1.82387, 1.82387, 17.3835, 0.2014),
    "RHand": (0.02, 0.98, 12.56, 0.144),
}
MASSES = {"LShoulder": 0.3125, "LBicep": 0.50527, "LElbow": 0.27495, "LForeArm": 0.16579, "l_wrist": 0.27555,
          "RShoulder": 0.3125, "RBicep": 0.50527, "RElbow": 0.27495, "RForeArm": 0.16579, "r_wrist": 0.27555,
          "Neck": 0.27391, "Head": 1.51893, "Hip": 1.02338, "Pelvis": 2.45917}
PEPPER_STAND_INIT = (1.5800, 0.1166, -1.2180, -0.5185, -0.0307, 0.5896,
                     1.5800, -0.1150, 1.2257, 0.5185, 0.0276, 0.5888)
# the thesis's hurray, arm-chain order (ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll, WristYaw, Hand)
THESIS_HURRAY = (-0.38450, 0.81796, -0.99049, -1.18418, -1.3949, 0.0199,
                 -0.90522, -1.03321, -0.05766, 0.84596, 1.39495, 0.01999)
FRAME_S = 0.05  # the thesis's sleep between two actions


@pytest.fixture(scope="module")
def world():
    w = PybulletWorld(PEPPER)
    yield w
    w.close()


@pytest.fixture(scope="module")
def pose_file(tmp_path_factory):
    """A small visited-pose pool (the named 2000-pose pools take a while to make)."""
    from mirrorlab.envs.poses import random_movement

    path = tmp_path_factory.mktemp("pepper") / "poses.npz"
    random_movement(PEPPER, 30, seed=0).save(path)
    return path


def _link_frames(w):
    """link name -> (position, 3x3 rotation) of its URDF frame in the world."""
    c, b = w.c, w.body
    frames = {"torso": (np.zeros(3), np.eye(3))}
    for i in range(c.getNumJoints(b)):
        s = c.getLinkState(b, i, computeForwardKinematics=1)
        frames[c.getJointInfo(b, i)[12].decode()] = (np.array(s[4]), np.array(c.getMatrixFromQuaternion(s[5])).reshape(3, 3))
    return frames


def _joint_info(w):
    return {w.c.getJointInfo(w.body, i)[1].decode(): w.c.getJointInfo(w.body, i) for i in range(w.c.getNumJoints(w.body))}


# --- independent forward kinematics (numpy, from the table above) --------------
def _rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def _arm_fk(q, side):
    """Elbow and wrist positions (torso frame) of one arm at angles q (6,), by the link offsets."""
    s = 1.0 if side == "L" else -1.0
    p = np.array([-0.057, s * 0.14974, 0.08682])  # ShoulderPitch
    R = _rot("y", q[0]) @ _rot("z", q[1])  # ShoulderPitch about y, ShoulderRoll about z
    p = p + R @ np.array([0.1812, s * 0.015, 0.00013])  # ElbowYaw's origin
    R = R @ _rot("y", -0.157079) @ _rot("x", q[2]) @ _rot("z", q[3])  # its rpy, ElbowYaw x, ElbowRoll z
    elbow = p
    wrist = p + R @ np.array([0.15, 0.0, 0.0])  # WristYaw's origin
    return elbow, wrist


# --- the model ------------------------------------------------------------------
def test_joints_are_in_naoqi_order_in_spec_and_model(world):
    assert PEPPER.joints == NAOQI_ORDER
    names = [world.c.getJointInfo(world.body, i)[1].decode() for i in world.joint_ids]
    assert names == list(NAOQI_ORDER)


def test_limits_speeds_and_efforts_match_pepper(world):
    info = _joint_info(world)
    for k, name in enumerate(NAOQI_ORDER):
        lo, hi, speed, effort = LIMITS[name]
        j = info[name]
        assert j[2] == pybullet.JOINT_REVOLUTE, name
        assert (j[8], j[9], j[11], j[10]) == pytest.approx((lo, hi, speed, effort), abs=1e-9), name
        assert PEPPER.joint_ranges[k] == pytest.approx((lo, hi), abs=1e-9), name
        assert PEPPER.actuator.max_speeds[k] == pytest.approx(speed, abs=1e-9), name


def test_link_offsets_axes_and_masses_match_pepper(world):
    world.set_pose(np.zeros(12))  # the zero pose: every link frame is its parent's times the joint origin
    frames = _link_frames(world)
    info = _joint_info(world)
    for name, (parent, child, xyz, rpy, axis) in LINKS.items():
        j = info[name]
        assert j[12].decode() == child, name
        parent_index = j[16]
        assert (parent_index == -1 and parent == "torso") or info_parent(world, parent_index) == parent, name
        (pp, pR), (cp, cR) = frames[parent], frames[child]
        assert pR.T @ (cp - pp) == pytest.approx(np.array(xyz), abs=1e-7), name  # pybullet keeps float32 frames
        R = _rot("z", rpy[2]) @ _rot("y", rpy[1]) @ _rot("x", rpy[0])
        assert pR.T @ cR == pytest.approx(R, abs=1e-6), name
        if axis is not None:
            assert j[13] == pytest.approx(axis), name
    for link, mass in MASSES.items():  # (pybullet reports a fixed base's mass as 0: torso is not checked)
        index = next(i for i in range(world.c.getNumJoints(world.body))
                                                if world.c.getJointInfo(world.body, i)[12].decode() == link)
        assert world.c.getDynamicsInfo(world.body, index)[0] == pytest.approx(mass), link


def info_parent(world, index):
    return world.c.getJointInfo(world.body, index)[12].decode()


def test_hand_fk_by_hand_agrees_with_the_model_at_zero_and_stand_init(world):
    # computed by hand from the offsets at the zero pose (arm straight forward,
    # the forearm tilted up by ElbowYaw's 0.157079 rad): 0.15 m past the elbow
    c, s = np.cos(0.157079), np.sin(0.157079)
    elbow0 = np.array([-0.057 + 0.1812, 0.14974 + 0.015, 0.08682 + 0.00013])
    wrist0 = elbow0 + 0.15 * np.array([c, 0.0, s])
    assert wrist0 == pytest.approx([0.272353, 0.16474, 0.110415], abs=1e-6)
    for side in "LR":
        e, w = _arm_fk(np.zeros(6), side)
        flip = np.array([1.0, 1.0 if side == "L" else -1.0, 1.0])
        assert e == pytest.approx(elbow0 * flip, abs=1e-9) and w == pytest.approx(wrist0 * flip, abs=1e-9)
    # StandInit: the arms hang down (ShoulderPitch 1.58), the wrists below the shoulders
    for q in (np.zeros(12), np.array(PEPPER_STAND_INIT), np.array(THESIS_HURRAY)):
        world.set_pose(q)
        got = world.key_points()  # LForeArm (the elbow), l_wrist, RForeArm, r_wrist
        (le, lw), (re, rw) = _arm_fk(q[:6], "L"), _arm_fk(q[6:], "R")
        assert got == pytest.approx(np.array([le, lw, re, rw]), abs=1e-6)
    world.set_pose(np.array(PEPPER_STAND_INIT))
    lw = world.key_points()[1]
    assert lw[2] < 0.08682 - 0.25 and abs(lw[0]) < 0.15  # hanging by the body


def test_start_pose_and_hurray_are_pepper_s_and_inside_the_limits():
    assert STAND_INIT == pytest.approx(PEPPER_STAND_INIT)
    assert HURRAY_THESIS == pytest.approx(THESIS_HURRAY)
    assert HURRAY == pytest.approx(THESIS_HURRAY, abs=1e-4)  # only the hands, clipped to 0.02
    lo, hi = PEPPER.ranges.T
    for pose in (HURRAY, STAND_INIT):
        assert np.all(np.array(pose) >= lo) and np.all(np.array(pose) <= hi)
    # the ShoulderRoll values sit in the ShoulderRoll joints (the thesis code's order bug not repeated)
    assert HURRAY[1] == pytest.approx(0.81796) and HURRAY[7] == pytest.approx(-1.03321)
    assert PEPPER.named_poses["hurray"] == HURRAY


# --- the env --------------------------------------------------------------------
def test_check_env_unwrapped_and_through_gym_make(pose_file):
    with pytest.warns(UserWarning, match="alternative render modes"):  # no spec without gym.make: expected
        check_env(PepperEnv(targets="uniform", image_size=40))
    env = gym.make("mirrorlab/Pepper-v0", poses=str(pose_file), image_size=64, render_mode="rgb_array")
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert env.render().shape == (320, 644, 3)  # agent and target side by side
    assert obs["state"].shape == (24,) and obs["target_state"].shape == (12,)
    assert obs["image"].shape == (3, 64, 64) and env.action_space.shape == (12,)
    env.close()


def test_coordination_network_has_the_thesis_parameter_count():
    from mirrorlab.learning.networks import count_parameters, make_network

    env = make("pepper", obs_keys=STATE_ONLY, targets="uniform")
    net = make_network("modular", env.observation_space, env.action_space)
    assert count_parameters(net) == 78_605
    env.close()


def test_hurray_target_state_every_episode():
    env = make("pepper", obs_keys=STATE_ONLY, targets="hurray")
    for seed in (0, 1):
        obs, info = env.reset(seed=seed)
        assert obs["target_state"] == pytest.approx(np.array(HURRAY, dtype=np.float32))
        assert obs["state"][:12] == pytest.approx(np.array(PEPPER_STAND_INIT, dtype=np.float32), abs=1e-6)
        assert obs["state"][12:] == pytest.approx(np.zeros(12))
        expected = np.linalg.norm(np.array(PEPPER_STAND_INIT) - np.array(HURRAY))
        assert info["potential"] == pytest.approx(expected)
    env.close()


def test_unknown_named_target_gives_one_line_error_with_choices():
    with pytest.raises(MirrorlabError,
                       match="unknown target sampling 'cheer': choose one of balanced, hurray, uniform, visited") as e:
        make("pepper", targets="cheer")
    assert "\n" not in str(e.value)
    with pytest.raises(MirrorlabError, match="choose one of balanced, uniform, visited$"):
        make("reacher", targets="hurray")  # named poses are the agent's own


def test_visited_and_uniform_targets_are_inside_the_limits_and_spread(pose_file):
    lo, hi = PEPPER.ranges.T
    for targets, kwargs in (("visited", {"poses": str(pose_file)}), ("uniform", {})):
        env = make("pepper", obs_keys=STATE_ONLY, targets=targets, **kwargs)
        ts = np.array([env.reset(seed=i)[0]["target_state"] for i in range(20)], dtype=np.float64)
        env.close()
        assert np.all(ts >= lo - 1e-4) and np.all(ts <= hi + 1e-4), targets
        assert np.abs(ts - np.array(PEPPER_STAND_INIT)).max() > 0.3, targets  # not just the start pose
        assert ts.std(0).min() > 0.01, targets


def test_an_action_never_drives_a_joint_past_its_limit():
    env = make("pepper", obs_keys=STATE_ONLY, targets="uniform").unwrapped
    lo, hi = PEPPER.ranges.T
    for sign in (1.0, -1.0):
        env.reset(seed=0)
        for _ in range(130):  # the longest way, ShoulderPitch 1.58 -> -2.09, takes 100 frames
            obs, *_ = env.step(np.full(12, sign, dtype=np.float32))
            q = obs["state"][:12].astype(np.float64)
            assert np.all(q >= lo - 1e-4) and np.all(q <= hi + 1e-4)
            cmd = env.world.commanded_angles()
            assert np.all(cmd >= lo) and np.all(cmd <= hi)
        assert q == pytest.approx(hi if sign > 0 else lo, abs=1e-4)  # hammered all the way to the limit
    env.close()


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_one_frame_moves_at_most_5_percent_of_range_at_10_percent_of_max_speed(sign):
    env = make("pepper", obs_keys=STATE_ONLY, targets="uniform").unwrapped
    obs0, _ = env.reset(seed=0)
    obs1, *_ = env.step(np.full(12, sign, dtype=np.float32))
    dq = np.abs(obs1["state"][:12].astype(np.float64) - obs0["state"][:12])
    speed = np.abs(obs1["state"][12:].astype(np.float64))
    lo, hi, vmax = (np.array([LIMITS[j][k] for j in NAOQI_ORDER]) for k in range(3))
    step, travel = 0.05 * (hi - lo), 0.1 * vmax * FRAME_S
    assert np.all(dq <= step + 1e-5)  # the motor lands within microradians of its command
    assert np.all(dq <= travel * (1 + 1e-3))
    assert np.all(speed <= 0.1 * vmax * (1 + 1e-3))
    assert np.all(dq >= 0.85 * np.minimum(step, travel))  # and it does move (the shoulders lag a little)
    env.close()


def test_each_action_moves_its_own_joint():
    env = make("pepper", obs_keys=STATE_ONLY, targets="uniform").unwrapped
    for k in range(12):
        env.reset(seed=0)
        a = np.zeros(12, dtype=np.float32)
        a[k] = 0.5 if PEPPER_STAND_INIT[k] < 0.5 * sum(LIMITS[NAOQI_ORDER[k]][:2]) else -0.5
        obs, *_ = env.step(a)
        moved = np.flatnonzero(np.abs(obs["state"][:12] - np.array(PEPPER_STAND_INIT)) > 1e-5)
        assert moved.tolist() == [k], NAOQI_ORDER[k]
    env.close()


def test_repeated_small_actions_add_up_exactly():
    env = make("pepper", obs_keys=STATE_ONLY, targets="uniform").unwrapped
    env.reset(seed=0)
    a = np.where(np.arange(12) % 2 == 0, 0.02, -0.02)
    for _ in range(40):
        obs, *_ = env.step(a.astype(np.float32))
    lo, hi = PEPPER.ranges.T
    expected = np.array(PEPPER_STAND_INIT) + 40 * 0.05 * (hi - lo) * a
    assert obs["state"][:12] == pytest.approx(expected, abs=1e-4)
    env.close()


class _FakeWorld:
    """The backend seam alone (what a NAOqi backend implements): no physics, no sensors."""

    def __init__(self):
        self.agent = PEPPER
        self.command = np.array(STAND_INIT)
        self.sent = []
        self.steps = 0

    def commanded_angles(self):
        return self.command.copy()

    def set_position_targets(self, q, fraction_max_speed):
        self.command = np.array(q)
        self.sent.append((self.command.copy(), fraction_max_speed))

    def step_physics(self):
        self.steps += 1


def test_increments_add_to_the_last_command_at_most_one_frame_of_travel():
    w = _FakeWorld()
    lo, hi = PEPPER.ranges.T
    vmax = np.array(PEPPER.actuator.max_speeds)
    small = np.full(12, 0.1)
    PEPPER.actuator.frame(w, small, 5)
    PEPPER.actuator.frame(w, small, 5)
    # relative to the command (the fake world has no measured angles at all)
    assert w.command == pytest.approx(np.clip(np.array(STAND_INIT) + 2 * np.minimum(0.005 * (hi - lo), 0.1 * vmax * FRAME_S), lo, hi))
    assert w.sent[-1][1] == 0.1 and w.steps == 10
    before = w.command.copy()
    PEPPER.actuator.frame(w, np.ones(12), 5)  # a large delta: one frame of travel, not banked
    assert w.command - before == pytest.approx(np.minimum(np.minimum(0.05 * (hi - lo), 0.1 * vmax * FRAME_S), hi - before))


def test_world_remembers_commands_until_a_teleport(world):
    world.set_pose(np.array(STAND_INIT))
    assert world.commanded_angles() == pytest.approx(np.array(STAND_INIT))
    world.set_position_targets(np.array(HURRAY), 0.1)
    assert world.commanded_angles() == pytest.approx(np.array(HURRAY))
    world.set_pose(np.array(STAND_INIT))
    assert world.commanded_angles() == pytest.approx(np.array(STAND_INIT))


def test_pictures_show_the_arms_against_the_backdrop():
    env = make("pepper", targets="hurray", image_size=64).unwrapped
    obs, _ = env.reset(seed=0)
    backdrop = obs["image"][:, 0, 0].astype(int)
    for img, q in ((obs["image"], STAND_INIT), (obs["target_image"], HURRAY)):
        env.mirror.set_pose(np.array(q))
        for col, row in env.mirror.project(env.mirror.key_points(), 64).round().astype(int):
            patch = img[:, row - 1:row + 2, col - 1:col + 2].reshape(3, -1).astype(int)
            assert np.abs(patch - backdrop[:, None]).sum(0).max() > 60  # an elbow or wrist, not the backdrop
    assert np.abs(obs["image"].astype(int) - obs["target_image"]).sum(0).astype(bool).mean() > 0.03
    env.close()


def test_same_seed_same_episode():
    def rollout():
        env = make("pepper", obs_keys=STATE_ONLY, targets="uniform")
        obs, _ = env.reset(seed=3)
        out = [obs["target_state"]]
        for a in np.linspace(-1, 1, 20):
            out.append(env.step(np.full(12, a, dtype=np.float32))[0]["state"])
        env.close()
        return np.concatenate(out)

    assert np.array_equal(rollout(), rollout())


def test_registered_by_short_name():
    assert get_agent("pepper") is PEPPER
    env = make("pepper", obs_keys=STATE_ONLY, targets="uniform")
    assert env.spec.id == "mirrorlab/Pepper-v0" and isinstance(env.unwrapped, PepperEnv)
    env.close()


def test_the_speed_fraction_is_a_setting_the_thesis_s_by_default():
    """Pepper's joints at the real robot's speeds (speed_fraction=1, step_fraction=1): one full action from rest
    moves a shoulder more than three times as far as at the thesis's 10 % (the motor's effort limit, not the
    command, bounds its first frame); the default stays the thesis's."""
    lo, hi, vmax = (np.array([LIMITS[j][k] for j in NAOQI_ORDER]) for k in range(3))
    moved = {}
    for kwargs in ({}, {"speed_fraction": 1.0, "step_fraction": 1.0}):
        env = make("pepper", obs_keys=STATE_ONLY, targets="uniform", **kwargs).unwrapped
        obs0, _ = env.reset(seed=0)
        obs1, *_ = env.step(np.zeros(12, dtype=np.float32) + np.array([1.0] + [0.0] * 11, dtype=np.float32))
        moved[bool(kwargs)] = float(obs1["state"][0] - obs0["state"][0])
        env.close()
    assert moved[False] == pytest.approx(0.1 * vmax[0] * FRAME_S, rel=0.15)
    assert 3 * moved[False] < moved[True] <= vmax[0] * FRAME_S * (1 + 1e-3)
    assert get_agent("pepper").actuator.speed_fraction == 0.1


@pytest.mark.parametrize("value", [0, -0.1, 1.5, float("nan"), "fast"])
def test_a_speed_or_step_fraction_outside_0_1_is_one_line(value):
    for name in ("speed_fraction", "step_fraction"):
        with pytest.raises(MirrorlabError, match=rf"Pepper's {name} .* is outside \(0, 1\]: give a fraction") as e:
            make("pepper", obs_keys=STATE_ONLY, **{name: value})
        assert "\n" not in str(e.value)


def test_pepper_holds_a_still_target_at_full_speed():
    """At the real robot's speeds the position motors settle on a still target: the command moved onto each of 30
    test poses (and the hurray pose) as fast as the actuator allows, then held; over the last 10 of 60 frames
    (3 s) every joint is within 0.01 rad of its target, none ringing."""
    from mirrorlab.envs.pepper_body import pepper_body
    from mirrorlab.envs.poses import pose_pool

    spec = pepper_body(speed_fraction=1.0, step_fraction=1.0)
    low, high = spec.ranges[:, 0], spec.ranges[:, 1]
    world = PybulletWorld(spec)
    worst = 0.0
    try:
        for target in [*pose_pool(spec, "test").q[:30].astype(np.float64), np.array(HURRAY)]:
            world.set_pose(np.array(STAND_INIT))
            world.set_position_targets(np.array(STAND_INIT), 1.0)
            for frame in range(60):
                action = np.clip((target - world.commanded_angles()) / (high - low), -1, 1)
                spec.actuator.frame(world, action, spec.physics.frame_skip)
                if frame >= 50:
                    worst = max(worst, float(np.abs(world.joint_state()[0] - target).max()))
    finally:
        world.close()
    assert worst < 0.01, worst
