"""The package's layers hold (pyproject.toml's [tool.importlinter] contracts), and lint-imports catches an
arrow that breaks them: an import planted in a copy of the package fails the contract it breaks."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

LINT_IMPORTS = Path(sys.executable).parent / "lint-imports"


def _lint(cwd: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` run in ``cwd`` (its pyproject.toml) on the ``mirrorlab`` found first from there."""
    env = {**os.environ, "PYTHONPATH": str(cwd), "COLUMNS": "1000"}  # one line per contract
    return subprocess.run([str(LINT_IMPORTS), "--no-cache"], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=120)


def test_the_package_keeps_its_layers():
    p = _lint(ROOT)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "0 broken" in p.stdout, p.stdout


@pytest.fixture
def copy(tmp_path) -> Path:
    """A copy of the package (its code only) beside a copy of pyproject.toml: the same contracts."""
    shutil.copytree(ROOT / "mirrorlab", tmp_path / "mirrorlab", ignore=shutil.ignore_patterns("__pycache__", "assets"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def _plant(path: Path, line: str) -> None:
    """``line`` as the first import of module ``path`` (after its docstring and __future__ import)."""
    text = path.read_text()
    anchor = "from __future__ import annotations\n"
    assert anchor in text, f"{path.name} has no __future__ import to plant after"
    path.write_text(text.replace(anchor, anchor + line + "\n", 1))


def _broken(p: subprocess.CompletedProcess) -> list[str]:
    """The names of the contracts lint-imports reports broken."""
    return [line.removesuffix(" BROKEN").strip() for line in p.stdout.splitlines() if line.endswith(" BROKEN")]


def test_an_environment_importing_results_breaks_the_layers(copy):
    _plant(copy / "mirrorlab" / "envs" / "reacher.py", "import mirrorlab.results.recipes")
    p = _lint(copy)
    assert p.returncode != 0, p.stdout
    broken = _broken(p)
    assert "environments never import learning, results, the dance or the robot" in broken, p.stdout
    assert any(name.startswith("the layers") for name in broken), p.stdout
    assert "mirrorlab.envs.reacher -> mirrorlab.results.recipes" in p.stdout


def test_ppo_importing_mirrorlab_breaks_its_contract(copy):
    _plant(copy / "mirrorlab" / "learning" / "ppo.py", "from mirrorlab.core.errors import MirrorlabError")
    p = _lint(copy)
    assert p.returncode != 0, p.stdout
    assert "PPO imports nothing of mirrorlab" in _broken(p), p.stdout
    assert "mirrorlab.learning.ppo -> mirrorlab.core.errors" in p.stdout
