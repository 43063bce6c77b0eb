"""What a body allows on a clip, without learning: controllers that know their body and the clip.

A dance's numbers mix two limits: what the policy learned, and what the body can do at all. These
controllers measure the second. Each reads what no policy reads (the joint angles, the clip's next
frames, the actuator's law) and is scored by the dance's own measures (:func:`mirrorlab.dance.perform.score`
from frame :data:`mirrorlab.dance.perform.DANCE_SKIP` on, against the same one-frame-behind baseline), so a goal
that even they miss asks more of the body, or of the targets, than of the policy (docs/dance.md).

- :func:`torso_ceiling`: the humanoid torso under computed torque on a clip. Its joints are torque driven
  (16 N m, viscous damping 4 N m s/rad: a free joint runs at most 4 rad/s), so a clip asking faster is out
  of reach. :func:`torso_tracking_ceiling`: the same controller on the random-movement sequences of Table 10.
- :class:`CommandFollower`: Pepper's gain-1 command follower. Its joints are position controlled, the
  command moving by at most 5 % of a joint's range and 10 % of its max speed per frame (the thesis's
  ``changeAngles``); the follower sends, each frame, the action that moves the command onto the target.
"""
from __future__ import annotations

import contextlib
import dataclasses

import numpy as np
import torch

from mirrorlab.dance import perform as dance


def computed_torque(g: np.ndarray, time_constant: float = 1.0, knows_next: bool = True) -> np.ndarray:
    """The torso's joints (T, 6, rad) under computed torque along the joint targets ``g`` (T, 6, rad), one
    target a frame, from ``g[0]`` at rest.

    Each frame t (0.0165 s), with the joints at ``q``, ``dq``, the controller asks for the acceleration
    ``w^2 (g_t - q) + 2 w (v_t - dq)``, ``w = 1 / (time_constant * frame)``, with ``v_t`` the target's joint
    speed: from its frames t - 1 and t + 1 (``knows_next``: it knows the future), or from t - 1 and t (what
    a tracking policy's ``target_velocity`` tells it). It turns that into torques by the model's inverse
    dynamics (pybullet's ``calculateInverseDynamics``: gravity and the arms' inertia) plus the actuator's
    damping ``4 dq``, and sends them as one action for the frame, ``clip(torque / 16, -1, 1)``, as the env
    takes it."""
    from mirrorlab.envs import get_agent
    from mirrorlab.envs.world import PybulletWorld

    spec = get_agent("humanoid")
    frame = spec.physics.timestep * spec.physics.frame_skip
    world = PybulletWorld(spec)
    try:
        world.set_pose(g[0])
        q_out = np.empty_like(g)
        for t in range(len(g)):
            q, dq = world.joint_state()
            ahead = g[min(t + 1, len(g) - 1)] if knows_next else g[t]
            v = (ahead - g[max(t - 1, 0)]) / ((2 if knows_next else 1) * frame)
            spec.actuator.frame(world, torque_action(world, q, dq, g[t], v, time_constant), spec.physics.frame_skip)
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


def torso_ceiling(clip: str, speed: float = 1.0, cycles: int = 2, time_constant: float = 1.0) -> dict:
    """The humanoid torso following ``clip`` at ``speed`` under :func:`computed_torque`, knowing the clip's
    next frame, from the clip's first pose at rest (a ceiling, not a policy's result); the dance's measures.

    Returns :func:`mirrorlab.dance.perform.score`'s measures (the one-frame-behind baseline's among them) and what the
    clip asks: the mean and 95th percentile of its joints' speed (rad/s) and the fraction of frames where
    one driven joint is asked past the body's free speed.
    """
    from mirrorlab.envs import get_agent

    spec = get_agent("humanoid")
    frame = spec.physics.timestep * spec.physics.frame_skip
    _, r = dance.clip_sequence(clip, "humanoid", speed, cycles)
    g = r.q.astype(np.float32).astype(np.float64)  # what the env shows: a sequence file holds float32
    q_out = computed_torque(g, time_constant)
    asked = np.abs(np.diff(g[:, r.driven], axis=0)) / frame
    free_speed = spec.actuator.scale / spec.actuator.damping
    return {"clip": clip, "speed": speed, "cycles": cycles, "time_constant_frames": time_constant,
            **dance.score(r, q_out, g),
            "clip_joint_speed": {"mean": round(float(asked.mean()), 2), "p95": round(float(np.percentile(asked, 95)), 2),
                                 "beyond_free_speed": round(float((asked > free_speed).any(1).mean()), 4),
                                 "free_speed": free_speed}}


def torso_tracking_ceiling(sequences: int = 100, sequence_set="test", time_constant: float = 1.0,
                           threshold: float = 0.1) -> dict:
    """What the torso's body allows on moving targets: :func:`computed_torque` along each of the first
    ``sequences`` random-movement sequences of ``sequence_set`` (a pool name or a file) at n = 1, reading
    only what a tracking policy reads (the target now and its last change, ``knows_next=False``), from
    each sequence's first pose at rest. Scored as Table 10 scores a policy (:mod:`mirrorlab.evaluation.tracking`:
    the pose features' distance, after the first frames): the fraction of frames under ``threshold``, the
    mean potential (m) and the lag (frames)."""
    from mirrorlab.evaluation import tracking
    from mirrorlab.envs import get_agent
    from mirrorlab.envs.sequences import sequence_pool

    spec = get_agent("humanoid")
    pool = sequence_pool(spec, sequence_set)
    agent, target = [], []
    for s in range(min(sequences, len(pool))):
        g = pool.q[s].astype(np.float64)
        q = computed_torque(g, time_constant, knows_next=False)
        agent.append(dance.features("humanoid", q, dance.body_key_points("humanoid", q)))
        target.append(dance.features("humanoid", g, dance.body_key_points("humanoid", g)))
    agent, target = np.array(agent), np.array(target)
    potential = tracking.distance(agent, target)
    return {"sequences": len(agent), "time_constant_frames": time_constant,
            "fraction_under_threshold": round(tracking.fraction_under(potential, threshold), 4),
            "mean_potential": round(tracking.mean_potential(potential), 4),
            "lag_frames": tracking.lag(agent, target)}


class CommandFollower:
    """Pepper's gain-1 command follower, a stand-in policy for :func:`mirrorlab.dance.perform.follow` (or
    :func:`mirrorlab.evaluation.tracking.evaluate_moving`): it keeps its own copy of the commanded angles (from the
    measured ones at its first frame) and sends the action that moves the command onto the target shown,

        a = clip((g - c) / (step_fraction * (high - low)), -1, 1),   c <- clip(c + reach-limited step, low, high),

    as :class:`mirrorlab.envs.actuators.IncrementalAngleActuator` executes it (units: rad, fractions).
    One follower follows one sequence: make a new one for each."""

    obs_keys = ("state", "target_state")

    def __init__(self, step_fraction: float | None = None, speed_fraction: float | None = None):
        from mirrorlab.envs import get_agent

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
    import mirrorlab.envs.pepper as pepper_env

    spec = pepper_env.PEPPER
    actuator = dataclasses.replace(spec.actuator, step_fraction=step_fraction, speed_fraction=speed_fraction)
    pepper_env.PEPPER = dataclasses.replace(spec, actuator=actuator)
    try:
        yield
    finally:
        pepper_env.PEPPER = spec
