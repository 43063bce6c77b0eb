"""The NAOqi services that answer for the simulated Pepper (:class:`~mirrorlab.naoqi.simulated.SimulatedPepper`).

| service | methods |
|---|---|
| ALMotion | setAngles, changeAngles, angleInterpolation (blocks), getAngles, getJointNames, getLimits, wakeUp, rest, robotIsWakeUp, setStiffnesses, getStiffnesses |
| ALRobotPosture | goToPosture (blocks), getPostureList |
| ALVideoDevice | subscribeCamera, getImageRemote, releaseImage, unsubscribe: the mirror camera's picture of the robot |
| MirrorlabSimulation | time, sleepUntil, timestep, isLockstep, controlStats: the simulator's clock (no robot has it) |

NAOqi's signatures (radians, seconds, fractions of max speed). Bad arguments
are answered with a one-line error (``RuntimeError`` on the client), never
with a crash of the server.
"""
from __future__ import annotations

import functools
import math
import threading
import time

import numpy as np

from mirrorlab.envs.pepper_body import JOINTS, PEPPER
from mirrorlab.naoqi.connection import import_qi
from mirrorlab.naoqi.joints import (BODY, CHAINS, LIMITS, POSTURES, REST, STIFFNESS_CHAINS, NaoqiArgumentError,
                                    check_fraction, keyframes, per_joint, resolve_names)
from mirrorlab.naoqi.simulated import CONTROL_STEPS, SimulatedPepper
from mirrorlab.naoqi.video import COLOR_SPACES, IMAGE_TYPE, MIRROR_CAMERA, RESOLUTIONS

qi = import_qi()  # qi is an optional dependency: the services are qi objects, so this module needs it


def _served(service: str):
    """Method decorator: a bad argument or any fault becomes a one-line RuntimeError for the client."""

    def wrap(fn):
        @functools.wraps(fn)
        def method(self, *args):
            try:
                return fn(self, *args)
            except NaoqiArgumentError:
                raise
            except RuntimeError as e:
                raise RuntimeError(str(e).splitlines()[0]) from None
            except Exception as e:  # noqa: BLE001 - whatever happens, the server answers and goes on serving
                raise RuntimeError(f"{service}.{fn.__name__}: {type(e).__name__}: {e}") from None

        return method

    return wrap


def _bool(method: str, what: str, x) -> bool:
    if not isinstance(x, (bool, int)):
        raise NaoqiArgumentError(f"{method}: {what} must be a bool, not {x!r}")
    return bool(x)


