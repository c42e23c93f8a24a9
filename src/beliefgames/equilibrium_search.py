"""Equilibria, not only dynamics: every equilibrium the starts find, repelling ones included (DESIGN §11).

Best-response dynamics reach at most one equilibrium per start and order of play, none where they
cycle or diverge, and never a repelling one.  :func:`equilibria` solves the equilibrium conditions
instead: every player's strategy equals its best response against the others::

    K_i(z) = BR_i(K_-i)(z)      for every player i and every z on the unit circle,

written on transfer functions (frequency responses ``K(z) = H (zI - F)^-1 G + J`` on a grid of the
unit circle), so that two realizations of one strategy are the same point.  From each start the
profile is refined by a Newton-type solve (Levenberg-Marquardt on the realization parameters of
each strategy at a fixed order, the residual being the frequency-response mismatch), alternated
with one best-response round whose best responses are kept to round-off (DESIGN §10) or bounded by
``max_order``, which sets the orders.  A candidate is listed only when it is certified: its exact
NashConv against full-order deviations (:func:`~beliefgames.evaluation.nash_conv`) is at most
``tol`` times the largest ``|cost|``.  Two candidates are one equilibrium when their costs and their
strategies' frequency responses agree (:func:`_same`: ``sqrt(tol)`` on costs, ``tol**0.25`` on
frequency responses, relative: the distance of certified epsilon-equilibria to the exact one).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .best_response import information_of, role_of
from .dynamics import MAX_ROUNDS, best_response_dynamics
from .errors import InvalidGameError, SolverError
from .evaluation import cost_scale, nash_conv
from .game import stack_games
from .linalg import solve_filter_dare, spectral_radius, with_blas_threads
from .lqg import solve_lqg
from .perfect_information import feedback_nash_equilibria, gain_response
from .plotting import plain_text, pyplot, save
from .strategy import LinearStrategy, profile_of
from .system import FixedStrategy, faced_system
from .validation import check_count, check_tolerance, random_generator
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from .evaluation import NashConv
    from .game import Game
    from .perfect_information import FeedbackNashEquilibrium

__all__ = ["Equilibrium", "equilibria", "frequency_response", "same_strategy", "GRID_POINTS", "figure_equilibria"]

#: Points of the unit-circle grid on which strategies are compared (the upper half circle, both ends).
GRID_POINTS = 48


def _grid(points=GRID_POINTS):
    return np.exp(1j * np.linspace(0.0, np.pi, points))


def frequency_response(strategy: LinearStrategy, z: ArrayLike | None = None) -> np.ndarray:
    """``K(z) = H (zI - F)^-1 G + J`` of a stationary strategy at the points z (default the grid),
    shape ``(len(z), m, p)``: a realization-invariant description of what it does.

    Parameters
    ----------
    strategy : LinearStrategy
        Stationary.
    z : array_like of complex, optional
        The points (default :data:`GRID_POINTS` points on the upper unit half-circle).

    Returns
    -------
    (len(z), m, p) ndarray of complex
    """
    z = _grid() if z is None else np.asarray(z)
    F, G, H = (np.asarray(M, dtype=float) for M in (strategy.F, strategy.G, strategy.H))
    J = 0.0 if strategy.J is None else np.asarray(strategy.J, dtype=float)
    q = F.shape[0]
    if q == 0:
        return np.broadcast_to(J + np.zeros((H.shape[0], G.shape[1])), (len(z), H.shape[0], G.shape[1])).astype(complex)
    return H @ np.linalg.solve(z[:, None, None] * np.eye(q) - F, np.broadcast_to(G, (len(z),) + G.shape)) + J


def same_strategy(a: LinearStrategy, b: LinearStrategy, rtol: float) -> bool:
    """Whether two strategies have the same frequency response on the grid, to ``rtol`` of the larger.

    Parameters
    ----------
    a, b : LinearStrategy
    rtol : float

    Returns
    -------
    bool
    """
    Ka, Kb = frequency_response(a), frequency_response(b)
    scale = max(float(np.abs(Ka).max(initial=0.0)), float(np.abs(Kb).max(initial=0.0)), 1e-300)
    return float(np.abs(Ka - Kb).max(initial=0.0)) <= rtol * scale


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """A certified Nash equilibrium of a game (DESIGN §11).

    Attributes
    ----------
    profile : dict
        ``{name: LinearStrategy}``.
    costs : dict
        Every player's cost at the profile.
    nash_conv : NashConv
        Its exact certificate: what each player gains by deviating alone (full-order best responses).
    start : str
        The start that found it.
    iterations : int
        Newton-type refinements (outer rounds) it took from that start.
    method : str
        ``"dynamics"`` (plain best-response dynamics converged to it) or ``"newton"``.
    attracting : bool or None
        Whether plain best-response dynamics from the start converge to it (None: not tried).
    """

    profile: dict[str, LinearStrategy]
    costs: dict[str, float]
    nash_conv: NashConv
    start: str
    iterations: int
    method: str
    attracting: bool | None = None

    @property
    def orders(self) -> dict[str, int]:
        """``{name: order}`` of the profile's strategies."""
        return {name: s.order for name, s in self.profile.items()}

    def to_dict(self) -> dict[str, Any]:
        """The equilibrium's entry of ``equilibria.json``.

        Returns
        -------
        dict
        """
        nc = self.nash_conv
        return {"costs": dict(self.costs), "nash_conv": nc.total, "improvements": dict(nc.improvements),
                "orders": self.orders, "start": self.start, "iterations": self.iterations, "method": self.method,
                "attracting": self.attracting, "profile": {k: s.to_dict() for k, s in self.profile.items()}}


