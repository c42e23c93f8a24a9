"""Every Riccati and Lyapunov solve of beliefgames, each followed by its checks.

This is the only module that calls a matrix-equation solver, so a faster solver
can replace scipy's without touching the callers.  Conventions (python-control's):

* ``solve_dlyap(A, Q)`` solves ``X = A X A' + Q`` (so ``solve_dlyap(A', Q)`` gives
  the observability orientation ``X = A' X A + Q``);
* ``solve_control_dare(A, B, Q, R)`` solves ``X = Q + A'XA - A'XB (R + B'XB)^-1 B'XA``
  and returns the gain of ``u = K x``, ``K = -(R + B'XB)^-1 B'XA`` (python-control's
  ``dare`` returns ``G = -K``);
* ``solve_filter_dare(A, C, W, V)`` solves the predictor-form filter equation
  ``S = A S A' + W - A S C' (V + C S C')^-1 C S A'`` and returns ``L = A S C' (V + C S C')^-1``
  for ``z+ = A z + ... + L (y - C z)``.

After each solve: finiteness, symmetry of the raw solution (relative), the relative
residual, and Schur stability of the closed loop.  A failed check raises
:class:`~beliefgames.errors.RiccatiError` or :class:`~beliefgames.errors.LyapunovError`
naming the matrix and the condition; nothing is printed, nothing returns NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .errors import LyapunovError, NoStabilisingSolutionError, RiccatiError

__all__ = [
    "RESIDUAL_RTOL",
    "STABILITY_MARGIN",
    "spectral_radius",
    "is_schur_stable",
    "symmetrize",
    "solve_dlyap",
    "solve_control_dare",
    "solve_filter_dare",
    "DareSolution",
]

#: Largest accepted relative residual of a Riccati or Lyapunov solution.
RESIDUAL_RTOL = 1e-9
#: A closed loop is called stable when its spectral radius is below 1 - STABILITY_MARGIN.
STABILITY_MARGIN = 1e-10
#: Largest accepted relative asymmetry of a solver's raw output.
SYMMETRY_RTOL = 1e-8

_NEWTON_STEPS = 4


def spectral_radius(A):
    """Largest eigenvalue modulus of a square matrix (0 for an empty one)."""
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def is_schur_stable(A, margin=STABILITY_MARGIN):
    """True when every eigenvalue of ``A`` lies strictly inside the unit circle."""
    return spectral_radius(A) < 1.0 - margin


def symmetrize(X):
    """The symmetric part ``(X + X')/2``."""
    return 0.5 * (X + X.T)


def _fro(X):
    return float(np.linalg.norm(X)) if X.size else 0.0


def _relative_asymmetry(X):
    scale = _fro(X)
    return _fro(X - X.T) / scale if scale > 0 else 0.0


def _lyapunov_residual(A, Q, X):
    AXA = A @ X @ A.T
    scale = _fro(X) + _fro(AXA) + _fro(Q)
    return _fro(X - AXA - Q) / scale if scale > 0 else 0.0


def solve_dlyap(A, Q, *, name="X"):
    """Solve the discrete Lyapunov equation ``X = A X A' + Q`` and check the solution.

    Parameters
    ----------
    A : (N, N) array_like
        Schur-stable matrix.
    Q : (N, N) array_like
        Symmetric right-hand side (need not be definite).
    name : str
        Name of the unknown, used in error messages.

    Returns
    -------
    X : (N, N) ndarray
        The symmetric solution.

    Raises
    ------
    LyapunovError
        If ``A`` is not Schur stable (the series ``sum A^k Q A'^k`` diverges), or the
        solution is not finite, or its relative residual exceeds ``RESIDUAL_RTOL``.
    """
    A = np.asarray(A, dtype=float)
    Q = symmetrize(np.asarray(Q, dtype=float))
    if A.shape[0] == 0:
        return np.zeros((0, 0))
    rho = spectral_radius(A)
    if not rho < 1.0 - STABILITY_MARGIN:
        raise LyapunovError(
            f"the Lyapunov equation {name} = A {name} A' + Q has no bounded solution: "
            f"A is not Schur stable (spectral radius {rho:.6g} >= 1)",
            matrix=name,
        )
    X = sla.solve_discrete_lyapunov(A, Q)
    if not np.all(np.isfinite(X)):
        raise LyapunovError("the Lyapunov solver returned non-finite entries", matrix=name)
    X = symmetrize(X)
    residual = _lyapunov_residual(A, Q, X)
    for _ in range(_NEWTON_STEPS):
        if residual <= RESIDUAL_RTOL:
            break
        # iterative refinement: the correction solves the same equation with the residual
        E = X - A @ X @ A.T - Q
        X = symmetrize(X - sla.solve_discrete_lyapunov(A, E))
        residual = _lyapunov_residual(A, Q, X)
    if residual > RESIDUAL_RTOL:
        raise LyapunovError(
            f"relative residual {residual:.2e} of {name} = A {name} A' + Q exceeds "
            f"{RESIDUAL_RTOL:.0e} (spectral radius of A {rho:.6g})",
            matrix=name,
        )
    return X


@dataclass(frozen=True, eq=False)
class DareSolution:
    """Stabilising solution of a control DARE with its gain.

    Attributes
    ----------
    X : ndarray
        The symmetric stabilising solution.
    K : ndarray
        Gain of ``u = K x``: ``K = -(R + B'XB)^-1 B'XA``.
    M : ndarray
        ``R + B'XB``, whose definiteness decides boundedness of the LQ problem.
    residual : float
        Relative residual of the solution.
    closed_loop_radius : float
        Spectral radius of ``A + B K``.
    """

    X: np.ndarray
    K: np.ndarray
    M: np.ndarray
    residual: float
    closed_loop_radius: float


def _dare_terms(A, B, Q, R, X):
    AXB = A.T @ X @ B
    M = symmetrize(R + B.T @ X @ B)
    K = -np.linalg.solve(M, AXB.T)
    AXA = A.T @ X @ A
    correction = AXB @ K  # = -A'XB M^-1 B'XA
    residual_matrix = X - (Q + AXA + correction)
    scale = _fro(X) + _fro(Q) + _fro(AXA) + _fro(correction)
    residual = _fro(residual_matrix) / scale if scale > 0 else 0.0
    return K, M, residual


def solve_control_dare(A, B, Q, R, *, name="P"):
    """Stabilising solution of ``X = Q + A'XA - A'XB (R + B'XB)^-1 B'XA``.

    ``Q`` and ``R`` may be indefinite (best responses against a maximiser have an
    indefinite state weight; the maximiser itself is solved as "minimise -J").
    Definiteness of ``R + B'XB`` is *not* required here; it is returned in
    :attr:`DareSolution.M` for the caller, whose boundedness condition it is.

    Raises
    ------
    NoStabilisingSolutionError
        If no stabilising solution is found.
    RiccatiError
        If the solution is not finite or not
        symmetric, its relative residual exceeds ``RESIDUAL_RTOL`` after Newton
        refinement, ``R + B'XB`` is singular, or ``A + BK`` is not Schur stable.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    Q = symmetrize(np.asarray(Q, dtype=float))
    R = symmetrize(np.asarray(R, dtype=float))
    try:
        X = sla.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise NoStabilisingSolutionError(
            f"no stabilising solution of the Riccati equation for {name} ({exc})", matrix=name
        ) from None
    if not np.all(np.isfinite(X)):
        raise RiccatiError("the Riccati solver returned non-finite entries", matrix=name)
    asym = _relative_asymmetry(X)
    if asym > SYMMETRY_RTOL:
        raise RiccatiError(
            f"the Riccati solution is not symmetric (relative asymmetry {asym:.1e})", matrix=name
        )
    X = symmetrize(X)
    try:
        K, M, residual = _dare_terms(A, B, Q, R, X)
        for _ in range(_NEWTON_STEPS):
            if residual <= RESIDUAL_RTOL:
                break
            X = _hewer_step(A, B, Q, R, K, name)
            K, M, residual = _dare_terms(A, B, Q, R, X)
    except np.linalg.LinAlgError:
        raise RiccatiError(f"R + B'{name}B is singular at the Riccati solution", matrix=name) from None
    if residual > RESIDUAL_RTOL:
        raise RiccatiError(
            f"relative residual {residual:.2e} of the Riccati equation exceeds {RESIDUAL_RTOL:.0e}",
            matrix=name,
        )
    radius = spectral_radius(A + B @ K)
    if not radius < 1.0 - STABILITY_MARGIN:
        raise RiccatiError(
            f"the Riccati solution is not stabilising: A + BK has spectral radius {radius:.6g}",
            matrix=name,
        )
    return DareSolution(X=X, K=K, M=M, residual=residual, closed_loop_radius=radius)


def _hewer_step(A, B, Q, R, K, name):
    """One Newton (Hewer) step: evaluate the policy ``u = Kx`` exactly."""
    Acl = A + B @ K
    return solve_dlyap(Acl.T, Q + K.T @ R @ K, name=name)


def solve_filter_dare(A, C, W, V, *, name="Sigma"):
    """Predictor-form steady-state Kalman filter of ``x+ = A x + w``, ``y = C x + v``.

    Returns
    -------
    Sigma : ndarray
        A-priori error covariance, ``S = A S A' + W - A S C' (V + C S C')^-1 C S A'``.
    L : ndarray
        Predictor gain ``L = A S C' (V + C S C')^-1``; ``A - L C`` is Schur stable.
    residual : float
        Relative residual.

    Raises
    ------
    RiccatiError
        As :func:`solve_control_dare`, for the dual equation.
    """
    A = np.asarray(A, dtype=float)
    C = np.asarray(C, dtype=float)
    dual = solve_control_dare(A.T, C.T, W, V, name=name)
    return dual.X, -dual.K.T, dual.residual
