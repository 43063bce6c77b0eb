"""Chapter 15's checks (Pepper over NAOqi) name plausible mistakes."""
import re

import numpy as np
import pytest

from conftest import own_copy
from mirrorlab.naoqi import camera
from mirrorlab.naoqi.camera import to_observation  # as chapter 15's first cell imports it

from mirrorlab.course.exercises import ExerciseFailed, ch15


_CAMERA = own_copy(ch15._written_camera_observation)  # the checks reject a call of the reference itself
_STARTS = own_copy(ch15.reference_cycle_starts)


def _camera_blanking_the_picture(rgb, size):
    observation = _CAMERA(rgb, size)
    rgb[:] = 0  # the right observation, but the caller's picture is gone
    return observation


def _zeroing_durations(durations, period):
    starts, t = [], 0.0
    for k in range(len(durations)):
        t = max(t, k * period)
        starts.append(t)
        t += durations[k]
        durations[k] = 0.0  # the right starts, but the caller's durations are gone
    return np.array(starts)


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
    (_zeroing_durations, "changes the caller's `durations`: work on a copy"),
    (lambda d, p: _STARTS(d, p).astype(np.float32), "returns float32 for float64"),
    (lambda d, p: ch15.reference_cycle_starts(d, p), "calls the reference answer `ch15.reference_cycle_starts`"),
])
def test_cycle_starts_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=re.escape(message)):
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
    (lambda rgb, size: _CAMERA(rgb, size).transpose(1, 2, 0), "channels first"),
    (lambda rgb, size: _CAMERA(rgb, size) / 255.0, "uint8"),
    (lambda rgb, size: ch15.reference_camera_observation(rgb, size), "calls the reference answer"),
    (_camera_blanking_the_picture, "changed its argument `rgb` in place"),
    (lambda rgb, size: to_observation(rgb, size), "calls the reference answer `mirrorlab.naoqi.camera.to_observation`"),
    (lambda rgb, size: camera.to_observation(rgb, size),
     "calls the reference answer `mirrorlab.naoqi.camera.to_observation`"),
])
def test_camera_observation_mistakes(wrong, message):
    with pytest.raises(ExerciseFailed, match=re.escape(message)):
        ch15.check_camera_observation(wrong)


@pytest.mark.parametrize("name", list(ch15.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch15.CHECKS[name](own_copy(ch15.REFERENCE[name]))  # the reference itself is rejected
    assert capsys.readouterr().out.startswith(f"correct: {name}")
