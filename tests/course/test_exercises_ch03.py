"""Chapter 03's checks name the mistakes, and rule out autograd (torch.func too), torch.optim (its fused kernels
too), in-place steps, float32 results and calls of the check's own answers."""
import pytest
import torch

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch03

_BACKWARD = own_copy(ch03._reference_backward)  # the checks reject a call of the reference itself
_ADAM = own_copy(ch03._reference_adam)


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
    grads = _BACKWARD(x, y, W1, b1, W2, b2)
    return tuple(g * y.numel() for g in grads)


def _backward_transposed(x, y, W1, b1, W2, b2):
    dW1, db1, dW2, db2 = _BACKWARD(x, y, W1, b1, W2, b2)
    return dW1.T, db1, dW2, db2


def _backward_by_autograd(x, y, W1, b1, W2, b2):
    params = [p.clone().requires_grad_(True) for p in (W1, b1, W2, b2)]
    ((torch.tanh(x @ params[0].T + params[1]) @ params[2].T + params[3] - y) ** 2).mean().backward()
    return tuple(p.grad for p in params)


def _sgd_in_place(param, grad, buf, lr, momentum):
    buf.mul_(momentum).add_(grad)  # the right numbers, in the given tensors
    return param.sub_(lr * buf), buf


def _backward_by_jacrev(x, y, W1, b1, W2, b2):
    loss = lambda *p: ((torch.tanh(x @ p[0].T + p[1]) @ p[2].T + p[3] - y) ** 2).mean()  # noqa: E731
    return torch.func.jacrev(loss, argnums=(0, 1, 2, 3))(W1, b1, W2, b2)


def _backward_by_func_grad(x, y, W1, b1, W2, b2):
    from torch.func import grad as g

    return g(lambda *p: ((torch.tanh(x @ p[0].T + p[1]) @ p[2].T + p[3] - y) ** 2).mean(), argnums=(0, 1, 2, 3))(
        W1, b1, W2, b2)


def _backward_float32(x, y, W1, b1, W2, b2):
    return _BACKWARD(*(t.float() for t in (x, y, W1, b1, W2, b2)))


def _backward_in_place(x, y, W1, b1, W2, b2):
    h = torch.tanh(x @ W1.T + b1)
    d = (h @ W2.T + b2).sub_(y).mul_(2 / y.numel())
    y.copy_(d)  # the caller's targets now hold the output's gradient
    dz = (d @ W2) * (1 - h ** 2)
    return dz.T @ x, dz.sum(0), d.T @ h, d.sum(0)


def _backward_z_for_h(x, y, W1, b1, W2, b2):
    z = x @ W1.T + b1
    h = torch.tanh(z)
    d = 2 * (h @ W2.T + b2 - y) / y.numel()
    dz = (d @ W2) * (1 - h ** 2)
    return dz.T @ x, dz.sum(0), d.T @ z, d.sum(0)


def _backward_sigmoid_slope(x, y, W1, b1, W2, b2):
    h = torch.tanh(x @ W1.T + b1)
    d = 2 * (h @ W2.T + b2 - y) / y.numel()
    dz = (d @ W2) * h * (1 - h)
    return dz.T @ x, dz.sum(0), d.T @ h, d.sum(0)


def _backward_per_sample(x, y, W1, b1, W2, b2):
    grads = _BACKWARD(x, y, W1, b1, W2, b2)
    return tuple(g * y.shape[1] for g in grads)  # divided by the batch only


def _sgd_lr_in_buffer(p, g, b, lr, mu):
    b = mu * b + lr * g
    return p - b, b


def _sgd_fused(p, g, b, lr, mu):
    p, b = p.clone(), b.clone()
    torch._fused_sgd_([p], [g], [b], weight_decay=0.0, momentum=mu, lr=lr, dampening=0.0, nesterov=False,
                      maximize=False, is_first_step=False)
    return p, b


def _adam_fused(param, grad, m, v, t, lr, betas, eps):
    p, m, v = param.clone(), m.clone(), v.clone()
    torch._fused_adam_([p], [grad], [m], [v], [], [torch.tensor(float(t), dtype=torch.float64)], amsgrad=False,
                       lr=lr, beta1=betas[0], beta2=betas[1], weight_decay=0.0, eps=eps, maximize=False)
    return p, m, v


def _adam_from_t0(param, grad, m, v, t, lr, betas, eps):
    return _ADAM(param, grad, m, v, t - 1, lr, betas, eps)


