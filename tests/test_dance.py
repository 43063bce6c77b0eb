"""The dance command: a policy following a clip (mirrorlab.dance.follow, python -m mirrorlab dance)."""
import json

import numpy as np
import pytest

from conftest import error_line, run_cli
from mirrorlab import dance, motion
from mirrorlab.loaders import load_policy
from mirrorlab.paths import DATA

HUMANOID = DATA / "humanoid-teacher-scratch" / "best.pt"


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
    (["--targets", "understand"], "no understanding network reads the human's arms yet"),
])
def test_bad_input_is_one_line(args, words):
    p = run_cli("dance", HUMANOID, *args)
    assert p.returncode == 2 and words in error_line(p.stderr) and "\n" not in error_line(p.stderr)


def test_a_reacher_policy_cannot_dance():
    p = run_cli("dance", DATA / "reacher-tracking" / "last.pt")
    assert p.returncode == 2 and "a clip's arms go onto humanoid or pepper" in error_line(p.stderr)


def test_the_command_prints_what_follow_returns():
    p = run_cli("dance", HUMANOID, "--speed", "0.5", "--cycles", "1", "--json", check=True)
    printed = json.loads(p.stdout[p.stdout.index("{"):])
    policy, ckpt = load_policy(HUMANOID)
    assert printed == json.loads(json.dumps(dance.follow(policy, ckpt, "dance_a", speed=0.5, cycles=1)))
