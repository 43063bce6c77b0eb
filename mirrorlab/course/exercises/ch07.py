"""Checks for chapter 07, environments: physics and the gym interface (thesis 2.8, 3.3).

Each ``check_NAME(fn)`` calls the learner's ``fn`` on a few inputs, compares it
with what mirrorlab's environment does (pybullet's kinematics, the
``ArmatureActuator``, ``MirrorEnv.potential``), recognises the usual mistakes,
and prints "correct: ..." or raises :class:`~mirrorlab.course.exercises.ExerciseFailed`.

| exercise | the learner writes | reference |
|---|---|---|
| ``forward_kinematics(q)`` | elbow x, y and hand x, y (m) of the reacher at joint angles q | pybullet with ``reacher.urdf`` |
| ``armature_step(q, dq, action, scale, damping, armature, duration)`` | the exact solution of A dq/dt = scale a - b dq over one frame | ``ArmatureActuator.frame`` |
| ``potential(features, target_features)`` | D, the Euclidean distance between pose features | ``MirrorEnv.potential`` |

The answers may not call what they are compared with (pybullet and
:class:`~mirrorlab.envs.world.PybulletWorld`, the actuator, mirrorlab's distance
functions) nor the check's own answers, nor change their inputs in place, and
they keep the inputs' float64.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from mirrorlab.course.exercises import KEEP_INPUTS, Rules, call, expect_answer, fail, passed, to_numpy
from mirrorlab.envs import get_agent, make
from mirrorlab.envs import world as _world
from mirrorlab.envs.actuators import ArmatureActuator
from mirrorlab.envs.world import PybulletWorld

_KINEMATICS = "compute the key points with cos and sin, pybullet is what the check compares with"
# the functions too: an alias (pb = pybullet, ls = pybullet.getLinkState) hides the name, not the object
KINEMATICS_RULES = Rules(forbidden={n: _KINEMATICS for n in ("pybullet", "PybulletWorld", "getLinkState",
                                                             "getLinkStates")},
                         forbidden_objects=tuple((getattr(_world.pybullet, n), _KINEMATICS)
                                                 for n in ("getLinkState", "getLinkStates")))
ACTUATOR_RULES = Rules(forbidden={"ArmatureActuator": "write the exact solution yourself, the actuator is what "
                                                      "the check compares with"})


def _keeps_dtype(got, what: str) -> None:
    """Arrays keep the inputs' float64 (float32 loses the digits the check compares; a list of floats is float64)."""
    for value in got:
        dtype = getattr(value, "dtype", None)
        if dtype is not None and np.dtype(dtype) in (np.float16, np.float32):
            fail(f"{what} returns {np.dtype(dtype)} for float64 inputs: keep the input's dtype")


LINK = 0.2
"""metres: the reacher's upper arm and forearm (reacher.urdf)"""


# --- forward kinematics ---------------------------------------------------------

def _kinematics(q1, q2, combine=True, add_elbow=True, swap=False):
    c, s = (np.sin, np.cos) if swap else (np.cos, np.sin)
    elbow = LINK * np.array([c(q1), s(q1)])
    fore = q1 + q2 if combine else q2
    hand = LINK * np.array([c(fore), s(fore)]) + (elbow if add_elbow else 0.0)
    return np.concatenate([elbow, hand])


def check_forward_kinematics(forward_kinematics) -> None:
    """``forward_kinematics(q)``: joint angles (2,) in radians -> (4,) elbow x, y, hand x, y in metres."""
    world = PybulletWorld(get_agent("reacher"))
    try:
        for q in [np.array([0.0, 0.0]), np.array([0.6, -1.1]), np.array([2.5, 1.9]), np.array([-2.0, 3.0])]:
            got = call(forward_kinematics, q.copy(), name="forward_kinematics", rules=KINEMATICS_RULES,
                       references=_references("forward_kinematics"))
            _keeps_dtype([got], "forward_kinematics")
            world.set_pose(q)
            want = world.features()  # pybullet's forward kinematics of reacher.urdf
            q1, q2 = q
            expect_answer(got, want, f"forward_kinematics({q.tolist()})", [
                (_kinematics(q1, q2, combine=False), "forward_kinematics turns the forearm by the elbow angle "
                                                     "alone: angles add along the chain, the forearm points at "
                                                     "q1 + q2"),
                (_kinematics(q1, q2, add_elbow=False), "forward_kinematics gives the hand relative to the elbow: "
                                                       "add the elbow's position"),
                (_kinematics(q1, q2, swap=True), "forward_kinematics swaps cos and sin: at angle 0 the arm points "
                                                 "along +x, so x = L cos(angle), y = L sin(angle)"),
                (np.r_[want[2:], want[:2]], "forward_kinematics puts the hand first: the order is elbow x, y, "
                                            "then hand x, y"),
                (_kinematics(math.radians(q1), math.radians(q2)), "forward_kinematics treats the angles as "
                                                                  "degrees: they are radians already"),
            ], atol=1e-6)
    finally:
        world.close()
    passed("forward_kinematics", "agrees with pybullet's key points for reacher.urdf")


