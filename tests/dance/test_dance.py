"""The dance command: a policy following a clip (mirrorlab.dance.perform.follow, python -m mirrorlab dance)."""
import json

import numpy as np
import pytest

from conftest import error_line, run_cli
from mirrorlab.dance import perform as dance
from mirrorlab.human import clips, motion
from mirrorlab.learning.loaders import load_policy
from mirrorlab.core.paths import DATA

HUMANOID = DATA / "humanoid-modular" / "best.pt"


@pytest.fixture(scope="module")
def followed(tmp_path_factory):
    policy, ckpt = load_policy(HUMANOID)
    video = tmp_path_factory.mktemp("dance") / "dance.gif"
    return dance.follow(policy, ckpt, "dance_a", speed=0.5, cycles=1, video=str(video)), video


def test_the_dance_runs_every_frame_of_the_clip_and_scores_after_the_start(followed):
    out, _ = followed
    arm, r = dance.clip_sequence("dance_a", "humanoid", speed=0.5, cycles=1)
    assert out["frames"] == len(r.q) == len(arm)
    assert out["scored_from"] == dance.DANCE_SKIP + 1
    measures = ("joint_error_rad", "elbow_error_mm", "wrist_error_mm", "within_threshold")
    assert all(key in out and key in out["one_frame_behind"] for key in measures) and "lag_frames" in out
    assert 0 <= out["within_threshold"] <= 1 and out["wrist_error_mm"] > 0


def test_the_one_frame_behind_baseline_is_the_clip_own_step(followed):
    out, _ = followed
    _, r = dance.clip_sequence("dance_a", "humanoid", speed=0.5, cycles=1)
    q = r.q.astype(np.float32).astype(np.float64)
    k = dance.DANCE_SKIP
    step = np.abs(q[k:] - q[k - 1:-1])[:, r.driven].mean()
    assert out["one_frame_behind"]["joint_error_rad"] == pytest.approx(step, abs=1e-4)


def test_a_slower_clip_is_followed_closer(followed):
    """The same policy at half speed and at full speed: the fast clip's targets run away from it."""
    slow, _ = followed
    policy, ckpt = load_policy(HUMANOID)
    fast = dance.follow(policy, ckpt, "dance_a", speed=1.0, cycles=1)
    assert slow["joint_error_rad"] < fast["joint_error_rad"]
    assert slow["one_frame_behind"]["wrist_error_mm"] < fast["one_frame_behind"]["wrist_error_mm"]


def test_the_video_shows_human_agent_and_target_frame_by_frame(followed):
    out, video = followed
    from PIL import Image

    with Image.open(video) as gif:
        assert gif.n_frames >= out["frames"] // 2  # identical neighbours may merge
        assert gif.size[0] > 2.5 * gif.size[1]  # three pictures side by side
        assert gif.size[0] >= 640  # wide enough to watch


def test_an_mp4_is_written_by_opencv(tmp_path):
    import cv2

    pictures = [np.full((32, 48, 3), 10 * i, np.uint8) for i in range(5)]
    dance.write_video(pictures, tmp_path / "v.mp4", fps=20)
    cap = cv2.VideoCapture(str(tmp_path / "v.mp4"))
    frames = 0
    while cap.read()[0]:
        frames += 1
    cap.release()
    assert frames == 5


@pytest.mark.parametrize("args, words", [
    (["--clip", "nope"], "unknown clip 'nope': choose one of"),
    (["--speed", "0"], "--speed: 0 is out of range"),
    (["--video", "out.avi"], "ending in .mp4 or .gif"),
    (["--targets", "understand", "--understanding", "nowhere.pt"], "no understanding network of the human at"),
    (["--targets", "understand", "--understanding", "data/reacher-understanding/best.pt"], "not the human"),
    (["--understanding", "data/reacher-understanding/best.pt"], "read only with --targets understand"),
])
def test_bad_input_is_one_line(args, words):
    p = run_cli("dance", HUMANOID, *args)
    assert p.returncode == 2 and words in error_line(p.stderr) and "\n" not in error_line(p.stderr)


