"""``student-copy``: the course notebooks with their solutions replaced by ``raise NotImplementedError()``."""
from __future__ import annotations

from mirrorlab.cli.validate import existing
from mirrorlab.core.paths import REPO
from mirrorlab.course.student import make_student_copy


def add_parser(sub) -> None:
    p = sub.add_parser("student-copy", help="write the student copy of the notebooks (solutions taken out)")
    p.add_argument("out", metavar="OUT_DIR", help="folder for the student notebooks (e.g. student/)")
    p.add_argument("--notebooks", default=None, help="folder of the course notebooks (default: the checkout's notebooks/)")


def run(a) -> int:
    if a.notebooks:
        existing("--notebooks", a.notebooks, "folder", "give the folder of the course's .ipynb notebooks")
    written = make_student_copy(a.notebooks or REPO / "notebooks", a.out)
    print(f"wrote {len(written)} student notebooks to {a.out} ({sum(n for _, n in written)} solutions taken out)")
    return 0
