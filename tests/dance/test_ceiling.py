"""What a body allows on a clip: the controllers that know their body (mirrorlab.control.ceiling), scored by the
dance's measures (mirrorlab.dance.ceiling)."""
import numpy as np
import pytest
import torch

from conftest import ROOT
from mirrorlab.control import ceiling
from mirrorlab.dance import perform as dance
from mirrorlab.dance.ceiling import torso_ceiling, torso_tracking_ceiling
from mirrorlab.envs import get_agent


@pytest.fixture(scope="module")
def pepper_ckpt():
    ck = torch.load(ROOT / "data/pepper-random/best.pt", weights_only=True)
    return {"env": "pepper", "env_kwargs": ck["env_kwargs"]}


def test_the_command_follower_is_on_a_target_it_can_reach_in_one_frame(pepper_ckpt):
    """Fast enough (the whole range in a frame), the command follower is at every target when the frame ends:
    no lag, and its error is the position controller's alone."""
    with ceiling.faster_pepper(1.0, 1.0):
        d = dance.follow(ceiling.CommandFollower(1.0, 1.0), pepper_ckpt, "dance_a", speed=0.1, cycles=1)
    assert d["lag_frames"] == 0
    assert d["joint_error_rad"] < 0.5 * d["one_frame_behind"]["joint_error_rad"]


def test_the_thesis_command_cannot_keep_up_with_dance_a_at_half_speed(pepper_ckpt):
    d = dance.follow(ceiling.CommandFollower(), pepper_ckpt, "dance_a", speed=0.5, cycles=1)
    assert d["joint_error_rad"] > 3 * d["one_frame_behind"]["joint_error_rad"]
    assert d["lag_frames"] >= 3


def test_faster_pepper_is_undone_after_its_block():
    before = get_agent("pepper").actuator
    import mirrorlab.envs.pepper as pepper_env

    with ceiling.faster_pepper(0.3, 1.0):
        assert pepper_env.PEPPER.actuator.step_fraction == 0.3
    assert pepper_env.PEPPER.actuator == before


def test_the_torso_under_computed_torque_follows_a_slow_clip_closer_than_a_fast_one():
    fast = torso_ceiling("dance_a", speed=1.0, cycles=1)
    slow = torso_ceiling("dance_a", speed=0.25, cycles=1)
    assert fast["clip_joint_speed"]["beyond_free_speed"] > 0.5  # dance_a at 1x asks past 4 rad/s on most frames
    assert slow["clip_joint_speed"]["mean"] < fast["clip_joint_speed"]["mean"] / 3
    assert slow["wrist_error_mm"] < 0.5 * fast["wrist_error_mm"]
    assert fast["wrist_error_mm"] > fast["one_frame_behind"]["wrist_error_mm"]
    assert np.isfinite(slow["joint_error_rad"]) and slow["lag_frames"] <= 2


def test_the_torso_under_computed_torque_follows_its_own_random_movement_at_n_1():
    """Reading only what a tracker reads (the target now and its last change), the controller keeps under the
    threshold on the test sequences at a new pose every frame, with no lag: the torso's body allows Table 10's
    goal; and told a target that jumps, it only starts after the jump (it does not read the future)."""
    c = torso_tracking_ceiling(sequences=3)
    assert c["sequences"] == 3 and c["fraction_under_threshold"] >= 0.99 and c["lag_frames"] == 0
    assert c["mean_potential"] < 0.05
    g = np.zeros((30, 6))
    g[10:, 0] = 0.5  # the first joint's target steps at frame 10
    q = ceiling.computed_torque(g)
    assert np.abs(q[:10, 0]).max() < 1e-6 and q[-1, 0] > 0.2  # still until the jump, then on its way
    assert abs(ceiling.computed_torque(g, knows_next=True)[9, 0]) > 1e-3  # knowing the next frame, it leaves early


def test_on_a_smooth_slow_path_the_controller_ties_one_frame_behind():
    """Aiming to be at each target when its frame ends, the controller is not a frame early (as aiming at it
    when the frame starts was): at 0.1x, on the whole-clip path, within 1.1 times one frame behind."""
    c = torso_ceiling("dance_a", speed=0.1, cycles=1, path="whole-clip")
    assert c["wrist_error_mm"] <= 1.1 * c["one_frame_behind"]["wrist_error_mm"], c
    assert c["clip_joint_speed"]["beyond_free_speed"] == 0  # the path never asks past the body's free speed


def test_the_dance_body_keeps_up_with_dance_a_at_1x_where_the_thesis_body_cannot():
    """The dance's torso (64 N m, 16 rad/s) on its whole-clip path at 1x: its computed-torque ceiling under one
    frame behind; the thesis's (16 N m, 4 rad/s) on its own path far over it."""
    dance_body = torso_ceiling("dance_a", speed=1.0, cycles=1, body="dance", path="whole-clip")
    thesis = torso_ceiling("dance_a", speed=1.0, cycles=1, path="whole-clip")
    assert dance_body["body"] == "dance" and dance_body["clip_joint_speed"]["free_speed"] == 16.0
    assert dance_body["wrist_error_mm"] < dance_body["one_frame_behind"]["wrist_error_mm"]
    assert thesis["wrist_error_mm"] > 2 * thesis["one_frame_behind"]["wrist_error_mm"]
