"""Chapter 15's checks (Pepper over NAOqi) name plausible mistakes."""
import numpy as np
import pytest

from mirrorlab.course.exercises import ExerciseFailed, ch15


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
