"""Checks for chapter 11, the humanoid (thesis 3.8, 4.2.2).

| exercise | the learner writes |
|---|---|
| ``gravity_torque(masses, centres, angle)`` | the torque gravity puts on a shoulder holding a straight arm ``angle`` rad from hanging |
| ``velocity_costs_reward(d_prev, d, action)`` | the velocity reward minus the movement cost 0.1 * abs(a) |

The references are mirrorlab's: ``mirrorlab.rewards.velocity_costs``, and the
lever-arm formula the humanoid's torque margin was designed with.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import math

import numpy as np

from mirrorlab.exercises import KEEP_INPUTS, call, expect_answer, passed
from mirrorlab.rewards import COST_WEIGHT, velocity_costs

G = 9.81
"""m/s^2"""


def reference_gravity_torque(masses, centres, angle):
    """sum_i m_i g r_i sin(angle): each segment's weight times its horizontal lever arm (N m)."""
    return float(sum(m * G * r * math.sin(angle) for m, r in zip(masses, centres)))


def check_gravity_torque(fn) -> None:
    """``fn(masses, centres, angle)`` -> N m, for masses (kg) whose centres sit ``centres`` m from the shoulder."""
    cases = [((1.5, 1.0, 0.4), (0.14, 0.405, 0.575), math.pi / 2), ((1.5,), (0.14,), 0.3),
             ((1.5, 1.0, 0.4), (0.14, 0.405, 0.575), 0.0), ((2.0, 1.0), (0.1, 0.3), 2.5)]
    for masses, centres, angle in cases:
        want = reference_gravity_torque(masses, centres, angle)
        got = call(fn, masses, centres, angle, name="gravity_torque", rules=KEEP_INPUTS)
        what = f"gravity_torque({masses}, {centres}, {angle:.3g})"
        wrong = [
            (float(sum(m * G * r * math.cos(angle) for m, r in zip(masses, centres))),
             "the lever arm is r sin(angle) (angle measured from hanging straight down), not r cos(angle)"),
            (float(sum(m * r * math.sin(angle) for m, r in zip(masses, centres))),
             "the weight is m g: multiply the masses by g = 9.81 m/s^2"),
            (float(sum(m * G * math.sin(angle) for m in masses) * max(centres)),
             "each segment's weight acts at its own centre, not all at the arm's end"),
        ]
        expect_answer(got, want, what, wrong, rtol=1e-6)
    arm = reference_gravity_torque(*cases[0])
    passed("gravity_torque", f"{arm:.1f} N m for a 1.5 + 1.0 + 0.4 kg arm held out sideways")


def reference_velocity_costs_reward(d_prev, d, action):
    return velocity_costs(d_prev, d, np.asarray(action, dtype=np.float64))


def check_velocity_costs_reward(fn) -> None:
    """``fn(d_prev, d, action)`` -> the reward, as ``mirrorlab.rewards.velocity_costs``."""
    cases = [(0.5, 0.4, [0.0] * 6), (0.5, 0.4, [1.0, 0, 0, 0, 0, 0]), (0.3, 0.35, [0.5, -0.5, 0.2, 0, 0.1, -1]),
             (0.2, 0.2, [-1.0] * 6)]
    for d_prev, d, action in cases:
        a = np.asarray(action)
        want = reference_velocity_costs_reward(d_prev, d, a)
        got = call(fn, d_prev, d, a, name="velocity_costs_reward")
        what = f"velocity_costs_reward({d_prev}, {d}, {list(np.round(a, 2))})"
        wrong = [
            (d_prev - d + COST_WEIGHT * np.linalg.norm(a), "the cost is added: subtract it (the thesis code's sign bug)"),
            (d - d_prev - COST_WEIGHT * np.linalg.norm(a), "the velocity part is D_prev - D: moving closer must earn a positive reward"),
            (d_prev - d - COST_WEIGHT * np.abs(a).sum(), "|a| is the Euclidean norm of the action (np.linalg.norm), not the sum of absolute values"),
            (d_prev - d, "the movement cost 0.1 * |a| is missing"),
            (-d - COST_WEIGHT * np.linalg.norm(a), "this is the absolute reward with costs; the velocity reward is D_prev - D"),
        ]
        expect_answer(got, want, what, wrong)
    passed("velocity_costs_reward")


REFERENCE = {"gravity_torque": reference_gravity_torque, "velocity_costs_reward": reference_velocity_costs_reward}
CHECKS = {"gravity_torque": check_gravity_torque, "velocity_costs_reward": check_velocity_costs_reward}
