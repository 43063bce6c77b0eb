"""Each chapter's stated run time agrees with benchmarks/notebook-times.json, so a stale statement fails."""
import json
import re

import pytest

from conftest import ROOT

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
MEASURED = json.loads((ROOT / "benchmarks" / "notebook-times.json").read_text())["seconds"]
TOLERANCE = 1.5
"""a stated time may differ from the measured one by this factor either way (a shared machine's times vary)"""

STATED = re.compile(r"(?:takes|runs in) about\s+(\d+|an?|one|two|three)\s+(s|seconds?|minutes?)\b")
WORDS = {"a": 1, "an": 1, "one": 1, "two": 2, "three": 3}


def stated_seconds(text: str) -> list[float]:
    """Every run time ``text`` states, in seconds ("takes about 40 s", "runs in about 2 minutes")."""
    out = []
    for number, unit in STATED.findall(text):
        value = float(WORDS.get(number, number))
        out.append(value * (60 if unit.startswith("minute") else 1))
    return out


def test_the_parser_reads_the_forms_the_chapters_use():
    assert stated_seconds("takes about 40 s on 2 CPU cores") == [40]
    assert stated_seconds("the notebook runs in about 20 seconds") == [20]
    assert stated_seconds("takes about a minute on one\nCPU core; runs in about two minutes") == [60, 120]


def test_every_notebook_was_timed():
    assert NOTEBOOKS and {p.name for p in NOTEBOOKS} == set(MEASURED)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_stated_run_time_agrees_with_the_measurement(path):
    cells = json.loads(path.read_text())["cells"]
    markdown = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")
    stated = stated_seconds(markdown)
    assert stated, f"{path.name} states no run time (e.g. 'takes about 40 s on 2 CPU cores')"
    measured = MEASURED[path.name]
    for s in stated:
        assert measured / TOLERANCE <= s <= measured * TOLERANCE, (
            f"{path.name} says it runs in about {s:.0f} s; benchmarks/notebook-times.json measured {measured:.0f} s")
