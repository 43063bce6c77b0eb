"""Motion-capture clips, retargeting onto the humanoid torso and Pepper, the human in the mirror,
and the tracking measures (mirrorlab.human: clips, skeleton, quaternions, motion, torso_retarget, render;
mirrorlab.dance.measures, mirrorlab.dance.perform)."""
import json

import numpy as np
import pytest

from mirrorlab.dance import perform as dance

from mirrorlab.human import arms, clips, motion, quaternions, skeleton

from mirrorlab.human import pepper_retarget

from mirrorlab.dance import measures
from mirrorlab.envs import get_agent
from mirrorlab.envs.poses import pose_pool
from mirrorlab.envs.world import PybulletWorld
from mirrorlab.training.understanding_training import arm_point_errors_mm, log_columns
from mirrorlab.core.errors import MirrorlabError

AGENTS = ("humanoid", "pepper")


def _arm(upper_r, fore_r, upper_l, fore_l) -> skeleton.ArmPose:
    """A one-frame arm pose from its directions in the skeleton's frame (x forward, y up, z right)."""
    (qr,), (er,) = skeleton.arm_from_directions(np.array([upper_r]), np.array([fore_r]))
    (ql,), (el,) = skeleton.arm_from_directions(np.array([upper_l]), np.array([fore_l]))
    return skeleton.ArmPose(qr[None], np.array([er]), ql[None], np.array([el]), np.zeros(1))


def _shoulders(agent):
    return np.array([arms.GEOMETRY[agent][s].shoulder for s in arms.KEY_POINT_SIDES[agent]])


# --- the clips --------------------------------------------------------------------------------
def test_the_clips_in_the_wheel_load_with_their_documented_lengths():
    names = clips.clip_names()
    assert {"dance_a", "dance_b", "walk", "run", "punch", "kick", "backflip"} <= set(names)
    a, b, walk = clips.load_clip("dance_a"), clips.load_clip("dance_b"), clips.load_clip("walk")
    assert (len(a.frames), a.loop, round(a.duration, 2)) == (98, "wrap", 1.62)
    assert (len(b.frames), round(b.duration, 2)) == (153, 2.53)
    assert (len(walk.frames), round(walk.frame_time, 4)) == (39, 0.0333)


@pytest.mark.parametrize("speed, dt", [(1.0, 1 / 60), (0.5, 1 / 60), (0.5, 0.05), (2.0, 0.0165), (0.37, 0.02)])
def test_time_scaling_keeps_the_clip_duration_over_the_speed(speed, dt):
    clip = clips.load_clip("dance_a")
    arm = clips.resample(clip, speed=speed, dt=dt)
    want = clip.duration / speed
    assert arm.times[-1] <= want + 1e-9 < arm.times[-1] + dt  # the last frame within one frame of the end
    assert np.allclose(np.diff(arm.times), dt)
    cycles = clips.resample(clip, speed=speed, dt=dt, cycles=3)
    assert cycles.times[-1] <= 3 * want + 1e-9 < cycles.times[-1] + dt


def test_resampling_at_the_clip_own_rate_gives_its_key_frames_and_half_speed_interpolates_them():
    clip = clips.load_clip("dance_b")  # every frame 0.016666 s
    keys = clip.arms()
    same = clips.resample(clip, speed=1.0, dt=clip.frame_time)
    assert len(same) == len(keys)
    assert np.allclose(same.right_shoulder, keys.right_shoulder, atol=1e-12)
    assert np.allclose(same.left_elbow, keys.left_elbow, atol=1e-12)
    half = clips.resample(clip, speed=0.5, dt=clip.frame_time)
    assert np.allclose(half.left_elbow[::2], keys.left_elbow, atol=1e-12)  # even frames: key frames
    assert np.allclose(half.left_elbow[1:-1:2], (keys.left_elbow[:-1] + keys.left_elbow[1:]) / 2, atol=1e-12)
    mid = quaternions.slerp(keys.right_shoulder[:-1], keys.right_shoulder[1:], 0.5)
    assert np.allclose(np.abs(np.sum(half.right_shoulder[1:-1:2] * mid, 1)), 1.0, atol=1e-12)


