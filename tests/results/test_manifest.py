"""data/manifest.json lists every shipped file, and every shipped file has a reader."""
import json
import re

from conftest import ROOT
from mirrorlab.core.paths import DATA
from mirrorlab.envs.poses import pool_path
from mirrorlab.envs.sequences import sequence_path
from mirrorlab.results.manifest import MANIFEST, build_manifest, check_manifest, data_files
from mirrorlab.results.recipes import RECIPES
from mirrorlab.results.rows import ROWS
from mirrorlab.results.ship import RECIPE_FILE, SEED_0_ONLY, SHIPPED_FILES, shipped_folder

AGENTS, POOLS = ("reacher", "humanoid", "pepper"), ("train", "test")


def test_the_manifest_matches_data():
    assert check_manifest(DATA) == []


def test_a_changed_or_unlisted_file_is_caught(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a/x.pt").write_bytes(b"weights")
    (tmp_path / MANIFEST).write_text(json.dumps(build_manifest(tmp_path)))
    assert check_manifest(tmp_path) == []
    (tmp_path / "a/x.pt").write_bytes(b"weightz")  # same size, other bytes
    (tmp_path / "a/y.csv").write_text("new")
    assert check_manifest(tmp_path) == ["a/y.csv: in {}, not listed".format(tmp_path),
                                        "a/x.pt: its SHA-256 differs from the manifest's"]


def test_every_entry_says_what_made_it():
    files = json.loads((DATA / MANIFEST).read_text())["files"]
    for rel, entry in files.items():
        # "+dirty": the code had changes beside the commit, as the checkpoint itself records
        assert re.fullmatch(r"[0-9a-f]{40}(\+dirty)?", entry["commit"] or ""), f"{rel}: no commit"
        assert entry["made_by"].startswith("python -m mirrorlab "), f"{rel}: no command"
        if entry["recipe"] is not None:
            assert entry["recipe"] in RECIPES and entry["seed"] in RECIPES[entry["recipe"]].seeds, rel


def _readers() -> dict[str, str]:
    """Each data/ file the library reads by name, and who reads it."""
    read = {}
    for agent in AGENTS:
        for pool in POOLS:
            read[pool_path(agent, pool).relative_to(DATA).as_posix()] = "training's and evaluation's target poses"
        read[sequence_path(agent, "test").relative_to(DATA).as_posix()] = "the tracking evaluation's sequences"
    for recipe in RECIPES.values():
        for seed in recipe.seeds:
            folder = shipped_folder(DATA, recipe.name, seed).relative_to(DATA).as_posix()
            read[f"{folder}/{recipe.checkpoint}"] = "the tables (make reproduce; reproduce --seeds for seed > 0)"
            read[f"{folder}/{RECIPE_FILE}"] = "the tables' frames and CPU hours"
            if seed == 0:
                read[f"{folder}/log.csv"] = "the training curves and frames-to-95 %"
            read[f"{folder}/run.json"] = "--ship, which overwrites only its own recipe's folder"
            read.update({f"{folder}/{ref}": "the chapters (a recipe's other stage)" for ref in recipe.also_ships})
    # the files a result folder ships, as listed above
    assert set(SHIPPED_FILES) == {"log.csv", "run.json"} and SEED_0_ONLY == ("log.csv",)
    return read


def test_every_file_in_data_has_a_reader():
    """A file is read by the library by name (the pools, each recipe's result: its checkpoint a table evaluates),
    or its folder is named by a chapter or a test (chapter 10's scratch runs, chapter 12's fine-tune)."""
    assert {r.recipe for r in ROWS} <= set(RECIPES)
    read = _readers()
    sources = "\n".join(p.read_text() for p in [*ROOT.glob("notebooks/*.ipynb"), *ROOT.glob("tests/**/*.py")])
    # a stray file in a folder the library reads by name (a pool's, a recipe's) has no reader
    library = {rel.split("/")[0] for rel in read}
    unread = [rel for rel in data_files(DATA) if rel not in read and (rel.split("/")[0] in library or not any(
        f"data/{folder}" in sources or f'"{folder}"' in sources
        for folder in [rel.rsplit("/", 1)[0], rel.rsplit("/", 2)[0]] if "/" in rel))]
    assert unread == [], f"files of data/ nothing reads: {unread}"
