"""Every relative link of the chapters and the documentation points to a file a git clone has.

Markdown links and pictures, ``[text](path)`` and ``[text](path#anchor)``, in every notebook's markdown cells,
README.md, docs/*.md, data/README.md and figures/**/*.md. A target must be tracked by git (a file that exists
only here, or under runs/, is not in a clone); an anchor into a .md file must be one of its headings.
Links to http(s):// and mailto: are not checked.
"""
import json
import re
import subprocess

import pytest

from conftest import ROOT

LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
EXTERNAL = re.compile(r"[a-z][a-z0-9+.-]*://|mailto:", re.I)
PAGES = ["README.md", "docs/*.md", "data/README.md", "figures/**/*.md"]


def markdown_of(path):
    if path.suffix == ".ipynb":
        cells = json.loads(path.read_text())["cells"]
        return "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")
    return path.read_text()


def documents():
    return sorted(ROOT.glob("notebooks/*.ipynb")) + sorted({p for pattern in PAGES for p in ROOT.glob(pattern)})


def tracked():
    """The repository's tracked files and the folders that hold them (None outside a git checkout)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    files = {f for f in out.split("\0") if f}
    folders = {"/".join(f.split("/")[:i]) for f in files for i in range(1, f.count("/") + 1)}
    return files | folders


def slug(heading):
    """A heading's anchor as GitHub makes it: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(text):
    out, seen, in_code = set(), {}, False
    for line in text.split("\n"):
        if line.startswith("```"):
            in_code = not in_code
        m = None if in_code else re.match(r"#{1,6}\s+(.*)", line)
        if m:
            s = slug(m.group(1))
            n = seen.get(s, 0)
            seen[s] = n + 1
            out.add(s if n == 0 else f"{s}-{n}")
    return out


def local_links(path):
    return [t for t in LINK.findall(markdown_of(path)) if not EXTERNAL.match(t)]


TRACKED = tracked()
DOCUMENTS = documents()


def test_the_pages_are_found_and_link():
    names = {str(p.relative_to(ROOT)) for p in DOCUMENTS}
    assert {"README.md", "docs/glossary.md", "data/README.md", "figures/results.md"} <= names
    assert sum(len(local_links(p)) for p in DOCUMENTS) > 50


def test_the_parser_reads_links_pictures_and_anchors():
    text = "see [a](docs/a.md#one-two), ![p](../figures/x.gif), [w](https://x.org/y) and [m](mailto:a@b)"
    assert [t for t in LINK.findall(text) if not EXTERNAL.match(t)] == ["docs/a.md#one-two", "../figures/x.gif"]
    assert anchors("# One two\n```\n# not a heading\n```\n## The reacher's (Table 8) rows\n# One two") == {
        "one-two", "the-reachers-table-8-rows", "one-two-1"}


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_point_to_files_in_a_clone(path):
    broken = []
    for link in local_links(path):
        target, _, anchor = link.partition("#")
        full = (path.parent / target).resolve() if target else path
        if not full.is_relative_to(ROOT):
            broken.append(f"{link} (outside the repository)")
            continue
        rel = full.relative_to(ROOT).as_posix()
        if rel.split("/")[0] == "runs":
            broken.append(f"{link} (runs/ is not in a clone)")
        elif not full.exists():
            broken.append(f"{link} (no such file)")
        elif TRACKED is not None and rel != "." and rel not in TRACKED:
            broken.append(f"{link} (not tracked by git)")
        elif anchor and full.suffix == ".md" and anchor not in anchors(full.read_text()):
            broken.append(f"{link} (no heading #{anchor} in {rel})")
    assert not broken, f"{path.relative_to(ROOT)} links to: " + "; ".join(broken)
