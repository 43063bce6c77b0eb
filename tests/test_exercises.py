"""The chapters' exercise checks and the student copy.

(a) every check accepts the reference answer and names the usual mistakes;
(b) the student copy has no solutions and no outputs, and on it every check
    fails with "... is not written yet" (run in a real kernel, as a learner would);
(c) the full notebooks' checks pass: nbval runs them, and here their stored
    outputs are checked to say "correct";
(d) ``python -m mirrorlab student-copy`` works and its errors are one line.
"""
import json
import re

import pytest
import torch

from conftest import ROOT, error_line
from mirrorlab.errors import MirrorlabError
from mirrorlab.exercises import ExerciseFailed, ch02, ch03, ch04
from mirrorlab.student import BEGIN, END, make_student_copy, strip_solutions

NOTEBOOKS = ROOT / "notebooks"
MODULES = {"ch02": ch02, "ch03": ch03, "ch04": ch04}


# ---------------------------------------------------------------- (a) the checks

@pytest.mark.parametrize("module, name", [(m, n) for m, mod in MODULES.items() for n in mod.CHECKS])
def test_check_accepts_the_reference(module, name, capsys):
    mod = MODULES[module]
    mod.CHECKS[name](mod.REFERENCE[name])
    assert capsys.readouterr().out.startswith(f"correct: {name}")


def _sigmoid_slope(x):
    s = torch.sigmoid(x)
    return s * (1 - s)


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


def _backward_without_tanh_slope(x, y, W1, b1, W2, b2):
    h = torch.tanh(x @ W1.T + b1)
    d = 2 * (h @ W2.T + b2 - y) / y.numel()
    dz = d @ W2  # forgets * (1 - h ** 2)
    return dz.T @ x, dz.sum(0), d.T @ h, d.sum(0)


def _backward_summed(x, y, W1, b1, W2, b2):
    grads = ch03.REFERENCE["manual_backward"](x, y, W1, b1, W2, b2)
    return tuple(g * y.numel() for g in grads)


def _backward_transposed(x, y, W1, b1, W2, b2):
    dW1, db1, dW2, db2 = ch03.REFERENCE["manual_backward"](x, y, W1, b1, W2, b2)
    return dW1.T, db1, dW2, db2


def _understanding_without_stride(n, d):
    side = n
    for _ in range(3):
        side = side - 5 + 1
    return 3 * 25 * 64 + 64 + 2 * (64 * 25 * 64 + 64) + 64 * side * side * 128 + 128 + 128 * d + d


def _not_written(*args):
    raise NotImplementedError()


