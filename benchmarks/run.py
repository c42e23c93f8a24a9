"""Benchmarks: beliefgames against a direct transcription of the paper (scipy defaults).

    python benchmarks/run.py                 # everything, 3 repeats (about 10 minutes)
    python benchmarks/run.py --quick         # 1 repeat, without the 20-iteration n = 10 case
    python benchmarks/run.py --out DIR       # also write DIR/benchmarks.json

Both implementations run in the same process, alternating, ``--repeats`` times; the table
shows medians and the ratios transcription / beliefgames, for beliefgames' default (belief states
kept to round-off, DESIGN §10) and for its full order (``compression="none"``, the paper's
algorithm, which the transcription computes), and the largest relative difference of the costs
of either against the transcription (must be below 1e-10).  The flop table compares each iteration's time with the
flop count of its solves (``beliefgames.linalg.flops``) at the single-thread matrix-multiply
rate measured in the same run.  Both sides run with one BLAS thread (beliefgames' default; the
transcription is given the same so the ratio measures algorithms, not threading).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).parent.parent / "tests"))  # the reference package, tests/reference/

import beliefgames as bg  # noqa: E402
from reference.transcription import paper_transcription  # noqa: E402

from beliefgames.batch import batch_dynamics  # noqa: E402

TABLE1_GAMES = 1000
TABLE1_K = 10


def _cases(quick):
    random10 = bg.examples.random_game(seed=0, n=10, m1=2, m2=2, p1=2, p2=2, spectral_radius_A=0.9, r2=-200)
    cases = [
        ("paper example, 20 iterations", [bg.examples.paper_game()], 20),
        ("pursuit-evasion, 12 iterations", [bg.examples.pursuit_evasion()], 12),
        ("random n=10 m=p=2, 10 iterations", [random10], 10),
    ]
    if not quick:
        cases.append(("random n=10 m=p=2, 20 iterations", [random10], 20))
    cases.append((f"Table I: {TABLE1_GAMES} scalar games, K={TABLE1_K}", _table1_games(), TABLE1_K))
    return cases


def _table1_games():
    """Random scalar games whose dynamics complete K iterations (decided once, untimed)."""
    games, seed = [], 0
    while len(games) < TABLE1_GAMES:
        g = bg.examples.random_game(seed=seed, n=1)
        seed += 1
        if bg.best_response_dynamics(g, TABLE1_K, throw=False, compression="none").status == "completed":
            games.append(g)
    return games


def _ours(games, k, compression="roundoff"):
    if len(games) > 1:  # many equal-sized games: the batched engine the sweeps use (full order, Table I)
        result = batch_dynamics(games, k)
        return [list(zip(a, b)) for a, b in zip(result.cost_min, result.cost_max)]
    return [[(it.cost_min, it.cost_max) for it in bg.best_response_dynamics(
        g, k, compression=compression, stop_at_roundoff=False).iterations] for g in games]


def _full(games, k):
    return _ours(games, k, "none")


def _theirs(games, k):
    return [[(r["J1"][0], r["J2"][0]) for r in paper_transcription(g, k)] for g in games]


def _timed(function, *args):
    start = time.perf_counter()
    out = function(*args)
    return time.perf_counter() - start, out


def compare(name, games, k, repeats):
    ours, full, theirs, diff = [], [], [], 0.0
    for _ in range(repeats):  # alternate, so drifts of a shared machine hit every side
        t, a = _timed(_ours, games, k)
        ours.append(t)
        if len(games) == 1:
            t, c = _timed(_full, games, k)
            full.append(t)
        else:
            c = a
        t, b = _timed(_theirs, games, k)
        theirs.append(t)
        for x, z, y in zip(a, c, b):
            diff = max(diff, float(np.max(np.abs(np.subtract(x, y)) / np.abs(y))),
                       float(np.max(np.abs(np.subtract(z, y)) / np.abs(y))))
    row = {"case": name, "beliefgames_s": statistics.median(ours), "transcription_s": statistics.median(theirs),
           "full_order_s": statistics.median(full) if full else None, "max_relative_difference": diff,
           "repeats": repeats}
    row["speedup"] = row["transcription_s"] / row["beliefgames_s"]
    row["full_order_speedup"] = None if not full else row["transcription_s"] / row["full_order_s"]
    return row


def gemm_rate(n, seconds=0.5):
    """Single-thread double-precision matrix-multiply rate (flop/s) at size n, median of 5."""
    a, b = np.random.rand(n, n), np.random.rand(n, n)
    reps = max(1, int(seconds * 8e10 / (2 * n**3) / 5))
    rates = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(reps):
            a @ b
        rates.append(2 * n**3 * reps / (time.perf_counter() - start))
    return statistics.median(rates)


def flop_profile(game, k):
    """Per iteration: size N of the solves, seconds, counted flops."""
    rows, mark = [], [bg.linalg.flops.total, time.perf_counter()]

    def record(it):
        now = time.perf_counter()
        rows.append({"k": it.k, "N": max(it.order_min, it.order_max), "seconds": it.seconds,
                     "flops": bg.linalg.flops.total - mark[0]})
        mark[:] = [bg.linalg.flops.total, now]

    bg.best_response_dynamics(game, k, callback=record, compression="none")  # the solves' sizes grow with k
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="one repeat, skip the 20-iteration n=10 case")
    parser.add_argument("--out", type=Path, default=None, help="write DIR/benchmarks.json")
    args = parser.parse_args(argv)
    repeats = 1 if args.quick else args.repeats
    results = {"comparisons": [], "flops": None}
    with threadpool_limits(1):
        print(f"{'case':42} {'default':>9} {'full order':>11} {'transcription':>14} {'speedup':>8} "
              f"{'full order':>10} {'max rel diff':>13}")
        for name, games, k in _cases(args.quick):
            row = compare(name, games, k, repeats)
            results["comparisons"].append(row)
            full = "" if row["full_order_s"] is None else f"{row['full_order_s']:.3f}s"
            full_speedup = "" if row["full_order_speedup"] is None else f"{row['full_order_speedup']:.1f}x"
            print(f"{name:42} {row['beliefgames_s']:>8.3f}s {full:>11} {row['transcription_s']:>13.3f}s "
                  f"{row['speedup']:>7.1f}x {full_speedup:>10} {row['max_relative_difference']:>13.1e}", flush=True)
        random10 = bg.examples.random_game(seed=0, n=10, m1=2, m2=2, p1=2, p2=2, spectral_radius_A=0.9, r2=-200)
        profile = flop_profile(random10, 20)
        rate = gemm_rate(400)
    print(f"\nper iteration, random n=10 game (matrix-multiply rate {rate / 1e9:.1f} Gflop/s, one thread, N=400):")
    print(f"{'k':>3} {'N':>5} {'seconds':>9} {'Gflop':>8} {'flop bound s':>13} {'time/bound':>11}")
    for row in profile:
        row["bound_s"] = row["flops"] / rate
        row["ratio"] = row["seconds"] / row["bound_s"]
        print(f"{row['k']:>3} {row['N']:>5} {row['seconds']:>9.3f} {row['flops'] / 1e9:>8.2f} "
              f"{row['bound_s']:>13.3f} {row['ratio']:>11.2f}")
    results["flops"] = {"gemm_rate_flops": rate, "iterations": profile}
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "benchmarks.json").write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.out / 'benchmarks.json'}")
    worst = max(r["max_relative_difference"] for r in results["comparisons"])
    return 0 if worst <= 1e-10 else 1


if __name__ == "__main__":
    sys.exit(main())
