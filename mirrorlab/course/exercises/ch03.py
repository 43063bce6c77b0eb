"""Checks for chapter 03, backpropagation, SGD and Adam (thesis 2.4, equations 6-11).

| exercise | the learner writes |
|---|---|
| ``manual_backward(x, y, W1, b1, W2, b2)`` | the four gradients of a one-hidden-layer tanh net's MSE loss |
| ``sgd_momentum_step(param, grad, buf, lr, momentum)`` | one step of torch's SGD with momentum |
| ``adam_step(param, grad, m, v, t, lr, betas, eps)`` | one step of Adam (equations 7-11) |

The references are torch's own: autograd for the gradients, and
``torch.optim.SGD`` / ``torch.optim.Adam`` run side by side with the learner's
step on the same gradients, compared after every step. Each check also
rejects what the text rules out: autograd in the backward pass, torch.optim in
the steps (its fused kernels too), changing the given tensors in place, results
in another dtype than the inputs' (float32 for float64), and calling the check's
own answers. ``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import torch

from mirrorlab.course.exercises import Rules, call, expect_answer, expect_same_dtype, fail, is_close, passed

# torch.func's transforms (jacrev, grad) run autograd's `grad`, which the names catch when the call runs
BACKWARD_RULES = Rules(forbidden={n: "apply the chain rule with tensor arithmetic, autograd is what the check "
                                     "compares with" for n in ("backward", "grad", "autograd", "vjp", "jacobian",
                                                               "jacrev", "jacfwd")})
_OPTIM = "write the step with tensor arithmetic, torch.optim is what the check compares with"


def _optimiser_kernel(name, args, kwargs):
    """torch.optim's fused and foreach kernels (torch._fused_adam_, ...) are torch.optim's step under another name."""
    if "adam" in name.lower() or "sgd" in name.lower():
        return f"your step runs torch's `{name}`, which this exercise rules out: {_OPTIM}"
    return None


OPTIM_RULES = Rules(forbidden={n: _OPTIM for n in ("optim", "SGD", "Adam")}, watch=_optimiser_kernel)


def _same_dtypes(got, like, what: str) -> None:
    """Each float tensor of ``got`` keeps the inputs' dtype (float64 in, float64 out: float32 loses digits)."""
    for value in got:
        if isinstance(value, torch.Tensor) and value.is_floating_point():
            expect_same_dtype(value, like, what)


# ---------------------------------------------------------------- backpropagation

def _forward(x, W1, b1, W2, b2):
    """The chapter's net: h = tanh(x W1^T + b1), y_hat = h W2^T + b2; returns (z, h, y_hat)."""
    z = x @ W1.T + b1
    h = torch.tanh(z)
    return z, h, h @ W2.T + b2


def _gradients(x, y, W1, b1, W2, b2, scale=None, through_tanh=None, hidden_for_dW2=None):
    """The chain rule, with the ways to get it wrong as options (for recognising mistakes)."""
    z, h, y_hat = _forward(x, W1, b1, W2, b2)
    d_y = (2 if scale is None else scale) * (y_hat - y) / (y.numel() if scale is None else 1)
    dW2 = d_y.T @ (h if hidden_for_dW2 is None else hidden_for_dW2(z, h))
    db2 = d_y.sum(0)
    d_h = d_y @ W2
    d_z = d_h * ((1 - h ** 2) if through_tanh is None else through_tanh(z, h))
    return d_z.T @ x, d_z.sum(0), dW2, db2


def _net(generator, batch, n_in, hidden, n_out):
    shapes = [(batch, n_in), (batch, n_out), (hidden, n_in), (hidden,), (n_out, hidden), (n_out,)]
    return [torch.randn(*s, generator=generator, dtype=torch.float64) for s in shapes]


