"""Best responses: one LQG problem against fixed opponent strategies (DESIGN §3).

Against fixed linear strategies the best responder faces a linear system whose state
stacks the true state and the opponents' internal states (their beliefs).  Its best
response is the LQG controller of that system: a steady-state Kalman predictor and a
regulator.  The construction is written for a *list* of fixed players, so that
N-player and general-sum extensions (DESIGN §8) reuse it; the same function with no
responder builds the closed loop that :func:`~beliefgames.evaluate` needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import NoStabilisingSolutionError, SolverError, UnboundedGameError
from .game import opponent_of
from .linalg import is_schur_stable, solve_control_dare, solve_filter_dare, spectral_radius, with_blas_threads
from .strategy import BeliefModel, LinearStrategy

__all__ = ["AugmentedSystem", "augmented_system", "best_response"]


@dataclass(frozen=True, eq=False)
class AugmentedSystem:
    """The linear system on ``X = [x; xi_1; ...]`` seen by a responder, or the closed loop.

    ``X+ = A X + B u + N noise``, ``y = C X + v``, stage cost ``X'QX + u'Ru`` (signs of J),
    ``cov(noise) = noise_cov``.  ``B``, ``C`` and ``R`` are None when there is no responder.
    """

    A: np.ndarray
    B: np.ndarray | None
    C: np.ndarray | None
    N: np.ndarray
    noise_cov: np.ndarray
    Q: np.ndarray
    R: np.ndarray | None


def block_diag(*blocks):
    """Block-diagonal matrix of 2-D blocks (empty blocks allowed); scipy's is slow for small ones."""
    rows = sum(b.shape[0] for b in blocks)
    cols = sum(b.shape[1] for b in blocks)
    out = np.zeros((rows, cols))
    r = c = 0
    for b in blocks:
        out[r:r + b.shape[0], c:c + b.shape[1]] = b
        r, c = r + b.shape[0], c + b.shape[1]
    return out


def augmented_system(game, responder, fixed):
    """System faced by ``responder`` when the players in ``fixed`` play fixed strategies.

    Parameters
    ----------
    game : LQGame
    responder : {"min", "max"} or None
        The best-responding player; None builds the closed loop of ``fixed`` alone.
    fixed : sequence of (player, LinearStrategy)
        The players whose strategies are fixed, in the order their internal states
        are stacked after ``x``.

    Returns
    -------
    AugmentedSystem
        With, for fixed players j, l (DESIGN §3),
        ``A = [[A, B_j H_j], [G_j C_j, F_j + ...]]`` and off-diagonal blocks
        ``G_j D_jl H_l`` for feedthrough between fixed players,
        ``B = [B_i; G_j D_ji]``, ``C = [C_i, D_ij H_j]``,
        ``N = blockdiag(I, G_j)``, ``noise_cov = blockdiag(W, V_j)``,
        ``Q = blockdiag(Q, H_j' R_j H_j)``.
    """
    n = game.n
    orders = [s.order for _, s in fixed]
    starts = np.concatenate([[n], n + np.cumsum(orders)]).astype(int)
    blocks = [slice(int(starts[j]), int(starts[j + 1])) for j in range(len(fixed))]
    size = int(starts[-1])
    A = np.zeros((size, size))
    A[:n, :n] = game.A
    for j, (pj, sj) in enumerate(fixed):
        view = game.player(pj)
        A[:n, blocks[j]] = view.B @ sj.H
        A[blocks[j], :n] = sj.G @ view.C
        A[blocks[j], blocks[j]] = sj.F
        for l, (pl, sl) in enumerate(fixed):
            if l != j:
                A[blocks[j], blocks[l]] = sj.G @ game.feedthrough(pj, pl) @ sl.H
    N = block_diag(np.eye(n), *[s.G for _, s in fixed])
    noise_cov = block_diag(game.W, *[game.player(p).V for p, _ in fixed])
    Q = block_diag(game.Q, *[s.H.T @ game.player(p).R @ s.H for p, s in fixed])
    if responder is None:
        return AugmentedSystem(A, None, None, N, noise_cov, Q, None)
    me = game.player(responder)
    B = np.vstack([me.B] + [s.G @ game.feedthrough(p, responder) for p, s in fixed])
    C = np.hstack([me.C] + [game.feedthrough(responder, p) @ s.H for p, s in fixed])
    return AugmentedSystem(A, B, C, N, noise_cov, Q, me.R)


