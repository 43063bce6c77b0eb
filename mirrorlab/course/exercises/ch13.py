"""Checks for chapter 13, moving targets (thesis 3.7, 4.3, 5.1, Table 10).

| exercise | the learner writes |
|---|---|
| ``lag_curve(agent, target, max_lag)`` | the mean distance between agent(t) and target(t - k), for k = 0 .. max_lag |
| ``target_velocity(shown)`` | the target's velocity from the target states shown so far, one per frame |

The references are mirrorlab's: :func:`mirrorlab.evaluation.tracking.lag_curve` (with no frames
skipped: every k averages the frames t = max_lag .. T - 1) and
:class:`mirrorlab.envs.moving.TargetMotion`'s ``velocity``, on streams where the target
moves at a steady rate (a new pose every n frames), or has not moved yet.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import numpy as np

from mirrorlab.envs import moving

from mirrorlab.evaluation import tracking
from mirrorlab.course.exercises import Rules, call, expect_answer, expect_same_dtype, fail, passed

LAG_RULES = Rules(forbidden_objects=((tracking.lag_curve, "write the shifted distances yourself"),
                                     (tracking.lag, "write the shifted distances yourself")))
VELOCITY_RULES = Rules(forbidden_objects=((moving.TargetMotion, "difference the states yourself"),))


def reference_lag_curve(agent, target, max_lag):
    """d_k = mean over t = max_lag .. T-1 of |agent[t] - target[t - k]|, k = 0 .. max_lag: shape (max_lag + 1,)."""
    return tracking.lag_curve(agent, target, max_lag=max_lag, skip=0)


def _written_lag_curve(agent, target, max_lag):
    T = len(agent)
    return np.array([np.linalg.norm(agent[max_lag:] - target[max_lag - k:T - k], axis=1).mean()
                     for k in range(max_lag + 1)])


def _follower(T: int, k: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """A smooth 2-D target path (T, 2) and an agent k frames behind it, with a little noise."""
    t = np.arange(T + k)
    path = np.stack([0.1 * np.sin(t / 9.0 + rng.uniform(0, 6)), 0.08 * np.cos(t / 13.0 + rng.uniform(0, 6))], 1)
    target = path[k:]
    agent = path[:T] + rng.normal(0, 0.002, (T, 2))
    return agent, target


def check_lag_curve(fn) -> None:
    rng = np.random.default_rng(13)
    for T, k, max_lag in ((120, 3, 8), (200, 0, 5), (90, 7, 10)):
        agent, target = _follower(T, k, rng)
        want = reference_lag_curve(agent, target, max_lag)
        got = call(fn, agent.copy(), target.copy(), max_lag, name="lag_curve", rules=LAG_RULES,
                   references=_references("lag_curve"))
        if np.shape(got) != want.shape:
            fail(f"lag_curve(agent, target, {max_lag}) should return {max_lag + 1} numbers, one per k = 0 to "
                 f"{max_lag}, not an array of shape {np.shape(got)}")
        wrong = [
            (np.array([np.linalg.norm(agent[max_lag - k_:T - k_] - target[max_lag:], axis=1).mean()
                       for k_ in range(max_lag + 1)]),
             "the shift goes the wrong way: compare agent(t) with the target k frames earlier, target(t - k)"),
            (np.array([np.linalg.norm(agent[k_:] - target[:T - k_], axis=1).mean() for k_ in range(max_lag + 1)]),
             "every k must average the same frames, t = max_lag to T - 1, or the values do not compare"),
            (np.array([(np.linalg.norm(agent[max_lag:] - target[max_lag - k_:T - k_], axis=1) ** 2).mean()
                       for k_ in range(max_lag + 1)]),
             "the distance is the Euclidean norm of the difference, not its square"),
            (np.array([np.abs(agent[max_lag:] - target[max_lag - k_:T - k_]).mean() for k_ in range(max_lag + 1)]),
             "the distance of a frame is the norm over its features, not the mean of their absolute differences"),
        ]
        expect_same_dtype(np.asarray(got), agent, "lag_curve")
        expect_answer(np.asarray(got, dtype=np.float64), want, f"lag_curve(agent, target, {max_lag})", wrong,
                      rtol=1e-7, atol=1e-10)
        if int(np.argmin(got)) != k:
            fail(f"an agent {k} frames behind should have its smallest distance at k = {k}")
    passed("lag_curve", "agrees with mirrorlab.evaluation.tracking.lag_curve; its minimum is the lag")


def reference_target_velocity(shown):
    """The velocity TargetMotion gives after the states ``shown`` (T, F), the first at the reset."""
    shown = np.asarray(shown, dtype=np.float64)
    motion = moving.TargetMotion(shown.shape[1])
    motion.reset(shown[0])
    for state in shown[1:]:
        motion.step(state)
    return motion.velocity


def _written_target_velocity(shown):
    changes = [t for t in range(1, len(shown)) if not np.array_equal(shown[t], shown[t - 1])]
    if not changes:
        return np.zeros(shown.shape[1])
    last = changes[-1]
    before = changes[-2] if len(changes) > 1 else 0
    return (shown[last] - shown[last - 1]) / (last - before)


def _stream(n: int, T: int, F: int, rng) -> np.ndarray:
    """The target shown at frames 0..T-1 of a path that advances every n frames: (T, F)."""
    poses = np.cumsum(rng.normal(0, 0.01, (T // n + 2, F)), axis=0)
    return np.array([poses[t // n] for t in range(T)])


def _runs(lengths, F: int, rng) -> np.ndarray:
    """A target shown for ``lengths[i]`` frames at its i-th pose: a rate that varies, (sum(lengths), F)."""
    poses = np.cumsum(rng.normal(0, 0.01, (len(lengths), F)), axis=0)
    return np.concatenate([np.repeat(poses[i:i + 1], k, axis=0) for i, k in enumerate(lengths)])


def check_target_velocity(fn) -> None:
    rng = np.random.default_rng(13)
    cases = [(1, 12, 4), (3, 14, 4), (3, 15, 4), (10, 35, 6), (5, 4, 3), (2, 9, 2)]
    streams = [(f"a new pose every {n} frames, {T} frames shown", _stream(n, T, F, rng)) for n, T, F in cases]
    # the rate varies (the last move came 3 frames after the one before, the first after 2), and a target
    # that has moved once (its first pose was shown for 4 frames)
    streams += [("poses shown for 2, 5, 3 and 2 frames", _runs((2, 5, 3, 2), 4, rng)),
                ("one move, after 4 frames", _runs((4, 3), 3, rng))]
    for label, shown in streams:
        T, F = shown.shape
        want = reference_target_velocity(shown)
        got = call(fn, shown.copy(), name="target_velocity", rules=VELOCITY_RULES,
                   references=_references("target_velocity"))
        if np.shape(got) != want.shape:
            fail(f"target_velocity(shown) should return the velocity of each of the {F} features, shape ({F},), "
                 f"not {np.shape(got)}")
        expect_same_dtype(np.asarray(got), shown, "target_velocity")
        changes = [t for t in range(1, T) if not np.array_equal(shown[t], shown[t - 1])]
        wrong = [] if len(changes) != 1 else [
            (np.zeros(F), "target_velocity stays zero until the second move: after the first move the earlier "
                          "state was shown from frame 0, so divide by the first change's frame")]
        wrong += [(shown[-1] - shown[-2],
                  "difference the last two distinct states, not the last two frames: at n > 1 they are mostly "
                  "the same state")]
        if changes:
            last = changes[-1]
            n = last - (changes[-2] if len(changes) > 1 else 0)
            wrong.append((shown[last] - shown[last - 1],
                          f"divide by the frames the earlier state was shown ({n} here): the velocity is per frame"))
            if len(changes) > 1:
                wrong.append(((shown[last] - shown[last - 1]) / (last - changes[-2] + 1),
                              "count the frames the earlier state was shown, from its first frame to its last"))
            wrong.append((shown[last - 1] - shown[last], "the sign is flipped: the newer state minus the older one"))
            wrong.append(((shown[last] - shown[last - 1]) / changes[0],
                          "target_velocity divides by the first run's length: when the rate varies, divide by the "
                          "frames the state before the last change was shown (the last two changes apart)"))
        expect_answer(np.asarray(got, dtype=np.float64), want, f"target_velocity ({label})", wrong, rtol=1e-7,
                      atol=1e-12)
    passed("target_velocity", "agrees with mirrorlab.envs.moving.TargetMotion at n = 1, 2, 3, 5 and 10")


CHECKS = {"lag_curve": check_lag_curve, "target_velocity": check_target_velocity}
REFERENCE = {"lag_curve": _written_lag_curve, "target_velocity": _written_target_velocity}
"""exercise name -> a correct answer"""


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers and mirrorlab's function."""
    return {"lag_curve": {"ch13.reference_lag_curve": reference_lag_curve, "ch13._written_lag_curve": _written_lag_curve,
                          "mirrorlab.evaluation.tracking.lag_curve": tracking.lag_curve,
                          "mirrorlab.evaluation.tracking.lag": tracking.lag},
            "target_velocity": {"ch13.reference_target_velocity": reference_target_velocity,
                                "ch13._written_target_velocity": _written_target_velocity,
                                "mirrorlab.envs.moving.TargetMotion": moving.TargetMotion}}[name]
