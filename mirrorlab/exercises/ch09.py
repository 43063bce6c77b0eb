"""Checks for chapter 09, understanding (thesis 3.5.1, 3.7).

| exercise | the learner writes |
|---|---|
| ``to_float_image(images)`` | uint8 pictures (N, 3, H, W) -> float32 in [0, 1], as the networks read them |
| ``keypoint_errors(pred, true)`` | the mean distance per key point (metres) between predicted and true states (N, 2K) |

The references are mirrorlab's: :func:`mirrorlab.understanding.to_float_image`
and :func:`mirrorlab.understand.point_errors`.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import numpy as np
import torch

from mirrorlab import understand as _understand, understanding as _understanding
from mirrorlab.exercises import Rules, call, expect_answer, expect_dtype, fail, passed, to_numpy
from mirrorlab.understanding import to_float_image

FLOAT_IMAGE_RULES = Rules(forbidden_objects=((_understanding.to_float_image, "write the conversion yourself"),))
ERRORS_RULES = Rules(forbidden_objects=((_understand.point_errors, "write the distances yourself"),))


def reference_to_float_image(images):
    return to_float_image(images)


def check_to_float_image(fn) -> None:
    gen = torch.Generator().manual_seed(9)
    x = torch.randint(0, 256, (4, 3, 8, 8), dtype=torch.uint8, generator=gen)
    x[0, 0, 0, 0], x[0, 0, 0, 1] = 0, 255
    got = call(fn, x.clone(), name="to_float_image", rules=FLOAT_IMAGE_RULES)
    if not isinstance(got, torch.Tensor):
        fail(f"to_float_image should return a torch tensor, not a {type(got).__name__}")
    if not got.is_floating_point():
        fail(f"to_float_image returned dtype {got.dtype}: convert with .float() before dividing")
    expect_dtype(got, torch.float32, "to_float_image(images)", "the networks' weights are float32, so convert with "
                 ".float(), not .double()")
    want = reference_to_float_image(x)
    wrong = [(x.double() / 256, "divide by 255, the largest uint8 value, so that white is exactly 1.0"),
             (x.double(), "scale the pixels to [0, 1]: divide by 255"),
             (x.double() / 127.5 - 1, "the networks read pixels in [0, 1], not [-1, 1]")]
    expect_answer(got, want, "to_float_image(images)", wrong, rtol=1e-6)
    passed("to_float_image")


def reference_keypoint_errors(pred, true):
    """(K,) mean Euclidean distance per key point; pred, true: (N, 2K) x, y per key point."""
    p, t = np.asarray(pred, dtype=np.float64), np.asarray(true, dtype=np.float64)
    return np.linalg.norm((p - t).reshape(len(p), -1, 2), axis=-1).mean(axis=0)


def check_keypoint_errors(fn) -> None:
    from mirrorlab.envs import get_agent
    from mirrorlab.understand import point_errors

    rng = np.random.default_rng(4)
    true = rng.uniform(-0.4, 0.4, (50, 4)).astype(np.float32)
    pred = true + rng.normal(0, [0.01, 0.02, 0.03, 0.005], (50, 4)).astype(np.float32)
    want = reference_keypoint_errors(pred, true)
    library = point_errors(pred, true, get_agent("reacher"))
    assert np.allclose(want, [library["forearm"], library["hand"]])  # the reference is mirrorlab's
    got = to_numpy(call(fn, pred.copy(), true.copy(), name="keypoint_errors", rules=ERRORS_RULES))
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


REFERENCE = {"to_float_image": lambda images: images.float() / 255.0, "keypoint_errors": reference_keypoint_errors}
CHECKS = {"to_float_image": check_to_float_image, "keypoint_errors": check_keypoint_errors}
