"""Checks for chapter 04, architectures: MLP, CNN, RNN (thesis 2.5, Table 5).

| exercise | the learner writes |
|---|---|
| ``conv_output_size(n, kernel, stride, padding)`` | a convolution's output side, e.g. 40 -> 18 for 5x5, stride 2 |
| ``mlp_parameter_count(sizes)`` | parameters of Linear layers sizes[0] -> sizes[1] -> ... |
| ``rnn_parameter_count(input_size, hidden_size)`` | parameters of one ``nn.RNN`` layer |
| ``understanding_parameter_count(image_size, target_dim)`` | the understanding CNN's parameters, by formula |

The references are torch's and mirrorlab's own: the shape a real
``nn.functional.conv2d`` makes, ``count_parameters`` of real ``nn.Linear``,
``nn.RNN`` and :class:`mirrorlab.understanding.UnderstandingNet` modules.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import math
import numbers

import torch
from torch import nn
from torch.nn import functional as F

from mirrorlab.exercises import call, expect_answer, fail, passed
from mirrorlab.networks import count_parameters
from mirrorlab.understanding import UnderstandingNet


def _whole_number(got, what: str) -> int:
    """The learner's count as an int; a float with a fraction means ``/`` where ``//`` belongs."""
    if isinstance(got, torch.Tensor) and got.numel() == 1:
        got = got.item()
    if isinstance(got, bool) or not isinstance(got, numbers.Real):
        fail(f"{what} should be a whole number, but it is a {type(got).__name__}")
    if got != int(got):
        fail(f"{what} is {got}, not a whole number: use floor division // (a kernel that does not fit is not applied)")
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
        got = _whole_number(call(conv_output_size, n, k, s, p, name="conv_output_size"),
                            f"conv_output_size({n}, {k}, {s}, {p})")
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


def check_mlp_parameter_count(mlp_parameter_count) -> None:
    """``mlp_parameter_count(sizes)`` -> parameters of Linear(sizes[0], sizes[1]), Linear(sizes[1], sizes[2]), ..."""
    for sizes in ([10, 256, 256, 2], [3, 4], [5, 8, 7, 1]):
        got = _whole_number(call(mlp_parameter_count, list(sizes), name="mlp_parameter_count"),
                            f"mlp_parameter_count({sizes})")
        layers = list(zip(sizes[:-1], sizes[1:]))
        want = count_parameters(nn.Sequential(*[nn.Linear(a, b) for a, b in layers]))
        _expect_count(got, want, f"mlp_parameter_count({sizes})", [
            (sum(a * b for a, b in layers), "the count forgets the biases: each Linear(a, b) has a * b weights and "
                                            "b biases"),
            (sum(a * b + a for a, b in layers), "a Linear(a, b) has one bias per output, b, not one per input"),
            (sum(a * b for a, b in layers) + sum(sizes), "the input has no bias: only the layers' outputs, "
                                                         "sizes[1:], get one"),
            (sum(a * b + b for a, b in layers[:-1]), "the count leaves out the last layer"),
        ])
    passed("mlp_parameter_count", "agrees with nn.Linear stacks, 10 -> 256 -> 256 -> 2 among them")


def check_rnn_parameter_count(rnn_parameter_count) -> None:
    """``rnn_parameter_count(input_size, hidden_size)`` -> parameters of ``nn.RNN(input_size, hidden_size)``."""
    for i, h in [(4, 8), (1, 16), (10, 3)]:
        got = _whole_number(call(rnn_parameter_count, i, h, name="rnn_parameter_count"),
                            f"rnn_parameter_count({i}, {h})")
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
        got = _whole_number(call(understanding_parameter_count, n, d, name="understanding_parameter_count"),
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


REFERENCE = {
    "conv_output_size": lambda n, kernel, stride, padding: (n + 2 * padding - kernel) // stride + 1,
    "mlp_parameter_count": lambda sizes: sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:])),
    "rnn_parameter_count": lambda input_size, hidden_size: hidden_size * (input_size + hidden_size) + 2 * hidden_size,
    "understanding_parameter_count": lambda image_size, target_dim: _understanding_count(image_size, target_dim),
}
"""exercise name -> a correct answer"""

CHECKS = {"conv_output_size": check_conv_output_size, "mlp_parameter_count": check_mlp_parameter_count,
          "rnn_parameter_count": check_rnn_parameter_count,
          "understanding_parameter_count": check_understanding_parameter_count}
"""exercise name -> its check"""
