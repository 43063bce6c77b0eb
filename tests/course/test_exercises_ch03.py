"""Chapter 03's checks name the mistakes, and rule out autograd, torch.optim and in-place steps."""
import pytest
import torch

from conftest import rejects
from mirrorlab.course.exercises import ch03


def _adam_without_bias_correction(param, grad, m, v, t, lr, betas, eps):
    m = betas[0] * m + (1 - betas[0]) * grad
    v = betas[1] * v + (1 - betas[1]) * grad ** 2
    return param - lr * m / (v.sqrt() + eps), m, v


def _adam_thesis_typo(param, grad, m, v, t, lr, betas, eps):
    m2 = betas[0] * m + (1 - betas[0]) * grad
    v = betas[0] * v + (1 - betas[0]) * grad ** 2  # equation 8 as printed: beta1
    return param - lr * (m2 / (1 - betas[0] ** t)) / ((v / (1 - betas[1] ** t)).sqrt() + eps), m2, v


def _adam_eps_inside(param, grad, m, v, t, lr, betas, eps):
    m = betas[0] * m + (1 - betas[0]) * grad
    v = betas[1] * v + (1 - betas[1]) * grad ** 2
    return param - lr * (m / (1 - betas[0] ** t)) / (v / (1 - betas[1] ** t) + eps).sqrt(), m, v


def _adam_by_torch(param, grad, m, v, t, lr, betas, eps):
    p = param.clone().requires_grad_(True)
    opt = torch.optim.Adam([p], lr=lr, betas=betas, eps=eps)
    p.grad = grad
    opt.step()
    return p.detach(), m, v


def _backward_without_tanh_slope(x, y, W1, b1, W2, b2):
    h = torch.tanh(x @ W1.T + b1)
    d = 2 * (h @ W2.T + b2 - y) / y.numel()
    dz = d @ W2  # forgets * (1 - h ** 2)
    return dz.T @ x, dz.sum(0), d.T @ h, d.sum(0)


def _backward_summed(x, y, W1, b1, W2, b2):
    grads = ch03.REFERENCE["manual_backward"](x, y, W1, b1, W2, b2)
    return tuple(g * y.numel() for g in grads)


def _backward_transposed(x, y, W1, b1, W2, b2):
    dW1, db1, dW2, db2 = ch03.REFERENCE["manual_backward"](x, y, W1, b1, W2, b2)
    return dW1.T, db1, dW2, db2


def _backward_by_autograd(x, y, W1, b1, W2, b2):
    params = [p.clone().requires_grad_(True) for p in (W1, b1, W2, b2)]
    ((torch.tanh(x @ params[0].T + params[1]) @ params[2].T + params[3] - y) ** 2).mean().backward()
    return tuple(p.grad for p in params)


def _sgd_in_place(param, grad, buf, lr, momentum):
    buf.mul_(momentum).add_(grad)  # the right numbers, in the given tensors
    return param.sub_(lr * buf), buf


def _not_written(*args):
    raise NotImplementedError()


WRONG = [
    ("manual_backward", _backward_without_tanh_slope, "forgets its derivative: multiply by 1 - h^2"),
    ("manual_backward", _backward_summed, "yours are sums"),
    ("manual_backward", _backward_transposed, "transpose it"),
    ("manual_backward", lambda *a: ch03.REFERENCE["manual_backward"](*a)[:3], "should return four gradients"),
    ("manual_backward", _backward_by_autograd, "uses `backward`, which this exercise rules out"),
    ("sgd_momentum_step", lambda p, g, b, lr, mu: (p - lr * (mu * b + (1 - mu) * g), mu * b + (1 - mu) * g),
     "not an average with weight (1 - momentum)"),
    ("sgd_momentum_step", lambda p, g, b, lr, mu: (p - lr * g, mu * b + g), "the step uses the gradient"),
    ("sgd_momentum_step", _sgd_in_place, "changed its argument `param` in place"),
    ("adam_step", _adam_without_bias_correction, "the bias correction of Adam is missing"),
    ("adam_step", _adam_thesis_typo, "v decays with beta2, not beta1"),
    ("adam_step", _adam_eps_inside, "eps goes outside the square root"),
    ("adam_step", _adam_by_torch, "uses `optim`, which this exercise rules out"),
    ("adam_step", _not_written, "adam_step is not written yet"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{n}-{w[:28]}" for n, _, w in WRONG])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch03.CHECKS[name], wrong, words, name)
