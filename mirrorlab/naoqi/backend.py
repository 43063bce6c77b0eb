"""The naoqi backend of ``mirrorlab/Pepper-v0``: the env's world methods as NAOqi calls.

``gymnasium.make("mirrorlab/Pepper-v0", backend="naoqi", url="tcp://IP:9559")``
gives the pybullet backend's observation, action and reward, but the body is
whatever answers at ``url``: ``serve-pepper`` or a real Pepper. The target
(the mirror's pose, its picture) stays a local simulated copy, as it is
mirrorlab's own.

| world method | NAOqi |
|---|---|
| ``set_pose(q)`` (reset) | ``ALRobotPosture.goToPosture("StandInit", 0.5)``, or ``angleInterpolation`` to another start pose; blocks |
| ``commanded_angles()`` | ``ALMotion.getAngles(names, False)`` |
| ``set_position_targets(q, f)`` | ``ALMotion.setAngles(names, q, f)``, ``q`` clipped to the limits here, one call for all 12 joints |
| ``step_physics()`` | one more 0.01 s on the clock's schedule |
| ``joint_state()`` | ``ALMotion.getAngles(names, True)`` at the frame's last two steps: the angles, and the speeds from their change |
| ``render(size)`` | ``ALVideoDevice.getImageRemote`` (served simulator) or an opencv camera (``camera=``) |

## Pace

A frame is the actuator's 5 steps of 0.01 s, 0.05 s as in the thesis (2.5
cycles of ALMotion's 50 Hz), on a fixed schedule: each step waits for a
deadline, not for a fixed sleep after the calls, so the calls' latency does
not stretch the frames. The clock is the simulator's own when the server has
one (``MirrorlabSimulation``: then the commands reach the physics at the same
simulated times as in the pybullet backend, and so do the readings), else
the wall clock (a robot). The speeds are the change of the angles over the
last step: pybullet's joint speed is exactly that (its integrator moves a
joint by timestep times its new speed), so the state matches the pybullet
backend's to rounding.

## Faults

Every call has a timeout (``timeout`` s, plus the motion's own duration for
the blocking ones). A robot that drops off the network, or a call that hangs,
ends the step with a one-line :class:`NaoqiError`; the session is closed, and
the next ``reset()`` reconnects. Each frame's command is one ``setAngles``
for all 12 joints, so a drop leaves the whole command or none of it: the
servos then hold the last target, at most one frame's reach (10 % of max
speed for 0.05 s) ahead. ``close()`` rests the robot (``ALMotion.rest()``).
"""
from __future__ import annotations

import atexit
import threading
import time
import weakref

import numpy as np

from mirrorlab.envs.body import AgentSpec
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.naoqi.connection import DEFAULT_URL, import_qi
from mirrorlab.naoqi.joints import posture_time
from mirrorlab.naoqi.video import MIRROR_CAMERA, RESOLUTIONS
from mirrorlab.envs.pepper_body import STAND_INIT
from mirrorlab.envs.world import PybulletWorld
from mirrorlab.naoqi.camera import CameraSource, to_observation

POSTURE_SPEED = 0.5
"""fraction of max speed of the reset's move to StandInit"""
LATE_RESTART_S = 0.25
"""on the wall clock, a schedule this far behind starts again from now (no burst of catch-up frames)"""


_OPEN: "weakref.WeakSet[NaoqiWorld]" = weakref.WeakSet()
"""worlds with a session: closed (the robot rested) at exit, since a qi session left open when the
interpreter finalizes aborts the process"""


@atexit.register
def _close_open_worlds() -> None:
    if _OPEN:
        for world in list(_OPEN):
            world.close()
        time.sleep(0.2)  # qi's threads finish with the closed sessions while the interpreter still runs


class NaoqiError(MirrorlabError):
    """The robot at the URL could not be reached, dropped off, or did not answer in time."""


class _Authenticator:
    """libqi's client authenticator (NAOqi 2.9): ``initialAuthData`` gives the login."""

    def __init__(self, user: str, password: str):
        self.user, self.password = user, password

    def initialAuthData(self):  # noqa: N802 - libqi's name
        return {"user": self.user, "token": self.password}


class _AuthenticatorFactory:
    def __init__(self, user: str, password: str):
        self.user, self.password = user, password

    def newAuthenticator(self):  # noqa: N802 - libqi's name
        return _Authenticator(self.user, self.password)