WRONG = [
    # (module, exercise, wrong answer, words its message must contain)
    ("ch02", "dense_layer", lambda x, W, b, phi: phi(x @ W.T) + b, "the bias goes inside the activation"),
    ("ch02", "dense_layer", lambda x, W, b, phi: phi(x @ W + b), "W is (out, in) as in torch's nn.Linear"),
    ("ch02", "dense_layer", lambda x, W, b, phi: x @ W.T + b, "forgets the activation"),
    ("ch02", "tanh_derivative", _sigmoid_slope, "this is the derivative of sigmoid, not tanh"),
    ("ch02", "tanh_derivative", lambda x: 1 - torch.tanh(x), "forgets the square"),
    ("ch02", "tanh_derivative", lambda x: 1 - x ** 2, "squares the input"),
    ("ch02", "tanh_derivative", lambda x: torch.cos(x), "tanh_derivative(x) is"),  # unrecognised: the values
    ("ch02", "relu_derivative", lambda x: torch.relu(x), "this is ReLU(x) itself"),
    ("ch02", "relu_derivative", lambda x: (x >= 0).double(), "at exactly x = 0 use slope 0"),
    ("ch02", "sigmoid_from_tanh", lambda x: (1 + torch.tanh(x)) / 2, "tanh's argument must be halved"),
    ("ch02", "sigmoid_from_tanh", lambda x: torch.tanh(x / 2) / 2, "the shift is missing"),
    ("ch03", "manual_backward", _backward_without_tanh_slope, "forgets its derivative: multiply by 1 - h^2"),
    ("ch03", "manual_backward", _backward_summed, "yours are sums"),
    ("ch03", "manual_backward", _backward_transposed, "transpose it"),
    ("ch03", "manual_backward", lambda *a: ch03.REFERENCE["manual_backward"](*a)[:3], "should return four gradients"),
    ("ch03", "sgd_momentum_step", lambda p, g, b, lr, mu: (p - lr * (mu * b + (1 - mu) * g), mu * b + (1 - mu) * g),
     "not an average with weight (1 - momentum)"),
    ("ch03", "sgd_momentum_step", lambda p, g, b, lr, mu: (p - lr * g, mu * b + g), "the step uses the gradient"),
    ("ch03", "adam_step", _adam_without_bias_correction, "the bias correction of Adam is missing"),
    ("ch03", "adam_step", _adam_thesis_typo, "v decays with beta2, not beta1"),
    ("ch03", "adam_step", _adam_eps_inside, "eps goes outside the square root"),
    ("ch04", "conv_output_size", lambda n, k, s, p: n + 2 * p - k + 1, "the output size formula forgets the stride"),
    ("ch04", "conv_output_size", lambda n, k, s, p: (n - k) // s + 1, "forgets the padding"),
    ("ch04", "conv_output_size", lambda n, k, s, p: (n + 2 * p - k) / s + 1, "not a whole number"),
    ("ch04", "mlp_parameter_count", lambda sizes: sum(a * b for a, b in zip(sizes, sizes[1:])), "forgets the biases"),
    ("ch04", "rnn_parameter_count", lambda i, h: h * (i + h) + h, "two bias vectors"),
    ("ch04", "rnn_parameter_count", lambda i, h: h * i + 2 * h, "forgets the recurrent weights"),
    ("ch04", "understanding_parameter_count", _understanding_without_stride, "forgets the stride"),
    ("ch04", "understanding_parameter_count", lambda n, d: 243_204, "understanding_parameter_count(64, 4) is 243204"),
    ("ch03", "adam_step", _not_written, "adam_step is not written yet"),
    ("ch04", "conv_output_size", "18", "should be a function"),
]


@pytest.mark.parametrize("module, name, wrong, words", WRONG, ids=[f"{n}-{w[:30]}" for _, n, _, w in WRONG])
def test_check_names_the_mistake(module, name, wrong, words):
    if callable(wrong):
        wrong.__name__ = name  # as the learner's function would be called
    with pytest.raises(ExerciseFailed) as e:
        MODULES[module].CHECKS[name](wrong)
    message = str(e.value)
    assert words in message
    assert "\n" not in message and message.count(". ") == 0, f"not one sentence: {message}"


# ---------------------------------------------------------------- the student-copy tool

def _code(nb):
    return [c for c in nb["cells"] if c["cell_type"] == "code"]


def _text(cell):
    return "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]


def _has_marker(cell, marker=BEGIN):
    return cell["cell_type"] == "code" and any(line.strip() == marker for line in _text(cell).splitlines())


def test_strip_solutions_keeps_the_indentation_and_the_rest():
    src = f"def f(x):\n    # a comment stays\n    {BEGIN}\n    y = x + 1\n    return y\n    {END}\n\nz = 1\n"
    out, n = strip_solutions(src)
    assert n == 1
    assert out == "def f(x):\n    # a comment stays\n    raise NotImplementedError()\n\nz = 1\n"
    two, n = strip_solutions(f"{BEGIN}\na = 1\n{END}\nb = 2\n  {BEGIN}\n  c = 3\n  {END}")
    assert n == 2 and two == "raise NotImplementedError()\nb = 2\n  raise NotImplementedError()"


@pytest.mark.parametrize("src, words", [
    (f"def f():\n    {BEGIN}\n    return 1\n", "has no `### END SOLUTION` after it"),
    (f"def f():\n    return 1\n    {END}\n", "has no `### BEGIN SOLUTION` before it"),
    (f"{BEGIN}\na = 1\n{BEGIN}\nb = 2\n{END}\n", "solutions do not nest"),
])
def test_unbalanced_markers_are_one_line_errors(src, words):
    with pytest.raises(MirrorlabError) as e:
        strip_solutions(src, "nb.ipynb cell 3")
    assert words in str(e.value) and "nb.ipynb cell 3" in str(e.value) and "\n" not in str(e.value)


def _notebook(path, cells):
    nb = {"cells": [{"cell_type": kind, "metadata": {}, "source": src,
                     **({"outputs": [{"output_type": "stream", "name": "stdout", "text": "x\n"}],
                         "execution_count": 1} if kind == "code" else {})} for kind, src in cells],
          "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    path.write_text(json.dumps(nb))


def test_make_student_copy_errors(tmp_path):
    with pytest.raises(MirrorlabError, match="does not exist"):
        make_student_copy(tmp_path / "nowhere", tmp_path / "out")
    src = tmp_path / "nbs"
    src.mkdir()
    with pytest.raises(MirrorlabError, match="holds no .ipynb files"):
        make_student_copy(src, tmp_path / "out")
    _notebook(src / "a.ipynb", [("markdown", f"{BEGIN} in prose is left alone"), ("code", "x = 1")])
    _notebook(src / "b.ipynb", [("code", f"def f():\n    {BEGIN}\n    return 1")])
    for out in (src, src / "sub"):
        with pytest.raises(MirrorlabError, match="is the notebooks folder"):
            make_student_copy(src, out)
    with pytest.raises(MirrorlabError, match=r"b.ipynb cell 1: `### BEGIN SOLUTION` on line 2 has no"):
        make_student_copy(src, tmp_path / "out")
    assert not (tmp_path / "out").exists(), "nothing is written when one notebook is wrong"
    (src / "b.ipynb").unlink()
    written = make_student_copy(src, tmp_path / "out")
    assert [p.name for p, _ in written] == ["a.ipynb"]
    nb = json.loads((tmp_path / "out" / "a.ipynb").read_text())
    assert _text(nb["cells"][0]) == f"{BEGIN} in prose is left alone"
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["a.ipynb"], "no temporary files left behind"


@pytest.fixture(scope="module")
def student(tmp_path_factory):
    out = tmp_path_factory.mktemp("student")
    make_student_copy(NOTEBOOKS, out)
    return out


def _exercises(nb):
    """(function name, solution cell, check cell) for each exercise: a solution cell and the next code cell."""
    code = _code(nb)
    found = []
    for i, cell in enumerate(code):
        if _has_marker(cell):
            name = re.search(r"^def (\w+)\(", _text(cell), re.M).group(1)
            found.append((name, cell, code[i + 1]))
    return found


EXERCISE_NOTEBOOKS = [p for p in sorted(NOTEBOOKS.glob("*.ipynb"))
                      if any(_has_marker(c) for c in json.loads(p.read_text())["cells"])]


def test_every_chapter_has_exercises():
    names = [p.name for p in EXERCISE_NOTEBOOKS]
    assert names == [p.name for p in sorted(NOTEBOOKS.glob("*.ipynb"))]
    # COURSE.md's chapters 01-12 and 15 (13 and 14, moving targets and the dance, come with that work)
    assert [n[:2] for n in names] == [f"{i:02d}" for i in (*range(1, 13), 15)]


@pytest.mark.parametrize("path", EXERCISE_NOTEBOOKS, ids=lambda p: p.name)
def test_student_copy_has_no_solutions_and_no_outputs(student, path):
    full, copy = json.loads(path.read_text()), json.loads((student / path.name).read_text())
    assert len(full["cells"]) == len(copy["cells"])
    assert not any(_has_marker(c, BEGIN) or _has_marker(c, END) for c in copy["cells"])
    for a, b in zip(full["cells"], copy["cells"]):
        if b["cell_type"] == "code":
            assert b["outputs"] == [] and b["execution_count"] is None
            if not _has_marker(a):
                assert _text(a) == _text(b), "code without solutions is copied as it is"
        else:
            assert a == b
    exercises = _exercises(full)
    assert len(exercises) >= 2, f"{path.name}: a chapter has at least two exercises"
    stubs = _exercises_in_copy(copy, [name for name, _, _ in exercises])
    assert all("raise NotImplementedError()" in _text(cell) for cell in stubs)


def _exercises_in_copy(copy, names):
    return [c for c in _code(copy) if any(re.search(rf"^def {n}\(", _text(c), re.M) for n in names)]


@pytest.mark.parametrize("path", EXERCISE_NOTEBOOKS, ids=lambda p: p.name)
def test_full_notebooks_store_passing_checks(path):
    # (c): nbval re-runs them; here, that what is stored is a pass, not an error
    for name, _, check in _exercises(json.loads(path.read_text())):
        text = "".join("".join(o.get("text", "")) for o in check["outputs"])
        assert f"check_{name}({name})" in _text(check), f"the cell after {name} checks it"
        assert text.startswith(f"correct: {name}"), f"{path.name}: stored check of {name} did not pass"


@pytest.mark.parametrize("path", EXERCISE_NOTEBOOKS, ids=lambda p: p.name)
def test_student_checks_fail_with_not_written_yet(student, path):
    """The student notebook's imports, then each stub and its check, in a fresh kernel."""
    import nbformat
    from nbclient import NotebookClient

    full, copy = json.loads(path.read_text()), nbformat.read(student / path.name, as_version=4)
    code = [c for c in copy.cells if c.cell_type == "code"]
    names = [name for name, _, _ in _exercises(full)]
    cells = [code[0]]
    for name in names:
        i = next(k for k, c in enumerate(code) if re.search(rf"^def {name}\(", c.source, re.M))
        cells += [code[i], code[i + 1]]
    copy.cells = cells
    NotebookClient(copy, timeout=120, kernel_name="python3", allow_errors=True,
                   resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    assert not [o for o in cells[0].outputs if o.output_type == "error"], "the imports cell runs"
    for name, stub, check in zip(names, cells[1::2], cells[2::2]):
        assert not [o for o in stub.outputs if o.output_type == "error"], f"defining the stub {name} runs"
        errors = [o for o in check.outputs if o.output_type == "error"]
        assert errors and errors[0].ename == "ExerciseFailed", f"{name}: {check.outputs}"
        assert errors[0].evalue.startswith(f"{name} is not written yet")


# ---------------------------------------------------------------- (d) the command line

def test_cli_student_copy(cli, tmp_path):
    p = cli("student-copy", tmp_path / "student", check=True)
    assert "student notebooks" in p.stdout
    written = sorted(q.name for q in (tmp_path / "student").glob("*.ipynb"))
    assert written == sorted(q.name for q in NOTEBOOKS.glob("*.ipynb"))


@pytest.mark.parametrize("args, message", [
    (["student-copy", "notebooks"], "is the notebooks folder"),
    (["student-copy", "out", "--notebooks", "no/such"], "notebooks folder no/such does not exist"),
])
def test_cli_student_copy_errors_are_one_line(cli, args, message):
    p = cli(*args)
    line = error_line(p.stderr)
    assert p.returncode == 2 and "\n" not in line and "Traceback" not in line
    assert message in line


def test_cli_unbalanced_markers_are_one_line(cli, tmp_path):
    (tmp_path / "nbs").mkdir()
    _notebook(tmp_path / "nbs" / "x.ipynb", [("code", f"{END}\n")])
    p = cli("student-copy", tmp_path / "out", "--notebooks", tmp_path / "nbs")
    line = error_line(p.stderr)
    assert p.returncode == 2 and "\n" not in line
    assert "x.ipynb cell 1: `### END SOLUTION` on line 1 has no `### BEGIN SOLUTION` before it" in line
