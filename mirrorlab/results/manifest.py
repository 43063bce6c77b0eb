"""``data/manifest.json``: every shipped file, what made it, its size and its SHA-256.

A clone can check that what it holds is what the tables were made from (:func:`check_manifest`, run by the
tests), and a reader can see for each file the recipe and training seed behind it, the git commit of the code
that wrote it and the command that remakes it. ``reproduce --retrain --ship`` rewrites it after shipping;
``python -m mirrorlab.results.manifest`` rewrites it by hand (after remaking a pose pool, say).

Each entry of ``files`` (keyed by the path under ``data/``, POSIX form)::

    {"bytes": 1685103, "sha256": "3f...", "recipe": "reacher-modular", "seed": 0,
     "commit": "fea4d18...", "made_by": "python -m mirrorlab reproduce --retrain --only reacher-modular"}

``recipe`` and ``seed`` are null for files no recipe makes (the pose pools, chapter 10's scratch runs).
"""
from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

from mirrorlab.core.checkpoint import atomic_write_text
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.core.paths import DATA, REPO

MANIFEST = "manifest.json"
NOT_LISTED = {MANIFEST, "README.md"}
"""the files of data/ the manifest does not list: itself, and the page that explains the folder"""


def sha256(path: Path) -> str:
    """The SHA-256 of ``path``'s bytes, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def data_files(data: Path) -> list[str]:
    """Every file under ``data`` the manifest lists, as POSIX paths relative to it, sorted."""
    return sorted(p.relative_to(data).as_posix() for p in data.rglob("*")
                  if p.is_file() and p.relative_to(data).as_posix() not in NOT_LISTED)


def _provenance(data: Path, rel: str) -> dict:
    """recipe, seed, commit and made_by of the file ``rel``, from the records of the folder it sits in."""
    folder = (data / rel).parent
    recipe_file, run_file = folder / "recipe.json", folder / "run.json"
    if recipe_file.exists():
        made = json.loads(recipe_file.read_text())
        return {"recipe": made["recipe"], "seed": made["seed"], "commit": made["stages"][-1]["git_commit"],
                "made_by": made["command"]}
    if run_file.exists():
        run = json.loads(run_file.read_text())
        return {"recipe": None, "seed": run.get("seed"), "commit": run.get("git_commit"), "made_by": run.get("command")}
    # a pool, or a file no record describes: the commit that last wrote it (None outside git)
    log = subprocess.run(["git", "log", "-1", "--format=%H", "--", str((data / rel).resolve())], cwd=REPO,
                         capture_output=True, text=True)
    made = {"recipe": None, "seed": None, "commit": log.stdout.strip() or None, "made_by": None}
    if folder.name in ("poses", "sequences") and rel.endswith(".npz"):  # poses/reacher-test.npz
        agent, pool = Path(rel).stem.rsplit("-", 1)
        made["made_by"] = f"python -m mirrorlab poses --{'pool' if folder.name == 'poses' else 'sequences'} {pool} --env {agent}"
    return made


def build_manifest(data: str | Path = DATA) -> dict:
    """The manifest of ``data`` as it is now."""
    data = Path(data)
    files = {}
    for rel in data_files(data):
        path = data / rel
        files[rel] = {"bytes": path.stat().st_size, "sha256": sha256(path), **_provenance(data, rel)}
    return {"about": "every file of data/: what made it, its size and SHA-256 (mirrorlab.results.manifest)",
            "files": files}


def write_manifest(data: str | Path = DATA) -> Path:
    """Rewrite ``data/manifest.json`` (atomically) from the files there."""
    path = Path(data) / MANIFEST
    atomic_write_text(path, json.dumps(build_manifest(data), indent=1) + "\n")
    return path


def check_manifest(data: str | Path = DATA) -> list[str]:
    """What differs between ``data/`` and its manifest: each missing, unlisted or changed file (empty: they match)."""
    data = Path(data)
    path = data / MANIFEST
    if not path.exists():
        raise MirrorlabError(f"{path} does not exist: write it with python -m mirrorlab.results.manifest")
    listed = json.loads(path.read_text())["files"]
    here = set(data_files(data))
    problems = [f"{rel}: listed, not in {data}" for rel in sorted(set(listed) - here)]
    problems += [f"{rel}: in {data}, not listed" for rel in sorted(here - set(listed))]
    for rel in sorted(here & set(listed)):
        size = (data / rel).stat().st_size
        if size != listed[rel]["bytes"]:
            problems.append(f"{rel}: {size} bytes, the manifest says {listed[rel]['bytes']}")
        elif sha256(data / rel) != listed[rel]["sha256"]:
            problems.append(f"{rel}: its SHA-256 differs from the manifest's")
    return problems


if __name__ == "__main__":  # python -m mirrorlab.results.manifest [DATA]
    where = Path(sys.argv[1]) if len(sys.argv) > 1 else DATA
    print(f"wrote {write_manifest(where)} ({len(data_files(where))} files)")