@qi.multiThreaded()  # a blocking call (angleInterpolation) must not hold up the others
class ALMotion:
    """ALMotion's joint control, with NAOqi's signatures (radians, seconds, fractions of max speed)."""

    def __init__(self, robot: SimulatedPepper):
        self._robot = robot

    @_served("ALMotion")
    def setAngles(self, names, angles, fractionMaxSpeed):
        m = "ALMotion.setAngles"
        joints = resolve_names(m, names)
        self._robot.set_angles(joints, per_joint(m, joints, angles), check_fraction(m, fractionMaxSpeed))

    @_served("ALMotion")
    def changeAngles(self, names, changes, fractionMaxSpeed):
        m = "ALMotion.changeAngles"
        joints = resolve_names(m, names)
        self._robot.change_angles(joints, per_joint(m, joints, changes, "changes"), check_fraction(m, fractionMaxSpeed))

    @_served("ALMotion")
    def angleInterpolation(self, names, angleLists, timeLists, isAbsolute):
        m = "ALMotion.angleInterpolation"
        joints = resolve_names(m, names)
        keys = keyframes(m, joints, angleLists, timeLists)
        if not _bool(m, "isAbsolute", isAbsolute):
            with self._robot.lock:
                keys = [(t, a + self._robot.command[j]) for j, (t, a) in zip(joints, keys)]
        self._robot.interpolate(joints, keys, m)

    @_served("ALMotion")
    def getAngles(self, names, useSensors):
        m = "ALMotion.getAngles"
        return self._robot.angles(resolve_names(m, names), _bool(m, "useSensors", useSensors))

    @_served("ALMotion")
    def getJointNames(self, name):
        return resolve_names("ALMotion.getJointNames", name)

    @_served("ALMotion")
    def getBodyNames(self, name):
        return resolve_names("ALMotion.getBodyNames", name)

    @_served("ALMotion")
    def getLimits(self, name):
        """[[min angle, max angle, max speed, max torque], ...] per joint (rad, rad/s, N m)."""
        return [list(LIMITS[j]) for j in resolve_names("ALMotion.getLimits", name)]

    @_served("ALMotion")
    def setStiffnesses(self, names, stiffnesses):
        m = "ALMotion.setStiffnesses"
        joints = resolve_names(m, names)
        legs = [j for j in joints if j in CHAINS["Leg"]]
        if legs:
            raise NaoqiArgumentError(f"{m}: Pepper allows manual stiffness on {', '.join(STIFFNESS_CHAINS)} only, "
                                     f"not {', '.join(legs)}: use wakeUp() and rest()")
        s = per_joint(m, joints, stiffnesses, "stiffnesses", broadcast=True)
        if np.any((s < 0) | (s > 1)):
            raise NaoqiArgumentError(f"{m}: stiffnesses {s.tolist()} must lie in [0, 1]")
        self._robot.set_stiffness(joints, s)

    @_served("ALMotion")
    def getStiffnesses(self, names):
        joints = resolve_names("ALMotion.getStiffnesses", names)
        with self._robot.lock:
            return [self._robot.stiffness[j] for j in joints]

    @_served("ALMotion")
    def wakeUp(self):
        """Stiffness on everywhere, then an eased move to StandInit (blocks)."""
        self._robot.set_stiffness(list(BODY), np.ones(len(BODY)))
        self._robot.go_to(POSTURES["StandInit"], 0.5, "ALMotion.wakeUp")

    @_served("ALMotion")
    def rest(self):
        """An eased move of the arms to their rest pose (blocks), then stiffness off everywhere."""
        self._robot.go_to(REST, 0.5, "ALMotion.rest")
        self._robot.set_stiffness(list(BODY), np.zeros(len(BODY)))

    @_served("ALMotion")
    def robotIsWakeUp(self):
        with self._robot.lock:
            return any(self._robot.stiffness[j] > 0 for j in JOINTS)


@qi.multiThreaded()  # a blocking call (angleInterpolation) must not hold up the others
class ALRobotPosture:
    """ALRobotPosture: named postures reached by an eased move (blocks)."""

    def __init__(self, robot: SimulatedPepper):
        self._robot = robot

    @_served("ALRobotPosture")
    def goToPosture(self, postureName, speed):
        m = "ALRobotPosture.goToPosture"
        if postureName not in POSTURES:
            raise NaoqiArgumentError(f"{m}: unknown posture {postureName!r}: use one of {', '.join(POSTURES)}")
        speed = check_fraction(m, speed)
        with self._robot.lock:
            limp = not any(self._robot.stiffness[j] > 0 for j in JOINTS)
        if limp:
            raise NaoqiArgumentError(f"{m}: the robot is not awake (stiffness off): call ALMotion.wakeUp() first")
        self._robot.go_to(POSTURES[postureName], speed, m)
        return True

    @_served("ALRobotPosture")
    def getPostureList(self):
        return list(POSTURES)


