"""Leading a moving target: the policy acts on where the target will be, ``frames`` frames ahead.

A tracker that closes the gap to what it sees follows a moving target a few frames behind: at each frame
it sees where the target *is*, and its own inertia (the reacher's and the humanoid's joints are driven by
torques) takes frames to turn a wish into a place. A controller's classic fix is feedforward: aim at the
target extrapolated along its velocity,

    g_led = g + k * v,

with ``g`` the target state, ``v`` the ``target_velocity`` input (per frame, :class:`mirrorlab.envs.moving.
TargetMotion`) and ``k`` the lead in frames. Nothing is trained: the same network acts on a target
``k`` frames ahead, so a still target (``v = 0``) is unchanged and the still-pose counts stay what they
were. ``k`` is chosen on the validation sequences (docs/decisions.md, "Tracking").
"""
from __future__ import annotations

import torch
from torch import nn

from mirrorlab.core.errors import MirrorlabError


class Lead(nn.Module):
    """``policy`` acting on its target led ``frames`` frames along the target's velocity (see the module
    docstring). Acts, and can be evaluated, like the policy it wraps (which it shares, not copies)."""

    def __init__(self, policy: nn.Module, frames: float):
        super().__init__()
        keys = set(policy.obs_keys)
        if not {"target_state", "target_velocity"} <= keys:
            raise MirrorlabError(f"--lead needs a tracking policy, one that reads target_state and target_velocity; "
                                 f"this one reads {', '.join(policy.obs_keys)}")
        if not frames >= 0:
            raise MirrorlabError(f"--lead {frames}: give the frames to lead the target by, 0 or more")
        self.policy, self.frames, self.obs_keys = policy, float(frames), policy.obs_keys

    def led(self, obs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """``obs`` with ``target_state`` (B, F) moved ``frames`` frames along ``target_velocity`` (B, F)."""
        return {**obs, "target_state": obs["target_state"] + self.frames * obs["target_velocity"]}

    def forward(self, obs: dict[str, torch.Tensor], **kwargs):
        return self.policy(self.led(obs), **kwargs)

    @torch.no_grad()
    def act(self, obs: dict[str, torch.Tensor], deterministic: bool = True) -> torch.Tensor:
        return self.policy.act(self.led(obs), deterministic)

