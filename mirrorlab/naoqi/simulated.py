"""The robot that ``serve-pepper`` serves: pybullet's Pepper, its servos, stiffnesses, timed motions and clock.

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

Nothing here needs ``qi``: the services that answer for this robot are :mod:`mirrorlab.naoqi.services`.
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np

from mirrorlab.envs.pepper_body import JOINTS, PEPPER
from mirrorlab.envs.world import PybulletWorld, pybullet
from mirrorlab.naoqi.joints import BODY, HELD_POSE, POSTURES, clip_to_limits, posture_time, smooth_path

CONTROL_STEPS = 2
"""physics steps (0.01 s) per ALMotion control cycle: 50 Hz"""
SETTLE_S = 0.1
"""a timed motion returns this long after its path ends, so the servos have arrived"""
ARRIVED_RAD = 1e-4
"""a joint this close to its timed motion's last key at the end is placed on it (see ``interpolate``)"""
LIMP_FRICTION = 0.02
"""fraction of a joint's effort that holds it still at stiffness 0"""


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