@qi.multiThreaded()  # a blocking call (angleInterpolation) must not hold up the others
class ALVideoDevice:
    """ALVideoDevice's remote images: the mirror camera (index 0) photographs the served robot."""

    def __init__(self, robot: SimulatedPepper):
        self._robot = robot
        self._subscribers: dict[str, tuple[int, int, int]] = {}
        self._lock = threading.Lock()

    @_served("ALVideoDevice")
    def subscribeCamera(self, name, cameraIndex, resolution, colorSpace, fps):
        m = "ALVideoDevice.subscribeCamera"
        if cameraIndex != MIRROR_CAMERA:
            raise NaoqiArgumentError(f"{m}: camera {cameraIndex!r}: the served Pepper has one camera, index "
                                     f"{MIRROR_CAMERA} (the mirror's view of the robot)")
        if resolution not in RESOLUTIONS:
            raise NaoqiArgumentError(f"{m}: resolution {resolution!r}: use one of "
                                     + ", ".join(f"{k} ({w}x{h})" for k, (w, h) in RESOLUTIONS.items()))
        if colorSpace not in COLOR_SPACES:
            raise NaoqiArgumentError(f"{m}: colour space {colorSpace!r}: use 11 (kRGBColorSpace) or 13 (kBGRColorSpace)")
        with self._lock:
            handle = f"{name}_{len(self._subscribers)}"
            self._subscribers[handle] = (int(cameraIndex), int(resolution), int(colorSpace))
        return handle

    @qi.bind(IMAGE_TYPE, (qi.Dynamic,))
    def getImageRemote(self, handle):
        try:
            with self._lock:
                if handle not in self._subscribers:
                    raise NaoqiArgumentError(f"ALVideoDevice.getImageRemote: unknown subscriber {handle!r}: "
                                             f"subscribeCamera first")
                camera, resolution, space = self._subscribers[handle]
            w, h = RESOLUTIONS[resolution]
            rgb = self._robot.picture(w, h)
            if COLOR_SPACES[space] == "BGR":
                rgb = rgb[:, :, ::-1]
            t = self._robot.time
            half_w, half_h = math.radians(PEPPER.camera.fov) * w / h / 2, math.radians(PEPPER.camera.fov) / 2
            return (w, h, 3, space, int(t), int((t % 1) * 1e6), np.ascontiguousarray(rgb).tobytes(), camera,
                    -half_w, -half_h, half_w, half_h)
        except NaoqiArgumentError:
            raise
        except Exception as e:  # noqa: BLE001 - answer, never crash
            raise RuntimeError(f"ALVideoDevice.getImageRemote: {type(e).__name__}: {e}") from None

    @_served("ALVideoDevice")
    def releaseImage(self, handle):
        return None

    @_served("ALVideoDevice")
    def unsubscribe(self, handle):
        with self._lock:
            return self._subscribers.pop(handle, None) is not None


@qi.multiThreaded()  # a blocking call (angleInterpolation) must not hold up the others
class MirrorlabSimulation:
    """The simulator's clock: what a client paces itself on (a robot has none; the backend then uses the wall clock)."""

    def __init__(self, robot: SimulatedPepper):
        self._robot = robot

    @_served("MirrorlabSimulation")
    def time(self):
        """Simulated seconds since the server started."""
        with self._robot.lock:
            return self._robot.time

    @_served("MirrorlabSimulation")
    def sleepUntil(self, t):
        """Block until the simulated time reaches ``t`` s (lockstep: advance it there). The time reached."""
        return self._robot.wait_until(float(t))

    @_served("MirrorlabSimulation")
    def timestep(self):
        return self._robot.dt

    @_served("MirrorlabSimulation")
    def isLockstep(self):
        return self._robot.lockstep

    @_served("MirrorlabSimulation")
    def controlStats(self):
        """{"steps", "control_cycles", "late", "wall_s"}: for a benchmark of the control rate (qi objects own a `stats`)."""
        with self._robot.lock:
            steps = self._robot.steps
            return {"steps": float(steps), "control_cycles": float(math.ceil(steps / CONTROL_STEPS)),
                    "late": float(self._robot.late), "wall_s": time.monotonic() - self._robot.started_wall}