# --- the armature actuator ---------------------------------------------------------

class _Joints:
    """The three things ``ArmatureActuator.frame`` uses of a world: its timestep, the joint state, set_pose."""

    def __init__(self, q, dq, timestep: float):
        self.agent = SimpleNamespace(physics=SimpleNamespace(timestep=timestep))
        self.q, self.dq = np.array(q, dtype=np.float64), np.array(dq, dtype=np.float64)

    def joint_state(self):
        return self.q.copy(), self.dq.copy()

    def set_pose(self, q, dq=None):
        self.q, self.dq = np.array(q, dtype=np.float64), np.array(dq, dtype=np.float64)


def reference_armature_step(q, dq, action, scale, damping, armature, duration):
    """(q, dq) after ``duration`` seconds: ``ArmatureActuator.frame`` itself, on a stand-in world."""
    world = _Joints(q, dq, duration)
    ArmatureActuator(scale=scale, damping=damping, armature=armature).frame(world, np.asarray(action), 1)
    return world.q, world.dq


def check_armature_step(armature_step) -> None:
    """``armature_step(q, dq, action, scale, damping, armature, duration)`` -> (q, dq) after ``duration`` seconds."""
    cases = [
        (np.array([0.1, -0.4]), np.array([0.5, -1.0]), np.array([1.0, -0.3]), 2.5, 1.0, 0.25, 0.0165),
        (np.array([2.0, 0.0]), np.array([-2.0, 3.0]), np.array([0.4, 0.9]), 2.5, 1.0, 1.0, 0.2),
        (np.array([0.0, 1.0, -1.0]), np.array([0.0, 0.3, 4.0]), np.array([-1.0, 0.5, 0.0]), 4.0, 2.0, 0.5, 0.5),
    ]
    for q, dq, a, scale, b, A, T in cases:
        got = call(armature_step, q.copy(), dq.copy(), a.copy(), scale, b, A, T, name="armature_step",
                   rules=ACTUATOR_RULES, references=_references("armature_step"))
        if not (isinstance(got, (tuple, list)) and len(got) == 2):
            fail("armature_step should return two arrays, (q, dq): the angles and the speeds after the frame")
        _keeps_dtype(got, "armature_step")
        q_want, dq_want = reference_armature_step(q, dq, a, scale, b, A, T)
        w, k = scale * a / b, b / A
        decay = math.exp(-k * T)
        euler_dq = dq + (scale * a - b * dq) / A * T
        wrong_w, wrong_k = scale * a, A / b
        both = lambda qq, vv: np.concatenate([np.asarray(qq, float), np.asarray(vv, float)])  # noqa: E731
        g = np.concatenate([to_numpy(got[0]).ravel(), to_numpy(got[1]).ravel()])
        expect_answer(g, both(q_want, dq_want), "armature_step's (q, dq)", [
            (both(q + dq * T, euler_dq), "armature_step takes one Euler step: the exact solution decays "
                                         "exponentially, dq(T) = w + (dq0 - w) e^(-kT) with w = scale a / b "
                                         "and k = b / A"),
            (both(q + euler_dq * T, euler_dq), "armature_step takes one (semi-implicit) Euler step: the exact "
                                               "solution decays exponentially, dq(T) = w + (dq0 - w) e^(-kT)"),
            (both(q + wrong_w * T + (dq - wrong_w) * (1 - decay) / k, wrong_w + (dq - wrong_w) * decay),
             "the speed the joint settles at is w = scale * action / damping: there the torque balances the "
             "damping"),
            (both(q + w * T + (dq - w) * (1 - math.exp(-wrong_k * T)) / wrong_k,
                  w + (dq - w) * math.exp(-wrong_k * T)),
             "armature_step uses k = armature / damping: the rate is k = damping / armature (the time constant "
             "is armature / damping seconds)"),
            (both(q + (w + (dq - w) * decay) * T, w + (dq - w) * decay),
             "armature_step moves q by the final speed times T: integrate the speed over the frame, "
             "q(T) = q0 + w T + (dq0 - w)(1 - e^(-kT)) / k"),
            (both(q + w * T + (dq - w) * decay / k, w + (dq - w) * decay),
             "q(T) integrates the speed: the decaying part contributes (dq0 - w)(1 - e^(-kT)) / k"),
            (both(q + w * T + (dq - w) * (1 - 1 / decay) / -k, w + (dq - w) / decay),
             "armature_step's exponential grows: the speed decays towards w as e^(-kT), with k = damping / "
             "armature > 0"),
            (both(w + (dq - w) * decay, q + w * T + (dq - w) * (1 - decay) / k),
             "armature_step returns (speed, angle): return (q, dq), the angles first"),
        ])
    passed("armature_step", "agrees with mirrorlab's ArmatureActuator")


