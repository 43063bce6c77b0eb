"""Where the course's shipped files are: ``data/`` and ``figures/`` of the checkout.

mirrorlab is installed editable (``pip install -e .``) from its repository, so
the folders sit beside the package. ``MIRRORLAB_DATA`` overrides ``data/``.
"""
from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]  # mirrorlab/core/paths.py -> the repository
DATA = Path(os.environ.get("MIRRORLAB_DATA", REPO / "data"))
FIGURES = REPO / "figures"


def in_repo(path: str | Path) -> str:
    """``path`` as results files record it: relative to the checkout when inside it
    (data/reacher-modular/last.pt, the same on every clone), else as given."""
    p = Path(path)
    try:
        return p.resolve().relative_to(REPO).as_posix()
    except ValueError:
        return str(path)
