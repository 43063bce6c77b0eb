"""How an action in [-1, 1]^n moves a body for one environment frame.

An actuator owns the frame: it turns the (already clipped) action into motor
commands and runs the ``frame_skip`` physics steps. The reacher and the
humanoid are torque driven; Pepper (a later chapter) moves by incremental
joint angles under position control, and gets an actuator of its own here.
"""
from __future__ import annotations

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
