"""``serve-pepper``: the simulated Pepper served as NAOqi services on a qi session.

Any NAOqi program can then drive mirrorlab's Pepper as it would drive a robot:
``qi.Session().connect("tcp://127.0.0.1:9559").service("ALMotion")``. Served:

| service | methods |
|---|---|
| ALMotion | setAngles, changeAngles, angleInterpolation (blocks), getAngles, getJointNames, getLimits, wakeUp, rest, robotIsWakeUp, setStiffnesses, getStiffnesses |
| ALRobotPosture | goToPosture (blocks), getPostureList |
| ALVideoDevice | subscribeCamera, getImageRemote, releaseImage, unsubscribe: the mirror camera's picture of the robot |
| MirrorlabSimulation | time, sleepUntil, timestep, isLockstep, controlStats: the simulator's clock (no robot has it) |

## Time

The physics steps at the env's 0.01 s (pybullet's position motors stand for
the joint servos) and ALMotion's control cycle runs every second step, at
NAOqi's 50 Hz: it moves the timed motions (``angleInterpolation``,
``goToPosture``, ``wakeUp``, ``rest``) along their paths. ``setAngles`` and
``changeAngles`` set the servos' targets at once, at ``fractionMaxSpeed`` of
each joint's max speed, exactly as the pybullet backend's
``set_position_targets`` does: a client that paces itself on the simulator's
clock then sees the pybullet backend's trajectory.

Two modes:

- real time (default): a thread steps the physics on the wall clock;
  ``MirrorlabSimulation.sleepUntil(t)`` waits until the physics reaches ``t``.
- lockstep (``--lockstep``): time moves only when a client waits for it
  (``sleepUntil``, ``angleInterpolation``, ``goToPosture``, ``wakeUp``,
  ``rest``), as fast as the CPU allows. For evaluations that need no wall
  clock: the same commands at the same simulated times, so the same
  trajectory, whatever the machine's load.

## Model

The 12 arm joints move; the head and legs are held at StandInit by the model
(``assets/pepper.urdf``), so their commands are kept but their sensors read
the held pose. A joint at stiffness 0 is limp: a weak velocity motor (2 % of
its effort) stands for the gearbox's friction, since there is no gravity.

Bad arguments are answered with a one-line error (``RuntimeError`` on the
client), never with a crash of the server.
"""
from __future__ import annotations

import atexit
import functools
import math
import threading
import time
import weakref

import numpy as np

from mirrorlab.envs.pepper_body import JOINTS, PEPPER
from mirrorlab.envs.world import PybulletWorld, pybullet
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.naoqi import DEFAULT_URL, import_qi
from mirrorlab.naoqi.joints import (BODY, CHAINS, HELD_POSE, LIMITS, POSTURES, REST, STIFFNESS_CHAINS, NaoqiArgumentError,
                                    check_fraction, clip_to_limits, keyframes, per_joint, posture_time,
                                    resolve_names, smooth_path)

qi = import_qi()

CONTROL_STEPS = 2
"""physics steps (0.01 s) per ALMotion control cycle: 50 Hz"""
SETTLE_S = 0.1
"""a timed motion returns this long after its path ends, so the servos have arrived"""
ARRIVED_RAD = 1e-4
"""a joint this close to its timed motion's last key at the end is placed on it (see ``interpolate``)"""
LIMP_FRICTION = 0.02
"""fraction of a joint's effort that holds it still at stiffness 0"""
RESOLUTIONS = {0: (160, 120), 1: (320, 240), 2: (640, 480), 7: (80, 60), 8: (40, 30)}
"""ALVideoDevice resolution index -> (width, height): kQQVGA, kQVGA, kVGA, kQQQVGA, kQQQQVGA"""
COLOR_SPACES = {11: "RGB", 13: "BGR"}
"""ALVideoDevice colour spaces served: kRGBColorSpace, kBGRColorSpace"""
MIRROR_CAMERA = 0
"""the one camera index served: the mirror's view of the robot (the head cameras are not modelled)"""