class _ServedClock:
    """The simulator's clock (``MirrorlabSimulation``): its time, and waits until it reaches a time."""

    def __init__(self, world: "NaoqiWorld", sim):
        self.world, self.sim = world, sim

    def now(self) -> float:
        return self.world._call(self.sim, "MirrorlabSimulation.time")

    def sleep_until(self, t: float) -> float:
        return self.world._call(self.sim, "MirrorlabSimulation.sleepUntil", t)


class _WallClock:
    """A robot's pace: the wall clock (seconds since connecting)."""

    def __init__(self):
        self.t0 = time.monotonic()
        self.late = 0

    def now(self) -> float:
        return time.monotonic() - self.t0

    def sleep_until(self, t: float) -> float:
        delay = t - self.now()
        if delay > 0:
            time.sleep(delay)
        return self.now()


class NaoqiWorld:
    """Pepper's world over NAOqi (see the module docstring); the :class:`~mirrorlab.envs.world.PybulletWorld` methods.

    Args:
        agent: Pepper's spec (its joints, ranges and timing).
        url: the robot's NAOqi URL: ``tcp://IP:9559`` (NAOqi 2.5), ``tcps://IP:9503`` (2.9, with ``user``).
        camera: None (the served simulator's mirror camera), or an opencv source for the picture of the
            robot: a device index, a stream URL or a video file (see :mod:`mirrorlab.naoqi.camera`).
        crop: (x, y, width, height) of the robot in the camera's picture, pixels (default: the centre square).
        timeout: seconds a call may take (beyond a blocking motion's own duration) before it counts as hung.
        user, password: NAOqi 2.9's login ("nao" and the robot's password).
        rest_at_close: ``ALMotion.rest()`` when the env closes (the safe end; on by default).
    """

    def __init__(self, agent: AgentSpec, url: str = DEFAULT_URL, camera=None, crop=None, timeout: float = 5.0,
                 user: str | None = None, password: str | None = None, rest_at_close: bool = True):
        if not isinstance(url, str) or not url.startswith(("tcp://", "tcps://")):
            raise MirrorlabError(f"url {url!r}: give the robot's NAOqi URL, e.g. tcp://192.168.1.10:9559 (NAOqi 2.5) "
                                 f"or tcps://192.168.1.10:9503 (NAOqi 2.9, with user='nao')")
        if float(timeout) <= 0:
            raise MirrorlabError(f"timeout {timeout} must be a positive number of seconds")
        self.agent = agent
        self.url = url
        self.timeout = float(timeout)
        self.user, self.password = user, password
        self.rest_at_close = rest_at_close
        self.names = list(agent.joints)
        self.dt = agent.physics.timestep
        self.low, self.high = agent.ranges[:, 0], agent.ranges[:, 1]
        self.camera = None
        if camera is not None:
            self.camera = CameraSource(camera, crop)
        self._session = None
        self._video_handle = None
        self._shadow = None  # a local copy of the body, for key points and projections (pictures only)
        self.served = False
        n = agent.n_joints
        self._q, self._qd, self._t = np.zeros(n), np.zeros(n), 0.0
        self._due = 0  # steps on the schedule not waited for yet
        self.connect()

    # --- the connection -----------------------------------------------------
    @property
    def connected(self) -> bool:
        return self._session is not None

    def connect(self) -> None:
        """Open the session, find the services, wake the robot up and stiffen its arms."""
        qi = import_qi()
        session = qi.Session()
        if self.user is not None:
            session.setClientAuthenticatorFactory(_AuthenticatorFactory(self.user, self.password or ""))
        try:
            session.connect(self.url, _async=True).value(int(self.timeout * 1000))
            names = {s["name"] for s in session.services()}
            missing = [s for s in ("ALMotion", "ALRobotPosture") if s not in names]
            if missing:
                raise NaoqiError(f"{self.url} serves no {', '.join(missing)}: is it a NAOqi robot or serve-pepper?")
            self.motion, self.posture = session.service("ALMotion"), session.service("ALRobotPosture")
            self.served = "MirrorlabSimulation" in names
            self.video = session.service("ALVideoDevice") if self.served else None
            sim = session.service("MirrorlabSimulation") if self.served else None
        except RuntimeError as e:
            _close_quietly(session)
            raise NaoqiError(f"cannot reach a robot at {self.url} ({_first_line(e)}): check that it is on and that "
                             f"serve-pepper or NAOqi listens there") from None
        self._session = session
        _OPEN.add(self)
        self.clock = _ServedClock(self, sim) if self.served else _WallClock()
        self._video_handle = None
        if not self._call(self.motion, "ALMotion.robotIsWakeUp"):
            self._call(self.motion, "ALMotion.wakeUp", extra=10.0)
        self._call(self.motion, "ALMotion.setStiffnesses", ["LArm", "RArm"], 1.0)

    def _forget_proxies(self) -> None:
        """Let go of the service objects: one destroyed while the interpreter finalizes aborts the process."""
        self.motion = self.posture = self.video = None
        if isinstance(getattr(self, "clock", None), _ServedClock):
            self.clock.sim = None

    def _drop(self) -> None:
        """Forget the session (closing it off this thread: a hung peer must not hang the close)."""
        session, self._session = self._session, None
        self._forget_proxies()
        if session is not None:
            threading.Thread(target=_close_quietly, args=(session,), daemon=True).start()

    def _call(self, service, name: str, *args, extra: float = 0.0):
        """``service.method(*args)``, at most ``timeout + extra`` s; a fault drops the session and raises NaoqiError."""
        if self._session is None:
            raise NaoqiError(f"not connected to the robot at {self.url}: reset() reconnects")
        limit = self.timeout + extra
        try:
            return getattr(service, name.split(".", 1)[1])(*args, _async=True).value(int(limit * 1000))
        except RuntimeError as e:
            message = _first_line(e)
            if "timeout" in message.lower():
                self._drop()
                raise NaoqiError(f"{name} at {self.url} did not answer within {limit:g} s: the robot hangs or the "
                                 f"network is down; stopped (reset() reconnects)") from None
            if self._session is not None and self._session.isConnected():
                # the robot answered: an argument it refused (a bug here, not a fault of the network)
                raise MirrorlabError(f"the robot refused {name}: {message}") from None
            self._drop()
            raise NaoqiError(f"lost the robot at {self.url} during {name} ({message}): check it and the network; "
                             f"stopped (reset() reconnects)") from None

    def _read(self) -> np.ndarray:
        return np.array(self._call(self.motion, "ALMotion.getAngles", self.names, True), dtype=np.float64)

    # --- state --------------------------------------------------------------
    def set_pose(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Move to ``q`` (radians) and wait there: StandInit by ALRobotPosture, another pose by angleInterpolation.

        A robot cannot be teleported, so this is a motion (blocking); speeds
        other than zero cannot be set. Reconnects first if the session dropped.
        """
        if qd is not None and np.any(np.asarray(qd) != 0):
            raise MirrorlabError("a robot over NAOqi starts at rest: set_pose takes no joint speeds")
        if self._session is None:
            self.connect()
        self._due = 0
        q = np.clip(np.asarray(q, dtype=np.float64), self.low, self.high)
        current = np.array(self._call(self.motion, "ALMotion.getAngles", self.names, False))
        duration = posture_time(self.names, current, q, POSTURE_SPEED)
        if np.array_equal(q, np.clip(np.array(STAND_INIT), self.low, self.high)):
            self._call(self.posture, "ALRobotPosture.goToPosture", "StandInit", POSTURE_SPEED, extra=duration + 1.0)
        else:
            self._call(self.motion, "ALMotion.angleInterpolation", self.names, [float(a) for a in q],
                       [duration] * len(self.names), True, extra=duration + 1.0)
        # readings one step apart: the angles, and speeds (zero at rest) as after every frame
        self._t, self._due = self.clock.now(), 1
        self._catch_up()

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(angles in radians, speeds in rad/s) at the last step, each (n_joints,)."""
        self._catch_up()
        return self._q.copy(), self._qd.copy()

    def joint_speeds(self) -> list[float]:
        self._catch_up()
        return self._qd.tolist()

    def features(self) -> np.ndarray:
        if self.agent.features != "joint_angles":
            raise MirrorlabError("over NAOqi the pose features are joint angles (Pepper's)")
        self._catch_up()
        return self._q.copy()

    def key_points(self) -> np.ndarray:
        """Key-point positions (K, 3), metres, of the model in the measured pose (for pictures)."""
        return self._shadow_world().key_points()

    def project(self, points: np.ndarray, size: int) -> np.ndarray:
        return self._shadow_world().project(points, size)

    def _shadow_world(self):
        self._catch_up()
        if self._shadow is None:
            self._shadow = PybulletWorld(self.agent)
        self._shadow.set_pose(self._q)
        return self._shadow

    # --- motion -------------------------------------------------------------
    def commanded_angles(self) -> np.ndarray:
        """The commands ALMotion holds (radians, (n_joints,)): ``getAngles(names, False)``."""
        self._catch_up()
        return np.array(self._call(self.motion, "ALMotion.getAngles", self.names, False), dtype=np.float64)

    def set_position_targets(self, q: np.ndarray, fraction_max_speed: float) -> None:
        """``setAngles(names, q, fraction)``, ``q`` clipped into the limits before it leaves the process."""
        self._catch_up()
        q = np.clip(np.asarray(q, dtype=np.float64), self.low, self.high)
        self._call(self.motion, "ALMotion.setAngles", self.names, q.tolist(), float(fraction_max_speed))

    def step_physics(self) -> None:
        """One step (0.01 s) more on the schedule; the waiting and reading happen when the state is next needed.

        Only the frame's last two steps are read (the angles, and the speeds
        from the change over the last step): fewer calls, and fewer chances
        for a late one in real time.
        """
        self._due += 1

    def _catch_up(self) -> None:
        """Wait out the steps due: to one step before the last, read; to the last, read."""
        if not self._due:
            return
        target = self._t + self._due * self.dt
        self._due = 0
        if not self.served and self.clock.now() - target > LATE_RESTART_S:
            target = self.clock.now()  # far behind (a slow policy): start the schedule again
            self.clock.late += 1
        t_before = self.clock.sleep_until(target - self.dt)
        q_before = self._read()
        t = self.clock.sleep_until(target)
        q = self._read()
        # the served clock's times are exact multiples of its step; the wall clock's are measured
        span = self.dt if self.served else max(t - t_before, 1e-6)
        self._qd = (q - q_before) / span
        self._q, self._t = q, (target if self.served else t)

    def set_torques(self, torque) -> None:
        raise MirrorlabError("Pepper over NAOqi is position controlled: it takes setAngles, not torques")

    # --- camera -------------------------------------------------------------
    def render(self, size: int) -> np.ndarray:
        """The mirror's picture of the robot: uint8 (3, size, size), cropped and resized."""
        self._catch_up()
        if self.camera is not None:
            return self.camera.picture(size)
        if not self.served:
            raise MirrorlabError(f"the robot at {self.url} has no camera that sees it: pass camera= (a device index, "
                                 f"a stream URL or a video file of a camera in front of the robot)")
        if self._video_handle is None:
            fits = [k for k, (w, h) in sorted(RESOLUTIONS.items(), key=lambda kv: kv[1][1]) if h >= size]
            resolution = fits[0] if fits else 2
            self._video_handle = self._call(self.video, "ALVideoDevice.subscribeCamera", "mirrorlab", MIRROR_CAMERA,
                                            resolution, 11, 20)
        image = self._call(self.video, "ALVideoDevice.getImageRemote", self._video_handle)
        w, h = int(image[0]), int(image[1])
        rgb = np.frombuffer(bytes(image[6]), dtype=np.uint8).reshape(h, w, 3)
        return to_observation(rgb, size)

    def close(self) -> None:
        """Rest the robot (stiffness off after an eased move) and close the session."""
        try:
            if self._session is not None and self.rest_at_close:
                self._call(self.motion, "ALMotion.rest", extra=10.0)
        except MirrorlabError:
            pass  # it is gone already: nothing left to rest
        finally:
            if self._session is not None:
                session, self._session = self._session, None
                _close_quietly(session)
            self._forget_proxies()
            _OPEN.discard(self)
            if self.camera is not None:
                self.camera.close()
            if self._shadow is not None:
                self._shadow.close()
                self._shadow = None


def env_world(agent: AgentSpec, url: str | None = None, **kwargs) -> NaoqiWorld:
    """The world of ``Pepper-v0(backend="naoqi")``: a :class:`NaoqiWorld` at ``url`` (None: :data:`DEFAULT_URL`),
    the env's other naoqi arguments passed on (what :func:`mirrorlab.envs.world.make_world` calls)."""
    return NaoqiWorld(agent, url or DEFAULT_URL, **kwargs)


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    line = text.splitlines()[0] if text else type(e).__name__
    return line.removeprefix("RuntimeError: ").removeprefix("NaoqiArgumentError: ")


def _close_quietly(session) -> None:
    try:
        session.close()
    except RuntimeError:
        pass
