"""Chapter 09's checks: float32 pictures, the training loop's mistakes, the errors' mistakes."""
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


WRONG = [
    ("to_float_image", lambda x: x.float() / 256, "divide by 255"),
    ("to_float_image", lambda x: x // 255, "convert with .float"),
    ("to_float_image", lambda x: x.double() / 255, "has dtype torch.float64, where the exercise asks for torch.float32"),
    ("to_float_image", lambda x: x.to(torch.float64) / 255.0, "float64"),
    ("fit_understanding", _fit_with(scale=False), "the pictures go in as 0-255"),
    ("fit_understanding", _fit_with(shuffle="once"), "same order"),
    ("fit_understanding", _fit_with(shuffle="none"), "never shuffled"),
    ("fit_understanding", _fit_with(zero_grad=False), "optimizer.zero_grad()"),
    ("fit_understanding", _fit_with(report="unweighted"), "weight each by its size"),
    ("fit_understanding", _fit_with(report="last"), "the last minibatch's loss"),
    ("fit_understanding", lambda *a: _FIT(*a)[:-1], "one per epoch"),
    ("fit_understanding", _fit_with(fresh_adam=True), "a fresh Adam every epoch"),
    ("fit_understanding", lambda *a: ch09.reference_fit(*a), "calls the reference answer `ch09.reference_fit`"),
    ("to_float_image", lambda x: ch09.REFERENCE["to_float_image"](x), "calls the reference answer"),
    ("to_float_image", lambda x: ch09.reference_to_float_image(x), "calls the reference answer"),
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

    rejects(ch09.check_to_float_image, lambda x: to_float_image(x), "calls mirrorlab.learning.understanding.to_float_image",
            "to_float_image")


@pytest.mark.parametrize("name", list(ch09.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch09.CHECKS[name](own_copy(ch09.REFERENCE[name]))  # the reference itself is rejected
    assert capsys.readouterr().out.startswith(f"correct: {name}")
