"""Checks for chapter 08, the reward functions (thesis 3.4, 4.1, Table 7).

| exercise | the learner writes |
|---|---|
| ``rewards_from_trace(potentials, actions, kind)`` | the T rewards of one episode under ``absolute``, ``velocity`` or ``velocity-costs`` |
| ``break_even_speed(action_norm, frame_s)`` | how fast (m/s) the pose must close in on the target for ``velocity-costs`` to pay at least 0 |

The references are mirrorlab's: :func:`mirrorlab.envs.rewards.episode_rewards` (the
functions of ``REWARDS``, frame by frame as :class:`mirrorlab.envs.mirror.MirrorEnv`
applies them) and ``COST_WEIGHT``. The answers may not call mirrorlab's reward
functions (however they are reached: ``get_reward(kind)``, ``REWARDS[kind]``) nor the
check's own answers, nor change their inputs in place, and keep the inputs' float64.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import numpy as np

from mirrorlab.envs import rewards as _rewards
from mirrorlab.course.exercises import Rules, call, expect_answer, fail, passed
from mirrorlab.envs.rewards import COST_WEIGHT, REWARDS, episode_rewards

_LIBRARY = {f"mirrorlab.envs.rewards.{f.__name__}": f for f in (_rewards.episode_rewards, _rewards.get_reward,
                                                                  *_rewards.REWARDS.values(),
                                                                  *_rewards.BEYOND_THESIS.values())}
TRACE_RULES = Rules(forbidden_objects=tuple(
    (f, "write the three rewards from the potentials and actions yourself") for f in _LIBRARY.values()))


def reference_rewards_from_trace(potentials, actions, kind):
    """r_t for t = 1..T from D_0..D_T (shape (T+1,)) and a_1..a_T (shape (T, n))."""
    return episode_rewards(potentials, actions, kind)


def _trace_cases():
    rng = np.random.default_rng(8)
    # an approach that overshoots and comes back: the picture chapter 08 draws
    t = np.arange(31)
    overshoot = 0.25 * np.exp(-t / 6) * np.cos(t / 3) ** 2 + 0.01
    yield overshoot, rng.uniform(-1, 1, (30, 2))
    yield np.array([0.3, 0.2, 0.2, 0.25]), np.array([[1.0, 0.0], [0.0, 0.0], [-0.5, 0.5]])
    yield rng.uniform(0.0, 0.5, 12), rng.uniform(-1, 1, (11, 6))


def check_rewards_from_trace(fn) -> None:
    """``fn(potentials (T+1,), actions (T, n), kind)`` -> rewards (T,), for each of the three kinds."""
    for potentials, actions in _trace_cases():
        n = len(potentials) - 1
        for kind in REWARDS:
            want = reference_rewards_from_trace(potentials, actions, kind)
            got = call(fn, potentials.copy(), actions.copy(), kind, name="rewards_from_trace",
                       rules=TRACE_RULES, references=_references("rewards_from_trace"))
            if np.asarray(got).dtype in (np.float16, np.float32):  # float32 loses the digits the check compares
                fail(f"rewards_from_trace returns {np.asarray(got).dtype} for float64 inputs: keep the input's dtype")
            got = np.asarray(got, dtype=np.float64)
            what = f"rewards_from_trace(..., kind={kind!r}) on a {n}-frame episode"
            if got.shape == (n + 1,):
                fail(f"{what} returned {n + 1} rewards: an episode of {n} frames has {n} rewards "
                     f"(D_0 is measured before the first action, so it earns nothing)")
            d, a = potentials, actions
            cost = COST_WEIGHT * np.linalg.norm(a, axis=1)
            wrong = [
                (d[1:] - d[:-1], "the velocity reward is D_(t-1) - D_t: moving closer (D falling) must pay"),
                (-d[:-1], "the absolute reward of frame t is -D_t, the distance after the action, not before it"),
                (d[:-1] - d[1:] + cost, "the movement cost is added: subtract it (the thesis code's sign bug)"),
                (d[:-1] - d[1:] - COST_WEIGHT * np.abs(a).sum(1),
                 "|a_t| is the Euclidean norm of the action (np.linalg.norm), not the sum of absolute values"),
            ]
            # -D_t - cost is velocity-costs built on the wrong reward, or absolute with a cost it does not have
            if kind == "velocity-costs":
                wrong.append((-d[1:] - cost, "velocity-costs starts from the velocity reward D_(t-1) - D_t, not from "
                                             "-D_t"))
            else:
                wrong.append((d[:-1] - d[1:] - cost, f"the movement cost belongs to 'velocity-costs' only, not {kind!r}"))
                wrong.append((-d[1:] - cost, f"the movement cost belongs to 'velocity-costs' only, not {kind!r}"))
            if kind != "velocity":
                wrong.append((d[:-1] - d[1:], f"this is the velocity reward; kind {kind!r} asks for another"))
            expect_answer(got, want, what, wrong)
    passed("rewards_from_trace", "all three rewards on three episodes")


def reference_break_even_speed(action_norm, frame_s):
    """COST_WEIGHT * |a| / frame_s (m/s): below it the frame's velocity reward cannot pay the cost."""
    return COST_WEIGHT * float(action_norm) / float(frame_s)


