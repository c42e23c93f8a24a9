"""The documentation: the Sphinx build is warning-free with every tutorial executed, each tutorial also
runs as a plain script, and every design citation in the code names a section of docs/design.md.

Bugs caught: a docstring with bad reStructuredText or a broken reference (the build runs with ``-W``),
a tutorial that no longer runs against the library, a tutorial that writes into the work tree or
its working directory, a design citation to a section that does not exist (or a renumbered design).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EXAMPLES = ROOT / "examples"
TUTORIALS = sorted(EXAMPLES.glob("plot_*.py"))

# what the build generates inside docs/ (git-ignored); never copied into the test's tree
GENERATED = ("_build", "_generated", "auto_examples", "sg_execution_times.rst", "__pycache__")


def _headless_env():
    env = dict(os.environ)
    env["MPLBACKEND"] = "Agg"
    # document and run the work tree, whatever beliefgames is installed
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "src"), env.get("PYTHONPATH")]))
    return env


def test_docs_build_without_warnings(tmp_path):
    for module in ("sphinx", "myst_parser", "sphinx_gallery"):
        if importlib.util.find_spec(module) is None:
            pytest.fail(f"{module} is not installed: pip install -e '.[test]' (or '.[docs]') builds the docs")
    # build a copy, so that nothing (gallery pages, the generated CLI page) is written into the work tree
    shutil.copytree(DOCS, tmp_path / "docs", ignore=shutil.ignore_patterns(*GENERATED))
    shutil.copytree(EXAMPLES, tmp_path / "examples", ignore=shutil.ignore_patterns("__pycache__"))
    before = sorted(p.name for p in (tmp_path / "examples").iterdir())
    out = tmp_path / "html"
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(tmp_path / "docs"), str(out)],
        capture_output=True, text=True, env=_headless_env(), cwd=tmp_path, timeout=600,
    )
    seconds = time.perf_counter() - start
    print(f"docs build: {seconds:.1f} s")
    assert proc.returncode == 0, f"sphinx -W failed (exit {proc.returncode}):\n{proc.stderr}\n{proc.stdout[-3000:]}"

    for page in ("index", "design", "api", "cli", "auto_examples/index"):
        assert (out / f"{page}.html").is_file(), page
    for script in TUTORIALS:  # executed: its printed output and its figure are on the page
        html = (out / "auto_examples" / f"{script.stem}.html").read_text(encoding="utf-8")
        assert "sphx-glr-script-out" in html, f"{script.name}: no output captured"
        assert f"sphx_glr_{script.stem}_001.png" in html, f"{script.name}: no figure"
    # the tutorials wrote nothing next to themselves (their working directory during the build)
    assert sorted(p.name for p in (tmp_path / "examples").iterdir()) == before
    cli = (out / "cli.html").read_text(encoding="utf-8")
    from beliefgames.cli import build_parser

    commands = next(a.choices for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name in commands:
        assert f"beliefgames {name}" in cli, f"cli.md lacks the help of {name!r}"
    api = (out / "api.html").read_text(encoding="utf-8")
    for name in ("beliefgames.dynamics.best_response_dynamics", "beliefgames.reduction.order_study",
                 "beliefgames.studies.boundedness_threshold", "beliefgames.results.load_result"):
        assert f'id="{name}"' in api, f"the API reference does not document {name}"


@pytest.mark.parametrize("script", TUTORIALS, ids=[p.stem for p in TUTORIALS])
def test_tutorial_runs_as_a_script(script, tmp_path):
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=_headless_env(),
                          cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, f"python {script.relative_to(ROOT)} failed:\n{proc.stderr}"
    assert proc.stdout.strip(), "a tutorial prints what it computes"
    assert list(tmp_path.iterdir()) == [], "a tutorial writes only to a temporary directory, not its cwd"


# --- design citations -------------------------------------------------------------------------------

SECTION = re.compile(r"^## (\d+)\. ", re.MULTILINE)
# "DESIGN §3", "DESIGN §3, §8", "DESIGN §4, §7, §8", "DESIGN §3 and §8"
CITATION = re.compile(r"DESIGN\s+§\s*\d+(?:\s*(?:,|and|&)\s*§\s*\d+)*")


def _cited_files():
    yield ROOT / "README.md"
    yield from sorted((ROOT / "src" / "beliefgames").rglob("*.py"))
    yield from sorted((ROOT / "tests").rglob("*.py"))
    yield from sorted((ROOT / "benchmarks").glob("*.py"))


def test_design_sections_are_numbered_one_to_n():
    numbers = [int(n) for n in SECTION.findall((DOCS / "design.md").read_text(encoding="utf-8"))]
    assert numbers == list(range(1, len(numbers) + 1)) and len(numbers) >= 9, numbers


def test_every_design_citation_names_a_section():
    sections = {int(n) for n in SECTION.findall((DOCS / "design.md").read_text(encoding="utf-8"))}
    citations, unparsed, missing = 0, [], []
    for path in _cited_files():
        if path == Path(__file__).resolve():
            continue
        text = path.read_text(encoding="utf-8")
        matches = list(CITATION.finditer(text))
        if len(matches) != len(re.findall(r"DESIGN\s+§\s*\d", text)):  # a form the pattern does not read
            unparsed.append(str(path.relative_to(ROOT)))
        for match in matches:
            line = text.count("\n", 0, match.start()) + 1
            for number in re.findall(r"§\s*(\d+)", match.group()):
                citations += 1
                if int(number) not in sections:
                    missing.append(f"{path.relative_to(ROOT)}:{line}: {match.group()!r} (no §{number})")
    assert not unparsed, f"design citations in a form this test cannot read: {unparsed}"
    assert not missing, "citations of design sections that docs/design.md does not have:\n" + "\n".join(missing)
    assert citations >= 20, f"only {citations} design citations found: is the pattern still right?"


def _python_blocks(page):
    return re.findall(r"```python\n(.*?)```", (DOCS / page).read_text(encoding="utf-8"), re.S)


def test_the_index_example_runs(capsys):
    """The front page's example runs as written (the README's blocks are run by test_readme.py)."""
    blocks = _python_blocks("index.md")
    assert len(blocks) == 1
    namespace = {}
    exec(compile(blocks[0], "docs/index.md python block", "exec"), namespace)
    low, high = namespace["low"], namespace["high"]
    assert 3.2587 < low <= high < 3.2588  # the paper example's value bracket after 12 iterations


def test_every_public_name_of_the_design_exists():
    """The signatures listed in the design's §9 name the real API: a renamed or removed function,
    class or attribute of `bg.` fails here."""
    import beliefgames as bg

    names = set()
    for block in _python_blocks("design.md"):
        names |= set(re.findall(r"\bbg\.([A-Za-z_][\w.]*)", block))
    assert len(names) >= 12
    for dotted in sorted(names):
        obj = bg
        for part in dotted.rstrip(".").split("."):
            assert hasattr(obj, part), f"docs/design.md names bg.{dotted}, which does not exist"
            obj = getattr(obj, part)