# --- quaternions and retargeting ---------------------------------------------------------------
def test_a_quaternion_round_trip_on_a_hand_made_pose_is_exact():
    q = quaternions.quat_normalize(np.array([[1, 0, 0, 0], [0.3, -0.5, 0.7, 0.1], [0, 1, 0, 0], [0.1, 0.2, -0.9, 0.4],
                                        [0, 0, 0, 1]], dtype=np.float64))
    back = quaternions.matrix_to_quat(quaternions.quat_to_matrix(q))
    assert np.abs(back - q * np.sign(q[:, :1] + 1e-300)).max() < 1e-12
    r = quaternions.quat_to_matrix(q)
    assert np.abs(r @ np.swapaxes(r, 1, 2) - np.eye(3)).max() < 1e-12  # rotations
    # (w, x, y, z): a quarter turn about z takes x to y
    quarter = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    assert np.abs(quaternions.quat_to_matrix(quarter) @ [1, 0, 0] - [0, 1, 0]).max() < 1e-12


@pytest.mark.parametrize("agent, pose", [
    ("humanoid", {"right": (0.3, 0.5, 1.0), "left": (1.2, 0.2, 0.6)}),  # pitch, roll, elbow
    ("pepper", {"left": (0.4, 0.5, -1.0, -0.8), "right": (-0.6, -0.3, 0.7, 1.1)}),  # pitch, roll, yaw, elbow roll
])
def test_a_hand_made_agent_pose_through_the_human_and_back_is_exact(agent, pose):
    """Agent angles -> its elbow and wrist directions -> the human's shoulder quaternion and elbow angle ->
    retargeting -> the same angles, to 1e-12."""
    fk = arms.humanoid_fk if agent == "humanoid" else arms.pepper_fk
    directions = {}
    for side, q in pose.items():
        e, w = fk(np.array([q]), side)
        s = np.asarray(arms.GEOMETRY[agent][side].shoulder)
        to_skeleton = skeleton.SKELETON_TO_AGENT.T
        directions[side] = [(to_skeleton @ ((e - s) / np.linalg.norm(e - s))[0]),
                            (to_skeleton @ ((w - e) / np.linalg.norm(w - e))[0])]
    arm = _arm(*directions["right"], *directions["left"])
    r = motion.retarget(arm, agent)
    spec = get_agent(agent)
    for side, q in pose.items():
        if agent == "humanoid":
            cols = [spec.joints.index(f"{side}_{j}") for j in ("shoulder_pitch", "shoulder_roll", "elbow")]
        else:
            cols = [spec.joints.index(side[0].upper() + j) for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw",
                                                                      "ElbowRoll")]
        assert np.abs(r.q[0, cols] - q).max() < 1e-12, (side, r.q[0, cols], q)
    assert not r.clamped.any()


