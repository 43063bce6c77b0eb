"""Checks for chapter 10, three network approaches (thesis 3.5, Table 5).

| exercise | the learner writes |
|---|---|
| ``split_first_conv(image, target, weight, bias)`` | conv(cat(image, target)) computed as conv(image) + conv(target), with the weights split (the stacked picture is never convolved) |
| ``kickstart_loss(student_mean, teacher, obs)`` | kickstarting's loss: the mean squared gap between the student's action means and the teacher's, no gradient into the teacher |
| ``read_through(weight, bias, mean, var, read_w, read_b)`` | the combined network's whole first layer (on cat(pixel features, state)) from the modular one's (on cat(state, normalised target state)) and a linear read-out of the target (``mirrorlab.training.graft``) |

The references are torch's ``conv2d`` on the stacked picture, the teacher loss of
``PPO.update`` and the first layer :func:`mirrorlab.training.graft.graft_readout` builds with
:func:`mirrorlab.training.graft.compose_readout`; the answers may not use them.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import torch
from torch.nn import functional as F

from mirrorlab.training import graft as _graft
from mirrorlab.course.exercises import KEEP_INPUTS, Rules, call, expect_answer, expect_same_dtype, fail, passed
from mirrorlab.learning.networks import CoordinationNet
from mirrorlab.learning.ppo import Policy
from mirrorlab.training.graft import compose_readout


def _no_stacked_conv(op, args, kwargs):
    weight = args[1] if len(args) > 1 else kwargs.get("weight")
    if op == "conv2d" and getattr(weight, "ndim", 0) == 4 and weight.shape[1] == 6:
        return ("split_first_conv convolves the stacked 6-channel picture, which is the computation to avoid: "
                "convolve the image with weight[:, :3] and the target with weight[:, 3:], then add")
    return None


SPLIT_RULES = Rules(forbidden={n: "convolve the image and the target separately, each with its own three channels of "
                                  "the kernel" for n in ("cat", "concat", "concatenate", "stack", "hstack", "vstack")},
                    required={"conv2d": "split_first_conv does not call F.conv2d: compute the two convolutions with it"},
                    watch=_no_stacked_conv)
READ_RULES = Rules(forbidden_objects=((_graft.compose_readout, "write the two products yourself"),
                                     (_graft.graft_readout, "build the layer yourself")))


def reference_split_first_conv(image, target, weight, bias):
    c = image.shape[1]
    return F.conv2d(image, weight[:, :c], bias, stride=2) + F.conv2d(target, weight[:, c:], None, stride=2)


def check_split_first_conv(fn) -> None:
    gen = torch.Generator().manual_seed(10)
    image, target = torch.rand(3, 3, 40, 40, generator=gen), torch.rand(3, 3, 40, 40, generator=gen)
    weight, bias = torch.randn(64, 6, 5, 5, generator=gen), torch.randn(64, generator=gen)
    want = F.conv2d(torch.cat([image, target], dim=1), weight, bias, stride=2)
    got = call(fn, image, target, weight, bias, name="split_first_conv", rules=SPLIT_RULES,
               references=_references("split_first_conv"))
    if not isinstance(got, torch.Tensor):
        fail(f"split_first_conv should return a tensor, not a {type(got).__name__}")
    wrong = [
        (F.conv2d(image, weight[:, :3], bias, stride=2) + F.conv2d(target, weight[:, 3:], bias, stride=2),
         "the bias is added twice: give it to only one of the two convolutions"),
        (F.conv2d(image, weight[:, :3], bias, stride=2) + F.conv2d(target, weight[:, :3], None, stride=2),
         "the target needs its own weights: channels 3-5 of the kernel (weight[:, 3:])"),
        (F.conv2d(image, weight[:, :3], bias) + F.conv2d(target, weight[:, 3:]),
         "the thesis's convolutions have stride 2"),
    ]
    if got.shape != want.shape:
        if got.shape[-1] == 36:
            fail("the thesis's convolutions have stride 2 (40 -> 18), not 1")
        fail(f"split_first_conv returned shape {tuple(got.shape)}, expected {tuple(want.shape)}")
    expect_answer(got, want, "split_first_conv(...)", wrong, rtol=1e-4, atol=1e-4)
    passed("split_first_conv", "the target's half can be computed once per target")


def _teacher_and_batch(seed: int):
    torch.manual_seed(seed)
    teacher = Policy(CoordinationNet(6, 4, 2, hidden=16), 2, std=0.5, learned_std=False)
    g = torch.Generator().manual_seed(seed)
    obs = {"state": torch.randn(12, 6, generator=g), "target_state": torch.randn(12, 4, generator=g)}
    student_mean = (torch.randn(12, 2, generator=g) * 0.3).requires_grad_(True)
    return teacher, obs, student_mean


def check_kickstart_loss(fn) -> None:
    """``fn(student_mean (B, A), teacher, obs)`` -> scalar: mean((student_mean - teacher's mean)^2), as PPO.update."""
    for seed in (0, 1):
        teacher, obs, student_mean = _teacher_and_batch(seed)
        before = [p.detach().clone() for p in teacher.parameters()]
        got = call(fn, student_mean, teacher, obs, name="kickstart_loss", rules=KEEP_INPUTS,
                   references=_references("kickstart_loss"))
        if not isinstance(got, torch.Tensor) or got.numel() != 1:
            fail("kickstart_loss should return one number as a torch tensor (the mean over samples and action "
                 "dimensions), so that autograd can take its gradient")
        with torch.no_grad():
            teacher_mean = teacher(obs)[0]
        gap = student_mean.detach() - teacher_mean
        expect_answer(got.reshape(()), (gap ** 2).mean(), "kickstart_loss", [
            ((gap ** 2).sum(), "kickstart_loss sums the squared gaps: take the mean, as the PPO losses do"),
            ((gap ** 2).sum(-1).mean(), "kickstart_loss sums over the action dimensions: PPO.update's teacher loss "
                                        "averages over them too, ((student - teacher)^2).mean()"),
            (gap.abs().mean(), "kickstart_loss takes absolute gaps: the teacher loss is the mean squared gap"),
            (gap.mean() ** 2, "kickstart_loss squares the mean gap: square each gap first, then average"),
        ])
        if not got.requires_grad:
            fail("no gradient reaches student_mean: compute the loss from the student_mean tensor itself "
                 "(no .detach(), .item() or numpy)")
        got.reshape(()).backward()
        if any(p.grad is not None and p.grad.abs().max() > 0 for p in teacher.parameters()):
            fail("gradient flows into the teacher: compute its action means under torch.no_grad(), the teacher is "
                 "fixed and only the student learns")
        if not all(torch.equal(a, b.detach()) for a, b in zip(before, teacher.parameters())):
            fail("kickstart_loss changed the teacher's weights: it only reads them")
        if student_mean.grad is None or not torch.allclose(student_mean.grad, 2 * gap / gap.numel(), atol=1e-7):
            fail("the gradient of kickstart_loss with respect to student_mean is not 2 (student - teacher) / (B A): "
                 "the teacher's means must enter as constants")
    passed("kickstart_loss", "the teacher loss of PPO.update, its gradient reaching the student only")


def _reference_kickstart_loss(student_mean, teacher, obs):
    with torch.no_grad():
        teacher_mean, _ = teacher(obs)
    return ((student_mean - teacher_mean) ** 2).mean()


EPS = 1e-8
"""RunningNorm's: the normalised target is (t - mean) / sqrt(var + EPS)"""


def reference_read_through(weight, bias, mean, var, read_w, read_b):
    """The combined first layer (hidden, pixel_dim + state_dim) and bias, as ``graft_readout`` builds them."""
    state_dim = weight.shape[1] - read_w.shape[0]
    columns, shift = compose_readout(weight[:, state_dim:], mean, torch.sqrt(var + EPS), read_w, read_b)
    return torch.cat([columns, weight[:, :state_dim]], dim=1), bias + shift


def _written_read_through(weight, bias, mean, var, read_w, read_b):
    state_dim = weight.shape[1] - read_w.shape[0]  # the modular layer reads cat(state, target state)
    scaled = weight[:, state_dim:] / torch.sqrt(var + 1e-8)  # the target's columns on the unnormalised target
    return torch.cat([scaled @ read_w, weight[:, :state_dim]], dim=1), bias + scaled @ (read_b - mean)


def _read_case():
    """A modular first layer (64 hidden, state 6, target 4), its target statistics (one coordinate that never
    moves: var 0), and a read-out from 128 pixel features; float64."""
    gen = torch.Generator().manual_seed(11)
    hidden, state_dim, target_dim, pixel_dim = 64, 6, 4, 128
    weight = torch.randn(hidden, state_dim + target_dim, generator=gen, dtype=torch.float64)
    bias = torch.randn(hidden, generator=gen, dtype=torch.float64) * 0.1
    mean = torch.randn(target_dim, generator=gen, dtype=torch.float64) * 0.05
    var = torch.rand(target_dim, generator=gen, dtype=torch.float64) * 0.04 + 0.01
    var[3] = 0.0
    read_w = torch.randn(target_dim, pixel_dim, generator=gen, dtype=torch.float64) * 0.01
    read_b = torch.randn(target_dim, generator=gen, dtype=torch.float64) * 0.1
    features = torch.rand(5, pixel_dim, generator=gen, dtype=torch.float64)
    state = torch.randn(5, state_dim, generator=gen, dtype=torch.float64)
    return (weight, bias, mean, var, read_w, read_b), features, state


def check_read_through(fn) -> None:
    """``fn(weight, bias, mean, var, read_w, read_b)`` -> the combined layer's (weight, bias)."""
    args, features, state = _read_case()
    weight, bias, mean, var, read_w, read_b = args
    hidden, target_dim, pixel_dim = weight.shape[0], read_w.shape[0], read_w.shape[1]
    state_dim = weight.shape[1] - target_dim
    got = call(fn, *args, name="read_through", rules=READ_RULES, references=_references("read_through"))
    if not (isinstance(got, (tuple, list)) and len(got) == 2 and all(isinstance(g, torch.Tensor) for g in got)):
        fail(f"read_through should return two tensors: the combined layer's weight ({hidden}, {pixel_dim + state_dim}) "
             f"and bias ({hidden},)")
    new_weight, new_bias = got
    if tuple(new_weight.shape) != (hidden, pixel_dim + state_dim) or tuple(new_bias.shape) != (hidden,):
        fail(f"read_through returned shapes {tuple(new_weight.shape)} and {tuple(new_bias.shape)}, expected "
             f"({hidden}, {pixel_dim + state_dim}) and ({hidden},): the combined layer reads cat(pixel features "
             f"({pixel_dim}), state ({state_dim})), no target state")
    expect_same_dtype(new_weight, weight, "read_through's weight")
    expect_same_dtype(new_bias, bias, "read_through's bias")
    # what each layer computes before its tanh: the combined one on cat(f, s), the modular one on cat(s, g_hat)
    seen = read_w @ features.T + read_b[:, None]  # (target_dim, 5): the read-out's guess of the target

    def modular(sigma, centre=True):
        g = ((seen - mean[:, None]) if centre else seen) / sigma[:, None]
        return weight[:, :state_dim] @ state.T + weight[:, state_dim:] @ g

    def combined(w, b):
        return w @ torch.cat([features, state], 1).T + b[:, None]

    out = combined(new_weight, new_bias)
    if not torch.isfinite(out).all():
        fail("read_through's layer gives inf or NaN where a target coordinate never moves (var 0): divide by "
             "sqrt(var + 1e-8), as RunningNorm does, not by sqrt(var)")
    sigma = torch.sqrt(var + EPS)
    scaled = weight[:, state_dim:] / sigma
    wrong = [
        (modular(torch.ones_like(sigma)) + bias[:, None],
         "the modular layer reads the normalised target (t - mean) / sqrt(var + 1e-8): divide its target columns by "
         "that standard deviation"),
        (modular(var + EPS) + bias[:, None],
         "sigma is the standard deviation sqrt(var + 1e-8), not the variance: divide the columns by its square root"),
        (modular(sigma, centre=False) + bias[:, None],
         "the normalisation takes off the mean: the bias shift is (W_g / sigma) (r - mean)"),
        (modular(sigma) + bias[:, None] - (scaled @ (read_b - mean))[:, None],
         "the read-out's bias and the normalisation's mean make a constant, (W_g / sigma) (r - mean): add it to the "
         "bias"),
        (modular(sigma), "the combined bias is the modular layer's bias plus the shift: keep the modular bias"),
        (combined(torch.cat([weight[:, :state_dim], scaled @ read_w], 1), bias + scaled @ (read_b - mean)),
         "the combined layer reads cat(pixel features, state): put the pixel columns first, then the state's"),
        (combined(torch.cat([(weight[:, :target_dim] / sigma) @ read_w, weight[:, target_dim:]], 1),
                  bias + (weight[:, :target_dim] / sigma) @ (read_b - mean)),
         "the modular layer reads cat(state, target state): its target columns are the last ones, "
         "weight[:, state_dim:] with state_dim = weight.shape[1] - read_w.shape[0]"),
    ]
    want = combined(*reference_read_through(*args))
    expect_answer(out, modular(sigma) + bias[:, None], "the combined layer's output on pixel features and state",
                  wrong, rtol=1e-9, atol=1e-9)
    expect_answer(out, want, "the combined layer's output on pixel features and state", rtol=1e-9, atol=1e-9)
    passed("read_through", "the combined network now acts on what its reader sees, as the modular one on the state")


REFERENCE = {"split_first_conv": reference_split_first_conv, "kickstart_loss": _reference_kickstart_loss,
             "read_through": _written_read_through}
"""exercise name -> a correct answer"""

CHECKS = {"split_first_conv": check_split_first_conv, "kickstart_loss": check_kickstart_loss,
          "read_through": check_read_through}
"""exercise name -> its check"""


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers and mirrorlab's function."""
    return {"split_first_conv": {"ch10.reference_split_first_conv": reference_split_first_conv},
            "kickstart_loss": {"ch10._reference_kickstart_loss": _reference_kickstart_loss},
            "read_through": {"ch10.reference_read_through": reference_read_through,
                             "ch10._written_read_through": _written_read_through,
                             "mirrorlab.training.graft.compose_readout": _graft.compose_readout}}[name]
