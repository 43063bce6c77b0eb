"""Loading what mirrorlab's commands save: policies, understanding networks and pixel readers.

Each loader reads a checkpoint (:func:`mirrorlab.core.checkpoint.load_checkpoint`: ``weights_only``,
checked), rebuilds the network it records and returns (network on the CPU in eval mode,
checkpoint); a file of the wrong kind or shape is a one-line error that says which file to give.
"""
from __future__ import annotations

from pathlib import Path

from mirrorlab import envs as mirror_envs
from mirrorlab.core.checkpoint import load_checkpoint
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.learning.networks import NETWORKS
from mirrorlab.learning.policies import build_policy, load_weights
from mirrorlab.learning.ppo import Policy
from mirrorlab.learning.settings import Settings
from mirrorlab.learning.understanding import KIND, KINDS, PixelReader, UnderstandingNet


def load_policy(path: str | Path, expect: dict | None = None) -> tuple[Policy, dict]:
    """(policy, checkpoint) from a ``train`` checkpoint file, ready to act on the CPU."""
    ckpt = load_checkpoint(path, expect)
    if ckpt.get("kind", "policy") != "policy":
        raise MirrorlabError(f"checkpoint {path} is an {ckpt['kind']} network, not a policy: pass a `train` run's "
                             f"best.pt (use it with evaluate --understanding)")
    settings = Settings.from_flat(ckpt["ppo"])
    env = mirror_envs.make(ckpt["env"], obs_keys=NETWORKS[ckpt["approach"]].obs_keys, **ckpt["env_kwargs"])
    try:
        policy = build_policy(ckpt["approach"], env.observation_space, env.action_space, settings)
    finally:
        env.close()
    load_weights(policy, ckpt, path)
    policy.eval()
    return policy, ckpt


def load_understanding(path: str | Path, env: str | None = None, image_size: int | None = None) -> tuple[UnderstandingNet, dict]:
    """(network on the CPU in eval mode, checkpoint) from an ``understand`` checkpoint."""
    ckpt = load_checkpoint(path)
    if ckpt.get("kind") != KIND:
        raise MirrorlabError(f"checkpoint {path} is a {ckpt.get('approach', 'policy')} policy, not an understanding "
                             f"network: pass the best.pt of an `understand` run")
    if env is not None and ckpt["env"] != env:
        raise MirrorlabError(f"understanding network {path} was trained on {ckpt['env']!r}, not {env!r}")
    if image_size is not None and ckpt["image_size"] != image_size:
        raise MirrorlabError(f"understanding network {path} reads {ckpt['image_size']}-pixel images, "
                             f"the env makes {image_size}: use a network trained at that size")
    net = UnderstandingNet(ckpt["feature_dim"], ckpt["image_size"])
    net.load_state_dict(ckpt["network"])
    net.eval()
    return net, ckpt


def load_pixel_reader(path: str | Path, env: str, image_size: int, maps) -> tuple[PixelReader, dict]:
    """(pixel reader, checkpoint) from an ``understand --network pixels`` run, checked against the policy's
    env, image size and convolution maps."""
    ckpt = load_checkpoint(path)
    if ckpt.get("kind") != KINDS["pixels"]:
        raise MirrorlabError(f"init_pixels {path} is not a pixel reader (kind {ckpt.get('kind', 'policy')!r}): "
                             f"make one with `python -m mirrorlab understand --network pixels`")
    if ckpt["env"] != env or ckpt["image_size"] != image_size or tuple(ckpt["maps"]) != tuple(maps):
        raise MirrorlabError(f"init_pixels {path} reads {ckpt['env']} at {ckpt['image_size']} pixels with maps "
                             f"{tuple(ckpt['maps'])}; this policy needs {env} at {image_size} with {tuple(maps)}")
    net = PixelReader(ckpt["feature_dim"], ckpt["image_size"], ckpt["maps"], reads=ckpt.get("reads", "both"))
    net.load_state_dict(ckpt["network"])
    return net.eval(), ckpt
