"""Chapter 04's checks name the mistakes, and rule out counting with the real modules or
convolving with torch's own convolution."""
import pytest
import torch
from torch import nn
from torch.nn import functional as F

from conftest import rejects
from mirrorlab.course.exercises import ch04
from mirrorlab.learning.networks import count_parameters


def _understanding_without_stride(n, d):
    side = n
    for _ in range(3):
        side = side - 5 + 1
    return 3 * 25 * 64 + 64 + 2 * (64 * 25 * 64 + 64) + 64 * side * side * 128 + 128 + 128 * d + d


def _conv_flipped(x, weight, bias, stride):
    return ch04.REFERENCE["conv2d_forward"](x, weight.flip(-1, -2), bias, stride)


def _conv_stride_one(x, weight, bias, stride):
    return ch04.REFERENCE["conv2d_forward"](x, weight, bias, 1)


WRONG = [
    ("conv_output_size", lambda n, k, s, p: n + 2 * p - k + 1, "the output size formula forgets the stride"),
    ("conv_output_size", lambda n, k, s, p: (n - k) // s + 1, "forgets the padding"),
    ("conv_output_size", lambda n, k, s, p: (n + 2 * p - k) / s + 1, "not a whole number"),
    ("conv_output_size", lambda n, k, s, p: F.conv2d(torch.zeros(1, 1, n, n), torch.zeros(1, 1, k, k), stride=s,
                                                     padding=p).shape[-1], "uses `conv2d`"),
    ("conv_output_size", "18", "should be a function"),
    ("conv2d_forward", lambda x, w, b, s: F.conv2d(x, w, b, stride=s), "uses `conv2d`, which this exercise rules out"),
    ("conv2d_forward", _conv_flipped, "flips the kernel"),
    ("conv2d_forward", lambda x, w, b, s: ch04.REFERENCE["conv2d_forward"](x, w, 0 * b, s), "forgets the bias"),
    ("conv2d_forward", _conv_stride_one, "step the kernel by `stride` pixels"),
    ("conv2d_forward", lambda x, w, b, s: ch04.REFERENCE["conv2d_forward"](x.float(), w.float(), b.float(), s),
     "has dtype torch.float32, where the exercise asks for torch.float64"),
    ("rnn_parameter_count", lambda i, h: h * (i + h) + h, "two bias vectors"),
    ("rnn_parameter_count", lambda i, h: h * i + 2 * h, "forgets the recurrent weights"),
    ("rnn_parameter_count", lambda i, h: count_parameters(nn.RNN(i, h)), "count by formula"),
    ("understanding_parameter_count", _understanding_without_stride, "forgets the stride"),
    ("understanding_parameter_count", lambda n, d: 243_204, "understanding_parameter_count(64, 4) is 243204"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{n}-{w[:28]}" for n, _, w in WRONG])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch04.CHECKS[name], wrong, words, name)
