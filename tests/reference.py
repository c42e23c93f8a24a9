"""Independent reference implementations used to check beliefgames.

Nothing here imports beliefgames' solvers or its augmented-system construction:

* :func:`paper_transcription` follows the paper's recursion of Section III literally
  (Abar_k^1, Abar_k^2 built from the previous gains, scipy's default DARE) and computes each
  best responder's optimal cost with the paper's Lyapunov formula Tr(P~ W~) on its own
  closed loop (A~, F~).  It handles D12 = D21 = 0 only, like the paper.
* :func:`textbook_lqg` computes a Kalman predictor and LQR gain by iterating the Riccati
  difference equations to convergence (no algebraic Riccati solver).
* :func:`monte_carlo_cost` simulates the real closed loop (state, both players' internal
  states, all noises) from the game equations of DESIGN §1.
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
    for k in range(1, iterations + 1):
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


def textbook_lqg(A, B, C, Q, R, W, V, steps=20000, tol=1e-15):
    """Kalman predictor gain L and LQR gain K (u = K x) by Riccati recursions."""
    P = np.array(Q, dtype=float)
    S = np.array(W, dtype=float)
    for _ in range(steps):
        K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P_next = Q + A.T @ P @ (A + B @ K)
        L = A @ S @ C.T @ np.linalg.inv(V + C @ S @ C.T)
        S_next = W + (A - L @ C) @ S @ A.T
        done = (np.linalg.norm(P_next - P) <= tol * np.linalg.norm(P)
                and np.linalg.norm(S_next - S) <= tol * np.linalg.norm(S))
        P, S = 0.5 * (P_next + P_next.T), 0.5 * (S_next + S_next.T)
        if done:
            break
    K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    L = A @ S @ C.T @ np.linalg.inv(V + C @ S @ C.T)
    return K, L, P, S


def monte_carlo_cost(g, s_min, s_max, runs=400, steps=3000, burn_in=300, seed=0):
    """Average stage cost of the real closed loop, with its standard error.

    Simulates ``runs`` independent trajectories of DESIGN §1 with both strategies
    ``xi+ = F xi + G y``, ``u = H xi`` (u at time t depends on y up to t-1), starting at
    zero, discarding ``burn_in`` steps.  Returns (mean, standard error across runs).
    """
    rng = np.random.default_rng(seed)
    cw, c1, c2 = (_psd_factor(M) for M in (g.W, g.V1, g.V2))
    x = np.zeros((runs, g.n))
    xi1 = np.zeros((runs, s_min.order))
    xi2 = np.zeros((runs, s_max.order))
    total = np.zeros(runs)
    for t in range(steps):
        u1 = xi1 @ s_min.H.T
        u2 = xi2 @ s_max.H.T
        y1 = x @ g.C1.T + u2 @ g.D12.T + rng.standard_normal((runs, g.p1)) @ c1.T
        y2 = x @ g.C2.T + u1 @ g.D21.T + rng.standard_normal((runs, g.p2)) @ c2.T
        if t >= burn_in:
            total += (np.einsum("ri,ij,rj->r", x, g.Q, x) + np.einsum("ri,ij,rj->r", u1, g.R1, u1)
                      + np.einsum("ri,ij,rj->r", u2, g.R2, u2))
        x = x @ g.A.T + u1 @ g.B1.T + u2 @ g.B2.T + rng.standard_normal((runs, g.n)) @ cw.T
        xi1 = xi1 @ s_min.F.T + y1 @ s_min.G.T
        xi2 = xi2 @ s_max.F.T + y2 @ s_max.G.T
    per_run = total / (steps - burn_in)
    return float(per_run.mean()), float(per_run.std(ddof=1) / np.sqrt(runs))


def _psd_factor(M):
    lam, U = np.linalg.eigh(M)
    return U * np.sqrt(np.clip(lam, 0.0, None))
