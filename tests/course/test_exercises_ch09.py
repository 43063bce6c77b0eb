"""Chapter 09's checks: pictures in the dtype asked for (floats left alone), the training loop's mistakes, the errors' mistakes."""
import numpy as np
import pytest
import torch

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch09


_FIT = own_copy(ch09.reference_fit)  # the checks reject a call of ch09.reference_fit itself


def _fit_with(**options):
    def fit_understanding(*args):
        return _FIT(*args, **options)
    return fit_understanding


def _fit_by_mirrorlab(net, images, states, epochs, batch_size, lr, generator):
    from mirrorlab.training.understanding_training import train_understanding

    return train_understanding(images, states, epochs, batch_size, lr)


def _errors_in_place(p, t):
    p -= t  # the right errors, computed in the learner's predictions
    return np.linalg.norm(p.reshape(len(p), -1, 2), axis=-1).mean(axis=0)


def _float_image_in_place(images, dtype=torch.float32):
    out = images.to(dtype)  # for float32 pictures this is the caller's own tensor, not a copy
    out /= 255
    return out


def _float_image_again(images, dtype=torch.float32):
    return images.to(dtype) / 255  # float pictures are divided a second time


def _float_image_divided_first(images, dtype=torch.float32):
    return images if images.is_floating_point() else (images / 255).to(dtype)


def _float_image_not_written(images, dtype=torch.float32):
    raise NotImplementedError()


WRONG = [
    ("to_float_image", _float_image_not_written, "to_float_image is not written yet"),
    ("to_float_image", lambda x, dtype=torch.float32: x.float() / 256, "divide by 255"),
    ("to_float_image", lambda x, dtype=torch.float32: x // 255, "convert to floats with .to(dtype)"),
    ("to_float_image", lambda x, dtype=torch.float32: x if x.is_floating_point() else x.double() / 255,
     "has dtype torch.float64, where the exercise asks for torch.float32"),
    ("to_float_image", lambda x, dtype=torch.float32: x if x.is_floating_point() else x.float() / 255,
     "has dtype torch.float32, where the exercise asks for torch.float64"),
    ("to_float_image", _float_image_divided_first, "convert to the dtype first, then divide"),
    ("to_float_image", _float_image_again, "already floats in [0, 1]: return them as they are"),
    ("to_float_image", _float_image_in_place, "changed its argument `images` in place"),
    ("to_float_image", lambda x, dtype=torch.float32: x.reshape(len(x), -1).float() / 255, "keep the pictures' shape"),
    ("fit_understanding", _fit_with(scale=False), "the pictures go in as 0-255"),
    ("fit_understanding", _fit_with(shuffle="once"), "same order"),
    ("fit_understanding", _fit_with(shuffle="none"), "never shuffled"),
    ("fit_understanding", _fit_with(zero_grad=False), "optimizer.zero_grad()"),
    ("fit_understanding", _fit_with(report="unweighted"), "weight each by its size"),
    ("fit_understanding", _fit_with(report="last"), "the last minibatch's loss"),
    ("fit_understanding", lambda *a: _FIT(*a)[:-1], "one per epoch"),
    ("fit_understanding", _fit_with(fresh_adam=True), "a fresh Adam every epoch"),
    ("fit_understanding", lambda *a: ch09.reference_fit(*a), "calls the reference answer `ch09.reference_fit`"),
    ("to_float_image", lambda x, dtype=torch.float32: ch09.REFERENCE["to_float_image"](x, dtype),
     "calls the reference answer `ch09._written_to_float_image`"),
    ("to_float_image", lambda x, dtype=torch.float32: ch09.reference_to_float_image(x, dtype),
     "calls the reference answer `ch09.reference_to_float_image`"),
    ("keypoint_errors", lambda p, t: ch09.reference_keypoint_errors(p, t),
     "calls the reference answer `ch09.reference_keypoint_errors`"),
    ("fit_understanding", lambda net, images, *rest: [0.1, 0.1, 0.1, 0.1], "the loss does not fall"),
    ("fit_understanding", _fit_by_mirrorlab, "calls mirrorlab.training.understanding_training.train_understanding"),
    ("keypoint_errors", lambda p, t: np.abs(p - t).reshape(len(p), 2, 2).sum(-1).mean(0), "Euclidean distance"),
    ("keypoint_errors", _errors_in_place, "changed its argument `p` in place"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{n}-{w[:28]}" for n, _, w in WRONG])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch09.CHECKS[name], wrong, words, name)


def test_to_float_image_may_not_call_mirrorlab():
    from mirrorlab.learning.understanding import to_float_image

    rejects(ch09.check_to_float_image, lambda x, dtype=torch.float32: to_float_image(x, dtype),
            "calls mirrorlab.learning.understanding.to_float_image", "to_float_image")


@pytest.mark.parametrize("name", list(ch09.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch09.CHECKS[name](own_copy(ch09.REFERENCE[name]))  # the reference itself is rejected
    assert capsys.readouterr().out.startswith(f"correct: {name}")
