"""The paper-study application: the paper's Section V reproduced, checked and extended.

A family with its own vocabulary (instances, R2 margins, Table I, information patterns), built on
the core modules of :mod:`beliefgames` and never imported by them:

* :mod:`beliefgames.paper.experiments`: the Table I sweep (random instances, the R2 grid search, the
  SQLite store, local processes or Dask) and Table I itself;
* :mod:`beliefgames.paper.report`: ``beliefgames paper``: the figures, :func:`~beliefgames.paper.report.summarise`
  (every statistic of the report, as numbers) and ``report.md`` rendered from it;
* :mod:`beliefgames.paper.studies`: the studies beyond the paper: what the information pattern is
  worth, what a finite horizon does, how negative R2 must be (``bg.boundedness_threshold``).

Each module is imported on first use (``bg.paper.report``), like the submodules of the package.
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: The modules of the application, reachable as attributes without importing them first.
SUBMODULES = ("experiments", "report", "studies")

__all__: list[str] = []


def __getattr__(name: str) -> ModuleType:
    if name in SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(SUBMODULES))
