"""What a body allows, without learning: controllers that know their body and its targets.

A dance's numbers mix two limits: what the policy learned, and what the body can do at all. These
controllers measure the second (:mod:`mirrorlab.dance.ceiling` scores them by the dance's measures), and
one teaches (``teacher=computed-torque``, :mod:`mirrorlab.training.kickstart`). Each reads what no policy
reads (the joint angles, the actuator's law).

- :func:`computed_torque`, :func:`torque_action`: the humanoid torso under computed torque. Its joints are
  torque driven (16 N m, viscous damping 4 N m s/rad: a free joint runs at most 4 rad/s), so a target asking
  faster is out of reach.
- :class:`CommandFollower`: Pepper's gain-1 command follower. Its joints are position controlled, the
  command moving by at most 5 % of a joint's range and 10 % of its max speed per frame (the thesis's
  ``changeAngles``); the follower sends, each frame, the action that moves the command onto the target.
  :func:`faster_pepper`: the same body with a faster command.
"""
from __future__ import annotations

import contextlib
import dataclasses

import numpy as np
import torch

import mirrorlab.envs.pepper as pepper_env
from mirrorlab.envs import get_agent
from mirrorlab.envs.world import PybulletWorld


def computed_torque(g: np.ndarray, time_constant: float = 1.0, knows_next: bool = False, agent=None) -> np.ndarray:
    """The torso's joints (T, 6, rad) under computed torque along the joint targets ``g`` (T, 6, rad), one
    target a frame, from ``g[0]`` at rest; ``agent``: the torso's spec (default the thesis's body,
    :func:`mirrorlab.envs.humanoid_body.humanoid_body` gives the dance's).

    Frame t (0.0165 s) is scored where it ends, against ``g[t]``, as the env scores a policy that was shown
    ``g[t]``. So the controller aims to be at ``g[t]`` when the frame ends, moving at ``v_t``, the target's joint
    speed: from its frames t - 1 and t (what a tracking policy's ``target_velocity`` tells it), or from t - 1
    and t + 1 (``knows_next``: it knows the future, which no policy does). With the joints at ``q``, ``dq`` when
    the frame starts, it asks for the acceleration ``w^2 (g_t - v_t h - q) + 2 w (v_t - dq)``, ``h`` the
    frame, ``w = 1 / (time_constant * h)``: critically damped about the target's path, where the target is
    one frame before it ends. It turns that into torques by the model's inverse dynamics (pybullet's
    ``calculateInverseDynamics``: gravity and the arms' inertia) plus the actuator's damping, and sends them as
    one action for the frame, clipped to [-1, 1] of the motors' torque, as the env takes it."""
    spec = agent or get_agent("humanoid")
    frame = spec.physics.timestep * spec.physics.frame_skip
    world = PybulletWorld(spec)
    try:
        world.set_pose(g[0])
        q_out = np.empty_like(g)
        for t in range(len(g)):
            q, dq = world.joint_state()
            ahead = g[min(t + 1, len(g) - 1)] if knows_next else g[t]
            v = (ahead - g[max(t - 1, 0)]) / ((2 if knows_next else 1) * frame)
            spec.actuator.frame(world, torque_action(world, q, dq, g[t] - v * frame, v, time_constant),
                                spec.physics.frame_skip)
            q_out[t] = world.joint_state()[0]
    finally:
        world.close()
    return q_out


def torque_action(world, q: np.ndarray, dq: np.ndarray, g: np.ndarray, v: np.ndarray | float = 0.0,
                  time_constant: float = 1.0) -> np.ndarray:
    """The torso's computed-torque action (6,), in the env's units ([-1, 1], times 16 N m): the torques that
    give the acceleration ``w^2 (g - q) + 2 w (v - dq)`` (rad/s^2, ``w = 1 / (time_constant * frame)``) at
    joint angles ``q`` (rad) and speeds ``dq`` (rad/s), by the model's inverse dynamics in ``world`` (a
    :class:`mirrorlab.envs.world.PybulletWorld` of the torso: it reads only the model, not the world's
    state), plus the actuator's damping, clipped as the env clips an action."""
    spec = world.agent
    w = 1.0 / (time_constant * spec.physics.timestep * spec.physics.frame_skip)
    acc = w * w * (np.asarray(g) - q) + 2 * w * (v - np.asarray(dq))
    torque = np.array(world.c.calculateInverseDynamics(world.body, list(map(float, q)), list(map(float, dq)),
                                                       list(map(float, acc))))
    return np.clip((torque + spec.actuator.damping * np.asarray(dq)) / spec.actuator.scale, -1.0, 1.0)


class CommandFollower:
    """Pepper's gain-1 command follower, a stand-in policy for :func:`mirrorlab.dance.perform.follow` (or
    :func:`mirrorlab.evaluation.tracking.evaluate_moving`): it keeps its own copy of the commanded angles (from the
    measured ones at its first frame) and sends the action that moves the command onto the target shown,

        a = clip((g - c) / (step_fraction * (high - low)), -1, 1),   c <- clip(c + reach-limited step, low, high),

    as :class:`mirrorlab.envs.actuators.IncrementalAngleActuator` executes it (units: rad, fractions).
    One follower follows one sequence: make a new one for each."""

    obs_keys = ("state", "target_state")

    def __init__(self, step_fraction: float | None = None, speed_fraction: float | None = None):
        spec = get_agent("pepper")
        self.low, self.high = spec.ranges[:, 0], spec.ranges[:, 1]
        self.step = (step_fraction or spec.actuator.step_fraction) * (self.high - self.low)
        self.reach = ((speed_fraction or spec.actuator.speed_fraction) * np.asarray(spec.actuator.max_speeds)
                      * spec.physics.timestep * spec.physics.frame_skip)
        self.command: np.ndarray | None = None

    @torch.no_grad()
    def act(self, obs: dict[str, torch.Tensor], deterministic: bool = True) -> torch.Tensor:
        state = obs["state"].double().numpy()
        target = obs["target_state"].double().numpy()
        n = len(self.low)
        if self.command is None:
            self.command = state[:, :n].copy()
        action = np.clip((target - self.command) / self.step, -1.0, 1.0)
        self.command = np.clip(self.command + np.clip(action * self.step, -self.reach, self.reach), self.low, self.high)
        return torch.from_numpy(action)


@contextlib.contextmanager
def faster_pepper(step_fraction: float, speed_fraction: float):
    """A context in which Pepper's envs take ``step_fraction`` of a joint's range per frame at most, at
    ``speed_fraction`` of its max speed (the thesis's: 0.05 and 0.1): what a faster command allows."""
    spec = pepper_env.PEPPER
    actuator = dataclasses.replace(spec.actuator, step_fraction=step_fraction, speed_fraction=speed_fraction)
    pepper_env.PEPPER = dataclasses.replace(spec, actuator=actuator)
    try:
        yield
    finally:
        pepper_env.PEPPER = spec
