"""Best-response dynamics: the paper's algorithm with certified value brackets (DESIGN §4)."""

from __future__ import annotations

import time
from dataclasses import dataclass

from .best_response import best_response
from .errors import InvalidGameError, SolverError
from .linalg import with_blas_threads
from .strategy import LinearStrategy

__all__ = ["Iteration", "DynamicsResult", "best_response_dynamics"]


@dataclass(frozen=True, eq=False)
class Iteration:
    """One iteration of best-response dynamics.

    Attributes
    ----------
    k : int
        Iteration number, from 1.
    order_min, order_max : int
        Orders of the minimiser's and the maximiser's strategies of this iteration.
    cost_min : float
        The minimiser's best-response value (paper J_k^{1*}); with ``first="min"``
        ``J(s_min_k, s_max_{k-1})``, with ``first="max"`` ``J(s_min_k, s_max_k)``.
    cost_max : float
        The maximiser's best-response value (paper J_k^{2*}); with ``first="min"``
        ``J(s_min_k, s_max_k)``, with ``first="max"`` ``J(s_min_{k-1}, s_max_k)``.
    gap : float
        ``cost_max - cost_min``: the exploitability of the pair the two best responses
        answered.  ``cost_min <= lower value <= upper value <= cost_max``.
    seconds : float
        Wall-clock time of the iteration's two best responses (and reductions).
    strategy_min, strategy_max : LinearStrategy
        The strategies played: the best responses, or with ``max_order`` their reductions.
    best_response_min, best_response_max : LinearStrategy
        The full-order best responses (with their belief models) whose values are
        cost_min and cost_max; the same objects as the strategies when nothing is reduced.
    error_bound_min, error_bound_max : float or None
        A-priori balanced-truncation bounds of the reductions (None when not reduced).
    """

    k: int
    order_min: int
    order_max: int
    cost_min: float
    cost_max: float
    gap: float
    seconds: float
    strategy_min: LinearStrategy
    strategy_max: LinearStrategy
    best_response_min: LinearStrategy = None
    best_response_max: LinearStrategy = None
    error_bound_min: float | None = None
    error_bound_max: float | None = None

    def to_dict(self):
        out = {"k": self.k, "order_min": self.order_min, "order_max": self.order_max,
               "cost_min": self.cost_min, "cost_max": self.cost_max, "gap": self.gap,
               "seconds": self.seconds}
        if self.error_bound_min is not None or self.error_bound_max is not None:
            out.update(error_bound_min=self.error_bound_min, error_bound_max=self.error_bound_max,
                       best_response_order_min=self.best_response_min.order,
                       best_response_order_max=self.best_response_max.order)
        return out


@dataclass(frozen=True, eq=False)
class DynamicsResult:
    """Result of :func:`best_response_dynamics`.

    Attributes
    ----------
    game : LQGame
    first : {"min", "max"}
    iterations : tuple of Iteration
        The completed iterations (all of them, also when a later one failed).
    status : {"completed", "converged", "failed"}
        ``"converged"`` when the gap fell below ``tol``; ``"failed"`` when an iteration
        raised (then ``failure`` says why, and ``iterations`` holds those before it).
    failure : SolverError or None
    tol : float or None
    """

    game: object
    first: str
    iterations: tuple
    status: str
    failure: SolverError | None
    tol: float | None

    @property
    def value_bracket(self):
        """``(largest cost_min, smallest cost_max)`` over the iterations: the game's lower
        and upper values lie in it.  None before the first completed iteration."""
        if not self.iterations:
            return None
        return (max(it.cost_min for it in self.iterations), min(it.cost_max for it in self.iterations))

    @property
    def last(self):
        """The last completed :class:`Iteration` (None if there is none)."""
        return self.iterations[-1] if self.iterations else None

    def to_dict(self, include_game=True, analysis=None):
        """The JSON layout of DESIGN §9 (plus ``first``, ``status``, ``tol``, ``failure``).

        ``analysis``, the output of :func:`beliefgames.analysis.analyse_dynamics`, adds to each
        iteration a key ``"analysis"`` = ``{"min": {...}, "max": {...}}``.
        """
        from .io import game_to_dict

        out = {}
        if include_game:
            out["game"] = game_to_dict(self.game)
        out["first"] = self.first
        out["tol"] = self.tol
        out["status"] = self.status
        out["iterations"] = [it.to_dict() for it in self.iterations]
        for row, extra in zip(out["iterations"], analysis or []):
            row["analysis"] = {player: part.to_dict() for player, part in extra.items()}
        out["value_bracket"] = None if self.value_bracket is None else list(self.value_bracket)
        out["failure"] = None if self.failure is None else {
            "type": type(self.failure).__name__, "message": str(self.failure),
            "iteration": self.failure.iteration, "player": self.failure.player,
            "matrix": self.failure.matrix,
        }
        return out


