"""Chapter 02's checks name the mistakes, and enforce what the text asks: sigmoid from tanh
without sigmoid or exp (or what holds them), float slopes, no autograd, the inputs left unchanged and their
dtype kept, no call of the check's own answers."""
import math

import pytest
import torch
from torch import sigmoid as squash
from torch.nn import functional as F

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch02


def _sigmoid_slope(x):
    s = torch.sigmoid(x)
    return s * (1 - s)


def _tanh_slope_by_autograd(x):
    x = x.clone().requires_grad_(True)
    torch.tanh(x).sum().backward()
    return x.grad


def _dense_in_place(x, W, b, phi):
    return phi(x @ W.t_() + b)  # t_() transposes the caller's W itself, t() would not


def _relu_slope_in_place(x):
    return x.clamp_(min=0).sign()  # the right slopes, the caller's x clamped


def _sigmoid_in_place(x):
    return x.div_(2).tanh_().add_(1).div_(2)  # every step in the caller's tensor


def _tanh_slope_by_jacrev(x):
    return torch.func.jacrev(torch.tanh)(x).diagonal()


def _tanh_slope_by_aten(x):
    return torch.ops.aten.tanh_backward(torch.ones_like(x), torch.tanh(x))


def _relu_slope_by_aten(x):
    return torch.ops.aten.threshold_backward(torch.ones_like(x), x, 0.0)


