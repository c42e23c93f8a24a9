"""Reduced-order strategies by balanced truncation (DESIGN §7).

A strategy ``xi+ = F xi + G y``, ``u = H xi + J y`` is an LTI system from y to u (its feedthrough
J, if any, is kept as it is: truncation changes only the dynamic part).  LQG controllers
can be unstable, so the strategy is split (ordered real Schur form and a Sylvester
equation) into a stable part and an unstable-or-marginal part; only the stable part is
balanced and truncated, by the square-root method on the Gramian factors of
:mod:`beliefgames.analysis`.  The a-priori error bound of the stable part is twice the sum
of its discarded Hankel singular values (in the H-infinity norm of y -> u).  How much an
order costs in the game is certified exactly by :func:`beliefgames.exploitability`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .analysis import gramian_factor
from .errors import InvalidGameError
from .game import check_count, check_tolerance
from .linalg import STABILITY_MARGIN, psd_factor, with_blas_threads
from .strategy import LinearStrategy

__all__ = ["ReducedStrategy", "balanced_truncation", "stable_unstable_split", "OrderResult", "order_study",
           "reduced_model_response"]

_EPS = np.finfo(float).eps


@dataclass(frozen=True, eq=False)
class ReducedStrategy:
    """A strategy reduced by balanced truncation, with what it cost.

    Attributes
    ----------
    strategy : LinearStrategy
        The reduced strategy (same player, no belief model).
    order, original_order : int
    unstable_order : int
        Number of unstable or marginal modes, kept untouched.
    hsv : ndarray
        Hankel singular values of the stable part (descending).
    error_bound : float
        ``2 * sum`` of the discarded HSV: ``||K - K_r||_inf <= error_bound`` for the transfer
        functions y -> u.
    limited_by_roundoff : bool
        True when fewer states were kept than requested because the remaining HSV are
        below the round-off floor (such states cannot be balanced).
    """

    strategy: LinearStrategy
    order: int
    original_order: int
    unstable_order: int
    hsv: np.ndarray
    error_bound: float
    limited_by_roundoff: bool

    def to_dict(self):
        return {"order": self.order, "original_order": self.original_order,
                "unstable_order": self.unstable_order, "hsv": self.hsv.tolist(),
                "error_bound": self.error_bound, "limited_by_roundoff": self.limited_by_roundoff}


def stable_unstable_split(F, G, H):
    """Similarity transform to ``blockdiag(Fs, Fu)``: Fs Schur stable, Fu the rest.

    Returns ``(Fs, Gs, Hs), (Fu, Gu, Hu)`` with the same transfer function as the sum.
    """
    q = F.shape[0]
    T, Z, ns = sla.schur(F, output="real", sort=lambda re, im: np.hypot(re, im) < 1.0 - STABILITY_MARGIN)
    G_, H_ = Z.T @ G, H @ Z
    if ns in (0, q):
        return (T[:ns, :ns], G_[:ns], H_[:, :ns]), (T[ns:, ns:], G_[ns:], H_[:, ns:])
    # decouple [[F11, F12], [0, F22]] with X solving F11 X - X F22 = -F12
    F11, F12, F22 = T[:ns, :ns], T[:ns, ns:], T[ns:, ns:]
    X = sla.solve_sylvester(F11, -F22, -F12)
    # new coordinates: xi = [[I, X], [0, I]] w  ->  G' = [[I, -X], [0, I]] G, H' = H [[I, X], [0, I]]
    Gs = G_[:ns] - X @ G_[ns:]
    Hu = H_[:, ns:] + H_[:, :ns] @ X
    return (F11, Gs, H_[:, :ns]), (F22, G_[ns:], Hu)


class _Balancing:
    """The order-independent part of balanced truncation of one strategy: the stable/unstable
    split, the Gramian factors and the Hankel singular values (computed once, truncated often)."""

    def __init__(self, strategy):
        self.strategy = strategy
        F, G, H = (np.asarray(M, dtype=float) for M in (strategy.F, strategy.G, strategy.H))
        if strategy.order:
            self.stable, self.unstable = stable_unstable_split(F, G, H)
        else:  # the zero strategy: both parts empty
            self.stable = self.unstable = (F, G, H)
        Fs, Gs, Hs = self.stable
        self.ns, self.nu = Fs.shape[0], self.unstable[0].shape[0]
        if self.ns:
            self.Sc, self.So = gramian_factor(Fs, Gs), gramian_factor(Fs.T, Hs.T)
            self.U, self.hsv, self.Vt = np.linalg.svd(self.So.T @ self.Sc)
        else:
            self.hsv = np.zeros(0)
        self.resolvable = int(np.sum(self.hsv > self.ns * _EPS * self.hsv[0])) if self.ns else 0
        # tails[r] = 2 sum_{j >= r} hsv_j: the bound when r stable states are kept
        self.tails = 2.0 * np.concatenate([np.cumsum(self.hsv[::-1])[::-1], [0.0]])

    def reduce(self, order=None, tol=None):
        q, nu, ns = self.strategy.order, self.nu, self.ns
        if q == 0 or (order is not None and order >= q) or ns == 0:  # nothing to truncate
            return ReducedStrategy(self.strategy, q, q, nu if ns == 0 else 0, np.zeros(0), 0.0, False)
        if tol is not None:
            keep = int(np.argmax(self.tails <= tol))
        else:
            if order < 0:
                raise InvalidGameError(f"order must be non-negative, not {order}")
            keep = min(max(order - nu, 0), ns)
        limited = keep > self.resolvable
        keep = min(keep, self.resolvable)
        bound = float(self.tails[keep]) if keep < ns else 0.0
        (Fs, Gs, Hs), (Fu, Gu, Hu) = self.stable, self.unstable
        scale = 1.0 / np.sqrt(self.hsv[:keep])
        T = self.Sc @ self.Vt[:keep].T * scale  # right projection
        Ti = (scale[:, None] * self.U[:, :keep].T) @ self.So.T  # left projection, Ti T = I
        reduced = LinearStrategy(sla.block_diag(Ti @ Fs @ T, Fu), np.vstack([Ti @ Gs, Gu]),
                                 np.hstack([Hs @ T, Hu]), self.strategy.J, player=self.strategy.player)
        return ReducedStrategy(reduced, keep + nu, q, nu, self.hsv, bound, limited)


@with_blas_threads
def balanced_truncation(strategy, order=None, *, tol=None):
    """Reduce a strategy by balanced truncation of its stable part.

    Parameters
    ----------
    strategy : LinearStrategy
    order : int, optional
        Target order (at least the number of unstable modes, which are always kept).
    tol : float, optional
        Instead of ``order``: the smallest order whose error bound is at most ``tol``.

    Returns
    -------
    ReducedStrategy
        With ``order >= original_order`` the strategy itself (nothing truncated, bound 0).
        Otherwise the reduced order may be smaller than asked when the remaining HSV are
        below round-off (``limited_by_roundoff``).

    Raises
    ------
    InvalidGameError
        If neither or both of ``order`` and ``tol`` are given, or ``order`` is negative.
    """
    if strategy.horizon is not None:
        raise InvalidGameError("balanced truncation reduces stationary strategies; this one is time-varying "
                               f"over {strategy.horizon} stages (a finite-horizon game)")
    if (order is None) == (tol is None):
        raise InvalidGameError("give exactly one of order and tol")
    order = None if order is None else check_count(order, "order", 0)
    tol = None if tol is None else check_tolerance(tol, "tol")
    if order is not None and order >= strategy.order:  # nothing to truncate: the same strategy
        return ReducedStrategy(strategy, strategy.order, strategy.order, 0, np.zeros(0), 0.0, False)
    return _Balancing(strategy).reduce(order, tol)


@dataclass(frozen=True, eq=False)
class OrderResult:
    """A profile reduced to one order, certified exactly (DESIGN §5, §8).

    Attributes
    ----------
    order : int
        The order asked for.
    orders : dict
        ``{name: order}`` of the reduced strategies (unstable modes are kept, round-off may stop
        a reduction early).
    error_bounds : dict
        ``{name: a-priori balanced-truncation bound}``.
    nash_conv : NashConv or None
        The reduced profile's certificate; None when a best response against it is unbounded (the
        reduced profile is infinitely exploitable).
    failure : str or None
        Why ``nash_conv`` is None.
    game : Game
    profile : dict
        ``{name: LinearStrategy}``, the reduced strategies (written to ``reduce.json``).
    """

    order: int
    orders: dict
    error_bounds: dict
    nash_conv: object
    failure: str | None
    game: object
    profile: dict | None = None

    @property
    def order_min(self):
        return self.orders[self.game.names[0]]

    @property
    def order_max(self):
        return self.orders[self.game.names[1]]

    @property
    def error_bound_min(self):
        return self.error_bounds[self.game.names[0]]

    @property
    def error_bound_max(self):
        return self.error_bounds[self.game.names[1]]

    @property
    def exploitability(self):
        """The zero-sum :class:`~beliefgames.evaluation.Exploitability` (None if unbounded)."""
        from .evaluation import exploitability_from

        return None if self.nash_conv is None else exploitability_from(self.game, self.nash_conv)

    def to_dict(self):
        nc = self.nash_conv
        out = {"order": self.order, "orders": dict(self.orders), "error_bounds": dict(self.error_bounds),
               "nash_conv": None if nc is None else nc.total, "improvements": None if nc is None else nc.improvements,
               "failure": self.failure}
        if self.profile is not None:
            out["profile"] = {name: s.to_dict() for name, s in self.profile.items()}
        if self.game.zero_sum:
            ex = self.exploitability
            out.update(order_min=self.order_min, order_max=self.order_max, error_bound_min=self.error_bound_min,
                       error_bound_max=self.error_bound_max,
                       exploitability=None if ex is None else ex.total,
                       min_improvement=None if ex is None else ex.min_improvement,
                       max_improvement=None if ex is None else ex.max_improvement,
                       value=None if ex is None else ex.value)
        return out


@with_blas_threads
def order_study(game, profile, orders, *, information="predictor"):
    """Reduce every strategy of a profile to each order and certify the reduced profile exactly.

    Parameters
    ----------
    game : Game
    profile : mapping or sequence of LinearStrategy
        A strategy for every player (``(s_min, s_max)`` for the zero-sum game).
    orders : iterable of int
    information : {"predictor", "filter"} or dict
        The class the certifying best responses range over (as in :func:`~beliefgames.nash_conv`).

    Notes
    -----
    An order at which a best response against the reduced profile fails (it is unbounded: a reduced
    strategy is infinitely exploitable, or the responder cannot stabilise what the reduced strategies
    leave unstable) is reported with ``nash_conv=None`` and the reason.
    """
    from .errors import SolverError
    from .evaluation import nash_conv
    from .strategy import profile_of

    if game.horizon is not None:
        raise InvalidGameError("the order study reduces stationary strategies by balanced truncation; "
                               "a finite-horizon game has time-varying strategies")
    pairs = profile_of(game, profile)
    balanced = {name: _Balancing(s) for name, s in pairs}  # once, not once per order
    out = []
    for r in orders:
        r = check_count(r, "order", 0)
        reduced = {name: bal.reduce(r) for name, bal in balanced.items()}
        strategies = {name: x.strategy for name, x in reduced.items()}
        try:
            nc, why = nash_conv(game, strategies, information=information), None
        except SolverError as exc:
            nc, why = None, str(exc)
        out.append(OrderResult(r, {name: x.order for name, x in reduced.items()},
                               {name: x.error_bound for name, x in reduced.items()}, nc, why, game, strategies))
    return out


@with_blas_threads
def reduced_model_response(game, player, profile, order):
    """Reduce the belief model *before* the LQG step; an order-``order`` response.

    The faced system of :func:`~beliefgames.system.faced_system` is balanced on its input channels
    ``[Bbar, N cov^1/2]`` (control and noise) and output channels ``[Cbar; |Qbar|^1/2]``
    (measurement and cost, with the signs of the indefinite Qbar kept aside), truncated like a
    strategy (unstable modes kept), and the LQG controller of the reduced model is returned, with
    the signed weight ``Q_r = T' Qbar T``.  It is a strategy for the full game, to be certified by
    :func:`beliefgames.evaluate` or :func:`beliefgames.nash_conv`; it is *not* a best response.

    Raises
    ------
    SolverError
        If the reduced LQG problem has no acceptable solution.
    """
    from .best_response import role_of
    from .lqg import solve_lqg
    from .strategy import profile_of
    from .system import FacedSystem, block_diag, faced_system

    game.check_player(player)
    fixed = profile_of(game, profile, exclude=player)
    if any(s.feedthrough for _, s in fixed):
        raise InvalidGameError("belief-model reduction is written for strategies without feedthrough (predictor form)")
    system = faced_system(game.data, [(j, *s.matrices) for j, s in fixed], player)
    m, p = system.B.shape[1], system.C.shape[0]
    lam, U = np.linalg.eigh(system.Q)
    Qf = np.sqrt(np.abs(lam))[:, None] * U.T
    noise = system.N @ psd_factor(system.noise_cov)
    carrier = LinearStrategy(system.A, np.hstack([system.B, noise]), np.vstack([system.C, Qf]))
    r = balanced_truncation(carrier, order).strategy
    Hq = r.H[p:]
    k = noise.shape[1]  # noise [process (k); measurement (p)] of the reduced model
    reduced = FacedSystem(A=r.F, B=r.G[:, :m], C=r.H[:p], D=np.zeros((p, m)),
                          N=np.hstack([r.G[:, m:], np.zeros((r.order, p))]),
                          F=np.hstack([np.zeros((p, k)), np.eye(p)]), noise_cov=block_diag(np.eye(k), system.V),
                          Q=Hq.T @ (np.sign(lam)[:, None] * Hq), S=np.zeros((r.order, m)), R=system.R,
                          Que=np.zeros((m, k + p)), Qee=np.zeros((k + p, k + p)), responder=player, fixed=())
    solution = solve_lqg(reduced.stacked(), role_of(game, player))
    if solution.failures:
        raise solution.failures[0].located(player=player)
    return LinearStrategy(solution.F[0], solution.L[0], solution.K[0], player=player)