def check_manual_backward(manual_backward) -> None:
    """``manual_backward(x, y, W1, b1, W2, b2)`` -> (dW1, db1, dW2, db2) of ``((y_hat - y)**2).mean()``."""
    g = torch.Generator().manual_seed(3)
    names = ("dW1", "db1", "dW2", "db2")
    for batch, n_in, hidden, n_out in [(8, 3, 5, 2), (6, 1, 4, 1)]:
        x, y, W1, b1, W2, b2 = _net(g, batch, n_in, hidden, n_out)
        got = call(manual_backward, x, y, W1, b1, W2, b2, name="manual_backward", rules=BACKWARD_RULES,
                   references=_references("manual_backward"))
        if not isinstance(got, (tuple, list)) or len(got) != 4:
            fail("manual_backward should return four gradients, the tuple (dW1, db1, dW2, db2)")
        _same_dtypes(got, x, "manual_backward")
        params = [p.clone().requires_grad_(True) for p in (W1, b1, W2, b2)]
        ((_forward(x, *params)[2] - y) ** 2).mean().backward()
        want = [p.grad for p in params]
        for name, gg, w in zip(names, got, want):
            shape = tuple(torch.as_tensor(gg).shape)
            if w.ndim == 2 and shape == tuple(w.shape)[::-1] and shape != tuple(w.shape):
                fail(f"{name} has shape {shape} but its parameter is {tuple(w.shape)}: a gradient has its parameter's "
                     f"shape, so transpose it")
        n = y.numel()
        whole = [
            (_gradients(x, y, W1, b1, W2, b2, scale=1 / n), "the factor 2 from the derivative of the square is missing"),
            (_gradients(x, y, W1, b1, W2, b2, scale=2), "the loss is a mean, so every gradient is divided by the number "
                                                          f"of entries of y (here {n}); yours are sums"),
            (_gradients(x, y, W1, b1, W2, b2, scale=2 / batch),
             f"the loss averages over all {n} entries of y, like F.mse_loss, not only over the {batch} samples"),
            (_gradients(x, y, W1, b1, W2, b2, scale=-2 / n), "the gradients have the wrong sign: they point uphill; "
                                                              "the optimiser is what steps against them"),
        ]
        for value, sentence in whole:
            if all(is_close(a, b) for a, b in zip(got, value)) and not all(is_close(a, b) for a, b in zip(got, want)):
                fail(sentence)
        # the output layer first: its mistakes would spoil the hidden layer's gradients too
        expect_answer(got[3], want[3], "db2")
        expect_answer(got[2], want[2], "dW2", [
            (_gradients(x, y, W1, b1, W2, b2, hidden_for_dW2=lambda z, h: z)[2],
             "dW2 uses the hidden layer's input z; it needs its output h = tanh(z)"),
        ])
        tanh_mistakes = [
            (lambda z, h: 1.0, "going back through tanh forgets its derivative: multiply by 1 - h^2"),
            (lambda z, h: 1 - z ** 2, "tanh's derivative is 1 - tanh(z)^2 = 1 - h^2, not 1 - z^2"),
            (lambda z, h: h * (1 - h), "h (1 - h) is the derivative of sigmoid; for tanh it is 1 - h^2"),
        ]
        for i in (1, 0):
            expect_answer(got[i], want[i], names[i], [
                (_gradients(x, y, W1, b1, W2, b2, through_tanh=f)[i], sentence) for f, sentence in tanh_mistakes])
    passed("manual_backward", "all four gradients agree with torch autograd")


# ---------------------------------------------------------------- optimisers

def _gradient_sequence(seed: int, steps: int, size: int) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(size, generator=g, dtype=torch.float64) for _ in range(steps)]


def _start(seed: int, size: int) -> torch.Tensor:
    return torch.randn(size, generator=torch.Generator().manual_seed(seed + 100), dtype=torch.float64)


def _two(got, name: str, what: str):
    if not isinstance(got, (tuple, list)) or len(got) != 2:
        fail(f"{name} should return the pair ({what})")
    return got


