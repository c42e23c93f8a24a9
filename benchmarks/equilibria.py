"""Equilibria found and certified (DESIGN §11): how many, how long, and how it grows with the order.

    python benchmarks/equilibria.py              # every case (several minutes)
    python benchmarks/equilibria.py --out DIR    # also DIR/equilibria_benchmark.json

Cases: the scalar game at a = 5 in filter form for measurement noise V from 1e-4 to 1 (how many of
the three perfect-information equilibria persist, and how close their costs are to those), the
paper's example, pursuit-evasion and the two three-player examples (deterministic starts only:
dynamics from zero in each order of play and the certainty-equivalent perfect-information
equilibria), and the scalar game with the orders bounded (``max_order``) to show how the time grows
with the order kept.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import beliefgames as bg
from beliefgames.linalg import blas_threads
from beliefgames.perfect_information import feedback_nash_equilibria


def _case(name, game, **settings):
    start = time.perf_counter()
    found = bg.equilibria(game, **settings)
    seconds = time.perf_counter() - start
    row = {"case": name, "seconds": seconds, "found": len(found),
           "seconds_per_equilibrium": seconds / max(len(found), 1),
           "costs": [e.costs for e in found], "nash_conv": [e.nash_conv.total for e in found],
           "orders": [e.orders for e in found], "methods": [e.method for e in found],
           "attracting": [e.attracting for e in found]}
    costs = "; ".join(", ".join(f"{k} {v:.6g}" for k, v in e.costs.items()) for e in found)
    worst = max(row["nash_conv"], default=float("nan"))
    print(f"{name:44} {len(found):>2} found in {seconds:7.1f} s (largest NashConv {worst:.1e}): {costs}", flush=True)
    return row


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    rows = []
    with blas_threads(1):
        pi = feedback_nash_equilibria(bg.examples.scalar_game())
        print("perfect information, a = 5: " + "; ".join(
            ", ".join(f"{k} {v:.6g}" for k, v in e.costs.items()) for e in pi))
        for V in (1e-4, 1e-2, 1e-1, 1.0):
            rows.append(_case(f"scalar game, filter form, V = {V:g}", bg.examples.scalar_game(V=V), starts=0,
                              information="filter"))
        for name in ("paper", "pursuit-evasion", "two-pursuers", "defenders"):
            rows.append(_case(name, bg.examples.EXAMPLES[name](), starts=0))
        for r in (2, 4, 8):
            rows.append(_case(f"scalar game, filter form, V = 0.01, max_order {r}", bg.examples.scalar_game(),
                              starts=0, information="filter", max_order=r))
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "equilibria_benchmark.json").write_text(json.dumps(rows, indent=2) + "\n")
        print(f"wrote {args.out / 'equilibria_benchmark.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
