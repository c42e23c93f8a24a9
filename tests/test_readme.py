"""Every Python block of the README runs as written (documentation is part of the product)."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)


def test_the_readme_has_python_blocks():
    assert len(BLOCKS) >= 4  # a regex that stopped matching would make the test below vacuous
    # a user pastes the blocks one after another: a block indented inside a list item breaks that
    assert not [i + 1 for i, block in enumerate(BLOCKS) if block[:1].isspace()]


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_block_runs(index, capsys):
    """A block that refers to a name it never defines, or to an API that changed, fails here."""
    exec(compile(BLOCKS[index], f"README.md python block {index + 1}", "exec"), {})
    assert capsys.readouterr().out  # every block shows the user something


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