def _adam_t_plus_one(param, grad, m, v, t, lr, betas, eps):
    return _ADAM(param, grad, m, v, t + 1, lr, betas, eps)


def _adam_in_place(param, grad, m, v, t, lr, betas, eps):
    m.mul_(betas[0]).add_((1 - betas[0]) * grad)  # the right moments, in the caller's tensors
    v.mul_(betas[1]).add_((1 - betas[1]) * grad ** 2)
    return param - lr * (m / (1 - betas[0] ** t)) / ((v / (1 - betas[1] ** t)).sqrt() + 1 * eps), m.clone(), v.clone()


def _adam_m_hat(param, grad, m, v, t, lr, betas, eps):
    new, m2, v2 = _ADAM(param, grad, m, v, t, lr, betas, eps)
    return new, m2 / (1 - betas[0] ** t), v2


def _not_written(*args):
    raise NotImplementedError()


WRONG = [
    ("manual_backward", _backward_without_tanh_slope, "forgets its derivative: multiply by 1 - h^2"),
    ("manual_backward", _backward_summed, "yours are sums"),
    ("manual_backward", _backward_transposed, "transpose it"),
    ("manual_backward", lambda *a: _BACKWARD(*a)[:3], "should return four gradients"),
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
    # the check's own answers and the helpers they are made of
    ("manual_backward", lambda *a: ch03.REFERENCE["manual_backward"](*a), "calls the reference answer"),
    ("manual_backward", lambda *a: ch03._gradients(*a), "calls the reference answer `ch03._gradients`"),
    ("sgd_momentum_step", lambda *a: ch03.REFERENCE["sgd_momentum_step"](*a), "calls the reference answer"),
    ("adam_step", lambda *a: ch03.REFERENCE["adam_step"](*a), "calls the reference answer `ch03._reference_adam`"),
    ("adam_step", lambda *a: ch03._adam(*a), "calls the reference answer `ch03._adam`"),
    # autograd and torch.optim by other doors
    ("manual_backward", _backward_by_jacrev, "which this exercise rules out"),
    ("manual_backward", _backward_by_func_grad, "uses `grad`, which this exercise rules out"),
    ("sgd_momentum_step", _sgd_fused, "runs torch's `_fused_sgd`, which this exercise rules out"),
    ("adam_step", _adam_fused, "runs torch's `_fused_adam`, which this exercise rules out"),
    # float32 for float64
    ("manual_backward", _backward_float32, "returns float32 for float64 inputs"),
    ("sgd_momentum_step", lambda p, g, b, lr, mu: (p.float() - lr * (mu * b + g).float(), (mu * b + g).float()),
     "returns float32 for float64 inputs"),
    ("adam_step", lambda *a: tuple(x.float() for x in _ADAM(*a)), "returns float32 for float64 inputs"),
    # in place
    ("manual_backward", _backward_in_place, "changed its argument `y` in place"),
    ("adam_step", _adam_in_place, "changed its argument `m` in place"),
    # the usual slips
    ("manual_backward", _backward_z_for_h, "dW2 uses the hidden layer's input z"),
    ("manual_backward", _backward_sigmoid_slope, "derivative of sigmoid"),
    ("manual_backward", _backward_per_sample, "not only over the"),
    ("manual_backward", lambda *a: tuple(-g for g in _BACKWARD(*a)), "the gradients have the wrong sign"),
    ("sgd_momentum_step", _sgd_lr_in_buffer, "the buffer holds lr * grad"),
    ("sgd_momentum_step", lambda p, g, b, lr, mu: (p - lr * b, mu * b + g), "the step uses the old buffer"),
    ("sgd_momentum_step", lambda p, g, b, lr, mu: (p + lr * (mu * b + g), mu * b + g), "the step goes uphill"),
    ("adam_step", _adam_from_t0, "t counts steps from 1"),
    ("adam_step", _adam_t_plus_one, "the bias correction uses t + 1"),
    ("adam_step", _adam_m_hat, "return the raw moment m"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{i}-{n}-{w[:24]}" for i, (n, _, w) in enumerate(WRONG)])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch03.CHECKS[name], wrong, words, name)


@pytest.mark.parametrize("name", list(ch03.CHECKS))
def test_the_reference_itself_is_rejected(name):
    rejects(ch03.CHECKS[name], ch03.REFERENCE[name], "calls the reference answer")


@pytest.mark.parametrize("name", list(ch03.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch03.CHECKS[name](own_copy(ch03.REFERENCE[name]))
    assert capsys.readouterr().out.startswith(f"correct: {name}")