# -- the equilibrium conditions on transfer functions ----------------------------------------------

class _Parametrization:
    """A profile as one real vector: every strategy's (F, G, H[, J]) at fixed orders."""

    def __init__(self, profile, names, feedthrough):
        self.names, self.feedthrough = names, feedthrough
        self.shapes = {}
        for name in names:
            s = profile[name]
            q, p, m = s.order, s.n_measurements, s.n_controls
            self.shapes[name] = (q, p, m)

    def vector(self, profile):
        parts = []
        for name in self.names:
            s = profile[name]
            parts += [np.ravel(s.F), np.ravel(s.G), np.ravel(s.H)]
            if self.feedthrough[name]:
                parts.append(np.ravel(np.zeros((s.n_controls, s.n_measurements)) if s.J is None else s.J))
        return np.concatenate(parts)

    def stacked(self, X: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]]:
        """``{name: (F, G, H, J or None)}`` stacked over the rows of X."""
        out: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]] = {}
        at, b = 0, X.shape[0]
        for name in self.names:
            q, p, m = self.shapes[name]
            take = []
            for rows, cols in ((q, q), (q, p), (m, q)) + (((m, p),) if self.feedthrough[name] else ()):
                take.append(X[:, at:at + rows * cols].reshape(b, rows, cols))
                at += rows * cols
            out[name] = (take[0], take[1], take[2], take[3] if len(take) > 3 else None)
        return out

    def profile(self, x):
        out, at = {}, 0
        for name in self.names:
            q, p, m = self.shapes[name]
            take = []
            for rows, cols in ((q, q), (q, p), (m, q)) + (((m, p),) if self.feedthrough[name] else ()):
                take.append(x[at:at + rows * cols].reshape(rows, cols))
                at += rows * cols
            F, G, H = take[:3]
            out[name] = LinearStrategy(F, G, H, take[3] if len(take) > 3 else None, player=name)
        return out


