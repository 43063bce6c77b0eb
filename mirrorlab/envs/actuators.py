"""How an action in [-1, 1]^n moves a body for one environment frame.

An actuator owns the frame: it turns the (already clipped) action into motor
commands and runs the ``frame_skip`` physics steps. The reacher and the
humanoid are torque driven; Pepper (a later chapter) moves by incremental
joint angles under position control, and gets an actuator of its own here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TorqueActuator:
    """torque = scale * action - damping * joint speed, per physics step.

    The viscous damping is applied explicitly as a joint torque because
    pybullet's own ``jointDamping`` does not act as ``b * qdot`` (measured: a
    nominal b = 1 stopped the reacher at a quarter of torque / b).
    Units: N m per unit action, N m s / rad.
    """

    scale: float
    damping: float = 0.0

    @property
    def free_speed(self) -> float:
        """rad/s: the speed at which full torque balances the damping, the most a free joint keeps up
        (``scale / damping``; without damping, none: inf)."""
        return self.scale / self.damping if self.damping else math.inf

    def frame(self, world, action: np.ndarray, frame_skip: int) -> None:
        # plain Python floats: for a handful of joints this beats numpy's per-call cost
        torque = [self.scale * float(a) for a in action]
        b = self.damping
        for _ in range(frame_skip):
            if b:
                world.set_torques([t - b * v for t, v in zip(torque, world.joint_speeds())])
            else:
                world.set_torques(torque)
            world.step_physics()


@dataclass(frozen=True)
class ArmatureActuator:
    """Joints driven like the thesis's MuJoCo reacher: A dq/dt = scale * action - b * dq.

    The thesis's model gave each hinge an armature (rotor inertia reflected to
    the joint) of A = 1 kg m^2 and damping b = 1 N m s/rad, on links of a few
    grams: each joint was, to within 0.1 %, an independent first-order system.
    Torque sets the speed it relaxes to (scale * action / b: 2.5 rad/s at full
    torque) with time constant A / b (1 s). pybullet has no armature, so this
    actuator solves that law exactly for the frame's constant torque and places
    the joints (pybullet then does the kinematics and the pictures):

        w = scale * a / b,  k = b / A,  T = frame_skip * timestep
        dq(T) = w + (dq0 - w) e^(-kT)
        q(T)  = q0 + w T + (dq0 - w) (1 - e^(-kT)) / k

    It suits bodies without gravity or contacts (the reacher); the humanoid
    uses :class:`TorqueActuator`. Units: N m per unit action, N m s/rad, kg m^2.
    """

    scale: float
    damping: float
    armature: float

    def frame(self, world, action: np.ndarray, frame_skip: int) -> None:
        T = frame_skip * world.agent.physics.timestep
        k = self.damping / self.armature
        decay = math.exp(-k * T)
        q, dq = world.joint_state()
        w = self.scale * np.asarray(action, dtype=np.float64) / self.damping
        world.set_pose(q + w * T + (dq - w) * (1.0 - decay) / k, w + (dq - w) * decay)


@dataclass(frozen=True)
class IncrementalAngleActuator:
    """The thesis's Pepper actions (Table 2): a joint-angle change at a fraction of max speed.

    Each frame, joint i's command moves by the increment

        delta_i = step_fraction * (high_i - low_i) * a_i     (5 % of its range at |a| = 1)

    executed under position control at ``speed_fraction`` (10 %) of its max
    speed ``max_speeds[i]``, and clipped to the joint's limits. This is what
    the thesis sent the robot: ``ALMotion.changeAngles(names, delta, 0.1)``,
    then a 0.05 s sleep (one frame).

    The increment is added to the last *commanded* angle (the world's
    ``commanded_angles``), not to the measured one: repeated small actions
    then add up exactly, whatever the joints' tracking error or sensor noise,
    as NAOqi adds ``changeAngles`` to its command. And as NAOqi's
    interpolator, which moves the command at ``speed_fraction`` of max speed
    and replaces it at the next call, the command travels at most
    ``speed_fraction * max_speed * frame time`` per frame: the part of a large
    delta that one frame cannot execute is dropped, not banked. Banking it
    (command = last command + delta, however far ahead of the joint) would
    hide a growing lead from the state the policy sees (angles and speeds),
    and the arm would keep moving for many frames after the action stopped.
    Units: fractions (1), rad/s.
    """

    max_speeds: tuple[float, ...]
    """rad/s per joint, in the agent's joint order (the model's velocity limits)"""
    step_fraction: float = 0.05
    speed_fraction: float = 0.1

    def frame(self, world, action: np.ndarray, frame_skip: int) -> None:
        ranges = world.agent.ranges
        low, high = ranges[:, 0], ranges[:, 1]
        delta = self.step_fraction * (high - low) * np.asarray(action, dtype=np.float64)
        reach = self.speed_fraction * np.asarray(self.max_speeds) * (frame_skip * world.agent.physics.timestep)
        command = np.clip(world.commanded_angles() + np.clip(delta, -reach, reach), low, high)
        world.set_position_targets(command, self.speed_fraction)
        for _ in range(frame_skip):
            world.step_physics()