class SimulatedPepper:
    """The served robot: pybullet's Pepper, its commands, stiffnesses and timed motions, and the clock.

    Thread-safe: every method takes ``lock``; the physics thread and the
    services' calls (from qi's threads) share it.
    """

    def __init__(self, gui: bool = False, lockstep: bool = False):
        self.world = PybulletWorld(PEPPER, gui=gui)
        self.world.set_pose(np.array([POSTURES["StandInit"][j] for j in JOINTS]))
        self.dt = PEPPER.physics.timestep
        self.lockstep = lockstep
        self.lock = threading.RLock()
        self.ticked = threading.Condition(self.lock)
        self.steps = 0
        self.late = 0  # times the real-time loop fell behind by more than 0.25 s and restarted its schedule
        self.command = dict(POSTURES["StandInit"])
        self.fraction = {j: 1.0 for j in BODY}
        self.stiffness = {j: 0.0 for j in BODY}  # a robot starts limp, until wakeUp
        self.motions: dict[str, _Motion] = {}
        self._arm = {j: i for i, j in enumerate(JOINTS)}
        self._efforts_speeds = self.world._motor_limits  # (effort, max speed) from the model file, as the env's
        for j in JOINTS:
            self._apply(j)
        self._stop = threading.Event()
        self._thread = None
        self.started_wall = time.monotonic()
        if not lockstep:
            self._thread = threading.Thread(target=self._run, name="pepper-physics", daemon=True)
            self._thread.start()

    # --- the clock ----------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated seconds since the server started."""
        return self.steps * self.dt

    def _step(self) -> None:
        """One physics step (0.01 s), after ALMotion's control cycle every CONTROL_STEPS steps. Holds the lock."""
        if self.steps % CONTROL_STEPS == 0 and self.motions:
            self._control_cycle()
        self.world.step_physics()
        self.steps += 1
        self.ticked.notify_all()

    def _run(self) -> None:
        """Real time: one step every ``dt`` of the wall clock, on a fixed schedule (no drift)."""
        next_wall = time.monotonic()
        while not self._stop.is_set():
            with self.lock:
                self._step()
            next_wall += self.dt
            delay = next_wall - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.25:  # stalled (a suspended process): start the schedule again, do not race
                next_wall = time.monotonic()
                self.late += 1

    def wait_until(self, t: float, method: str = "MirrorlabSimulation.sleepUntil") -> float:
        """Return once the simulated time reaches ``t`` s (lockstep: step there now). The time reached."""
        target = math.ceil(t / self.dt - 1e-9)
        with self.lock:
            if self.lockstep:
                while self.steps < target:
                    self._step()
            else:
                deadline = time.monotonic() + max(0.0, (target - self.steps) * self.dt) + 5.0
                while self.steps < target:
                    left = deadline - time.monotonic()
                    if left <= 0 or self._stop.is_set():
                        raise RuntimeError(f"{method}: the simulation did not reach t={t:.3f} s")
                    self.ticked.wait(left)
            return self.time

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        with self.lock:
            self.world.close()

    # --- the servos ---------------------------------------------------------
    def _apply(self, j: str) -> None:
        """Send joint ``j``'s command, speed and stiffness to its pybullet motor (the held joints have none)."""
        if j not in self._arm:
            return
        i = self._arm[j]
        effort, speed = self._efforts_speeds[i]
        body, jid = self.world.body, self.world.joint_ids[i]
        s = self.stiffness[j]
        if s > 0:
            # the pybullet backend's set_position_targets, term for term: the
            # same command gives the same motion
            self.world.c.setJointMotorControl2(
                body, jid, pybullet.POSITION_CONTROL, targetPosition=float(self.command[j]), targetVelocity=0.0,
                positionGain=1.0, velocityGain=1.0, force=effort * s if s < 1.0 else effort,
                maxVelocity=self.fraction[j] * speed)
        else:
            self.world.c.setJointMotorControl2(body, jid, pybullet.VELOCITY_CONTROL, targetVelocity=0.0,
                                               force=LIMP_FRICTION * effort)

    def set_angles(self, joints: list[str], q: np.ndarray, fraction: float) -> None:
        """Absolute targets (radians, clipped to the limits) at ``fraction`` of max speed; stops timed motions on them."""
        q = clip_to_limits(joints, q)
        with self.lock:
            for j, a in zip(joints, q):
                self.motions.pop(j, None)
                self.command[j], self.fraction[j] = float(a), fraction
                self._apply(j)

    def change_angles(self, joints: list[str], dq: np.ndarray, fraction: float) -> None:
        """Targets moved by ``dq`` (radians) from the current commands."""
        with self.lock:
            self.set_angles(joints, np.array([self.command[j] for j in joints]) + dq, fraction)

    def angles(self, joints: list[str], sensors: bool) -> list[float]:
        """Measured angles (``sensors``) or the commands, radians."""
        with self.lock:
            if not sensors:
                return [self.command[j] for j in joints]
            q = self.world.joint_state()[0]
            return [float(q[self._arm[j]]) if j in self._arm else HELD_POSE[j] for j in joints]

    def set_stiffness(self, joints: list[str], s: np.ndarray) -> None:
        with self.lock:
            for j, v in zip(joints, s):
                self.stiffness[j] = float(v)
                self._apply(j)

    # --- timed motions (ALMotion's 50 Hz cycle) -------------------------------
    def interpolate(self, joints: list[str], keys: list[tuple[np.ndarray, np.ndarray]], method: str) -> float:
        """Move ``joints`` through their keyframes, eased; block until done. Returns the motion's duration (s)."""
        with self.lock:
            t0 = self.time
            for j, (times, angles) in zip(joints, keys):
                self.motions[j] = _Motion(t0, times, clip_to_limits([j] * len(angles), angles), self.command[j])
            end = max(float(times[-1]) for times, _ in keys)
        self.wait_until(t0 + end + SETTLE_S, method)
        self._arrive(joints, [float(angles[-1]) for _, angles in keys])
        return end

    def _arrive(self, joints: list[str], goals: list[float]) -> None:
        """Place the joints that have all but reached their motion's last key exactly on it, at rest.

        pybullet's servos close the last micro-radians only asymptotically
        (about 1e-6 rad 0.1 s after the path ends, a third of that 0.05 s
        later); a robot's encoders would not see them. Placing the joints makes
        a reset by ``goToPosture("StandInit")`` start every episode from
        StandInit itself, as the pybullet backend's teleport does, whatever
        the robot did before (a policy can carry a micro-radian into a
        thousandth of a radian over an episode). Joints that a newer command
        took over, or that are far off (limp, or a path too fast to follow),
        are left alone.
        """
        with self.lock:
            q = self.world.joint_state()[0]
            for j, goal in zip(joints, goals):
                if j not in self._arm or j in self.motions or self.stiffness[j] <= 0:
                    continue
                goal = float(clip_to_limits([j], np.array([goal]))[0])
                i = self._arm[j]
                if self.command[j] == goal and abs(q[i] - goal) < ARRIVED_RAD:
                    self.world.c.resetJointState(self.world.body, self.world.joint_ids[i], goal, 0.0)

    def _control_cycle(self) -> None:
        t = self.time
        for j, m in list(self.motions.items()):
            self.command[j], self.fraction[j] = smooth_path(t - m.t0, m.times, m.angles, m.start), 1.0
            self._apply(j)
            if t - m.t0 >= m.times[-1]:
                del self.motions[j]

    def go_to(self, pose: dict[str, float], speed: float, method: str) -> float:
        """An eased move of every joint to ``pose`` at ``speed`` of max speed; blocks until there."""
        joints = list(pose)
        with self.lock:
            start = np.array([self.command[j] for j in joints])
        goal = np.array([pose[j] for j in joints])
        duration = posture_time(joints, start, goal, speed)
        return self.interpolate(joints, [(np.array([duration]), np.array([g])) for g in goal], method)

    # --- the camera ---------------------------------------------------------
    def picture(self, width: int, height: int) -> np.ndarray:
        """The mirror camera's RGB picture (height, width, 3) uint8, the env's camera at the picture's aspect ratio.

        The camera's field of view is vertical, so the picture's centre
        height x height square is the env's square picture at that size.
        """
        cam = PEPPER.camera
        with self.lock:
            c = self.world.c
            proj = c.computeProjectionMatrixFOV(cam.fov, width / height, cam.near, cam.far)
            _, _, rgba, _, _ = c.getCameraImage(width, height, self.world._view, proj,
                                                renderer=pybullet.ER_TINY_RENDERER,
                                                flags=pybullet.ER_NO_SEGMENTATION_MASK)
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]


