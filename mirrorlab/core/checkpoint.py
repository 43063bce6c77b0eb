"""Checkpoints: the weights, the config, and who made them.

A checkpoint is a plain dict saved with ``torch.save`` that loads with
``torch.load(weights_only=True)``: tensors, numbers, strings, lists and
dicts only. It holds:

- ``format`` ("mirrorlab-checkpoint") and ``version`` (1);
- ``env``, ``approach``, ``env_kwargs``, ``preset``, ``ppo`` (every setting of the run, :meth:`mirrorlab.learning.settings.Settings.flat`);
- ``policy``: the policy's ``state_dict`` (network + log std);
- ``frames``, ``updates``, ``seed``, ``total_frames``;
- ``command`` (the command line that trained it) and ``git_commit``;
- for resuming, in ``last.pt`` only: ``optimizer`` and ``rng`` (torch generator states).

A shipped checkpoint (``data/``) is :func:`slim`: it keeps what evaluation and grafting read (the weights,
the normalisation statistics inside them, the settings and the provenance) and drops the resume state,
which only a run folder under ``runs/`` needs.

Files are written atomically (temp file + rename), so a crash while saving
leaves the previous checkpoint intact.
"""
from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import torch

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.core.paths import REPO

FORMAT = "mirrorlab-checkpoint"
VERSION = 1
RESUME_KEYS = ("optimizer", "rng")
"""what only resuming a run reads: the optimiser's moments and the random generators' states"""


def slim(ckpt: dict) -> dict:
    """``ckpt`` without :data:`RESUME_KEYS`: what a shipped checkpoint holds. Loading, evaluating and
    grafting read the same from both; only ``train``'s resume needs the full one (about 2.5 times larger:
    Adam keeps two moments per weight)."""
    return {k: v for k, v in ckpt.items() if k not in RESUME_KEYS}


def git_commit() -> str:
    """The commit of the mirrorlab checkout ("unknown" outside git), "+dirty" if changed."""
    root = REPO
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        if sha.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "mirrorlab"],
                               cwd=root, capture_output=True, text=True, timeout=10)
        return sha.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def command_line() -> str:
    """The command that is running, as a user would type it."""
    argv = list(sys.argv)
    if argv and argv[0].endswith("__main__.py"):
        argv = ["python", "-m", "mirrorlab"] + argv[1:]
    return " ".join(argv)


def atomic_save(obj, path: str | Path) -> None:
    """``torch.save`` to a temp file in the same folder, then rename over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(obj, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to a temp file in the same folder, then rename over ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def load_checkpoint(path: str | Path, expect: dict | None = None) -> dict:
    """Load a mirrorlab checkpoint safely (``weights_only=True``).

    ``expect`` maps keys to required values (e.g. ``{"approach": "modular"}``);
    a missing, corrupt, foreign or mismatched file raises a one-line
    :class:`MirrorlabError` naming the file and the problem.
    """
    path = Path(path)
    if not path.exists():
        raise MirrorlabError(f"checkpoint {path} does not exist: check the path (shipped ones are in data/)")
    if path.is_dir():
        inside = path / "best.pt"
        raise MirrorlabError(f"checkpoint {path} is a folder, not a file: give "
                             f"{inside if inside.exists() else 'a checkpoint file (a run folder holds best.pt)'}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, zipfile.BadZipFile, OSError, ValueError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise MirrorlabError(f"checkpoint {path} is corrupt or not a torch file ({first[:120]}): retrain or re-download it") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise MirrorlabError(f"checkpoint {path} is not a mirrorlab checkpoint (no 'format: {FORMAT}' entry): "
                             f"give one that `python -m mirrorlab train` or `understand` wrote")
    if ckpt.get("version") != VERSION:
        raise MirrorlabError(f"checkpoint {path} has format version {ckpt.get('version')}, this mirrorlab reads "
                             f"{VERSION}: use the mirrorlab that wrote it, or make it again with this one")
    for key, value in (expect or {}).items():
        if ckpt.get(key) != value:
            raise MirrorlabError(f"checkpoint {path} is for {key} {ckpt.get(key)!r}, not {value!r}: give one made "
                                 f"for {key} {value!r}")
    return ckpt
