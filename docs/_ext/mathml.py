"""Render the documentation's maths to MathML when the pages are built: no script, no network.

A Sphinx HTML math renderer (``html_math_renderer = "mathml"`` in ``conf.py``) that replaces
``sphinx.ext.mathjax``. Every ``$...$`` (math node) and ``$$...$$`` (math_block / displaymath node)
is converted by `latex2mathml <https://pypi.org/project/latex2mathml/>`_ (pure Python) into a
``<math>`` element in the page, which browsers render natively (MathML Core: Chromium >= 109,
Firefox, Safari). Three gaps of latex2mathml and of MathML Core are bridged here:

* ``aligned`` is not an environment latex2mathml knows (it emits the ``&`` as text, which is not
  even well-formed XML); ``align*`` lays out the same columns, so ``aligned`` is converted as that.
* Some relations come out as identifiers (``\\sim`` as the ASCII ``~``, ``\\succeq`` in ``<mi>``),
  which spaces them as letters: they are made ``<mo>`` operators with the right character.
* MathML Core (Chromium) ignores ``mathvariant`` other than ``normal``, so ``\\mathbb E`` would show
  an italic E: double-struck, script, fraktur and bold letters are written as the Unicode
  mathematical alphanumeric characters (``𝔼``, ``𝒩``), which every renderer shows.

A formula that latex2mathml cannot convert, or whose output is not well-formed XML, is shown
verbatim in ``<code class="math-fallback">`` and logged at info level (the build stays
warning-free under ``-W``); ``tests/test_docs.py`` checks that the pages have no such fallback.
"""

from __future__ import annotations

import html
import re
import unicodedata
import xml.etree.ElementTree as ET

from docutils import nodes
from sphinx.util import logging

logger = logging.getLogger(__name__)

MATHML_NS = "http://www.w3.org/1998/Math/MathML"
ET.register_namespace("", MATHML_NS)  # serialise as <math xmlns="..."><mi>, without ns0: prefixes

# latex2mathml emits these relations as identifiers (<mi>), \sim even as the ASCII tilde
_RELATIONS = {"~": "\u223c", "\u2ab0": "\u2ab0", "\u2aaf": "\u2aaf"}  # \sim, \succeq, \preceq
# ... and sets the limits of \lim, \max, \min as subscripts: as <munder> they go below the operator
# in display style and beside it in text style (movablelimits), where TeX places them
_LIMIT_OPERATORS = {"lim", "liminf", "limsup", "max", "min", "sup", "inf", "argmax", "argmin"}
_VARIANTS = {"double-struck": "DOUBLE-STRUCK", "script": "SCRIPT", "fraktur": "FRAKTUR", "bold": "BOLD"}


def _styled(char: str, variant: str) -> str:
    """``R`` in ``double-struck`` -> ``ℝ``; unchanged where Unicode has no such character."""
    if not char.isascii() or not char.isalnum():
        return char
    name = f"DIGIT {unicodedata.name(char).split()[-1]}" if char.isdigit() else \
        f"{'CAPITAL' if char.isupper() else 'SMALL'} {char.upper()}"
    style = _VARIANTS[variant]
    # MATHEMATICAL DOUBLE-STRUCK CAPITAL E; the older letters have their own names
    # (DOUBLE-STRUCK CAPITAL R, SCRIPT CAPITAL B, BLACK-LETTER CAPITAL C)
    for candidate in (f"MATHEMATICAL {style} {name}", f"{style} {name}", f"BLACK-LETTER {name}"):
        if candidate.startswith("BLACK-LETTER") and style != "FRAKTUR":
            continue
        try:
            return unicodedata.lookup(candidate)
        except KeyError:
            continue
    return char


