"""Belief states kept to round-off (the default) against the paper's full-order algorithm (DESIGN §10).

    python benchmarks/compression.py              # every case, timings the median of 3 (about 6 minutes)
    python benchmarks/compression.py --quick      # one repeat
    python benchmarks/compression.py --out DIR    # also DIR/compression.json and DIR/compression.png

Both variants run in the same process, alternating, so a busy machine slows both; times are
medians and are quoted as ratios.  For each case: the time of each variant, the largest relative
difference of any player's cost over the steps both computed, the final certificate relative to the
largest |cost|, and for long runs the per-round time early and late (flat means the cost of a round
no longer grows).  Full order is cut off after ``--full-budget`` seconds where it would take longer
(three players: its orders grow exponentially); the agreement is then over the rounds it finished.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import beliefgames as bg
from beliefgames.linalg import blas_threads


class _Budget(KeyboardInterrupt):
    """Raised by the callback when a full-order run has used its time."""


def _run(game, compression, budget=None, **settings):
    """(result, seconds, per-round seconds); a run over budget is cut after its last finished step."""
    start, rounds = time.perf_counter(), []

    def watch(step):
        if step.player == step_order[-1]:
            rounds.append(time.perf_counter())
        if budget is not None and time.perf_counter() - start > budget:
            raise _Budget

    step_order = list(bg.dynamics._play_order(game, settings.get("first")))
    try:
        result = bg.best_response_dynamics(game, compression=compression, callback=watch, throw=False, **settings)
    except _Budget as stop:
        result = stop.result
    seconds = time.perf_counter() - start
    per_round = [b - a for a, b in zip([start] + rounds[:-1], rounds)]
    return result, seconds, per_round


def _agreement(a, b):
    """Largest relative difference of any player's cost over the steps both runs finished."""
    worst = 0.0
    for x, y in zip(a.steps, b.steps):
        for name, cost in x.costs.items():
            other = y.costs[name]
            worst = max(worst, abs(cost - other) / max(abs(cost), abs(other), 1e-300))
    return worst


def _certificate(result):
    scale = max(abs(c) for c in result.steps[-1].costs.values())
    if result.game.zero_sum:
        return result.last.gap / scale
    nc = result.nash_conv
    return None if nc is None else nc.total / scale


CASES = [
    ("paper, until converged", bg.examples.paper_game, dict(iterations=None, rtol=1e-9), None),
    ("paper, 100 rounds (--all-iterations)", bg.examples.paper_game,
     dict(iterations=100, stop_at_roundoff=False), None),
    ("pursuit-evasion, 100 rounds", bg.examples.pursuit_evasion, dict(iterations=100, stop_at_roundoff=False), None),
    ("two-pursuers (3 players), until converged", bg.examples.two_pursuers, dict(iterations=None, rtol=1e-9), 60.0),
    ("defenders (3 players, n = 5), until converged", bg.examples.defenders, dict(iterations=None, rtol=1e-9), 60.0),
    ("two-pursuers, T = 200, until converged", lambda: bg.examples.two_pursuers().replace(horizon=200),
     dict(iterations=None, rtol=1e-9), 60.0),
]


def compare(name, make, settings, budget, repeats):
    game = make()
    kept_times, full_times = [], []
    for _ in range(repeats):
        kept, t, kept_rounds = _run(game, "roundoff", **settings)
        kept_times.append(t)
        full, t, full_rounds = _run(game, "none", budget=budget, **settings)
        full_times.append(t)
    row = {"case": name, "default_s": statistics.median(kept_times), "full_order_s": statistics.median(full_times),
           "default_rounds": kept.rounds, "full_order_rounds": full.rounds, "default_status": kept.status,
           "full_order_status": full.status if full.status != "interrupted" else f"cut after {budget:.0f} s",
           "agreement": _agreement(full, kept), "certificate_default": _certificate(kept),
           "largest_order_default": max(max(s.orders.values()) for s in kept.steps),
           "largest_order_full": max(max(s.orders.values()) for s in full.steps)}
    row["ratio"] = row["full_order_s"] / row["default_s"]
    row["default_round_s"], row["full_round_s"] = kept_rounds, full_rounds
    if len(kept_rounds) >= 100:  # flatness of the cost of a round from round 10 on
        row["default_round_s_10_20"] = statistics.median(kept_rounds[9:20])
        row["default_round_s_90_100"] = statistics.median(kept_rounds[89:100])
        row["full_round_s_10_20"] = statistics.median(full_rounds[9:20])
        row["full_round_s_90_100"] = statistics.median(full_rounds[89:100])
    return row


def _figure(rows, path):
    """Seconds per round against the round, both variants, for the 100-round cases (last repeat)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    long = [r for r in rows if "default_round_s_10_20" in r]
    fig, axes = plt.subplots(1, len(long), figsize=(5.5 * len(long), 4), squeeze=False)
    for ax, row in zip(axes[0], long):
        for key, label, color in (("full_round_s", "full order (the paper's algorithm)", "C3"),
                                  ("default_round_s", "belief states kept to round-off (default)", "C0")):
            ax.semilogy(range(1, len(row[key]) + 1), row[key], color=color, label=label)
        ax.set_xlabel("round")
        ax.set_ylabel("seconds per round")
        ax.set_title(row["case"], fontsize=10)
        ax.grid(alpha=0.3, which="both")
    axes[0][0].legend(loc="upper left", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="one repeat")
    parser.add_argument("--out", type=Path, default=None, help="write DIR/compression.json and DIR/compression.png")
    args = parser.parse_args(argv)
    repeats = 1 if args.quick else args.repeats
    rows = []
    print(f"{'case':46} {'default':>9} {'full order':>11} {'ratio':>7} {'orders':>9} {'agree':>8} {'certificate':>11}")
    with blas_threads(1):
        for name, make, settings, budget in CASES:
            row = compare(name, make, settings, budget, repeats)
            rows.append(row)
            cert = "n/a" if row["certificate_default"] is None else f"{row['certificate_default']:.1e}"
            print(f"{name:46} {row['default_s']:>8.2f}s {row['full_order_s']:>10.2f}s {row['ratio']:>6.1f}x "
                  f"{row['largest_order_default']:>4}/{row['largest_order_full']:<4} {row['agreement']:>8.1e} "
                  f"{cert:>11}", flush=True)
            if "default_round_s_10_20" in row:
                print(f"{'':46} per round, rounds 10-20 / 90-100: default {row['default_round_s_10_20'] * 1e3:.1f} / "
                      f"{row['default_round_s_90_100'] * 1e3:.1f} ms, full order "
                      f"{row['full_round_s_10_20'] * 1e3:.1f} / {row['full_round_s_90_100'] * 1e3:.1f} ms")
            print(f"{'':46} rounds: default {row['default_rounds']} ({row['default_status']}), full order "
                  f"{row['full_order_rounds']} ({row['full_order_status']})")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "compression.json").write_text(json.dumps(rows, indent=2) + "\n")
        _figure(rows, args.out / "compression.png")
        print(f"wrote {args.out / 'compression.json'} and {args.out / 'compression.png'}")
    return 0 if all(r["agreement"] <= 1e-10 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
