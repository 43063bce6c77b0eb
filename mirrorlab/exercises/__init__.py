"""Checks for the chapters' exercises: each says in one sentence what is wrong.

A chapter's exercise is a function the learner writes between ``### BEGIN
SOLUTION`` and ``### END SOLUTION``; the next cell calls a check from this
package, e.g. ``ch02.check_tanh_derivative(tanh_derivative)``. A check calls
the learner's function on several inputs, compares with mirrorlab's reference,
and either prints one line starting with "correct" or raises
:class:`ExerciseFailed` whose message is one sentence naming the mistake.

In the student copy (``python -m mirrorlab student-copy OUT``) every solution
is replaced by ``raise NotImplementedError()``; the checks then fail with
"... is not written yet" rather than a traceback.

One module per chapter (``ch02``, ``ch03``, ...); the helpers below are shared.
"""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np


class ExerciseFailed(AssertionError):
    """An exercise's answer is wrong; the message is one sentence saying how."""

    def __str__(self) -> str:  # no "AssertionError:" noise in a notebook's red box
        return self.args[0] if self.args else "wrong answer"


def fail(message: str) -> None:
    """Raise :class:`ExerciseFailed` with ``message`` (one sentence)."""
    raise ExerciseFailed(message)


def passed(name: str, detail: str = "") -> None:
    """Print the one line a correct answer gets."""
    print(f"correct: {name}" + (f" ({detail})" if detail else ""))


def call(fn: Callable, *args, name: str | None = None, **kwargs) -> Any:
    """Call the learner's ``fn``; a stub or a crash becomes a one-sentence failure."""
    label = name or getattr(fn, "__name__", "your function")
    if not callable(fn):
        fail(f"{label} should be a function, but it is a {type(fn).__name__}")
    try:
        return fn(*args, **kwargs)
    except NotImplementedError:
        fail(f"{label} is not written yet: replace `raise NotImplementedError()` with your solution")
    except ExerciseFailed:
        raise
    except Exception as e:  # noqa: BLE001 - any crash of the learner's code is a wrong answer
        fail(f"{label} raised {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}".rstrip(": "))


def to_numpy(x) -> np.ndarray:
    """Tensors, lists and numbers as a float64 numpy array (for comparing answers)."""
    try:
        import torch

        if isinstance(x, torch.Tensor):
            return x.detach().cpu().double().numpy()
    except ImportError:  # pragma: no cover - torch is a dependency
        pass
    return np.asarray(x, dtype=np.float64)


def expect_close(got, want, what: str, rtol: float = 1e-5, atol: float = 1e-7) -> None:
    """Fail with a sentence naming ``what`` and the first differing value unless ``got`` ~ ``want``."""
    g, w = to_numpy(got), to_numpy(want)
    if g.shape != w.shape:
        fail(f"{what} has shape {g.shape}, expected {w.shape}")
    if not np.all(np.isfinite(g)):
        fail(f"{what} contains NaN or inf")
    bad = ~np.isclose(g, w, rtol=rtol, atol=atol)
    if bad.any():
        i = tuple(int(k) for k in np.argwhere(bad)[0])
        at = f" at index {i}" if g.ndim else ""
        fail(f"{what} is {g[i] if g.ndim else float(g):.6g}{at}, expected {w[i] if w.ndim else float(w):.6g}")


def expect_equal(got, want, what: str) -> None:
    """Fail with a sentence unless ``got == want`` (numbers, strings, tuples)."""
    if isinstance(want, float) and isinstance(got, (int, float)) and math.isclose(got, want):
        return
    if got != want:
        fail(f"{what} is {got!r}, expected {want!r}")


def is_close(got, want, rtol: float = 1e-5, atol: float = 1e-7) -> bool:
    """Whether ``got`` has ``want``'s shape and values (no failure; for recognising wrong answers)."""
    try:
        g, w = to_numpy(got), to_numpy(want)
    except (TypeError, ValueError, RuntimeError):
        return False
    return g.shape == w.shape and bool(np.all(np.isfinite(g))) and bool(np.allclose(g, w, rtol=rtol, atol=atol))


def expect_answer(got, want, what: str, wrong_answers=(), rtol: float = 1e-5, atol: float = 1e-7) -> None:
    """Like :func:`expect_close`, but a recognised mistake gets its own sentence.

    ``wrong_answers`` is a sequence of ``(value, sentence)`` pairs: what a common
    mistake returns on the same input, and what to say about it. If ``got`` is
    not ``want`` but equals one of these values, the failure is that sentence
    (e.g. "this is the derivative of sigmoid, not tanh") rather than "is 0.42,
    expected 0.58". A wrong answer that happens to equal ``want`` on this input
    is never reported, since ``got`` is compared with ``want`` first.
    """
    if is_close(got, want, rtol=rtol, atol=atol):
        return
    for value, sentence in wrong_answers:
        if is_close(got, value, rtol=rtol, atol=atol):
            fail(sentence)
    expect_close(got, want, what, rtol=rtol, atol=atol)
