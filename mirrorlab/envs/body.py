"""What an agent is: a body described as data.

An :class:`AgentSpec` is everything the mirror environment needs to know about a
robot: its model file, the actuated joints and their ranges, the key points
(links whose positions describe the pose), how actions become motor commands,
the physics settings and the camera. Adding a robot means writing a model file
and one of these specs, never a copy of the environment loop.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ASSETS = Path(__file__).parent / "assets"


@dataclass(frozen=True)
class Camera:
    """A pinhole camera fixed in the world, looking at the body.

    Positions in metres, ``fov`` in degrees (vertical). The agent and its
    mirror are both photographed by this same camera, each in its own world.
    """

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov: float = 60.0
    near: float = 0.01
    far: float = 10.0


@dataclass(frozen=True)
class Physics:
    """Simulation settings: one environment frame is ``frame_skip`` physics steps."""

    timestep: float = 0.0165 / 4
    """seconds per physics step (the thesis's 0.0165 / 4)"""
    frame_skip: int = 4
    """physics steps per environment frame, so a frame lasts 0.0165 s"""
    gravity: float = 0.0
    """m/s^2 along -z; 0 for the planar reacher, whose plane is horizontal"""


@dataclass(frozen=True)
class AgentSpec:
    """A robot body for :class:`mirrorlab.envs.mirror.MirrorEnv`.

    The state the policy sees is ``features + joint speeds``; the target state
    is the target pose's ``features``; the potential (distance) is computed
    between features. ``features`` are either the key points' coordinates
    (reacher, humanoid) or the joint angles (Pepper).
    """

    name: str
    """short name used on the command line ("reacher")"""
    model: str
    """model file in ``mirrorlab/envs/assets/`` (URDF)"""
    joints: tuple[str, ...]
    """actuated joint names, in the one order used for state, action and target"""
    joint_ranges: tuple[tuple[float, float], ...]
    """(low, high) per joint in radians; for unlimited joints the range that
    uniform target sampling draws from"""
    key_points: tuple[str, ...]
    """link names whose world positions describe the pose"""
    key_point_axes: tuple[int, ...] = (0, 1, 2)
    """which world coordinates of each key point enter the state (0=x, 1=y, 2=z)"""
    features: str = "key_points"
    """"key_points" or "joint_angles": what the target state and the potential use"""
    actuator: object = None
    """turns an action in [-1, 1]^n into motor commands; see ``actuators.py``"""
    physics: Physics = field(default_factory=Physics)
    camera: Camera = None
    start_pose: tuple[float, ...] = ()
    """joint angles (radians) of the start pose"""
    start_noise: float = 0.0
    """half-width (radians) of the uniform noise added to the start pose"""
    max_joint_speed: float = 10.0
    """rad/s; bounds the joint-speed part of the observation space"""
    feature_bound: float = 1.0
    """bounds the pose features in the observation space (m or rad)"""
    colors: dict = field(default_factory=dict)
    """optional link name -> RGBA overrides applied at load time"""
    named_poses: dict = field(default_factory=dict)
    """pose name -> joint angles (radians, in ``joints`` order): static targets
    that ``MirrorEnv(targets=name)`` sets every episode (Pepper's "hurray")"""

    @property
    def model_path(self) -> Path:
        return ASSETS / self.model

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def feature_dim(self) -> int:
        if self.features == "joint_angles":
            return self.n_joints
        return len(self.key_points) * len(self.key_point_axes)

    @property
    def state_dim(self) -> int:
        return self.feature_dim + self.n_joints

    @property
    def ranges(self) -> np.ndarray:
        """Joint ranges as an array of shape (n_joints, 2), radians."""
        return np.asarray(self.joint_ranges, dtype=np.float64)

    def sample_start(self, rng: np.random.Generator) -> np.ndarray:
        """A start pose: ``start_pose`` plus uniform noise, kept inside the ranges."""
        q = np.asarray(self.start_pose, dtype=np.float64)
        q = q + rng.uniform(-self.start_noise, self.start_noise, size=q.shape)
        return np.clip(q, self.ranges[:, 0], self.ranges[:, 1])

    def sample_uniform(self, rng: np.random.Generator) -> np.ndarray:
        """A pose with every joint uniform within its range (radians)."""
        return rng.uniform(self.ranges[:, 0], self.ranges[:, 1])
