"""Checks for chapter 04, architectures: MLP, CNN, RNN (thesis 2.5, Table 5).

| exercise | the learner writes |
|---|---|
| ``conv2d_forward(x, weight, bias, stride)`` | a convolution written with slices and sums, no ``F.conv2d`` |
| ``conv_output_size(n, kernel, stride, padding)`` | a convolution's output side, e.g. 40 -> 18 for 5x5, stride 2 |
| ``rnn_parameter_count(input_size, hidden_size)`` | parameters of one ``nn.RNN`` layer |
| ``understanding_parameter_count(image_size, target_dim)`` | the understanding CNN's parameters, by formula |

The references are torch's and mirrorlab's own: what a real
``nn.functional.conv2d`` makes (values and shape), ``count_parameters`` of real
``nn.RNN`` and :class:`mirrorlab.learning.understanding.UnderstandingNet` modules. The
checks rule out using those references in the answer (a count "by formula"
that builds the network and counts it is not one: a count runs no torch
operation at all, and a convolution by hand none of torch's convolutions), the
check's own answers, and a size or count that is not an int.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import math
import numbers

import torch
from torch import nn
from torch.nn import functional as F

from mirrorlab.course.exercises import Rules, call, expect_answer, expect_dtype, fail, passed

from mirrorlab.learning import understanding
from mirrorlab.learning.networks import count_parameters
from mirrorlab.learning.understanding import UnderstandingNet

_CONV = "slide the kernel yourself with slices of x and sums (F.conv2d is what the check compares with)"


def _no_convolution(label: str, instead: str):
    """A watch that rejects every torch convolution: conv1d and conv3d (a conv2d with a kernel of depth 1),
    conv_transpose, aten's convolution, whatever names lead to them."""
    def watch(name, args, kwargs):
        if "conv" in name.lower():
            return f"{label} runs torch's `{name}`, which this exercise rules out: {instead}"
        return None
    return watch


CONV_RULES = Rules(forbidden={n: _CONV for n in ("conv2d", "Conv2d", "convolution", "_convolution", "unfold",
                                                 "conv_stack", "conv1d", "conv3d", "Conv3d")},
                   watch=_no_convolution("conv2d_forward", _CONV))
_SIZE = "compute the side from n, kernel, stride and padding with the formula, not from a real convolution"
SIZE_RULES = Rules(forbidden={n: _SIZE for n in ("conv2d", "Conv2d", "convolution")},
                   watch=_no_convolution("conv_output_size", _SIZE))
_BY_FORMULA = ("count by formula, from the layers' shapes; building the network and counting its parameters is the "
               "reference the check compares with")


def _builds_tensors(name, args, kwargs):
    """A count by formula is arithmetic on ints: any torch operation means a module or tensor is being built
    (``nn.RNNCell(...)`` runs ``empty`` and ``uniform``), whatever names lead to it."""
    return f"your count runs torch's `{name}`: {_BY_FORMULA}"


COUNT_RULES = Rules(forbidden={n: _BY_FORMULA for n in ("RNN", "UnderstandingNet", "count_parameters", "parameters",
                                                        "numel", "Conv2d", "Linear", "flat_size", "conv_stack",
                                                        "state_dict")},
                    forbidden_objects=tuple((f, _BY_FORMULA) for f in (count_parameters, understanding.flat_size,
                                                                       understanding.conv_stack)),
                    watch=_builds_tensors)


def _whole_number(got, what: str) -> int:
    """The learner's count as an int; a float with a fraction means ``/`` where ``//`` belongs."""
    if isinstance(got, torch.Tensor) and got.numel() == 1:
        got = got.item()
    if isinstance(got, bool) or not isinstance(got, numbers.Real):
        fail(f"{what} should be a whole number, but it is a {type(got).__name__}")
    if got != int(got):
        fail(f"{what} is {got}, not a whole number: use floor division // (a kernel that does not fit is not applied)")
    if not isinstance(got, numbers.Integral):  # 18.0 is the right side, but no shape or range takes a float
        fail(f"{what} is the float {got}: return an int, with floor division // of ints, not / or math.floor of "
             f"a float")
    return int(got)


