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


CRITIC_PARTS = ("net.critic_trunk.", "net.value.")
"""the names the critic's weights start with in a policy's ``state_dict``: what acting never reads"""
EVALUATION_ONLY = "evaluation_only"
"""the checkpoint entry that marks one shipped without its critic (:func:`evaluation_only`)"""


def evaluation_only(ckpt: dict) -> dict:
    """``ckpt`` without the critic's weights: what evaluating a policy reads, and a third less to download.
    The other training seeds ship so (``data/seed<N>/``, read by ``reproduce --seeds``); seed 0 keeps its critic,
    since chapters and tests fine-tune and graft from it, unless its recipe is ``evaluation_only``."""
    policy = {k: v for k, v in ckpt["policy"].items() if not k.startswith(CRITIC_PARTS)}
    return {**ckpt, "policy": policy, EVALUATION_ONLY: True}


def refuse_evaluation_only(ckpt: dict, path) -> None:
    """A one-line error if ``ckpt`` has no critic: training on from it would start with a random one."""
    if ckpt.get(EVALUATION_ONLY):
        raise MirrorlabError(f"checkpoint {path} ships without its critic, for evaluation only: train on from a run "
                             f"folder under runs/ (reproduce --retrain remakes it) or from seed 0's data/<recipe>/")


def load_weights(policy: Policy, ckpt: dict, path) -> None:
    """Put a ``train`` checkpoint's weights into ``policy``; a mismatch is a one-line error. An
    :func:`evaluation_only` checkpoint leaves the critic as built: acting does not read it."""
    try:
        missing, unexpected = policy.load_state_dict(ckpt["policy"], strict=not ckpt.get(EVALUATION_ONLY))
        if unexpected or any(not k.startswith(CRITIC_PARTS) for k in missing):
            raise RuntimeError(f"missing keys {missing[:3]}, unexpected keys {unexpected[:3]}")
    except RuntimeError as e:
        raise MirrorlabError(f"checkpoint {path} does not fit the {ckpt['approach']} network "
                             f"({str(e).splitlines()[0][:100]}): use one trained with the same network settings") from None
