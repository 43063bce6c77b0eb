"""Checks for chapter 01, the dancer in the mirror (thesis 1, 3.4, 3.6).

| exercise | the learner writes |
|---|---|
| ``episode_reward(potentials)`` | the sum of an episode's velocity rewards from its potentials D_0 .. D_T |
| ``reached_at(potentials, threshold, hold)`` | the frame at which a pose counts as reached (the thesis code's protocol), or None |

The references are mirrorlab's: :func:`mirrorlab.envs.rewards.velocity` summed over
the episode, and the rule of :func:`mirrorlab.evaluation.still.evaluate_poses`.
The answers may not call them (the reward is the exercise: r_t = D_{t-1} - D_t),
nor the check's own answers, nor change the list they are given.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import numbers

import numpy as np

from mirrorlab.course.exercises import (KEEP_INPUTS, Rules, call, expect_answer, expect_equal, expect_same_dtype, fail,
                                        passed)
from mirrorlab.envs import rewards
from mirrorlab.envs.rewards import velocity

REWARD_RULES = Rules(forbidden_objects=tuple((f, "write r_t = D_{t-1} - D_t yourself") for f in (
    rewards.velocity, rewards.episode_rewards, rewards.get_reward)))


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
        got = call(fn, list(d), name="episode_reward", rules=REWARD_RULES, references=_references("episode_reward"))
        # a list of Python floats is float64: a float32 total has lost digits the log would show
        if np.asarray(got).dtype in (np.float16, np.float32):
            expect_same_dtype(np.asarray(got), np.asarray(d), "episode_reward")
        wrong = [
            (d[-1] - d[0], "the velocity reward is D_{t-1} - D_t: getting closer must pay, so the sum is D_0 - D_T"),
            (-float(np.sum(d[1:])), "this is the absolute reward's sum (-D_t); the velocity reward is D_{t-1} - D_t"),
            (float(np.sum(np.diff(d)) * -1 + d[0]), "only differences of D count; D_0 itself is not a reward"),
            (d[1] - d[-1], "episode_reward leaves out the first frame's reward D_0 - D_1: sum t from 1 to T"),
            (d[0] - d[-2], "episode_reward leaves out the last frame's reward D_{T-1} - D_T: sum t from 1 to T"),
            ((d[0] - d[-1]) / (len(d) - 1), "episode_reward averages the rewards: the log reports their total"),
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
    # (base, 0.3, 50): the 0.2 frame is under this threshold, so an answer that ignores `threshold` is late
    cases = [(base, 0.1, 50), (base, 0.1, 30), ([0.09] * 49 + [0.2], 0.1, 50), ([0.1] * 80, 0.1, 50),
             ([0.3] * 20 + [0.01] * 60, 0.1, 50), (base, 0.3, 50)]
    for d, threshold, hold in cases:
        want = reference_reached_at(d, threshold, hold)
        got = call(fn, list(d), threshold, hold, name="reached_at", rules=KEEP_INPUTS,
                   references=_references("reached_at"))
        if got is not None and (isinstance(got, bool) or not isinstance(got, numbers.Integral)):
            fail(f"reached_at returned {got!r}, a {type(got).__name__}: return the frame number as an int "
                 f"(t + 1), or None")
        if want is None and got is not None:
            if got < 1:
                fail(f"reached_at returned {got} for a pose that is never reached: return None, which no frame "
                     f"number can be mistaken for")
            if list(d) == [0.1] * 80:
                fail("a potential equal to the threshold is not under it: use d < threshold")
            fail(f"reached_at returned {got} for a pose that is never held under {threshold} for {hold} "
                 "consecutive frames: a frame over the threshold must restart the count")
        if want is not None and got == want - 1:
            fail(f"reached_at returned {got}, one too early: frames count from 1, so the pose is reached at frame {want}")
        if want is not None and isinstance(got, numbers.Integral) and got < want:
            fail(f"reached_at returned frame {got}, before the pose was held for {hold} consecutive frames "
                 f"(frame {want}): a frame over the threshold must restart the count")
        if want is not None and got == want + 1:
            fail(f"reached_at returned {got}, one frame late: the pose is reached on the frame that completes "
                 f"the hold (run >= hold, not run > hold)")
        if threshold != 0.1 and got == reference_reached_at(d, 0.1, hold):
            fail(f"reached_at ignores its `threshold` argument ({threshold} here): compare with threshold, not 0.1")
        expect_equal(got, want, f"reached_at(potentials, {threshold}, {hold})")
    passed("reached_at")


def _written_episode_reward(potentials):
    return sum(potentials[t - 1] - potentials[t] for t in range(1, len(potentials)))


REFERENCE = {"episode_reward": _written_episode_reward, "reached_at": reference_reached_at}
CHECKS = {"episode_reward": check_episode_reward, "reached_at": check_reached_at}


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers and mirrorlab's function."""
    return {"episode_reward": {"ch01.reference_episode_reward": reference_episode_reward,
                               "ch01._written_episode_reward": _written_episode_reward,
                               "mirrorlab.envs.rewards.velocity": rewards.velocity,
                               "mirrorlab.envs.rewards.episode_rewards": rewards.episode_rewards,
                               "mirrorlab.envs.rewards.get_reward": rewards.get_reward},
            "reached_at": {"ch01.reference_reached_at": reference_reached_at}}[name]