# --- the potential -----------------------------------------------------------------

def check_potential(potential) -> None:
    """``potential(features, target_features)``: two (F,) arrays -> D, one float (m or rad)."""
    # a made-up pair first: its differences have mixed signs, which tells the mistakes apart
    pairs = [(np.array([0.3, -0.1, 0.2, 0.5]), np.array([0.0, 0.3, -0.2, 0.1]), math.sqrt(0.57))]
    env = make("reacher", obs_keys=("state",))
    try:
        for seed in (0, 1, 2):
            env.reset(seed=seed)
            for _ in range(5 * seed):
                env.step(np.array([0.8, -0.6], dtype=np.float32))
            u = env.unwrapped
            d = u.potential()  # what the environment measures; it also refreshes u.features
            pairs.append((u.features.copy(), u.target_features.copy(), d))
    finally:
        env.close()
    for f, t, want in pairs:
        got = call(potential, f.copy(), t.copy(), name="potential", rules=KEEP_INPUTS,
                   references=_references("potential"))
        _keeps_dtype([got], "potential")
        if np.ndim(to_numpy(got)) != 0:
            fail(f"potential returns an array of shape {np.shape(to_numpy(got))}: the potential is one number, "
                 f"the length of the difference vector")
        diff = f - t
        expect_answer(got, want, "potential", [
            (np.sum(diff ** 2), "potential returns the squared distance: take the square root"),
            (np.sum(np.abs(diff)), "potential sums absolute differences (the thesis text's words); the thesis "
                                   "code and mirrorlab use the Euclidean distance"),
            (np.linalg.norm(diff.reshape(-1, 2), axis=1).sum(), "potential adds a distance per key point: it is "
                                                                "one Euclidean norm over all the features together"),
            (np.linalg.norm(diff) / math.sqrt(len(diff)), "potential averages over the features (an RMS): it is "
                                                          "the plain Euclidean norm"),
            (np.mean(diff ** 2), "potential returns the mean squared difference: it is the Euclidean norm, "
                                 "the square root of the sum of squares"),
            (abs(np.sum(diff)), "potential adds signed differences, which cancel: take the norm of the "
                                "difference vector"),
            (np.linalg.norm(f) - np.linalg.norm(t), "potential subtracts the two lengths: take the length of "
                                                    "the difference, |features - target_features|"),
        ])
    passed("potential", "agrees with the reacher's env.unwrapped.potential()")


def _reference_forward_kinematics(q):
    elbow = LINK * np.array([np.cos(q[0]), np.sin(q[0])])
    return np.concatenate([elbow, elbow + LINK * np.array([np.cos(q[0] + q[1]), np.sin(q[0] + q[1])])])


def _reference_armature_step(q, dq, action, scale, damping, armature, duration):
    w, k = scale * action / damping, damping / armature
    decay = np.exp(-k * duration)
    return q + w * duration + (dq - w) * (1 - decay) / k, w + (dq - w) * decay


REFERENCE = {
    "forward_kinematics": _reference_forward_kinematics,
    "armature_step": _reference_armature_step,
    "potential": lambda features, target_features: float(np.linalg.norm(features - target_features)),
}
"""exercise name -> a correct answer"""


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers and mirrorlab's code that does the
    same (a class: building one, or calling its methods, e.g. ``make("reacher")``'s world's ``features()``)."""
    if name == "potential":  # mirrorlab's distances, loaded here so that an answer's import finds them tripped
        from mirrorlab.dance import measures
        from mirrorlab.evaluation import tracking

        return {"ch07.REFERENCE['potential']": REFERENCE["potential"],
                "mirrorlab.evaluation.tracking.distance": tracking.distance,
                "mirrorlab.dance.measures.frame_distances": measures.frame_distances}
    return {"forward_kinematics": {"ch07._reference_forward_kinematics": _reference_forward_kinematics,
                                   "ch07._kinematics": _kinematics,
                                   "mirrorlab.envs.world.PybulletWorld": PybulletWorld},
            "armature_step": {"ch07._reference_armature_step": _reference_armature_step,
                              "ch07.reference_armature_step": reference_armature_step,
                              "mirrorlab.envs.actuators.ArmatureActuator": ArmatureActuator}}[name]


CHECKS = {"forward_kinematics": check_forward_kinematics, "armature_step": check_armature_step,
          "potential": check_potential}
"""exercise name -> its check"""
