"""Finite-horizon best responses: time against the horizon T (the recursions are linear in T).

    python benchmarks/horizon.py [--repeats 7]

One best response of the paper's minimiser against the maximiser of iteration 6 (order 26), for
T = 100 and T = 1000 alternating in one run (one BLAS thread); medians, the ratio and the time per
stage.  The target is a ratio of at most 12.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from threadpoolctl import threadpool_limits

import beliefgames as bg


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    base = bg.examples.paper_game()
    cases = {}
    for T in (100, 1000):
        game = base.replace(horizon=T)
        cases[T] = (game, bg.best_response_dynamics(game, 6).last.strategy_max)
    times = {T: [] for T in cases}
    with threadpool_limits(1):
        for _ in range(args.repeats):
            for T, (game, opponent) in cases.items():
                start = time.perf_counter()
                br = bg.best_response(game, "min", opponent)
                times[T].append(time.perf_counter() - start)
    med = {T: statistics.median(v) for T, v in times.items()}
    for T, t in med.items():
        print(f"T = {T:>5}: {t:.4f} s per best response (order {br.order}), {1e6 * t / T:.1f} us per stage")
    print(f"ratio T=1000 / T=100: {med[1000] / med[100]:.2f} (target at most 12)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
