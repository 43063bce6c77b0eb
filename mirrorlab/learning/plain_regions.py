"""The exact evaluation's convolutions, computed only where the picture shows something.

A rendered picture of the reacher is almost all background: 98 % of its pixels are one colour, and 85 %
of the first convolution's 5 x 5 windows, 42 % of the second's 13 x 13 ones, see nothing else (a
semi-modular evaluation's pictures, its own and the target's). A window that holds only the background
gives the same output wherever it sits, so each layer computes it once, for one window of the
background, and copies it to every such position; the matrix product runs over the other windows
alone. That halves the float64 work of a frame, the larger part of a pixel row of ``make reproduce``.

The numbers are the dense convolution's: every output comes from the same products of the same
weights and inputs, in another order at most, which moves a float64 result by ~1e-16, far under the
float32 rounding each action gets (the argument that lets :func:`mirrorlab.evaluation.still.evaluate_poses`
batch its lanes; tests/learning/test_plain_regions.py compares the two).

A :class:`PlainMap` is a batch of feature maps in channels-last order, with a mask of the positions
that hold the batch item's reference vector (the background's features at that layer).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn


@dataclass
class PlainMap:
    """Feature maps that know where they are plain.

    ``values`` (B, H, W, C), channels last; ``plain`` (B, H, W) bool: the position holds ``ref[b]`` exactly;
    ``ref`` (B, C): each batch item's reference vector (its background's features)."""

    values: torch.Tensor
    plain: torch.Tensor
    ref: torch.Tensor

    def __add__(self, other: "PlainMap") -> "PlainMap":
        # a position plain in both holds ref + ref' exactly: float addition of the same two numbers
        return PlainMap(self.values + other.values, self.plain & other.plain, self.ref + other.ref)

    def __getitem__(self, index) -> "PlainMap":
        """The batch items ``index`` (an index tensor or a slice)."""
        return PlainMap(self.values[index], self.plain[index], self.ref[index])


def from_images(images: torch.Tensor, dtype: torch.dtype = torch.float64) -> PlainMap:
    """uint8 pictures (B, 3, H, W) -> a :class:`PlainMap` of floats in [0, 1] (the same numbers as
    :func:`mirrorlab.learning.understanding.to_float_image`); each picture's reference is the colour of its
    top-left pixel, the background in every rendered scene (any colour would give the same numbers: only the
    work saved depends on it)."""
    x = images.to(dtype) / 255.0
    ref = x[:, :, 0, 0]
    plain = (images == images[:, :, :1, :1]).all(dim=1)
    return PlainMap(x.permute(0, 2, 3, 1), plain, ref)


def stack(maps: list[PlainMap]) -> PlainMap:
    """Single maps (H, W, C) / (H, W) / (C,) (as :meth:`unbatched` gives them) as one batch."""
    return PlainMap(torch.stack([m.values for m in maps]), torch.stack([m.plain for m in maps]),
                    torch.stack([m.ref for m in maps]))


def unbatched(batch: PlainMap) -> list[PlainMap]:
    """The batch's items, each without its batch dimension (to keep one, as a memo does)."""
    return [PlainMap(v, p, r) for v, p, r in zip(batch.values, batch.plain, batch.ref)]


def conv(x: PlainMap, weight: torch.Tensor, bias: torch.Tensor | None, stride: int) -> PlainMap:
    """``F.conv2d(x, weight, bias, stride)`` without padding, on a :class:`PlainMap`: one matrix product over
    the output positions whose window is not all plain, (N, k * k * C) patches times (k * k * C, O) weights;
    every other position gets its item's reference window's output.

    ``weight`` (O, C, k, k); returns a :class:`PlainMap` of (B, oh, ow, O)."""
    B, H, W, C = x.values.shape
    O, _, k, _ = weight.shape
    oh, ow = (H - k) // stride + 1, (W - k) // stride + 1
    w = weight.permute(0, 2, 3, 1).reshape(O, k * k * C)  # the patches' order: rows, columns, channels
    b = torch.zeros(O, dtype=w.dtype) if bias is None else bias
    # a position is plain when its whole window is: no position of the window is not
    plain = F.max_pool2d((~x.plain).to(w.dtype)[:, None], k, stride)[:, 0] == 0
    ref = torch.addmm(b, x.ref.repeat(1, k * k), w.t())  # (B, O): each item's reference window's output
    values = ref[:, None, None, :].expand(B, oh, ow, O).clone()
    where = (~plain).nonzero(as_tuple=True)
    if len(where[0]):
        s = x.values.stride()
        windows = x.values.as_strided((B, oh, ow, k, k, C), (s[0], s[1] * stride, s[2] * stride, s[1], s[2], s[3]))
        values[where] = torch.addmm(b, windows[where].reshape(-1, k * k * C), w.t())
    return PlainMap(values, plain, ref)


def relu(x: PlainMap) -> PlainMap:
    return PlainMap(x.values.relu(), x.plain, x.ref.relu())


def run_stack(layers: nn.Sequential, x: PlainMap) -> torch.Tensor:
    """``layers(x)`` for (a slice of) a :func:`mirrorlab.learning.understanding.conv_stack` ending in its
    Flatten: (B, C * H * W), flattened in the channels-first order the dense stack flattens in."""
    for layer in layers:
        if isinstance(layer, nn.Conv2d):
            x = conv(x, layer.weight, layer.bias, layer.stride[0])
        elif isinstance(layer, nn.ReLU):
            x = relu(x)
        elif isinstance(layer, nn.Flatten):
            return x.values.permute(0, 3, 1, 2).flatten(1)
        else:
            raise TypeError(f"run_stack does not know layer {layer!r}")
    return x.values.permute(0, 3, 1, 2)
