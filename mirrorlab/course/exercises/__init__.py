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

A check enforces what its exercise's text asks beyond the values, through
:class:`Rules` given to :func:`call`: the inputs are left unchanged (no
in-place changes), the functions the text forbids are not used (looked for in
the learner's code and in the torch operations the call runs), and the ones it
asks for are; :func:`expect_dtype` checks the dtype asked for.

One module per chapter (``ch02``, ``ch03``, ...); the helpers below are shared.
"""
from __future__ import annotations

import copy
import contextlib
import dis
import inspect
import math
import sys
import types
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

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


@dataclass(frozen=True)
class Rules:
    """What an exercise's text asks of the learner's function beyond its values.

    ``forbidden``: name -> what to do instead, for functions the text rules out.
    A name is matched against the torch operations the call runs (``"sigmoid"``
    catches ``torch.sigmoid``, ``x.sigmoid()``, ``F.sigmoid`` and any alias) and
    against the names the learner's code uses (``"exp"`` catches ``np.exp`` and
    ``math.exp``). ``forbidden_objects``: (object, what to do instead) pairs,
    matched by identity among what the code's global names lead to (for
    mirrorlab's own functions, whose names the learner's function may share).
    ``required``: torch operations the answer must run, with the sentence
    if it does not. ``keep``: the arguments that must be left unchanged (True:
    every tensor, array, list or dict argument). ``watch(op_name, args, kwargs)``
    sees every torch operation the call runs and returns a sentence for one the
    exercise rules out (e.g. a convolution of the stacked picture), or None.
    """

    forbidden: Mapping[str, str] = field(default_factory=dict)
    forbidden_objects: tuple = ()
    required: Mapping[str, str] = field(default_factory=dict)
    keep: bool | tuple[str, ...] = True
    watch: Callable | None = None


NO_RULES = Rules(keep=())
KEEP_INPUTS = Rules()
"""only: leave every input unchanged"""


def _torch_recorder(watch=None):
    """A torch function mode that records the name of every torch operation run under it
    (and the first sentence ``watch`` returns)."""
    from torch.overrides import TorchFunctionMode

    class Recorder(TorchFunctionMode):
        def __init__(self):
            super().__init__()
            self.names: set[str] = set()
            self.complaint: str | None = None

        def __torch_function__(self, func, types_, args=(), kwargs=None):
            name = getattr(func, "__name__", "")
            if name.endswith("_") and not name.startswith("__"):
                name = name[:-1]  # x.sigmoid_() is sigmoid too
            self.names.add(name)
            if watch is not None and self.complaint is None:
                self.complaint = watch(name, args, kwargs or {})
            return func(*args, **(kwargs or {}))

    return Recorder()


def _codes(code: types.CodeType):
    """``code`` and every code object nested in it (lambdas, inner functions, comprehensions)."""
    yield code
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _codes(const)


def code_names(fn: Callable) -> tuple[set[str], list[Any]]:
    """The names ``fn``'s code uses (globals, attributes, imports), and the objects they lead to.

    Follows the learner's own helper functions (globals and closure cells that are
    plain functions of the same module) and nested code. The objects are the
    globals' values and their attributes two levels deep (``ppo.compute_gae``,
    ``mirrorlab.learning.ppo.compute_gae``) for the names used.
    """
    names: set[str] = set()
    objects: list[Any] = []
    seen: set[int] = set()
    todo = [fn]
    while todo:
        f = todo.pop()
        code = getattr(f, "__code__", None)
        if code is None or id(code) in seen:
            continue
        seen.add(id(code))
        glob = getattr(f, "__globals__", {})
        used: set[str] = set()
        imported: list[Any] = []
        for c in _codes(code):
            used.update(c.co_names)
            for ins in dis.get_instructions(c):
                if ins.opname == "IMPORT_NAME" and isinstance(ins.argval, str):
                    used.update(ins.argval.split("."))
                    # an import inside the function: its module, whatever name it is bound to
                    imported.extend(m for m in (sys.modules.get(ins.argval),) if m is not None)
        names |= used
        cells = [cell.cell_contents for cell in (getattr(f, "__closure__", None) or ()) if _filled(cell)]
        roots = [glob[n] for n in used if n in glob] + cells + imported
        for obj in roots:
            objects.append(obj)
            if isinstance(obj, types.FunctionType) and obj.__module__ == getattr(fn, "__module__", None):
                todo.append(obj)
            for a in used:
                sub = _attr(obj, a)
                if sub is not None:
                    objects.append(sub)
                    objects.extend(x for x in (_attr(sub, b) for b in used) if x is not None)
    return names, objects


def _filled(cell) -> bool:
    try:
        cell.cell_contents
    except ValueError:
        return False
    return True


def _attr(obj, name: str):
    if not isinstance(obj, (types.ModuleType, type)):
        return None
    try:
        return getattr(obj, name, None)
    except Exception:  # noqa: BLE001 - a lazy module's attribute may fail to import; it is then not used
        return None


def _snapshot(value):
    """A copy of an argument to compare with after the call, or None for what is not data."""
    import torch

    if isinstance(value, torch.Tensor):
        return value.detach().clone()
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, (list, dict)):
        try:
            return copy.deepcopy(value)
        except Exception:  # noqa: BLE001 - not data we can copy: not checked
            return None
    return None


def _same(before, after) -> bool:
    import torch

    if isinstance(before, torch.Tensor):
        return isinstance(after, torch.Tensor) and before.shape == after.shape and bool(
            torch.equal(before, after.detach()))
    if isinstance(before, np.ndarray):
        return isinstance(after, np.ndarray) and before.shape == after.shape and bool(
            np.array_equal(before, after, equal_nan=True))
    if isinstance(before, dict):
        return isinstance(after, dict) and before.keys() == after.keys() and all(
            _same(before[k], after[k]) for k in before)
    if isinstance(before, list):
        return isinstance(after, list) and len(before) == len(after) and all(
            _same(a, b) if isinstance(a, (torch.Tensor, np.ndarray, list, dict)) else a == b
            for a, b in zip(before, after))
    return True


def _argument_names(fn: Callable, args: tuple) -> list[str]:
    try:
        params = list(inspect.signature(fn).parameters)
    except (TypeError, ValueError):
        params = []
    return [params[i] if i < len(params) else f"argument {i + 1}" for i in range(len(args))]


def check_code(fn: Callable, rules: Rules, label: str) -> None:
    """Fail if ``fn``'s code uses a name or object ``rules`` forbids (before running it)."""
    if not (rules.forbidden or rules.forbidden_objects):
        return
    names, objects = code_names(fn)
    for name, instead in rules.forbidden.items():
        if name in names:
            fail(f"{label} uses `{name}`, which this exercise rules out: {instead}")
    for obj, instead in rules.forbidden_objects:
        if any(o is obj for o in objects):
            fail(f"{label} calls {getattr(obj, '__module__', '')}.{getattr(obj, '__qualname__', obj)}, which this "
                 f"exercise asks you to write yourself: {instead}")


