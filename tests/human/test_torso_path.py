"""The torso's target path over a whole clip (mirrorlab.human.torso_path): within the body's reach in every
frame, never an arm in the body (judged by pybullet on the model itself), and as like the human as the path
chosen frame by frame."""
import numpy as np
import pytest

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.dance import measures
from mirrorlab.envs import get_agent
from mirrorlab.envs.humanoid_body import humanoid_body
from mirrorlab.human import clips, motion
from mirrorlab.human.arms import humanoid_fk
from mirrorlab.human.torso_path import TorsoContacts, limit_steps, part_distances

FRAME = 0.0165


def _path(clip, body="thesis", speed=1.0, path="whole-clip"):
    arm = clips.resample(clips.load_clip(clip), speed=speed, dt=FRAME, cycles=1)
    return motion.retarget(arm, humanoid_body(body), path=path)


def _wrists(q):
    return np.stack([humanoid_fk(q[:, 0:3], "right")[1], humanoid_fk(q[:, 3:6], "left")[1]], 1)


@pytest.fixture(scope="module")
def contacts():
    with TorsoContacts(get_agent("humanoid")) as c:
        yield c


@pytest.mark.parametrize("clip", clips.clip_names())
def test_the_path_keeps_within_the_bodys_reach_and_out_of_its_way_on_every_clip(clip, contacts):
    """The thesis's torso (free speed 4 rad/s: 0.066 rad a frame), at 1x: the tightest reach; the frame-by-frame
    path of the same clip is where the jumps and contacts were."""
    r = _path(clip)
    spec = get_agent("humanoid")
    assert np.all(r.q >= spec.ranges[:, 0]) and np.all(r.q <= spec.ranges[:, 1])
    assert np.abs(np.diff(r.q, axis=0)).max() <= spec.actuator.free_speed * FRAME + 1e-12
    assert contacts.depth(r.q).max() < 1e-4, "an arm in the torso or the other arm"


def test_the_frame_by_frame_path_jumps_and_touches_where_the_whole_clip_path_does_not(contacts):
    r = _path("dance_a", path="frame-by-frame")
    assert np.abs(np.diff(r.q, axis=0)).max() > 1.0
    assert (contacts.depth(r.q) > 1e-3).mean() > 0.05


@pytest.mark.parametrize("clip", ["dance_a", "dance_b"])
def test_the_dance_bodys_path_is_as_like_the_human_as_the_best_pose_of_each_frame(clip):
    """The likeness: the body's wrists at its targets against the human's (moved onto its shoulders, at its
    lengths), the whole-clip path of the dance's body at 1x within 1.25 times the frame-by-frame path's."""
    smooth, each = _path(clip, "dance"), _path(clip, "dance", path="frame-by-frame")
    like = [measures.position_error_mm(_wrists(r.q), r.key_points[:, [1, 3]]) for r in (smooth, each)]
    assert like[0] <= 1.25 * like[1], like


def test_the_capsules_are_near_pybullets_distances(contacts):
    """part_distances (numpy, every frame at once) against pybullet on the model, on random poses, where the
    parts are within 2 cm of touching (deep overlaps are measured differently): at most the path's margin
    farther (the capsules' round ends are larger than the cylinders' flat ones: nearer by up to 3 cm), and never
    a pair that pybullet finds overlapping outside the margin."""
    from mirrorlab.human.torso_path import CONTACT_MARGIN

    spec = get_agent("humanoid")
    q = np.random.default_rng(3).uniform(spec.ranges[:, 0], spec.ranges[:, 1], (300, 6))
    ours, theirs = part_distances(q), contacts.distances(q, reach=0.05)
    near = np.abs(theirs) < 0.02
    assert near.sum() > 50 and (theirs < 0).sum() > 50
    assert (ours - theirs)[near].max() < CONTACT_MARGIN and (theirs - ours)[near].max() < 0.03
    assert np.all(ours[theirs < 0] < CONTACT_MARGIN)


def test_limit_steps_bounds_every_step_inside_the_limits():
    q = np.array([[0.0], [1.0], [1.0], [-1.0]])
    out = limit_steps(q, np.array([0.3]), np.array([-0.5]), np.array([0.5]))
    assert np.allclose(out[:, 0], [0.0, 0.3, 0.5, 0.2])


def test_an_unknown_body_or_path_is_one_line():
    with pytest.raises(MirrorlabError, match="unknown humanoid body 'fast': choose one of dance, thesis"):
        humanoid_body("fast")
    arm = clips.resample(clips.load_clip("walk"), dt=FRAME)
    with pytest.raises(MirrorlabError, match="unknown target path 'smooth': choose one of frame-by-frame, nearest, whole-clip"):
        motion.retarget(arm, "humanoid", path="smooth")


@pytest.mark.parametrize("clip", ["dance_a", "dance_b"])
def test_the_whole_clip_path_is_nearly_as_like_the_human_as_each_frames_nearest_pose(clip):
    """The likeness a continuous path pays: its wrists against the human's at most 1.25 times those of each
    frame's nearest pose taken on its own (``path="nearest"``, no cost on steps), on the dance's torso at 1x;
    and that nearest pose is nearer the human than the formulas' frame-by-frame pose."""
    from mirrorlab.dance.perform import clip_sequence, retarget_loss
    from mirrorlab.envs.humanoid_body import humanoid_body

    wrist = {path: retarget_loss(clip_sequence(clip, humanoid_body("dance"), 1.0, 1, path=path)[1])["wrist_mm"]
             for path in ("frame-by-frame", "whole-clip", "nearest")}
    assert wrist["whole-clip"] <= 1.25 * wrist["nearest"], wrist
    assert wrist["nearest"] < wrist["frame-by-frame"], wrist
