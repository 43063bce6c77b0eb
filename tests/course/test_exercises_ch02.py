"""Chapter 02's checks name the mistakes, and enforce what the text asks: sigmoid from tanh
without sigmoid or exp, float slopes, no autograd, the inputs left unchanged."""
import math

import pytest
import torch
from torch import sigmoid as squash
from torch.nn import functional as F

from conftest import rejects
from mirrorlab.course.exercises import ch02


def _sigmoid_slope(x):
    s = torch.sigmoid(x)
    return s * (1 - s)


def _tanh_slope_by_autograd(x):
    x = x.clone().requires_grad_(True)
    torch.tanh(x).sum().backward()
    return x.grad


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
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{n}-{w[:28]}" for n, _, w in WRONG])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch02.CHECKS[name], wrong, words, name)


def test_sigmoid_from_tanh_must_use_tanh():
    rejects(ch02.check_sigmoid_from_tanh, lambda x: torch.special.expit(x), "rules out", "sigmoid_from_tanh")
    rejects(ch02.check_sigmoid_from_tanh, lambda x: x * 0 + 0.5,
            "does not call torch.tanh", "sigmoid_from_tanh")
