"""A straightforward transcription of the paper's best-response dynamics (scipy defaults).

This is the baseline the benchmarks compare beliefgames with, and an independent reference
for the tests: it follows the recursion of the paper's Section III literally (Abar_k^1,
Abar_k^2 built from the previous gains; the printed B̄¹K / L C̄ blocks read as B¹K, L C¹ so the
sizes fit, see DESIGN §3), solves every Riccati equation with scipy's default
``solve_discrete_are`` and computes each best responder's optimal cost with the paper's
Lyapunov formula ``Tr(P~ W~)`` and ``Tr(Sigma~ Q~)`` on its own closed loop (size 2N), by
scipy's default ``solve_discrete_lyapunov``.  It imports nothing from beliefgames and handles
D12 = D21 = 0 and first = "min" only, like the paper.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla


def _lqg_gains(A, B, C, Qbar, R, Wbar, V):
    P = sla.solve_discrete_are(A, B, Qbar, R)
    K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    S = sla.solve_discrete_are(A.T, C.T, Wbar, V)
    L = A @ S @ C.T @ np.linalg.inv(V + C @ S @ C.T)
    return K, L, P


def _paper_cost(A, B, C, K, L, F, Wcov, V, Qbar, R):
    """The paper's J* = Tr(P~ W~) = Tr(Sigma~ Q~) on the responder's own closed loop."""
    At = np.block([[A, B @ K], [L @ C, A + B @ K - L @ C]])
    Ft = sla.block_diag(F, L)
    Wt = Ft @ sla.block_diag(Wcov, V) @ Ft.T
    Qt = sla.block_diag(Qbar, K.T @ R @ K)
    Pt = sla.solve_discrete_lyapunov(At.T, Qt)
    St = sla.solve_discrete_lyapunov(At, Wt)
    return float(np.trace(Pt @ Wt)), float(np.trace(St @ Qt))


def paper_transcription(g, iterations):
    """Costs (J_k^{1*}, J_k^{2*}) for k = 1..iterations by the paper's equations (first='min').

    Returns a list of dicts with both costs from Tr(P~ W~) and from Tr(Sigma~ Q~), and the
    minimiser's and maximiser's gains K, L of each iteration.
    """
    A, B1, B2, C1, C2 = g.A, g.B1, g.B2, g.C1, g.C2
    n = g.n
    out = []
    prev2 = None  # (Abar2, Bbar2, Cbar2, K2, L2) of iteration k-1
    for _ in range(iterations):
        # --- minimiser (Section III-A for k = 1, Prop. 1 for k >= 2)
        if prev2 is None:
            Ab1, Bb1, Cb1 = A, B1, C1
            F1, W1cov, Qb1 = np.eye(n), g.W, g.Q
        else:
            Ab1, Bb1, Cb1, F1, W1cov, Qb1 = _belief_system(g, B1, C1, B2, C2, g.V2, g.R2, *prev2)
        K1, L1, _ = _lqg_gains(Ab1, Bb1, Cb1, Qb1, g.R1, F1 @ W1cov @ F1.T, g.V1)
        J1 = _paper_cost(Ab1, Bb1, Cb1, K1, L1, F1, W1cov, g.V1, Qb1, g.R1)
        # --- maximiser (Prop. 2), solved as "minimise -J"
        Ab2, Bb2, Cb2, F2, W2cov, Qb2 = _belief_system(g, B2, C2, B1, C1, g.V1, g.R1, Ab1, Bb1, Cb1, K1, L1)
        K2, L2, _ = _lqg_gains(Ab2, Bb2, Cb2, -Qb2, -g.R2, F2 @ W2cov @ F2.T, g.V2)
        J2 = _paper_cost(Ab2, Bb2, Cb2, K2, L2, F2, W2cov, g.V2, Qb2, g.R2)
        out.append({"J1": J1, "J2": J2, "K1": K1, "L1": L1, "K2": K2, "L2": L2})
        prev2 = (Ab2, Bb2, Cb2, K2, L2)
    return out


def _belief_system(g, Bi, Ci, Bj, Cj, Vj, Rj, Abj, Bbj, Cbj, Kj, Lj):
    """Paper Prop. 1/2: responder i's model given opponent j's last (Abar, Bbar, Cbar, K, L)."""
    q = Abj.shape[0]
    Ab = np.block([[g.A, Bj @ Kj], [Lj @ Cj, Abj + Bbj @ Kj - Lj @ Cbj]])
    Bb = np.vstack([Bi, np.zeros((q, Bi.shape[1]))])
    Cb = np.hstack([Ci, np.zeros((Ci.shape[0], q))])
    F = sla.block_diag(np.eye(g.n), Lj)
    Wcov = sla.block_diag(g.W, Vj)
    Qb = sla.block_diag(g.Q, Kj.T @ Rj @ Kj)
    return Ab, Bb, Cb, F, Wcov, Qb