def _bindings(fn: Callable, originals: list) -> list:
    """Every place the learner's call could reach one of ``originals`` from: (holder, key) pairs.

    The holders are the learner's globals and closure cells, every loaded mirrorlab module
    (``ch06.reference_update``, ``mirrorlab.naoqi.camera.to_observation``) and the dicts those
    modules hold (``ch06.REFERENCE["gae"]``).
    """
    ids = {id(o) for o in originals}
    found = []
    spaces = [getattr(fn, "__globals__", None)]
    spaces += [vars(m) for n, m in list(sys.modules.items()) if n.split(".")[0] == "mirrorlab" and m is not None]
    seen: set[int] = set()
    for space in spaces:
        if not isinstance(space, dict) or id(space) in seen:
            continue
        seen.add(id(space))
        for key, value in list(space.items()):
            if id(value) in ids:
                found.append((space, key))
            elif isinstance(value, dict) and id(value) not in seen:
                seen.add(id(value))
                found.extend((value, k) for k, v in list(value.items()) if id(v) in ids)
    for cell in getattr(fn, "__closure__", None) or ():
        if _filled(cell) and id(cell.cell_contents) in ids:
            found.append((cell, None))
    return found


@contextlib.contextmanager
def tripwires(fn: Callable, references: Mapping[str, Any], label: str):
    """While the learner's ``fn`` runs, make every reference answer and library function in
    ``references`` (shown name -> object) fail with one sentence when called (a class: when
    built, its subclasses too); yields the list of the names called, for an answer that catches
    the failure."""
    called: list[str] = []
    if not references:
        yield called
        return
    by_id = {id(obj): shown for shown, obj in references.items()}

    def wire(shown):
        def tripped(*args, **kwargs):
            called.append(shown)
            raise ExerciseFailed(f"your answer calls the reference answer `{shown}`: write it yourself")
        return tripped

    # a class stays bound where it is (its attributes still read); its methods trip instead
    originals = [obj for obj in references.values() if not isinstance(obj, type)]
    places = _bindings(fn, originals)
    saved = []
    try:
        for holder, key in places:
            value = holder.cell_contents if key is None else holder[key]
            saved.append((holder, key, value))
            tripped = wire(by_id[id(value)])
            if key is None:
                holder.cell_contents = tripped
            else:
                holder[key] = tripped
        for shown, obj in references.items():
            if isinstance(obj, type):  # a subclass, or the methods called on a made-up instance, still trip
                methods = ["__init__"] + [k for k, v in vars(obj).items()
                                          if not k.startswith("_") and isinstance(v, types.FunctionType)]
                for method in methods:
                    saved.append((obj, method, obj.__dict__.get(method)))
                    setattr(obj, method, wire(shown))
        yield called
    finally:
        for holder, key, value in reversed(saved):
            if isinstance(holder, type):
                if value is None:
                    delattr(holder, key)
                else:
                    setattr(holder, key, value)
            elif key is None:
                holder.cell_contents = value
            else:
                holder[key] = value


