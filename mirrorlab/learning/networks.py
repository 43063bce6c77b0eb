"""The policy networks (thesis section 3.5, Table 5).

Every network maps a dict of observation tensors to ``(action mean, value)``
and says which observation keys it reads (``obs_keys``), so that the
environment renders only what the network looks at.

- modular: :class:`CoordinationNet` on (state, target state);
- semi-modular: :class:`PixelPolicyNet` on (image, target image, state, target state);
- combined: :class:`PixelPolicyNet` on (image, target image, state): only what
  is known at test time;
- tracking (mirrorlab's, for moving targets): :class:`TrackingNet`, the modular
  network that also reads the target's velocity; tracking-history: :class:`HistoryTrackingNet`,
  which reads the target's last states as well; tracking-residual: :class:`ResidualTrackingNet`, the
  still-target policy frozen plus a correction that is zero on a still target.

The understanding CNN is in ``understanding.py``.
"""
from __future__ import annotations

import math

import gymnasium as gym
import torch
from torch import nn
from torch.nn import functional as F

from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.envs.moving import HISTORY_FRAMES
from mirrorlab.learning import plain_regions
from mirrorlab.learning.understanding import conv_precision, conv_stack, flat_size, run_convs, to_float_image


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
                 separate_critic: bool = False, ortho_init: bool = False, extra_dim: int = 0):
        super().__init__()
        in_dim = state_dim + target_dim + extra_dim  # extra_dim: the inputs a subclass reads besides
        self.trunk = mlp(in_dim, hidden)
        self.critic_trunk = mlp(in_dim, hidden) if separate_critic else None
        self.mean = nn.Linear(hidden, action_dim)
        self.value = nn.Linear(hidden, 1)
        if ortho_init:
            orthogonal_init(self, math.sqrt(2))
            orthogonal_init(self.mean, 0.01)  # start with near-zero actions
            orthogonal_init(self.value, 1.0)

    def forward(self, obs: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        x = torch.cat([obs[k] for k in self.obs_keys], dim=-1)  # in obs_keys' order
        h = self.trunk(x)
        hv = h if self.critic_trunk is None else self.critic_trunk(x)
        return self.mean(h), self.value(hv).squeeze(-1)


class TrackingNet(CoordinationNet):
    """The tracking network: the coordination network reading the target's velocity too.

    cat(state, target_state, target_velocity) -> the same two tanh layers and heads as
    :class:`CoordinationNet`. ``target_velocity`` (B, target_dim) is the target's last
    two distinct states differenced, per frame (:class:`mirrorlab.envs.moving.TargetMotion`):
    what the thesis's policy lacked to follow a moving target (section 5.1). On a still
    target it is zero and the network is a coordination network with unused weights.

    Input: ``state`` (B, state_dim), ``target_state`` (B, target_dim),
    ``target_velocity`` (B, target_dim). Output: action mean (B, action_dim), value (B,).
    With ``hidden=256`` it has target_dim * 256 parameters more than Table 5's modular
    row: reacher 70,403; humanoid 78,599; Pepper 81,677.
    """

    obs_keys = ("state", "target_state", "target_velocity")

    def __init__(self, state_dim: int, target_dim: int, action_dim: int, **kwargs):
        super().__init__(state_dim, target_dim, action_dim, extra_dim=target_dim, **kwargs)


class HistoryTrackingNet(CoordinationNet):
    """The tracking network reading the target's recent past too: cat(state, target_state,
    target_velocity, target_history) -> the same two tanh layers and heads.

    ``target_history`` (B, HISTORY_FRAMES * target_dim) holds the target states of the last
    :data:`mirrorlab.envs.moving.HISTORY_FRAMES` frames, the current one first. Its differences are the
    velocity of each of the last frames, and their differences the target's acceleration: at a new
    pose every frame that tells the torque the target's own body is under, which the velocity
    alone (one difference) does not. With ``hidden=256`` it has 5 * target_dim * 256 parameters more
    than Table 5's modular row: reacher 74,499.
    """

    obs_keys = ("state", "target_state", "target_velocity", "target_history")

    def __init__(self, state_dim: int, target_dim: int, action_dim: int, **kwargs):
        super().__init__(state_dim, target_dim, action_dim, extra_dim=target_dim * (1 + HISTORY_FRAMES), **kwargs)


class ResidualTrackingNet(nn.Module):
    """The residual tracking network: the still-target policy, frozen, plus a correction that only the
    target's motion can switch on.

        mu(s, g, v) = mu_static(s, g) + r(s, g, v) - r(s, g, 0)

    ``mu_static`` is a coordination network (:class:`CoordinationNet`'s trunk and mean head) holding the
    modular policy it is grafted from, its weights frozen; ``r`` is a trainable two-layer tanh network on
    cat(state, target_state, target_velocity) with a linear head. On a still target (``v = 0``) the two
    ``r`` terms cancel exactly, so the network *is* the still-target policy and keeps its still-pose count
    by construction; on a moving one the correction learns what the velocity asks for. The critic reads all
    three inputs, as :class:`TrackingNet`'s does. Why: a tracker trained on moving frames alone (taught by
    the armature controller) follows closer, but a shared network then forgets still poses
    (docs/experiments.md, "The reacher's tracker, residual"); here nothing it learns can reach them.

    The still-target part's input statistics must stay the ones it was trained under, so the policy keeps
    them fixed (``frozen_norms``), and a zero velocity must reach the network as zero, so it is scaled, not
    centred (``uncentred_norms``).

    Input: ``state`` (B, state_dim), ``target_state`` (B, target_dim), ``target_velocity`` (B, target_dim).
    Output: action mean (B, action_dim), value (B,). Trainable parameters with ``hidden=256`` (the frozen
    part is not counted): reacher 140,035.
    """

    obs_keys = ("state", "target_state", "target_velocity")
    frozen_norms = ("state", "target_state")
    """observation statistics that training leaves as grafted (:meth:`mirrorlab.learning.ppo.Policy.update_norms`)"""
    uncentred_norms = ("target_velocity",)
    """inputs normalised by scale alone (:class:`mirrorlab.learning.ppo.RunningNorm`), so that a still target's zero
    velocity reaches the network as zero"""

    def __init__(self, state_dim: int, target_dim: int, action_dim: int, hidden: int = 256,
                 separate_critic: bool = True, ortho_init: bool = True):
        super().__init__()
        if not separate_critic:
            raise MirrorlabError("approach 'tracking-residual' needs separate_critic=true: its still-target "
                                 "part is frozen, so the critic cannot share its trunk")
        self.base = CoordinationNet(state_dim, target_dim, action_dim, hidden)
        del self.base.value  # the still-target part acts; it has no value
        for p in self.base.parameters():
            p.requires_grad_(False)
        in_dim = state_dim + 2 * target_dim
        self.trunk, self.critic_trunk = mlp(in_dim, hidden), mlp(in_dim, hidden)
        self.mean, self.value = nn.Linear(hidden, action_dim), nn.Linear(hidden, 1)
        # the correction's trunk is random (a copy of the still part's would give it zero gradient), its head
        # zero: the network starts exactly as the still-target policy
        orthogonal_init(self.trunk, math.sqrt(2))
        orthogonal_init(self.critic_trunk, math.sqrt(2))
        orthogonal_init(self.value, 1.0)
        nn.init.zeros_(self.mean.weight)
        nn.init.zeros_(self.mean.bias)

    def forward(self, obs: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        s, g, v = obs["state"], obs["target_state"], obs["target_velocity"]
        still = self.base.mean(self.base.trunk(torch.cat([s, g], dim=-1)))
        moving = self.mean(self.trunk(torch.cat([s, g, v], dim=-1)))
        at_rest = self.mean(self.trunk(torch.cat([s, g, torch.zeros_like(v)], dim=-1)))
        value = self.value(self.critic_trunk(torch.cat([s, g, v], dim=-1))).squeeze(-1)
        return still + moving - at_rest, value


class PixelPolicyNet(nn.Module):
    """The semi-modular (Figure 15) and combined (Figure 16) networks.

    A pixel embedding of cat(image, target image) (6 channels; 64, 64, 32 maps,
    5x5, stride 2, ReLU; 40x40 -> 32 * 2 * 2 = 128 features), concatenated with
    the state (and, semi-modular only, the target state) -> two tanh layers of
    ``hidden`` -> action mean and value. Reacher parameter counts at 3x40x40:
    semi-modular 265,507, combined 264,483 (Table 5).

    Input: ``image``, ``target_image`` (B, 3, H, W) uint8; ``state`` (B, state_dim);
    ``target_state`` (B, target_dim) when ``use_target_state``; optionally
    ``target_id`` (B,) int64, equal for samples that show the same target image.
    Output: action mean (B, action_dim), value (B,).

    Why ``target_id``: the first convolution of cat(image, target) is the sum
    of a convolution of the image and one of the target (its weights split
    along the input channels). The target's part is computed once per distinct
    target in the batch, not once per sample: a 2,048-frame rollout holds only
    a dozen targets. The result is the same; only the work is less. With
    ``target_memo`` a dict, the parts are also kept from one call to the next
    while their number stays in the batch: the pose evaluation sets it on its
    float64 copy, whose lanes show one target for up to 300 calls.
    """

    def __init__(self, state_dim: int, target_dim: int, action_dim: int, image_size: int = 40,
                 use_target_state: bool = True, hidden: int = 256, maps=(64, 64, 32),
                 separate_critic: bool = False, ortho_init: bool = False):
        super().__init__()
        self.use_target_state = use_target_state
        self.target_memo: dict[int, torch.Tensor] | None = None
        """target number -> its part of the first convolution (maps, oh, ow), kept between calls; None: not kept"""
        self._last_target_batch: tuple | None = None
        """(the memo, the sample ids, the target parts' batch) of the last call with a memo: the next call with the
        same ids reuses the batch instead of stacking it again"""
        self.frame_memo: plain_regions.FrameMemo | None = None
        """the exact evaluation's previous frame of each ``target_id`` (one episode each), whose unchanged windows
        the next frame copies instead of computing (:class:`mirrorlab.learning.plain_regions.FrameMemo`); None: none"""
        self.obs_keys = ("state", "target_state", "image", "target_image") if use_target_state else (
            "state", "image", "target_image")
        self.pixels = conv_stack(6, maps)
        self.pixel_dim = flat_size(self.pixels, 6, image_size)
        in_dim = self.pixel_dim + state_dim + (target_dim if use_target_state else 0)
        self.trunk = mlp(in_dim, hidden)
        self.critic_trunk = mlp(in_dim, hidden) if separate_critic else None
        self.mean = nn.Linear(hidden, action_dim)
        self.value = nn.Linear(hidden, 1)
        if ortho_init:
            for part in (self.trunk, self.critic_trunk):
                if part is not None:
                    orthogonal_init(part, math.sqrt(2))
            orthogonal_init(self.mean, 0.01)
            orthogonal_init(self.value, 1.0)

    def pixel_features(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """The pixel embedding (B, pixel_dim) of cat(image, target image), in the weights' dtype. In float64
        (the exact evaluation) on uint8 pictures, the convolutions skip the background
        (:mod:`mirrorlab.learning.plain_regions`): the same numbers, 1.26x faster a frame (benchmarks/evaluation.py)."""
        image, target = obs["image"], obs["target_image"]
        first, rest = self.pixels[0], self.pixels[1:]
        w_image, w_target = first.weight[:, :3], first.weight[:, 3:]
        dtype = first.weight.dtype  # float32, or float64 for the exact evaluation
        if dtype == torch.float64 and image.dtype == torch.uint8 and target.dtype == torch.uint8:
            def plain_parts(t):
                return plain_regions.conv(plain_regions.from_images(t), w_target, None, first.stride[0])

            memo = self.frame_memo if obs.get("target_id") is not None else None
            x = plain_regions.from_images(image)
            if memo is not None:
                memo.start(obs["target_id"])
                x.same = memo.unchanged(image, memo.before())
                memo.keep(image)
            own = plain_regions.conv(x, w_image, first.bias, first.stride[0], memo.before() if memo else None)
            if memo is not None:
                memo.keep(own.values)
            h = own + self._target_parts(target, obs.get("target_id"), plain_parts, plain_regions.unbatched,
                                         plain_regions.stack)
            h.same = own.same  # the target's part is one and the same in every frame of an episode
            features = plain_regions.run_stack(rest, h, memo)
            if memo is not None:
                memo.finish()
            return features

        def dense_parts(t):
            return F.conv2d(to_float_image(t, dtype), w_target, None, first.stride)

        with conv_precision(image.device, dtype):
            h = F.conv2d(to_float_image(image, dtype), w_image, first.bias, first.stride)
            h = h + self._target_parts(target, obs.get("target_id"), dense_parts, list, torch.stack)
            features = run_convs(rest, h)
        return features.to(dtype)

    def _target_parts(self, target, ids, parts, split, join):
        """The first convolution's target part of each sample: ``parts(target images)`` computed once per
        distinct target of ``ids`` (every sample when ``ids`` is None), taken from :attr:`target_memo` where
        it holds one. ``split`` cuts a batch of parts into items for the memo, ``join`` makes a batch of them."""
        if ids is None:
            return parts(target)
        unique, inverse = torch.unique(ids, return_inverse=True)
        # the first sample of each distinct target stands for all of them
        firsts = torch.full((len(unique),), len(ids), device=ids.device).scatter_reduce(
            0, inverse, torch.arange(len(ids), device=ids.device), "amin")
        memo = self.target_memo
        if memo is None:
            return parts(target[firsts])[inverse]
        order = ids.tolist()
        last = self._last_target_batch
        if last is not None and last[0] is memo and last[1] == order:
            return last[2]  # the lanes show the targets they showed a call before: the batch made then
        keys = unique.tolist()
        new = [j for j, i in enumerate(keys) if i not in memo]
        if new:
            memo.update(zip([keys[j] for j in new], split(parts(target[firsts[new]]))))
        for gone in set(memo) - set(keys):  # a target no lane shows any more
            del memo[gone]
        batch = join([memo[i] for i in keys])[inverse]
        self._last_target_batch = (memo, order, batch)
        return batch

    def forward(self, obs: dict[str, torch.Tensor], with_features: bool = False):
        pixels = self.pixel_features(obs)
        parts = [pixels, obs["state"]] + ([obs["target_state"]] if self.use_target_state else [])
        x = torch.cat(parts, dim=-1)
        h = self.trunk(x)
        hv = h if self.critic_trunk is None else self.critic_trunk(x)
        out = self.mean(h), self.value(hv).squeeze(-1)
        return (*out, pixels) if with_features else out


class SemiModularNet(PixelPolicyNet):
    """The semi-modular approach: pixels and both states (see :class:`PixelPolicyNet`)."""

    obs_keys = ("state", "target_state", "image", "target_image")

    def __init__(self, state_dim: int, target_dim: int, action_dim: int, **kwargs):
        super().__init__(state_dim, target_dim, action_dim, use_target_state=True, **kwargs)


class CombinedNet(PixelPolicyNet):
    """The combined approach: pixels and the state only, what is known at test time."""

    obs_keys = ("state", "image", "target_image")

    def __init__(self, state_dim: int, target_dim: int, action_dim: int, **kwargs):
        super().__init__(state_dim, target_dim, action_dim, use_target_state=False, **kwargs)


APPROACHES = {"modular": CoordinationNet, "semi-modular": SemiModularNet, "combined": CombinedNet}
"""the thesis's three approaches (section 3.5, Table 5): approach name -> network class"""
BEYOND_THESIS = {"tracking": TrackingNet, "tracking-history": HistoryTrackingNet,
                 "tracking-residual": ResidualTrackingNet}
"""mirrorlab's approaches beyond the thesis's: the tracking networks for moving targets"""
TRACKING_APPROACHES = tuple(BEYOND_THESIS)
"""the approaches that read the target's velocity (a lead, ``teacher_still`` and a graft from a modular run
work on each)"""
NETWORKS = {**APPROACHES, **BEYOND_THESIS}
"""every approach a policy can be built with: approach name -> network class"""


def make_network(approach: str, obs_space: gym.spaces.Dict, action_space: gym.spaces.Box,
                 **kwargs) -> nn.Module:
    """Build the network of ``approach`` for an environment's spaces."""
    if approach not in NETWORKS:
        raise unknown_name("approach", approach, NETWORKS)
    cls = NETWORKS[approach]
    missing = [k for k in cls.obs_keys if k not in obs_space.spaces]
    if missing:
        raise MirrorlabError(f"approach {approach!r} needs observation keys {missing}: create the env with obs_keys={cls.obs_keys}")
    state_dim = obs_space["state"].shape[0]
    # the target state's size is the pose features' size, whether or not it is observed
    target_dim = state_dim - action_space.shape[0]
    if approach != "modular" and approach not in TRACKING_APPROACHES:
        kwargs["image_size"] = obs_space["image"].shape[-1]
    return cls(state_dim, target_dim, action_space.shape[0], **kwargs)


def count_parameters(module: nn.Module) -> int:
    """Number of trainable parameters (Table 5 counts these)."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)
