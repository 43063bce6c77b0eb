"""Every chapter's checks, the same way: the reference passes, a stub and a wrong value are rejected.

Also the shared machinery of ``mirrorlab.course.exercises``: what a check sees of the learner's code
(names, aliases, helpers), in-place changes, forbidden and required operations, dtypes.
"""
import importlib

import numpy as np
import pytest
import torch

from conftest import own_copy
from mirrorlab.course.exercises import (ExerciseFailed, KEEP_INPUTS, Rules, call, code_names, expect_dtype)

CHAPTERS = [f"ch{n:02d}" for n in range(1, 16)]
MODULES = {c: importlib.import_module(f"mirrorlab.course.exercises.{c}") for c in CHAPTERS}
EXERCISES = [(c, name) for c in CHAPTERS for name in MODULES[c].CHECKS]


def test_every_exercise_has_a_reference_and_the_course_has_40():
    for c in CHAPTERS:
        assert set(MODULES[c].CHECKS) == set(MODULES[c].REFERENCE), c
    assert len(EXERCISES) == 40


@pytest.mark.parametrize("chapter, name", EXERCISES, ids=[f"{c}.{n}" for c, n in EXERCISES])
def test_reference_passes(chapter, name, capsys):
    mod = MODULES[chapter]
    mod.CHECKS[name](own_copy(mod.REFERENCE[name]))  # a check rejects its own reference, passed as it is
    assert capsys.readouterr().out.startswith(f"correct: {name}")


@pytest.mark.parametrize("chapter, name", EXERCISES, ids=[f"{c}.{n}" for c, n in EXERCISES])
def test_stub_is_not_written_yet(chapter, name):
    def stub(*args, **kwargs):
        raise NotImplementedError()

    stub.__name__ = name
    with pytest.raises(ExerciseFailed, match=f"^{name} is not written yet"):
        MODULES[chapter].CHECKS[name](stub)


@pytest.mark.parametrize("chapter, name", EXERCISES, ids=[f"{c}.{n}" for c, n in EXERCISES])
def test_a_wrong_value_is_rejected_in_one_sentence(chapter, name):
    def nothing(*args, **kwargs):
        return None

    nothing.__name__ = name
    with pytest.raises(ExerciseFailed) as e:
        MODULES[chapter].CHECKS[name](nothing)
    assert "\n" not in str(e.value) and str(e.value).count(". ") == 0


# --- the machinery -------------------------------------------------------------------------

def test_code_names_follow_aliases_helpers_and_nested_code():
    from torch import sigmoid as squash

    def helper(x):
        return (lambda y: torch.exp(y))(x)

    def answer(x):
        return squash(x) + helper(x)

    names, objects = code_names(answer)
    assert "exp" in names  # in the helper's lambda, two levels down
    assert any(o is torch.sigmoid for o in objects)  # the alias's object, whatever its name


def test_code_names_see_imports_inside_the_function():
    from mirrorlab.learning import ppo

    def answer(x):
        from mirrorlab.learning.ppo import compute_gae as g

        return g

    assert any(o is ppo.compute_gae for o in code_names(answer)[1])


def test_call_rejects_an_in_place_change_and_names_the_argument():
    def shift(values, by):
        values += by
        return values

    with pytest.raises(ExerciseFailed, match="shift changed its argument `values` in place"):
        call(shift, np.zeros(3), 1.0, rules=KEEP_INPUTS)
    assert call(shift, np.zeros(3), 1.0).tolist() == [1.0, 1.0, 1.0], "without rules nothing is checked"


def test_call_sees_torch_operations_whatever_their_spelling():
    rules = Rules(forbidden={"exp": "use tanh"}, required={"tanh": "tanh is needed"})
    for spelling in (lambda x: torch.exp(x) + x.tanh(), lambda x: x.exp() + torch.tanh(x)):
        with pytest.raises(ExerciseFailed, match="`exp`, which this exercise rules out: use tanh"):
            call(spelling, torch.zeros(2), name="f", rules=rules)
    with pytest.raises(ExerciseFailed, match="^tanh is needed$"):
        call(lambda x: x * 2, torch.zeros(2), name="f", rules=rules)
    call(lambda x: torch.tanh(x), torch.zeros(2), name="f", rules=rules)


def test_expect_dtype():
    expect_dtype(torch.zeros(2), torch.float32, "x")
    with pytest.raises(ExerciseFailed, match="x has dtype torch.float64, where the exercise asks for torch.float32"):
        expect_dtype(torch.zeros(2, dtype=torch.float64), torch.float32, "x")


def test_a_call_of_a_reference_is_caught_and_every_binding_restored_after():
    from mirrorlab.course.exercises import ch06, ch12
    from mirrorlab.learning import ppo, zero_at_target

    before = (ch06.reference_update, ch06.REFERENCE["gae"], ppo.compute_gae, zero_at_target.ZeroAtTargetPolicy.forward)
    answers = ch06.REFERENCE  # bound in the answer's closure

    def answer(*args):
        try:
            return answers["gae"](*args)
        except Exception:  # noqa: BLE001 - catching the failure does not hide the call
            return None

    with pytest.raises(ExerciseFailed, match="calls the reference answer `_reference_gae`"):
        ch06.check_gae(answer)
    with pytest.raises(ExerciseFailed, match="calls the reference answer"):
        ch12.check_zero_at_target_mean(lambda net, obs: zero_at_target.ZeroAtTargetPolicy.forward(None, obs)[0])
    assert (ch06.reference_update, ch06.REFERENCE["gae"], ppo.compute_gae,
            zero_at_target.ZeroAtTargetPolicy.forward) == before
    assert answers["gae"] is before[1]
