"""A run's policy, built from its settings.

:func:`build_policy` puts together what a run's settings ask for: the approach's network
(:func:`mirrorlab.learning.networks.make_network`), the action distribution and observation statistics
(:class:`mirrorlab.learning.ppo.Policy`), the auxiliary read-out (:mod:`mirrorlab.learning.auxiliary`) and the mean
that is zero at the target (:mod:`mirrorlab.learning.zero_at_target`). :func:`mirrorlab.learning.loaders.load_policy`
rebuilds the same from a ``train`` checkpoint, whose ``"ppo"`` entry records the settings.
"""
from __future__ import annotations

import numpy as np

from mirrorlab.learning.auxiliary import HEAD, make_readout, wants_readout
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.learning.networks import make_network
from mirrorlab.learning.ppo import Policy
from mirrorlab.learning.settings import Settings
from mirrorlab.learning.zero_at_target import ZeroAtTargetPolicy


def build_policy(approach: str, obs_space, action_space, settings: Settings) -> Policy:
    """The approach's network wrapped with the action distribution of ``settings``."""
    ppo, network = settings.ppo, settings.network
    net = make_network(approach, obs_space, action_space, hidden=network.hidden,
                       separate_critic=network.separate_critic, ortho_init=network.ortho_init)
    norm_shapes = None
    if ppo.obs_norm:
        norm_shapes = {k: obs_space[k].shape for k in net.obs_keys if obs_space[k].dtype != np.uint8}
    heads = {}
    if wants_readout(net, settings.extensions.aux_target_coef):
        heads[HEAD] = make_readout(net, obs_space["state"].shape[0] - action_space.shape[0])  # the target's size
    cls = ZeroAtTargetPolicy if settings.extensions.zero_at_target else Policy
    return cls(net, action_space.shape[0], ppo.std_start, ppo.learned_std, norm_shapes, heads)


def load_weights(policy: Policy, ckpt: dict, path) -> None:
    """Put a ``train`` checkpoint's weights into ``policy``; a mismatch is a one-line error."""
    try:
        policy.load_state_dict(ckpt["policy"])
    except RuntimeError as e:
        raise MirrorlabError(f"checkpoint {path} does not fit the {ckpt['approach']} network "
                             f"({str(e).splitlines()[0][:100]}): use one trained with the same network settings") from None
