"""Start a semi-modular policy as a trained modular one (``train --set init_policy=MODULAR.pt``).

The semi-modular network (Figure 15) reads everything the modular one
(Figure 14) reads, the state and the target state, and the two pictures
besides. Its first layer is ``Linear(pixel_dim + state_dim + target_dim, hidden)``
on ``cat(pixel features, state, target state)``; the modular network's is
``Linear(state_dim + target_dim, hidden)`` on ``cat(state, target state)``.
Copy the modular layer into the state and target-state columns, set the pixel
columns to zero, copy every later layer, the action spread and the observation
statistics, and the semi-modular network computes exactly the modular one's
function, whatever its convolutions compute: a function-preserving growth of
the network (Net2Net, Chen et al. 2016). Training then starts from the
modular policy's skill, and PPO decides how much the pictures add; the
gradient reaches the pixel columns at once (it is the hidden layer's error
times the pixel features, not zero), and the convolutions as soon as those
columns are.

No parameter is added or removed: the network is Table 5's semi-modular one.
"""
from __future__ import annotations

import torch

from mirrorlab.errors import MirrorlabError


def graft_coordination(policy, ckpt: dict, path) -> None:
    """Make ``policy`` (a semi-modular :class:`mirrorlab.ppo.Policy`) act as the modular
    checkpoint ``ckpt`` (loaded from ``path``); see the module docstring.

    Shapes: the modular first layers are (hidden, state_dim + target_dim); the
    semi-modular ones (hidden, pixel_dim + state_dim + target_dim), the pixel
    columns first. A modular run trained with other network settings (hidden
    width, a separate critic, learned spread, observation statistics) does not
    fit: a one-line error names the setting.
    """
    theirs = ckpt["policy"]
    ours = policy.state_dict()
    pixel_dim = policy.net.pixel_dim
    ours_only = {k for k in ours if k.startswith("net.pixels.") or k.startswith("aux_head.")}
    missing = sorted(set(ours) - ours_only - set(theirs))
    extra = sorted(set(theirs) - set(ours))
    if missing or extra:
        names = ", ".join((missing + extra)[:3])
        raise MirrorlabError(f"init_policy {path} is a modular policy with other network settings ({names}): "
                             f"start from one trained with this run's hidden, separate_critic, learned_std and "
                             f"obs_norm")
    grown = {}
    for key, value in theirs.items():
        target = ours[key]
        if key.endswith(".0.weight") and target.shape != value.shape:  # a trunk's first layer
            if target.shape != (value.shape[0], pixel_dim + value.shape[1]):
                raise MirrorlabError(f"init_policy {path}: its {key} is {tuple(value.shape)}, this network's "
                                     f"{tuple(target.shape)}: start from a modular run of the same agent and hidden")
            value = torch.cat([torch.zeros(value.shape[0], pixel_dim, dtype=value.dtype), value], dim=1)
        elif target.shape != value.shape:
            raise MirrorlabError(f"init_policy {path}: its {key} is {tuple(value.shape)}, this network's "
                                 f"{tuple(target.shape)}: start from a modular run of the same agent and hidden")
        grown[key] = value
    policy.load_state_dict({**ours, **grown})