@pytest.mark.parametrize("agent", AGENTS)
def test_the_retargeting_geometry_is_the_model_files(agent):
    """The numpy forward kinematics that retargeting inverts agrees with pybullet's on the agent's model."""
    spec = get_agent(agent)
    world = PybulletWorld(spec)
    rng = np.random.default_rng(0)
    fk = arms.humanoid_fk if agent == "humanoid" else arms.pepper_fk
    names = (("shoulder_pitch", "shoulder_roll", "elbow") if agent == "humanoid"
             else ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll"))
    for _ in range(20):
        q = spec.sample_uniform(rng)
        world.set_pose(q)
        got = world.key_points()
        mine = []
        for side in arms.KEY_POINT_SIDES[agent][::2]:
            prefix = f"{side}_" if agent == "humanoid" else side[0].upper()
            e, w = fk(q[None, [spec.joints.index(prefix + n) for n in names]], side)
            mine += [e[0], w[0]]
        assert np.abs(np.array(mine) - got).max() < 1e-6
    world.close()


@pytest.mark.parametrize("agent", AGENTS)
def test_retargeting_every_clip_gives_angles_inside_the_limits(agent):
    spec = get_agent(agent)
    low, high = spec.ranges[:, 0], spec.ranges[:, 1]
    asked_beyond = 0
    for name in clips.clip_names():
        r = motion.clip_targets(name, agent, speed=1.0)
        assert r.q.shape == (len(r.times), spec.n_joints)
        assert (r.q >= low).all() and (r.q <= high).all(), name
        asked_beyond += int(((r.raw < low - 1e-9) | (r.raw > high + 1e-9)).any())
        assert np.array_equal(r.q[:, ~r.driven], r.raw[:, ~r.driven])  # held joints stay at the rest pose
    assert asked_beyond >= 5  # the clamp is exercised: most clips ask some joint for more than its limits


def test_pepper_takes_the_human_elbows_and_wrists_exactly_where_no_limit_is_hit():
    r = motion.clip_targets("dance_a", "pepper", speed=0.5)
    body = dance.body_key_points("pepper", r.q)
    free = ~r.clamped.any(1)
    assert free.sum() >= 5
    assert np.abs(body[free] - r.key_points[free]).max() < 1e-6


def _pepper_errors_mm(r: motion.Retargeted, q: np.ndarray) -> float:
    """The mean of Pepper's mean elbow and mean wrist distance (mm) at ``q`` to the human's (``r.key_points``)."""
    spec = get_agent("pepper")
    elbows, wrists = [], []
    for side, (e, w) in zip(("left", "right"), ((0, 1), (2, 3))):  # Pepper's key points: left arm first
        elbow, wrist = arms.pepper_fk(q[:, motion._side_columns(spec, side)], side)
        elbows.append(np.linalg.norm(elbow - r.key_points[:, e], axis=1))
        wrists.append(np.linalg.norm(wrist - r.key_points[:, w], axis=1))
    return 1000 * (np.mean(elbows) + np.mean(wrists)) / 2


def test_pepper_retargeting_is_continuous_where_the_limits_leave_the_choice():
    """Every clip at 1x, 60 Hz frames: where a frame of an arm is clamped, its driven joints never step more than
    1.5 rad to or from it, no step reaches 3 rad, and the elbows and wrists stay within 8 mm of each frame's own
    best pose (the same retargeting with both weights 0).

    Solved frame by frame, a wanted ElbowYaw past +-pi flips from one limit to the other (4.17 rad in a frame at
    a clamped frame on 8 of the 15 clips, 2.25 rad on dance_b) and the shoulder's two roots swap (2.2-2.5 rad of
    ShoulderPitch): the per-frame solution does here too. Pepper's max speeds allow 0.12-0.15 rad per 60 Hz frame;
    the largest steps left at a clamped frame are 0.81 rad (backflip) and, on spin, 1.38 rad of ElbowYaw at a
    nearly straight elbow, one clamped frame between two exact ones. Between two exact frames the step is the
    exact solution's own: up to 2.6 rad where the arm passes near the shoulder's pole (punch) or a straight elbow
    (jump). The error grows most on dance_a (6.6 mm), where the per-frame path asks for several times Pepper's
    max speeds.
    """
    spec = get_agent("pepper")
    per_frame_steps = []
    for name in clips.clip_names():
        arm = clips.resample(clips.load_clip(name), speed=1.0, dt=1 / 60)
        r = motion.retarget(arm, spec)
        per_frame = r.q.copy()
        for side in skeleton.SIDES:
            cols = motion._side_columns(spec, side)
            d, f = (v @ skeleton.SKELETON_TO_AGENT.T for v in arm.directions(side))
            _, per_frame[:, cols] = pepper_retarget.retarget_pepper(d, f, side, spec.ranges[cols], spec.start_pose[cols[2]],
                                                           continuity=0.0, overspeed=0.0)
            step = np.abs(np.diff(r.q[:, cols], axis=0)).max(1)
            clamped = r.clamped[:, cols].any(1)
            at_a_clamp = clamped[1:] | clamped[:-1]
            assert step[at_a_clamp].max(initial=0.0) <= 1.5, (name, side)
            assert step.max() < 3.0, (name, side)
            per_frame_steps.append(np.abs(np.diff(per_frame[:, cols], axis=0)).max())
        assert _pepper_errors_mm(r, r.q) <= _pepper_errors_mm(r, per_frame) + 8.0, name
    assert max(per_frame_steps) > 4.0  # without the weights, the yaw flips from limit to limit


@pytest.mark.parametrize("agent", AGENTS)
@pytest.mark.parametrize("name", ["dance_a", "dance_b"])
def test_the_retargeted_elbow_and_wrist_paths_correlate_with_the_clip_own(agent, name):
    """The body's elbows and wrists (pybullet, relative to its shoulders) against the clip's own
    (the skeleton at scale 1, turned into the agents' frame): every coordinate correlates over 0.85."""
    clip = clips.load_clip(name)
    arm = clips.resample(clip, speed=1.0, dt=clip.frame_time)
    body = dance.body_key_points(agent, motion.retarget(arm, agent).q) - _shoulders(agent)
    human = arm.key_points(1.0) @ skeleton.SKELETON_TO_AGENT.T  # right elbow, right wrist, left elbow, left wrist
    human = human[:, [0, 1, 2, 3] if agent == "humanoid" else [2, 3, 0, 1]]
    for k in range(4):
        for axis in range(3):
            assert np.corrcoef(body[:, k, axis], human[:, k, axis])[0, 1] > 0.85, (k, axis)


# --- the facts the dance starts from ----------------------------------------------------------
def test_the_clip_facts_hold():
    # the human one key frame behind, wrists relative to the shoulders at pybullet's scale 0.25
    assert dance.human_behind_baseline(clips.load_clip("dance_a"))["wrist_error_mm"] == pytest.approx(48, abs=1.5)
    assert dance.human_behind_baseline(clips.load_clip("dance_b"))["wrist_error_mm"] == pytest.approx(24, abs=1.5)
    # dance_b's elbow bends past Pepper's 1.562 rad on about a fifth of its frames
    b = clips.load_clip("dance_b").arms()
    for flex in (b.right_elbow, b.left_elbow):
        assert 0.15 < np.mean(flex > 1.56207) < 0.3
    # at 60 Hz dance_a's shoulder roll asks for more per frame than the 5 % action cap's 0.078 rad
    r = motion.clip_targets("dance_a", "pepper", speed=1.0, dt=1 / 60)
    steps = dance.demands(r, get_agent("pepper").joints)
    assert max(steps["LShoulderRoll"]["step_p95_rad"], steps["RShoulderRoll"]["step_p95_rad"]) > 0.078 * 1.5


# --- the human in the mirror -------------------------------------------------------------------
@pytest.mark.parametrize("agent", AGENTS)
def test_the_human_picture_puts_its_hands_where_the_camera_projects_its_wrists(agent):
    from mirrorlab.human.render import HumanWorld

    spec = get_agent(agent)
    human = HumanWorld(spec)
    # arms out to the sides, a little forward, elbows bent up: nothing hides the hands
    arm = _arm([0.3, -0.3, 1.0], [0.5, 0.4, 1.0], [0.3, -0.3, -1.0], [0.5, 0.4, -1.0])
    size = 128
    img = human.picture(arm, 0, size).transpose(1, 2, 0).astype(np.float64)
    points = human.key_points()
    # the skeleton's own joints land where numpy's forward kinematics puts them
    rel = np.stack([points[1] - points[0], points[2] - points[0], points[4] - points[3], points[5] - points[3]])
    assert np.abs(rel - arm.key_points(human.scale)[0] @ skeleton.SKELETON_TO_AGENT.T).max() < 1e-6
    pixels = human.project(points, size)
    r, g, b = img[..., 0], img[..., 1] / np.maximum(img[..., 0], 1), img[..., 2] / np.maximum(img[..., 0], 1)
    masks = {2: (r > 100) & (g < 0.25) & (b < 0.25),  # the right hand: red
             5: (r > 100) & (g > 0.7) & (b < 0.3)}  # the left hand: yellow
    for k, mask in masks.items():
        rows, cols = np.nonzero(mask)
        assert len(rows) >= 10, (k, len(rows))
        assert np.hypot(cols.mean() + 0.5 - pixels[k, 0], rows.mean() + 0.5 - pixels[k, 1]) < 1.0
    # the right hand shows on the picture's left (the human faces the camera), as the agent's does
    assert pixels[2, 0] < size / 2 < pixels[5, 0]
    # the same camera and scenery: the corners (background) are the agent's own picture's
    world = PybulletWorld(spec)
    mine, theirs = human.render(40), world.render(40)
    for y, x in ((0, 0), (0, 39), (39, 0)):
        assert np.abs(mine[:, y, x].astype(int) - theirs[:, y, x]).max() <= 2
    world.close()
    human.close()


def test_human_picture_is_the_observation_picture():
    from mirrorlab.human.render import human_picture

    arm = clips.load_clip("dance_a").arms()
    a, b = human_picture("humanoid", arm, 10), human_picture("humanoid", arm, 40)
    assert a.shape == (3, 40, 40) and a.dtype == np.uint8
    assert np.abs(a.astype(int) - b).sum() > 0  # another pose, another picture


# --- bad input --------------------------------------------------------------------------------
def test_an_unknown_clip_name_lists_the_clips():
    with pytest.raises(MirrorlabError, match=r"unknown clip 'dance_c': choose one of .*dance_a, dance_b") as e:
        clips.load_clip("dance_c")
    assert "\n" not in str(e.value)


def test_a_clip_file_that_is_not_json_or_not_a_humanoid_clip_is_refused(tmp_path):
    bad = tmp_path / "clip.txt"
    bad.write_text("Loop: wrap\nFrames: 1 2 3\n")
    with pytest.raises(MirrorlabError, match="is not JSON") as e:
        clips.load_clip(str(bad))
    assert "\n" not in str(e.value)
    bad.write_text(json.dumps({"Loop": "wrap", "Frames": [[0.1] * 20, [0.0] * 20]}))
    with pytest.raises(MirrorlabError, match="frame 0 has 20 numbers"):
        clips.load_clip(str(bad))
    bad.write_text(json.dumps({"Frames": []}))
    with pytest.raises(MirrorlabError, match='no "Loop" and "Frames"'):
        clips.load_clip(str(bad))
    with pytest.raises(MirrorlabError, match="does not exist"):
        clips.load_clip(str(tmp_path / "no-such.txt"))


@pytest.mark.parametrize("speed", [0, -0.5, float("nan"), float("inf"), "abc"])
def test_a_speed_of_zero_or_below_is_refused(speed):
    clip = clips.load_clip("walk")
    with pytest.raises(MirrorlabError, match="speed") as e:
        clips.resample(clip, speed=speed)
    assert "\n" not in str(e.value) and "give" in str(e.value)


# --- the dance's measures, by hand --------------------------------------------------------------
def test_joint_and_position_errors_by_hand():
    q = np.array([[0.0, 1.0], [0.5, 1.0]])
    target = np.array([[0.1, 0.8], [0.5, 1.3]])
    assert measures.joint_error(q, target) == pytest.approx((0.1 + 0.2 + 0.0 + 0.3) / 4)
    assert measures.joint_error(q, target, joints=[1]) == pytest.approx((0.2 + 0.3) / 2)
    p = np.zeros((2, 2, 3))
    t = np.zeros((2, 2, 3))
    t[0, 0] = (0.003, 0.004, 0.0)  # 5 mm
    t[1, 1] = (0.0, 0.0, 0.012)  # 12 mm
    assert measures.position_error_mm(p, t) == pytest.approx((5 + 0 + 0 + 12) / 4)
    d = measures.frame_distances(q, target)
    assert d == pytest.approx([np.hypot(0.1, 0.2), 0.3])
    assert measures.fraction_within(d, 0.25) == 0.5 and measures.fraction_within([0.1, 0.2], 0.1) == 0.5
    with pytest.raises(MirrorlabError, match="same shape"):
        measures.joint_error(q, target[:1])


def test_lag_and_behind_by_hand():
    t = np.linspace(0, 4 * np.pi, 200)
    target = np.stack([np.sin(t), np.cos(t)], 1)
    late = np.roll(target, 3, axis=0)  # late[t] = target[t - 3]
    assert measures.signed_lag(late, target) == 3
    assert measures.signed_lag(np.roll(target, -2, axis=0), target) == -2
    assert measures.signed_lag(target, target) == 0
    seq = np.arange(5.0)[:, None]
    late, scored = measures.behind(seq, 2)
    assert late.ravel().tolist() == [0, 1, 2] and scored.ravel().tolist() == [2, 3, 4]
    with pytest.raises(MirrorlabError, match="frames late"):
        measures.behind(seq, 5)


def test_the_one_frame_behind_baseline_on_the_agents_own_bodies():
    """Exactly one frame late, on the body: the error is that of consecutive targets, more for Pepper's
    longer 0.05 s frames at full speed than at half speed."""
    full = motion.clip_targets("dance_a", "pepper", speed=1.0)
    half = motion.clip_targets("dance_a", "pepper", speed=0.5)
    b_full, b_half = dance.behind_baseline(full), dance.behind_baseline(half)
    assert b_full["wrist_error_mm"] > 1.5 * b_half["wrist_error_mm"] > 0
    expected = np.mean(np.abs(np.diff(half.q[:, half.driven], axis=0)))
    assert b_half["joint_error_rad"] == pytest.approx(expected, abs=1e-4)
    torso = dance.behind_baseline(motion.clip_targets("dance_a", "humanoid", speed=1.0))
    assert 20 < torso["wrist_error_mm"] < 100  # the human's own is 48 mm at 60 Hz


@pytest.mark.parametrize("agent", ["humanoid", "pepper"])
def test_arm_key_points_are_the_models_elbows_and_wrists(agent):
    """The analytic forward kinematics put the elbows and wrists where pybullet's model has them (its key-point
    links), on visited poses of each agent, to within a few millimetres."""
    q = pose_pool(get_agent(agent), "test").q[:20].astype(np.float64)
    ours, models = motion.arm_key_points(agent, q), dance.body_key_points(agent, q)
    origin = models - ours  # the two frames may differ by a fixed offset (where the model's torso stands)
    assert np.abs(origin - origin[0]).max() < 0.005
    assert np.abs(np.diff(ours, axis=0)).max() > 0.01  # the poses do differ


def test_pepper_reader_errors_in_millimetres_see_through_the_elbow_singularity():
    """Pepper's reader errors in mm: none for the true pose; an ElbowYaw error with the elbow straight moves no
    point (its radians overstate it), and the same error with the elbow bent moves the wrist."""
    pepper = get_agent("pepper")
    yaw, roll = pepper.joints.index("LElbowYaw"), pepper.joints.index("LElbowRoll")
    true = np.tile(np.asarray(pepper.start_pose, dtype=np.float64), (2, 1))
    true[0, roll], true[1, roll] = -0.0, -1.2  # straight (Pepper's left elbow rolls negative), bent
    off = true.copy()
    off[:, yaw] += 0.5
    assert arm_point_errors_mm(true, true, pepper)["mean"] == 0.0
    straight = arm_point_errors_mm(off[:1], true[:1], pepper)
    bent = arm_point_errors_mm(off[1:], true[1:], pepper)
    assert straight["left_wrist"] < 1.0 < 20.0 < bent["left_wrist"]
    assert set(f"val_error_{k}_mm" for k in bent) <= set(log_columns(pepper))
    assert arm_point_errors_mm(true, true, get_agent("humanoid")) is None  # the torso is read in key points
