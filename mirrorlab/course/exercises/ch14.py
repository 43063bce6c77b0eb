"""Checks for chapter 14, the dance (thesis 5.4, 6).

| exercise | the learner writes |
|---|---|
| ``upper_arm_direction(q)`` | the upper arm's unit direction from a clip's shoulder quaternions (w, x, y, z) |
| ``agent_times(duration, speed, dt)`` | the agent's frame times that play a clip of ``duration`` s at ``speed`` |

The references are mirrorlab's: :func:`mirrorlab.human.quaternions.quat_to_matrix` applied to the hanging
arm :data:`mirrorlab.human.skeleton.HANG`, and the frame times of :func:`mirrorlab.human.clips.resample`.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import math

import numpy as np

from mirrorlab.human import clips, quaternions, skeleton
from mirrorlab.course.exercises import Rules, call, expect_answer, expect_same_dtype, fail, passed

DIRECTION_RULES = Rules(forbidden_objects=((quaternions.quat_to_matrix,
                                            "write the rotation of the hanging arm yourself"),
                                           (skeleton.ArmPose.directions, "write the rotation yourself")))
TIMES_RULES = Rules(forbidden_objects=((clips.resample, "count the frames yourself"),))


def reference_upper_arm_direction(q):
    """R(q) (0, -1, 0): the hanging arm turned by each unit quaternion (T, 4) -> (T, 3)."""
    return quaternions.quat_to_matrix(q) @ skeleton.HANG


def _written_upper_arm_direction(q):
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    # the second column of R(q), negated: R(q) applied to (0, -1, 0)
    return -np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], axis=1)


def _quaternions(rng, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def check_upper_arm_direction(fn) -> None:
    rng = np.random.default_rng(14)
    q = np.concatenate([[[1.0, 0, 0, 0], [math.cos(0.5), math.sin(0.5), 0, 0]], _quaternions(rng, 8)])
    want = reference_upper_arm_direction(q)
    got = call(fn, q.copy(), name="upper_arm_direction", rules=DIRECTION_RULES,
               references=_references("upper_arm_direction"))
    if np.shape(got) != want.shape:
        fail(f"upper_arm_direction(q) of {len(q)} quaternions should return {len(q)} directions, shape "
             f"({len(q)}, 3), not {np.shape(got)}")
    expect_same_dtype(np.asarray(got), q, "upper_arm_direction")
    r = quaternions.quat_to_matrix(q)
    xyzw = quaternions.quat_to_matrix(np.concatenate([q[:, 1:], q[:, :1]], 1)) @ skeleton.HANG
    wrong = [
        (np.einsum("tji,j->ti", r, skeleton.HANG), "that is the inverse rotation (R transposed): turn the hanging arm "
                                                 "by R(q), not by its conjugate"),
        (-want, "the arm hangs along the skeleton's -y (its y is up): start from (0, -1, 0), not (0, 1, 0)"),
        (xyzw, "the clips store quaternions as (w, x, y, z), the scalar first, not (x, y, z, w) as pybullet does"),
    ]
    expect_answer(np.asarray(got, dtype=np.float64), want, "upper_arm_direction(q)", wrong, rtol=1e-7, atol=1e-9)
    if not np.allclose(got[0], [0, -1, 0]):
        fail("the identity quaternion (1, 0, 0, 0) leaves the arm hanging, (0, -1, 0)")
    passed("upper_arm_direction", "agrees with mirrorlab.human.skeleton on every quaternion")


def reference_agent_times(duration, speed, dt):
    """k dt for k = 0 .. floor(duration / (speed dt)): the frames :func:`mirrorlab.human.clips.resample` makes."""
    n = int(math.floor(duration / (speed * dt) + 1e-9)) + 1
    return np.arange(n) * dt


def _written_agent_times(duration, speed, dt):
    n = int(duration / (speed * dt) + 1e-9) + 1
    return dt * np.arange(n)


CASES = ((1.62, 1.0, 1 / 60), (1.62, 0.5, 0.05), (2.53, 0.5, 1 / 60), (1.62, 2.0, 0.0165), (1.0, 1.0, 0.25))


def check_agent_times(fn) -> None:
    for duration, speed, dt in CASES:
        want = reference_agent_times(duration, speed, dt)
        got = np.asarray(call(fn, duration, speed, dt, name="agent_times", rules=TIMES_RULES,
                              references=_references("agent_times")))
        if got.dtype.kind == "f":  # whole numbers of frames may come as integers (dt = 0.25), floats as float64
            expect_same_dtype(got, np.float64(dt), "agent_times")
        got = got.astype(np.float64)
        label = f"agent_times({duration}, {speed}, {dt:.4g})"
        n = len(want)
        wrong = [
            (np.arange(int(math.floor(duration * speed / dt + 1e-9)) + 1) * dt,
             "at half speed the clip lasts twice as long: divide the duration by the speed, do not multiply"),
            (np.arange(n - 1) * dt, "count the first frame too: k = 0, 1, ..., floor(duration / (speed dt)), "
                                    "one more than the quotient"),
            (np.arange(n) * dt * speed, "the times are the agent's, k dt; the clip's own time is speed k dt"),
        ]
        if got.shape != want.shape:
            for value, sentence in wrong:
                if value.shape == got.shape and np.allclose(value, got):
                    fail(sentence)
            fail(f"{label} should give {n} frame times (the clip lasts {duration / speed:.4g} s at speed {speed}), "
                 f"not {got.size}")
        expect_answer(got, want, label, wrong, rtol=1e-9, atol=1e-12)
    duration, speed, dt = CASES[1]
    got = np.asarray(call(fn, duration, speed, dt, name="agent_times", rules=TIMES_RULES,
                          references=_references("agent_times")))
    if not duration / speed - dt < got[-1] <= duration / speed + 1e-9:
        fail("the last frame should fall within one frame of the end, duration / speed")
    passed("agent_times", "a clip at speed s lasts its duration over s")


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
