"""The auxiliary target read-out: teaching a combined network's convolutions to see the target.

The combined network (Figure 16) is not told the target state: it must read it from the target
image, which the reward alone teaches slowly. The mirror knows the pose it shows, so training can
add a self-supervised loss (no label from outside): a linear read-out of the pixel features,
``R f + r ~ target state``, trained by

    L_aux = mean ||R f(images) + r - target state||^2   (metres^2 for key points),

weighted by ``aux_target_coef`` beside PPO's loss. The read-out is not part of the network (Table 5's
counts stay exact) and is never used to act; it is saved with the policy (``aux_head``) so that a
run resumes with it, and a graft (:func:`mirrorlab.training.graft.graft_readout`) starts from it.
"""
from __future__ import annotations

import torch
from torch import nn

from mirrorlab.learning.networks import PixelPolicyNet

HEAD = "aux_head"
"""the read-out's name in the policy (and its checkpoint's keys)"""


def wants_readout(net, coef: float) -> bool:
    """Whether a run with weight ``coef`` gives ``net`` the read-out: a pixel network that does not read
    the target state (only those must learn to see it)."""
    return coef > 0 and isinstance(net, PixelPolicyNet) and not net.use_target_state


def make_readout(net, target_dim: int) -> nn.Linear:
    """The read-out, pixel features (B, pixel_dim) -> target state (B, target_dim)."""
    return nn.Linear(net.pixel_dim, target_dim)


class AuxTargetLoss:
    """PPO's extra loss term (:class:`mirrorlab.learning.ppo.Loss`): the read-out's mean squared error."""

    name = "aux_loss"
    keys = ("target_state",)
    features = True

    def __init__(self, head: nn.Linear, coef: float):
        self.head, self.coef = head, float(coef)

    def __call__(self, obs: dict[str, torch.Tensor], mean: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        return ((self.head(features) - obs["target_state"]) ** 2).mean()