def check_sgd_momentum_step(sgd_momentum_step) -> None:
    """``sgd_momentum_step(param, grad, buf, lr, momentum)`` -> (new param, new buf), as torch.optim.SGD."""
    # lr != 1 - momentum: an average (1 - momentum) grad and lr * grad in the buffer then differ
    for seed, lr, momentum in [(0, 0.2, 0.9), (1, 0.05, 0.5)]:
        grads = _gradient_sequence(seed, 5, 6)
        p = _start(seed, 6).requires_grad_(True)
        opt = torch.optim.SGD([p], lr=lr, momentum=momentum)
        param, buf = p.detach().clone(), torch.zeros(6, dtype=torch.float64)
        for step, grad in enumerate(grads, 1):
            got_param, got_buf = _two(call(sgd_momentum_step, param.clone(), grad.clone(), buf.clone(), lr, momentum,
                                           name="sgd_momentum_step", rules=OPTIM_RULES,
                                           references=_references("sgd_momentum_step")),
                                      "sgd_momentum_step", "new param, new buf")
            _same_dtypes((got_param, got_buf), param, "sgd_momentum_step")
            p.grad = grad.clone()
            opt.step()
            want_buf, want_param = opt.state[p]["momentum_buffer"], p.detach()
            at = f" at step {step} (lr={lr}, momentum={momentum})"
            expect_answer(got_buf, want_buf, "the new buffer" + at, [
                (momentum * buf + (1 - momentum) * grad, "torch's momentum adds the whole gradient, "
                 "buf = momentum * buf + grad, not an average with weight (1 - momentum)"),
                (buf, "the buffer comes back unchanged: buf = momentum * buf + grad"),
                (grad, "the buffer forgets its past: buf = momentum * buf + grad"),
                (momentum * buf + lr * grad, "the buffer holds lr * grad: torch's buffer is momentum * buf + grad, "
                 "and lr multiplies it in the step, param - lr * buf"),
            ])
            expect_answer(got_param, want_param, "the new param" + at, [
                (param - lr * grad, "the step uses the gradient; with momentum it uses the new buffer: "
                 "param - lr * buf"),
                (param - lr * buf, "the step uses the old buffer: update buf first, then step with the new one"),
                (param + lr * want_buf, "the step goes uphill: param - lr * buf, against the gradient"),
            ])
            param, buf = want_param.clone(), want_buf.clone()
    passed("sgd_momentum_step", "5 steps each with 2 settings agree with torch.optim.SGD")


def _adam(param, grad, m, v, t, lr, betas, eps, correct=True, beta_v=None, square=True, eps_inside=False,
          root=True):
    """Adam's step (equations 7-11), with the ways to get it wrong as options."""
    b1, b2 = betas
    m = b1 * m + (1 - b1) * grad
    bv = b2 if beta_v is None else beta_v
    v = bv * v + (1 - bv) * (grad ** 2 if square else grad)
    m_hat = m / (1 - b1 ** t) if correct else m
    v_hat = v / (1 - b2 ** t) if correct else v
    denom = (v_hat + eps).sqrt() if eps_inside else (v_hat.sqrt() + eps if root else v_hat + eps)
    return param - lr * m_hat / denom, m, v