def _expect_count(got: int, want: int, what: str, wrong_answers) -> None:
    """Counts are compared exactly (a relative tolerance would let 243,203 pass for 243,204)."""
    expect_answer(got, want, what, wrong_answers, rtol=0, atol=0)


def _conv_size(n: int, kernel: int, stride: int, padding: int) -> int:
    """What torch makes: the side of conv2d's output on an n x n picture."""
    return F.conv2d(torch.zeros(1, 1, n, n), torch.zeros(1, 1, kernel, kernel), stride=stride,
                    padding=padding).shape[-1]


def check_conv_output_size(conv_output_size) -> None:
    """``conv_output_size(n, kernel, stride, padding)`` -> int, the output side of a convolution."""
    # the thesis's chain first (its mistakes are the common ones), then padding and uneven fits
    for n, k, s, p in [(40, 5, 2, 0), (18, 5, 2, 0), (7, 5, 2, 0), (32, 3, 1, 1), (28, 5, 1, 2), (11, 3, 2, 1),
                       (10, 4, 3, 0), (64, 5, 2, 2)]:
        got = _whole_number(call(conv_output_size, n, k, s, p, name="conv_output_size", rules=SIZE_RULES,
                                 references=_references("conv_output_size")), f"conv_output_size({n}, {k}, {s}, {p})")
        _expect_count(got, _conv_size(n, k, s, p), f"conv_output_size({n}, kernel={k}, stride={s}, padding={p})", [
            (n + 2 * p - k + 1, "the output size formula forgets the stride: (n + 2 padding - kernel) // stride + 1"),
            ((n - k) // s + 1, "the formula forgets the padding, which adds `padding` pixels on each side: "
                               "(n + 2 padding - kernel) // stride + 1"),
            ((n + p - k) // s + 1, "padding is added on both sides: n + 2 padding, not n + padding"),
            ((n + 2 * p - k) // s, "the formula forgets the + 1: the kernel's first position counts too"),
            (math.ceil((n + 2 * p - k) / s) + 1, "the formula rounds up; a kernel position that would stick out of "
                                                 "the picture is not used, so round down (//)"),
            (n // s, "n // stride ignores the kernel's size: (n + 2 padding - kernel) // stride + 1"),
        ])
    passed("conv_output_size", "agrees with the shape of torch's conv2d in 8 cases, 40 -> 18 -> 7 -> 2 among them")


def _conv_by_slices(x, weight, bias, stride, flip=False, with_bias=True):
    """A convolution as a sum over kernel positions (with the ways to get it wrong as options)."""
    if flip:
        weight = weight.flip(-1, -2)
    k = weight.shape[-1]
    h, w = (x.shape[-2] - k) // stride + 1, (x.shape[-1] - k) // stride + 1
    out = torch.zeros(x.shape[0], weight.shape[0], h, w, dtype=x.dtype)
    for i in range(k):
        for j in range(k):
            patch = x[:, :, i:i + stride * (h - 1) + 1:stride, j:j + stride * (w - 1) + 1:stride]
            out = out + torch.einsum("bchw,mc->bmhw", patch, weight[:, :, i, j])
    return out + bias[None, :, None, None] if with_bias else out


def check_conv2d_forward(conv2d_forward) -> None:
    """``conv2d_forward(x, weight, bias, stride)``: x (B, C, H, W), weight (M, C, k, k), bias (M,) -> (B, M, H', W')."""
    g = torch.Generator().manual_seed(4)
    for B, C, n, M, k, stride in [(2, 3, 9, 4, 3, 1), (1, 2, 11, 3, 5, 2), (2, 3, 40, 5, 5, 2)]:
        x = torch.randn(B, C, n, n, generator=g, dtype=torch.float64)
        weight = torch.randn(M, C, k, k, generator=g, dtype=torch.float64)
        bias = torch.randn(M, generator=g, dtype=torch.float64)
        got = call(conv2d_forward, x, weight, bias, stride, name="conv2d_forward", rules=CONV_RULES,
                   references=_references("conv2d_forward"))
        want = F.conv2d(x, weight, bias, stride=stride)
        what = f"conv2d_forward on ({B}, {C}, {n}, {n}) with {k}x{k} kernels, stride {stride}"
        if not isinstance(got, torch.Tensor):
            fail(f"conv2d_forward should return a torch tensor, not a {type(got).__name__}")
        if tuple(got.shape) != tuple(want.shape):
            if got.shape[-1] == n - k + 1 and stride > 1:
                fail(f"{what} has side {got.shape[-1]}, the side at stride 1: step the kernel by `stride` pixels, "
                     f"so that the side is (n - k) // stride + 1 = {want.shape[-1]}")
            fail(f"{what} has shape {tuple(got.shape)}, expected (B, M, side, side) = {tuple(want.shape)}")
        expect_dtype(got, x.dtype, what, "compute in x's dtype (no .float())")
        expect_answer(got, want, what, [
            (_conv_by_slices(x, weight, bias, stride, flip=True), "conv2d_forward flips the kernel: torch's conv2d "
             "(like the thesis's networks) is a cross-correlation, weight[:, :, i, j] meets x at offset (i, j)"),
            (_conv_by_slices(x, weight, bias, stride, with_bias=False), "conv2d_forward forgets the bias, one per "
             "output map"),
            (_conv_by_slices(x, weight, bias, stride, with_bias=False) + bias.sum(),
             "each output map gets its own bias: add bias[m] to map m, broadcast as bias[None, :, None, None]"),
            (_conv_by_slices(x, weight.transpose(-1, -2), bias, stride), "conv2d_forward transposes the kernel: "
             "weight[:, :, u, v] meets the pixel u rows down and v columns right, x[..., s i + u, s j + v]"),
        ])
    passed("conv2d_forward", "agrees with torch's F.conv2d, the reacher's 40x40 picture at stride 2 among them")


def check_rnn_parameter_count(rnn_parameter_count) -> None:
    """``rnn_parameter_count(input_size, hidden_size)`` -> parameters of ``nn.RNN(input_size, hidden_size)``."""
    for i, h in [(4, 8), (1, 16), (10, 3)]:
        got = _whole_number(call(rnn_parameter_count, i, h, name="rnn_parameter_count", rules=COUNT_RULES,
                                 references=_references("rnn_parameter_count")), f"rnn_parameter_count({i}, {h})")
        _expect_count(got, count_parameters(nn.RNN(i, h)), f"rnn_parameter_count({i}, {h})", [
            (h * (i + h) + h, "torch's RNN has two bias vectors, b_ih and b_hh, of hidden_size each"),
            (h * i + 2 * h, "the count forgets the recurrent weights W_hh (hidden_size x hidden_size): the memory"),
            (h * (i + h), "the count forgets the biases b_ih and b_hh"),
            (i * h + h, "this is a Linear layer's count; an RNN also has W_hh (hidden x hidden) and a second bias"),
        ])
    passed("rnn_parameter_count", "agrees with nn.RNN")


def _understanding_count(n: int, target_dim: int, stride: int = 2, biases: bool = True, through_channels: bool = True,
                         convs_shrink: bool = True) -> int:
    """The understanding CNN's count by formula (3 convs 5x5 of 64 maps, Linear 128, Linear out), with mistakes."""
    total, channels, side = 0, 3, n
    for maps in (64, 64, 64):
        total += maps * ((channels if through_channels else 1) * 25 + biases)
        if convs_shrink:
            side = (side - 5) // stride + 1
        channels = maps
    flat = channels * side * side
    return total + flat * 128 + biases * 128 + 128 * target_dim + biases * target_dim


def check_understanding_parameter_count(understanding_parameter_count) -> None:
    """``understanding_parameter_count(image_size, target_dim)`` -> parameters of ``UnderstandingNet``."""
    for n, d in [(40, 4), (64, 4), (29, 12), (84, 6)]:
        got = _whole_number(call(understanding_parameter_count, n, d, name="understanding_parameter_count",
                                 rules=COUNT_RULES, references=_references("understanding_parameter_count")),
                            f"understanding_parameter_count({n}, {d})")
        want = count_parameters(UnderstandingNet(d, image_size=n))
        _expect_count(got, want, f"understanding_parameter_count({n}, {d})", [
            (_understanding_count(n, d, biases=False), "the count forgets the biases (one per map of each "
                                                       "convolution, one per output of each Linear)"),
            (_understanding_count(n, d, through_channels=False), "each 5x5 kernel spans all input channels: a "
             "convolution has maps * (in_channels * 25 + 1) parameters"),
            (_understanding_count(n, d, stride=1), "the flattened size forgets the stride: with stride 2 the maps "
             "shrink 40 -> 18 -> 7 -> 2, so 64 * 2 * 2 = 256 features for a 40-pixel picture"),
            (_understanding_count(n, d, convs_shrink=False), "the flattened size is 64 * side * side with the side "
             "after the three convolutions (2 for 40 pixels), not the picture's side"),
        ])
    passed("understanding_parameter_count", "agrees with count_parameters(UnderstandingNet(...)), 243,204 at 40 pixels")


def _written_conv2d(x, weight, bias, stride):
    k = weight.shape[-1]
    h, w = (x.shape[-2] - k) // stride + 1, (x.shape[-1] - k) // stride + 1
    out = torch.zeros(x.shape[0], weight.shape[0], h, w, dtype=x.dtype)
    for u in range(k):
        for v in range(k):
            patch = x[:, :, u:u + stride * (h - 1) + 1:stride, v:v + stride * (w - 1) + 1:stride]
            out = out + torch.einsum("bchw,mc->bmhw", patch, weight[:, :, u, v])
    return out + bias[None, :, None, None]


def _written_understanding_count(image_size, target_dim):
    side, channels, total = image_size, 3, 0
    for maps in (64, 64, 64):
        total += maps * (channels * 5 * 5 + 1)
        side = (side - 5) // 2 + 1
        channels = maps
    return total + channels * side * side * 128 + 128 + 128 * target_dim + target_dim


REFERENCE = {
    "conv_output_size": lambda n, kernel, stride, padding: (n + 2 * padding - kernel) // stride + 1,
    "conv2d_forward": _written_conv2d,
    "rnn_parameter_count": lambda input_size, hidden_size: hidden_size * (input_size + hidden_size) + 2 * hidden_size,
    "understanding_parameter_count": _written_understanding_count,
}
"""exercise name -> a correct answer"""


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers and the helpers they are made of."""
    own = {"conv_output_size": {"ch04._conv_size": _conv_size},
           "conv2d_forward": {"ch04._conv_by_slices": _conv_by_slices, "ch04._written_conv2d": _written_conv2d},
           "rnn_parameter_count": {},
           "understanding_parameter_count": {"ch04._understanding_count": _understanding_count,
                                             "ch04._written_understanding_count": _written_understanding_count,
                                             "mirrorlab.learning.understanding.flat_size": understanding.flat_size}}
    return {f"ch04.REFERENCE['{name}']": REFERENCE[name], **own[name]}


CHECKS = {"conv_output_size": check_conv_output_size, "conv2d_forward": check_conv2d_forward,
          "rnn_parameter_count": check_rnn_parameter_count,
          "understanding_parameter_count": check_understanding_parameter_count}
"""exercise name -> its check"""