def _frequency_stack(F, G, H, J, z):
    """``H (zI - F)^-1 G + J`` for stacks ``(b, ...)`` of realizations at the points z: ``(b, len(z), m, p)``."""
    b, q = F.shape[0], F.shape[-1]
    out = np.zeros((b, len(z), H.shape[-2], G.shape[-1]), dtype=complex)
    if q:
        shifted = z[None, :, None, None] * np.eye(q) - F[:, None]
        out += H[:, None] @ np.linalg.solve(shifted, np.broadcast_to(G[:, None], (b, len(z)) + G.shape[1:]))
    if J is not None:
        out += J[:, None]
    return out


def _mismatches(game, par, X, patterns, z):
    """``K_i(z) - BR_i(K_-i)(z)`` of every player for each row of X (parameter vectors), scaled by the
    largest |BR_i|, as stacked real numbers ``(b, r)``; rows whose best responses fail are NaN.  All
    rows are solved as one stack (the batched Riccati solvers of the dynamics)."""
    b = X.shape[0]
    data = stack_games([game] * b)
    strategies = par.stacked(X)
    parts, ok = [], np.ones(b, dtype=bool)
    for i in game.names:
        fixed = [FixedStrategy(j, *strategies[j]) for j in game.names if j != i]
        try:
            solution = solve_lqg(faced_system(data, fixed, i), role_of(game, i), patterns[i])
        except SolverError:  # an ill-posed loop of the fixed strategies: every row
            return np.full((b, 1), np.nan)
        ok &= solution.ok
        K_br = _frequency_stack(solution.F, solution.G, solution.H, solution.J, z)
        F, G, H, J = strategies[i]
        K = _frequency_stack(F, G, H, J, z)
        scale = np.maximum(np.abs(K_br).reshape(b, -1).max(axis=1), 1e-12)
        d = (K - K_br).reshape(b, -1) / scale[:, None]
        parts += [d.real, d.imag]
    out = np.hstack(parts)
    out[~ok] = np.nan
    return out


def _mismatch(game, profile, patterns, z):
    """The scaled frequency-response mismatch of one profile (see _mismatches); None if a best response fails."""
    feed = {name: patterns[name] == "filter" for name in game.names}
    par = _Parametrization(profile, game.names, feed)
    r = _mismatches(game, par, par.vector(profile)[None], patterns, z)[0]
    return None if np.isnan(r).any() else r