def call(fn: Callable, *args, name: str | None = None, rules: Rules = NO_RULES, references: Mapping[str, Any] = (),
         **kwargs) -> Any:
    """Call the learner's ``fn``; a stub or a crash becomes a one-sentence failure.

    With ``rules``, also fail (one sentence) when ``fn`` uses a forbidden
    function, skips a required one, or changes an argument in place. With
    ``references`` (shown name -> the check's own answers and the library functions
    that compute the same), fail when ``fn`` calls one of them (:func:`tripwires`).
    """
    label = name or getattr(fn, "__name__", "your function")
    if not callable(fn):
        fail(f"{label} should be a function, but it is a {type(fn).__name__}")
    for shown, obj in dict(references).items():
        if fn is obj:  # the answer is the reference itself (gae = ch06.REFERENCE["gae"])
            fail(f"your answer calls the reference answer `{shown}`: write it yourself")
    check_code(fn, rules, label)  # before running it: a forbidden call may also crash
    arg_names = _argument_names(fn, args)
    keep = [i for i, n in enumerate(arg_names) if rules.keep is True or n in (rules.keep or ())]
    before = {i: _snapshot(args[i]) for i in keep}
    recorder = _torch_recorder(rules.watch) if (rules.forbidden or rules.required or rules.watch) else None
    called: list[str] = []
    try:
        with tripwires(fn, dict(references), label) as called, recorder or contextlib.nullcontext():
            result = fn(*args, **kwargs)
    except NotImplementedError:
        fail(f"{label} is not written yet: replace `raise NotImplementedError()` with your solution")
    except ExerciseFailed:
        raise
    except Exception as e:  # noqa: BLE001 - any crash of the learner's code is a wrong answer
        if called:
            fail(f"your answer calls the reference answer `{called[0]}`: write it yourself")
        fail(f"{label} raised {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}".rstrip(": "))
    if called:  # the answer caught the tripwire's failure and went on
        fail(f"your answer calls the reference answer `{called[0]}`: write it yourself")
    if recorder is not None:
        for op, instead in rules.forbidden.items():
            if op in recorder.names:
                shown = {"__rpow__": "number ** tensor (e ** -x is exp)", "__pow__": "tensor ** power"}.get(op, f"`{op}`")
                fail(f"{label} runs torch's {shown}, which this exercise rules out: {instead}")
        if recorder.complaint:
            fail(recorder.complaint)
        for op, sentence in rules.required.items():
            if op not in recorder.names:
                fail(sentence)
    for i, snap in before.items():
        if snap is not None and not _same(snap, args[i]):
            fail(f"{label} changed its argument `{arg_names[i]}` in place: leave the inputs as they are and "
                 f"compute new values (x = x - y rather than x -= y, or start from a copy)")
    return result


def expect_same_dtype(got, like, what: str) -> None:
    """Fail unless ``got`` keeps the dtype of the input ``like`` (float64 in, float64 out)."""
    dtype, want = getattr(got, "dtype", None), getattr(like, "dtype", None)
    if dtype != want:
        fail(f"{what} returns {str(dtype).replace('torch.', '')} for {str(want).replace('torch.', '')} inputs: keep "
             f"the input's dtype")


def expect_dtype(got, want, what: str, hint: str = "") -> None:
    """Fail unless ``got`` (a tensor or array) has dtype ``want`` (a torch or numpy dtype)."""
    dtype = getattr(got, "dtype", None)
    if dtype != want:
        fail(f"{what} has dtype {dtype}, where the exercise asks for {want}" + (f": {hint}" if hint else ""))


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
