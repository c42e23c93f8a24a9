"""Best responses: one LQG problem against the fixed strategies of all other players (DESIGN §3, §8).

Against fixed linear strategies a player faces a linear system whose state stacks the true
state and the others' internal states (their beliefs), built by
:func:`~beliefgames.system.faced_system`; its best response is the LQG controller of that
system (:func:`~beliefgames.lqg.solve_lqg`), computed for the player's own cost.  Against linear
strategies with Gaussian noise it is optimal among *all* policies acting on the player's
measurements up to t-1, so its value is exact.
"""

from __future__ import annotations

from .linalg import with_blas_threads
from .lqg import solve_lqg
from .strategy import BeliefModel, LinearStrategy, profile_of
from .system import FacedSystem, faced_system

__all__ = ["best_response", "zero_profile", "role_of", "as_stack", "response_at"]


def role_of(game, player):
    """``"min"``/``"max"`` for the first/second player of a zero-sum game (for error wording), else None."""
    if not game.zero_sum:
        return None
    return "min" if player == game.names[0] else "max"


def as_stack(system):
    """A single :class:`FacedSystem` as a stack of one (arrays get a leading axis)."""
    def one(M):
        return None if M is None else M[None]

    return FacedSystem(one(system.A), one(system.B), one(system.C), one(system.N), one(system.noise_cov),
                       one(system.V), one(system.Q), one(system.R), system.responder, system.fixed)


def response_at(system, solution, item, fixed):
    """Item ``item`` of a stacked LQG solution as a :class:`LinearStrategy` with its :class:`BeliefModel`.

    ``fixed`` is the tuple ``((name, LinearStrategy), ...)`` the responder answered.
    """
    j = item
    model = BeliefModel(
        player=system.responder, A=system.A[j], B=system.B[j], C=system.C[j], N=system.N[j],
        noise_cov=system.noise_cov[j], V=system.V[j], Q=system.Q[j], R=system.R[j], K=solution.K[j],
        L=solution.L[j], P=solution.P[j], Sigma=solution.Sigma[j], cost=float(solution.cost[j]), fixed=tuple(fixed),
    )
    return LinearStrategy(solution.F[j], solution.L[j], solution.K[j], player=system.responder, model=model)


@with_blas_threads
def best_response(game, player, profile):
    """The LQG best response of ``player`` to the fixed strategies of all other players.

    Solves the control DARE (gain K, cost-to-go P) and the filter DARE (predictor gain L,
    a-priori covariance Sigma) of the system the player faces, for its own cost (the zero-sum
    maximiser minimises -J).  The best response is optimal among *all* policies acting on the
    player's measurements up to t-1.

    Parameters
    ----------
    game : Game
    player : str
        The responder (``"min"`` or ``"max"`` in an :class:`~beliefgames.LQGame`).
    profile : mapping or LinearStrategy
        ``{name: LinearStrategy}`` for the other players (an entry for ``player`` is ignored),
        or, in a two-player game, the other player's strategy.

    Returns
    -------
    LinearStrategy
        Of order ``n + sum of the others' orders``, with its :class:`BeliefModel` in ``.model``;
        ``.model.cost`` is the responder's optimal own cost,
        ``tr(P N W N') + tr(Sigma K'(R + B'PB) K)`` (LQG separation formula).

    Raises
    ------
    UnboundedGameError
        If the responder's value is unbounded: ``R + B'PB`` of its own cost is not positive definite
        (for the zero-sum maximiser: ``R2 + B'PB`` not negative definite, paper Section III-B: R2 not
        negative enough); or its model is stable but the Riccati equation has no stabilising
        solution (by the discrete KYP lemma a sinusoidal input then has a net gain); or its model is
        unstable while its state weight is negative semidefinite (leaving the unstable mode alone
        pays without bound, e.g. the maximiser facing an unstable A).
    RiccatiError
        If a Riccati equation has no acceptable stabilising solution.
    InvalidGameError
        If a strategy does not fit its player's dimensions, or a player is missing.

    Notes
    -----
    Paper equations (K1_k)-(Sigma1_k) and (K2_k)-(Sigma2_k); the paper's cost formula
    ``Tr(P~ W~)`` on the responder's own closed loop is checked against this one in the tests.

    Examples
    --------
    >>> import beliefgames as bg
    >>> game = bg.examples.paper_game()
    >>> br = bg.best_response(game, "min", bg.LinearStrategy.zero("max", game))
    >>> br.order, round(br.model.cost, 10)
    (2, 3.2547759346)
    """
    game.check_player(player)
    fixed = profile_of(game, profile, exclude=player)
    system = as_stack(faced_system(game.data, [(j, s.F, s.G, s.H) for j, s in fixed], player))
    solution = solve_lqg(system, role_of(game, player))
    if solution.failures:
        raise solution.failures[0].located(player=player)
    return response_at(system, solution, 0, fixed)


def zero_profile(game):
    """Every player's order-0 strategy, ``{name: LinearStrategy}``."""
    return {name: LinearStrategy.zero(name, game) for name in game.names}

