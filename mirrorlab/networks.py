"""The policy networks (thesis section 3.5, Table 5).

Every network maps a dict of observation tensors to ``(action mean, value)``
and says which observation keys it reads (``obs_keys``), so that the
environment renders only what the network looks at.

This module holds the coordination network of the modular approach. The
understanding CNN and the semi-modular and combined networks join
``APPROACHES`` when they are built (chapter 10).
"""
from __future__ import annotations

import math

import gymnasium as gym
import torch
from torch import nn

from mirrorlab.errors import MirrorlabError, unknown_name


def mlp(in_dim: int, hidden: int, layers: int = 2) -> nn.Sequential:
    """``layers`` fully connected layers of width ``hidden`` with tanh."""
    mods, d = [], in_dim
    for _ in range(layers):
        mods += [nn.Linear(d, hidden), nn.Tanh()]
        d = hidden
    return nn.Sequential(*mods)


def orthogonal_init(module: nn.Module, gain: float) -> None:
    """Orthogonal weights with ``gain``, zero biases (PPO implementation detail 2)."""
    for m in module.modules():
        if isinstance(m, nn.Linear):
            nn.init.orthogonal_(m.weight, gain)
            nn.init.zeros_(m.bias)


class CoordinationNet(nn.Module):
    """The modular approach's coordination network (Figure 14).

    cat(state, target_state) -> Linear(hidden) tanh -> Linear(hidden) tanh,
    then a linear action-mean head and a linear value head.

    Input: ``obs["state"]`` (B, state_dim), ``obs["target_state"]`` (B, target_dim).
    Output: action mean (B, action_dim), value (B,).

    With ``hidden=256`` and one shared trunk it has exactly the parameter
    counts of Table 5 (reacher 69,379; humanoid 75,527; Pepper 78,605).
    ``separate_critic=True`` gives the value head a trunk of its own (the
    usual choice of modern PPO code), doubling the hidden layers.
    """

    obs_keys = ("state", "target_state")

    def __init__(self, state_dim: int, target_dim: int, action_dim: int, hidden: int = 256,
                 separate_critic: bool = False, ortho_init: bool = False):
        super().__init__()
        in_dim = state_dim + target_dim
        self.trunk = mlp(in_dim, hidden)
        self.critic_trunk = mlp(in_dim, hidden) if separate_critic else None
        self.mean = nn.Linear(hidden, action_dim)
        self.value = nn.Linear(hidden, 1)
        if ortho_init:
            orthogonal_init(self, math.sqrt(2))
            orthogonal_init(self.mean, 0.01)  # start with near-zero actions
            orthogonal_init(self.value, 1.0)

    def forward(self, obs: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        x = torch.cat([obs["state"], obs["target_state"]], dim=-1)
        h = self.trunk(x)
        hv = h if self.critic_trunk is None else self.critic_trunk(x)
        return self.mean(h), self.value(hv).squeeze(-1)


APPROACHES = {"modular": CoordinationNet}
"""approach name -> network class"""


def make_network(approach: str, obs_space: gym.spaces.Dict, action_space: gym.spaces.Box,
                 **kwargs) -> nn.Module:
    """Build the network of ``approach`` for an environment's spaces."""
    if approach not in APPROACHES:
        raise unknown_name("approach", approach, APPROACHES)
    cls = APPROACHES[approach]
    missing = [k for k in cls.obs_keys if k not in obs_space.spaces]
    if missing:
        raise MirrorlabError(f"approach {approach!r} needs observation keys {missing}: create the env with obs_keys={cls.obs_keys}")
    if approach == "modular":
        return cls(obs_space["state"].shape[0], obs_space["target_state"].shape[0],
                   action_space.shape[0], **kwargs)
    raise AssertionError(approach)


def count_parameters(module: nn.Module) -> int:
    """Number of trainable parameters (Table 5 counts these)."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)
