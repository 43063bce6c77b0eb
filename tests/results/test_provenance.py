"""Results that say how they were made: every row a hand-written controller helped make names it
(mirrorlab.results.provenance), in the tables `make reproduce` writes."""
import re

import pytest

from conftest import ROOT
from mirrorlab.results.provenance import CONTROLLERS, controller_help, named
from mirrorlab.results.recipes import RECIPES
from mirrorlab.results.rows import ROWS
from mirrorlab.results.table_10 import TABLE_10


def test_the_chain_is_walked_through_every_recipe_a_stage_starts_from():
    assert controller_help("reacher-modular") == CONTROLLERS["reacher"]  # its own stage is kickstarted
    assert controller_help("reacher-combined") == CONTROLLERS["reacher"]  # through init_policy and teacher
    assert controller_help("humanoid-tracking") == CONTROLLERS["humanoid"]
    assert controller_help("pepper-tracking") == CONTROLLERS["pepper"]
    for alone in ("reacher-velocity", "reacher-understanding", "pepper-random", "humanoid-velocity"):
        assert controller_help(alone) is None, alone


@pytest.mark.parametrize("title, recipe", [(r.title, r.recipe) for r in ROWS]
                         + [(r.title, r.checkpoint.split("/")[0]) for r in TABLE_10])
def test_no_row_built_with_a_controller_lacks_the_word_in_its_name(title, recipe):
    shown = named(title, recipe)
    assert ("controller" in shown) is (controller_help(recipe) is not None), shown


def test_the_written_tables_name_the_controller_on_every_row_it_helped_make():
    """figures/results.md as `make reproduce` wrote it: each table row whose recipe a controller helped make says
    "controller" (Tables 6 and 7 in the row's name, Table 10 in its checkpoint's; Table 8 in the kickstarted cell,
    beside its reward-alone column)."""
    md = (ROOT / "figures" / "results.md").read_text()
    lines = [line for line in md.splitlines() if line.startswith("| ") and not line.startswith("| row")]
    cells = {re.split(r" \| ", line[2:])[0]: re.split(r" \| ", line[2:]) for line in lines}
    for r in ROWS:
        helper = controller_help(r.recipe)
        if r.table == "8":
            assert r.title in cells, r.title
            row = cells[r.title]
            assert len(row) == 6 and (helper is None or f"by {helper}" in row[3]), row  # both columns, named
            assert "controller" not in row[2], row  # the reward alone's cell: no controller helped
        elif helper:
            assert named(r.title, r.recipe) in cells, named(r.title, r.recipe)
    for r in TABLE_10:
        if controller_help(r.checkpoint.split("/")[0]):
            assert named(r.title, r.checkpoint.split("/")[0]) in cells, r.title


def test_every_table_8_row_a_controller_helped_make_has_a_reward_alone_recipe_that_none_did():
    for r in ROWS:
        if r.table == "8" and controller_help(r.recipe):
            assert r.reward_alone in RECIPES, r.title
            assert controller_help(r.reward_alone) is None, r.reward_alone
