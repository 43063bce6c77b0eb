"""Checks for chapter 01, the dancer in the mirror (thesis 1, 3.4, 3.6).

| exercise | the learner writes |
|---|---|
| ``episode_reward(potentials)`` | the sum of an episode's velocity rewards from its potentials D_0 .. D_T |
| ``reached_at(potentials, threshold, hold)`` | the frame at which a pose counts as reached (the thesis code's protocol), or None |

The references are mirrorlab's: :func:`mirrorlab.envs.rewards.velocity` summed over
the episode, and the rule of :func:`mirrorlab.evaluation.still.evaluate_poses`.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import numpy as np

from mirrorlab.course.exercises import KEEP_INPUTS, call, expect_answer, expect_equal, fail, passed
from mirrorlab.envs.rewards import velocity


def reference_episode_reward(potentials):
    d = [float(x) for x in potentials]
    return float(sum(velocity(d[t - 1], d[t], None) for t in range(1, len(d))))


def _potential_cases():
    rng = np.random.default_rng(1)
    yield [0.5, 0.4, 0.3, 0.35, 0.1]
    yield list(0.6 * np.exp(-np.linspace(0, 3, 300)) + 0.01 * rng.standard_normal(300))
    yield [0.2, 0.25, 0.3]


def check_episode_reward(fn) -> None:
    for d in _potential_cases():
        want = reference_episode_reward(d)
        got = call(fn, list(d), name="episode_reward", rules=KEEP_INPUTS)
        wrong = [
            (d[-1] - d[0], "the velocity reward is D_{t-1} - D_t: getting closer must pay, so the sum is D_0 - D_T"),
            (-float(np.sum(d[1:])), "this is the absolute reward's sum (-D_t); the velocity reward is D_{t-1} - D_t"),
            (float(np.sum(np.diff(d)) * -1 + d[0]), "only differences of D count; D_0 itself is not a reward"),
        ]
        expect_answer(got, want, "episode_reward(potentials)", wrong)
    passed("episode_reward", "the velocity rewards telescope to D_0 - D_T")


def reference_reached_at(potentials, threshold=0.1, hold=50):
    run = 0
    for t, d in enumerate(potentials):
        run = run + 1 if d < threshold else 0
        if run >= hold:
            return t + 1
    return None


def check_reached_at(fn) -> None:
    base = [0.5] * 10 + [0.05] * 30 + [0.2] + [0.05] * 60 + [0.5] * 5
    cases = [(base, 0.1, 50), (base, 0.1, 30), ([0.09] * 49 + [0.2], 0.1, 50), ([0.1] * 80, 0.1, 50),
             ([0.3] * 20 + [0.01] * 60, 0.1, 50)]
    for d, threshold, hold in cases:
        want = reference_reached_at(d, threshold, hold)
        got = call(fn, list(d), threshold, hold, name="reached_at", rules=KEEP_INPUTS)
        if want is None and got is not None:
            if list(d) == [0.1] * 80:
                fail("a potential equal to the threshold is not under it: use d < threshold")
            fail(f"reached_at returned {got} for a pose that is never held under {threshold} for {hold} "
                 "consecutive frames: a frame over the threshold must restart the count")
        if want is not None and got == want - 1:
            fail(f"reached_at returned {got}, one too early: frames count from 1, so the pose is reached at frame {want}")
        if want is not None and isinstance(got, int) and got < want:
            fail(f"reached_at returned frame {got}, before the pose was held for {hold} consecutive frames "
                 f"(frame {want}): a frame over the threshold must restart the count")
        expect_equal(got, want, f"reached_at(potentials, {threshold}, {hold})")
    passed("reached_at")


REFERENCE = {"episode_reward": reference_episode_reward, "reached_at": reference_reached_at}
CHECKS = {"episode_reward": check_episode_reward, "reached_at": check_reached_at}
