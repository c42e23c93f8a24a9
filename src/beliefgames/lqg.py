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

from .errors import InvalidGameError, NoStabilisingSolutionError, SolverError, UnboundedGameError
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
    F, G, H, J : ndarray
        The best response as a strategy ``xi+ = F xi + G y``, ``u = H xi + J y`` on ``xi = z``
        (predictor form: ``F = A + BK - L(C + DK)``, ``G = L``, ``H = K``, ``J`` None).
    filter_gain : ndarray or None
        The filter form's current-estimate gain ``Sigma C' (C Sigma C' + V)^-1``.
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
    G: np.ndarray
    H: np.ndarray
    J: np.ndarray | None = None
    filter_gain: np.ndarray | None = None

    def take(self, keep):
        """The sub-stack of the items ``keep`` (a boolean mask or indices)."""
        def cut(M):
            return None if M is None else M[keep]

        return LQGStack(K=self.K[keep], L=self.L[keep], P=self.P[keep], Sigma=self.Sigma[keep], M=self.M[keep],
                        cost=self.cost[keep], F=self.F[keep], ok=self.ok[keep], failures={}, G=self.G[keep],
                        H=self.H[keep], J=cut(self.J), filter_gain=cut(self.filter_gain))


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


def solve_regulator(A, B, Q, R, role=None, S=None, *, name="P"):
    """The regulator half of a best response, with the boundedness classification.

    Returns the :class:`~beliefgames.linalg.DareSolution` of ``min sum X'QX + 2X'Su + u'Ru`` (any Q);
    raises :class:`~beliefgames.errors.UnboundedGameError` when the value is unbounded below:
    ``R + B'PB`` not positive definite; or A stable but no stabilising solution (discrete KYP
    lemma: the Popov function is then negative somewhere on the unit circle, so a sinusoidal input
    gains more than it pays); or A unstable while Q is negative semidefinite.
    """
    stable = is_schur_stable(A)
    if not stable and _nonpositive(Q):
        raise _unstable_error(A, role)
    try:
        control = solve_control_dare(A, B, Q, R, S, name=name)
    except NoStabilisingSolutionError:
        if not stable:
            raise
        raise _popov_error(role) from None
    _check_bounded(control.M, role)
    return control


def _solve_item(system, j, role):
    """Item j's two Riccati equations with every check: (K, P, M, L, Sigma) or a SolverError."""
    s = system
    control = solve_regulator(s.A[j], s.B[j], s.Q[j], s.R[j], role, s.S[j])
    Sigma, L, _ = solve_filter_dare(s.A[j], s.C[j], s.process_cov[j], s.V[j], s.cross_cov[j], name="Sigma")
    return control.K, control.X, control.M, L, Sigma


def _fast(system, correlated):
    """Batched SDA for both DAREs with the fast checks; ``ok`` marks the items that passed."""
    A, B, C, Q, R = system.A, system.B, system.C, system.Q, system.R
    ok = np.ones(A.shape[0], dtype=bool)
    scale = np.max(np.abs(Q), axis=(1, 2))
    nonpositive = (scale > 0) & (np.linalg.eigvalsh(Q)[:, -1] <= 100 * Q.shape[1] * _EPS * scale)
    if nonpositive.any():  # such a responder facing an unstable model is unbounded: the item path says so
        ok &= ~nonpositive | (batched_radius_bound(A) < 1 - STABILITY_MARGIN)
    P, K, M, ok_c = batched_checked_dare(A, B, Q, R, system.S if correlated else None)
    ok &= ok_c & np.all(np.linalg.eigvalsh(M) > 0, axis=1)
    S, Kd, _, ok_f = batched_checked_dare(_T(A), _T(C), system.process_cov, system.V,
                                          system.cross_cov if correlated else None)
    return K, P, M, -_T(Kd), S, ok & ok_f


INFORMATION = ("predictor", "filter")


def solve_lqg(system, role=None, information="predictor"):
    """Best responses of a stack of faced systems (see the module notes).

    Parameters
    ----------
    system : FacedSystem
        With a leading batch axis (a single problem is a stack of one).
    role : {"min", "max"}, optional
        The responder's role in a zero-sum game, only for the wording of errors.
    information : {"predictor", "filter"}
        ``"predictor"``: u_t uses the measurements up to t-1 (the paper's class), ``u = K z`` with the
        predictor z; ``"filter"``: u_t uses y_t too, ``u = K xhat_{t|t} + K_e ehat_t`` (the current
        estimate, and the current noise's estimate where the cost or the dynamics couple u to it).

    Returns
    -------
    LQGStack

    Notes
    -----
    Both patterns share the two Riccati equations (the regulator's P and the predictor's Sigma).
    With ``M = R + B'PB``, ``Pi = blockdiag(Sigma, cov(e))`` and the innovation covariance
    ``Vbar = C Sigma C' + V``, the filter form adds the innovation gain
    ``K_nu = K Sigma C' Vbar^-1 + K_e cov(e) F' Vbar^-1`` with ``K_e = -M^-1 (Que + B'PN)``, and its value
    is the predictor value minus ``tr(M K_nu Vbar K_nu')``: what acting on the newest measurement is worth.
    """
    if information not in INFORMATION:
        raise InvalidGameError(f"information must be 'predictor' or 'filter', not {information!r}")
    A, B, C, D = system.A, system.B, system.C, system.D
    b = A.shape[0]
    correlated = system.Que is not None and (np.any(system.S) or np.any(system.Que) or np.any(system.cross_cov))
    if b == 1:  # the per-problem path (its single-matrix SDA was measured to pay, see linalg._sda)
        K = np.zeros(B.shape[:1] + B.shape[2:] + B.shape[1:2])
        P, M = np.zeros_like(A), np.zeros(B.shape[:1] + (B.shape[2],) * 2)
        L, S, ok = np.zeros_like(_T(C)), np.zeros_like(A), np.zeros(1, dtype=bool)
    else:
        K, P, M, L, S, ok = _fast(system, correlated)
    failures = {}
    for j in np.flatnonzero(~ok):  # the fully checked path decides these items
        try:
            K[j], P[j], M[j], L[j], S[j] = _solve_item(system, j, role)
        except SolverError as exc:
            failures[int(j)] = exc
            continue
        ok[j] = True
    Wp, noise = system.process_cov, system.noise_cov
    cost = np.einsum("bij,bji->b", P, Wp) + np.einsum("bij,bji->b", S, _T(K) @ M @ K)
    if system.Qee is not None and np.any(system.Qee):
        cost = cost + np.einsum("bij,bji->b", system.Qee, noise)
    if information == "predictor":
        F, G, H, J, Lx = A + B @ K - L @ (C + D @ K), L, K, None, None
    else:
        F, G, H, J, Lx, gain = _filter_form(system, K, P, M, L, S, ok, failures)
        cost = cost - gain
    return LQGStack(K=K, L=L, P=P, Sigma=S, M=M, cost=cost, F=F, ok=ok, failures=failures, G=G, H=H, J=J,
                    filter_gain=Lx)


def _filter_form(system, K, P, M, L, Sigma, ok, failures):
    """Gains of the current-estimate controller and the value it gains over the predictor form."""
    A, B, C, D, N, Fn, noise = system.A, system.B, system.C, system.D, system.N, system.F, system.noise_cov
    Vbar = C @ Sigma @ _T(C) + system.V
    Vinv = np.linalg.inv(Vbar)
    Lx = Sigma @ _T(C) @ Vinv  # xhat_{t|t} = z + Lx nu: the current-estimate (filter) gain
    Knu = K @ Lx
    if system.Que is not None:
        coupling = system.Que + _T(B) @ P @ N  # u's weight on the current noise, directly and through P
        if np.any(coupling):
            Ke = -np.linalg.solve(M, coupling)
            Knu = Knu + Ke @ noise @ _T(Fn) @ Vinv
    gain = np.einsum("bij,bji->b", M @ Knu @ Vbar, _T(Knu))
    loop = np.eye(K.shape[1]) + Knu @ D  # the responder's own algebraic loop: y_t depends on u_t through D
    rcond = np.array([1.0 / np.linalg.cond(x) if np.all(np.isfinite(x)) else 0.0 for x in loop])
    for j in np.flatnonzero(ok & ~(rcond > 1e-10)):
        failures[int(j)] = UnboundedGameError(
            "its filter-form best response is not implementable: its input would enter its own newest "
            f"measurement through the others' feedthrough with I + K_nu D singular (rcond {rcond[j]:.1e})",
            matrix="I + K_nu D")
        ok[j] = False
    Delta = np.linalg.inv(np.where(ok[:, None, None], loop, np.eye(K.shape[1])))
    H = Delta @ (K - Knu @ C)
    J = Delta @ Knu
    BLD = B - L @ D
    F = A - L @ C + BLD @ H
    G = L + BLD @ J
    return F, G, H, J, Lx, gain
