"""The DAREX collection: beliefgames' checked Riccati solver against scipy's, case by case.

For every real DAREX problem (``tests/reference/darex.py``; Benner, Laub & Mehrmann 1995, as in
scipy's own tests) this prints the median time of ``beliefgames.linalg.solve_control_dare`` and of
``scipy.linalg.solve_discrete_are`` measured in the same run (alternating, ``--repeats`` each), their
ratio, and each one's relative distance to the collection's exact solution where it gives one.
Refused problems are listed with beliefgames' error.  About 10 seconds::

    python benchmarks/solvers.py [--repeats 21]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg as sla

sys.path.insert(0, str(Path(__file__).parent.parent / "tests"))  # the reference package, tests/reference/

from reference.darex import DARE_CASES  # noqa: E402

import beliefgames as bg  # noqa: E402
from beliefgames.linalg import solve_control_dare  # noqa: E402


def _seconds(solve, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        solve()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _distance(X, exact):
    return float(np.linalg.norm(X - exact) / np.linalg.norm(exact)) if exact is not None else None


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=21, help="timings per solver and case (median; default 21)")
    args = parser.parse_args(argv)
    print(f"{'case':22} {'n':>3} {'beliefgames':>12} {'scipy':>10} {'scipy/bg':>9} {'err bg':>9} {'err scipy':>10}")
    for case in DARE_CASES:
        A, B, Q, R, S = case.A, case.B, case.Q, case.R, case.S
        try:
            ours = solve_control_dare(A, B, Q, R, S).X
        except bg.BeliefGamesError as exc:
            print(f"{case.name:22} {A.shape[0]:3}  refused: {type(exc).__name__}: {str(exc)[:70]}")
            continue
        try:
            theirs = sla.solve_discrete_are(A, B, Q, R, s=S)
        except (np.linalg.LinAlgError, ValueError) as exc:
            theirs, t_scipy = None, float("nan")
            print(f"  (scipy fails on {case.name}: {exc})")
        t_ours = _seconds(lambda: solve_control_dare(A, B, Q, R, S), args.repeats)
        if theirs is not None:
            t_scipy = _seconds(lambda: sla.solve_discrete_are(A, B, Q, R, s=S), args.repeats)
        e_ours, e_scipy = _distance(ours, case.X), _distance(theirs, case.X) if theirs is not None else None
        fmt = (lambda e: f"{e:9.1e}" if e is not None else f"{'-':>9}")
        print(f"{case.name:22} {A.shape[0]:3} {1e3 * t_ours:10.3f}ms {1e3 * t_scipy:8.3f}ms {t_scipy / t_ours:9.2f} "
              f"{fmt(e_ours)} {fmt(e_scipy):>10}")


if __name__ == "__main__":
    main()
