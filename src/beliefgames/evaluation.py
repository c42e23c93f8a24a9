"""Evaluating any pair of strategies and certifying how far it is from equilibrium (DESIGN §5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .best_response import augmented_system, best_response
from .linalg import is_schur_stable, solve_dlyap, spectral_radius, with_blas_threads
from .strategy import LinearStrategy

__all__ = ["Evaluation", "Exploitability", "evaluate", "exploitability", "closed_loop"]


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The ergodic cost of a strategy pair.

    Attributes
    ----------
    stable : bool
        Whether the joint closed loop on ``[x; xi_min; xi_max]`` is Schur stable.
    cost : float or None
        ``J = tr(Q_cl Sigma_cl)``; None when the closed loop is unstable (J is then not
        a finite number: the state's covariance grows without bound).
    spectral_radius : float
        Spectral radius of the closed-loop matrix.
    covariance : ndarray or None
        Stationary covariance ``Sigma_cl`` of ``[x; xi_min; xi_max]``.
    """

    stable: bool
    cost: float | None
    spectral_radius: float
    covariance: np.ndarray | None

    def to_dict(self):
        return {"stable": self.stable, "cost": self.cost, "spectral_radius": self.spectral_radius}


@dataclass(frozen=True, eq=False)
class Exploitability:
    """How much each player gains by deviating alone (OpenSpiel's ``nash_conv``).

    Attributes
    ----------
    total : float
        ``J(s_min, BR_max(s_min)) - J(BR_min(s_max), s_max)`` >= 0; zero exactly at a
        Nash equilibrium (within the strategies the best responses range over, which is
        all policies on each player's measurements).
    min_improvement, max_improvement : float or None
        ``J(s_min, s_max) - J(BR_min, s_max)`` and ``J(s_min, BR_max) - J(s_min, s_max)``;
        None when the pair's closed loop is unstable.
    value : float or None
        ``J(s_min, s_max)``.
    lower, upper : float
        ``J(BR_min(s_max), s_max) <= lower value <= upper value <= J(s_min, BR_max(s_min))``.
    best_response_min, best_response_max : LinearStrategy
    """

    total: float
    min_improvement: float | None
    max_improvement: float | None
    value: float | None
    lower: float
    upper: float
    best_response_min: LinearStrategy
    best_response_max: LinearStrategy

    def to_dict(self):
        return {"total": self.total, "min_improvement": self.min_improvement,
                "max_improvement": self.max_improvement, "value": self.value,
                "lower": self.lower, "upper": self.upper}


def closed_loop(game, strategy_min, strategy_max):
    """Joint closed loop on ``[x; xi_min; xi_max]`` driven by ``[w; v1; v2]``."""
    strategy_min.check_for(game, "min")
    strategy_max.check_for(game, "max")
    return augmented_system(game, None, [("min", strategy_min), ("max", strategy_max)])


@with_blas_threads
def evaluate(game, strategy_min, strategy_max):
    """Ergodic cost J of a strategy pair from one discrete Lyapunov equation.

    ``Sigma_cl = A_cl Sigma_cl A_cl' + N cov N'`` and ``J = tr(Q_cl Sigma_cl)`` on the closed
    loop of :func:`closed_loop`.

    Returns
    -------
    Evaluation
        With ``stable=False`` and ``cost=None`` when the closed loop is unstable.

    Raises
    ------
    LyapunovError
        If the closed loop is stable but the Lyapunov solution fails its residual check.
    """
    loop = closed_loop(game, strategy_min, strategy_max)
    radius = spectral_radius(loop.A)
    if not is_schur_stable(loop.A):
        return Evaluation(stable=False, cost=None, spectral_radius=radius, covariance=None)
    Sigma = solve_dlyap(loop.A, loop.N @ loop.noise_cov @ loop.N.T, name="Sigma_cl")
    cost = float(np.sum(loop.Q * Sigma))
    return Evaluation(stable=True, cost=cost, spectral_radius=radius, covariance=Sigma)


@with_blas_threads
def exploitability(game, strategy_min, strategy_max):
    """Exact exploitability of an arbitrary strategy pair (DESIGN §5).

    Each player's best response against the other's fixed strategy is computed in the
    full game; the total is the difference of the two best-response values.

    Raises
    ------
    UnboundedGameError
        If a player's best response is unbounded (e.g. the maximiser can drive J to
        +inf against ``strategy_min``): the pair's exploitability is infinite.
    """
    br_max = best_response(game, "max", strategy_min)
    br_min = best_response(game, "min", strategy_max)
    upper, lower = br_max.model.cost, br_min.model.cost
    value = evaluate(game, strategy_min, strategy_max).cost
    return Exploitability(
        total=upper - lower,
        min_improvement=None if value is None else value - lower,
        max_improvement=None if value is None else upper - value,
        value=value, lower=lower, upper=upper,
        best_response_min=br_min, best_response_max=br_max,
    )
