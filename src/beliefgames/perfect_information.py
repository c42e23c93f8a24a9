"""The perfect-information benchmark: the same zero-sum game with full state feedback.

Both players see x_t exactly and play ``u1 = K1 x``, ``u2 = K2 x``.  The value solves the game
Riccati equation ``P = Q + A'PA - A'PB (R + B'PB)^-1 B'PA`` with ``B = [B1 B2]``,
``R = blockdiag(R1, R2)`` (Basar & Bernhard), and a saddle point exists when the stage game is
convex in u1 and concave in u2: ``R1 + B1'PB1 > 0`` and ``R2 + B2'PB2 < 0``, with
``A + B1 K1 + B2 K2`` stable.  Its ergodic value is ``tr(P W)``.  The *price of partial
information* is the partial-information value bracket minus this value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import NoStabilisingSolutionError, UnboundedGameError
from .linalg import solve_control_dare, with_blas_threads

__all__ = ["PerfectInformation", "perfect_information_game"]


@dataclass(frozen=True, eq=False)
class PerfectInformation:
    """Saddle point of the full-state-feedback game.

    Attributes
    ----------
    value : float
        ``tr(P W)``.
    P : ndarray
        Solution of the game Riccati equation.
    K_min, K_max : ndarray
        Saddle-point gains, ``u1 = K_min x``, ``u2 = K_max x``.
    residual : float
        Relative residual of the Riccati solution.
    """

    value: float
    P: np.ndarray
    K_min: np.ndarray
    K_max: np.ndarray
    residual: float


@with_blas_threads
def perfect_information_game(game):
    """Solve the perfect-information game and check the saddle-point conditions.

    Raises
    ------
    UnboundedGameError
        If there is no stabilising solution or a saddle-point condition fails (with full
        information the maximiser can then drive J to +infinity, or the minimiser to -infinity).
    """
    B = np.hstack([game.B1, game.B2])
    R = np.block([[game.R1, np.zeros((game.m1, game.m2))], [np.zeros((game.m2, game.m1)), game.R2]])
    try:
        sol = solve_control_dare(game.A, B, game.Q, R, name="P")
    except NoStabilisingSolutionError as exc:
        raise UnboundedGameError(f"the perfect-information game has no saddle point: {exc.condition}",
                                 matrix="P") from None
    P, m1 = sol.X, game.m1
    convex = np.linalg.eigvalsh(game.R1 + game.B1.T @ P @ game.B1)[0]
    concave = np.linalg.eigvalsh(game.R2 + game.B2.T @ P @ game.B2)[-1]
    if not convex > 0:
        raise UnboundedGameError("the perfect-information game has no saddle point: R1 + B1'PB1 must be positive "
                                 f"definite, its smallest eigenvalue is {convex:.6g}", matrix="R1 + B1'PB1")
    if not concave < 0:
        raise UnboundedGameError("the perfect-information game has no saddle point: R2 + B2'PB2 must be negative "
                                 f"definite (R2 is not negative enough with full information), its largest "
                                 f"eigenvalue is {concave:.6g}", matrix="R2 + B2'PB2")
    return PerfectInformation(value=float(np.sum(P * game.W)), P=P, K_min=sol.K[:m1], K_max=sol.K[m1:],
                              residual=sol.residual)