def test_clip_all_gives_a_row_per_clip_each_as_the_clip_alone(monkeypatch, capsys):
    """``dance --clip all``: one row per clip of the folder, each what ``follow`` gives for that clip; a clip that
    does not loop is played once. Two clips here (one looping, one not), in-process so the folder can be cut."""
    from mirrorlab.__main__ import main

    monkeypatch.setattr(clips, "clip_names", lambda: ["getup_faceup", "walk"])
    assert main(["dance", str(HUMANOID), "--clip", "all", "--speed", "0.5", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    policy, ckpt = load_policy(HUMANOID)
    assert [r["clip"] for r in rows] == ["getup_faceup", "walk"] and [r["cycles"] for r in rows] == [1, 2]
    assert rows[1] == json.loads(json.dumps(dance.follow(policy, ckpt, "walk", speed=0.5, cycles=2)))
    assert main(["dance", str(HUMANOID), "--clip", "all", "--speed", "0.5"]) == 0
    table = capsys.readouterr().out.strip().splitlines()
    assert len(table) == 4 and table[3].startswith("| walk | 2 |") and f"| {rows[1]['wrist_error_mm']:.1f} |" in table[3]


def test_clip_all_writes_no_video():
    p = run_cli("dance", HUMANOID, "--clip", "all", "--video", "out.mp4")
    assert p.returncode == 2 and "--video writes one clip" in error_line(p.stderr)


def test_a_reacher_policy_cannot_dance():
    p = run_cli("dance", DATA / "reacher-tracking" / "last.pt")
    assert p.returncode == 2 and "a clip's arms go onto humanoid or pepper" in error_line(p.stderr)


def test_the_command_prints_what_follow_returns():
    p = run_cli("dance", HUMANOID, "--speed", "0.5", "--cycles", "1", "--json", check=True)
    printed = json.loads(p.stdout[p.stdout.index("{"):])
    policy, ckpt = load_policy(HUMANOID)
    assert printed == json.loads(json.dumps(dance.follow(policy, ckpt, "dance_a", speed=0.5, cycles=1)))


def test_arm_from_agent_retargets_back_onto_the_same_elbows_and_wrists():
    """A human made to mimic random humanoid poses: retargeting it puts the torso's elbows and wrists where they
    were (the joint angles may take the other of two solutions; the key points are the labels)."""
    from mirrorlab.envs import get_agent
    from mirrorlab.envs.poses import random_movement

    poses = random_movement(get_agent("humanoid"), 40, 7, every=5)
    r = motion.retarget(motion.arm_from_agent("humanoid", poses.q), "humanoid")
    before = dance.body_key_points("humanoid", poses.q)
    after = dance.body_key_points("humanoid", r.q)
    # where an elbow bends backwards (the torso's elbows go to -0.3 rad) the human shows it straight-ish
    forward = (poses.q[:, [2, 5]] >= 0).all(1) & ~r.clamped.any(1)
    assert forward.sum() > 20 and np.abs(after - before)[forward].max() < 1e-6


def test_the_human_dataset_shows_the_human_and_labels_it_with_the_agent_pose(tmp_path):
    from mirrorlab.training.dataset import load_split, make_dataset
    from mirrorlab.human.render import human_picture

    make_dataset("humanoid", tmp_path / "d", train=6, val=2, seed=3, workers=1, progress=False, source="human")
    split, meta = load_split(tmp_path / "d", "train")
    assert meta["source"] == "human"
    # each label is the pose its picture shows: the human made to mimic it is the same picture
    arm = motion.arm_from_agent("humanoid", split.q.astype(np.float64))
    for i in range(6):
        shown = human_picture("humanoid", arm, i).astype(float)
        assert np.abs(split.images[i].astype(float) - shown).mean() < 1.0
    assert np.allclose(split.states, dance.body_key_points("humanoid", split.q).reshape(6, -1), atol=1e-5)
    assert not np.array_equal(split.images[0], split.images[1])


def test_the_human_in_the_mirror_replaces_the_target_picture_only():
    from mirrorlab.envs import make
    from mirrorlab.human.render import HumanInMirror, human_picture

    arm, r = dance.clip_sequence("dance_a", "humanoid", speed=0.5, cycles=1)
    import tempfile
    from pathlib import Path

    from mirrorlab.envs.sequences import SequenceSet

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "clip.npz"
        SequenceSet("humanoid", r.q[None].astype(np.float32), {}).save(path)
        plain = make("humanoid", obs_keys=("state", "target_state", "target_image"), moving=1, sequences=str(path),
                     episode_frames=50)
        env = HumanInMirror(make("humanoid", obs_keys=("state", "target_state", "target_image"), moving=1,
                                 sequences=str(path), episode_frames=50), arm)
        for e in (plain, env):
            e.reset(seed=1, options={"sequence": 0, "sequence_start": 0})
        for t in range(5):
            a = np.zeros(6)
            (p_obs, *_), (h_obs, *_) = plain.step(a), env.step(a)
        assert np.array_equal(p_obs["target_state"], h_obs["target_state"])
        assert np.array_equal(h_obs["target_image"], human_picture("humanoid", arm, env.unwrapped.target_index))
        assert not np.array_equal(p_obs["target_image"], h_obs["target_image"])
        plain.close()
        env.close()


def test_held_still_holds_every_kth_frame_of_the_clip_as_a_still_pose():
    """The clip's poses without its speed: every 20th frame of dance_a at 1x, each a pose-protocol target."""
    policy, ckpt = load_policy(HUMANOID)
    _, r = dance.clip_sequence("dance_a", "humanoid")
    out = dance.held_still(policy, ckpt, "dance_a", every=20)
    assert out["poses"] == out["attempted"] == len(r.q[::20]) and 0 <= out["reached"] <= out["poses"]
    assert out["at_a_limit"] == pytest.approx(r.clamped[::20][:, r.driven].any(1).mean(), abs=1e-4)
    assert out["pose_set"] == "dance_a every 20th frame" and out["hold_frames"] == 50


def test_a_policy_dances_on_its_own_bodys_whole_clip_path():
    """follow(path="whole-clip"): the torso's targets chosen for the whole clip within the body's reach (the
    checkpoint's body: its env_kwargs name it), shown as the env shows them; the result says which path and body."""
    from mirrorlab.envs.humanoid_body import HUMANOID, HUMANOID_DANCE

    policy, ckpt = load_policy(DATA / "humanoid-tracking" / "last.pt")
    assert dance.body_of(ckpt) is HUMANOID
    assert dance.body_of({**ckpt, "env_kwargs": {**ckpt["env_kwargs"], "body": "dance"}}) is HUMANOID_DANCE
    d = dance.follow(policy, ckpt, "dance_a", speed=0.25, cycles=1, path="whole-clip")
    assert d["path"] == "whole-clip" and "body" not in d and np.isfinite(d["wrist_error_mm"])
    _, r = dance.clip_sequence("dance_a", HUMANOID, 0.25, 1, path="whole-clip")
    assert np.abs(np.diff(r.q, axis=0)).max() <= HUMANOID.actuator.free_speed * 0.0165 + 1e-12
