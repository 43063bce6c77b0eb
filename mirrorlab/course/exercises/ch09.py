"""Checks for chapter 09, understanding (thesis 3.5.1, 3.7).

| exercise | the learner writes |
|---|---|
| ``to_float_image(images, dtype)`` | pictures (..., 3, H, W) as the networks read them: uint8 -> floats in [0, 1] of ``dtype``, floats as they are |
| ``fit_understanding(net, images, states, epochs, batch_size, lr, generator)`` | the training loop: shuffled minibatches, MSE, Adam; the mean training MSE of each epoch |
| ``keypoint_errors(pred, true)`` | the mean distance per key point (metres) between predicted and true states (N, 2K) |

The references are mirrorlab's: :func:`mirrorlab.learning.understanding.to_float_image`
the loop of :func:`mirrorlab.training.understanding_training.train_understanding` and
:func:`mirrorlab.training.understanding_training.point_errors`; the answers may not call them.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import numpy as np
import torch

from mirrorlab.training import understanding_training as _understand

from mirrorlab.learning import understanding as _understanding
from mirrorlab.course.exercises import Rules, call, expect_answer, expect_dtype, fail, is_close, passed, to_numpy
from mirrorlab.learning.understanding import UnderstandingNet, to_float_image
from mirrorlab.envs import get_agent
from mirrorlab.training.understanding_training import point_errors

FLOAT_IMAGE_RULES = Rules(forbidden_objects=((_understanding.to_float_image, "write the conversion yourself"),))
FIT_RULES = Rules(forbidden_objects=((_understand.train_understanding, "write the loop yourself"),),
                  keep=("images", "states"))
ERRORS_RULES = Rules(forbidden_objects=((_understand.point_errors, "write the distances yourself"),))


def reference_to_float_image(images, dtype=torch.float32):
    return to_float_image(images, dtype)


def _written_to_float_image(images, dtype=torch.float32):
    if images.dtype != torch.uint8:
        return images  # already floats in [0, 1]
    return images.to(dtype) / 255.0  # convert first, then divide: the division rounds in dtype


def _to_float_cases():
    gen = torch.Generator().manual_seed(9)
    x = torch.randint(0, 256, (4, 3, 8, 8), dtype=torch.uint8, generator=gen)
    x[0, 0, 0, 0], x[0, 0, 0, 1] = 0, 255
    pairs = torch.randint(0, 256, (2, 5, 3, 8, 8), dtype=torch.uint8, generator=gen)  # (pairs, frames, 3, H, W)
    floats = torch.rand(3, 3, 8, 8, generator=gen)
    return [(x, {}, torch.float32), (pairs, {"dtype": torch.float64}, torch.float64), (floats, {}, torch.float32)]


def check_to_float_image(fn) -> None:
    """``fn(images, dtype=torch.float32)``: uint8 (..., 3, H, W) -> images / 255 in ``dtype``; floats unchanged."""
    for images, kwargs, want_dtype in _to_float_cases():
        what = f"to_float_image({images.dtype} {tuple(images.shape)}{', dtype=' + str(kwargs['dtype']) if kwargs else ''})"
        got = call(fn, images, name="to_float_image", rules=FLOAT_IMAGE_RULES, references=_references("to_float_image"),
                   **kwargs)
        if not isinstance(got, torch.Tensor):
            fail(f"to_float_image should return a torch tensor, not a {type(got).__name__}")
        if not got.is_floating_point():
            fail(f"{what} returned dtype {got.dtype}: convert to floats with .to(dtype) before dividing (uint8 // 255 "
                 f"is 0 or 1)")
        if tuple(got.shape) != tuple(images.shape):
            fail(f"{what} returned shape {tuple(got.shape)}: keep the pictures' shape, whatever the leading axes")
        if images.dtype == torch.uint8:
            expect_dtype(got, want_dtype, what, "convert with .to(dtype), the dtype asked for (float32 unless told)")
            x = images.double()
            wrong = [(x / 256, "divide by 255, the largest uint8 value, so that white is exactly 1.0"),
                     (x, "scale the pixels to [0, 1]: divide by 255"),
                     (x / 127.5 - 1, "the networks read pixels in [0, 1], not [-1, 1]")]
            if want_dtype == torch.float64:
                wrong.insert(0, ((images / 255.0).double(), "convert to the dtype first, then divide: images / 255 on "
                                 "uint8 computes in float32, and converting after keeps float32's rounding"))
        else:
            wrong = [(images.double() / 255, "these pictures are already floats in [0, 1]: return them as they are "
                      "(dividing again makes them 255 times too dark)")]
        want = reference_to_float_image(images, **kwargs)
        expect_answer(got, want, what, wrong, rtol=1e-14 if want_dtype == torch.float64 else 1e-6, atol=0)
    passed("to_float_image", "uint8 of any leading shape in float32 or float64, floats left as they are")


def reference_fit(net, images, states, epochs, batch_size, lr, generator, *, scale=True, shuffle="epoch",
                  zero_grad=True, report="weighted", fresh_adam=False):
    """The loop of ``train_understanding`` (one network, no validation); the options are the ways to get it wrong."""
    optimizer = torch.optim.Adam(net.parameters(), lr=lr)
    n = len(images)
    order = torch.randperm(n, generator=generator) if shuffle == "once" else torch.arange(n)
    losses = []
    for _ in range(epochs):
        if fresh_adam:
            optimizer = torch.optim.Adam(net.parameters(), lr=lr)
        if shuffle == "epoch":
            order = torch.randperm(n, generator=generator)
        total, minibatch_losses = 0.0, []
        for start in range(0, n, batch_size):
            idx = order[start:start + batch_size]
            x = images[idx].float() / 255.0 if scale else images[idx].float()
            loss = torch.nn.functional.mse_loss(net(x), states[idx])
            if zero_grad:
                optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += loss.item() * len(idx)
            minibatch_losses.append(loss.item())
        losses.append({"weighted": total / n, "unweighted": float(np.mean(minibatch_losses)),
                       "last": minibatch_losses[-1]}[report])
    return losses


_FIT_MISTAKES = [
    (dict(scale=False), "the pictures go in as 0-255: turn each minibatch into floats in [0, 1] first (your "
                        "to_float_image)"),
    (dict(shuffle="once"), "every epoch visits the pictures in the same order: draw a new "
                           "torch.randperm(N, generator=generator) at the start of each epoch"),
    (dict(shuffle="none"), "the pictures are never shuffled: draw torch.randperm(N, generator=generator) at the "
                           "start of each epoch and take the minibatches in that order"),
    (dict(zero_grad=False), "the gradients of earlier minibatches add up: call optimizer.zero_grad() before each "
                            "backward"),
    (dict(fresh_adam=True), "fit_understanding makes a fresh Adam every epoch, which forgets its moment estimates: "
                            "make one optimiser before the epochs loop"),
    (dict(report="unweighted"), "the epoch's loss averages the minibatch losses equally, but the last minibatch is "
                                "smaller: weight each by its size (total += loss * len(idx), then / N)"),
    (dict(report="last"), "fit_understanding reports the last minibatch's loss: report the mean over the epoch's "
                          "pictures"),
]


def _fit_case():
    """A tiny made-up dataset: 80 random 29x29 pictures, labelled with the brightness of their four quadrants."""
    g = torch.Generator().manual_seed(9)
    images = torch.randint(0, 256, (80, 3, 29, 29), dtype=torch.uint8, generator=g)
    images[:40] //= 2  # darker half: something to learn beyond the average
    x = images.float() / 255
    states = torch.stack([x[:, :, :14, :14].mean((1, 2, 3)), x[:, :, :14, 14:].mean((1, 2, 3)),
                          x[:, :, 14:, :14].mean((1, 2, 3)), x[:, :, 14:, 14:].mean((1, 2, 3))], 1)
    return images, states


def _run_fit(fn, images, states, name=None, **options):
    torch.manual_seed(9)
    net = UnderstandingNet(4, image_size=29)
    generator = torch.Generator().manual_seed(10)
    args = (net, images, states, 4, 32, 1e-3, generator)
    losses = fn(*args, **options) if name is None else call(fn, *args, name=name, rules=FIT_RULES,
                                                             references=_references("fit_understanding"))
    return losses, torch.cat([p.detach().reshape(-1) for p in net.parameters()])


def check_fit_understanding(fn) -> None:
    """``fn(net, images uint8 (N, 3, H, W), states (N, F), epochs, batch_size, lr, generator)`` -> epoch losses."""
    images, states = _fit_case()
    want, want_params = _run_fit(reference_fit, images, states)
    got, got_params = _run_fit(fn, images, states, name="fit_understanding")
    try:
        got = [float(v) for v in got]
    except (TypeError, ValueError):
        fail(f"fit_understanding should return a list of floats, one mean training MSE per epoch, not a "
             f"{type(got).__name__}")
    if len(got) != len(want):
        fail(f"fit_understanding returned {len(got)} losses for {len(want)} epochs: one per epoch")
    if is_close(got, want, rtol=1e-4, atol=1e-7) and is_close(got_params, want_params, rtol=1e-3, atol=1e-5):
        if not got[-1] < got[0]:  # pragma: no cover - the reference itself learns on this data
            fail("the loss does not fall")
        passed("fit_understanding", f"the training MSE falls from {got[0]:.4f} to {got[-1]:.4f} in {len(got)} "
                                    f"epochs, as train_understanding's loop")
        return
    for options, sentence in _FIT_MISTAKES:
        wrong, _ = _run_fit(reference_fit, images, states, **options)
        if is_close(got, wrong, rtol=1e-4, atol=1e-7):
            fail(sentence)
    if got[-1] >= got[0]:
        fail(f"the loss does not fall ({got[0]:.4g} in the first epoch, {got[-1]:.4g} in the last): each minibatch "
             f"needs zero_grad, backward and an optimizer step on the MSE between net(pictures) and their states")
    k = next(i for i, (a, b) in enumerate(zip(got, want)) if not is_close(a, b, rtol=1e-4, atol=1e-7))
    fail(f"the training MSE of epoch {k + 1} is {got[k]:.6g}, expected {want[k]:.6g} (the same seed, one Adam "
         f"optimiser, one step per minibatch, F.mse_loss)")


def reference_keypoint_errors(pred, true):
    """(K,) mean Euclidean distance per key point; pred, true: (N, 2K) x, y per key point."""
    p, t = np.asarray(pred, dtype=np.float64), np.asarray(true, dtype=np.float64)
    return np.linalg.norm((p - t).reshape(len(p), -1, 2), axis=-1).mean(axis=0)


def check_keypoint_errors(fn) -> None:
    rng = np.random.default_rng(4)
    true = rng.uniform(-0.4, 0.4, (50, 4)).astype(np.float32)
    pred = true + rng.normal(0, [0.01, 0.02, 0.03, 0.005], (50, 4)).astype(np.float32)
    want = reference_keypoint_errors(pred, true)
    library = point_errors(pred, true, get_agent("reacher"))
    assert np.allclose(want, [library["forearm"], library["hand"]])  # the reference is mirrorlab's
    got = to_numpy(call(fn, pred.copy(), true.copy(), name="keypoint_errors", rules=ERRORS_RULES,
                        references=_references("keypoint_errors")))
    d = pred - true
    wrong = [
        (np.abs(d).reshape(50, 2, 2).sum(-1).mean(0), "measure each key point's error as the Euclidean distance "
         "sqrt(dx^2 + dy^2), not |dx| + |dy|"),
        (np.sqrt((d ** 2).reshape(50, 2, 2).sum(-1).mean(0)), "this is the root mean square distance; average the distances themselves"),
        (np.abs(d).mean(0), "pair the coordinates into key points (x, y each) before measuring: reshape to (N, K, 2)"),
        (np.linalg.norm(d.reshape(50, 2, 2), axis=-1).mean(1), "average over the pictures (axis 0), one number per key point"),
    ]
    expect_answer(got, want, "keypoint_errors(pred, true)", wrong, rtol=1e-5)
    passed("keypoint_errors")


REFERENCE = {"to_float_image": _written_to_float_image, "fit_understanding": reference_fit,
             "keypoint_errors": reference_keypoint_errors}
"""exercise name -> a correct answer"""

CHECKS = {"to_float_image": check_to_float_image, "fit_understanding": check_fit_understanding,
          "keypoint_errors": check_keypoint_errors}
"""exercise name -> its check"""


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers and mirrorlab's function."""
    return {"to_float_image": {"ch09.reference_to_float_image": reference_to_float_image,
                               "ch09._written_to_float_image": _written_to_float_image,
                               "mirrorlab.learning.understanding.to_float_image": _understanding.to_float_image},
            "fit_understanding": {"ch09.reference_fit": reference_fit,
                                  "mirrorlab.training.understanding_training.train_understanding":
                                      _understand.train_understanding},
            "keypoint_errors": {"ch09.reference_keypoint_errors": reference_keypoint_errors,
                                "mirrorlab.training.understanding_training.point_errors": _understand.point_errors},
            }[name]
