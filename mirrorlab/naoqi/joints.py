"""Pepper's joints as NAOqi names them, and ALMotion's argument conventions.

ALMotion takes its ``names`` as one joint ("LShoulderPitch"), a chain ("Head",
"LArm", "RArm", "Leg", "Body") or a list of either, and its angles as one
number (for one joint) or a list with one number per joint. The served
simulator (``services.py``) parses every call with the functions here, so a bad
argument gets the same one-line error whatever the method: an unknown name, a
list of the wrong length, NaN, or a speed fraction outside (0, 1].

Units: radians, rad/s, N m; the Hand joints in NAOqi's unit (fraction open).
"""
from __future__ import annotations

import math

import numpy as np

from mirrorlab.envs.pepper_body import JOINT_RANGES, JOINTS, MAX_SPEEDS, STAND_INIT

# (low, high, max speed, effort) of the head and the legs (the Pepper URDF's
# <limit> tags). mirrorlab's model holds them fixed at StandInit: the served
# robot accepts their commands and reports the fixed pose as their sensors.
_HELD = {
    "HeadYaw": (-2.08567, 2.08567, 7.33998, 5.428),
    "HeadPitch": (-0.706858, 0.637045, 9.22756, 2.666),
    "HipRoll": (-0.514872, 0.514872, 2.27032, 10.1884),
    "HipPitch": (-1.03847, 1.03847, 2.93276, 19.787),
    "KneePitch": (-0.514872, 0.514872, 2.93276, 27.702),
}
HELD_POSE = {"HeadYaw": 0.0, "HeadPitch": -0.2117, "HipRoll": 0.0, "HipPitch": 0.0, "KneePitch": 0.0}
"""where mirrorlab's model holds the joints it does not actuate (radians; ``assets/pepper.urdf``)"""

CHAINS = {
    "Head": ("HeadYaw", "HeadPitch"),
    "LArm": JOINTS[:6],
    "Leg": ("HipRoll", "HipPitch", "KneePitch"),
    "RArm": JOINTS[6:],
}
BODY = CHAINS["Head"] + CHAINS["Leg"] + CHAINS["LArm"] + CHAINS["RArm"]
"""ALMotion's "Body" on Pepper, in its order: head, legs, left arm, right arm (the wheels are not modelled)"""
CHAINS["Body"] = BODY

_ARM_EFFORTS = (5.428, 2.666, 5.428, 2.666, 0.2014, 0.144)
LIMITS = {**{j: (lo, hi, v, e) for j, (lo, hi), v, e in zip(JOINTS, JOINT_RANGES, MAX_SPEEDS, _ARM_EFFORTS * 2)},
          **_HELD}
"""joint -> (low, high, max speed, effort), as ``ALMotion.getLimits`` gives them"""

STIFFNESS_CHAINS = ("Head", "LArm", "RArm", "LHand", "RHand")
"""what Pepper lets ``setStiffnesses`` change by hand; the rest only through ``wakeUp`` and ``rest``"""

_STAND_INIT_HELD = {"HeadYaw": -0.0077, "HeadPitch": -0.2117, "HipRoll": -0.0046, "HipPitch": -0.0261,
                    "KneePitch": 0.0}
POSTURES = {
    "StandInit": {**_STAND_INIT_HELD, **dict(zip(JOINTS, STAND_INIT))},
    "Stand": {**_STAND_INIT_HELD, **dict(zip(JOINTS, STAND_INIT))},  # = StandInit on Pepper
    # every joint at zero, the ones whose limits exclude 0 at their nearest limit
    "StandZero": {j: float(np.clip(0.0, LIMITS[j][0], LIMITS[j][1])) for j in BODY},
}
"""ALRobotPosture's postures (joint -> radians); the reference notes on Pepper give StandInit"""
REST = POSTURES["StandInit"]
"""where ``rest()`` takes the arms before their stiffness goes off (Pepper's rest keeps them hanging)"""


class NaoqiArgumentError(RuntimeError):
    """A call's argument is wrong; the message is one line, "ALMotion.method: what is wrong"."""


def _err(method: str, message: str) -> NaoqiArgumentError:
    return NaoqiArgumentError(f"{method}: {message}")


def resolve_names(method: str, names) -> list[str]:
    """Joint names of ``names``: a joint, a chain or a list of them, in NAOqi's order."""
    items = [names] if isinstance(names, str) else names
    if not isinstance(items, (list, tuple)) or not items:
        raise _err(method, f"names must be a joint, a chain ({', '.join(CHAINS)}) or a list of them, not {names!r}")
    joints: list[str] = []
    for n in items:
        if n in CHAINS:
            joints += CHAINS[n]
        elif n in LIMITS:
            joints.append(n)
        else:
            raise _err(method, f"unknown joint or chain name {n!r}: use one of {', '.join(CHAINS)} or a joint of "
                               f"{', '.join(BODY)}")
    return joints