def _repair(root: ET.Element) -> None:
    """The three repairs of the module docstring, in place, on latex2mathml's tree."""
    mi, mo = f"{{{MATHML_NS}}}mi", f"{{{MATHML_NS}}}mo"
    for element in root.iter():
        if element.tag == mi and element.text in _RELATIONS and not element.attrib:
            element.tag, element.text = mo, _RELATIONS[element.text]
        elif element.tag == mi and element.get("mathvariant") in _VARIANTS and element.text:
            styled = "".join(_styled(c, element.get("mathvariant")) for c in element.text)
            if styled != element.text:  # otherwise keep the attribute for renderers that honour it
                element.text = styled  # a styled letter is never italicised (MathML Core's math-auto)
                del element.attrib["mathvariant"]
        elif (element.tag == f"{{{MATHML_NS}}}msub" and len(element) == 2 and element[0].tag == mo
              and element[0].text in _LIMIT_OPERATORS):
            element.tag = f"{{{MATHML_NS}}}munder"


def tex_to_mathml(latex: str, display: bool) -> str:
    """The MathML of one formula, or raise ``ValueError`` with the reason."""
    from latex2mathml.converter import convert

    tex = re.sub(r"\\(begin|end)\{aligned\}", r"\\\1{align*}", latex.strip())
    try:
        mathml = convert(tex, display="block" if display else "inline")
    except Exception as exc:  # latex2mathml raises its own exceptions and, on odd input, anything
        raise ValueError(f"latex2mathml cannot convert it ({type(exc).__name__}: {exc})") from exc
    try:
        root = ET.fromstring(mathml)
    except ET.ParseError as exc:
        raise ValueError(f"latex2mathml gave MathML that is not well-formed XML ({exc})") from exc
    if root.tag != f"{{{MATHML_NS}}}math":
        raise ValueError(f"latex2mathml gave <{root.tag}>, not <math>")
    if root.find(f".//{{{MATHML_NS}}}merror") is not None:
        raise ValueError("latex2mathml reported an error (<merror>)")
    _repair(root)
    return ET.tostring(root, encoding="unicode", short_empty_elements=True)


def _fallback(self, node, latex: str, reason: str, display: bool) -> str:
    location = f"{node.source}:{node.line}" if node.source else self.builder.current_docname
    logger.info("mathml: %s: formula shown verbatim: %s: %r", location, reason, latex[:80])
    code = f'<code class="math-fallback">{html.escape(latex)}</code>'
    return f"<pre>{code}</pre>" if display else code


def html_visit_math(self, node: nodes.math) -> None:
    latex = node.astext()
    try:
        body = tex_to_mathml(latex, display=False)
    except ValueError as exc:
        body = _fallback(self, node, latex, str(exc), display=False)
    self.body.append(self.starttag(node, "span", "", CLASS="math notranslate nohighlight") + body + "</span>")
    raise nodes.SkipNode


def html_visit_displaymath(self, node: nodes.math_block) -> None:
    latex = node.astext()
    # a block of several equations separated by blank lines (Sphinx's convention) shows each
    parts = [part for part in re.split(r"\n\s*\n", latex) if part.strip()] if not node.get("nowrap") else [latex]
    rendered = []
    for part in parts or [latex]:
        try:
            rendered.append(tex_to_mathml(part, display=True))
        except ValueError as exc:
            rendered.append(_fallback(self, node, part, str(exc), display=True))
    self.body.append(self.starttag(node, "div", CLASS="math notranslate nohighlight"))
    if node.get("number"):
        from sphinx.locale import _
        from sphinx.util.math import get_node_equation_number

        number = get_node_equation_number(self, node)
        self.body.append(f'<span class="eqno">({number})')
        self.add_permalink_ref(node, _("Link to this equation"))
        self.body.append("</span>")
    self.body.append("\n".join(rendered))
    self.body.append("</div>\n")
    raise nodes.SkipNode


def _add_stylesheet(app) -> None:
    """The extension's own stylesheet (static/mathml.css), copied with the page's static files."""
    from pathlib import Path

    app.config.html_static_path.append(str(Path(__file__).resolve().parent / "static"))
    app.add_css_file("mathml.css")


def setup(app):
    app.add_html_math_renderer("mathml", (html_visit_math, None), (html_visit_displaymath, None))
    app.connect("builder-inited", _add_stylesheet)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