def _newton(game, profile, patterns, *, max_nfev):
    """Levenberg-Marquardt (trust-region reflective) on the realization parameters of the profile at its
    orders, minimising the frequency-response mismatch, with a forward-difference Jacobian whose
    columns are solved as one stack; the refined profile (or the start when nothing improved)."""
    feed = {name: patterns[name] == "filter" for name in game.names}
    par = _Parametrization(profile, game.names, feed)
    x0 = par.vector(profile)
    z = _grid(GRID_POINTS // 2)
    base = _mismatches(game, par, x0[None], patterns, z)[0]
    if np.isnan(base).any() or np.abs(base).max() <= 1e-13:
        return profile
    penalty = 1e3 * np.ones_like(base)

    def residual(x):
        r = _mismatches(game, par, x[None], patterns, z)[0]
        return penalty if np.isnan(r).any() else r

    def jacobian(x):
        h = 1e-7 * np.maximum(1.0, np.abs(x))
        rows = _mismatches(game, par, np.vstack([x, x + np.diag(h)]), patterns, z)
        r0 = rows[0] if not np.isnan(rows[0]).any() else penalty
        J = (rows[1:] - r0) / h[:, None]
        return np.nan_to_num(J, nan=0.0).T

    sol = least_squares(residual, x0, jac=jacobian, method="trf", x_scale="jac", max_nfev=max_nfev,
                        xtol=1e-12, ftol=1e-14, gtol=1e-14)
    return par.profile(sol.x) if sol.cost < 0.5 * float(base @ base) else profile


def _round(game, profile, patterns, max_order, schedule="sequential"):
    """One best-response round from ``profile`` (best responses kept to round-off or to max_order)."""
    result = best_response_dynamics(game, 1, start=profile, max_order=max_order, information=patterns,
                                    throw=True, stop_at_roundoff=False, schedule=schedule)
    return result.profile


# -- starts --------------------------------------------------------------------------------------

def _certainty_equivalent(game, gains, patterns):
    """Observer-based strategies from full-state gains: player i estimates x with its own steady-state
    predictor for the closed loop ``A + sum_j B_j K_j`` and plays ``u_i = K_i xhat``."""
    d = game.data
    Acl = game.A + sum(d.B[j] @ gains[j] for j in game.names)
    out = {}
    for i in game.names:
        _, L, _ = solve_filter_dare(Acl, d.C[i], game.W, d.V[i], name=f"Sigma_{i}")
        F = Acl - L @ d.C[i]
        J = np.zeros((d.B[i].shape[1], d.C[i].shape[0])) if patterns[i] == "filter" else None
        out[i] = LinearStrategy(F, L, gains[i], J, player=i)
    return out


def _random_profile(game, rng, patterns):
    """Random stable strategies of order n with small gains."""
    d, n = game.data, game.n
    out = {}
    for i in game.names:
        F = rng.standard_normal((n, n))
        F *= 0.5 / max(spectral_radius(F), 1e-12)
        G = 0.3 * rng.standard_normal((n, d.C[i].shape[0]))
        H = 0.3 * rng.standard_normal((d.B[i].shape[1], n))
        J = 0.1 * rng.standard_normal((d.B[i].shape[1], d.C[i].shape[0])) if patterns[i] == "filter" else None
        out[i] = LinearStrategy(F, G, H, J, player=i)
    return out


def _starts(game, starts, seed, patterns, profiles):
    """(label, profile or None, settings of plain dynamics or None)."""
    out: list[tuple[str, Any, Any]] = []
    for k in range(len(game.names)):
        first = game.names[k]
        out.append((f"dynamics from zero, {first!r} first", None, dict(first=first)))
    if len(game.names) > 2:
        out.append(("dynamics from zero, simultaneous", None, dict(schedule="simultaneous")))
    for j, profile in enumerate(profiles):
        out.append((f"given profile {j}", dict(profile_of(game, profile)), None))
    if game.horizon is None:
        try:
            full = feedback_nash_equilibria(game, seed=seed)
        except SolverError:
            full = []
        for j, e in enumerate(full):
            try:
                out.append((f"perfect-information equilibrium {j}, certainty equivalent",
                            _certainty_equivalent(game, e.gains, patterns), None))
            except SolverError:
                pass
    rng = random_generator(seed)
    for j in range(starts):
        out.append((f"random stable profile {j}", _random_profile(game, rng, patterns), None))
    return out


# -- the search ------------------------------------------------------------------------------------

def _certified(game, profile, patterns, tol):
    """The NashConv of the profile if it certifies an equilibrium to ``tol`` relative, else None."""
    try:
        nc = nash_conv(game, profile, information=patterns)
    except SolverError:
        return None
    if nc.costs is None or nc.total is None:
        return None
    bound = tol * cost_scale(nc.costs)
    return nc if nc.total <= bound and nc.epsilon <= bound else None


def _same(a, b, tol):
    """One equilibrium: costs agree to ``sqrt(tol)`` and frequency responses to ``tol**0.25`` (relative).

    A certified candidate is an epsilon-equilibrium with epsilon ~ ``tol``: its distance to the exact
    one is about ``sqrt(epsilon)`` in the strategies, less in the costs (stationary for each player's
    own strategy), so two certified approximations of one equilibrium differ that much."""
    scale = cost_scale(a.costs, b.costs)
    if any(abs(a.costs[n] - b.costs[n]) > math.sqrt(tol) * scale for n in a.costs):
        return False
    return all(same_strategy(a.profile[n], b.profile[n], tol ** 0.25) for n in a.profile)


@with_blas_threads
def equilibria(game: Game, *, starts: int = 8, seed: Any = 0, max_order: int | None = None,
               information: str | Mapping[str, str] = "predictor", tol: float = 1e-10,
               profiles: Sequence[Mapping[str, LinearStrategy]] = (), refinements: int = 4,
               attracting: bool = True) -> list[Equilibrium]:
    """Every Nash equilibrium of a game that the starts find, certified exactly (DESIGN §11).

    Parameters
    ----------
    game : Game
        Stationary.
    starts : int
        Random stable profiles to start from, besides plain best-response dynamics from zero in each
        order of play (and, for three players or more, the simultaneous schedule), the
        certainty-equivalent profiles of the perfect-information feedback Nash equilibria
        (:func:`~beliefgames.perfect_information.feedback_nash_equilibria`), and ``profiles``.
    seed : int or numpy.random.Generator
        Of the random starts (:func:`~beliefgames.validation.random_generator`).
    max_order : int, optional
        Bound the strategies' orders (default: kept to round-off, DESIGN §10).
    information : {"predictor", "filter"} or dict
        The class of strategies (and of the certifying deviations).
    tol : float
        Listed only when the exact NashConv is at most ``tol`` times the largest ``|cost|``.
    profiles : sequence of dict
        Further starts ``{name: LinearStrategy}`` (e.g. a saved run's profile).
    refinements : int
        Newton-type refinements (each a Levenberg-Marquardt solve and a best-response round) per start.
    attracting : bool
        Also run plain best-response dynamics from each Newton start and say whether they converge to
        the equilibrium it found (``Equilibrium.attracting``).

    Returns
    -------
    list of Equilibrium
        Distinct, sorted by the first player's cost; empty when no start led to a certified one.

    Raises
    ------
    InvalidGameError
        For a finite horizon or malformed arguments.
    """
    if game.horizon is not None:
        raise InvalidGameError("equilibria are searched for stationary games (strategies compared by their "
                               "frequency responses); this game has a finite horizon")
    starts = check_count(starts, "starts", 0)
    refinements = check_count(refinements, "refinements", 0)
    tol = check_tolerance(tol, "tol")
    random_generator(seed)  # refused here, before any work, not after the dynamics
    if max_order is not None:
        max_order = check_count(max_order, "max_order", 0)
    patterns = information_of(game, information)
    found: list[Equilibrium] = []
    with warnings.catch_warnings():  # starts far from an equilibrium visit ill-conditioned profiles; each
        warnings.simplefilter("ignore")  # failure there is a typed error caught below, not a result
        for label, start, settings in _starts(game, starts, seed, patterns, profiles):
            candidate = _search(game, label, start, settings, patterns, max_order, tol, refinements, attracting)
            if candidate is not None and not any(_same(candidate, e, tol) for e in found):
                found.append(candidate)
    return sorted(found, key=lambda e: e.costs[game.names[0]])


def _search(game, label, start, settings, patterns, max_order, tol, refinements, attracting):
    """The certified equilibrium one start leads to, or None."""
    if settings is not None:  # plain dynamics from zero
        try:
            run = best_response_dynamics(game, None, rtol=tol, max_order=max_order, information=patterns,
                                         throw=False, **settings)
        except SolverError:
            return None
        if run.failure is not None:
            return None
        nc = _certified(game, run.profile, patterns, tol)
        if nc is not None:
            return Equilibrium(run.profile, nc.costs, nc, label, 0, "dynamics", True)
        start = run.profile  # not converged: refine from where it stopped
    profile = start
    for k in range(1, refinements + 1):
        profile = _newton(game, profile, patterns, max_nfev=25)
        nc = _certified(game, profile, patterns, tol)
        if nc is not None:
            reach = _attracts(game, start, profile, patterns, max_order, tol) if attracting else None
            return Equilibrium(profile, nc.costs, nc, label, k, "newton", reach)
        try:  # the best responses set the orders of the next solve
            profile = _round(game, profile, patterns, max_order)
        except SolverError:
            return None
    return None


def _attracts(game, start, profile, patterns, max_order, tol):
    """Whether plain best-response dynamics from ``start`` converge to the equilibrium ``profile``."""
    try:
        run = best_response_dynamics(game, MAX_ROUNDS, start=start, rtol=tol, max_order=max_order,
                                     information=patterns, throw=False)
    except SolverError:
        return False
    if run.failure is not None or run.status != "converged":
        return False
    return all(same_strategy(run.profile[n], profile[n], math.sqrt(tol)) for n in game.names)



def figure_equilibria(found: Sequence[Equilibrium], game: Game, out: str | Path | None = None,
                      perfect: Sequence[FeedbackNashEquilibrium] = ()) -> Any:
    """``out/equilibria.png/.pdf`` (or, without ``out``, the figure): every player's cost at each
    equilibrium found and, for a game with
    a scalar state and two players with scalar inputs, the perfect-information best-response curves
    ``k_2 = BR_2(k_1)`` and ``k_1 = BR_1(k_2)`` whose crossings are its feedback Nash equilibria
    (``perfect``, from :func:`~beliefgames.perfect_information.feedback_nash_equilibria`).

    Parameters
    ----------
    found : sequence of Equilibrium
        From :func:`equilibria`.
    game : Game
    out : str or Path, optional
        The folder to write into; None returns the figure.
    perfect : sequence of FeedbackNashEquilibrium

    Returns
    -------
    matplotlib.figure.Figure or list of Path
        The figure, or the two files written.
    """
    plt = pyplot()
    scalar = game.n == 1 and len(game.names) == 2 and all(game.data.B[i].shape[1] == 1 for i in game.names)
    fig, axes = plt.subplots(1, 2 if scalar else 1, figsize=(11 if scalar else 6, 4), squeeze=False)
    ax = axes[0][0]
    width = 0.8 / max(len(game.names), 1)
    for j, name in enumerate(game.names):
        ax.bar(np.arange(len(found)) + j * width, [e.costs[name] for e in found], width,
               label=plain_text(name))
    ax.set_xticks(np.arange(len(found)) + 0.4 - width / 2, [f"#{k + 1}" for k in range(len(found))])
    ax.set_xlabel("equilibrium (certified)")
    ax.set_ylabel("cost")
    ax.legend(loc="best")
    if scalar:
        _best_response_curves(axes[0][1], game, perfect)
    fig.tight_layout()
    return fig if out is None else save(fig, out, "equilibria")


def _best_response_curves(ax, game, perfect):
    """The perfect-information round map ``k_a -> BR_a(BR_b(k_a))`` of a scalar game against the diagonal:
    its fixed points are the feedback Nash equilibria (slope above 1 there: repelling for the iteration)."""
    a, b = game.names

    def br(i, j, k):
        try:
            return float(gain_response(game, i, {j: np.array([[k]])}).K[0, 0])
        except SolverError:
            return np.nan

    gains = [float(e.gains[a][0, 0]) for e in perfect] or [0.0]
    low, high = min(gains) - 1.0, max(gains) + 1.0
    grid = np.linspace(low, high, 300)
    ax.plot(grid, [br(a, b, br(b, a, k)) for k in grid], "C0", label=f"BR of {plain_text(a)} to BR of {plain_text(b)}")
    ax.plot(grid, grid, "k:", lw=1, label="diagonal (fixed points)")
    for e in perfect:
        k = float(e.gains[a][0, 0])
        ax.plot(k, k, "ko", ms=6)
    ax.set_xlabel(f"gain of {plain_text(a)}")
    ax.set_ylabel(f"{plain_text(a)}'s gain after one round")
    ax.set_title("perfect information: the best-response round map and its fixed points (the equilibria)",
                 fontsize=9)
    ax.legend(loc="best")
