"""Kickstarting (Schmitt et al. 2018): a teacher policy's action means as an extra loss.

A student learns beside PPO's loss to act as a teacher would on the states the student visits
itself (as in DAgger):

    L = L_PPO + teacher_coef * mean ||mu_student(s) - mu_teacher(s)||^2   (actions in [-1, 1] units).

The teacher is mirrorlab's own: a policy trained in the mirror, or the agent's own controller, built from its
model (:class:`ControllerTeacher`); no human label. It may read what the student cannot (the true target state,
or the body's joint angles): the training envs then observe that too, and acting never reads it. Its uses: a
modular teacher for the pixel networks, which must otherwise learn to see their target from the reward alone;
the agent's controller (``teacher=computed-torque``) for the humanoid's key-point student and for every tracker
(learning by cheating); and a policy trained on joint angles for a key-point student
(:class:`JointSpaceTeacher`).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch

from mirrorlab import envs as mirror_envs
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.learning.networks import NETWORKS, PixelPolicyNet
from mirrorlab.learning.loaders import load_policy
from mirrorlab.learning.ppo import Policy
from mirrorlab.control.ceiling import torque_action
from mirrorlab.envs.humanoid_body import humanoid_body
from mirrorlab.envs.world import PybulletWorld


class JointSpaceTeacher(torch.nn.Module):
    """A teacher trained with ``features="joint_angles"`` (its state: joint angles and
    speeds; its target: the target's joint angles), teaching a student whose state is
    made of key points. It reads the student env's privileged keys
    (:data:`mirrorlab.envs.mirror.PRIVILEGED_KEYS`), which hold exactly those numbers.

    Learning by cheating (Chen et al. 2019): the teacher sees what the body knows
    about itself and what the mirror knows about the target; the student learns to act
    the same from what it will have at test time.
    """

    obs_keys = ("joint_state", "target_joints")

    def __init__(self, policy: Policy):
        super().__init__()
        self.policy = policy

    def forward(self, obs: dict[str, torch.Tensor], **kwargs):
        out = self.policy({"state": obs["joint_state"], "target_state": obs["target_joints"]}, **kwargs)
        # the action the teacher takes, as the env clips it: far from its target the joint-space teacher's
        # means are bang-bang torques up to 5 units that the env executes as 1, and an MSE on the raw
        # values (measured: teacher losses of 0.2-2.9, not falling) would pull the student towards numbers
        # that mean nothing more than full torque
        return (out[0].clamp(-1.0, 1.0), *out[1:])


COMPUTED_TORQUE = "computed-torque"
"""the ``teacher`` setting's name for the agent's own :class:`ControllerTeacher` (every other value is a checkpoint)"""


class ControllerTeacher(torch.nn.Module):
    """An agent's own controller as a teacher (``teacher=computed-torque``): no network, nothing trained; it reads
    the privileged keys, the body's joint angles and speeds and the target's joint angles. A subclass gives
    :meth:`action`; its value output is zero, since only action means are taught.

    ``lead`` (frames): aim at the target led along its joint velocity, ``g + lead * v``, which reads the
    privileged ``target_joint_velocity`` too (rad per frame); 0 aims at the target shown. A controller that
    lands on the target when the frame ends is one frame behind on a path that moves every frame; led by one
    frame it is at the path's next point, what :func:`mirrorlab.control.ceiling.computed_torque` does.

    Input: ``joint_state`` (B, 2n: angles, rad, then speeds, rad/s), ``target_joints`` (B, n, rad),
    ``target_joint_velocity`` (B, n, rad per frame; with a lead).
    Output: action means (B, n) in [-1, 1], value (B,) zeros."""

    obs_keys = ("joint_state", "target_joints")
    lead = 0.0

    def led(self, lead: float) -> "ControllerTeacher":
        """This teacher aiming ``lead`` frames ahead (see the class docstring); returns itself."""
        self.lead = float(lead)
        if self.lead:
            self.obs_keys = (*type(self).obs_keys, "target_joint_velocity")
        return self

    def action(self, q: torch.Tensor, dq: torch.Tensor, g: torch.Tensor) -> torch.Tensor:
        """The action (B, n) at joint angles ``q``, speeds ``dq`` and target ``g`` (B, n each, float64)."""
        raise NotImplementedError

    def forward(self, obs: dict[str, torch.Tensor], **kwargs):
        target = obs["target_joints"]
        state = obs["joint_state"].detach().double()
        n = target.shape[1]
        g = target.detach().double()
        if self.lead:
            g = g + self.lead * obs["target_joint_velocity"].detach().double()
        mean = self.action(state[:, :n], state[:, n:], g).clamp(-1.0, 1.0)
        mean = mean.to(dtype=target.dtype, device=target.device)
        return mean, torch.zeros(len(mean), dtype=mean.dtype, device=mean.device)


class ComputedTorqueTeacher(ControllerTeacher):
    """The humanoid torso's computed-torque controller as a teacher (``--set teacher=computed-torque``): the
    action that brings the joints onto the target's joint angles within about a frame, by the model's
    inverse dynamics (:func:`mirrorlab.control.ceiling.torque_action`, no target speed: it reads the one frame).
    On the torso's random movement at a new pose every frame it is under the threshold on every frame
    (docs/moving.md); no network, nothing trained, the mirror's knowledge of the target and the body's of
    itself (the privileged keys). Its value output is zero: only action means are taught.

    Input: ``joint_state`` (B, 12: joint angles, rad, then speeds, rad/s), ``target_joints`` (B, 6, rad).
    Output: action means (B, 6) in [-1, 1], value (B,) zeros."""

    def __init__(self, time_constant: float = 1.0, body: str = "thesis"):
        super().__init__()
        # the body's own model and motors: the dance's torso (64 N m) asks a quarter of the thesis's action
        # for the same torque
        self.world, self.time_constant = PybulletWorld(humanoid_body(body)), float(time_constant)
        # PPO asks for the same rollout frames once per epoch; the controller is a pure function of a frame,
        # and one inverse-dynamics call (~17 us) costs more than looking a frame up, so each frame's action is
        # kept until the memo holds a few rollouts' worth
        self._memo: dict[bytes, np.ndarray] = {}

    MEMO_FRAMES = 16_384
    """frames whose actions are kept (the tuned preset's rollout is 2,048)"""

    def action(self, q: torch.Tensor, dq: torch.Tensor, g: torch.Tensor) -> torch.Tensor:
        q, dq, g = (x.cpu().numpy() for x in (q, dq, g))
        action = np.empty_like(g)
        for i in range(len(g)):
            key = q[i].tobytes() + dq[i].tobytes() + g[i].tobytes()
            if key not in self._memo:
                if len(self._memo) >= self.MEMO_FRAMES:
                    self._memo.clear()
                self._memo[key] = torque_action(self.world, q[i], dq[i], g[i], 0.0, self.time_constant)
            action[i] = self._memo[key]
        return torch.from_numpy(action)


class ArmatureTeacher(ControllerTeacher):
    """The reacher's controller as a teacher (``teacher=computed-torque`` on the reacher), its counterpart of
    :class:`ComputedTorqueTeacher`: each joint is an exact first-order system
    (:class:`mirrorlab.envs.actuators.ArmatureActuator`: speed ``w`` approached at rate ``k`` = damping /
    armature), so the action that puts a joint on the target's angle at the frame's end solves
    ``q + w T + (dq - w)(1 - e^(-kT)) / k = g`` for ``w``, clipped to [-1, 1]; the angle gap is taken the
    shorter way round. No network, nothing trained.

    Input: ``joint_state`` (B, 4: angles, rad, then speeds, rad/s), ``target_joints`` (B, 2, rad).
    Output: action means (B, 2) in [-1, 1], value (B,) zeros."""

    def __init__(self):
        super().__init__()
        spec = mirror_envs.get_agent("reacher")
        act = spec.actuator
        self.T = spec.physics.frame_skip * spec.physics.timestep  # s, one frame
        k = act.damping / act.armature
        self.c = (1.0 - math.exp(-k * self.T)) / k  # s: how much of the speed change a frame moves the angle
        self.gain = act.damping / act.scale  # action units per rad/s of the speed it drives towards

    def action(self, q: torch.Tensor, dq: torch.Tensor, g: torch.Tensor) -> torch.Tensor:
        gap = torch.remainder(g - q + math.pi, 2 * math.pi) - math.pi
        w = (gap - dq * self.c) / (self.T - self.c)  # rad/s: the speed to drive towards
        return w * self.gain


class ProportionalTeacher(ControllerTeacher):
    """Pepper's controller as a teacher (``teacher=computed-torque`` on Pepper), its counterpart of
    :class:`ComputedTorqueTeacher`: Pepper's joints are position-controlled, at a commanded angle within the
    frame when the step is within reach, so the action that closes the whole gap in one frame is the gain-1
    proportional one, ``a = clip((g - q) / (step_fraction * (high - low)), -1, 1)``
    (:class:`mirrorlab.envs.actuators.IncrementalAngleActuator`). No network, nothing trained.

    Input: ``joint_state`` (B, 24: angles, rad, then speeds, rad/s), ``target_joints`` (B, 12, rad).
    Output: action means (B, 12) in [-1, 1], value (B,) zeros."""

    def __init__(self):
        super().__init__()
        spec = mirror_envs.get_agent("pepper")
        ranges = torch.as_tensor(spec.ranges, dtype=torch.float64)
        self.register_buffer("step", spec.actuator.step_fraction * (ranges[:, 1] - ranges[:, 0]))  # rad at |a| = 1

    def action(self, q: torch.Tensor, dq: torch.Tensor, g: torch.Tensor) -> torch.Tensor:
        return (g - q) / self.step


def env_features(env: str, env_kwargs: dict) -> str:
    """What a run's state is made of: its ``features`` override, else the agent's own."""
    return env_kwargs.get("features") or mirror_envs.get_agent(env).features


def load_teacher(path: str | Path, env: str, features: str | None = None, body: str | None = None,
                 lead: float = 0.0) -> torch.nn.Module:
    """The teacher of the ``teacher`` setting: a state-only policy trained on ``env``, on the
    student's features (a plain :class:`Policy`) or, for a key-point student, on joint angles
    (wrapped in :class:`JointSpaceTeacher`); or, named :data:`COMPUTED_TORQUE`, the torso's
    :class:`ComputedTorqueTeacher` (for the run's ``body``: the thesis's torso, or the dance's), the reacher's
    :class:`ArmatureTeacher` or Pepper's :class:`ProportionalTeacher`, aiming ``lead`` frames ahead
    (:meth:`ControllerTeacher.led`). Frozen, in eval mode."""
    if str(path) == COMPUTED_TORQUE:
        controllers = {"reacher": ArmatureTeacher, "humanoid": ComputedTorqueTeacher, "pepper": ProportionalTeacher}
        if env not in controllers:
            raise MirrorlabError(f"teacher {COMPUTED_TORQUE} is the reacher's, the torso's or Pepper's controller, "
                                 f"not {env}'s: give a checkpoint of a {env} run")
        controller = ComputedTorqueTeacher(body=body or "thesis") if env == "humanoid" else controllers[env]()
        return controller.led(lead).eval()
    teacher, ckpt = load_policy(path, {"env": env})
    if issubclass(NETWORKS[ckpt["approach"]], PixelPolicyNet):
        raise MirrorlabError(f"teacher {path} is a {ckpt['approach']} policy: a teacher must read states, not "
                             f"images; pass a modular run's checkpoint")
    for p in teacher.parameters():
        p.requires_grad_(False)
    theirs, ours = env_features(env, ckpt["env_kwargs"]), env_features(env, {"features": features})
    if theirs == ours:
        return teacher
    if theirs == "joint_angles":
        return JointSpaceTeacher(teacher)
    raise MirrorlabError(f"teacher {path} acts on {theirs} and this run on {ours}: a teacher must use this run's "
                         f"features or joint angles")


class TeacherLoss:
    """PPO's extra loss term (:class:`mirrorlab.learning.ppo.Loss`): the distance to the teacher's action means."""

    name = "teacher_loss"
    features = False

    def __init__(self, teacher: torch.nn.Module, coef: float, device: str | torch.device = "cpu",
                 still_only: bool = False):
        self.teacher, self.coef = teacher.to(device).eval(), float(coef)
        self.still_only = bool(still_only)
        # still_only reads the target's velocity, which the rollout stores for a tracking network
        self.keys = tuple(teacher.obs_keys) + (("target_velocity",) if still_only else ())

    def __call__(self, obs: dict[str, torch.Tensor], mean: torch.Tensor, features=None) -> torch.Tensor:
        """The mean over the batch's frames (B,) of ||mu_student - mu_teacher||^2 / A; with ``still_only``
        a frame whose target moves counts as zero (the weight of a still frame is the same either way)."""
        with torch.no_grad():
            teacher_mean, _ = self.teacher(obs)
        per_frame = ((mean - teacher_mean) ** 2).mean(-1)
        if self.still_only:
            per_frame = per_frame * (obs["target_velocity"] == 0).all(-1)
        return per_frame.mean()
