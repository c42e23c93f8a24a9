"""Extended-precision Hankel singular values of a diagonal discrete-time system (test oracle).

System ``x[t+1] = A x + B u``, ``y = C x`` with ``A = diag(a)``, distinct real poles ``|a_i| < 1``.
Its Gramians are Cauchy-like matrices known in closed form (no Lyapunov solver)::

    P = A P A' + B B'   =>   P_ij = (B B')_ij / (1 - a_i a_j)
    Q = A' Q A + C' C   =>   Q_ij = (C' C)_ij / (1 - a_i a_j)

and the Hankel singular values are ``sqrt(eig(P Q)) = svd(Lq' Lp)`` with ``P = Lp Lp'``,
``Q = Lq Lq'`` (Cholesky).  Everything is done in mpmath at ``dps`` decimal digits, starting from
the double-precision data converted exactly, so the result is the HSV of the very matrices the
library is given, not of a rounded neighbour.  Only numpy (for the data) and mpmath are used.

With ``dps`` digits, values down to about ``10**-(dps/2)`` of the largest are correct to many
digits (the Cholesky factors lose about ``log10 cond(P)`` digits, and ``cond(P)`` is about the
square of the HSV decay); :func:`hankel_singular_values` checks this by recomputing at twice the
precision when ``check=True``.
"""

from __future__ import annotations

import mpmath
import numpy as np

__all__ = ["diagonal_gramians", "hankel_singular_values"]


def _mp(M):
    """mpmath matrix with the exact values of a float array (float -> mpf is exact)."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    return mpmath.matrix([[mpmath.mpf(float(x)) for x in row] for row in M])


def diagonal_gramians(a, B, C):
    """Controllability and observability Gramians ``(P, Q)`` of ``(diag(a), B, C)`` as mpmath
    matrices, from the closed form, at the current mpmath precision."""
    a = np.asarray(a, dtype=float).ravel()
    n = a.size
    if np.any(np.abs(a) >= 1):
        raise ValueError("the poles must lie in (-1, 1)")
    if np.unique(a).size != n:
        raise ValueError("the poles must be distinct")
    am, Bm, Cm = _mp(a[:, None]), _mp(B), _mp(C)
    if Bm.rows != n or Cm.cols != n:
        raise ValueError("B must have n rows and C n columns")
    BB = Bm * Bm.T
    CC = Cm.T * Cm
    P, Q = mpmath.matrix(n, n), mpmath.matrix(n, n)
    for i in range(n):
        for j in range(n):
            d = 1 - am[i, 0] * am[j, 0]
            P[i, j] = BB[i, j] / d
            Q[i, j] = CC[i, j] / d
    return P, Q


def _hsv(a, B, C, dps):
    with mpmath.workdps(dps):
        P, Q = diagonal_gramians(a, B, C)
        Lp, Lq = mpmath.cholesky(P), mpmath.cholesky(Q)
        s = mpmath.svd_r(Lq.T * Lp, compute_uv=False)
        return sorted((mpmath.mpf(x) for x in s), reverse=True)


def hankel_singular_values(a, B, C, *, dps=60, check=False):
    """Hankel singular values of ``(diag(a), B, C)``, descending, as a list of mpf.

    The Gramians must be positive definite (the system controllable and observable): the
    Cholesky factorisation fails otherwise.  With ``check=True`` the values are recomputed at
    ``2 dps`` digits and a ``ValueError`` is raised unless every value agrees to ``dps/4``
    relative digits (so the returned values are known to at least that many).
    """
    s = _hsv(a, B, C, dps)
    if check:
        t = _hsv(a, B, C, 2 * dps)
        with mpmath.workdps(2 * dps):
            worst = max(abs(x - y) / y for x, y in zip(s, t, strict=True))
        if worst > mpmath.mpf(10) ** (-dps // 4):
            raise ValueError(f"reference HSV not converged at {dps} digits (relative change {mpmath.nstr(worst, 3)})")
        s = t
    return s
