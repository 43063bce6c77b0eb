"""Chapter 04's checks name the mistakes, and rule out counting with the real modules or
convolving with any of torch's convolutions, floats for sizes and counts, and calls of the check's own answers."""
import pytest
import torch
from torch import nn
from torch.nn import functional as F
from torch.nn.functional import conv3d as volume

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch04
from mirrorlab.learning.networks import count_parameters
from mirrorlab.learning.understanding import UnderstandingNet as Net

_CONV = own_copy(ch04._written_conv2d)  # the checks reject a call of the reference itself
_COUNT = own_copy(ch04._written_understanding_count)


def _understanding_without_stride(n, d):
    side = n
    for _ in range(3):
        side = side - 5 + 1
    return 3 * 25 * 64 + 64 + 2 * (64 * 25 * 64 + 64) + 64 * side * side * 128 + 128 + 128 * d + d


def _conv_flipped(x, weight, bias, stride):
    return _CONV(x, weight.flip(-1, -2), bias, stride)


def _conv_stride_one(x, weight, bias, stride):
    return _CONV(x, weight, bias, 1)


def _conv_by_conv3d(x, w, b, s):
    return F.conv3d(x[:, :, None], w[:, :, None], b, stride=(1, s, s))[:, :, 0]


def _conv_by_conv1d(x, w, b, s):
    # each output row: a 1-D convolution over the k input rows' channels stacked, still torch's convolution
    k = w.shape[-1]
    rows = [F.conv1d(x[:, :, i:i + k].reshape(x.shape[0], -1, x.shape[-1]), w.reshape(w.shape[0], -1, k), b,
                     stride=s) for i in range(0, x.shape[-2] - k + 1, s)]
    return torch.stack(rows, 2)


def _conv_in_place(x, w, b, s):
    out = _CONV(x, w, b, s)
    x.zero_()  # the caller's picture is gone
    return out


def _conv_transposed_kernel(x, w, b, s):
    return _CONV(x, w.transpose(-1, -2), b, s)


def _rnn_by_a_cell(i, h):
    cell = nn.RNNCell(i, h)  # the same four tensors as nn.RNN, counted through the state dict
    return sum(v.nelement() for v in cell.state_dict().values())


def _rnn_by_shapes(i, h):
    rnn = torch.nn.RNN(i, h)
    return sum(int(torch.tensor(p.shape).prod()) for p in rnn.all_weights[0])


def _understanding_by_alias(n, d):
    return sum(p.nelement() for p in Net(d, image_size=n).state_dict().values())


def _understanding_by_flat_size(n, d):
    from mirrorlab.learning.understanding import conv_stack, flat_size

    return 3 * 25 * 64 + 64 + 2 * (64 * 25 * 64 + 64) + flat_size(conv_stack(3, (64, 64, 64)), 3, n) * 128 + 128 \
        + 128 * d + d


def _understanding_no_channels(n, d):
    side, total = n, 0
    for _ in range(3):
        total += 64 * (25 + 1)
        side = (side - 5) // 2 + 1
    return total + 64 * side * side * 128 + 128 + 128 * d + d


