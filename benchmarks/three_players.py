"""Three players: full-order growth against bounded-order dynamics (two pursuers and an evader).

    python benchmarks/three_players.py --out DIR       # about 3 minutes; DIR/three_players.png/.json

With three players each full-order best response carries the other two beliefs, so the orders
grow like a tribonacci sequence (2, 4, 8, 14, 24, 40, 66, ...): the full-order run goes on until
the next step would exceed ``beliefgames.dynamics.ORDER_LIMIT`` and is refused.  Bounded-order
dynamics (``max_order``) keep every strategy small; 100 rounds take about a second and the final
profile's NashConv (exact, every player's gain from deviating alone) is at round-off.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import beliefgames as bg


def full_order(game):
    """Steps of the full-order run until the order limit refuses one."""
    result = bg.best_response_dynamics(game, 1000, throw=False)
    rows = [{"k": s.k, "player": s.player, "order": s.best_response.order, "seconds": s.seconds,
             "improvement": s.improvement} for s in result.steps]
    return rows, str(result.failure) if result.failure is not None else None


def bounded(game, r, rounds, repeats=3):
    """Per-round seconds (median over repeats), the final NashConv and the orders, at max_order=r."""
    per_round, result, total = [], None, []
    for _ in range(repeats):
        start = time.perf_counter()
        result = bg.best_response_dynamics(game, rounds, max_order=r)
        total.append(time.perf_counter() - start)
        per_round.append([sum(s.seconds for s in result.steps[i:i + 3]) for i in range(0, 3 * rounds, 3)])
    per_round = [statistics.median(x) for x in zip(*per_round)]
    nc = result.nash_conv
    scale = max(abs(c) for c in nc.costs.values())
    gains = [max(s.improvement for s in result.steps[i:i + 3]) for i in range(0, 3 * rounds, 3)]
    return {"max_order": r, "seconds_total": statistics.median(total), "per_round_seconds": per_round,
            "round_gain": gains, "nash_conv": nc.total, "nash_conv_relative": nc.total / scale,
            "improvements": nc.improvements, "orders": {k: s.order for k, s in result.profile.items()}}


def figure(full, runs, out):
    from beliefgames.plotting import pyplot, save

    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    steps = range(1, len(full) + 1)
    axes[0].semilogy(steps, [r["order"] for r in full], "ko-", ms=3, label="full order")
    for run, color in zip(runs, ("C0", "C1", "C2")):
        axes[0].axhline(run["max_order"], ls=":", lw=1, color=color, label=f"max_order {run['max_order']}")
    axes[0].set_xlabel("step (best response)")
    axes[0].set_ylabel("order of the best response")
    axes[0].legend(fontsize=8)
    axes[1].semilogy(steps, [r["seconds"] for r in full], "ko-", ms=3, label="full order")
    for run, color in zip(runs, ("C0", "C1", "C2")):
        axes[1].semilogy(range(1, len(run["per_round_seconds"]) + 1), run["per_round_seconds"], color=color,
                         label=f"max_order {run['max_order']} (per round)")
    axes[1].set_xlabel("step (full order) / round (bounded)")
    axes[1].set_ylabel("seconds")
    axes[1].legend(fontsize=8)
    for run, color in zip(runs, ("C0", "C1", "C2")):
        axes[2].semilogy(range(1, len(run["round_gain"]) + 1), [max(g, 1e-17) for g in run["round_gain"]],
                         color=color, label=f"max_order {run['max_order']}")
    axes[2].set_xlabel("round")
    axes[2].set_ylabel("largest gain of a best response in the round\n(values below 1e-17, round-off, at 1e-17)")
    axes[2].legend(fontsize=8)
    fig.tight_layout()
    return save(fig, out, "three_players")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None, help="write DIR/three_players.json and the figure")
    parser.add_argument("--rounds", type=int, default=100)
    args = parser.parse_args(argv)
    game = bg.examples.two_pursuers()
    runs = []
    print(f"{'max_order':>9} {'rounds':>6} {'total s':>8} {'ms/round first 10':>18} {'ms/round last 10':>17} "
          f"{'NashConv/|cost|':>16} orders")
    for r in (8, 16, 24):
        run = bounded(game, r, args.rounds)
        runs.append(run)
        first, last = run["per_round_seconds"][:10], run["per_round_seconds"][-10:]
        print(f"{r:>9} {args.rounds:>6} {run['seconds_total']:>8.2f} {1e3 * statistics.median(first):>18.2f} "
              f"{1e3 * statistics.median(last):>17.2f} {run['nash_conv_relative']:>16.1e} {run['orders']}", flush=True)
    full, refusal = full_order(game)
    print("\nfull order:")
    print(f"{'k':>3} {'player':>6} {'order':>6} {'seconds':>8} {'improvement':>12}")
    for row in full:
        print(f"{row['k']:>3} {row['player']:>6} {row['order']:>6} {row['seconds']:>8.3f} {row['improvement']:>12.3e}")
    print(f"stopped: {refusal}")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "three_players.json").write_text(json.dumps({"bounded": runs, "full": full, "refusal": refusal},
                                                                indent=2) + "\n")
        figure(full, runs, args.out)
        print(f"wrote {args.out / 'three_players.json'} and {args.out / 'three_players.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
