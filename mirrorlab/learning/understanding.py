"""The understanding network: from a picture of a pose to its internal state (thesis 3.5.1, Figure 13).

Three convolutions (64, 64, 64 maps, 5x5, stride 2, no padding, ReLU), then
Linear -> 128, ReLU, and a linear output of the target state. For the reacher
at 3x40x40 the maps shrink 40 -> 18 -> 7 -> 2, the flattened features are
64 * 2 * 2 = 256, and the network has 243,204 parameters (Table 5). Any image
size of at least 29 pixels works: the flattened size is measured, not assumed.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import os

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.learning import plain_regions
from mirrorlab.envs.moving import TargetMotion, tracking_dims

KIND = "understanding"
KINDS = {"understanding": KIND, "pixels": "pixel-reader", "target-pixels": "pixel-reader"}
"""``--network`` -> the checkpoint's kind (both readers are pixel readers; ``reads`` tells them apart)"""
READS = {"pixels": "both", "target-pixels": "target"}
"""``--network`` -> :class:`PixelReader`'s ``reads``"""


@functools.lru_cache(maxsize=None)
def bf16_convolutions(device_type: str) -> bool:
    """Whether the convolutions run in bfloat16 on this device.

    On CUDA and on CPUs with bfloat16 hardware (AVX512-BF16 or AMX-BF16) the
    pixel convolutions are 1.7-2.3x faster in bfloat16; their output goes back
    to float32 before the dense layers, which keep full precision.

    oneDNN's own test (``torch.ops.mkldnn._is_mkldnn_bf16_supported``) also
    says yes on plain AVX-512, where it emulates bfloat16 and the convolutions
    run about 3x *slower* than in float32 (measured on a 2-core Xeon without
    the instructions), so the CPU's instruction set decides.

    ``MIRRORLAB_BF16=0`` keeps everything in float32; ``MIRRORLAB_BF16=1``
    runs bfloat16 wherever oneDNN can, emulated or not (``benchmarks/speed.py
    --precision`` times both); unset, the instruction set decides.
    """
    setting = os.environ.get("MIRRORLAB_BF16", "auto")
    if setting == "0":
        return False
    if device_type == "cuda":
        return True
    if device_type != "cpu":
        return False
    if setting == "1":
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    return _cpu_has_bf16_instructions()


def _cpu_has_bf16_instructions() -> bool:
    """Whether this CPU computes bfloat16 natively (AVX512-BF16 or AMX-BF16)."""
    try:  # torch's CPU feature table (private, so a missing one means float32: always correct)
        capability = torch._C._cpu._get_cpu_capability()
    except (AttributeError, RuntimeError):
        return False
    return bool(capability.get("avx512_bf16") or capability.get("amx_bf16"))


def conv_precision(device: torch.device, dtype: torch.dtype = torch.float32):
    """Context for running convolutions: bfloat16 autocast where it pays (see :func:`bf16_convolutions`);
    never for a network in float64 (the exact evaluation, :func:`mirrorlab.evaluation.still.evaluate_poses`)."""
    if dtype == torch.float32 and bf16_convolutions(device.type):
        return torch.autocast(device.type, dtype=torch.bfloat16)
    return contextlib.nullcontext()


def conv_stack(in_channels: int, maps: tuple[int, ...], kernel: int = 5, stride: int = 2) -> nn.Sequential:
    """Convolutions with ReLU, no padding: the thesis's pixel embedding."""
    layers, c = [], in_channels
    for m in maps:
        layers += [nn.Conv2d(c, m, kernel, stride), nn.ReLU()]
        c = m
    return nn.Sequential(*layers, nn.Flatten())


def im2col_conv2d(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None, stride: int) -> torch.Tensor:
    """``F.conv2d(x, weight, bias, stride)`` without padding, as one matrix product over every output
    pixel of the batch: (B * oh * ow, C * k * k) patches times (C * k * k, O) weights.

    ``x`` (B, C, H, W), any strides; ``weight`` (O, C, k, k). Returns (B, O, oh, ow), a view in
    channels-last order. Why: in float64 torch's CPU convolution loops over the batch with a small
    product per picture (oneDNN computes no float64), and the wide layers of the exact evaluation ran
    1.4x (64 -> 64 maps) to 3.5x (64 -> 32 maps, 7x7 in) slower than this (benchmarks/evaluation.py)."""
    B, C, H, W = x.shape
    O, _, k, _ = weight.shape
    oh, ow = (H - k) // stride + 1, (W - k) // stride + 1
    s = x.stride()
    patches = x.as_strided((B, oh, ow, C, k, k), (s[0], s[2] * stride, s[3] * stride, s[1], s[2], s[3]))
    out = patches.reshape(B * oh * ow, C * k * k) @ weight.reshape(O, -1).t()
    if bias is not None:
        out += bias
    return out.view(B, oh, ow, O).permute(0, 3, 1, 2)


