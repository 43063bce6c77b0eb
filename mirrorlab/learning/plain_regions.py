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

The pose evaluation goes one step further with a :class:`FrameMemo`: from one frame to the next an
episode's picture changes only where the arm moved, and a window that sees exactly what it saw a frame
before gives exactly the output it gave then. So each layer copies those outputs from the previous frame
and computes only the windows that are neither plain nor unchanged: 41 % of the second layer's windows
instead of 58 % on the semi-modular row.

A :class:`PlainMap` is a batch of feature maps in channels-last order, with a mask of the positions
that hold the batch item's reference vector (the background's features at that layer), and optionally
one of the positions that hold what they held in the previous frame.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn


@dataclass
class PlainMap:
    """Feature maps that know where they are plain.

    ``values`` (B, H, W, C), channels last; ``plain`` (B, H, W) bool: the position holds ``ref[b]`` exactly;
    ``ref`` (B, C): each batch item's reference vector (its background's features); ``same`` (B, H, W) bool or
    None: the position holds exactly what it held in the item's previous frame (None: not known anywhere)."""

    values: torch.Tensor
    plain: torch.Tensor
    ref: torch.Tensor
    same: torch.Tensor | None = None

    def __add__(self, other: "PlainMap") -> "PlainMap":
        # a position plain in both holds ref + ref' exactly: float addition of the same two numbers
        # and a position unchanged in both holds the same sum as a frame before
        same = None if self.same is None or other.same is None else self.same & other.same
        return PlainMap(self.values + other.values, self.plain & other.plain, self.ref + other.ref, same)

    def __getitem__(self, index) -> "PlainMap":
        """The batch items ``index`` (an index tensor or a slice)."""
        return PlainMap(self.values[index], self.plain[index], self.ref[index],
                        None if self.same is None else self.same[index])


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


_MATRICES: dict[int, tuple] = {}
"""id(weight) -> (a weak reference to it, its version, its patch matrix)"""


def _patch_matrix(weight: torch.Tensor) -> torch.Tensor:
    """(O, C, k, k) weights -> (k * k * C, O), in the patches' order (rows, columns, channels): made once per
    weight tensor and kept while it is not changed in place (its version counter). A transposed view of an
    (O, k * k * C) matrix, the layout the matrix products were always given."""
    kept = _MATRICES.get(id(weight))
    if kept is None or kept[0]() is not weight or kept[1] != weight._version:
        if len(_MATRICES) > 256:  # the weights of networks long gone: forget them
            _MATRICES.clear()
        O, C, k, _ = weight.shape
        kept = (weakref.ref(weight), weight._version,
                weight.detach().permute(0, 2, 3, 1).reshape(O, k * k * C).contiguous().t())
        _MATRICES[id(weight)] = kept
    return kept[2]


def _whole_windows(mask: torch.Tensor, k: int, stride: int) -> torch.Tensor:
    """(B, H, W) bool -> (B, oh, ow) bool: the output positions whose k x k window is all True."""
    return F.max_pool2d((~mask).to(torch.float32)[:, None], k, stride)[:, 0] == 0


def conv(x: PlainMap, weight: torch.Tensor, bias: torch.Tensor | None, stride: int,
         before: torch.Tensor | None = None) -> PlainMap:
    """``F.conv2d(x, weight, bias, stride)`` without padding, on a :class:`PlainMap`: one matrix product over
    the output positions whose window is not all plain, (N, k * k * C) patches times (k * k * C, O) weights;
    every other position gets its item's reference window's output.

    ``before`` (B, oh, ow, O): this convolution's output in each item's previous frame, read where ``x.same``
    says the whole window is unchanged (rows of items that have no previous frame are never read, as their
    ``same`` is all False).

    ``weight`` (O, C, k, k); returns a :class:`PlainMap` of (B, oh, ow, O)."""
    B, H, W, C = x.values.shape
    O, _, k, _ = weight.shape
    oh, ow = (H - k) // stride + 1, (W - k) // stride + 1
    w_t = _patch_matrix(weight)
    b = torch.zeros(O, dtype=weight.dtype) if bias is None else bias
    # a position is plain when its whole window is
    plain = _whole_windows(x.plain, k, stride)
    ref = torch.addmm(b, x.ref.repeat(1, k * k), w_t)  # (B, O): each item's reference window's output
    values = ref[:, None, None, :].expand(B, oh, ow, O).clone()
    same, compute = None, ~plain
    if x.same is not None and before is not None:
        same = _whole_windows(x.same, k, stride)
        kept = (compute & same).nonzero(as_tuple=True)  # the few windows that see the arm as it was
        values[kept] = before[kept]
        compute &= ~same
    where = compute.nonzero(as_tuple=True)
    if len(where[0]):
        s = x.values.stride()
        windows = x.values.as_strided((B, oh, ow, k, k, C), (s[0], s[1] * stride, s[2] * stride, s[1], s[2], s[3]))
        values[where] = torch.addmm(b, windows[where].reshape(-1, k * k * C), w_t)
    return PlainMap(values, plain, ref, same)


