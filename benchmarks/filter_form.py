"""Filter-form against predictor-form best responses: the same dynamics, timed in one run.

    python benchmarks/filter_form.py [--repeats 7]

Each case runs the dynamics with every player in predictor form and then in filter form, the two
alternating ``--repeats`` times (one BLAS thread); the table shows medians and the ratio filter /
predictor per best response.  The filter form solves the same two Riccati equations and adds the
current-estimate gains (a few small products), so the ratio should stay near 1.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from threadpoolctl import threadpool_limits

import beliefgames as bg

CASES = (("paper example, 20 iterations", lambda: bg.examples.paper_game(), 20),
         ("pursuit-evasion, 12 iterations", lambda: bg.examples.pursuit_evasion(), 12),
         ("random n=10 m=p=2, 10 iterations",
          lambda: bg.examples.random_game(seed=0, n=10, m1=2, m2=2, p1=2, p2=2, spectral_radius_A=0.9, r2=-200), 10),
         ("two pursuers, 100 rounds at max_order 16", lambda: bg.examples.two_pursuers(), 100))


def _time(game, k, information):
    start = time.perf_counter()
    kwargs = {"max_order": 16} if len(game.names) > 2 else {}
    result = bg.best_response_dynamics(game, k, information=information, **kwargs)
    return time.perf_counter() - start, len(result.steps)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    print(f"{'case':42} {'predictor':>10} {'filter':>10} {'filter/predictor':>17}")
    with threadpool_limits(1):
        for name, make, k in CASES:
            game = make()
            _time(game, k, "predictor"), _time(game, k, "filter")  # warm up
            pred, filt = [], []
            for _ in range(args.repeats):
                pred.append(_time(game, k, "predictor")[0])
                filt.append(_time(game, k, "filter")[0])
            a, b = statistics.median(pred), statistics.median(filt)
            print(f"{name:42} {a:>9.3f}s {b:>9.3f}s {b / a:>17.3f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