class _Motion:
    """A timed motion of one joint: keys (times s after ``t0``, angles rad), from ``start`` rad."""

    def __init__(self, t0: float, times: np.ndarray, angles: np.ndarray, start: float):
        self.t0, self.times, self.angles, self.start = t0, times, angles, start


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


IMAGE_TYPE = "(iiiiiiriffff)"
"""qi type of ALVideoDevice's image: width, height, layers, colour space, s, us, raw pixels, camera, 4 angles (rad);
typed so that the pixels travel as raw bytes (in a list of Dynamic values qi would send their repr)"""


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


LOOPBACK = ("127.0.0.1", "localhost", "[::1]")
_OPEN: "weakref.WeakSet[PepperServer]" = weakref.WeakSet()
"""servers still listening: closed at exit (a qi session open when the interpreter finalizes aborts it)"""


@atexit.register
def _close_open_servers() -> None:
    if _OPEN:
        for server in list(_OPEN):
            server.close()
        time.sleep(0.2)  # qi's threads let go of the services' Python objects while the interpreter still runs



class PepperServer:
    """The simulated Pepper behind NAOqi services, listening at ``listen``.

    ``url`` is where it listens (with the real port when ``listen`` asked for
    port 0). Use as a context manager, or call ``close()``.
    """

    def __init__(self, listen: str = DEFAULT_URL, gui: bool = False, lockstep: bool = False):
        if not listen.startswith(("tcp://", "tcps://")):
            raise MirrorlabError(f"--listen {listen!r}: give a URL like {DEFAULT_URL}")
        self.robot = SimulatedPepper(gui=gui, lockstep=lockstep)
        self.session = qi.Session()
        try:
            self.session.listenStandalone(listen)
        except RuntimeError as e:
            self.robot.close()
            raise MirrorlabError(f"cannot listen at {listen} ({str(e).splitlines()[0]}): is NAOqi or another "
                                 f"serve-pepper there already? choose another port") from None
        self.services = {"ALMotion": ALMotion(self.robot), "ALRobotPosture": ALRobotPosture(self.robot),
                         "ALVideoDevice": ALVideoDevice(self.robot), "MirrorlabSimulation": MirrorlabSimulation(self.robot)}
        for name, obj in self.services.items():
            self.session.registerService(name, obj)
        host = listen.split("://", 1)[1].rsplit(":", 1)[0]
        ends = [e for e in self.session.endpoints() if host in e] or self.session.endpoints()
        self.url = ends[0]
        _OPEN.add(self)

    def close(self) -> None:
        if self.session is not None:
            self.session.close()
            self.session = None
        _OPEN.discard(self)
        self.robot.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def serve(listen: str = DEFAULT_URL, gui: bool = False, lockstep: bool = False, announce=print) -> None:
    """Serve until interrupted (Ctrl-C or SIGTERM), then close the session cleanly."""
    import signal

    def stop(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    server = PepperServer(listen, gui=gui, lockstep=lockstep)
    try:
        mode = "lockstep (time moves when a client waits)" if lockstep else "real time"
        where = "" if any(h in server.url for h in LOOPBACK) else " (not loopback: reachable from the network)"
        announce(f"serving Pepper at {server.url}{where}: ALMotion, ALRobotPosture, ALVideoDevice, "
                 f"MirrorlabSimulation; {mode}; Ctrl-C stops")
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
