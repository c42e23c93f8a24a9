"""Textbook LQG, Monte Carlo of the raw two-player equations, and brute-force history policies.

Nothing here imports beliefgames' solvers or its augmented-system construction:

* :func:`textbook_lqg` computes a Kalman predictor and LQR gain by iterating the Riccati
  difference equations to convergence (no algebraic Riccati solver).
* :func:`monte_carlo_cost` simulates the real closed loop (state, both players' internal
  states, all noises) from the game equations of DESIGN §1.
"""

from __future__ import annotations

import numpy as np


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
    ``xi+ = F xi + G y``, ``u = H xi`` (u at time t depends on y up to t-1; with a feedthrough J
    see :func:`monte_carlo_feedthrough`, which this is for J = 0), starting at zero, discarding
    ``burn_in`` steps.  Returns (mean, standard error across runs).
    """
    return monte_carlo_feedthrough(g, s_min, s_max, runs=runs, steps=steps, burn_in=burn_in, seed=seed)


def _psd_factor(M):
    lam, U = np.linalg.eigh(M)
    return U * np.sqrt(np.clip(lam, 0.0, None))


def textbook_filter_lqg(A, B, C, Q, R, W, V, steps=20000, tol=1e-15):
    """Current-estimate LQG (u_t = K xhat_{t|t}) from the finite-horizon recursions run long.

    The regulator and the a-priori covariance are those of :func:`textbook_lqg` (the same Riccati
    difference equations); the filter adds the measurement update ``M = S C'(C S C' + V)^-1`` and
    ``S_post = (I - M C) S``.  Returns ``K, M, P, S`` and the stationary stage cost
    ``tr(P W) + tr(K'(R + B'PB) K S_post)``.
    """
    K, _, P, S = textbook_lqg(A, B, C, Q, R, W, V, steps=steps, tol=tol)
    M = S @ C.T @ np.linalg.inv(C @ S @ C.T + V)
    S_post = (np.eye(A.shape[0]) - M @ C) @ S
    cost = float(np.trace(P @ W) + np.trace(K.T @ (R + B.T @ P @ B) @ K @ S_post))
    return K, M, P, S, cost


def monte_carlo_feedthrough(g, s_min, s_max, runs=400, steps=3000, burn_in=300, seed=0):
    """Like :func:`monte_carlo_cost`, for strategies ``u = H xi + J y`` that act on their newest
    measurement: each step solves ``u1 = H1 xi1 + J1 (C1 x + D12 u2 + v1)``,
    ``u2 = H2 xi2 + J2 (C2 x + D21 u1 + v2)`` for both inputs at once."""
    rng = np.random.default_rng(seed)
    cw, c1, c2 = (_psd_factor(M) for M in (g.W, g.V1, g.V2))
    J1 = np.zeros((g.m1, g.p1)) if s_min.J is None else s_min.J
    J2 = np.zeros((g.m2, g.p2)) if s_max.J is None else s_max.J
    loop = np.block([[np.eye(g.m1), -J1 @ g.D12], [-J2 @ g.D21, np.eye(g.m2)]])
    x = np.zeros((runs, g.n))
    xi1, xi2 = np.zeros((runs, s_min.order)), np.zeros((runs, s_max.order))
    total = np.zeros(runs)
    for t in range(steps):
        v1 = rng.standard_normal((runs, g.p1)) @ c1.T
        v2 = rng.standard_normal((runs, g.p2)) @ c2.T
        rhs = np.hstack([xi1 @ s_min.H.T + (x @ g.C1.T + v1) @ J1.T, xi2 @ s_max.H.T + (x @ g.C2.T + v2) @ J2.T])
        u = np.linalg.solve(loop, rhs.T).T
        u1, u2 = u[:, :g.m1], u[:, g.m1:]
        y1 = x @ g.C1.T + u2 @ g.D12.T + v1
        y2 = x @ g.C2.T + u1 @ g.D21.T + v2
        if t >= burn_in:
            total += (np.einsum("ri,ij,rj->r", x, g.Q, x) + np.einsum("ri,ij,rj->r", u1, g.R1, u1)
                      + np.einsum("ri,ij,rj->r", u2, g.R2, u2))
        x = x @ g.A.T + u1 @ g.B1.T + u2 @ g.B2.T + rng.standard_normal((runs, g.n)) @ cw.T
        xi1 = xi1 @ s_min.F.T + y1 @ s_min.G.T
        xi2 = xi2 @ s_max.F.T + y2 @ s_max.G.T
    per_run = total / (steps - burn_in)
    return float(per_run.mean()), float(per_run.std(ddof=1) / np.sqrt(runs))


# --- finite horizon: exact costs of linear policies of the measurement history -----------------

class _Affine:
    """A scalar signal ``a + b . zeta`` with zeta standard normal (independent entries)."""

    def __init__(self, a, b):
        self.a, self.b = float(a), np.asarray(b, dtype=float)

    def __add__(self, o):
        return _Affine(self.a + o.a, self.b + o.b)

    def scale(self, c):
        return _Affine(c * self.a, c * self.b)

    def second_moment(self):
        return self.a**2 + float(self.b @ self.b)


def _scalar(M):
    return float(np.asarray(M, dtype=float).reshape(-1)[0])


def history_policy_cost(g, responder, policy, opponent, information="predictor"):
    """Exact expected total cost J (of the zero-sum game) when ``responder`` plays the linear policy
    ``u_t = c_t + sum_s k[t][s] y_s`` (s < t, or s <= t for ``information="filter"``) against the fixed
    strategy ``opponent``, in a *scalar* finite-horizon LQGame (n = m = p = 1).

    Independent of the library's recursions: every signal is written as an affine function of the
    standard-normal vector of all primitive randomness (x0, w_t, v1_t, v2_t), built by running the
    game equations forward; the cost is the sum of second moments.  ``policy = (c, k)``.
    """
    T = g.horizon
    c, k = policy
    dim = 1 + 3 * T
    e = np.eye(dim)
    sw, s1, s2, s0 = (np.sqrt(_scalar(M)) for M in (g.W, g.V1, g.V2, g.X0))
    A, B1, B2, C1, C2 = (_scalar(M) for M in (g.A, g.B1, g.B2, g.C1, g.C2))
    D12, D21 = _scalar(g.D12), _scalar(g.D21)
    Q, R1, R2, Qf = (_scalar(M) for M in (g.Q, g.R1, g.R2, g.Qf))
    x = _Affine(_scalar(g.x0_mean), s0 * e[0])
    q = opponent.order
    x0v = opponent.xi0 if opponent.xi0 is not None else np.zeros(q)
    xi = [_Affine(x0v[i], np.zeros(dim)) for i in range(q)]
    history, total = [], 0.0

    def stage(M, t):
        M = np.asarray(M, dtype=float)
        return M[t] if M.ndim == 3 else M

    for t in range(T):
        w, v1, v2 = sw * e[1 + t], s1 * e[1 + T + t], s2 * e[1 + 2 * T + t]
        Ho = stage(opponent.H, t)
        u_opp = _Affine(0.0, np.zeros(dim))
        for i in range(q):
            u_opp = u_opp + xi[i].scale(Ho[0, i])
        # the responder's measurement (the opponent acts on y up to t-1 only: no J here)
        if responder == "min":
            y_me = x.scale(C1) + u_opp.scale(D12) + _Affine(0.0, v1)
        else:
            y_me = x.scale(C2) + u_opp.scale(D21) + _Affine(0.0, v2)
        usable = history + ([y_me] if information == "filter" else [])
        u_me = _Affine(c[t], np.zeros(dim))
        for s, y in enumerate(usable):
            u_me = u_me + y.scale(k[t][s])
        u1, u2 = (u_me, u_opp) if responder == "min" else (u_opp, u_me)
        y_opp = x.scale(C2) + u1.scale(D21) + _Affine(0.0, v2) if responder == "min" else \
            x.scale(C1) + u2.scale(D12) + _Affine(0.0, v1)
        total += Q * x.second_moment() + R1 * u1.second_moment() + R2 * u2.second_moment()
        history.append(y_me)
        x = x.scale(A) + u1.scale(B1) + u2.scale(B2) + _Affine(0.0, w)
        Fo, Go = stage(opponent.F, t), stage(opponent.G, t)
        xi = [sum((xi[j].scale(Fo[i, j]) for j in range(q)), y_opp.scale(Go[i, 0])) for i in range(q)]
    return total + Qf * x.second_moment()


def best_history_policy(g, responder, opponent, information="predictor", starts=6, seed=0):
    """Minimise (the minimiser) or maximise (the maximiser) :func:`history_policy_cost` over all linear
    policies of the measurement history by direct numerical optimisation (BFGS from several starts)."""
    from scipy.optimize import minimize

    T = g.horizon
    shape = [t + (1 if information == "filter" else 0) for t in range(T)]
    size = T + sum(shape)
    sign = 1.0 if responder == "min" else -1.0

    def unpack(theta):
        c, rest, k = theta[:T], theta[T:], []
        for n in shape:
            k.append(rest[:n])
            rest = rest[n:]
        return c, k

    def objective(theta):
        return sign * history_policy_cost(g, responder, unpack(theta), opponent, information)

    rng = np.random.default_rng(seed)
    best = None
    for _ in range(starts):
        res = minimize(objective, 0.3 * rng.standard_normal(size), method="BFGS", options={"gtol": 1e-11})
        if best is None or res.fun < best.fun:
            best = res
    return sign * best.fun
