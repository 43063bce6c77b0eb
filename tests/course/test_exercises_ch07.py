"""Chapter 07's checks name the mistakes, rule out pybullet in the kinematics and reject in-place changes."""

import numpy as np
import pytest

from conftest import rejects
from mirrorlab.course.exercises import ch07


def _fk_no_chain(q):
    e = 0.2 * np.array([np.cos(q[0]), np.sin(q[0])])
    return np.r_[e, e + 0.2 * np.array([np.cos(q[1]), np.sin(q[1])])]


def _fk_relative(q):
    return np.r_[0.2 * np.cos(q[0]), 0.2 * np.sin(q[0]), 0.2 * np.cos(q[0] + q[1]), 0.2 * np.sin(q[0] + q[1])]


def _arm_euler(q, dq, a, scale, b, A, T):
    return q + dq * T, dq + (scale * a - b * dq) / A * T


def _arm_k_inverted(q, dq, a, scale, b, A, T):
    w, k = scale * a / b, A / b
    decay = np.exp(-k * T)
    return q + w * T + (dq - w) * (1 - decay) / k, w + (dq - w) * decay


def _arm_no_damping_in_w(q, dq, a, scale, b, A, T):
    w, k = scale * a, b / A
    decay = np.exp(-k * T)
    return q + w * T + (dq - w) * (1 - decay) / k, w + (dq - w) * decay


def _arm_final_speed(q, dq, a, scale, b, A, T):
    w, k = scale * a / b, b / A
    v = w + (dq - w) * np.exp(-k * T)
    return q + v * T, v


def _pot_squared(f, t):
    return float(np.sum((f - t) ** 2))


def _pot_l1(f, t):
    return float(np.sum(np.abs(f - t)))


def _pot_vector(f, t):
    return f - t

def _fk_by_pybullet(q):
    from mirrorlab.envs import get_agent
    from mirrorlab.envs.world import PybulletWorld

    world = PybulletWorld(get_agent("reacher"))
    world.set_pose(q)
    try:
        return world.features()
    finally:
        world.close()


def _pot_in_place(f, t):
    f -= t  # the right distance, but the learner's features are gone
    return float(np.linalg.norm(f))


def _arm_in_place(q, dq, a, scale, b, A, T):
    w, k = scale * a / b, b / A
    decay = np.exp(-k * T)
    q += w * T + (dq - w) * (1 - decay) / k
    return q, w + (dq - w) * decay


WRONG = [
    ("forward_kinematics", _fk_no_chain, "angles add along the chain"),
    ("forward_kinematics", _fk_relative, "relative to the elbow"),
    ("armature_step", _arm_euler, "one Euler step"),
    ("armature_step", _arm_k_inverted, "k = armature / damping"),
    ("armature_step", _arm_no_damping_in_w, "w = scale * action / damping"),
    ("armature_step", _arm_final_speed, "final speed times T"),
    ("potential", _pot_squared, "squared distance"),
    ("potential", _pot_l1, "sums absolute differences"),
    ("potential", _pot_vector, "one number"),
    ("forward_kinematics", _fk_by_pybullet, "uses `PybulletWorld`, which this exercise rules out"),
    ("potential", _pot_in_place, "changed its argument `f` in place"),
    ("armature_step", _arm_in_place, "changed its argument `q` in place"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[w[1].__name__.lstrip("_") for w in WRONG])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch07.CHECKS[name], wrong, words)
