"""Checks for chapter 14, the dance (thesis 5.4, 6).

| exercise | the learner writes |
|---|---|
| ``upper_arm_direction(q)`` | the upper arm's unit direction from shoulder quaternions (..., 4) stored (w, x, y, z), normalised first |
| ``agent_times(key_times, speed, dt, cycles)`` | the agent's frame times that play a looping clip ``cycles`` times at ``speed``, and the clip time each frame shows |

The references are mirrorlab's: :func:`mirrorlab.human.quaternions.quat_to_matrix` applied to the hanging
arm :data:`mirrorlab.human.skeleton.HANG`, and the frame times of :func:`mirrorlab.human.clips.resample`.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import math

import numpy as np

from mirrorlab.human import clips, quaternions, skeleton
from mirrorlab.course.exercises import ExerciseFailed, Rules, call, expect_answer, expect_same_dtype, fail, passed

DIRECTION_RULES = Rules(forbidden_objects=((quaternions.quat_to_matrix,
                                            "write the rotation of the hanging arm yourself"),
                                           (skeleton.ArmPose.directions, "write the rotation yourself")))
TIMES_RULES = Rules(forbidden_objects=((clips.resample, "count the frames yourself"),))


def reference_upper_arm_direction(q):
    """R(q / |q|) (0, -1, 0): the hanging arm turned by each quaternion (..., 4) -> (..., 3)."""
    return quaternions.quat_to_matrix(q) @ skeleton.HANG  # quat_to_matrix normalises q first


def _written_upper_arm_direction(q):
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)  # a new array: the input stays as it was
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    # R(q) (0, -1, 0) is minus R's second column
    return -np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], axis=-1)


def _quaternions(rng, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _direction_cases():
    rng = np.random.default_rng(14)
    q = np.concatenate([[[1.0, 0, 0, 0], [math.cos(0.5), math.sin(0.5), 0, 0]], _quaternions(rng, 8)])
    q = q * rng.uniform(0.9, 1.1, (len(q), 1))  # off unit length, as a sum or an interpolation of quaternions is
    both = (_quaternions(rng, 6) * rng.uniform(0.9, 1.1, (6, 1))).reshape(3, 2, 4).astype(np.float32)  # (T, side, 4)
    return [q, both]


def check_upper_arm_direction(fn) -> None:
    for q in _direction_cases():
        want = reference_upper_arm_direction(q.astype(np.float64))
        what = f"upper_arm_direction(q) for q {q.dtype} {q.shape}"
        try:
            got = call(fn, q, name="upper_arm_direction", rules=DIRECTION_RULES,
                       references=_references("upper_arm_direction"))
        except ExerciseFailed as e:
            if q.ndim > 2 and ("IndexError" in str(e) or "ValueError" in str(e)):
                fail(f"{what} {str(e).split(' raised ')[-1]}: index the last axis (q[..., 0]) and stack along it "
                     f"(axis=-1), so that any leading shape works")
            raise
        if np.shape(got) != want.shape:
            fail(f"{what} should return one direction per quaternion, shape {want.shape}, not {np.shape(got)}: index "
                 f"the last axis (q[..., 0]) and stack along it (axis=-1), whatever the leading shape")
        expect_same_dtype(np.asarray(got), q, "upper_arm_direction")
        p = q.astype(np.float64)
        r = quaternions.quat_to_matrix(p)
        xyzw = quaternions.quat_to_matrix(np.concatenate([p[..., 1:], p[..., :1]], -1)) @ skeleton.HANG
        w, x, y, z = np.moveaxis(p, -1, 0)
        raw = -np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], axis=-1)
        wrong = [
            (np.einsum("...ji,j->...i", r, skeleton.HANG), "that is the inverse rotation (R transposed): turn the "
             "hanging arm by R(q), not by its conjugate"),
            (-want, "the arm hangs along the skeleton's -y (its y is up): start from (0, -1, 0), not (0, 1, 0)"),
            (xyzw, "the clips store quaternions as (w, x, y, z), the scalar first, not (x, y, z, w) as pybullet does"),
            (raw, "these quaternions are not of unit length, so R(q) also stretches: divide q by its norm first "
                  "(the directions then have length 1)"),
        ]
        expect_answer(np.asarray(got, dtype=np.float64), want, what, wrong,
                      rtol=1e-5 if q.dtype == np.float32 else 1e-9, atol=1e-6 if q.dtype == np.float32 else 1e-12)
    passed("upper_arm_direction", "agrees with mirrorlab.human.skeleton on every quaternion, of any length and shape")


def reference_agent_times(key_times, speed, dt, cycles=1):
    """(agent times k dt, clip times): the frames :func:`mirrorlab.human.clips.resample` makes for ``cycles`` plays."""
    duration = float(key_times[-1])
    total = cycles * duration
    n = int(math.floor(total / (speed * dt) + 1e-9)) + 1
    agent_t = np.arange(n) * dt
    s = np.minimum(agent_t * speed, total)
    return agent_t, s - duration * np.minimum(np.floor(s / duration), cycles - 1)


def _written_agent_times(key_times, speed, dt, cycles=1):
    duration = key_times[-1]  # the clip's key frames start at 0
    n = int(cycles * duration / (speed * dt) + 1e-9) + 1  # cycles plays of duration / speed seconds each
    times = dt * np.arange(n)
    clip_time = speed * times
    play = np.minimum(np.floor(clip_time / duration), cycles - 1)  # which play: the last one keeps its end
    return times, clip_time - play * duration


def _times_cases():
    dance_a = clips.load_clip("dance_a").times
    return [(dance_a, 0.5, 0.05, 1), (np.array([0.0, 0.3, 1.1]), 2.0, 0.0165, 2), (dance_a, 1.0, 1 / 60, 3),
            (np.array([0.0, 0.4, 1.0]), 1.0, 0.25, 2)]


def check_agent_times(fn) -> None:
    for key_times, speed, dt, cycles in _times_cases():
        want_t, want_s = reference_agent_times(key_times, speed, dt, cycles)
        duration = float(key_times[-1])
        got = call(fn, key_times, speed, dt, cycles, name="agent_times", rules=TIMES_RULES,
                   references=_references("agent_times"))
        label = f"agent_times for {cycles} plays of a {duration:.4g} s clip at speed {speed}, dt {dt:.4g}"
        if not (isinstance(got, (tuple, list)) and len(got) == 2):
            fail("agent_times should return two arrays: the agent's frame times and the clip time each frame shows")
        got_t, got_s = np.asarray(got[0]), np.asarray(got[1])
        for g in (got_t, got_s):
            if g.dtype.kind == "f":  # whole numbers of frames may come as integers (dt = 0.25)
                expect_same_dtype(g, key_times, "agent_times")
        got_t, got_s = got_t.astype(np.float64), got_s.astype(np.float64)
        n = len(want_t)
        one = int(math.floor(duration / (speed * dt) + 1e-9)) + 1
        counts = [(int(math.floor(cycles * duration * speed / dt + 1e-9)) + 1,
                   "at half speed the clip lasts twice as long: divide the duration by the speed, do not multiply"),
                  (n - 1, "count the first frame too: k = 0, 1, ..., floor(cycles duration / (speed dt)), one more "
                          "than the quotient"),
                  (one, "the agent plays the clip `cycles` times: count the frames of all of them, "
                        "cycles duration / speed seconds")]
        if got_t.shape != want_t.shape or got_s.shape != want_t.shape:
            for count, sentence in counts:
                if count != n and got_t.shape == (count,):
                    fail(sentence)
            fail(f"{label} should give {n} frame times and {n} clip times (the plays last {cycles * duration / speed:.4g}"
                 f" s), not {got_t.size} and {got_s.size}")
        expect_answer(got_t, want_t, f"{label}: the agent's times", [
            (want_t * speed, "the agent's times are k dt; the clip's own time is speed k dt")], rtol=1e-9, atol=1e-12)
        s = speed * want_t
        wrong = [
            (want_t, "the clip time a frame shows is speed k dt, not the agent's time k dt"),
            (s, "the clip loops: after each play its time starts again from 0 (take off a whole duration per play)"),
            (np.mod(s, duration), "the last frame of the last play shows the clip's end, the duration, not its start: "
                                  "wrap only between plays"),
        ]
        expect_answer(got_s, want_s, f"{label}: the clip times", wrong, rtol=1e-9, atol=1e-9)
    passed("agent_times", "a clip at speed s lasts its duration over s, and starts again at each play")


CHECKS = {"upper_arm_direction": check_upper_arm_direction, "agent_times": check_agent_times}
REFERENCE = {"upper_arm_direction": _written_upper_arm_direction, "agent_times": _written_agent_times}
"""exercise name -> a correct answer"""


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers and mirrorlab's functions."""
    return {"upper_arm_direction": {"ch14.reference_upper_arm_direction": reference_upper_arm_direction,
                                    "ch14._written_upper_arm_direction": _written_upper_arm_direction,
                                    "mirrorlab.human.quaternions.quat_to_matrix": quaternions.quat_to_matrix},
            "agent_times": {"ch14.reference_agent_times": reference_agent_times,
                            "ch14._written_agent_times": _written_agent_times,
                            "mirrorlab.human.clips.resample": clips.resample}}[name]
