"""Sphinx configuration of the beliefgames documentation.

Build: ``pip install ".[docs]" && python -m sphinx -W -b html docs docs/_build/html``.

* Pages are Markdown (MyST, with ``$...$`` / ``$$...$$`` maths), the API reference comes from the
  numpy-style docstrings (autodoc + napoleon), and the scripts in ``examples/`` are run at build
  time by sphinx-gallery (their printed output and figures appear in the tutorials).
* The maths is converted to MathML when the pages are built (``_ext/mathml.py``, with latex2mathml):
  the pages load no script and need no network to show it.
* The command-line reference is generated at build time from ``beliefgames.cli.build_parser()``
  into ``_generated/`` (git-ignored), which ``cli.md`` includes.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: the gallery's figures are rendered off-screen

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE / "_ext"))  # the local extension mathml.py
if (ROOT / "src" / "beliefgames").is_dir():  # document the source tree next to this file
    sys.path.insert(0, str(ROOT / "src"))

import beliefgames  # noqa: E402

project = "beliefgames"
author = "The beliefgames developers"
copyright = "the beliefgames developers"
release = beliefgames.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "mathml",  # _ext/mathml.py: maths as MathML at build time (no MathJax, no CDN)
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_generated", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints"]
templates_path: list[str] = []

# --- MyST ----------------------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3  # "#1-the-game"-style anchors for the numbered sections of design.md
myst_update_mathjax = False  # no MathJax here (_ext/mathml.py): no "mathjax_ignore" classes either

html_math_renderer = "mathml"

# --- autodoc / napoleon --------------------------------------------------------------------------
autodoc_default_options = {
    "members": True,
    "member-order": "bysource",
    # Document every public, documented name a module defines, not only its __all__ (some modules
    # leave documented functions such as reduction.order_study out of __all__).  Names a module
    # merely imports are still skipped, so nothing is documented twice.
    "ignore-module-all": True,
}
autodoc_typehints = "signature"
autodoc_class_signature = "mixed"
autosummary_generate = False  # the top-level table only links to the module pages
add_module_names = False
python_display_short_literal_types = True

napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False      # "Returns: Evaluation" inline instead of a separate rtype field
napoleon_use_ivar = False       # "Attributes" as attribute entries of the class
napoleon_use_param = True

# --- sphinx-gallery: the executed tutorials ------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",       # run every plot_*.py
    "ignore_pattern": r"__init__\.py",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "write_computation_times": False,    # no sg_execution_times.rst in the source tree
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "reset_modules": ("matplotlib",),
    "abort_on_example_error": False,      # a failing example is reported (and fails -W)
}

# --- HTML ----------------------------------------------------------------------------------------
html_theme = "alabaster"
html_title = f"beliefgames {release}"
html_static_path: list[str] = []
html_theme_options = {
    "description": "Best-response dynamics for stochastic LQ games with partial information",
    "fixed_sidebar": False,
}


# --- build-time hooks ----------------------------------------------------------------------------

def _write_if_changed(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def _subcommands(parser: argparse.ArgumentParser):
    for action in parser._actions:  # argparse keeps sub-parsers only here
        if isinstance(action, argparse._SubParsersAction):
            return list(action.choices.items())
    return []


def write_cli_reference(app) -> None:
    """``_generated/cli.md``: the ``--help`` of ``beliefgames`` and of every sub-command."""
    from beliefgames.cli import build_parser

    # argparse wraps to the terminal's width and (Python >= 3.14) may colour: fix both
    fixed = {"COLUMNS": "100", "NO_COLOR": "1", "PYTHON_COLORS": "0"}
    old = {key: os.environ.get(key) for key in fixed}
    os.environ.update(fixed)
    try:
        parser = build_parser()
        parts = ["<!-- generated by docs/conf.py from beliefgames.cli.build_parser(); do not edit -->", "",
                 "## `beliefgames`", "", "```text", parser.format_help().rstrip(), "```", ""]
        for name, sub in _subcommands(parser):
            parts += [f"## `beliefgames {name}`", "", "```text", sub.format_help().rstrip(), "```", ""]
    finally:
        for key, value in old.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    _write_if_changed(HERE / "_generated" / "cli.md", "\n".join(parts))


def _canonical(name: str) -> str | None:
    """``beliefgames.X`` of a re-exported top-level name -> where it is defined and documented."""
    obj = getattr(beliefgames, name, None)
    module = getattr(obj, "__module__", None)
    qualname = getattr(obj, "__qualname__", None)
    if module is None or qualname is None or module == "beliefgames":
        return None
    return f"{module}.{qualname}"


def _documented_name(target: str) -> str | None:
    """Where the object that ``target`` names is documented, if that is another name.

    ``beliefgames.nash_conv`` -> ``beliefgames.evaluation.nash_conv`` (re-exported at the top
    level), ``beliefgames.Game.data`` -> ``beliefgames.game.Game.data``,
    ``beliefgames.simulation.initial_state`` -> ``beliefgames.strategy.initial_state`` (imported),
    and a bare top-level name such as ``LinearStrategy.to_statespace`` in any module's docstring.
    """
    parts = target.lstrip("~.").split(".")
    if parts[0] != "beliefgames":
        if parts[0] not in beliefgames.__all__:
            return None
        parts.insert(0, "beliefgames")
    for cut in range(len(parts), 0, -1):  # the longest prefix that is a module
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
            break
        except ImportError:
            continue
    else:
        return None
    rest, found = parts[cut:], None
    for i, part in enumerate(rest):
        obj = getattr(obj, part, None)
        if obj is None:
            return None
        module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if isinstance(module, str) and isinstance(qualname, str) and module.startswith("beliefgames."):
            found = [module, qualname, *rest[i + 1:]]
    name = None if found is None else ".".join(found)
    return None if name in (None, target) else name


def write_toplevel_table(app) -> None:
    """``_generated/toplevel.md``: a table of the names ``beliefgames.__all__`` exports."""
    rows = []
    for name in beliefgames.__all__:
        if name == "__version__":
            continue
        obj = getattr(beliefgames, name)
        target = obj.__name__ if isinstance(obj, type(sys)) else _canonical(name)
        if target:  # relative to the current module (beliefgames), as autosummary wants it
            rows.append(f"   ~{target.removeprefix('beliefgames.')}")
    text = "\n".join(["```{eval-rst}", ".. currentmodule:: beliefgames", "", ".. autosummary::",
                      "   :nosignatures:", "", *rows, "```", ""])
    _write_if_changed(HERE / "_generated" / "toplevel.md", text)


def resolve_alias(app, env, node, contnode):
    """Resolve a Python reference that names a beliefgames object by another of its names (the
    public ``beliefgames.nash_conv`` for ``beliefgames.evaluation.nash_conv``, an imported name,
    a bare top-level name): each object is documented once, where it is defined."""
    if node.get("refdomain") != "py":
        return None
    canonical = _documented_name(node.get("reftarget", ""))
    if canonical is None:
        return None
    new = node.deepcopy()
    new["reftarget"] = canonical
    return env.domains["py"].resolve_xref(env, node["refdoc"], app.builder, node["reftype"], canonical, new,
                                          contnode)


def napoleon_prose_attributes(app, what, name, obj, options, lines):
    """Napoleon, except that an attribute's or property's docstring is prose.

    Napoleon reads the first line of an attribute, data or property docstring as Google-style
    ``type: description``, so ``"The largest improvement: the profile is ..."`` would be rendered
    as a type "The largest improvement".  These docstrings are prose throughout, so they are parsed
    like any other numpy-style docstring (sections still work).
    """
    from sphinx.ext.napoleon import _process_docstring

    prose = what in {"attribute", "data", "property"}
    _process_docstring(app, what, "" if prose else name, obj, options, lines)


def _replace_napoleon_listener(app) -> None:
    from sphinx.ext.napoleon import _process_docstring

    listeners = getattr(app.events, "listeners", {}).get("autodoc-process-docstring", [])
    found = [listener for listener in listeners if listener.handler is _process_docstring]
    for listener in found:  # if a future Sphinx hides its listeners, plain napoleon stays in place
        app.disconnect(listener.id)
    if found:
        app.connect("autodoc-process-docstring", napoleon_prose_attributes)


def setup(app):
    app.connect("builder-inited", write_cli_reference)
    app.connect("builder-inited", write_toplevel_table)
    app.connect("missing-reference", resolve_alias)
    _replace_napoleon_listener(app)
