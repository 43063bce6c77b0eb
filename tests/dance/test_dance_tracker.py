"""The dance's tracker (recipe humanoid-dance-tracking): the dance's torso, on joint angles, trained on random and
synthetic motion, on the whole-clip path, led by DANCE_LEAD. Its measured numbers are in docs/dance.md; these bounds hold them
with a little room, so a retrain that loses the dance fails here."""
import pytest

from mirrorlab.core.paths import DATA
from mirrorlab.dance.perform import follow
from mirrorlab.evaluation.lead import DANCE_LEAD
from mirrorlab.learning.loaders import load_policy

TRACKER = DATA / "humanoid-dance-tracking" / "last.pt"


@pytest.fixture(scope="module")
def tracker():
    return load_policy(TRACKER)


def test_the_dance_tracker_is_on_the_dance_body(tracker):
    _, ckpt = tracker
    assert ckpt["env_kwargs"]["body"] == "dance" and ckpt["approach"] == "tracking"
    assert ckpt["env_kwargs"]["features"] == "joint_angles"


@pytest.mark.parametrize("clip, at_most", [("dance_b", 0.6), ("dance_a", 1.1)])
def test_the_dance_tracker_follows_a_clip_at_1x_near_one_frame_behind(tracker, clip, at_most):
    """Wrist error against the body at its targets, 1x, one cycle: dance_b within 0.6 times one frame behind
    (0.45 measured on two cycles), dance_a within 1.1 times (0.96), on the same path and frames."""
    policy, ckpt = tracker
    out = follow(policy, ckpt, clip, speed=1.0, cycles=1, lead=DANCE_LEAD, path="whole-clip")
    behind = out["one_frame_behind"]["wrist_error_mm"]
    assert out["wrist_error_mm"] <= at_most * behind, (out["wrist_error_mm"], behind)
    assert out["lag_frames"] <= 1
