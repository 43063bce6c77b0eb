"""The checks of chapters 01, 08-12 and 15 pass the reference and name plausible mistakes (08's mistakes: test_exercises_08.py)."""
import math

import numpy as np
import pytest

import torch
from torch.nn import functional as F

from mirrorlab.exercises import ExerciseFailed, ch01, ch08, ch09, ch10, ch11, ch12, ch15

MODULES = [ch01, ch08, ch09, ch10, ch11, ch12, ch15]


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__.rsplit(".", 1)[-1])
def test_references_pass_and_stubs_are_not_written_yet(module, capsys):
    for name, check in module.CHECKS.items():
        check(module.REFERENCE[name])
        assert capsys.readouterr().out.startswith(f"correct: {name}")

        def stub(*args):
            raise NotImplementedError()

        with pytest.raises(ExerciseFailed, match="not written yet"):
            check(stub)


@pytest.mark.parametrize("wrong, message", [
    (lambda m, r, a: sum(x * 9.81 * y * math.cos(a) for x, y in zip(m, r)), "not r cos"),
    (lambda m, r, a: sum(x * y * math.sin(a) for x, y in zip(m, r)), "multiply the masses by g"),
])
def test_gravity_torque_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=message):
        ch11.check_gravity_torque(wrong)


@pytest.mark.parametrize("wrong, message", [
    (lambda dp, d, a: dp - d + 0.1 * np.linalg.norm(a), "the cost is added"),
    (lambda dp, d, a: dp - d - 0.1 * np.abs(a).sum(), "Euclidean norm"),
    (lambda dp, d, a: dp - d, "cost 0.1"),
])
def test_velocity_costs_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=message):
        ch11.check_velocity_costs_reward(wrong)


@pytest.mark.parametrize("wrong, message", [
    (lambda c, a, lo, hi, v, f: np.clip(c + 0.05 * (hi - lo) * a, lo, hi), "10 % of max speed cannot move"),
    (lambda c, a, lo, hi, v, f: c + np.clip(0.05 * (hi - lo) * a, -0.1 * v * f, 0.1 * v * f), "inside the joint limits"),
    (lambda c, a, lo, hi, v, f: np.clip(c + np.clip(0.05 * (hi - lo) * a, -v * f, v * f), lo, hi), "at 10 % of max speed"),
])
def test_next_command_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=message):
        ch12.check_next_command(wrong)


def test_joint_distance_mistakes():
    with pytest.raises(ExerciseFailed, match="sum of absolute differences"):
        ch12.check_joint_distance(lambda q, t: float(np.abs(np.asarray(q) - t).sum()))
    with pytest.raises(ExerciseFailed, match="square root"):
        ch12.check_joint_distance(lambda q, t: float(((np.asarray(q) - t) ** 2).sum()))


def test_episode_reward_and_reached_at_mistakes():
    with pytest.raises(ExerciseFailed, match="getting closer must pay"):
        ch01.check_episode_reward(lambda d: d[-1] - d[0])

    def at_or_under(d, threshold, hold):
        run = 0
        for t, x in enumerate(d):
            run = run + 1 if x <= threshold else 0
            if run >= hold:
                return t + 1
        return None

    with pytest.raises(ExerciseFailed, match="not under it"):
        ch01.check_reached_at(at_or_under)

    def never_restarts(d, threshold, hold):
        count = 0
        for t, x in enumerate(d):
            count += x < threshold
            if count >= hold:
                return t + 1
        return None

    with pytest.raises(ExerciseFailed, match="restart the count"):
        ch01.check_reached_at(never_restarts)


def test_understanding_exercise_mistakes():
    with pytest.raises(ExerciseFailed, match="divide by 255"):
        ch09.check_to_float_image(lambda x: x.float() / 256)
    with pytest.raises(ExerciseFailed, match="convert with .float"):
        ch09.check_to_float_image(lambda x: x // 255)
    with pytest.raises(ExerciseFailed, match="Euclidean distance"):
        ch09.check_keypoint_errors(lambda p, t: np.abs(p - t).reshape(len(p), 2, 2).sum(-1).mean(0))


def test_three_approaches_exercise_mistakes():
    with pytest.raises(ExerciseFailed, match="reads no target state"):
        ch10.check_mlp_inputs(lambda size, s, t, use: 128 + s + t)
    with pytest.raises(ExerciseFailed, match="32 maps"):
        ch10.check_mlp_inputs(lambda size, s, t, use: 256 + s + (t if use else 0))
    with pytest.raises(ExerciseFailed, match="bias is added twice"):
        ch10.check_split_first_conv(lambda a, b, w, bias: F.conv2d(a, w[:, :3], bias, stride=2)
                                    + F.conv2d(b, w[:, 3:], bias, stride=2))
    with pytest.raises(ExerciseFailed, match="own weights"):
        ch10.check_split_first_conv(lambda a, b, w, bias: F.conv2d(a, w[:, :3], bias, stride=2)
                                    + F.conv2d(b, w[:, :3], None, stride=2))
    with pytest.raises(ExerciseFailed, match="divide its columns by sigma"):
        ch10.check_read_through(lambda w, mu, sigma, rw, rb: (w @ rw, w @ (rb - mu)))
    with pytest.raises(ExerciseFailed, match="takes off mu"):
        ch10.check_read_through(lambda w, mu, sigma, rw, rb: ((w / sigma) @ rw, (w / sigma) @ rb))
    with pytest.raises(ExerciseFailed, match="two tensors"):
        ch10.check_read_through(lambda w, mu, sigma, rw, rb: (w / sigma) @ rw)


def _fixed_sleeps(durations, period):
    return np.concatenate([[0.0], np.cumsum(np.asarray(durations) + period)[:-1]])


def _no_catching_up(durations, period):
    starts, t = [], 0.0
    for d in durations:
        starts.append(t)
        t = max(t + d, t + period)
    return np.array(starts)


@pytest.mark.parametrize("wrong, message", [
    (_fixed_sleeps, "fixed sleep after the calls"),
    (_no_catching_up, "the schedule catch up"),
    (lambda d, p: np.arange(len(d)) * p, "cannot start before the previous one"),
])
def test_cycle_starts_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=message):
        ch15.check_cycle_starts(wrong)


def _squashed(rgb, size):
    import cv2

    return cv2.resize(rgb, (size, size), interpolation=cv2.INTER_AREA).transpose(2, 0, 1)


def _top_left(rgb, size):
    import cv2

    s = min(rgb.shape[:2])
    return cv2.resize(np.ascontiguousarray(rgb[:s, :s]), (size, size), interpolation=cv2.INTER_AREA).transpose(2, 0, 1)


@pytest.mark.parametrize("wrong, message", [
    (_squashed, "crop the centre square first"),
    (_top_left, "not the top-left one"),
    (lambda rgb, size: ch15.reference_camera_observation(rgb, size).transpose(1, 2, 0), "channels first"),
    (lambda rgb, size: ch15.reference_camera_observation(rgb, size) / 255.0, "uint8"),
])
def test_camera_observation_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=message):
        ch15.check_camera_observation(wrong)