WRONG = [
    ("conv_output_size", lambda n, k, s, p: n + 2 * p - k + 1, "the output size formula forgets the stride"),
    ("conv_output_size", lambda n, k, s, p: (n - k) // s + 1, "forgets the padding"),
    ("conv_output_size", lambda n, k, s, p: (n + 2 * p - k) / s + 1, "not a whole number"),
    ("conv_output_size", lambda n, k, s, p: F.conv2d(torch.zeros(1, 1, n, n), torch.zeros(1, 1, k, k), stride=s,
                                                     padding=p).shape[-1], "uses `conv2d`"),
    ("conv_output_size", "18", "should be a function"),
    ("conv2d_forward", lambda x, w, b, s: F.conv2d(x, w, b, stride=s), "uses `conv2d`, which this exercise rules out"),
    ("conv2d_forward", _conv_flipped, "flips the kernel"),
    ("conv2d_forward", lambda x, w, b, s: _CONV(x, w, 0 * b, s), "forgets the bias"),
    ("conv2d_forward", _conv_stride_one, "step the kernel by `stride` pixels"),
    ("conv2d_forward", lambda x, w, b, s: _CONV(x.float(), w.float(), b.float(), s),
     "has dtype torch.float32, where the exercise asks for torch.float64"),
    ("rnn_parameter_count", lambda i, h: h * (i + h) + h, "two bias vectors"),
    ("rnn_parameter_count", lambda i, h: h * i + 2 * h, "forgets the recurrent weights"),
    ("rnn_parameter_count", lambda i, h: count_parameters(nn.RNN(i, h)), "count by formula"),
    ("understanding_parameter_count", _understanding_without_stride, "forgets the stride"),
    ("understanding_parameter_count", lambda n, d: 243_204, "understanding_parameter_count(64, 4) is 243204"),
    # the check's own answers and helpers
    ("conv_output_size", lambda *a: ch04.REFERENCE["conv_output_size"](*a), "calls the reference answer"),
    ("conv_output_size", lambda *a: ch04._conv_size(*a), "calls the reference answer `ch04._conv_size`"),
    ("conv2d_forward", lambda *a: ch04.REFERENCE["conv2d_forward"](*a), "calls the reference answer"),
    ("conv2d_forward", lambda *a: ch04._conv_by_slices(*a), "calls the reference answer `ch04._conv_by_slices`"),
    ("rnn_parameter_count", lambda *a: ch04.REFERENCE["rnn_parameter_count"](*a), "calls the reference answer"),
    ("understanding_parameter_count", lambda *a: ch04.REFERENCE["understanding_parameter_count"](*a),
     "calls the reference answer"),
    ("understanding_parameter_count", lambda *a: ch04._understanding_count(*a),
     "calls the reference answer `ch04._understanding_count`"),
    # torch's convolution by other doors
    ("conv2d_forward", _conv_by_conv3d, "uses `conv3d`, which this exercise rules out"),
    ("conv2d_forward", _conv_by_conv1d, "uses `conv1d`, which this exercise rules out"),
    ("conv2d_forward", lambda x, w, b, s: volume(x[:, :, None], w[:, :, None], b, stride=(1, s, s))[:, :, 0],
     "runs torch's `conv3d`, which this exercise rules out"),  # an alias the code's names hide
    ("conv2d_forward", lambda x, w, b, s: torch.ops.aten.convolution(x, w, b, [s, s], [0, 0], [1, 1], False, [0, 0],
                                                                     1), "which this exercise rules out"),
    ("conv_output_size", lambda n, k, s, p: F.conv1d(torch.zeros(1, 1, n), torch.zeros(1, 1, k), stride=s,
                                                     padding=p).shape[-1], "runs torch's `conv1d`"),
    # a count that builds the network, whatever names lead to it
    ("rnn_parameter_count", _rnn_by_a_cell, "count by formula"),
    ("rnn_parameter_count", _rnn_by_shapes, "count by formula"),
    ("understanding_parameter_count", _understanding_by_alias, "count by formula"),
    ("understanding_parameter_count", _understanding_by_flat_size, "count by formula"),
    # the wrong type
    ("conv_output_size", lambda n, k, s, p: float((n + 2 * p - k) // s + 1), "the float 18.0: return an int"),
    ("conv_output_size", lambda n, k, s, p: (n + 2 * p - k) / s // 1 + 1, "return an int"),
    ("rnn_parameter_count", lambda i, h: h * (i + h) + 2.0 * h, "return an int"),
    ("conv2d_forward", lambda x, w, b, s: _CONV(x, w, b, s).numpy(), "should return a torch tensor"),
    # in place, and the usual slips
    ("conv2d_forward", _conv_in_place, "changed its argument `x` in place"),
    ("conv2d_forward", _conv_transposed_kernel, "transposes the kernel"),
    ("conv_output_size", lambda n, k, s, p: (n + p - k) // s + 1, "n + 2 padding, not n + padding"),
    ("conv_output_size", lambda n, k, s, p: (n + 2 * p - k) // s, "forgets the + 1"),
    ("rnn_parameter_count", lambda i, h: h * (i + h), "forgets the biases"),
    ("understanding_parameter_count", _understanding_no_channels, "spans all input channels"),
    ("understanding_parameter_count", lambda n, d: _COUNT(n, d) - 3 * 64 - 128 - d, "forgets the biases"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{i}-{n}-{w[:24]}" for i, (n, _, w) in enumerate(WRONG)])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch04.CHECKS[name], wrong, words, name)


def test_an_equivalent_convolution_passes(capsys):
    # a loop over the output pixels instead of the kernel's offsets: the check compares values, not the loop
    def by_pixels(x, w, b, s):
        k = w.shape[-1]
        side = (x.shape[-1] - k) // s + 1
        out = torch.empty(x.shape[0], w.shape[0], side, side, dtype=x.dtype)
        for i in range(side):
            for j in range(side):
                out[:, :, i, j] = torch.einsum("bcuv,mcuv->bm", x[:, :, s * i:s * i + k, s * j:s * j + k], w) + b
        return out

    ch04.check_conv2d_forward(by_pixels)
    assert capsys.readouterr().out.startswith("correct: conv2d_forward")


@pytest.mark.parametrize("name", list(ch04.CHECKS))
def test_the_reference_itself_is_rejected(name):
    rejects(ch04.CHECKS[name], ch04.REFERENCE[name], "calls the reference answer")


@pytest.mark.parametrize("name", list(ch04.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch04.CHECKS[name](own_copy(ch04.REFERENCE[name]))
    assert capsys.readouterr().out.startswith(f"correct: {name}")