def run_convs(layers: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """``layers(x)`` for (a slice of) a :func:`conv_stack`; in float64 its convolutions of 16 or more input
    maps go through :func:`im2col_conv2d` (the first, on 3 or 6 picture channels, is as fast in torch's)."""
    for layer in layers:
        if isinstance(layer, nn.Conv2d) and x.dtype == torch.float64 and layer.in_channels >= 16:
            x = im2col_conv2d(x, layer.weight, layer.bias, layer.stride[0])
        else:
            x = layer(x)
    return x


def flat_size(stack: nn.Module, channels: int, image_size: int) -> int:
    """Number of features ``stack`` makes from a (channels, image_size, image_size) picture."""
    with torch.no_grad():
        return stack(torch.zeros(1, channels, image_size, image_size)).shape[1]


def to_float_image(x: torch.Tensor, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """uint8 pictures (B, 3, H, W) -> floats in [0, 1] of ``dtype``; images stay uint8 until here."""
    return x.to(dtype) / 255.0 if x.dtype == torch.uint8 else x


class UnderstandingNet(nn.Module):
    """Picture (B, 3, H, W) uint8 or float -> predicted target state (B, target_dim)."""

    def __init__(self, target_dim: int, image_size: int = 40, maps=(64, 64, 64), hidden: int = 128):
        super().__init__()
        if image_size < 29:
            raise ValueError(f"image_size {image_size} is too small for three 5x5 stride-2 convolutions: use 29 or more")
        self.image_size = image_size
        self.features = conv_stack(3, maps)
        self.head = nn.Sequential(nn.Linear(flat_size(self.features, 3, image_size), hidden), nn.ReLU(),
                                  nn.Linear(hidden, target_dim))

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        dtype = self.head[0].weight.dtype  # float32, or float64 for the exact evaluation
        if dtype == torch.float64 and image.dtype == torch.uint8:  # the background skipped: the same numbers
            return self.head(plain_regions.run_stack(self.features, plain_regions.from_images(image, dtype)))
        with conv_precision(image.device, dtype):
            f = run_convs(self.features, to_float_image(image, dtype))
        return self.head(f.to(dtype))


class PixelReader(nn.Module):
    """The pixel approaches' embedding with a linear read-out, for pretraining.

    cat(image, target image) (B, 6, H, W) uint8 -> ``conv_stack(6, maps)`` (the same
    layers as :class:`mirrorlab.learning.networks.PixelPolicyNet`'s ``pixels``, so its weights
    load into a semi-modular or combined network) -> Linear -> pose features, metres
    for key points:

    - ``reads="both"``: (own pose, target pose) (B, 2 * feature_dim);
    - ``reads="target"``: the target pose only (B, feature_dim). The first
      convolution's weights on the own image are zero and stay zero (the forward
      pass convolves the target alone), so all features describe the target: what
      a combined network, which is told its own state, cannot be told. Such a
      reader is what :func:`mirrorlab.training.graft.graft_readout` composes with a modular
      policy.

    Trained by ``understand --network pixels`` (or ``target-pixels``) on the
    understanding dataset, whose pictures and states come from the agent's own
    movement: self-supervised, no label a human made. ``train --set init_pixels=PATH``
    starts a pixel policy from it.
    """

    READS = ("both", "target")

    def __init__(self, feature_dim: int, image_size: int = 40, maps=(64, 64, 32), reads: str = "both"):
        super().__init__()
        if reads not in self.READS:
            raise ValueError(f"reads must be one of {self.READS}, not {reads!r}")
        self.image_size, self.maps, self.reads = image_size, tuple(maps), reads
        self.pixels = conv_stack(6, maps)
        out = feature_dim * (2 if reads == "both" else 1)
        self.readout = nn.Linear(flat_size(self.pixels, 6, image_size), out)
        if reads == "target":
            with torch.no_grad():
                self.pixels[0].weight[:, :3] = 0.0

    def forward(self, image: torch.Tensor, target_image: torch.Tensor) -> torch.Tensor:
        dtype = self.readout.weight.dtype
        with conv_precision(image.device, dtype):
            if self.reads == "both":
                f = run_convs(self.pixels, torch.cat([to_float_image(image, dtype),
                                                      to_float_image(target_image, dtype)], dim=1))
            else:  # the same as the 6-channel convolution with the own image's weights at zero
                first = self.pixels[0]
                h = nn.functional.conv2d(to_float_image(target_image, dtype), first.weight[:, 3:], first.bias,
                                         first.stride)
                f = run_convs(self.pixels[1:], h)
        return self.readout(f.to(dtype))


_GUESSES: dict[tuple, dict] = {}


def shared_guesses(net: nn.Module) -> dict:
    """The guesses ``net`` made so far in this process (picture digest -> guess), for every
    :class:`UnderstoodTargets` that reads with it or with a network of the same class and the same
    weights and dtype (each env loads its own copy): its class and a digest of its weights are the key."""
    digest = hashlib.blake2b(digest_size=16)
    for name, tensor in net.state_dict().items():
        digest.update(name.encode())
        digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return _GUESSES.setdefault((type(net).__qualname__, digest.digest()), {})


def _picture_key(image: np.ndarray) -> bytes:
    """A digest of a picture's bytes: the key of its guess in a shared guesses dict."""
    return hashlib.blake2b(np.ascontiguousarray(image).data, digest_size=16).digest()


class UnderstoodTargets(gym.ObservationWrapper):
    """Gymnasium wrapper: the target state the policy sees is the understanding network's guess.

    Replaces ``obs["target_state"]`` by ``net(obs["target_image"])`` (adding
    the key if the env does not observe it), so a policy trained on
    ground-truth target states acts on what it *sees* (Table 8's
    "understanding" rows). The true target state never reaches the policy.
    The guess is made once per target image and reused while the target stays.

    ``tracking``: tracking keys (:data:`mirrorlab.envs.moving.TRACKING_KEYS`) to add, computed
    from the guesses by a :class:`mirrorlab.envs.moving.TargetMotion` (a moving target's
    velocity as the network sees it move); the env must not observe them itself.

    ``guesses``: a dict shared by wrappers that read with the same network (picture digest -> guess), so
    a target picture another one has read is not read again: the still and tracking policies of Table
    10 follow the same test sequences, whose pictures are the same whoever follows them.
    """

    def __init__(self, env: gym.Env, net: UnderstandingNet, tracking: tuple[str, ...] = (),
                 guesses: dict | None = None):
        super().__init__(env)
        if "target_image" not in env.observation_space.spaces:
            raise ValueError("UnderstoodTargets needs an env that observes target_image: add it to obs_keys")
        if set(tracking) & set(env.observation_space.spaces):
            raise ValueError("UnderstoodTargets computes the tracking keys from its guesses: the env must not observe them")
        f = env.unwrapped.agent.feature_dim
        head = getattr(net, "head", None)  # an UnderstandingNet's; a stand-in network is taken as it is
        reads = head[-1].out_features if isinstance(head, nn.Sequential) else f
        if reads != f:
            agent = env.unwrapped.agent
            raise MirrorlabError(f"the understanding network reads {reads} numbers from a picture, and this policy's "
                                 f"target is {f} ({agent.features} of {agent.name}): give a reader trained on labels of "
                                 f"the same features as the policy")
        spaces = dict(env.observation_space.spaces)
        spaces["target_state"] = gym.spaces.Box(-np.inf, np.inf, shape=(f,), dtype=np.float32)
        for key in tracking:
            spaces[key] = gym.spaces.Box(-np.inf, np.inf, shape=(tracking_dims(key, f),), dtype=np.float32)
        self.observation_space = gym.spaces.Dict(spaces)
        self.net = net.eval()
        self.guesses = {} if guesses is None else guesses
        self.tracking = tuple(tracking)
        self.motion = TargetMotion(f)
        self._last_image: np.ndarray | None = None
        self._guess: np.ndarray | None = None
        self._first = True  # the next observation is an episode's first

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._first = True
        return self.observation(obs), info

    def read_ahead(self, pictures, batch: int = 256) -> None:
        """Read target ``pictures`` (an iterable of (3, H, W) uint8) into the shared guesses now, ``batch`` at a
        time. An evaluation that knows which pictures its targets will show (Table 10's sequences) reads them so,
        not one per call: 4x less time per picture in float64. The guesses are the one-at-a-time ones but for
        the order of a batch's float64 sums (~1e-16, far under the float32 a guess is kept in)."""
        todo: dict[bytes, np.ndarray] = {}
        for picture in pictures:
            key = _picture_key(picture)
            if key not in self.guesses:
                todo.setdefault(key, picture)
        keys = list(todo)
        for i in range(0, len(keys), batch):
            chunk = keys[i:i + batch]
            with torch.no_grad():
                guesses = self.net(torch.from_numpy(np.stack([todo[k] for k in chunk]))).numpy().astype(np.float32)
            self.guesses.update(zip(chunk, guesses))

    def observation(self, obs: dict) -> dict:
        image = obs["target_image"]
        if self._last_image is None or not np.array_equal(image, self._last_image):
            key = _picture_key(image)
            if key not in self.guesses:
                with torch.no_grad():
                    self.guesses[key] = self.net(torch.from_numpy(image[None].copy()))[0].numpy().astype(np.float32)
            self._guess = self.guesses[key]
            self._last_image = image.copy()
        out = {**obs, "target_state": self._guess.copy()}
        if self.tracking:
            if self._first:
                self.motion.reset(self._guess)
            else:
                self.motion.step(self._guess)
            out.update(self.motion.observation(self.tracking))
        self._first = False
        return out
