"""The package's architecture, read from its source (issue "the outer ring", DESIGN §12).

Bugs caught: an import cycle between modules (hidden until now by function-level imports), a
function-level import of a beliefgames module outside the command line and plotting (which keep
them for start-up time), a private name used across modules, and a library that changes the BLAS
threads of the program that imports it.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "beliefgames"
#: Modules that may import lazily: the command line and the figures (matplotlib is slow to import).
LAZY_ALLOWED = {"cli", "plotting"}


def _modules():
    """(dotted module name under beliefgames, its package's name, AST); "" is the package itself."""
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
            package = parts
        else:
            package = parts[:-1]
        yield ".".join(parts), package, ast.parse(path.read_text(), str(path))


def _target(node, package):
    """The beliefgames module an ImportFrom names, relative to ``package`` (None for other packages)."""
    if node.level == 0:
        return None
    base = package[: len(package) - (node.level - 1)]
    return ".".join(base + (node.module.split(".") if node.module else []))


def _relative_imports(tree, package, top_level):
    functions = (ast.FunctionDef, ast.AsyncFunctionDef)
    body = tree.body if top_level else [n for n in ast.walk(tree) if isinstance(n, functions)]
    nodes = [n for n in body if isinstance(n, ast.ImportFrom)] if top_level else \
        [n for f in body for n in ast.walk(f) if isinstance(n, ast.ImportFrom)]
    for node in nodes:
        target = _target(node, package)
        if target is None:
            continue
        if node.module is None:  # from . import lqg
            for alias in node.names:
                yield f"{target}.{alias.name}".strip("."), node
        else:
            yield target, node


def test_the_module_imports_form_no_cycle():
    graph = {}
    for module, package, tree in _modules():
        graph[module] = {t for t, _ in _relative_imports(tree, package, True) if t != module and t}
    state, cycle = {}, []

    def visit(node, path):
        state[node] = "open"
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                cycle.append(path + [nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state and node:
            visit(node, [node])
    assert not cycle, f"import cycles: {cycle}"
    assert len(graph) > 20 and graph["dynamics"] >= {"evaluation", "lqg", "results"}  # the parse found the imports


def test_no_function_level_import_of_the_package_outside_cli_and_plotting():
    found = []
    for module, package, tree in _modules():
        if module.split(".")[0] in LAZY_ALLOWED or module == "":
            continue
        found += [f"{module}:{node.lineno} imports .{node.module or ''}" for _, node in
                  _relative_imports(tree, package, False)]
    assert not found, "function-level imports (move them to the top):\n" + "\n".join(found)


def test_no_private_name_is_imported_from_another_module():
    found = []
    for module, package, tree in _modules():
        for _, node in _relative_imports(tree, package, True):
            found += [f"{module}:{node.lineno} imports {a.name} from .{node.module}" for a in node.names
                      if a.name.startswith("_") and not a.name.startswith("__")]
    assert not found, "\n".join(found)


BLAS_PROBE = """
import json, sys
from threadpoolctl import threadpool_info
import numpy as np
import beliefgames as bg
from beliefgames.linalg import with_blas_threads

def blas():
    return max(p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas")

@with_blas_threads
def inside():
    return blas()

before = blas()
bg.best_response_dynamics(bg.examples.paper_game(), 1)
print(json.dumps({"before": before, "inside": inside(), "after": blas()}))
"""


def _probe(extra_env):
    env = {k: v for k, v in os.environ.items() if k != "BELIEFGAMES_BLAS_THREADS"}
    env.update(extra_env, OPENBLAS_NUM_THREADS="2", OMP_NUM_THREADS="2")
    out = subprocess.run([sys.executable, "-c", BLAS_PROBE], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    import json

    return json.loads(out.stdout)


def test_the_library_leaves_blas_threads_alone_unless_asked():
    """Before: every solve of the library ran under one BLAS thread, whatever the importing program had
    set.  Now only BELIEFGAMES_BLAS_THREADS (or blas_threads(n)) changes them, and only inside the solves."""
    alone = _probe({})
    assert alone["before"] == 2 and alone["inside"] == 2 and alone["after"] == 2
    asked = _probe({"BELIEFGAMES_BLAS_THREADS": "1"})
    assert asked["before"] == 2 and asked["inside"] == 1 and asked["after"] == 2
