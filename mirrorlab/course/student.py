"""The student copy of the course: every notebook with its solutions taken out.

``python -m mirrorlab student-copy OUT_DIR`` (or ``make student-copy``, which
writes ``student/``) calls :func:`make_student_copy`.

The conventions the chapters follow, and the tests rely on:

- An **exercise cell** is a code cell that defines a function the learner
  writes. The part to write sits between a line ``### BEGIN SOLUTION`` and a
  line ``### END SOLUTION`` (whole lines; indented like the code they enclose).
- The **check cell** is the next code cell after an exercise cell. It calls a
  check from :mod:`mirrorlab.course.exercises`, e.g. ``ch02.check_tanh_derivative(tanh_derivative)``.
- An exercise cell and its check need nothing but the notebook's **first code
  cell** (its imports), so the pair can run on its own: that is how
  ``tests/test_exercises.py`` tries every check against the student copy.

In the student copy each region, both marker lines included, becomes
``raise NotImplementedError()`` at the BEGIN line's indentation; every output
and execution count is cleared.

- A **bug-hunt exercise** gives the learner working code with a bug in it rather
  than a stub. Its region holds the fixed lines, then a line ``### STUDENT VERSION``,
  then the buggy lines, each commented out (``# `` after the indentation). In the
  student copy the region becomes the buggy lines, uncommented, with no marker
  left to point at them; the check then fails with what the bug does. The check then fails with "... is not written
yet" until the learner writes the function. Everything else, markdown and the
rest of the code, is kept as it is.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from mirrorlab.core.errors import MirrorlabError

BEGIN = "### BEGIN SOLUTION"
END = "### END SOLUTION"
STUB = "raise NotImplementedError()"
STUDENT = "### STUDENT VERSION"


def strip_solutions(source: str, where: str = "cell") -> tuple[str, int]:
    """``source`` with each BEGIN..END region replaced by the stub; also the number of regions.

    ``where`` names the cell in error messages. Raises :class:`MirrorlabError`
    for a BEGIN without END, an END without BEGIN, or a BEGIN inside a region,
    and for a misplaced or uncommented ``### STUDENT VERSION`` (a bug hunt's buggy lines).
    """
    out, begun, regions, student = [], None, 0, None
    for number, line in enumerate(source.splitlines(keepends=True), 1):
        marker = line.strip()
        if marker == STUDENT:
            if begun is None:
                raise MirrorlabError(f"{where}: `{STUDENT}` on line {number} is outside a solution: put it between "
                                     f"`{BEGIN}` and `{END}`")
            if student is not None:
                raise MirrorlabError(f"{where}: a second `{STUDENT}` on line {number} (the first is on line {student}): "
                                     f"a solution has one student version")
            out.pop()  # the stub: the student gets the lines that follow instead
            student = number
        elif marker == BEGIN:
            if begun is not None:
                raise MirrorlabError(f"{where}: `{BEGIN}` on line {number} comes before the END of the one on line "
                                     f"{begun}: solutions do not nest, add the missing `{END}`")
            begun = number
            indent = line[: len(line) - len(line.lstrip())]
            out.append(f"{indent}{STUB}\n")
        elif marker == END:
            if begun is None:
                raise MirrorlabError(f"{where}: `{END}` on line {number} has no `{BEGIN}` before it: add one or "
                                     f"remove it")
            begun, student = None, None
            regions += 1
        elif begun is None:
            out.append(line)
        elif student is not None:
            indent = line[: len(line) - len(line.lstrip())]
            body = line[len(indent):]
            if not body.strip():
                out.append(line)
                continue
            if not body.startswith("#"):
                raise MirrorlabError(f"{where}: line {number}, in the student version of line {student}, is not "
                                     f"commented out: write it as `# ` + code, so that the solution does not run it")
            text = body[2:] if body.startswith("# ") else body[1:]
            out.append(indent + text if text.strip() else "\n")
    if begun is not None:
        raise MirrorlabError(f"{where}: `{BEGIN}` on line {begun} has no `{END}` after it: add one")
    text = "".join(out)
    # the last line of a cell has no newline in a notebook; keep it that way when the stub ends the cell
    if not source.endswith("\n") and text.endswith("\n"):
        text = text[:-1]
    return text, regions


def _source(cell: dict) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def student_notebook(nb: dict, name: str = "notebook") -> tuple[dict, int]:
    """The student version of a notebook (a dict as in the .ipynb JSON) and its number of solutions."""
    total = 0
    cells = []
    for i, cell in enumerate(nb.get("cells", []), 1):
        cell = dict(cell)
        if cell.get("cell_type") == "code":
            text, n = strip_solutions(_source(cell), f"{name} cell {i}")
            total += n
            cell["source"] = text.splitlines(keepends=True)
            cell["outputs"] = []
            cell["execution_count"] = None
            # run timestamps would tell when the solutions were executed; they are outputs too
            cell["metadata"] = {k: v for k, v in cell.get("metadata", {}).items() if k not in ("execution", "ExecuteTime")}
        cells.append(cell)
    return {**nb, "cells": cells}, total


def _read(path: Path) -> dict:
    try:
        nb = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise MirrorlabError(f"{path} is not a readable notebook ({str(e).splitlines()[0]}): fix or remove it") from None
    if not isinstance(nb, dict) or not isinstance(nb.get("cells"), list):
        raise MirrorlabError(f"{path} is not a notebook (no list of cells): fix or remove it")
    return nb


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path``, then rename: never a half-written notebook."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def make_student_copy(src_dir, out_dir) -> list[tuple[Path, int]]:
    """Write the student version of every ``src_dir/*.ipynb`` into ``out_dir``.

    Returns ``(written path, number of solutions replaced)`` per notebook.
    Every notebook is checked before any is written, so a marker mistake
    leaves ``out_dir`` as it was. Raises :class:`MirrorlabError` for a missing
    ``src_dir``, one without notebooks, an ``out_dir`` that is ``src_dir`` or
    inside it (the solutions would be overwritten, or the copies collected as
    course notebooks), or unbalanced markers.
    """
    src, out = Path(src_dir), Path(out_dir)
    if not src.is_dir():
        raise MirrorlabError(f"notebooks folder {src} does not exist: pass the folder that holds the course's .ipynb files")
    if out.resolve() == src.resolve() or src.resolve() in out.resolve().parents:
        raise MirrorlabError(f"OUT_DIR {out} is the notebooks folder {src} or inside it: the student copy would "
                             f"overwrite or sit among the solutions, choose another folder (e.g. student/)")
    if out.exists() and not out.is_dir():
        raise MirrorlabError(f"OUT_DIR {out} is a file: choose a folder")
    paths = sorted(src.glob("*.ipynb"))
    if not paths:
        raise MirrorlabError(f"notebooks folder {src} holds no .ipynb files")
    copies = [(p.name, *student_notebook(_read(p), p.name)) for p in paths]
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, nb, n in copies:
        # the layout nbformat writes (indent 1, sorted keys), so diffs against the course stay small
        _write_atomic(out / name, json.dumps(nb, indent=1, sort_keys=True, ensure_ascii=False) + "\n")
        written.append((out / name, n))
    return written