def _number(method: str, what: str, x) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise _err(method, f"{what} must be a number, not {x!r}")
    x = float(x)
    if not math.isfinite(x):
        raise _err(method, f"{what} is {x}: angles, times and speeds must be finite numbers")
    return x


def per_joint(method: str, joints: list[str], values, what: str = "angles", broadcast: bool = False) -> np.ndarray:
    """One float per joint from ``values``: a number (one joint, or any with ``broadcast``) or a list."""
    if isinstance(values, (int, float)) and not isinstance(values, bool):
        if len(joints) != 1 and not broadcast:
            raise _err(method, f"one {what[:-1]} for {len(joints)} joints ({', '.join(joints)}): give a list of "
                               f"{len(joints)}")
        return np.full(len(joints), _number(method, what[:-1], values))
    if not isinstance(values, (list, tuple)):
        raise _err(method, f"{what} must be a number or a list of numbers, not {values!r}")
    if len(values) != len(joints):
        raise _err(method, f"{len(values)} {what} for {len(joints)} joints ({', '.join(joints)}): give one per joint")
    return np.array([_number(method, f"{what[:-1]} for {j}", v) for j, v in zip(joints, values)])


def check_fraction(method: str, fraction) -> float:
    """A ``fractionMaxSpeed`` (or posture speed): a number in (0, 1]."""
    f = _number(method, "fractionMaxSpeed", fraction)
    if not 0.0 < f <= 1.0:
        raise _err(method, f"fractionMaxSpeed {f} is outside (0, 1]: 1 is the joints' max speed")
    return f


def clip_to_limits(joints: list[str], q: np.ndarray) -> np.ndarray:
    """``q`` (radians, one per joint) clipped into each joint's limits."""
    lo = np.array([LIMITS[j][0] for j in joints])
    hi = np.array([LIMITS[j][1] for j in joints])
    return np.clip(q, lo, hi)


def keyframes(method: str, joints: list[str], angle_lists, time_lists) -> list[tuple[np.ndarray, np.ndarray]]:
    """(times in s, angles in rad) per joint for ``angleInterpolation``.

    For one joint, ``angle_lists`` and ``time_lists`` are a number or a list
    of keys; for several, a list with one such entry per joint. Times are
    strictly increasing and positive, one per angle.
    """
    if len(joints) == 1:
        angle_lists, time_lists = [angle_lists], [time_lists]
    for what, lists in (("angleLists", angle_lists), ("timeLists", time_lists)):
        if not isinstance(lists, (list, tuple)) or len(lists) != len(joints):
            n = len(lists) if isinstance(lists, (list, tuple)) else "not a list of"
            raise _err(method, f"{what} has {n} entries for {len(joints)} joints ({', '.join(joints)}): give one "
                               f"list per joint")
    keys = []
    for j, angles, times in zip(joints, angle_lists, time_lists):
        a = per_joint(method, [j] * (len(angles) if isinstance(angles, (list, tuple)) else 1), angles)
        t = per_joint(method, [j] * (len(times) if isinstance(times, (list, tuple)) else 1), times, "times")
        if len(a) != len(t) or len(a) == 0:
            raise _err(method, f"{j} has {len(a)} angles and {len(t)} times: give one time per angle")
        if t[0] <= 0 or np.any(np.diff(t) <= 0):
            raise _err(method, f"the times of {j} ({t.tolist()}) must be positive and strictly increasing (seconds)")
        keys.append((t, a))
    return keys


def smooth_path(t: float, times: np.ndarray, angles: np.ndarray, start: float) -> float:
    """The angle at ``t`` s on a path through the keys ``(times, angles)`` from ``start`` at 0.

    Each segment is a cubic ease (zero speed at both keys, peak speed 1.5 times
    the segment's mean), so a motion starts and stops without a jump in speed.
    """
    if t >= times[-1]:
        return float(angles[-1])
    k = int(np.searchsorted(times, t, side="right"))
    t0, a0 = (0.0, start) if k == 0 else (times[k - 1], angles[k - 1])
    s = (t - t0) / (times[k] - t0)
    return float(a0 + (angles[k] - a0) * s * s * (3.0 - 2.0 * s))


def posture_time(joints: list[str], start: np.ndarray, goal: np.ndarray, speed: float) -> float:
    """Seconds for an eased move from ``start`` to ``goal`` keeping each joint under ``speed`` of its max speed."""
    v = np.array([LIMITS[j][2] for j in joints])
    # the ease's peak speed is 1.5 times its mean
    return float(max(1.5 * np.max(np.abs(goal - start) / (speed * v)), 0.02))
