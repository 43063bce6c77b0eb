"""Checks for chapter 12, Pepper (thesis 2.7, 3.2, 3.9, Table 2).

| exercise | the learner writes |
|---|---|
| ``next_command(command, action, low, high, max_speeds, frame_s)`` | Pepper's incremental-angle command after one frame |
| ``joint_distance(q, q_target)`` | the potential in joint space (radians) |

The references are mirrorlab's: :class:`mirrorlab.envs.actuators.IncrementalAngleActuator`
(5 % of the range per unit action, at most 10 % of max speed per frame, clipped
to the limits) and the Euclidean distance the environment uses for Pepper.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import numpy as np

from mirrorlab.exercises import Rules, call, expect_answer, passed

COMMAND_RULES = Rules(forbidden={"IncrementalAngleActuator": "write the two clips yourself, the actuator is what "
                                                             "the check compares with"})

STEP_FRACTION = 0.05
SPEED_FRACTION = 0.1


def reference_next_command(command, action, low, high, max_speeds, frame_s):
    """clip(command + clip(5 % range * a, +-10 % max speed * frame), low, high)."""
    command, action, low, high, speeds = (np.asarray(x, dtype=np.float64) for x in (command, action, low, high, max_speeds))
    delta = STEP_FRACTION * (high - low) * action
    reach = SPEED_FRACTION * speeds * frame_s
    return np.clip(command + np.clip(delta, -reach, reach), low, high)


def _cases():
    from mirrorlab.envs.pepper import JOINT_RANGES, MAX_SPEEDS, STAND_INIT

    low, high = np.array(JOINT_RANGES).T
    rng = np.random.default_rng(12)
    yield np.array(STAND_INIT), np.zeros(12), low, high, np.array(MAX_SPEEDS), 0.05
    yield np.array(STAND_INIT), np.full(12, 0.1), low, high, np.array(MAX_SPEEDS), 0.05
    yield np.array(STAND_INIT), rng.uniform(-1, 1, 12), low, high, np.array(MAX_SPEEDS), 0.05
    yield high - 0.01, np.ones(12), low, high, np.array(MAX_SPEEDS), 0.05
    yield low + 0.005, -np.full(12, 0.05), low, high, np.array(MAX_SPEEDS), 0.05


def check_next_command(fn) -> None:
    for command, action, low, high, speeds, frame_s in _cases():
        want = reference_next_command(command, action, low, high, speeds, frame_s)
        got = call(fn, command.copy(), action.copy(), low, high, speeds, frame_s, name="next_command",
                   rules=COMMAND_RULES)
        delta = STEP_FRACTION * (high - low) * action
        reach = SPEED_FRACTION * speeds * frame_s
        wrong = [
            (command + np.clip(delta, -reach, reach), "the command must stay inside the joint limits: clip it to [low, high]"),
            (np.clip(command + delta, low, high), "one frame at 10 % of max speed cannot move a joint further than "
             "0.1 * max_speed * frame_s: clip the increment to that first"),
            (np.clip(command + np.clip(STEP_FRACTION * action, -reach, reach), low, high),
             "the increment is 5 % of each joint's range (high - low) per unit action, not 0.05 rad"),
            (np.clip(command + np.clip(delta, -speeds * frame_s, speeds * frame_s), low, high),
             "the thesis moved Pepper at 10 % of max speed, not at full speed"),
        ]
        expect_answer(got, want, "next_command(...)", wrong, rtol=1e-7, atol=1e-9)
    passed("next_command")


def reference_joint_distance(q, q_target):
    return float(np.linalg.norm(np.asarray(q, dtype=np.float64) - np.asarray(q_target, dtype=np.float64)))


def check_joint_distance(fn) -> None:
    from mirrorlab.envs.pepper import HURRAY, STAND_INIT

    rng = np.random.default_rng(3)
    for q, t in [(STAND_INIT, HURRAY), (HURRAY, HURRAY), (rng.uniform(-1, 1, 12), rng.uniform(-1, 1, 12))]:
        q, t = np.array(q), np.array(t)
        want = reference_joint_distance(q, t)
        got = call(fn, q.copy(), t.copy(), name="joint_distance")
        wrong = [
            (float(np.abs(q - t).sum()), "this is the sum of absolute differences (the thesis text); the code and "
             "mirrorlab use the Euclidean norm"),
            (float(((q - t) ** 2).sum()), "take the square root of the sum of squares"),
            (float(np.abs(q - t).max()), "this is the largest single joint error; the potential is the Euclidean norm over all 12"),
        ]
        expect_answer(got, want, "joint_distance(q, q_target)", wrong)
    passed("joint_distance", f"StandInit is {reference_joint_distance(STAND_INIT, HURRAY):.2f} rad from hurray")


REFERENCE = {"next_command": reference_next_command, "joint_distance": reference_joint_distance}
CHECKS = {"next_command": check_next_command, "joint_distance": check_joint_distance}
