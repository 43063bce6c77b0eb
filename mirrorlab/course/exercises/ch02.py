"""Checks for chapter 02, neurons and activation functions (thesis 2.2-2.3).

Each ``check_NAME(fn)`` calls the learner's ``fn`` on a few inputs, compares it
with torch (``nn.functional.linear``, ``torch.sigmoid``, autograd for the
derivatives), recognises the usual mistakes, enforces what the text
forbids (F.linear, autograd, sigmoid and exp), and prints "correct: ..." or
raises :class:`~mirrorlab.course.exercises.ExerciseFailed`. The answers keep
their inputs' dtype (float64 in, float64 out) and may not call the check's own
answers (``REFERENCE``).

| exercise | the learner writes |
|---|---|
| ``dense_layer(x, W, b, phi)`` | one layer, ``phi(x @ W.T + b)`` (equation 2) |
| ``tanh_derivative(x)`` | ``1 - tanh(x)**2`` |
| ``relu_derivative(x)`` | 1 where x > 0, else 0, in x's float dtype |
| ``sigmoid_from_tanh(x)`` | the logistic function written with tanh (no sigmoid, no exp) |

``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import torch
from torch.nn import functional as F

from mirrorlab.course.exercises import (ExerciseFailed, Rules, call, expect_answer, expect_dtype, expect_same_dtype,
                                        fail, passed)

_BY_HAND = "write the formula with tensor operations, autograd is the reference the check compares with"
DENSE_RULES = Rules(forbidden={"linear": "write phi(x @ W.T + b) with a matrix product, nn.functional.linear is "
                                         "the reference the check compares with",
                               "Linear": "write phi(x @ W.T + b) with a matrix product"})
# torch's own backward formulas (torch.ops.aten.tanh_backward, ...) are autograd's, called by hand
DERIVATIVE_RULES = Rules(forbidden={n: _BY_HAND for n in ("backward", "grad", "autograd", "tanh_backward",
                                                          "threshold_backward", "sigmoid_backward")})


def _exp_by_pow(name, args, kwargs):
    """A power with a tensor exponent (torch.pow(e, -x), tensor(e) ** -x) is exp in disguise; x ** 2 is not."""
    exponent = args[1] if len(args) > 1 else kwargs.get("exponent")
    if name in ("pow", "float_power") and isinstance(exponent, torch.Tensor):
        return ("sigmoid_from_tanh raises a number to the power of a tensor, which is exp in disguise: write "
                "sigmoid with torch.tanh alone, stretched and shifted")
    return None


# silu(x) / x and glu hold a sigmoid; cosh - sinh is e^-x
SIGMOID_RULES = Rules(
    forbidden={name: "write sigmoid with torch.tanh alone, stretched and shifted"
               for name in ("sigmoid", "exp", "expm1", "exp2", "expit", "logistic", "softmax", "logsigmoid",
                            "__rpow__", "float_power", "silu", "glu", "sinh", "cosh", "ldexp")},
    required={"tanh": "sigmoid_from_tanh does not call torch.tanh: the exercise asks for sigmoid written with tanh"},
    watch=_exp_by_pow)


def _inputs() -> torch.Tensor:
    """float64 points from -6 to 6 that avoid 0 (ReLU's kink is checked on its own)."""
    return torch.linspace(-6, 6, 48, dtype=torch.float64)


def _keeps_dtype(got, x, what: str) -> None:
    """A float tensor must keep x's dtype: float32 for float64 inputs loses the digits the check compares (before
    the values, whose failure would not say why)."""
    if isinstance(got, torch.Tensor) and got.is_floating_point():
        expect_same_dtype(got, x, what)


def _autograd_derivative(f, x: torch.Tensor) -> torch.Tensor:
    """d f(x) / dx elementwise, by torch's autograd (the independent reference)."""
    x = x.clone().requires_grad_(True)
    f(x).sum().backward()
    return x.grad.detach()


def check_dense_layer(dense_layer) -> None:
    """``dense_layer(x, W, b, phi)`` for x (B, in), W (out, in), b (out,) -> (B, out)."""
    g = torch.Generator().manual_seed(2)
    for batch, n_in, n_out, phi in [(5, 3, 4, torch.tanh), (4, 6, 2, torch.relu), (3, 4, 4, torch.sigmoid)]:
        x = torch.randn(batch, n_in, generator=g, dtype=torch.float64)
        W = torch.randn(n_out, n_in, generator=g, dtype=torch.float64)
        b = torch.randn(n_out, generator=g, dtype=torch.float64)
        try:
            got = call(dense_layer, x, W, b, phi, name="dense_layer", rules=DENSE_RULES,
                       references=_references("dense_layer"))
        except ExerciseFailed as e:
            if "cannot be multiplied" in str(e) or "size of tensor" in str(e):
                fail("dense_layer's matrix product has the wrong shapes: W is (out, in) as in torch's nn.Linear, "
                     "so a batch x of shape (B, in) is multiplied by W.T")
            raise
        wrong = [(phi(x @ W.T) + b, "the bias goes inside the activation: phi(W x + b), not phi(W x) + b"),
                 (phi(x @ W.T), "dense_layer forgets the bias b"),
                 (x @ W.T + b, "dense_layer forgets the activation phi"),
                 (phi(x @ W + b) if n_in == n_out else None,
                  "W is (out, in) as in torch's nn.Linear: multiply by W.T, not W")]
        _keeps_dtype(got, x, "dense_layer")
        expect_answer(got, phi(F.linear(x, W, b)), f"dense_layer (with {phi.__name__})",
                      [w for w in wrong if w[0] is not None])
    passed("dense_layer", "agrees with phi(nn.functional.linear(x, W, b))")


def check_tanh_derivative(tanh_derivative) -> None:
    """``tanh_derivative(x)`` -> d tanh / dx, elementwise, same shape as ``x``."""
    x = _inputs()
    got = call(tanh_derivative, x, name="tanh_derivative", rules=DERIVATIVE_RULES,
               references=_references("tanh_derivative"))
    _keeps_dtype(got, x, "tanh_derivative")
    t, s = torch.tanh(x), torch.sigmoid(x)
    expect_answer(got, _autograd_derivative(torch.tanh, x), "tanh_derivative(x)", [
        (s * (1 - s), "this is the derivative of sigmoid, not tanh: tanh'(x) = 1 - tanh(x)^2"),
        (t, "this is tanh(x) itself, not its derivative"),
        (1 - t, "1 - tanh(x) forgets the square: tanh'(x) = 1 - tanh(x)^2"),
        (t ** 2 - 1, "the sign is flipped: tanh'(x) = 1 - tanh(x)^2, which is positive (tanh rises everywhere)"),
        (1 - x ** 2, "1 - x^2 squares the input; the formula squares tanh's output: 1 - tanh(x)^2"),
    ])
    passed("tanh_derivative", "agrees with torch autograd at 48 points in [-6, 6]")


def check_relu_derivative(relu_derivative) -> None:
    """``relu_derivative(x)`` -> 1.0 where x > 0, 0.0 where x <= 0 (torch's choice at 0)."""
    x = _inputs()
    got = call(relu_derivative, x, name="relu_derivative", rules=DERIVATIVE_RULES,
               references=_references("relu_derivative"))
    if getattr(got, "dtype", None) == torch.bool:
        fail("relu_derivative returns a tensor of booleans (x > 0): return a float tensor of x's dtype, "
             "for example with .to(x.dtype)")
    expect_dtype(got, x.dtype, "relu_derivative(x)", "return a float tensor of x's dtype")
    expect_answer(got, _autograd_derivative(torch.relu, x), "relu_derivative(x)", [
        (torch.relu(x), "this is ReLU(x) itself, not its slope: the slope is 1 for x > 0 and 0 for x < 0"),
        (torch.ones_like(x), "the slope is 0, not 1, for negative inputs: ReLU is flat there"),
        ((x < 0).double(), "the two sides are swapped: the slope is 1 for x > 0 and 0 for x < 0"),
        (x, "this is the identity x, not ReLU's slope (1 for x > 0, 0 for x < 0)"),
    ])
    zero = torch.zeros(3, dtype=torch.float64)
    at_zero = call(relu_derivative, zero, name="relu_derivative", rules=DERIVATIVE_RULES,
                   references=_references("relu_derivative"))
    expect_answer(at_zero, _autograd_derivative(torch.relu, zero), "relu_derivative(0)", [
        (torch.ones_like(zero), "at exactly x = 0 use slope 0, as torch's autograd does (x > 0, not x >= 0)"),
    ])
    passed("relu_derivative", "agrees with torch autograd, 0 at the kink included")


def check_sigmoid_from_tanh(sigmoid_from_tanh) -> None:
    """``sigmoid_from_tanh(x)`` -> the logistic function 1 / (1 + e^-x), written with tanh."""
    x = _inputs()
    got = call(sigmoid_from_tanh, x, name="sigmoid_from_tanh", rules=SIGMOID_RULES,
               references=_references("sigmoid_from_tanh"))
    _keeps_dtype(got, x, "sigmoid_from_tanh")
    expect_answer(got, torch.sigmoid(x), "sigmoid_from_tanh(x)", [
        ((1 + torch.tanh(x)) / 2, "tanh's argument must be halved: sigmoid(x) = (1 + tanh(x / 2)) / 2"),
        (torch.tanh(x / 2) / 2, "the shift is missing: (1 + tanh(x / 2)) / 2, so that the output lies in (0, 1)"),
        (1 + torch.tanh(x / 2), "divide by 2: 1 + tanh(x / 2) lies in (0, 2), sigmoid in (0, 1)"),
        (torch.tanh(x), "this is tanh(x) itself; stretch and shift it: (1 + tanh(x / 2)) / 2"),
    ])
    passed("sigmoid_from_tanh", "agrees with torch.sigmoid at 48 points in [-6, 6]")


REFERENCE = {
    "dense_layer": lambda x, W, b, phi: phi(x @ W.T + b),
    "tanh_derivative": lambda x: 1 - torch.tanh(x) ** 2,
    "relu_derivative": lambda x: (x > 0).to(x.dtype),
    "sigmoid_from_tanh": lambda x: (1 + torch.tanh(x / 2)) / 2,
}
"""exercise name -> a correct answer"""


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answer."""
    return {f"ch02.REFERENCE['{name}']": REFERENCE[name]}


CHECKS = {"dense_layer": check_dense_layer, "tanh_derivative": check_tanh_derivative,
          "relu_derivative": check_relu_derivative, "sigmoid_from_tanh": check_sigmoid_from_tanh}
"""exercise name -> its check"""
