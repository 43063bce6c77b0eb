"""The chapters' stored pictures, kept light: every PNG output of a notebook in a 256-colour palette.

``make notebooks`` runs it after re-running the chapters (``python -m mirrorlab.course.images
notebooks/*.ipynb``). nbval compares a chapter's text outputs, not its pictures, so the stored outputs test the
same; the notebooks, which every clone holds, take about a third of the bytes for their figures.
"""
from __future__ import annotations

import base64
import json
import sys
from pathlib import Path

from mirrorlab.core.checkpoint import atomic_write_text
from mirrorlab.results.plots import compact_png_bytes


def compact_notebook(path: str | Path) -> tuple[int, int]:
    """Re-encode every ``image/png`` output of the notebook at ``path`` (atomically, only if one got smaller);
    returns its bytes before and after."""
    path = Path(path)
    text = path.read_text()
    nb = json.loads(text)
    changed = False
    for cell in nb["cells"]:
        for output in cell.get("outputs", []):
            data = output.get("data", {})
            if "image/png" not in data:
                continue
            old = data["image/png"]
            png = base64.b64decode("".join(old) if isinstance(old, list) else old)
            new = compact_png_bytes(png)
            if len(new) < len(png):
                data["image/png"] = base64.b64encode(new).decode("ascii") + ("\n" if str(old).endswith("\n") else "")
                changed = True
    if not changed:
        return len(text), len(text)
    # as Jupyter writes notebooks: one-space indent, non-ASCII kept, a closing newline
    new_text = json.dumps(nb, indent=1, ensure_ascii=False) + "\n"
    atomic_write_text(path, new_text)
    return len(text), len(new_text)


if __name__ == "__main__":  # python -m mirrorlab.course.images NOTEBOOK...
    for name in sys.argv[1:]:
        before, after = compact_notebook(name)
        print(f"{name}: {before / 1e6:.2f} MB -> {after / 1e6:.2f} MB")
