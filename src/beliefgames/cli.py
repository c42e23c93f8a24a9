"""The ``beliefgames`` command line.

Exit codes: 0 success; 1 the game failed numerically or is unbounded (the iterations
finished before the failure are still printed and written); 2 bad usage or bad input;
128 + the signal's number when interrupted by SIGINT (Ctrl-C, 130), SIGTERM (143) or SIGHUP (129):
every command ends the same way, and what finished is written; 141 the output pipe was closed.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import sys
import threading
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from . import __version__
from .analysis import analyse_dynamics
from .dynamics import DEFAULT_RTOL, MAX_ROUNDS, best_response_dynamics, full_order_plan, interrupted_result
from .evaluation import check_horizon, evaluate, horizon_seconds
from .errors import (BeliefGamesError, GameFileError, InvalidGameError, ResourceLimitError, SolverError,
                     UnboundedGameError)
from .examples import EXAMPLES, PLANAR_POSITIONS
from .paper.experiments import DEFAULT_R2_MARGIN, SweepStoreError
from .io import game_to_toml, load_game
from .results import (FILE_NAMES, attach_analysis, load_result, run_record, save, save_equilibria, save_reduce,
                      simulation_record, summary, without_provenance)
from .linalg import THREADS_ENV, threads_from_environment
from .validation import (INFORMATION, SCHEDULES, check_choice, check_count, check_horizon_value, check_tolerance,
                         count_kind, real_array, tolerance_kind)

__all__ = ["main"]

EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED, EXIT_BROKEN_PIPE = 1, 2, 130, 141
#: The relative tolerance of `run` without -k and --tol (the certificate against the largest |cost|).
#: The signals that end a command like Ctrl-C does: what finished is written, exit 128 + signal.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Stopped(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the command is, so that it ends like a Ctrl-C."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _stop(signum, frame):
    if _DEFERRED["active"]:  # inside a final write: finish it first
        _DEFERRED["pending"] = signum
        return
    raise Stopped(signum)


def _signal_name(interrupt):
    return signal.Signals(getattr(interrupt, "signum", signal.SIGINT)).name


def _exit_code(interrupt):
    """128 + the number of the signal that stopped the command (SIGINT for a plain Ctrl-C)."""
    return 128 + getattr(interrupt, "signum", signal.SIGINT)

_EXAMPLE_HELP = ", ".join(EXAMPLES)


def _number(text):
    """The number a command-line word spells (an int, else a float), or the word itself: the checks of
    :mod:`beliefgames.validation` then take or refuse it as they would from Python ("3.0" is 3)."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _integer(minimum):
    """argparse type: a whole number of at least ``minimum`` (:func:`~beliefgames.validation.check_count`)."""

    def parse(text):
        try:
            return check_count(_number(text), "the value", minimum)
        except InvalidGameError:
            raise argparse.ArgumentTypeError(f"expected {count_kind(minimum)}, got {text!r}") from None

    return parse


_positive_int, _nonnegative_int = _integer(1), _integer(0)


def _horizon(text):
    """argparse type: a horizon, as :func:`~beliefgames.validation.check_horizon_value` takes it from Python."""
    try:
        return check_horizon_value(_number(text))
    except InvalidGameError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _orders(text):
    """argparse type: comma-separated whole numbers >= 0, sorted and without repeats."""
    parts = [x for x in text.split(",") if x.strip()]
    try:
        orders = sorted({check_count(_number(x), "an order", 0) for x in parts})
    except InvalidGameError:
        orders = []
    if not orders:
        raise argparse.ArgumentTypeError(f"expected comma-separated non-negative orders like 1,2,4,8, got {text!r}")
    return orders


def _pair(text):
    """argparse type: two finite numbers X,Y (:func:`~beliefgames.validation.real_array`)."""
    try:
        pair = real_array([_number(v) for v in text.split(",")], "X,Y")
    except InvalidGameError:
        pair = np.zeros(0)
    if pair.shape != (2,):
        raise argparse.ArgumentTypeError(f"expected two finite numbers like 100,0, got {text!r}")
    return (float(pair[0]), float(pair[1]))


def _tolerance(positive):
    """argparse type: a finite number >= 0, or > 0 (:func:`~beliefgames.validation.check_tolerance`)."""

    def parse(text):
        try:
            return check_tolerance(_number(text), "the value", positive=positive)
        except InvalidGameError:
            raise argparse.ArgumentTypeError(f"expected {tolerance_kind(positive)}, got {text!r}") from None

    return parse


_nonnegative_float, _positive_float = _tolerance(False), _tolerance(True)


def _information(text):
    """argparse type: one pattern of :data:`~beliefgames.validation.INFORMATION` for every player, or
    NAME=PATTERN,... (the names are checked against the game later); each pattern as Python checks it."""
    try:
        if "=" not in text:
            return check_choice(text, "information", INFORMATION)
        out = {}
        for part in text.split(","):
            name, equals, pattern = (word.strip() for word in part.partition("="))
            if not name or not equals:
                raise argparse.ArgumentTypeError(f"expected {' or '.join(INFORMATION)}, or NAME=PATTERN,..., got "
                                                 f"{text!r}")
            out[name] = check_choice(pattern, f"information of player {name!r}", INFORMATION)
        return out
    except InvalidGameError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add_information(parser):
    parser.add_argument("--information", type=_information, default="predictor", metavar="PATTERN",
                        help="predictor (default, the paper's: u_t uses y up to t-1) or filter (u_t uses y_t too: "
                             "best responses act on the current estimate); per player as NAME=PATTERN,... "
                             "(e.g. min=filter,max=predictor)")


def _add_study_sources(parser):
    """Zero-sum game files and/or --example NAME (repeatable); see _study_sources."""
    parser.add_argument("game_file", nargs="*", metavar="GAME_FILE", help="zero-sum game files")
    parser.add_argument("--example", action="append", choices=list(EXAMPLES), default=None,
                        help="a built-in example (repeatable; default: paper and pursuit-evasion)")


def _add_game_source(parser, saved=None, metavar="RESULT.json"):
    """GAME_FILE or --example NAME (or, with ``saved`` = its help, --from FILE), exactly one."""
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("game_file", nargs="?", metavar="GAME_FILE", help="game file (.toml, .json, .npz or .mat)")
    source.add_argument("--example", choices=list(EXAMPLES), help="use a built-in example instead of a file")
    if saved:
        source.add_argument("--from", dest="saved", type=Path, default=None, metavar=metavar, help=saved)


_FROM_PROFILE = ("the game and strategies saved by `beliefgames run --out DIR` (DIR/result.json: the final "
                 "profile), `reduce --out DIR` (DIR/reduce.json: the full profile{order}) or `simulate --out DIR` "
                 "(DIR/simulation.json), instead of running the dynamics again (so without -k, --tol, "
                 "--absolute-tol, --max-order and --information)")
_FROM_RUN = ("a `beliefgames run --out DIR` (DIR/result.json) to analyse (--analyse) or plot (--plot) again, "
             "without running the dynamics again")


def _add_dynamics_options(parser, whose=None, default_rounds=None):
    """-k, --tol, --absolute-tol and --max-order: the same meaning in `run`, `reduce` and `simulate`."""
    scope = "" if whose is None else f" of {whose} (not with --from)"
    without = (f"Without -k the dynamics go until converged (--tol), at most {MAX_ROUNDS} rounds" if default_rounds
               is None else f"Without -k: {default_rounds} rounds, or with --tol until converged (at most "
                            f"{MAX_ROUNDS})")
    parser.add_argument("--iterations", "-k", type=_positive_int, default=None, metavar="K",
                        help=f"largest number of rounds (iterations){scope}; in each every player responds once. "
                             f"{without}")
    parser.add_argument("--tol", type=_nonnegative_float, default=None, metavar="EPS",
                        help="stop once the certificate (the gap of a zero-sum game, else every player's gain from "
                             "deviating alone) is at most EPS times the largest |cost| (relative; see "
                             "--absolute-tol). Without -k the dynamics go on until then" +
                             (f", at most {MAX_ROUNDS} rounds, with EPS {DEFAULT_RTOL:g} by default"
                              if default_rounds is None else f", at most {MAX_ROUNDS} rounds"))
    parser.add_argument("--absolute-tol", action="store_true",
                        help="read --tol as an absolute bound on the certificate instead of a relative one")
    parser.add_argument("--max-order", type=_nonnegative_int, default=None, metavar="R",
                        help="bounded-order dynamics: reduce every new strategy to order <= R by balanced "
                             "truncation before the others answer (the certificates stay exact); finite horizons "
                             "too")
    _add_full_order(parser)
    parser.set_defaults(default_rounds=default_rounds)


