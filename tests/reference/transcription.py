"""A straightforward transcription of the paper's best-response dynamics (scipy defaults).

This is the baseline the benchmarks compare beliefgames with, and an independent reference
for the tests: it follows the recursion of the paper's Section III literally (Abar_k^1,
Abar_k^2 built from the previous gains; the printed B̄¹K / L C̄ blocks read as B¹K, L C¹ so the
sizes fit, see DESIGN §3), solves every Riccati equation with scipy's default
``solve_discrete_are`` and computes each best responder's optimal cost with the paper's
Lyapunov formula ``Tr(P~ W~)`` and ``Tr(Sigma~ Q~)`` on its own closed loop (size 2N), by
scipy's default ``solve_discrete_lyapunov``.  It imports nothing from beliefgames.  Beyond the
paper it takes the feedthrough D12, D21 and either first responder (``first="max"``).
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


def paper_transcription(g, iterations, first="min"):
    """Costs (J_k^{1*}, J_k^{2*}) for k = 1..iterations by the paper's equations.

    ``first="min"`` is the paper's order (the minimiser answers the zero maximiser first);
    ``first="max"`` swaps the roles of Section III-A and Prop. 1/2 (the maximiser answers the zero
    minimiser first, then each answers the other's newest strategy).  ``D12`` / ``D21`` enter the
    belief systems as in DESIGN §3: the responder sees the opponent's input ``D_ij K_j ξ_j`` and its
    own input reaches the opponent's filter through ``L_j D_ji``.

    Returns a list of dicts with both costs from Tr(P~ W~) and from Tr(Sigma~ Q~) (``J1`` the
    minimiser's, ``J2`` the maximiser's) and both players' gains K, L of each iteration.
    """
    n = g.n
    player = {  # name: (B, C, V, R, sign of the cost it minimises, D from the other's input)
        "min": (g.B1, g.C1, g.V1, g.R1, 1.0, g.D12),
        "max": (g.B2, g.C2, g.V2, g.R2, -1.0, g.D21),
    }
    order = ("min", "max") if first == "min" else ("max", "min")
    out = []
    prev = None  # (name, Abar, Bbar, Cbar, K, L) of the last responder
    for _ in range(iterations):
        row = {}
        for name in order:
            B, C, V, R, sign, D = player[name]
            if prev is None:  # Section III-A: the answer to the zero strategy
                Ab, Bb, Cb, F, Wcov, Qb = g.A, B, C, np.eye(n), g.W, g.Q
            else:
                other = player[prev[0]]
                Ab, Bb, Cb, F, Wcov, Qb = _belief_system(g, B, C, D, other[0], other[1], other[2], other[3],
                                                         other[5], *prev[1:])
            K, L, _ = _lqg_gains(Ab, Bb, Cb, sign * Qb, sign * R, F @ Wcov @ F.T, V)
            J = _paper_cost(Ab, Bb, Cb, K, L, F, Wcov, V, Qb, R)
            key = "1" if name == "min" else "2"
            row.update({"J" + key: J, "K" + key: K, "L" + key: L})
            prev = (name, Ab, Bb, Cb, K, L)
        out.append(row)
    return out


def _belief_system(g, Bi, Ci, Dij, Bj, Cj, Vj, Rj, Dji, Abj, Bbj, Cbj, Kj, Lj):
    """Paper Prop. 1/2: responder i's model given opponent j's last (Abar, Bbar, Cbar, K, L).

    The opponent's filter is ``z+ = Abar_j z + Bbar_j u_j + L_j (y_j - Cbar_j z)``, ``u_j = K_j z``,
    with ``y_j = C_j x + D_ji u_i + v_j``; the responder measures ``y_i = C_i x + D_ij u_j + v_i``.
    """
    Ab = np.block([[g.A, Bj @ Kj], [Lj @ Cj, Abj + Bbj @ Kj - Lj @ Cbj]])
    Bb = np.vstack([Bi, Lj @ Dji])
    Cb = np.hstack([Ci, Dij @ Kj])
    F = sla.block_diag(np.eye(g.n), Lj)
    Wcov = sla.block_diag(g.W, Vj)
    Qb = sla.block_diag(g.Q, Kj.T @ Rj @ Kj)
    return Ab, Bb, Cb, F, Wcov, Qb
