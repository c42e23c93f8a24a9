"""Per-iteration time of bounded-order best-response dynamics on pursuit-evasion.

    python benchmarks/bounded_order.py [--out DIR]

Runs 100 iterations with max_order = 16 and, for comparison, 14 iterations of the full
dynamics (orders grow by 8 per iteration); prints the time per 10 iterations, the first and
last ten per-iteration times, and with --out writes DIR/bounded_order.png.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import beliefgames as bg
from beliefgames.plotting import pyplot, save


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    game = bg.examples.pursuit_evasion()
    runs = [bg.best_response_dynamics(game, 100, max_order=16) for _ in range(args.repeats)]
    per_iter = [statistics.median(r.iterations[k].seconds for r in runs) for k in range(100)]
    full = bg.best_response_dynamics(game, 14)
    print(f"bounded order <= 16, 100 iterations: total {sum(per_iter):.3f} s "
          f"({10 * statistics.mean(per_iter):.3f} s per 10 iterations; medians of {args.repeats} runs)")
    print(f"  iterations 1-10 median {statistics.median(per_iter[:10]) * 1e3:.1f} ms, "
          f"91-100 median {statistics.median(per_iter[-10:]) * 1e3:.1f} ms")
    print(f"  final gap {runs[0].last.gap:.2e} (value {runs[0].last.cost_max:.10f})")
    print(f"full dynamics, 14 iterations: last iteration {full.last.seconds * 1e3:.1f} ms at orders "
          f"{full.last.order_min}/{full.last.order_max}")
    if args.out is not None:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(6, 3.8))
        ax.plot(range(1, 101), [t * 1e3 for t in per_iter], ".-", label="max_order = 16")
        ax.plot([it.k for it in full.iterations], [it.seconds * 1e3 for it in full.iterations], "s-",
                label="full order (grows 8 per iteration)")
        ax.set_yscale("log")
        ax.set_xlabel("iteration k")
        ax.set_ylabel("time per iteration (ms)")
        ax.set_title("Pursuit-evasion: bounded-order dynamics cost the same every iteration")
        ax.legend()
        args.out.mkdir(parents=True, exist_ok=True)
        save(fig, args.out, "bounded_order")
        print(f"wrote {args.out / 'bounded_order.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