def check_break_even_speed(fn) -> None:
    """``fn(action_norm, frame_s)`` -> m/s, for ``velocity-costs`` (cost weight ``COST_WEIGHT``)."""
    for norm, frame_s in [(1.0, 0.0165), (np.sqrt(2), 0.0165), (0.5, 0.05), (2.0, 0.01)]:
        want = reference_break_even_speed(norm, frame_s)
        got = call(fn, norm, frame_s, name="break_even_speed", references=_references("break_even_speed"))
        wrong = [
            (COST_WEIGHT * norm, "that is the cost per frame (m); divide by the frame's duration to get a speed in m/s"),
            (COST_WEIGHT * norm * frame_s, "divide the cost per frame by the frame's duration, don't multiply"),
            (norm / frame_s, "the cost is COST_WEIGHT * |a| (0.1 |a|), not |a|"),
            (frame_s / (COST_WEIGHT * norm), "the speed is upside down: metres per second is the cost per frame "
                                             "(m) divided by the frame's duration (s)"),
            (COST_WEIGHT * norm ** 2 / frame_s, "the cost is COST_WEIGHT times the norm |a| itself, not its "
                                                "square"),
        ]
        expect_answer(got, want, f"break_even_speed({norm:.3g}, {frame_s:.3g})", wrong)
    passed("break_even_speed", f"{reference_break_even_speed(np.sqrt(2), 0.0165):.1f} m/s for a full action on "
                               f"two joints, 0.0165 s frames (the reacher)")


def _written_rewards_from_trace(potentials, actions, kind):
    d, a = np.asarray(potentials, dtype=float), np.asarray(actions, dtype=float)
    if kind == "absolute":
        return -d[1:]
    r = d[:-1] - d[1:]
    return r - COST_WEIGHT * np.linalg.norm(a, axis=1) if kind == "velocity-costs" else r


def _written_break_even_speed(action_norm, frame_s):
    return COST_WEIGHT * action_norm / frame_s


REFERENCE = {"rewards_from_trace": _written_rewards_from_trace, "break_even_speed": _written_break_even_speed}
CHECKS = {"rewards_from_trace": check_rewards_from_trace, "break_even_speed": check_break_even_speed}


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers and mirrorlab's reward functions
    (tripped wherever they are bound: ``REWARDS[kind]`` and ``get_reward(kind)`` too)."""
    if name == "break_even_speed":
        return {"ch08.reference_break_even_speed": reference_break_even_speed,
                "ch08._written_break_even_speed": _written_break_even_speed}
    return {"ch08.reference_rewards_from_trace": reference_rewards_from_trace,
            "ch08._written_rewards_from_trace": _written_rewards_from_trace, **_LIBRARY}