def _add_tolerance(parser, default, what):
    """--tol (relative, as on every sub-command) and --absolute-tol of a study."""
    parser.add_argument("--tol", type=_nonnegative_float, default=default, metavar="EPS",
                        help=f"{what} (default {default:g}; relative, see --absolute-tol)")
    parser.add_argument("--absolute-tol", action="store_true",
                        help="read --tol as an absolute bound on the gap instead of a relative one")


def _study_tolerance(args):
    """The tolerance keywords of a study: --tol relative (rtol) unless --absolute-tol (tol)."""
    return {"tol": args.tol, "rtol": None} if args.absolute_tol else {"tol": None, "rtol": args.tol}


def _add_full_order(parser):
    parser.add_argument("--full-order", action="store_true",
                        help="the paper's algorithm: keep every best response at its full order. By default each "
                             "best response is replaced by its realization minimal to round-off (balanced "
                             "truncation where the discarded part is below 1e-12 of the strategy's norm, unstable "
                             "modes kept) before the others answer it, so the belief states stay at a few tens of "
                             "dimensions; the costs and certificates are exact for the strategies played either way")


def _compression(args):
    """``compression=`` of the library from --full-order (and --analyse, which needs full belief models)."""
    return "none" if getattr(args, "full_order", False) or getattr(args, "analyse", False) else "roundoff"


class _DynamicsFailed(BeliefGamesError):
    """The dynamics that `reduce` or `simulate` ran failed: exit 1, like a failed `run`."""


#: Options that set up the dynamics, so have no meaning with --from FILE (by their argparse dest).
_DYNAMICS_ONLY = {"iterations": "-k", "tol": "--tol", "absolute_tol": "--absolute-tol", "max_order": "--max-order",
                  "information": "--information", "full_order": "--full-order"}
#: `run`'s, a superset.
_RUN_ONLY = {**_DYNAMICS_ONLY, "first": "--first", "horizon": "--horizon", "all_iterations": "--all-iterations",
             "schedule": "--schedule", "no_models": "--no-models"}
#: Defaults that are not None or False (an option left at them counts as not given).
_OPTION_DEFAULTS = {"information": "predictor", "schedule": "sequential"}


def _refuse_with_from(args, options, why):
    """InvalidGameError naming every option of ``options`` given beside --from."""
    given = [flag for key, flag in options.items()
             if getattr(args, key) not in (None, False, _OPTION_DEFAULTS.get(key))]
    if given:
        raise InvalidGameError(f"{', '.join(given)}: not with --from ({why})")


def _profile_from_file(args):
    """(game, profile, information, rounds) of --from FILE: the strategies as they were saved."""
    _refuse_with_from(args, _DYNAMICS_ONLY, "the saved strategies are used as they are")
    saved = load_result(args.saved, order=getattr(args, "order", None))
    check_horizon(saved.game)
    _note_failed(saved)
    return saved.game, saved.profile, saved.data.get("information"), saved.rounds


def _note_failed(saved):
    failure = saved.data.get("failure") if saved.kind == "run" else None
    if isinstance(failure, dict):
        print(f"note: the saved run failed ({_printable(failure.get('message'))}); its strategies are those of the "
              "steps before the failure")


def _profile(args):
    """(game, final profile, information, rounds) of the command: from --from FILE, or by running the dynamics."""
    if getattr(args, "saved", None) is not None:
        return _profile_from_file(args)
    if getattr(args, "order", None) is not None:
        raise InvalidGameError("--order picks a reduced profile of a saved reduce.json: use it with --from")
    game = _game(args)
    check_horizon(game)
    tol, rtol = _tolerances(args)
    rounds = args.iterations
    if rounds is None and args.tol is None and args.default_rounds is not None:  # simulate: a quick look
        rounds, tol, rtol = args.default_rounds, None, None
    result = _in_worker(lambda: best_response_dynamics(game, rounds, tol=tol, rtol=rtol, information=args.information,
                                                       max_order=args.max_order, throw=False,
                                                       compression=_compression(args)))
    if result.failure is not None:
        raise _DynamicsFailed(f"the dynamics failed: {result.failure}")
    if result.status == "not_converged":
        print(f"dynamics: not converged within {result.rounds} round(s) (--tol); using the final profile")
    return game, result.profile, result.information, result.rounds


def _game(args):
    return EXAMPLES[args.example]() if args.example else load_game(args.game_file)