WRONG = [
    ("dense_layer", lambda x, W, b, phi: phi(x @ W.T) + b, "the bias goes inside the activation"),
    ("dense_layer", lambda x, W, b, phi: phi(x @ W + b), "W is (out, in) as in torch's nn.Linear"),
    ("dense_layer", lambda x, W, b, phi: x @ W.T + b, "forgets the activation"),
    ("dense_layer", lambda x, W, b, phi: phi(F.linear(x, W, b)), "uses `linear`, which this exercise rules out"),
    ("tanh_derivative", _sigmoid_slope, "this is the derivative of sigmoid, not tanh"),
    ("tanh_derivative", lambda x: 1 - torch.tanh(x), "forgets the square"),
    ("tanh_derivative", lambda x: 1 - x ** 2, "squares the input"),
    ("tanh_derivative", lambda x: torch.cos(x), "tanh_derivative(x) is"),  # unrecognised: the values
    ("tanh_derivative", _tanh_slope_by_autograd, "which this exercise rules out"),
    ("tanh_derivative", lambda x: 1 - x.tanh_() ** 2, "changed its argument `x` in place"),
    ("relu_derivative", lambda x: torch.relu(x), "this is ReLU(x) itself"),
    ("relu_derivative", lambda x: (x >= 0).double(), "at exactly x = 0 use slope 0"),
    ("relu_derivative", lambda x: x > 0, "returns a tensor of booleans"),
    ("relu_derivative", lambda x: (x > 0).float(), "has dtype torch.float32, where the exercise asks for torch.float64"),
    ("sigmoid_from_tanh", lambda x: (1 + torch.tanh(x)) / 2, "tanh's argument must be halved"),
    ("sigmoid_from_tanh", lambda x: torch.tanh(x / 2) / 2, "the shift is missing"),
    # the right values, by the means the exercise forbids
    ("sigmoid_from_tanh", lambda x: torch.sigmoid(x), "uses `sigmoid`, which this exercise rules out"),
    ("sigmoid_from_tanh", lambda x: 1 / (1 + torch.exp(-x)), "uses `exp`, which this exercise rules out"),
    ("sigmoid_from_tanh", lambda x: squash(x), "runs torch's `sigmoid`"),  # an alias the code's names hide
    ("sigmoid_from_tanh", lambda x: 1 / (1 + math.e ** -x), "runs torch's number ** tensor"),
    ("sigmoid_from_tanh", lambda x: x.sigmoid() + 0 * torch.tanh(x), "uses `sigmoid`"),
    # the check's own answers, directly or through the dict
    ("dense_layer", lambda x, W, b, phi: ch02.REFERENCE["dense_layer"](x, W, b, phi), "calls the reference answer"),
    ("tanh_derivative", lambda x: ch02.REFERENCE["tanh_derivative"](x), "calls the reference answer"),
    ("relu_derivative", lambda x: ch02.REFERENCE["relu_derivative"](x), "calls the reference answer"),
    ("sigmoid_from_tanh", lambda x: ch02.REFERENCE["sigmoid_from_tanh"](x), "calls the reference answer"),
    # float32 for float64 inputs
    ("dense_layer", lambda x, W, b, phi: phi(x.float() @ W.float().T + b.float()), "returns float32 for float64"),
    ("tanh_derivative", lambda x: 1 - torch.tanh(x.float()) ** 2, "returns float32 for float64 inputs"),
    ("sigmoid_from_tanh", lambda x: (1 + torch.tanh(x.float() / 2)) / 2, "returns float32 for float64 inputs"),
    ("relu_derivative", lambda x: (x > 0).long(), "has dtype torch.int64, where the exercise asks for torch.float64"),
    # in-place changes
    ("dense_layer", _dense_in_place, "changed its argument `W` in place"),
    ("relu_derivative", _relu_slope_in_place, "changed its argument `x` in place"),
    ("sigmoid_from_tanh", _sigmoid_in_place, "changed its argument `x` in place"),
    # torch's own derivative, by another door than .backward()
    ("tanh_derivative", _tanh_slope_by_jacrev, "runs torch's `grad`, which this exercise rules out"),
    ("tanh_derivative", _tanh_slope_by_aten, "uses `tanh_backward`, which this exercise rules out"),
    ("relu_derivative", _relu_slope_by_aten, "uses `threshold_backward`, which this exercise rules out"),
    # sigmoid from what holds a sigmoid or an exp
    ("sigmoid_from_tanh", lambda x: 1 / (1 + torch.pow(math.e, -x)) + 0 * torch.tanh(x), "exp in disguise"),
    ("sigmoid_from_tanh", lambda x: 1 / (1 + torch.tensor(math.e, dtype=x.dtype) ** -x) + 0 * torch.tanh(x),
     "exp in disguise"),
    ("sigmoid_from_tanh", lambda x: F.silu(x) / x + 0 * torch.tanh(x), "uses `silu`, which this exercise rules out"),
    ("sigmoid_from_tanh", lambda x: F.glu(torch.stack([torch.ones_like(x), x]), 0)[0] + 0 * torch.tanh(x),
     "uses `glu`"),
    ("sigmoid_from_tanh", lambda x: 1 / (1 + torch.cosh(x) - torch.sinh(x)) + 0 * torch.tanh(x), "uses `sinh`"),
    ("sigmoid_from_tanh", lambda x: torch.nn.Sigmoid()(x) + 0 * torch.tanh(x), "runs torch's `sigmoid`"),
    # the usual slips
    ("dense_layer", lambda x, W, b, phi: phi(x @ W.T), "forgets the bias"),
    ("tanh_derivative", lambda x: torch.tanh(x) ** 2 - 1, "the sign is flipped"),
    ("relu_derivative", lambda x: (x < 0).double(), "the two sides are swapped"),
    ("relu_derivative", lambda x: torch.ones_like(x), "the slope is 0, not 1, for negative inputs"),
    ("sigmoid_from_tanh", lambda x: 1 + torch.tanh(x / 2), "divide by 2"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{i}-{n}-{w[:24]}" for i, (n, _, w) in enumerate(WRONG)])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch02.CHECKS[name], wrong, words, name)


def test_sigmoid_from_tanh_must_use_tanh():
    rejects(ch02.check_sigmoid_from_tanh, lambda x: torch.special.expit(x), "rules out", "sigmoid_from_tanh")
    rejects(ch02.check_sigmoid_from_tanh, lambda x: x * 0 + 0.5,
            "does not call torch.tanh", "sigmoid_from_tanh")


def test_answers_that_compute_the_same_pass(capsys):
    # other spellings of the same values: the checks compare values, not code
    ch02.check_dense_layer(lambda x, W, b, phi: phi(torch.addmm(b, x, W.T)))
    ch02.check_tanh_derivative(lambda x: 1 / torch.cosh(x) ** 2)
    ch02.check_relu_derivative(lambda x: torch.heaviside(x, torch.zeros_like(x)))
    ch02.check_sigmoid_from_tanh(lambda x: 0.5 * torch.tanh(0.5 * x) + 0.5)
    assert capsys.readouterr().out.count("correct") == 4


@pytest.mark.parametrize("name", list(ch02.CHECKS))
def test_the_reference_itself_is_rejected(name):
    rejects(ch02.CHECKS[name], ch02.REFERENCE[name], "calls the reference answer")


@pytest.mark.parametrize("name", list(ch02.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch02.CHECKS[name](own_copy(ch02.REFERENCE[name]))
    assert capsys.readouterr().out.startswith(f"correct: {name}")