@with_blas_threads
def best_response(game, player, opponent):
    """The LQG best response of ``player`` to the fixed ``opponent`` strategy.

    Solves the control DARE (gain K, cost-to-go P) and the filter DARE (predictor
    gain L, a-priori covariance Sigma) of the augmented model; the maximiser's
    problem is solved as "minimise -J".  The best response is optimal among *all*
    policies acting on the player's measurements up to t-1.

    Parameters
    ----------
    game : LQGame
    player : {"min", "max"}
    opponent : LinearStrategy
        The other player's strategy.

    Returns
    -------
    LinearStrategy
        Of order ``n + opponent.order``, with its :class:`BeliefModel` in ``.model``;
        ``.model.cost`` is the best responder's optimal J,
        ``tr(P N W N') + tr(Sigma K'(R + B'PB) K)`` (LQG separation formula).

    Raises
    ------
    UnboundedGameError
        If the responder's value is unbounded: for the maximiser, ``R2 + B'PB`` is not
        negative definite (paper, Section III-B: R2 not negative enough), or its open-loop
        model is unstable (leaving an unstable mode alone already drives J to +inf);
        for the minimiser, ``R1 + B'PB`` is not positive definite (its state weight is
        indefinite from iteration 2 on); for either player with a stable model, the
        Riccati equation has no stabilising solution (by the discrete KYP lemma the Popov
        function is then not positive: a sinusoidal input has a net gain).
    RiccatiError
        If a Riccati equation has no acceptable stabilising solution.
    InvalidGameError
        If ``opponent`` does not fit the other player's dimensions.

    Notes
    -----
    Paper equations (K1_k)-(Sigma1_k) and (K2_k)-(Sigma2_k); the paper's cost formula
    ``Tr(P~ W~)`` on the responder's own closed loop is checked against this one in the
    tests.
    """
    other = opponent_of(player)
    opponent.check_for(game, other)
    system = augmented_system(game, player, [(other, opponent)])
    sign = game.player(player).sign
    try:
        return _lqg(system, player, sign, game.player(player).V, opponent)
    except SolverError as exc:
        exc.located(player=player)
        raise


def _lqg(system, player, sign, V, opponent=None):
    A, B, C = system.A, system.B, system.C
    stable = is_schur_stable(A)
    if sign < 0 and not stable:
        raise UnboundedGameError(
            "the maximiser's value is unbounded: its open-loop model is unstable (spectral radius "
            f"{spectral_radius(A):.6g} >= 1), so leaving the unstable mode alone drives J to +infinity "
            "(with first='max' the game's A must be stable)",
            matrix="Abar",
        )
    try:
        control = solve_control_dare(A, B, sign * system.Q, sign * system.R, name="P")
    except NoStabilisingSolutionError:
        if not stable:
            raise
        # discrete KYP lemma: for a stable model a stabilising solution with
        # sign (R + B'PB) > 0 exists iff the Popov function is positive on the unit circle
        raise UnboundedGameError(
            f"the {_ROLE[player]}'s value is unbounded: its model is stable but the Riccati equation has "
            "no stabilising solution, so at some frequency a sinusoidal input gains more than it "
            f"pays{_R2_HINT[player]}",
            matrix="P",
        ) from None
    _check_bounded(player, control.M)
    P = sign * control.X
    M = sign * control.M  # R + B'PB in the sign of J
    process_cov = system.N @ system.noise_cov @ system.N.T
    Sigma, L, _ = solve_filter_dare(A, C, process_cov, V, name="Sigma")
    K = control.K
    cost = float(np.trace(P @ process_cov) + np.trace(Sigma @ K.T @ M @ K))
    model = BeliefModel(
        player=player, A=A, B=B, C=C, N=system.N, noise_cov=system.noise_cov, V=V,
        Q=system.Q, R=system.R, K=K, L=L, P=P, Sigma=Sigma, cost=cost, opponent=opponent,
    )
    return LinearStrategy.from_belief_filter(A, B, C, K, L, player=player, model=model)


_ROLE = {"min": "minimiser", "max": "maximiser"}
_R2_HINT = {"min": " (the maximiser's inputs are rewarded too much: make R2 more negative)",
            "max": " (R2 is not negative enough)"}


def _check_bounded(player, M):
    """``M = sign (R + B'PB)`` must be positive definite (R + B'PB < 0 for the maximiser)."""
    eig = np.linalg.eigvalsh(M)
    if eig[0] > 0:
        return
    if player == "max":
        raise UnboundedGameError(
            "the maximiser's value is unbounded: R2 + B'PB must be negative definite "
            f"(R2 is not negative enough); its largest eigenvalue is {-eig[0]:.6g}",
            matrix="R2 + B'PB",
        )
    raise UnboundedGameError(
        "the minimiser's value is unbounded below: R1 + B'PB must be positive definite; "
        f"its smallest eigenvalue is {eig[0]:.6g}",
        matrix="R1 + B'PB",
    )
