"""Chapter 07's checks name the mistakes, rule out pybullet (by any name) in the kinematics, the actuator and
mirrorlab's distances, and reject in-place changes, float32 results and calls of the check's own answers."""

import numpy as np
import pybullet as pb
import pytest
from pybullet import getLinkState as link_state
from pybullet import resetJointState as reset_joint

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch07

_ARM = own_copy(ch07._reference_armature_step)  # the checks reject a call of the reference itself
_FK = own_copy(ch07._reference_forward_kinematics)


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


def _fk_by_the_env(q):
    from mirrorlab.envs import make

    env = make("reacher")  # the env's own world: pybullet by another name
    try:
        env.unwrapped.world.set_pose(q)
        return env.unwrapped.world.features()
    finally:
        env.close()


def _fk_by_pybullet_alias(q):
    for joint, angle in enumerate(q):  # pb hides the name pybullet
        pb.resetJointState(0, joint, angle)
    return np.concatenate([s[4][:2] for s in pb.getLinkStates(0, [1, 2], computeForwardKinematics=1)])


def _fk_by_function_alias(q):
    # the check's own world is body 0 of the first pybullet client: pose it, read its links, no forbidden name
    for joint, angle in enumerate(q):
        reset_joint(0, joint, angle)
    return np.concatenate([link_state(0, link, computeForwardKinematics=1)[4][:2] for link in (1, 2)])


def _fk_in_place(q):
    q[1] += q[0]  # the forearm's absolute angle, in the caller's array
    elbow = 0.2 * np.array([np.cos(q[0]), np.sin(q[0])])
    return np.r_[elbow, elbow + 0.2 * np.array([np.cos(q[1]), np.sin(q[1])])]


def _arm_by_the_actuator(q, dq, a, scale, b, A, T):
    from types import SimpleNamespace

    from mirrorlab.envs import get_agent

    world = SimpleNamespace(agent=SimpleNamespace(physics=SimpleNamespace(timestep=T)), joint_state=lambda: (q, dq))
    out = {}
    world.set_pose = lambda q2, dq2: out.update(q=q2, dq=dq2)
    actuator = get_agent("reacher").actuator  # the reacher's ArmatureActuator, never named
    type(actuator)(scale=scale, damping=b, armature=A).frame(world, a, 1)
    return out["q"], out["dq"]


def _arm_speed_in_place(q, dq, a, scale, b, A, T):
    w, k = scale * a / b, b / A
    decay = np.exp(-k * T)
    new_q = q + w * T + (dq - w) * (1 - decay) / k
    dq -= (dq - w) * (1 - decay)  # the new speed, in the caller's dq
    return new_q, dq


def _arm_swapped(q, dq, a, scale, b, A, T):
    new_q, new_dq = _ARM(q, dq, a, scale, b, A, T)
    return new_dq, new_q


def _arm_grows(q, dq, a, scale, b, A, T):
    w, k = scale * a / b, b / A
    grow = np.exp(k * T)
    return q + w * T + (dq - w) * (1 - grow) / -k, w + (dq - w) * grow


def _pot_by_mirrorlab(f, t):
    from mirrorlab.evaluation.tracking import distance

    return float(distance(f, t))


def _pot_by_frame_distances(f, t):
    from mirrorlab.dance import measures

    return float(measures.frame_distances(f[None], t[None])[0])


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
    # the check's own answers
    ("forward_kinematics", lambda q: ch07.REFERENCE["forward_kinematics"](q), "calls the reference answer"),
    ("forward_kinematics", lambda q: ch07._kinematics(q[0], q[1]), "calls the reference answer `ch07._kinematics`"),
    ("armature_step", lambda *a: ch07.REFERENCE["armature_step"](*a), "calls the reference answer"),
    ("armature_step", lambda *a: ch07.reference_armature_step(*a),
     "calls the reference answer `ch07.reference_armature_step`"),
    ("potential", lambda f, t: ch07.REFERENCE["potential"](f, t), "calls the reference answer"),
    # mirrorlab's own code that does the job, by other doors
    ("forward_kinematics", _fk_by_the_env, "calls the reference answer `mirrorlab.envs.world.PybulletWorld`"),
    ("forward_kinematics", _fk_by_pybullet_alias, "uses `getLinkStates`, which this exercise rules out"),
    ("forward_kinematics", _fk_by_function_alias, "calls pybullet.getLinkState, which this exercise asks you to"),
    ("armature_step", _arm_by_the_actuator, "calls the reference answer `mirrorlab.envs.actuators.ArmatureActuator`"),
    ("potential", _pot_by_mirrorlab, "calls the reference answer `mirrorlab.evaluation.tracking.distance`"),
    ("potential", _pot_by_frame_distances, "calls the reference answer `mirrorlab.dance.measures.frame_distances`"),
    # float32 for float64
    ("forward_kinematics", lambda q: _FK(q).astype(np.float32), "returns float32 for float64 inputs"),
    ("armature_step", lambda *a: tuple(x.astype(np.float32) for x in _ARM(*a)), "returns float32 for float64"),
    ("potential", lambda f, t: np.linalg.norm((f - t).astype(np.float32)), "returns float32 for float64 inputs"),
    # in place, and the usual slips
    ("forward_kinematics", _fk_in_place, "changed its argument `q` in place"),
    ("armature_step", _arm_speed_in_place, "changed its argument `dq` in place"),
    ("forward_kinematics", lambda q: np.r_[_FK(q)[2:], _FK(q)[:2]], "puts the hand first"),
    ("forward_kinematics", lambda q: _FK(np.radians(q)), "treats the angles as degrees"),
    ("armature_step", _arm_swapped, "returns (speed, angle)"),
    ("armature_step", _arm_grows, "exponential grows"),
    ("potential", lambda f, t: float(np.linalg.norm(f - t) / np.sqrt(len(f))), "averages over the features"),
    ("potential", lambda f, t: float(np.linalg.norm(f) - np.linalg.norm(t)), "subtracts the two lengths"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG,
                         ids=[f"{i}-{w[1].__name__.lstrip('_')}" for i, w in enumerate(WRONG)])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch07.CHECKS[name], wrong, words)


@pytest.mark.parametrize("name", list(ch07.CHECKS))
def test_the_reference_itself_is_rejected(name):
    rejects(ch07.CHECKS[name], ch07.REFERENCE[name], "calls the reference answer")


@pytest.mark.parametrize("name", list(ch07.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch07.CHECKS[name](own_copy(ch07.REFERENCE[name]))
    assert capsys.readouterr().out.startswith(f"correct: {name}")
