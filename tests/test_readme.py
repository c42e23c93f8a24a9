"""Every example of the README and of the documentation pages runs as written, and every link of
the README leads somewhere (documentation is part of the product).

The ```` ```python ```` blocks of README.md and of every docs/*.md page run one by one, each in a
fresh namespace (a reader copies one block, not a page: every block imports what it uses and
defines what it needs) and in an empty working directory, which must stay empty: a block that
writes files does so in a temporary directory.  Listings that are not meant to run (the signatures
of docs/design.md §9) are fenced as ```` ```{code-block} python ```` and are not run here
(tests/test_docs.py checks the names they use).  The ```` ```toml ```` blocks are game files:
each one is read by ``bg.load_game``.
"""

import re
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"
PAGES = [README, *sorted(DOCS.glob("*.md"))]

FENCE = r"```{lang}\n(.*?)```"  # unanchored, so that a block indented in a list item is found (and refused)


def _blocks(lang):
    found = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for index, code in enumerate(re.findall(FENCE.format(lang=lang), text, re.S)):
            found.append((page.relative_to(ROOT).as_posix(), index + 1, code))
    return found


BLOCKS = _blocks("python")
TOML_BLOCKS = _blocks("toml")


def test_the_pages_have_python_blocks():
    # a regex that stopped matching would make the tests below vacuous
    assert len(BLOCKS) >= 4, BLOCKS
    assert any(page == "README.md" for page, _, _ in BLOCKS), "the README shows one Python example"
    assert TOML_BLOCKS, "docs/files.md shows a game file"
    for page in PAGES:  # every opening fence is one the regex reads (no "```python " or CRLF variant)
        text = page.read_text(encoding="utf-8")
        fences = len(re.findall(r"^[ \t]*```python\b", text, re.M))
        found = sum(1 for name, _, _ in BLOCKS if name == page.relative_to(ROOT).as_posix())
        assert fences == found, f"{page.name}: {fences} python fences, {found} blocks read"
    # a user pastes the blocks one after another: a block indented inside a list item breaks that
    indented = [f"{page} block {index}" for page, index, code in BLOCKS if code[:1].isspace()]
    assert not indented, indented


@pytest.mark.parametrize(("page", "index", "code"), BLOCKS, ids=[f"{p}-{i}" for p, i, _ in BLOCKS])
def test_python_block_runs(page, index, code, capsys, tmp_path, monkeypatch):
    """A block that refers to a name it never defines, or to an API that changed, fails here; so
    does one that prints nothing or writes into its working directory."""
    monkeypatch.chdir(tmp_path)
    exec(compile(code, f"{page} python block {index}", "exec"), {"__name__": "__main__"})
    assert capsys.readouterr().out, f"{page} block {index} shows the user nothing"
    assert list(tmp_path.iterdir()) == [], f"{page} block {index} wrote into its working directory"


@pytest.mark.parametrize(("page", "index", "text"), TOML_BLOCKS, ids=[f"{p}-{i}" for p, i, _ in TOML_BLOCKS])
def test_toml_block_is_a_game_file(page, index, text, tmp_path):
    """A game file shown in the documentation that the reader refuses (a key renamed, a shape rule
    changed) fails here."""
    import beliefgames as bg

    path = tmp_path / "game.toml"
    path.write_text(text, encoding="utf-8")
    game = bg.load_game(path)
    assert len(game.players) >= 2


# --- links ----------------------------------------------------------------------------------------

LINK = re.compile(r"\]\(([^)\s]+)\)")


def _github_slug(heading):
    """The anchor GitHub (and MyST's myst_heading_anchors) gives a Markdown heading."""
    text = heading.strip().lower()
    text = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN")
    return text.replace(" ", "-")


def _anchors(page):
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)  # no "# comment" in code
    return {_github_slug(h) for h in re.findall(r"^#{1,6} (.+)$", text, re.M)}


def test_readme_links_lead_to_pages_and_sections_that_exist():
    """The README's links point into docs/ (relative paths, so they work on GitHub): a page renamed
    or a section retitled there leaves a dead link, which fails here (the Sphinx build checks the
    links between the documentation pages)."""
    links = [target for target in LINK.findall(README.read_text(encoding="utf-8"))
             if not re.match(r"[a-z]+:", target)]
    assert len(links) >= 16, links  # the capability table alone has 16
    dead = []
    for target in links:
        path, _, anchor = target.partition("#")
        file = (README.parent / path).resolve()
        if not file.exists():
            dead.append(f"{target}: no {path}")
        elif anchor and anchor not in _anchors(file):
            dead.append(f"{target}: {path} has no section #{anchor}")
    assert not dead, "dead links in README.md:\n" + "\n".join(dead)


def test_the_slug_is_githubs():
    assert _github_slug("The paper's study and Table I") == "the-papers-study-and-table-i"
    assert _github_slug("Acting on the newest measurement (filter form)") == \
        "acting-on-the-newest-measurement-filter-form"
    assert _github_slug("10. Belief states kept to round-off") == "10-belief-states-kept-to-round-off"
    assert _github_slug("`beliefgames.game`: Games") == "beliefgamesgame-games"


# --- citation and license --------------------------------------------------------------------------

def test_the_citation_file_cites_the_paper_of_the_readme():
    """CITATION.cff parses and names the paper the README cites (a broken or drifted entry fails)."""
    import yaml  # installed with dask[distributed], a test dependency: missing must fail, not skip
    cff = yaml.safe_load((README.parent / "CITATION.cff").read_text(encoding="utf-8"))
    paper = cff["preferred-citation"]
    assert cff["cff-version"] == "1.2.0" and paper["type"] == "conference-paper"
    text = " ".join(README.read_text(encoding="utf-8").split())
    assert f'"{paper["title"]}"' in text
    assert [a["family-names"] for a in paper["authors"]] == ["Guan", "Shames", "Summers"]


def test_one_license_everywhere():
    """LICENSE, the package metadata and CITATION.cff name the same license (a file added or changed
    in one place only fails here)."""
    import tomllib

    import yaml

    root = README.parent
    declared = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["project"]["license"]["text"]
    assert (root / "LICENSE").read_text(encoding="utf-8").splitlines()[0] == f"{declared} License"
    assert yaml.safe_load((root / "CITATION.cff").read_text(encoding="utf-8"))["license"] == declared
    assert f"{declared} license (`LICENSE`)" in README.read_text(encoding="utf-8")
