"""The action mean that is zero at the target: a(s, g) = mu(s, g) - mu(s, g := the pose of s).

An agent whose zero action holds its pose (Pepper's incremental angles) should not move once it
is where the target is. A network's mean need not be zero there: Pepper's misses sat still at a
fixed point 0.03-0.1 rad off their targets, where the mean crossed zero (docs/experiments.md,
"Pepper's misses and the mean zero at the target"). This policy subtracts the mean the network gives
when its target is where the agent already is (target state := the pose part of its state, target
image := its own image), so the action is exactly zero at the target, whatever the network's bias. Two passes through the same network: no parameter is
added, and Table 5's counts stay exact.
"""
from __future__ import annotations

import copy

import torch

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.learning.ppo import Policy


def pose_part(obs: dict[str, torch.Tensor]) -> torch.Tensor:
    """The pose features of the state, (B, F): its first F numbers, F the target state's size (key
    points in metres, or joint angles in radians: the state starts with the same features as the target)."""
    return obs["state"][..., : obs["target_state"].shape[-1]]


def at_target(obs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """``obs`` as it would be were the target where the agent already is: the target state replaced by
    :func:`pose_part`, the target image by the agent's own image."""
    still = {k: v for k, v in obs.items() if k != "target_id"}  # the target images differ now
    if "target_state" in obs:
        still["target_state"] = pose_part(obs)
    if "target_image" in obs:
        still["target_image"] = obs["image"]
    return still


class ZeroAtTargetPolicy(Policy):
    """A :class:`mirrorlab.learning.ppo.Policy` whose action mean is zero at the target (see the module docstring)."""

    def __init__(self, net, *args, **kwargs):
        self.check(net)
        super().__init__(net, *args, **kwargs)

    @staticmethod
    def check(net) -> None:
        """One-line error unless ``net`` reads a target beside its own state or image."""
        if not ({"state", "target_state"} <= set(net.obs_keys) or {"image", "target_image"} <= set(net.obs_keys)):
            raise MirrorlabError(f"zero_at_target needs a network that reads a target beside its own state or "
                                 f"image; this one reads {', '.join(net.obs_keys)}")

    def forward(self, obs: dict[str, torch.Tensor], **kwargs):
        """(action mean (B, A) made zero at the target, value (B,), ...)."""
        out = super().forward(obs, **kwargs)
        still_mean = super().forward(at_target(obs))[0]
        return (out[0] - still_mean, *out[1:])


def with_zero_at_target(policy: Policy) -> ZeroAtTargetPolicy:
    """``policy`` acting with its mean made zero at the target: the same network, statistics and action
    spread (shared, not copied), so a policy trained without the switch can be tried with it."""
    if isinstance(policy, ZeroAtTargetPolicy):
        return policy
    ZeroAtTargetPolicy.check(policy.net)
    switched = copy.copy(policy)  # a shallow copy: its modules are the same objects
    switched.__class__ = ZeroAtTargetPolicy
    return switched