def _reducer(max_order):
    """strategy -> (strategy played, error bound or None)."""
    if max_order is None:
        return lambda s: (s, None)
    from .reduction import balanced_truncation

    def reduce(strategy):
        if strategy.order <= max_order:
            return strategy, 0.0
        r = balanced_truncation(strategy, max_order)
        return r.strategy, r.error_bound

    return reduce


@with_blas_threads
def best_response_dynamics(game, iterations=10, first="min", tol=None, *, max_order=None, throw=True,
                           callback=None):
    """Alternate best responses, starting from the zero strategy of the second mover.

    With ``first="min"`` iteration k computes ``s_min_k = BR_min(s_max_{k-1})`` and then
    ``s_max_k = BR_max(s_min_k)`` (``s_max_0 = 0``); orders grow as (2k-1)n and 2kn.
    ``first="max"`` swaps the roles (and needs a stable A).

    Parameters
    ----------
    game : LQGame
    iterations : int
        Largest number of iterations (each is two best responses).
    first : {"min", "max"}
        Who responds first, to the other's zero strategy.
    tol : float, optional
        Stop after the first iteration whose gap is at most ``tol``.
    max_order : int, optional
        Bounded-order dynamics: every new best response is reduced by balanced truncation
        to order at most ``max_order`` (unstable modes are kept) before the opponent
        answers it, so the orders stop growing.  ``cost_min``/``cost_max`` stay the exact
        best-response values against the reduced strategies, so ``gap`` is the exact
        exploitability of the reduced pair and the value bracket stays valid.
    throw : bool
        If True (default) a failing iteration raises its :class:`SolverError`, with the
        partial :class:`DynamicsResult` in the exception's ``result`` attribute; if
        False the result is returned with ``status="failed"`` and ``failure`` set.
    callback : callable, optional
        Called with each completed :class:`Iteration` (e.g. to print progress).

    Returns
    -------
    DynamicsResult

    Examples
    --------
    >>> import beliefgames as bg
    >>> result = bg.best_response_dynamics(bg.examples.paper_game(), iterations=4)
    >>> [it.order_min for it in result.iterations]
    [2, 6, 10, 14]
    >>> low, high = result.value_bracket
    >>> bool(0 <= high - low < 1e-3)
    True
    """
    if first not in ("min", "max"):
        raise InvalidGameError(f"first must be 'min' or 'max', not {first!r}")
    if int(iterations) != iterations or iterations < 1:
        raise InvalidGameError(f"iterations must be a positive integer, not {iterations!r}")
    if tol is not None and not tol >= 0:
        raise InvalidGameError(f"tol must be a non-negative number, not {tol!r}")
    if max_order is not None and (int(max_order) != max_order or max_order < 0):
        raise InvalidGameError(f"max_order must be a non-negative integer, not {max_order!r}")
    reduce = _reducer(max_order)
    second = "max" if first == "min" else "min"
    previous = LinearStrategy.zero(second, game)  # the second mover's last strategy
    done = []
    status, failure = "completed", None
    for k in range(1, int(iterations) + 1):
        start = time.perf_counter()
        try:
            leader_br = best_response(game, first, previous)
            leader, leader_bound = reduce(leader_br)
            follower_br = best_response(game, second, leader)
            follower, follower_bound = reduce(follower_br)
        except SolverError as exc:
            status, failure = "failed", exc.located(iteration=k)
            break
        seconds = time.perf_counter() - start
        played = {first: leader, second: follower}
        responses = {first: leader_br, second: follower_br}
        bounds = {first: leader_bound, second: follower_bound}
        cost_min, cost_max = responses["min"].model.cost, responses["max"].model.cost
        record = Iteration(
            k=k, order_min=played["min"].order, order_max=played["max"].order,
            cost_min=cost_min, cost_max=cost_max, gap=cost_max - cost_min, seconds=seconds,
            strategy_min=played["min"], strategy_max=played["max"],
            best_response_min=responses["min"], best_response_max=responses["max"],
            error_bound_min=bounds["min"], error_bound_max=bounds["max"],
        )
        done.append(record)
        if callback is not None:
            callback(record)
        previous = follower
        if tol is not None and record.gap <= tol:
            status = "converged"
            break
    result = DynamicsResult(game=game, first=first, iterations=tuple(done), status=status,
                            failure=failure, tol=tol)
    if failure is not None and throw:
        failure.result = result
        raise failure
    return result