def relu(x: PlainMap) -> PlainMap:
    return PlainMap(x.values.relu(), x.plain, x.ref.relu(), x.same)


class FrameMemo:
    """Each episode's maps of its previous frame, for the next frame's :func:`conv` to copy what did not change.

    A call names its samples' episodes (``ids`` (B,), one sample per episode and call, each call an episode's
    next frame, as the pose evaluation's lanes are): :meth:`start` lines the maps kept by the previous call up
    with them, :meth:`before` hands each layer its previous output in that order (the first: the uint8
    picture), :meth:`keep` takes this frame's, in the same order. An episode the previous call did not have
    gets nothing reused: :meth:`unchanged` marks none of its pixels."""

    def __init__(self):
        self._ids: list[int] | None = None
        self._maps: list[torch.Tensor] = []
        self._kept: list[torch.Tensor] = []
        self._index: torch.Tensor | None = None
        self._had: torch.Tensor | None = None

    def start(self, ids: torch.Tensor) -> None:
        now = ids.tolist()
        if now == self._ids:  # the lanes' episodes as before: the kept maps are in order already
            self._index, self._had = None, None
        else:
            where = {i: j for j, i in enumerate(self._ids or [])}
            self._index = torch.tensor([where.get(i, 0) for i in now], dtype=torch.long)
            self._had = torch.tensor([i in where for i in now])
        self._ids, self._kept = now, []

    def before(self) -> torch.Tensor | None:
        """The next layer's map of the previous frame, in this call's order (None: none was kept)."""
        k = len(self._kept)
        if k >= len(self._maps):
            return None
        return self._maps[k] if self._index is None else self._maps[k][self._index]

    def keep(self, values: torch.Tensor) -> None:
        self._kept.append(values)

    def unchanged(self, images: torch.Tensor, before: torch.Tensor | None) -> torch.Tensor:
        """(B, H, W) bool: the pixels of uint8 ``images`` (B, 3, H, W) equal to the previous frame's ``before``."""
        if before is None:
            return torch.zeros(images.shape[0], *images.shape[2:], dtype=torch.bool)
        same = (images == before).all(dim=1)
        return same if self._had is None else same & self._had[:, None, None]

    def finish(self) -> None:
        """This call's maps become the previous frame's."""
        self._maps, self._kept = self._kept, []


def run_stack(layers: nn.Sequential, x: PlainMap, memo: FrameMemo | None = None) -> torch.Tensor:
    """``layers(x)`` for (a slice of) a :func:`mirrorlab.learning.understanding.conv_stack` ending in its
    Flatten: (B, C * H * W), flattened in the channels-first order the dense stack flattens in. With ``memo``
    (started for this frame), each convolution reuses its previous frame's unchanged windows and keeps its output."""
    for layer in layers:
        if isinstance(layer, nn.Conv2d):
            x = conv(x, layer.weight, layer.bias, layer.stride[0], memo.before() if memo else None)
            if memo:
                memo.keep(x.values)
        elif isinstance(layer, nn.ReLU):
            x = relu(x)
        elif isinstance(layer, nn.Flatten):
            return x.values.permute(0, 3, 1, 2).flatten(1)
        else:
            raise TypeError(f"run_stack does not know layer {layer!r}")
    return x.values.permute(0, 3, 1, 2)
