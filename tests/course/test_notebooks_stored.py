"""Every notebook is stored with its outputs (nbval compares against them) and is valid JSON."""
import json

import pytest

from conftest import ROOT

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def test_there_are_notebooks():
    assert NOTEBOOKS, "notebooks/ is empty"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_stored_with_outputs(path):
    cells = json.loads(path.read_text())["cells"]
    code = [c for c in cells if c["cell_type"] == "code" and "".join(c["source"]).strip()]
    assert code and all(c.get("execution_count") for c in code), f"{path.name}: run it before committing"
    assert any(c.get("outputs") for c in code)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_pictures_the_chapters_show_are_in_the_repository(path):
    import re

    cells = json.loads(path.read_text())["cells"]
    for c in cells:
        if c["cell_type"] == "markdown":
            for target in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", "".join(c["source"])):
                if not target.startswith("http"):
                    assert (path.parent / target).exists(), f"{path.name} shows {target}, which does not exist"