def build_parser():
    parser = argparse.ArgumentParser(
        prog="beliefgames",
        description="Best-response dynamics for stochastic LQ games in which each player sees only its "
                    "own noisy measurements: N players with their own costs, and the paper's two-player "
                    "zero-sum game as a special case.",
    )
    parser.add_argument("--version", action="version", version=f"beliefgames {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    run = sub.add_parser(
        "run", help="run best-response dynamics on a game and certify how close it is to equilibrium",
        description="LQG best responses in rounds (for the paper's zero-sum game its alternation). For a "
                    "two-player zero-sum game it prints one row per iteration: the orders of both strategies, "
                    "both best-response values, their gap (the exploitability of the pair, which brackets the "
                    "game's value) and the time. For any other game one row per best response: the responder, "
                    "the orders, every player's cost after the step and what the responder gained. At the end "
                    "the final profile is certified exactly: each player's gain from deviating alone (NashConv).",
        epilog=f"Game files: .toml ([game] table, and [players.NAME] tables for a general game), .json, .npz, "
               f".mat; templates: 'beliefgames example paper', 'beliefgames example two-pursuers'. "
               f"Built-in examples: {_EXAMPLE_HELP}.",
    )
    _add_game_source(run, saved=_FROM_RUN)
    _add_dynamics_options(run)
    run.add_argument("--first", default=None, metavar="PLAYER",
                     help="who responds first in each round (default: the game's first player; in the zero-sum "
                          "game 'max' needs a stable A)")
    run.add_argument("--horizon", type=_horizon, default=None, metavar="T",
                     help="a finite horizon of T stages (costs become expected totals; the game file's own "
                          "'horizon' otherwise, stationary without one)")
    run.add_argument("--schedule", choices=SCHEDULES, default="sequential",
                     help="sequential: players respond in turn, each to the newest strategies of all others (the "
                          "paper's alternation); simultaneous: all respond to the previous round (default sequential)")
    _add_information(run)
    run.add_argument("--all-iterations", action="store_true",
                     help="run all K iterations even when the certificate has reached round-off (by default the "
                          "run stops there as converged: further iterations only compute noise)")
    run.add_argument("--out", type=Path, default=None, metavar="DIR",
                     help="write DIR/result.json (nothing is written without --out)")
    run.add_argument("--analyse", action="store_true",
                     help="add to each iteration (zero-sum game) or step (other games) of result.json the Gramian "
                          "eigenvalues, Hankel singular values, Cholesky estimates and Theorem 1 check of the "
                          "players' belief models")
    run.add_argument("--no-models", action="store_true",
                     help="leave the belief models of the steps out of result.json (they let `run --from` analyse "
                          "the run later, but grow as the cube of the rounds in full-order runs: 2.3 MB after 20 "
                          "rounds of the paper's example, 250 MB after 100)")
    run.add_argument("--plot", action="store_true",
                     help="also draw DIR/dynamics.png/.pdf (costs, certificate and orders against the round) and, "
                          "with --analyse, DIR/spectra (Gramian eigenvalues and Hankel singular values of every "
                          "player's belief models) and DIR/cholesky (Cholesky estimates of the first player's)")
    run.add_argument("--quiet", "-q", action="store_true", help="print only the summary")
    run.set_defaults(handler=_run)

    reduce = sub.add_parser(
        "reduce", help="exploitability of reduced-order strategies against the order",
        description="Runs the dynamics (K rounds, or until converged) or reads saved strategies (--from), "
                    "reduces every strategy of the final profile to each order by balanced "
                    "truncation of its stable part (unstable modes are kept) and certifies each reduced "
                    "profile exactly against true best responses in the full game: its exploitability (zero-sum "
                    "game) or NashConv (any other game).",
    )
    _add_game_source(reduce, saved=_FROM_PROFILE.format(order=""), metavar="FILE.json")
    _add_dynamics_options(reduce, whose="the dynamics whose final profile is reduced")
    _add_information(reduce)
    reduce.add_argument("--orders", type=_orders, default=[1, 2, 4, 8, 16, 32], metavar="R1,R2,...",
                        help="orders to reduce to (default 1,2,4,8,16,32)")
    reduce.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="write DIR/reduce.json and DIR/reduce.png/.pdf")
    reduce.set_defaults(handler=_reduce)

    simulate = sub.add_parser(
        "simulate", help="Monte Carlo simulation of the final profile, with beliefs and plots",
        description="Runs best-response dynamics (K rounds, or until converged) or reads saved strategies "
                    "(--from), simulates the final profile on the real "
                    "game (state, every player's filter, all noises) and writes DIR/simulation.json "
                    "(average_costs, ci95, analytic_costs per player; for the zero-sum game also average_cost, "
                    "analytic_cost of J), a time plot of states and beliefs with the running average costs, and "
                    "for a relative double-integrator game (pursuit-evasion) the absolute positions, each "
                    "player's estimate of the other and covariance ellipses.",
    )
    _add_game_source(simulate, saved=_FROM_PROFILE.format(order=", or with --order R a reduced one"),
                     metavar="FILE.json")
    _add_dynamics_options(simulate, whose="the dynamics whose final profile is simulated", default_rounds=6)
    simulate.add_argument("--order", type=_nonnegative_int, default=None, metavar="R",
                          help="with --from DIR/reduce.json: simulate the profile reduced to order R")
    _add_information(simulate)
    simulate.add_argument("--steps", type=_positive_int, default=1000, metavar="T", help="time steps (default 1000)")
    simulate.add_argument("--runs", type=_positive_int, default=200, metavar="R", help="independent runs (default 200)")
    simulate.add_argument("--seed", type=_nonnegative_int, default=0, metavar="S")
    simulate.add_argument("--positions", action="store_true",
                          help="plot absolute positions: the state is [px, py, vx, vy] = pursuer - evader (on by "
                               "default for the pursuit-evasion examples)")
    simulate.add_argument("--pursuer-start", type=_pair, default=(0.0, 0.0), metavar="X,Y", help="default 0,0")
    simulate.add_argument("--evader-start", type=_pair, default=(100.0, 0.0), metavar="X,Y", help="default 100,0")
    simulate.add_argument("--out", type=Path, required=True, metavar="DIR")
    simulate.set_defaults(handler=_simulate)

    sweep = sub.add_parser(
        "sweep", help="the paper's Table I study on random games (resumable, parallel)",
        description="Random games with standard-normal A, B1, B2, C1, C2 (A rescaled to spectral radius "
                    "<= 0.95; W, V, Q, R1 identities), R2 the least negative value on a geometric grid for "
                    "which every best response up to K is bounded (times --margin). Records the costs, "
                    "convergence and the Gramian eigenvalues and Hankel singular values of both players' "
                    "belief models in DIR/store.sqlite, one row per instance, and writes DIR/table1.json. "
                    "Run the same command again to resume an interrupted sweep.",
    )
    sweep.add_argument("--instances", type=_positive_int, default=1000, metavar="N", help="number of games (default 1000)")
    sweep.add_argument("--iterations", "-k", type=_positive_int, default=10, metavar="K", help="iterations per game (default 10)")
    sweep.add_argument("--seed", type=_nonnegative_int, default=0, metavar="S", help="seed of the generator (default 0)")
    sweep.add_argument("--out", type=Path, required=True, metavar="DIR", help="directory for store.sqlite and table1.json")
    for dim in ("n", "m1", "m2", "p1", "p2"):
        sweep.add_argument(f"--{dim}", type=_positive_int, default=1, help=f"dimension {dim} (default 1)")
    sweep.add_argument("--margin", type=_positive_float, default=DEFAULT_R2_MARGIN,
                       help=f"multiply the least bounded R2 by this (default {DEFAULT_R2_MARGIN:g}: of the margins "
                            "1 to 10 it gives the Table I closest to the paper's Table I on the four Gramian "
                            "columns: within 2.4-3.4 points on 1000 games at seeds 0-2, against 17-19 at margin 1, "
                            "the least bounded R2 itself; `beliefgames paper` reports Table I against the margin)")
    sweep.add_argument("--chunk-size", type=_positive_int, default=50, help="games per task (default 50)")
    sweep.add_argument("--workers", type=_positive_int, default=None, metavar="W",
                       help="local worker processes (default: all CPUs)")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on the Dask cluster at ADDRESS (e.g. tcp://host:8786) instead")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(handler=_sweep)

    paper = sub.add_parser(
        "paper", help="reproduce and extend the paper's Section V: figures, Table I and report.md",
        description="Runs the paper's example with the belief analysis (Fig. 1, Fig. 2a, Fig. 2b), the "
                    "Table I sweep, its sensitivity to K and to the sampling, and the convergence against "
                    "the margin on R2 (Fig. 3), and writes DIR/report.md with every figure and table beside "
                    "the paper's values. Sweeps are stored under DIR/sweeps/ and resume when rerun.",
    )
    paper.add_argument("--out", type=Path, default=None, metavar="DIR",
                       help="output directory (default ./paper-study, announced before anything is written)")
    paper.add_argument("--instances", type=_positive_int, default=1000, metavar="N", help="games per sweep (default 1000)")
    paper.add_argument("--iterations", "-k", type=_positive_int, default=10, metavar="K",
                       help="iterations for the example and the sweeps (default 10)")
    paper.add_argument("--workers", type=_positive_int, default=None, metavar="W", help="local worker processes")
    paper.add_argument("--no-progress", action="store_true", help="no progress bars")
    paper.set_defaults(handler=_paper)

    info = sub.add_parser(
        "information", help="what the newest measurement is worth: value brackets under each information pattern",
        description="For two-player zero-sum games, runs the best-response dynamics with both players in "
                    "predictor form (u_t uses y up to t-1, the paper's class), both in filter form (u_t uses y_t "
                    "too), and one of each, each to a certified value bracket, and reports what each player gains "
                    "from acting on its newest measurement. Default games: paper and pursuit-evasion.",
    )
    _add_study_sources(info)
    _add_full_order(info)
    info.add_argument("--iterations", "-k", type=_positive_int, default=40, metavar="K",
                      help="largest number of iterations per pattern (default 40)")
    _add_tolerance(info, 1e-9, "stop each run once its gap is at most EPS times the largest |cost|")
    info.add_argument("--out", type=Path, default=None, metavar="DIR",
                      help="write DIR/information.json and DIR/information.png/.pdf")
    info.set_defaults(handler=_information_study)

    hz = sub.add_parser(
        "horizon", help="the value of finite-horizon games against the horizon T, and the stationary limit",
        description="For two-player zero-sum games, brackets the value of the T-stage game (expected total "
                    "cost, prior and terminal weight included) for a range of horizons and compares the value "
                    "per stage with the stationary game's average cost. Default games: paper and pursuit-evasion.",
    )
    _add_study_sources(hz)
    _add_full_order(hz)
    hz.add_argument("--horizons", type=_orders, default=[1, 2, 5, 10, 20, 50, 100, 200, 500], metavar="T1,T2,...",
                    help="horizons to bracket (default 1,2,5,10,20,50,100,200,500)")
    hz.add_argument("--iterations", "-k", type=_positive_int, default=20, metavar="K",
                    help="largest number of iterations per horizon (default 20)")
    _add_tolerance(hz, 1e-7, "stop each run once its gap is at most EPS times the largest |cost| (the same "
                             "relative accuracy per stage; with --absolute-tol: a gap per stage of at most EPS)")
    hz.add_argument("--out", type=Path, default=None, metavar="DIR", help="write DIR/horizons.json and the figure")
    hz.set_defaults(handler=_horizon_study)

    th = sub.add_parser(
        "threshold", help="how negative R2 must be for the first K iterations of a zero-sum game to be bounded",
        description="Finds the least scale s such that R2 -> s R2 keeps every best response of the first K "
                    "iterations bounded (the paper's condition R2 + B'PB < 0, Section III-B), by bracketing and "
                    "bisection; both ends of the bracket are checked by running the dynamics. The threshold "
                    "tightens with K: give the K you intend to run.",
    )
    _add_game_source(th)
    th.add_argument("--iterations", "-k", type=_positive_int, default=10, metavar="K",
                    help="iterations that must stay bounded (default 10)")
    th.add_argument("--tol", "--rtol", dest="rtol", type=_positive_float, default=1e-3, metavar="EPS",
                    help="relative width of the bracket on s (default 1e-3; the search also ends when the bracket "
                         "is two adjacent floating-point numbers); --rtol is the former name")
    th.add_argument("--first", default=None, metavar="PLAYER",
                    help="who responds first in each round, as in `run --first` (default: the game's first player)")
    th.add_argument("--horizon", type=_horizon, default=None, metavar="T",
                    help="a finite horizon of T stages, as in `run --horizon`")
    _add_information(th)
    _add_full_order(th)
    th.add_argument("--out", type=Path, default=None, metavar="DIR", help="write DIR/threshold.json")
    th.set_defaults(handler=_threshold)

    eq = sub.add_parser(
        "equilibria", help="every Nash equilibrium the starts find, repelling ones included, each certified",
        description="Solves the equilibrium conditions (every strategy equal to its best response, compared by "
                    "frequency responses) by a Newton-type method from several starts: plain best-response "
                    "dynamics from zero in each order of play, the certainty-equivalent profiles of the "
                    "perfect-information feedback Nash equilibria, random stable profiles and a saved profile "
                    "(--from). Lists only equilibria whose exact NashConv is at most --tol times the largest "
                    "|cost|, and says for each which start found it and whether plain best-response dynamics "
                    "from that start converge to it. Exit 1 when none is found.",
    )
    _add_game_source(eq, saved="a result.json (or reduce.json, simulation.json) whose profile is a further start")
    eq.add_argument("--starts", type=_nonnegative_int, default=8, metavar="N", help="random starts (default 8)")
    eq.add_argument("--seed", type=_nonnegative_int, default=0, metavar="S", help="seed of the random starts")
    eq.add_argument("--max-order", type=_nonnegative_int, default=None, metavar="R",
                    help="bound the strategies' orders (default: kept to round-off)")
    eq.add_argument("--tol", type=_nonnegative_float, default=1e-10, metavar="EPS",
                    help="certify an equilibrium when its NashConv is at most EPS times the largest |cost| "
                         "(default 1e-10)")
    _add_information(eq)
    eq.add_argument("--out", type=Path, default=None, metavar="DIR",
                    help="write DIR/equilibria.json and DIR/equilibria.png/.pdf")
    eq.set_defaults(handler=_equilibria)

    example = sub.add_parser(
        "example", help="print a built-in example as a TOML game file",
        description="Print a built-in game as TOML, a template for your own game files. "
                    "Without NAME, list the examples.",
    )
    example.add_argument("name", nargs="?", choices=list(EXAMPLES), metavar="NAME",
                         help=f"one of: {_EXAMPLE_HELP}")
    example.set_defaults(handler=_example)

    show = sub.add_parser(
        "show", help="summarise a saved file: game, players, status, final costs, NashConv, orders, provenance",
        description="Summarise any file beliefgames saves (result.json of run, reduce.json, simulation.json, "
                    "equilibria.json): which command and version wrote it and when, the game and its players, "
                    "and the outcome (a run's status, rounds, final costs, NashConv and value bracket; a "
                    "reduction's NashConv by order; a simulation's average costs; the equilibria's costs). "
                    "The file is checked as `--from FILE` checks it.",
    )
    show.add_argument("file", type=Path, metavar="FILE", help="a saved result file")
    show.add_argument("--json", action="store_true", help="print the summary as JSON instead of text")
    show.set_defaults(handler=_show)
    return parser


_HEADER = f"{'k':>3} {'order_min':>9} {'order_max':>9} {'cost_min':>18} {'cost_max':>18} {'gap':>11} {'seconds':>8}"


def _row(it):
    return (f"{it.k:>3} {it.order_min:>9} {it.order_max:>9} {it.cost_min:>18.12g} "
            f"{it.cost_max:>18.12g} {it.gap:>11.3e} {it.seconds:>8.3f}")


def _step_header(game):
    costs = " ".join(f"{'J_' + name:>14}" for name in game.names)
    return f"{'k':>3} {'player':>8} {'orders':>16} {costs} {'improvement':>12} {'seconds':>8}"


def _step_row(step):
    orders = "/".join(str(step.orders[name]) for name in step.orders)
    costs = " ".join(f"{'unstable':>14}" if step.costs is None else f"{step.costs[name]:>14.9g}" for name in step.orders)
    gain = "n/a" if step.improvement is None else f"{step.improvement:.3e}"
    return f"{step.k:>3} {step.player:>8} {orders:>16} {costs} {gain:>12} {step.seconds:>8.3f}"


def _printer(game, quiet):
    """callback(step) printing the zero-sum iterations or the steps of a general game as they finish."""
    pending = []

    def show(step):
        if quiet:
            return
        if not game.zero_sum:
            print(_step_row(step), flush=True)
            return
        pending.append(step)
        if len(pending) == 2:
            from .dynamics import Iteration

            print(_row(Iteration.from_steps(game, pending)), flush=True)
            pending.clear()

    return show


def _run(args):
    if args.plot and args.out is None:
        raise InvalidGameError("--plot draws into the output directory: give --out DIR")
    if args.saved is not None:
        return _run_saved(args)
    game = _game(args)
    if args.horizon is not None:
        game = game.replace(horizon=args.horizon)
    check_horizon(game)
    if game.horizon is not None and args.analyse:
        raise InvalidGameError("--analyse is for stationary games (Gramians of time-invariant belief models); "
                               f"this game has a horizon of {game.horizon} stages")
    if args.first is not None:
        game.check_player(args.first)
    tol, rtol = _tolerances(args)
    settings = dict(first=args.first, tol=tol, rtol=rtol, schedule=args.schedule, max_order=args.max_order,
                    information=args.information, compression=_compression(args))
    if args.analyse and not args.full_order:
        print("note: --analyse counts the eigenvalues of the full belief models, so the dynamics run at full order "
              "(the paper's algorithm, as with --full-order)")
    if settings["compression"] == "none" and args.max_order is None:
        _say_full_order_cost(game, args)
    _say_horizon_cost(game, args.iterations)
    if not args.quiet:
        print(_HEADER if game.zero_sum else _step_header(game), flush=True)
    done, stopping = [], threading.Event()
    show = _printer(game, args.quiet)

    def record(step):  # in the worker thread
        if stopping.is_set():  # the main thread has stopped: end the worker quietly
            raise KeyboardInterrupt
        done.append(step)
        show(step)

    interrupted, certificate = False, True
    try:
        result = _in_worker(lambda: best_response_dynamics(game, args.iterations, throw=False, callback=record,
                                                           stop_at_roundoff=not args.all_iterations, **settings))
    except KeyboardInterrupt as exc:  # at once, also during a long step: keep the steps that finished
        stopping.set()
        interrupted = exc
        result = interrupted_result(game, tuple(done), **settings)
    try:
        _summarise(result)
        result.nash_conv  # noqa: B018 - the final certificate, kept by the result for result.json
        extra, analysis = _perfect_information(result), None
        if args.analyse and args.out is not None and not interrupted:
            analysis = analyse_dynamics(result)
    except KeyboardInterrupt as exc:  # the iterations are finished: write them without what was cut short
        interrupted, certificate, extra = interrupted or exc, False, {}
    if args.out is not None:
        if args.analyse and analysis is None:
            extra.update(analysis=None, analysis_skipped="interrupted before the belief analysis finished")
        data = {**run_record(result, analysis=analysis, models=not args.no_models), **extra}
        if not certificate and data["nash_conv"] is None:
            data["nash_conv_reason"] = "not computed: the command was stopped"
        _write_final(args.out / "result.json", "run", data, args)
        print(f"wrote {args.out / 'result.json'}")
        if args.plot and not interrupted:
            _plot_run(data, analysis, args.out)
    if result.failure is not None:
        hint = _threshold_hint(game, result.failure, args) if isinstance(result.failure, UnboundedGameError) else None
        print(f"beliefgames: error: {result.failure}" + (f"; {hint}" if hint else ""), file=sys.stderr)
        return EXIT_FAILED
    if interrupted:
        print(f"beliefgames: interrupted ({_signal_name(interrupted)}); the finished iterations are kept",
              file=sys.stderr)
        return _exit_code(interrupted)
    return 0


def _say_full_order_cost(game, args):
    """Before a full-order run: say when it would be refused (ORDER_LIMIT, memory) or take long."""
    rounds = MAX_ROUNDS if args.iterations is None else args.iterations
    plan = full_order_plan(game, rounds, first=args.first, schedule=args.schedule)
    avoid = "the default (belief states kept to round-off) or --max-order R keeps the orders small"
    upto = "" if args.iterations is not None else f" (if it has not converged earlier; at most {MAX_ROUNDS} rounds)"
    if plan.refused is not None:
        k, player, why = plan.refused
        print(f"note: at full order the run stops in round {k}{upto}: the best response of {_quoted(player)} would "
              f"have {why}; {avoid}")
    elif plan.seconds > _LONG_RUN_SECONDS:
        largest = max(size for _, _, size in plan.orders)
        print(f"note: at full order this run takes roughly {plan.seconds / 60:.0f} min{upto} (orders up to "
              f"{largest}); {avoid}")


#: A full-order run estimated to take longer than this is announced (seconds).
_LONG_RUN_SECONDS = 60.0


def _say_horizon_cost(game, rounds):
    """Before a finite-horizon run: say when it takes long (a round is one best response per player over
    the T stages, :func:`~beliefgames.evaluation.horizon_seconds`); the memory was checked already."""
    per_round = horizon_seconds(game, len(game.names))
    if per_round * (rounds or 1) > _LONG_RUN_SECONDS:
        total = "" if rounds is None else f", about {per_round * rounds / 60:.0f} min for {rounds} round(s)"
        print(f"note: a horizon of {game.horizon} stages takes roughly {per_round:.0f} s per round{total}; a "
              "shorter horizon, or the stationary game, is faster")


def _quoted(name):
    return repr(str(name))


def _in_worker(work):
    """``work()`` in a daemon thread while this (the main) thread waits, so that a stop signal is handled
    at once, even during a long Riccati solve (numpy releases the interpreter while it computes).  A
    stop leaves the worker to end with the process; its result is then not waited for."""
    box = {}

    def target():
        try:
            box["value"] = work()
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread as it is
            box["error"] = exc

    thread = threading.Thread(target=target, name="beliefgames-worker", daemon=True)
    _WORKERS.append(thread)
    thread.start()
    while thread.is_alive():
        thread.join(0.05)
    if "error" in box:
        raise box["error"]
    return box["value"]


#: Worker threads of this process (see _in_worker); one still computing when the command ends was
#: stopped by a signal, and the process then ends at once (_end).
_WORKERS = []

_DEFERRED = {"active": False, "pending": None}


@contextmanager
def _signals_deferred():
    """Stop signals that arrive inside wait until the block has finished (a short, final write), and
    are raised (:class:`Stopped`) when it ends.  Blocks may nest: the outermost one raises."""
    outer = _DEFERRED["active"]
    if not outer:
        _DEFERRED["active"], _DEFERRED["pending"] = True, None
    try:
        yield
    finally:
        if not outer:
            _DEFERRED["active"] = False
    if not outer:
        pending, _DEFERRED["pending"] = _DEFERRED["pending"], None
        if pending is not None:
            raise Stopped(pending)


def _write_final(path, kind, record, args):
    """Write a command's result file (:func:`beliefgames.results.save`, with its provenance) after its long
    work, with stop signals deferred until the file is complete (:func:`_signals_deferred`): the write takes
    a moment, and a signal then ends the command as usual (exit 128 + signal) with the finished work on
    disk, never "finished but nothing written"."""
    with _signals_deferred():
        save(path, kind, record, command=args.command_line)


def _run_saved(args):
    """`run --from RESULT.json --analyse/--plot --out DIR`: analyse or plot a saved run again."""
    _refuse_with_from(args, _RUN_ONLY, "the saved run's settings are kept; run the game itself to change them")
    if not (args.analyse or args.plot) or args.out is None:
        raise InvalidGameError("run --from RESULT.json analyses (--analyse) or plots (--plot) a saved run again: "
                               "give one or both, and --out DIR")
    saved = load_result(args.saved)
    saved.require_run("analyse or plot")
    if not saved.data["steps"]:
        raise InvalidGameError(f"{args.saved}: the saved run has no completed step to analyse or plot")
    _note_failed(saved)
    data, analysis = saved.data, None
    if args.analyse:
        analysis = analyse_dynamics(saved)
        attach_analysis(data, analysis)
        _write_final(args.out / "result.json", "run", without_provenance(data), args)
        print(f"wrote {args.out / 'result.json'} (the saved run with the belief analysis)")
    if args.plot:
        _plot_run(data, analysis, args.out)
    return 0


def _plot_run(data, analysis, out):
    from .plotting import plot_cholesky, plot_dynamics, plot_spectra, save

    paths, skipped = save(plot_dynamics(data), out, "dynamics"), ""
    if analysis:
        paths += save(plot_spectra(analysis), out, "spectra")
        stable = [name for name in data["players"] if any(
            name in part and part[name].cholesky is not None for part in analysis)]
        if stable:  # the first player with a Schur-stable model (pursuit-evasion: the evader)
            paths += save(plot_cholesky(analysis, stable[0]), out, "cholesky")
        else:
            skipped = "; no cholesky figure: no player has a Schur-stable belief model"
    else:
        skipped = " (--analyse adds the spectra and Cholesky figures)"
    print("wrote " + ", ".join(str(p) for p in paths if p.suffix == ".png") + " (and .pdf)" + skipped)


def _tolerances(args):
    """(tol, rtol) of `run`: --tol is relative unless --absolute-tol; without -k a relative DEFAULT_RTOL."""
    if args.tol is None:
        if args.absolute_tol:
            raise InvalidGameError("--absolute-tol needs --tol EPS")
        return None, (DEFAULT_RTOL if args.iterations is None else None)
    return (args.tol, None) if args.absolute_tol else (None, args.tol)


def _perfect_information(result):
    """Print the perfect-information value(s) and the price of partial information; returns what result.json
    holds of them."""
    from .perfect_information import price_of_partial_information

    found = price_of_partial_information(result)
    game, exc = result.game, found.error
    if exc is not None:
        what = f"no saddle point ({exc.condition})" if game.zero_sum else f"no feedback Nash equilibrium found ({exc})"
        print(f"perfect-information game: {what}")
    elif not game.zero_sum:
        line = "perfect-information (feedback Nash) costs " + ", ".join(f"{k} {v:.9g}" for k, v in found.values.items())
        if found.price is not None:
            line += "; price of partial information " + ", ".join(f"{k} {v:.6g}" for k, v in found.price.items())
        print(line)
    else:
        line = f"perfect-information value {found.value:.12g}" + ("" if game.horizon is None else
                                                                   " (total over the horizon)")
        if found.price is not None:
            line += f"; price of partial information in [{found.price[0]:.6g}, {found.price[1]:.6g}]"
        print(line)
    return found.to_dict()


def _summarise(result):
    game = result.game
    if game.zero_sum:
        bracket = result.value_bracket
        if bracket is not None:
            low, high = bracket
            crossed = ": negative, the bounds meet to round-off" if high < low else ""
            print(f"value bracket after {len(result.iterations)} iteration(s): [{low:.12g}, {high:.12g}] "
                  f"(width {high - low:.3e}{crossed})")
            if game.horizon is not None:
                T = game.horizon
                print(f"horizon {T}: total costs; per stage [{low / T:.12g}, {high / T:.12g}]")
    elif result.steps and result.status != "failed":
        nc = result.nash_conv
        if nc is None:
            print(f"final profile: no certificate ({result.known_certificate()[1]})")
        else:
            gains = ", ".join(f"{k} {v:.3e}" for k, v in nc.improvements.items()) if nc.costs else "unstable"
            total = "n/a" if nc.total is None else f"{nc.total:.3e}"
            print(f"final profile after {result.rounds} round(s): NashConv {total} (gains from deviating alone: "
                  f"{gains})")
    why = {"round-off": " (the certificate reached round-off; --all-iterations runs every iteration)",
           "tol": " (the certificate met its tolerance)"}.get(result.stopped_by, "")
    print(f"status: {result.status}{why}")


def _reduce(args):
    from .reduction import order_study

    game, profile, information, rounds = _profile(args)
    rows = _in_worker(lambda: order_study(game, profile, args.orders, information=information or "predictor"))
    full = "/".join(str(s.order) for s in profile.values())
    costs = evaluate(game, profile).costs
    if game.zero_sum:
        first, second = game.names
        value = costs[first]
        print(f"pair of iteration {rounds}: orders {profile[first].order} and {profile[second].order}, "
              f"value about {value:.10g}")
        print(f"{'order':>5} {'min':>4} {'max':>4} {'exploitability':>15} {'relative':>10} {'bound min':>10} "
              f"{'bound max':>10}")
    else:
        value = max((abs(c) for c in costs.values()), default=1.0) if costs is not None else 1.0
        print(f"profile after {rounds} round(s): orders {full}; relative to the largest |cost| {value:.6g}")
        print(f"{'order':>5} {'orders':>16} {'NashConv':>15} {'relative':>10} {'largest bound':>14}")
    for r in rows:
        nc = r.nash_conv
        if game.zero_sum:
            ex = r.exploitability
            cells = (f"{ex.total:>15.4e} {ex.total / abs(value):>10.2e}" if ex is not None else f"{'unbounded':>15} {'':>10}")
            print(f"{r.order:>5} {r.order_min:>4} {r.order_max:>4} {cells} {r.error_bound_min:>10.2e} "
                  f"{r.error_bound_max:>10.2e}")
        else:
            total = None if nc is None else nc.total
            cells = (f"{total:>15.4e} {total / abs(value):>10.2e}" if total is not None
                     else f"{'unbounded' if nc is None else 'unstable':>15} {'':>10}")
            orders = "/".join(str(o) for o in r.orders.values())
            print(f"{r.order:>5} {orders:>16} {cells} {max(r.error_bounds.values()):>14.2e}")
    if any(r.nash_conv is None for r in rows):
        print("unbounded: a best response against the reduced strategies drives its cost to minus infinity "
              "(reason in reduce.json)")
    if args.out is not None:
        with _signals_deferred():
            save_reduce(args.out / "reduce.json", game, profile, rows, rounds, value, command=args.command_line)
        from .plotting import figure_reduce

        figure_reduce(rows, value, game, profile, rounds, args.out)
        print(f"wrote {args.out / 'reduce.json'} and {args.out / 'reduce.png'}")
    return 0


def _simulate(args):
    from .plotting import figure_positions, figure_simulation
    from .simulation import absolute_positions, beliefs, relative_start, simulate

    game, profile, _, rounds = _profile(args)
    positions = args.positions or args.example in PLANAR_POSITIONS
    if positions and (game.n != 4 or not game.zero_sum):
        raise InvalidGameError("--positions needs a two-player zero-sum game with state [px, py, vx, vy] (n = 4)")
    x0_mean = game.x0_mean
    if positions and not np.any(x0_mean):
        x0_mean = relative_start(args.pursuer_start, args.evader_start)
    sim = _in_worker(lambda: simulate(game, profile, steps=args.steps, runs=args.runs, seed=args.seed,
                                      x0_mean=x0_mean))
    believed = {name: beliefs(s, sim.xi[name], game.X0) if s.model is not None else None for name, s in profile.items()}
    labels = ["px", "py", "vx", "vy"] if positions else None
    extra = {"iterations": rounds}
    if positions:
        extra.update(pursuer_start=list(args.pursuer_start), evader_start=list(args.evader_start),
                     noise_assigned_to="evader")
    _write_final(args.out / "simulation.json", "simulate", simulation_record(sim, extra=extra), args)  # before the figures: a figure never costs the simulation
    figure_simulation(sim, believed, args.out, labels)
    if positions:
        first, second = game.names
        abs_pos = absolute_positions(game, sim, args.pursuer_start)
        figure_positions(abs_pos, believed[first], believed[second], args.out)
    for name in (game.names[:1] if game.zero_sum else game.names):
        lo, hi = sim.ci95s[name]
        exact = sim.analytic_costs
        analytic = "unstable closed loop" if exact is None else f"{exact[name]:.6g}"
        who = "" if game.zero_sum else f" of player {name!r}"
        print(f"average cost{who} over {args.runs} runs of {args.steps} steps (after {sim.burn_in}): "
              f"{sim.average_costs[name]:.6g}, 95% CI [{lo:.6g}, {hi:.6g}]; analytic {analytic}")
    print(f"wrote {args.out / 'simulation.json'} and figures in {args.out}")
    return 0


def _sweep(args):
    from .paper.experiments import SweepSettings, run_sweep, table1
    from .paper.report import render_table1, table1_rows

    settings = SweepSettings(instances=args.instances, iterations=args.iterations, seed=args.seed,
                             n=args.n, m1=args.m1, m2=args.m2, p1=args.p1, p2=args.p2,
                             r2_margin=args.margin, chunk_size=args.chunk_size)
    store_path = args.out / "store.sqlite"
    try:
        store = run_sweep(settings, store_path, workers=args.workers, scheduler=args.scheduler,
                          progress=not args.no_progress)
    except KeyboardInterrupt as exc:
        from .paper.experiments import SweepStore

        kept = len(SweepStore(store_path, settings).done())
        print(f"beliefgames: interrupted: {kept} of {settings.instances} games are stored in {store_path}; "
              "run the same command to resume", file=sys.stderr)
        return _exit_code(exc)
    table = table1(store.records(), settings)
    _write_final(args.out / "table1.json", "sweep", table, args)
    print("\n".join(render_table1(table1_rows(table), markdown=False)))
    print(f"instances: {table['instances']} ({', '.join(f'{k} {v}' for k, v in sorted(table['status'].items()))}); "
          f"gap below {settings.convergence_tol:g} (relative) within K: {table['converged']}")
    print(f"compute time {store.seconds():.2f} s (sum over tasks); wrote {args.out / 'table1.json'}")
    store.close()
    return 0


def _paper(args):
    from .paper.report import run_paper_study

    out = _output_dir(args)
    print(f"writing the study to {out.resolve()}" + ("" if args.out is not None else " (choose with --out DIR)"))
    try:
        path = run_paper_study(out, instances=args.instances, iterations=args.iterations,
                               workers=args.workers, progress=not args.no_progress)
    except KeyboardInterrupt as exc:
        print(f"beliefgames: interrupted; finished sweeps are kept under {out / 'sweeps'}: "
              "run the same command to resume", file=sys.stderr)
        return _exit_code(exc)
    print(f"wrote {path}")
    return 0


def _study_sources(args):
    """(name, game) for the files and examples given; by default the paper's example and pursuit-evasion."""
    sources = [(str(path), load_game(path)) for path in args.game_file]
    sources += [(name, EXAMPLES[name]()) for name in (args.example or [])]
    return sources or [(name, EXAMPLES[name]()) for name in ("paper", "pursuit-evasion")]


def _each_study(sources, study_of, show):
    """Run ``study_of(name, game)`` for each source and ``show`` it; a stop signal ends the loop and
    returns the finished studies with the interrupt, so that they are still written."""
    studies = []
    try:
        for name, game in sources:
            study = _in_worker(lambda: study_of(name, game))  # a stop is handled at once, also inside a solve
            studies.append(study)
            show(name, game, study)
    except KeyboardInterrupt as exc:
        return studies, exc
    return studies, None


def _study_exit(stopped, studies):
    if stopped is None:
        return 0
    print(f"beliefgames: interrupted ({_signal_name(stopped)}); {len(studies)} finished stud"
          f"{'y is' if len(studies) == 1 else 'ies are'} kept", file=sys.stderr)
    return _exit_code(stopped)


def _information_study(args):
    from .paper.studies import PATTERNS, check_information_study, figure_information, information_study

    def show(name, game, study):
        first, second = game.names
        print(f"{name}: value brackets by information pattern ({first} / {second})")
        for label, (low, high) in study.brackets.items():
            a, b = PATTERNS[label]
            print(f"  {a:>9} / {b:<9} [{low:.10f}, {high:.10f}]  ({study.iterations[label]} iterations, "
                  f"{study.status[label]})")
        for what, (lo, hi) in study.gains.items():
            print(f"  gain of the newest measurement, {what}: {lo:.6g} to {hi:.6g}")

    sources = _study_sources(args)
    for _, game in sources:  # every refusal before the first study runs
        check_information_study(game)
    studies, stopped = _each_study(sources, lambda name, game: information_study(
        game, name, iterations=args.iterations, **_study_tolerance(args), compression=_compression(args)), show)
    if args.out is not None and studies:
        _write_final(args.out / "information.json", "information", {"studies": [s.to_dict() for s in studies]}, args)
        figure_information(studies, args.out)
        print(f"wrote {args.out / 'information.json'} and {args.out / 'information.png'}")
    return _study_exit(stopped, studies)


def _horizon_study(args):
    from .paper.studies import check_horizon_study, figure_horizons, horizon_study

    sources = _study_sources(args)
    for _, game in sources:  # every refusal before the first study runs
        check_horizon_study(game, args.horizons, args.iterations)

    def show(name, game, study):
        lo, hi = study.stationary
        print(f"{name}: stationary value (average cost per stage) in [{lo:.10f}, {hi:.10f}]")
        print(f"  {'T':>6} {'value bracket (total)':>38} {'per stage':>14} {'minus stationary':>17} {'k':>3} "
              f"{'seconds':>8}")
        for T, (a, b), mid, gap, k, sec in zip(study.horizons, study.brackets, study.value_per_stage,
                                               study.difference_from_stationary, study.iterations, study.seconds):
            print(f"  {T:>6} [{a:>17.10g}, {b:>17.10g}] {mid:>14.9f} {gap:>17.3e} {k:>3} {sec:>8.2f}")

    studies, stopped = _each_study(sources, lambda name, game: horizon_study(
        game, name, args.horizons, iterations=args.iterations, **_study_tolerance(args),
        compression=_compression(args)), show)
    if args.out is not None and studies:
        _write_final(args.out / "horizons.json", "horizon", {"studies": [s.to_dict() for s in studies]}, args)
        figure_horizons(studies, args.out)
        print(f"wrote {args.out / 'horizons.json'} and {args.out / 'horizons.png'}")
    return _study_exit(stopped, studies)


def _equilibria(args):
    from .equilibrium_search import equilibria, figure_equilibria
    from .perfect_information import feedback_nash_equilibria

    game = EXAMPLES[args.example]() if args.example else (load_game(args.game_file) if args.game_file else None)
    profiles = []
    if args.saved is not None:
        saved = load_result(args.saved)
        game = game or saved.game
        profiles.append(saved.profile)
    if game is None:
        raise InvalidGameError("give a game file, --example NAME, or --from RESULT.json")
    found = equilibria(game, starts=args.starts, seed=args.seed, max_order=args.max_order,
                       information=args.information, tol=args.tol, profiles=profiles)
    try:
        perfect = feedback_nash_equilibria(game, seed=args.seed) if game.horizon is None else []
    except SolverError:
        perfect = []
    tried = (f"{len(game.names)} dynamics start(s), {len(perfect)} perfect-information start(s), {args.starts} "
             f"random start(s){', the saved profile' if profiles else ''}")
    if not found:
        print(f"beliefgames: error: no equilibrium certified to --tol {args.tol:g} from {tried}", file=sys.stderr)
        return EXIT_FAILED
    print(f"{len(found)} equilibri{'um' if len(found) == 1 else 'a'} certified (from {tried}):")
    for k, e in enumerate(found, 1):
        costs = ", ".join(f"{_quoted(name)} {c:.10g}" for name, c in e.costs.items())
        orders = "/".join(str(o) for o in e.orders.values())
        reach = {True: "attracting", False: "not reached by the dynamics from its start", None: ""}[e.attracting]
        print(f"  #{k}: costs {costs}; NashConv {e.nash_conv.total:.2e}; orders {orders}; found by {e.start} "
              f"({e.method}, {e.iterations} refinement(s)){'; ' + reach if reach else ''}")
    if perfect:
        print(f"perfect information: {len(perfect)} feedback Nash equilibri{'um' if len(perfect) == 1 else 'a'}: " +
              "; ".join(", ".join(f"{_quoted(n)} {c:.10g}" for n, c in p.costs.items()) for p in perfect))
    if args.out is not None:
        settings = {"information": args.information, "tol": args.tol, "starts": args.starts, "seed": args.seed,
                    "max_order": args.max_order}
        with _signals_deferred():
            save_equilibria(args.out / "equilibria.json", game, found, perfect, settings, command=args.command_line)
        figure_equilibria(found, game, args.out, perfect)
        print(f"wrote {args.out / 'equilibria.json'} and {args.out / 'equilibria.png'}")
    return 0


def _threshold(args):
    from .paper.studies import boundedness_threshold

    game = _game(args)
    found = _in_worker(lambda: boundedness_threshold(game, args.iterations, rtol=args.rtol, first=args.first,
                                                     information=args.information, horizon=args.horizon,
                                                     compression=_compression(args)))
    R2 = np.array2string(found.R2, precision=6, separator=", ")
    print(f"the first {args.iterations} iteration(s) are bounded for R2 scaled by s >= {found.scale:.6g}: R2 = {R2}")
    if found.unbounded_scale is not None:
        f = found.failure
        print(f"at s = {found.unbounded_scale:.6g} the best response of player {f.player!r} in iteration "
              f"{f.iteration} is unbounded")
    if args.out is not None:
        _write_final(args.out / "threshold.json", "threshold", found.to_dict(), args)
        print(f"wrote {args.out / 'threshold.json'}")
    return 0


def _threshold_hint(game, failure, args):
    """For an unbounded zero-sum run: how far R2 is from bounding the iterations up to the failing one
    (with the run's own first player and information pattern; the game carries its horizon)."""
    from .game import LQGame
    from .paper.studies import boundedness_threshold

    if not isinstance(game, LQGame) or failure.iteration is None:
        return None
    same = {"rtol": 1e-2, "first": args.first, "information": args.information, "compression": _compression(args)}
    try:
        first = boundedness_threshold(game, 1, **same)
        upto = first if failure.iteration == 1 else boundedness_threshold(game, failure.iteration, **same)
    except BeliefGamesError:
        return None
    if failure.iteration == 1:
        what = f"by at least {first.scale:.3g} for the first iteration to be bounded"
    else:
        what = (f"by at least {first.scale:.3g} for the first iteration to be bounded and by {upto.scale:.3g} for "
                f"{failure.iteration} iterations")
    return (f"hint: R2 must be scaled (R2 -> s R2) {what}; `beliefgames threshold ... -k K` finds it for the K "
            "you need")


def _summary_line(function):
    return (function.__doc__ or "").strip().splitlines()[0].replace("``", "")


def _example(args):
    if args.name is None:
        for name, make in EXAMPLES.items():
            print(f"{name:16} {_summary_line(make)}")
        return 0
    game = EXAMPLES[args.name]()
    comment = f"beliefgames example '{args.name}': {_summary_line(EXAMPLES[args.name])}"
    sys.stdout.write(game_to_toml(game, comment=comment))
    return 0


def _show(args):
    info = summary(args.file)
    if args.json:
        print(json.dumps(info, indent=2, ensure_ascii=True))  # ASCII escapes: names from the file stay data
        return 0
    fmt = info["format_version"]
    written = (f"format {fmt}, written by beliefgames {_printable(info['version'])} on {_printable(info['created'])}"
               if fmt else "format 0 (written before saved files carried their provenance)")
    print(f"{_printable(info['path'])}: {FILE_NAMES[info['kind']]} of `beliefgames {info['kind']}`, {written}")
    if info.get("command"):
        print(f"  command: {_printable(info['command'])}")
    if "keys" in info:  # a study's file
        print(f"  holds: {', '.join(_printable(key) for key in info['keys'])}")
        return 0
    game = info["game"]
    players = ", ".join(_quoted(name) for name in game["players"])
    kind = "zero-sum" if game["zero_sum"] else "general-sum"
    horizon = "stationary" if game["horizon"] is None else f"horizon {game['horizon']} stages"
    print(f"  game: {game['n']} state(s), {len(game['players'])} players ({players}), {kind}, {horizon}")
    if info["kind"] == "run":
        print(f"  status: {_printable(info['status'])} after {info['rounds']} round(s)")
        if info["costs"]:
            print(f"  final costs: {_by_player(info['costs'])}")
        nc = info["nash_conv"]
        print(f"  NashConv: {nc:.3e}" if nc is not None else
              f"  NashConv: not known ({_printable(info.get('nash_conv_reason'))})")
        if info.get("value_bracket"):
            low, high = info["value_bracket"]
            print(f"  value bracket: [{low:.12g}, {high:.12g}]")
    elif info["kind"] == "reduce":
        rows = ", ".join(f"{order}: {'unbounded' if v is None else f'{v:.2e}'}" for order, v in info["orders"].items())
        print(f"  NashConv by order: {rows}")
    elif info["kind"] == "simulate":
        print(f"  {info['runs']} runs of {info['steps']} steps; average costs {_by_player(info['average_costs'])}")
    else:
        print(f"  {info['count']} certified equilibri{'um' if info['count'] == 1 else 'a'}")
        for k, (costs, nc) in enumerate(zip(info["costs"], info["nash_conv"]), 1):
            print(f"    #{k}: costs {_by_player(costs)}; NashConv {nc:.2e}")
    print(f"  saved profile orders: {_by_player(info['profile_orders'])}")
    return 0


def _by_player(values):
    """``{name: number}`` from a file as one line: names quoted, numbers to 10 digits (None as null)."""
    return ", ".join(f"{_quoted(k)} {v:.10g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else
                     f"{_quoted(k)} {_printable(v)}" for k, v in (values or {}).items())


def main(argv=None):
    """Entry point of the ``beliefgames`` command; returns the exit code.

    A command stopped by a signal while a worker thread is inside a long solve ends the process at
    once after its output is written and flushed (``os._exit``): a thread left inside LAPACK while the
    interpreter shuts down can crash it."""
    code = _main(argv)
    own_process = argv is None  # the console script or `python -m beliefgames.cli`: nothing runs after it
    if any(thread.is_alive() for thread in _WORKERS) or (own_process and _WORKERS and code >= 128):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def _main(argv):
    """The command, with stdout and stderr that never fail on the terminal's encoding
    (:func:`_tolerant_streams`)."""
    changed = _tolerant_streams()
    try:
        return _command(argv)
    finally:
        for stream in changed:
            try:
                stream.reconfigure(errors="strict")
            except (ValueError, OSError):  # closed meanwhile
                pass


def _tolerant_streams():
    """Make stdout and stderr write what their encoding cannot show as backslash escapes (a player
    named "é" on an ASCII terminal prints as "\\xe9") instead of raising UnicodeEncodeError; returns
    the streams changed, to restore."""
    changed = []
    for stream in (sys.stdout, sys.stderr):
        if getattr(stream, "errors", None) == "strict" and hasattr(stream, "reconfigure"):
            try:
                stream.reconfigure(errors="backslashreplace")
            except (ValueError, OSError):  # a closed or unusual stream: leave it
                continue
            changed.append(stream)
    return changed


def _printable(text):
    """``text`` (a message that may carry data from a file) for the terminal: every character that
    is not printable (ESC, BEL, a newline, U+202E, ...) as its ``repr`` escape, so one message stays
    one line and nothing in it reaches the terminal as a control sequence."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


def _error(exc):
    print(f"beliefgames: error: {_printable(exc)}", file=sys.stderr)


def _draws(args):
    """Whether the command draws figures (and so needs a usable MPLBACKEND)."""
    if args.command == "paper" or getattr(args, "plot", False):
        return True
    return args.command in ("reduce", "simulate", "information", "horizon", "equilibria") and \
        getattr(args, "out", None) is not None


def _check_environment(args):
    """The environment, before any work: BELIEFGAMES_BLAS_THREADS, and MPLBACKEND for a command that
    draws (figures go to files: Agg unless the user set a backend, which must then load)."""
    threads = threads_from_environment() if THREADS_ENV in os.environ else 1  # the command line opts in to one
    if threads:
        # Once for the whole command, not around every solve: a limit set and restored per call could change
        # OpenBLAS's threads while a worker thread stopped by a signal is still inside one of its kernels.
        # The processes the command starts (sweep workers) inherit the same count.
        threadpool_limits(limits=threads, user_api="blas")
        os.environ.update({THREADS_ENV: "0", "OPENBLAS_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads)})
    os.environ.setdefault("MPLBACKEND", "Agg")  # figures go to files: no window, no display needed
    if _draws(args):
        from .plotting import check_backend

        check_backend()


def _command(argv):
    parser = build_parser()
    args = parser.parse_args(argv)
    args.command_line = shlex.join(["beliefgames", *(sys.argv[1:] if argv is None else argv)])  # saved files say it
    previous = {}
    try:
        for signum in STOP_SIGNALS:
            previous[signum] = signal.signal(signum, _stop)
    except ValueError:  # not the main thread (an embedding application): leave its signals alone
        pass
    try:
        _check_environment(args)
        outputs = _OUTPUTS.get(args.command, ())
        _check_output(_output_dir(args), outputs if getattr(args, "plot", True) else outputs[:1])
        return args.handler(args)
    except (InvalidGameError, GameFileError, SweepStoreError, ResourceLimitError) as exc:  # refused before work
        _error(exc)
        return EXIT_USAGE
    except BeliefGamesError as exc:  # SolverError and anything else the library detects
        _error(exc)
        return EXIT_FAILED
    except KeyboardInterrupt as exc:
        print(f"beliefgames: interrupted ({_signal_name(exc)})", file=sys.stderr)
        return _exit_code(exc)
    except BrokenPipeError:  # e.g. "beliefgames example paper | head": stop quietly, like other tools
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        _error(exc)
        return EXIT_USAGE
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


#: `paper` writes here without --out (announced before anything is written).
_PAPER_OUT = Path("paper-study")

#: What each command writes into its output directory (files, and directories ending in "/"), checked
#: before any computation with the directory itself (_check_output); `run` without --plot writes the first.
_OUTPUTS = {
    "run": ("result.json", "dynamics.png", "dynamics.pdf", "spectra.png", "spectra.pdf", "cholesky.png",
            "cholesky.pdf"),
    "reduce": ("reduce.json", "reduce.png", "reduce.pdf"),
    "simulate": ("simulation.json", "simulation_states.png", "simulation_states.pdf", "simulation_positions.png",
                 "simulation_positions.pdf"),
    "sweep": ("store.sqlite", "table1.json"),
    "paper": ("report.md", "paper_example.json", "sweeps/"),
    "information": ("information.json", "information.png", "information.pdf"),
    "horizon": ("horizons.json", "horizons.png", "horizons.pdf"),
    "threshold": ("threshold.json",),
    "equilibria": ("equilibria.json", "equilibria.png", "equilibria.pdf"),
}


def _output_dir(args):
    """The command's output directory: --out, or for `paper` its default; None when nothing is written."""
    out = getattr(args, "out", None)
    return _PAPER_OUT if out is None and args.command == "paper" else out


def _check_output(out, outputs=()):
    """Check an output directory before any computation: it is a directory (created if missing)
    in which this process may create files, and no name the command writes (``outputs``) is taken by
    something it cannot replace (a directory where a file goes, a file where a directory goes)."""
    if out is None:
        return
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InvalidGameError(f"--out {out}: exists and is not a directory; give a directory for the outputs")
    existing = out  # the directory is created at the first write; here only whether it can be
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise InvalidGameError(f"--out {out}: {existing} is not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InvalidGameError(f"--out {out}: {existing} is not writable")
    for name in outputs:
        path = out / name
        if name.endswith("/") and (path.is_symlink() or (path.exists() and not path.is_dir())):
            raise InvalidGameError(f"--out {out}: {path} must be a directory (the command writes into it), and it "
                                   "is a file or a symbolic link; remove it or give another directory")
        if not name.endswith("/") and path.is_dir() and not path.is_symlink():
            raise InvalidGameError(f"--out {out}: {path} is a directory, where the command writes a file; remove it "
                                   "or give another directory")
        if path.exists() and not os.access(path.parent, os.W_OK | os.X_OK):
            raise InvalidGameError(f"--out {out}: {path.parent} is not writable")


if __name__ == "__main__":
    sys.exit(main())