def check_adam_step(adam_step) -> None:
    """``adam_step(param, grad, m, v, t, lr, betas, eps)`` -> (new param, new m, new v), as torch.optim.Adam.

    ``t`` counts steps from 1; ``m`` and ``v`` are the raw (not bias-corrected) moments.
    """
    for seed, lr, betas, eps in [(0, 0.1, (0.9, 0.999), 1e-8), (1, 0.05, (0.8, 0.99), 0.1)]:
        grads = _gradient_sequence(seed, 6, 6)
        p = _start(seed, 6).requires_grad_(True)
        opt = torch.optim.Adam([p], lr=lr, betas=betas, eps=eps)
        param, m, v = p.detach().clone(), torch.zeros(6, dtype=torch.float64), torch.zeros(6, dtype=torch.float64)
        b1, b2 = betas
        for t, grad in enumerate(grads, 1):
            got = call(adam_step, param.clone(), grad.clone(), m.clone(), v.clone(), t, lr, betas, eps,
                       name="adam_step", rules=OPTIM_RULES, references=_references("adam_step"))
            if not isinstance(got, (tuple, list)) or len(got) != 3:
                fail("adam_step should return the triple (new param, new m, new v)")
            _same_dtypes(got, param, "adam_step")
            if t == 1 and isinstance(got[0], torch.Tensor) and not bool(torch.isfinite(got[0]).all()):
                fail("adam_step's first step is not finite: t counts steps from 1, so the bias correction divides "
                     "by 1 - beta**t, which is 0 for t = 0")
            p.grad = grad.clone()
            opt.step()
            state = opt.state[p]
            want_param, want_m, want_v = p.detach(), state["exp_avg"], state["exp_avg_sq"]
            args = (param, grad, m, v, t, lr, betas, eps)
            at = f" at step t={t} (lr={lr}, betas={betas}, eps={eps})"
            m_hat = (want_m / (1 - b1 ** t), "return the raw moment m, not the bias-corrected m_hat (m_hat is "
                                             "recomputed from m at every step)")
            m_mistakes = [(b1 * m + grad, "the new gradient enters m with weight (1 - beta1): m = beta1 m + "
                                          "(1 - beta1) g"),
                          (b2 * m + (1 - b2) * grad, "m decays with beta1, not beta2")]
            # at t = 1 m_hat is g, as is beta1 m + g: a right step says m was right, and m_hat returned
            right_step = is_close(got[0], want_param)
            expect_answer(got[1], want_m, "the new m" + at,
                          [m_hat] + m_mistakes if right_step else m_mistakes + [m_hat])
            expect_answer(got[2], want_v, "the new v" + at, [
                (_adam(*args, beta_v=b1)[2], "v decays with beta2, not beta1 (the thesis's equation 8 has this "
                 "typo): v = beta2 v + (1 - beta2) g^2"),
                (_adam(*args, square=False)[2], "v averages the squared gradient: v = beta2 v + (1 - beta2) g^2"),
                (want_v / (1 - b2 ** t), "return the raw moment v, not the bias-corrected v_hat"),
            ])
            expect_answer(got[0], want_param, "the new param" + at, [
                (_adam(*args, correct=False)[0], "the bias correction of Adam is missing: divide m by (1 - beta1^t) "
                 "and v by (1 - beta2^t) before the step"),
                (_adam(*args, eps_inside=True)[0], "eps goes outside the square root: sqrt(v_hat) + eps"),
                (_adam(*args, root=False)[0], "divide by the square root of v_hat, not by v_hat itself"),
                (2 * param - want_param, "the step goes uphill: param - lr * m_hat / (sqrt(v_hat) + eps)"),
                (param - lr * grad, "this is a plain SGD step; Adam steps by lr * m_hat / (sqrt(v_hat) + eps)"),
                (_adam(*args[:4], t + 1, *args[5:])[0], "the bias correction uses t + 1: t is already this step's "
                 "number (1 for the first), so divide by 1 - beta**t"),
            ])
            param, m, v = want_param.clone(), want_m.clone(), want_v.clone()
    passed("adam_step", "6 steps each with 2 settings agree with torch.optim.Adam")


def _reference_backward(x, y, W1, b1, W2, b2):
    h = torch.tanh(x @ W1.T + b1)
    d_y_hat = 2 * (h @ W2.T + b2 - y) / y.numel()
    d_z = (d_y_hat @ W2) * (1 - h ** 2)
    return d_z.T @ x, d_z.sum(0), d_y_hat.T @ h, d_y_hat.sum(0)


def _reference_sgd_momentum(param, grad, buf, lr, momentum):
    buf = momentum * buf + grad
    return param - lr * buf, buf


def _reference_adam(param, grad, m, v, t, lr, betas, eps):
    m = betas[0] * m + (1 - betas[0]) * grad
    v = betas[1] * v + (1 - betas[1]) * grad ** 2
    return param - lr * (m / (1 - betas[0] ** t)) / ((v / (1 - betas[1] ** t)).sqrt() + eps), m, v


REFERENCE = {"manual_backward": _reference_backward, "sgd_momentum_step": _reference_sgd_momentum,
             "adam_step": _reference_adam}
"""exercise name -> a correct answer"""


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers and the helpers they are made of."""
    own = {"manual_backward": {"ch03._reference_backward": _reference_backward, "ch03._gradients": _gradients,
                               "ch03._forward": _forward},
           "sgd_momentum_step": {"ch03._reference_sgd_momentum": _reference_sgd_momentum},
           "adam_step": {"ch03._reference_adam": _reference_adam, "ch03._adam": _adam}}
    return own[name]


CHECKS = {"manual_backward": check_manual_backward, "sgd_momentum_step": check_sgd_momentum_step,
          "adam_step": check_adam_step}
"""exercise name -> its check"""
