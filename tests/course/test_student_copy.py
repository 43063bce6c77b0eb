"""The student copy: its tool, and what it makes of the course.

(b) the student copy has no solutions and no outputs, and on it every check fails with
    "... is not written yet" (a bug hunt's, with what the bug does), run in a real kernel as a learner would;
(c) the full notebooks' checks pass: nbval runs them, and here their stored outputs are checked to say "correct";
(d) ``python -m mirrorlab student-copy`` works and its errors are one line; ``make course`` makes it and
    opens it in JupyterLab.
"""
import json
import re
import subprocess

import pytest

from conftest import ROOT, error_line
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.course.student import BEGIN, END, STUDENT, make_student_copy, strip_solutions

NOTEBOOKS = ROOT / "notebooks"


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
    assert [n[:2] for n in names] == [f"{i:02d}" for i in range(1, 16)]  # chapters 01-15, none missing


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
            assert STUDENT not in _text(b), "no marker points the learner at a bug"
        else:
            assert a == b
    exercises = _exercises(full)
    assert len(exercises) >= 2, f"{path.name}: a chapter has at least two exercises"
    hunts = [name for name, solution, _ in exercises if STUDENT in _text(solution)]
    stubs = _exercises_in_copy(copy, [name for name, _, _ in exercises if name not in hunts])
    assert all("raise NotImplementedError()" in _text(cell) for cell in stubs)
    for cell in _exercises_in_copy(copy, hunts):
        assert "raise NotImplementedError()" not in _text(cell), "a bug hunt gives the learner the script to fix"


def _exercises_in_copy(copy, names):
    return [c for c in _code(copy) if any(re.search(rf"^def {n}\(", _text(c), re.M) for n in names)]


@pytest.mark.parametrize("path", EXERCISE_NOTEBOOKS, ids=lambda p: p.name)
def test_full_notebooks_store_passing_checks(path):
    # (c): nbval re-runs them; here, that what is stored is a pass, not an error
    for name, _, check in _exercises(json.loads(path.read_text())):
        text = "".join("".join(o.get("text", "")) for o in check["outputs"])
        assert f"check_{name}({name})" in _text(check), f"the cell after {name} checks it"
        assert text.startswith(f"correct: {name}"), f"{path.name}: stored check of {name} did not pass"


@pytest.fixture(scope="module")
def student_checks_run(student):
    """Every student notebook's imports cell, then each stub and its check, all in one fresh kernel (a kernel
    and torch's import cost seconds each; a chapter's imports cell comes first, so it runs on its own names):
    {notebook name: (imports cell, [(name, stub cell, check cell)])}."""
    import nbformat
    from nbclient import NotebookClient

    run, parts = nbformat.v4.new_notebook(), {}
    for path in EXERCISE_NOTEBOOKS:
        full, copy = json.loads(path.read_text()), nbformat.read(student / path.name, as_version=4)
        code = [c for c in copy.cells if c.cell_type == "code"]
        exercises = []
        for name, _, _ in _exercises(full):
            i = next(k for k, c in enumerate(code) if re.search(rf"^def {name}\(", c.source, re.M))
            exercises.append((name, code[i], code[i + 1]))
        parts[path.name] = (code[0], exercises)
        run.cells += [code[0]] + [c for _, stub, check in exercises for c in (stub, check)]
    NotebookClient(run, timeout=120, kernel_name="python3", allow_errors=True,
                   resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    return parts


@pytest.mark.parametrize("path", EXERCISE_NOTEBOOKS, ids=lambda p: p.name)
def test_student_checks_fail_with_not_written_yet(student_checks_run, path):
    """The student notebook's imports, then each stub and its check, in a real kernel."""
    imports, exercises = student_checks_run[path.name]
    assert not [o for o in imports.outputs if o.output_type == "error"], "the imports cell runs"
    hunts = {name for name, solution, _ in _exercises(json.loads(path.read_text())) if STUDENT in _text(solution)}
    for name, stub, check in exercises:
        assert not [o for o in stub.outputs if o.output_type == "error"], f"defining the stub {name} runs"
        errors = [o for o in check.outputs if o.output_type == "error"]
        assert errors and errors[0].ename == "ExerciseFailed", f"{name}: {check.outputs}"
        # a bug hunt's student copy is the buggy script, which runs and is caught by what it does
        want = "the bug is still there" if name in hunts else f"{name} is not written yet"
        assert errors[0].evalue.startswith(want), errors[0].evalue


# ---------------------------------------------------------------- (d) the command line

def test_cli_student_copy(cli, tmp_path):
    p = cli("student-copy", tmp_path / "student", check=True)
    assert "student notebooks" in p.stdout
    written = sorted(q.name for q in (tmp_path / "student").glob("*.ipynb"))
    assert written == sorted(q.name for q in NOTEBOOKS.glob("*.ipynb"))


@pytest.mark.parametrize("args, message", [
    (["student-copy", "notebooks"], "is the notebooks folder"),
    (["student-copy", "out", "--notebooks", "no/such"], "--notebooks: no/such does not exist"),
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


def test_a_bug_hunt_gives_the_buggy_lines_uncommented():
    src = (f"def f(x):\n    y = 1\n    {BEGIN}\n    z = x + y\n    {STUDENT}\n    # z = x - y\n    #\n"
           f"    #     # kept indented\n    {END}\n    return z\n")
    out, n = strip_solutions(src)
    assert n == 1
    assert out == "def f(x):\n    y = 1\n    z = x - y\n\n        # kept indented\n    return z\n"
    namespace = {}
    exec(src, namespace)  # the solution runs the fixed line only
    assert namespace["f"](2) == 3


@pytest.mark.parametrize("src, words", [
    (f"{STUDENT}\nx = 1\n", "is outside a solution"),
    (f"{BEGIN}\nx = 1\n{STUDENT}\nx = 2\n{END}\n", "is not commented out"),
])
def test_bug_hunt_marker_mistakes_are_one_line_errors(src, words):
    with pytest.raises(MirrorlabError) as e:
        strip_solutions(src, "nb.ipynb cell 2")
    assert words in str(e.value) and "nb.ipynb cell 2" in str(e.value) and "\n" not in str(e.value)


def test_make_course_writes_the_student_copy_and_opens_jupyterlab():
    """``make -n course``: the commands it would run, without running them."""
    p = subprocess.run(["make", "-n", "course"], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    copy = next(i for i, l in enumerate(lines) if "-m mirrorlab student-copy student" in l)
    lab = next(i for i, l in enumerate(lines) if "jupyter lab student/" in l)
    assert copy < lab, "the copy is written before JupyterLab opens it"


def _lab_line(*make_args):
    p = subprocess.run(["make", "-n", "course", *make_args], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    return next(l for l in p.stdout.splitlines() if "jupyter lab student/" in l)


def test_make_course_allows_root_only_as_root():
    """JupyterLab refuses to start as root without ``--allow-root``: ``make course`` passes it when ``id -u`` is 0
    (``LAB_USER_ID`` stands in for ``id -u``, so both cases run as whichever user runs the tests)."""
    import os

    assert "--allow-root" in _lab_line("LAB_USER_ID=0").split()
    assert "--allow-root" not in _lab_line("LAB_USER_ID=1000").split()
    assert ("--allow-root" in _lab_line().split()) == (os.getuid() == 0)
