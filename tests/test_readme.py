"""The front page links only to files that exist."""
import re

from conftest import ROOT


def test_readme_links_only_to_files_that_exist():
    text = (ROOT / "README.md").read_text()
    targets = re.findall(r"\]\(([^)\s]+)\)", text)
    local = [t.split("#")[0] for t in targets if not re.match(r"[a-z]+://|mailto:|#", t)]
    assert local, "the README links to no file of the repository"
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, f"README.md links to files that do not exist: {missing}"


def test_the_readme_headline_is_the_shipped_seeds_table_8():
    """README.md's headline table is figures/seeds/results.json's Table 8 in two columns, as `python -m mirrorlab
    reproduce --seeds 3` writes it at the top of figures/seeds/results.md: a re-evaluation that changes a number
    fails here until the README is pasted again."""
    import json

    from mirrorlab.results.markdown import headline_markdown

    rows = json.loads((ROOT / "figures/seeds/results.json").read_text())["rows"]
    readme = (ROOT / "README.md").read_text()
    missing = [line for line in headline_markdown(rows) if line not in readme.splitlines()]
    assert not missing, ("README.md's headline differs from figures/seeds/results.json: paste the table under "
                         f"'The headline' in figures/seeds/results.md; missing: {missing[:2]}")
