"""The backend seam: one body in one physics world.

:class:`PybulletWorld` is the simulated backend. Everything the mirror
environment does to a body (set a pose, read joint angles and key points,
apply motor commands, take a picture) goes through these few methods, so a
real-robot backend (Pepper over NAOqi) can stand in its place later.
"""
from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable

import numpy as np

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs.body import AgentSpec


def _import_pybullet_quietly():
    """``import pybullet`` without its "pybullet build time" banner.

    pybullet prints the banner from C on import; in a notebook it lands in
    whichever cell happens to flush next, which breaks nbval. Silence file
    descriptor 2 for the import alone.
    """
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return pybullet


pybullet = _import_pybullet_quietly()


class PybulletWorld:
    """A pybullet DIRECT-mode world holding one copy of the agent's body (``gui=True``: a GUI window)."""

    def __init__(self, agent: AgentSpec, gui: bool = False):
        self.agent = agent
        # raw pybullet calls with an explicit client id: BulletClient's wrapper
        # costs a few microseconds a call, which adds up in the step loop
        self.cid = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
        c = _Client(self.cid)
        c.setTimeStep(agent.physics.timestep)
        c.setGravity(0, 0, -agent.physics.gravity)
        self.c = c
        self.body = c.loadURDF(
            str(agent.model_path),
            useFixedBase=True,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE | pybullet.URDF_USE_SELF_COLLISION,
        )
        names = {}
        for i in range(c.getNumJoints(self.body)):
            info = c.getJointInfo(self.body, i)
            names[info[1].decode()] = i  # joint name -> index
            names["link:" + info[12].decode()] = i  # child link name -> index
        missing = [j for j in agent.joints if j not in names]
        missing += [k for k in agent.key_points if "link:" + k not in names]
        if missing:
            raise ValueError(f"{agent.model_path.name} lacks joints/links {missing}")
        self.joint_ids = [names[j] for j in agent.joints]
        self.key_point_ids = [names["link:" + k] for k in agent.key_points]
        for i in range(-1, c.getNumJoints(self.body)):
            # no friction anywhere: the agent's own damping is in its actuator
            c.changeDynamics(self.body, i, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0)
        # pybullet starts every joint with a velocity motor holding it still;
        # switch those off so that torque control is the only drive
        c.setJointMotorControlArray(
            self.body, self.joint_ids, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(self.joint_ids)
        )
        cam = agent.camera
        self._view = c.computeViewMatrix(cam.eye, cam.target, cam.up)
        self._proj = c.computeProjectionMatrixFOV(cam.fov, 1.0, cam.near, cam.far)

    # --- state --------------------------------------------------------------
    def set_pose(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Teleport the joints to angles ``q`` (radians) and speeds ``qd`` (rad/s)."""
        qd = np.zeros(len(q)) if qd is None else qd
        for i, a, v in zip(self.joint_ids, q, qd):
            self.c.resetJointState(self.body, i, float(a), float(v))
        self._commanded = None  # a teleport forgets any position command

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(angles in radians, speeds in rad/s), each of shape (n_joints,)."""
        states = self.c.getJointStates(self.body, self.joint_ids)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def joint_speeds(self) -> list[float]:
        """Joint speeds in rad/s, as a list (the actuator's inner loop wants floats)."""
        return [s[1] for s in self.c.getJointStates(self.body, self.joint_ids)]

    def key_points(self) -> np.ndarray:
        """World positions of the key-point links (their URDF frames), shape (K, 3), metres."""
        states = self.c.getLinkStates(self.body, self.key_point_ids, computeForwardKinematics=1)
        return np.array([s[4] for s in states])

    def features(self) -> np.ndarray:
        """The pose features the potential is measured on, shape (feature_dim,).

        Key-point coordinates (metres, the agent's ``key_point_axes`` of each
        key point, key point by key point) or joint angles (radians).
        """
        if self.agent.features == "joint_angles":
            return self.joint_state()[0]
        return self.key_points()[:, self._axes].reshape(-1)

    @functools.cached_property
    def _axes(self) -> np.ndarray:
        """The agent's key-point axes as an index array, made once."""
        return np.array(self.agent.key_point_axes, dtype=np.intp)

    # --- motion -------------------------------------------------------------
    def set_torques(self, torque) -> None:
        """Joint torques in N m, a sequence of n_joints floats."""
        self.c.setJointMotorControlArray(self.body, self.joint_ids, pybullet.TORQUE_CONTROL, forces=torque)

    def step_physics(self) -> None:
        self.c.stepSimulation()

    # --- position control (Pepper) -------------------------------------------
    _commanded: np.ndarray | None = None
    """the angles last sent to ``set_position_targets``; None after ``set_pose``"""

    def commanded_angles(self) -> np.ndarray:
        """The joint angles last commanded (radians, (n_joints,)), the measured ones if none since ``set_pose``.

        The command, not the sensors: a NAOqi backend answers with
        ``ALMotion.getAngles(names, False)``.
        """
        return self.joint_state()[0] if self._commanded is None else self._commanded.copy()

    def set_position_targets(self, q: np.ndarray, fraction_max_speed: float) -> None:
        """Drive the joints towards angles ``q`` (radians) at ``fraction_max_speed`` of their max speeds.

        Position control, as a robot's own motion controller does it: each
        joint moves at up to ``fraction_max_speed`` times its model's velocity
        limit, with at most its effort limit (both from the URDF), and holds
        ``q`` once there. A NAOqi backend calls
        ``ALMotion.setAngles(names, q, fraction_max_speed)``.
        """
        self._commanded = np.array(q, dtype=np.float64)
        for i, a, (effort, speed) in zip(self.joint_ids, self._commanded, self._motor_limits):
            # positionGain 1: the motor closes the remaining error within one
            # step, limited only by maxVelocity and the effort (the default 0.1
            # would lag the command by several frames)
            self.c.setJointMotorControl2(
                self.body, i, pybullet.POSITION_CONTROL, targetPosition=float(a), targetVelocity=0.0,
                positionGain=1.0, velocityGain=1.0, force=effort, maxVelocity=fraction_max_speed * speed,
            )

    @functools.cached_property
    def _motor_limits(self) -> list[tuple[float, float]]:
        """(effort in N m, max speed in rad/s) of each actuated joint, from the model file."""
        return [tuple(self.c.getJointInfo(self.body, i)[10:12]) for i in self.joint_ids]

    # --- camera -------------------------------------------------------------
    def render(self, size: int) -> np.ndarray:
        """The camera's picture of the body: uint8 RGB of shape (3, size, size)."""
        _, _, rgba, _, _ = self.c.getCameraImage(
            size, size, self._view, self._proj,
            renderer=pybullet.ER_TINY_RENDERER, flags=pybullet.ER_NO_SEGMENTATION_MASK,
        )
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(size, size, 4)[:, :, :3]
        return np.ascontiguousarray(rgb.transpose(2, 0, 1))

    def project(self, points: np.ndarray, size: int) -> np.ndarray:
        """Pixel coordinates (K, 2) as (column, row) of world points (K, 3) in a ``size`` picture.

        The camera's own view and projection matrices (pybullet stores them
        column-major), so a point lands where ``render`` draws it.
        """
        view = np.asarray(self._view).reshape(4, 4).T
        proj = np.asarray(self._proj).reshape(4, 4).T
        p = np.c_[np.asarray(points, dtype=np.float64), np.ones(len(points))] @ (proj @ view).T
        ndc = p[:, :3] / p[:, 3:4]
        return np.stack([(ndc[:, 0] + 1) / 2 * size, (1 - ndc[:, 1]) / 2 * size], axis=1)

    def close(self) -> None:
        if self.cid is not None and pybullet.isConnected(self.cid):
            pybullet.disconnect(self.cid)
        self.cid = None


class _Client:
    """``pybullet.f(..., physicsClientId=cid)`` as ``client.f(...)``, bound once per name."""

    def __init__(self, cid: int):
        self._cid = cid

    def __getattr__(self, name):
        f = getattr(pybullet, name)
        cid = self._cid

        def call(*args, **kwargs):
            return f(*args, physicsClientId=cid, **kwargs)

        setattr(self, name, call)  # cache: later lookups skip __getattr__
        return call


# --- the backends: which world a body lives in ---------------------------------------------------------------
# A backend above the environments (the robot, mirrorlab.naoqi) registers its world here when imported, so the
# environments choose it by name without importing it.

WORLDS: dict[str, Callable[..., object]] = {"pybullet": PybulletWorld}
"""backend name -> factory(agent, **the backend's arguments) of the world holding the agent's body"""


def register_world(name: str, factory: Callable[..., object]) -> None:
    """Make ``factory(agent, **kwargs)`` the world of backend ``name`` (``mirrorlab.naoqi`` registers "naoqi")."""
    WORLDS[name] = factory


def make_world(name: str, agent: AgentSpec, **kwargs):
    """The world of backend ``name`` holding ``agent``'s body, ``kwargs`` passed to its factory."""
    if name not in WORLDS:
        raise MirrorlabError(f"the {name} backend is not loaded: import mirrorlab.{name} first, which registers it")
    return WORLDS[name](agent, **kwargs)
