"""Checks for chapter 15, on a real robot (thesis 2.7, 3.2, 5.4).

| exercise | the learner writes |
|---|---|
| ``cycle_starts(durations, period)`` | when each control cycle starts, paced on deadlines (not on sleeps after the calls) |
| ``camera_observation(rgb, size)`` | a camera picture as the env's image: the centre square, resized, channels first |

The references are mirrorlab's: the naoqi backend's wall-clock schedule
(:class:`mirrorlab.naoqi.backend.NaoqiWorld`: each cycle waits for its
deadline ``k * period``, and a late cycle is followed at once) and
:func:`mirrorlab.naoqi.camera.to_observation`. ``REFERENCE`` holds correct
answers (the tests feed them to the checks).
"""
from __future__ import annotations

import cv2
import numpy as np

from mirrorlab.course.exercises import KEEP_INPUTS, call, expect_answer, expect_same_dtype, fail, passed
from mirrorlab.naoqi.camera import to_observation


def reference_cycle_starts(durations, period):
    """Cycle k starts at its deadline k * period, or when cycle k - 1 ends if that is later (s)."""
    starts, t = [], 0.0
    for k, d in enumerate(durations):
        t = max(t, k * period)
        starts.append(t)
        t += float(d)
    return np.array(starts)


def _duration_cases():
    rng = np.random.default_rng(15)
    yield np.full(10, 0.002), 0.02  # quick calls: every cycle on its deadline
    yield np.array([0.002, 0.05, 0.002, 0.002, 0.002, 0.002]), 0.02  # one slow call, then catching up
    yield rng.uniform(0.0005, 0.03, 50), 0.02  # calls sometimes longer than a cycle


def check_cycle_starts(fn) -> None:
    for durations, period in _duration_cases():
        want = reference_cycle_starts(durations, period)
        given = durations.copy()
        got = call(fn, given, period, name="cycle_starts", references={
            "ch15.reference_cycle_starts": reference_cycle_starts})
        if not np.array_equal(given, durations):
            fail("cycle_starts changes the caller's `durations`: work on a copy")
        if np.shape(got) == want.shape:
            expect_same_dtype(np.asarray(got), durations, "cycle_starts")
        sleeps = np.concatenate([[0.0], np.cumsum(durations + period)[:-1]])
        relative, t = [], 0.0
        for k, d in enumerate(durations):
            relative.append(t)
            t = max(t + d, t + period)
        wrong = [
            (sleeps, "this is a fixed sleep after the calls (the thesis's sleep(0.05)): each cycle then lasts the "
                     "period plus the calls' time, so the loop runs slower than 50 Hz"),
            (np.array(relative), "after a late cycle the next one must start at once and the schedule catch up: "
                                 "wait for the deadline k * period, not one period after the last start"),
            (np.arange(len(durations)) * period, "a cycle cannot start before the previous one has finished its calls"),
        ]
        expect_answer(got, want, "cycle_starts(...)", wrong, rtol=1e-9, atol=1e-12)
    durations, period = next(iter(_duration_cases()))
    n = len(durations)
    passed("cycle_starts", f"{n} cycles of 20 ms: {n / (reference_cycle_starts(durations, period)[-1] + period):.0f} Hz")


def reference_camera_observation(rgb, size):
    return to_observation(np.asarray(rgb, dtype=np.uint8), int(size))


def _written_camera_observation(rgb, size):
    h, w = rgb.shape[:2]
    s = min(h, w)
    y, x = (h - s) // 2, (w - s) // 2
    square = np.ascontiguousarray(rgb[y:y + s, x:x + s])
    return cv2.resize(square, (size, size), interpolation=cv2.INTER_AREA).transpose(2, 0, 1)


def _pictures():
    rng = np.random.default_rng(3)
    wide = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    wide[:, :8] = 255  # the sides of a wide picture are not the robot
    yield wide, 16
    yield rng.integers(0, 256, (120, 160, 3), dtype=np.uint8), 40
    yield rng.integers(0, 256, (80, 60, 3), dtype=np.uint8), 20  # a tall one


def check_camera_observation(fn) -> None:
    for rgb, size in _pictures():
        want = reference_camera_observation(rgb, size)
        got = call(fn, rgb.copy(), size, name="camera_observation", rules=KEEP_INPUTS, references={
            "ch15.reference_camera_observation": reference_camera_observation,
            "ch15._written_camera_observation": _written_camera_observation,
            "mirrorlab.naoqi.camera.to_observation": to_observation})
        g = np.asarray(got)
        if g.shape == (size, size, 3):
            fail(f"camera_observation gives (size, size, 3): the env's images are channels first, (3, {size}, {size})")
        if g.dtype != np.uint8:
            fail(f"camera_observation gives {g.dtype} values: the env's images are uint8, 0 to 255")
        h, w = rgb.shape[:2]
        s = min(h, w)
        squashed = cv2.resize(rgb, (size, size), interpolation=cv2.INTER_AREA).transpose(2, 0, 1)
        corner = cv2.resize(np.ascontiguousarray(rgb[:s, :s]), (size, size),
                            interpolation=cv2.INTER_AREA).transpose(2, 0, 1)
        y, x = (h - s) // 2, (w - s) // 2
        box = np.ascontiguousarray(rgb[y:y + s, x:x + s])
        nearest = cv2.resize(box, (size, size), interpolation=cv2.INTER_NEAREST).transpose(2, 0, 1)
        wrong = [
            (squashed, "the whole picture was squeezed into a square: crop the centre square first, so the robot keeps "
                       "its proportions"),
            (corner, "crop the centre square, not the top-left one: (W - side) // 2 and (H - side) // 2"),
            (nearest, "shrink with cv2.INTER_AREA (pixel-area averaging): nearest-neighbour picks pixels and aliases"),
        ]
        expect_answer(g.astype(np.float64), want.astype(np.float64), "camera_observation(...)", wrong, rtol=0, atol=0.5)
    passed("camera_observation")


REFERENCE = {"cycle_starts": reference_cycle_starts, "camera_observation": _written_camera_observation}
CHECKS = {"cycle_starts": check_cycle_starts, "camera_observation": check_camera_observation}
