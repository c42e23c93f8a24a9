"""The one LQG routine: a responder's optimal controller on the system it faces (DESIGN §3).

Given ``X+ = A X + B u + noise`` (covariance ``Wp``), ``y = C X + v`` (covariance ``V``) and the
responder's own stage cost ``X'QX + u'Ru``, the best response in the predictor class (u_t uses
y up to t-1) is the steady-state Kalman predictor ``z+ = A z + B u + L (y - C z)`` with the
regulator ``u = K z``:

* control DARE ``P = Q + A'PA - A'PB (R + B'PB)^-1 B'PA``, ``K = -(R + B'PB)^-1 B'PA``;
* filter DARE ``S = A S A' + Wp - A S C' (V + C S C')^-1 C S A'``, ``L = A S C' (V + C S C')^-1``;
* value ``J = tr(P Wp) + tr(S K'(R + B'PB) K)`` (LQG separation; no closed-loop Lyapunov equation).

The responder minimises its *own* cost, so Q may be indefinite (the zero-sum minimiser from the
second iteration on) or negative semidefinite (the zero-sum maximiser, who minimises -J).  Its
value is bounded only when the stabilising solution exists with ``R + B'PB`` positive definite
(paper, Section III-B: for the maximiser ``R2 + B'PB < 0``); failures are typed
(:class:`~beliefgames.errors.UnboundedGameError`, :class:`~beliefgames.errors.RiccatiError`).

The routine works on stacks of problems.  A single problem (a stack of one) goes straight to the
fully checked per-problem path; a larger stack is first solved by the batched kernels of
:mod:`beliefgames.linalg`, and every item that fails a fast check is handed to that same
per-problem path, so failures are classified identically whatever the stack.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import NoStabilisingSolutionError, SolverError, UnboundedGameError
from .linalg import (STABILITY_MARGIN, batched_checked_dare, batched_radius_bound, is_schur_stable,
                     solve_control_dare, solve_filter_dare, spectral_radius)
from .linalg import transpose as _T

__all__ = ["LQGStack", "solve_lqg", "solve_regulator"]

_EPS = np.finfo(float).eps


@dataclass(frozen=True, eq=False)
class LQGStack:
    """LQG solutions of a stack of problems; arrays are stacked over the items.

    Attributes
    ----------
    K, L, P, Sigma, M : ndarray
        Regulator gain, predictor gain, cost-to-go, a-priori error covariance and ``R + B'PB``.
    cost : (b,) ndarray
        The responder's optimal own cost of each item.
    F : ndarray
        ``A + B K - L C``, the controller's state matrix.
    ok : (b,) bool ndarray
        False for the items listed in ``failures`` (their other entries are meaningless).
    failures : dict
        item -> :class:`~beliefgames.errors.SolverError`.
    """

    K: np.ndarray
    L: np.ndarray
    P: np.ndarray
    Sigma: np.ndarray
    M: np.ndarray
    cost: np.ndarray
    F: np.ndarray
    ok: np.ndarray
    failures: dict


# -- wording: the zero-sum roles keep the paper's words (R2 not negative enough) ----------------
_ROLE = {"min": "minimiser", "max": "maximiser"}


def _who(role):
    return f"the {_ROLE[role]}'s value" if role in _ROLE else "its value"


def _nonpositive(Q):
    """True for a non-zero negative semidefinite weight (nothing the responder would avoid)."""
    scale = float(np.max(np.abs(Q))) if Q.size else 0.0
    return scale > 0 and np.linalg.eigvalsh(Q)[-1] <= 100 * Q.shape[0] * _EPS * scale


def _unstable_error(A, role):
    tail = (" (with first='max' the game's A must be stable)" if role == "max" else "")
    goal = "J to +infinity" if role == "max" else "its cost to -infinity"
    return UnboundedGameError(
        f"{_who(role)} is unbounded: its open-loop model is unstable (spectral radius {spectral_radius(A):.6g} >= 1) "
        f"and its state weight is negative semidefinite, so leaving the unstable mode alone drives {goal}{tail}",
        matrix="Abar")


def _popov_error(role):
    hint = {"min": " (the maximiser's inputs are rewarded too much: make R2 more negative)",
            "max": " (R2 is not negative enough)"}.get(role, "")
    return UnboundedGameError(
        f"{_who(role)} is unbounded: its model is stable but the Riccati equation has no stabilising solution, "
        f"so at some frequency a sinusoidal input gains more than it pays{hint}", matrix="P")


def _check_bounded(M, role):
    """``M = R + B'PB`` of the responder's own cost must be positive definite."""
    eig = np.linalg.eigvalsh(M)
    if eig[0] > 0:
        return
    if role == "max":
        raise UnboundedGameError(
            "the maximiser's value is unbounded: R2 + B'PB must be negative definite "
            f"(R2 is not negative enough); its largest eigenvalue is {-eig[0]:.6g}", matrix="R2 + B'PB")
    if role == "min":
        raise UnboundedGameError(
            "the minimiser's value is unbounded below: R1 + B'PB must be positive definite; "
            f"its smallest eigenvalue is {eig[0]:.6g}", matrix="R1 + B'PB")
    raise UnboundedGameError(
        "its value is unbounded below: R + B'PB (its own input weight plus the cost-to-go) must be positive "
        f"definite; its smallest eigenvalue is {eig[0]:.6g}", matrix="R + B'PB")


def solve_regulator(A, B, Q, R, role=None, *, name="P"):
    """The regulator half of a best response, with the boundedness classification.

    Returns the :class:`~beliefgames.linalg.DareSolution` of ``min sum X'QX + u'Ru`` (any Q);
    raises :class:`~beliefgames.errors.UnboundedGameError` when the value is unbounded below:
    ``R + B'PB`` not positive definite; or A stable but no stabilising solution (discrete KYP
    lemma: the Popov function is then negative somewhere on the unit circle, so a sinusoidal input
    gains more than it pays); or A unstable while Q is negative semidefinite.
    """
    stable = is_schur_stable(A)
    if not stable and _nonpositive(Q):
        raise _unstable_error(A, role)
    try:
        control = solve_control_dare(A, B, Q, R, name=name)
    except NoStabilisingSolutionError:
        if not stable:
            raise
        raise _popov_error(role) from None
    _check_bounded(control.M, role)
    return control


def _solve_item(A, B, C, Q, R, Wp, V, role):
    """One LQG problem with every check; returns (K, P, M, L, Sigma) or raises SolverError."""
    control = solve_regulator(A, B, Q, R, role)
    Sigma, L, _ = solve_filter_dare(A, C, Wp, V, name="Sigma")
    return control.K, control.X, control.M, L, Sigma


def _fast(A, B, C, Q, R, Wp, V):
    """Batched SDA for both DAREs with the fast checks; ``ok`` marks the items that passed."""
    ok = np.ones(A.shape[0], dtype=bool)
    scale = np.max(np.abs(Q), axis=(1, 2))
    nonpositive = (scale > 0) & (np.linalg.eigvalsh(Q)[:, -1] <= 100 * Q.shape[1] * _EPS * scale)
    if nonpositive.any():  # such a responder facing an unstable model is unbounded: the item path says so
        ok &= ~nonpositive | (batched_radius_bound(A) < 1 - STABILITY_MARGIN)
    P, K, M, ok_c = batched_checked_dare(A, B, Q, R)
    ok &= ok_c & np.all(np.linalg.eigvalsh(M) > 0, axis=1)
    S, Kd, _, ok_f = batched_checked_dare(_T(A), _T(C), Wp, V)
    return K, P, M, -_T(Kd), S, ok & ok_f


def solve_lqg(system, role=None):
    """Best responses of a stack of faced systems (see the module notes).

    Parameters
    ----------
    system : FacedSystem
        With a leading batch axis (a single problem is a stack of one).
    role : {"min", "max"}, optional
        The responder's role in a zero-sum game, only for the wording of errors.

    Returns
    -------
    LQGStack
    """
    A, B, C, Q, R, V = system.A, system.B, system.C, system.Q, system.R, system.V
    Wp = system.process_cov
    b = A.shape[0]
    if b == 1:  # the per-problem path (its single-matrix SDA was measured to pay, see linalg._sda)
        K = np.zeros(B.shape[:1] + B.shape[2:] + B.shape[1:2])
        P, M = np.zeros_like(A), np.zeros(B.shape[:1] + (B.shape[2],) * 2)
        L, S, ok = np.zeros_like(_T(C)), np.zeros_like(A), np.zeros(1, dtype=bool)
    else:
        K, P, M, L, S, ok = _fast(A, B, C, Q, R, Wp, V)
    failures = {}
    for j in np.flatnonzero(~ok):  # the fully checked path decides these items
        try:
            K[j], P[j], M[j], L[j], S[j] = _solve_item(A[j], B[j], C[j], Q[j], R[j], Wp[j], V[j], role)
        except SolverError as exc:
            failures[int(j)] = exc
            continue
        ok[j] = True
    cost = np.einsum("bij,bji->b", P, Wp) + np.einsum("bij,bji->b", S, _T(K) @ M @ K)
    return LQGStack(K=K, L=L, P=P, Sigma=S, M=M, cost=cost, F=A + B @ K - L @ C, ok=ok, failures=failures)
