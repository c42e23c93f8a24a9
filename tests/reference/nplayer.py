"""Independent N-player reference (test oracle), written from the game equations only.

Game (stationary, infinite-horizon average cost), players in dict order::

    x[t+1]  = A x + sum_i B_i u_i + w,                  w   ~ N(0, W)
    y_i[t]  = C_i x + sum_{j != i} D_ij u_j + v_i,        v_i ~ N(0, V_i)
    J_i     = lim 1/T E sum_t ( x' Q_i x + sum_j u_j' R_ij u_j )

Strategy of player j (predictor form, u_t depends on y up to t-1)::

    xi_j[t+1] = F_j xi_j + G_j y_j,     u_j = H_j xi_j          (order q_j = F_j.shape[0])

Only numpy and scipy are used; the Riccati solutions are obtained by iterating the
Riccati *difference* equations (no algebraic Riccati solver).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import block_diag, solve_discrete_lyapunov

STABLE = 1.0 - 1e-10


def _m(a):
    return np.atleast_2d(np.asarray(a, dtype=float))


def _R(pl, j, m_j):
    """R_ij (zero if missing)."""
    R = pl.get("R", {})
    return _m(R[j]) if j in R else np.zeros((m_j, m_j))


def _D(pl, j, m_j):
    """D_ij, the feedthrough of u_j into y_i (zero if missing)."""
    D = pl.get("D") or {}
    return _m(D[j]) if j in D else np.zeros((_m(pl["C"]).shape[0], m_j))


def reference_of(game):
    """The oracle tuple (A, W, players) of a game object (only its arrays are read: the players'
    B, C, V, Q, R, D by name, as in DESIGN §8; a zero-sum game's maximiser minimises -J)."""
    players = {name: {"B": np.array(s.B), "C": np.array(s.C), "V": np.array(s.V), "Q": np.array(s.Q),
                      "R": {j: np.array(M) for j, M in s.R.items()}, "D": {j: np.array(M) for j, M in s.D.items()}}
               for name, s in game.players.items()}
    return np.array(game.A), np.array(game.W), players


def zero_strategy(pl, n):
    """Order-0 strategy (u = 0): F 0x0, G 0xp, H mx0."""
    return (np.zeros((0, 0)), np.zeros((0, _m(pl["C"]).shape[0])), np.zeros((_m(pl["B"]).shape[1], 0)))


def _lyap_trace(Acl, Bn, Sn, M):
    """trace(M X) with X = Acl X Acl' + Bn Sn Bn', or None if Acl is not Schur stable."""
    if Acl.size and max(abs(np.linalg.eigvals(Acl))) >= STABLE:
        return None
    X = solve_discrete_lyapunov(Acl, Bn @ Sn @ Bn.T)
    return float(np.trace(M @ X))


def _psd_factor(M):
    """F with F F' = M (eigenvalues clipped at 0; works for singular M)."""
    lam, U = np.linalg.eigh(_m(M))
    return U * np.sqrt(np.clip(lam, 0.0, None))


def reference_costs(A, W, players, strategies):
    """Costs J_i of a full profile, or None if the joint closed loop is unstable.

    Joint state s = [x; xi_1; ...; xi_N], noise e = [w; v_1; ...; v_N] (cov blockdiag(W, V_j)):
        x+    = A x + sum_l B_l H_l xi_l + w
        xi_j+ = F_j xi_j + G_j (C_j x + sum_{l != j} D_jl H_l xi_l + v_j)
    Sigma = Acl Sigma Acl' + Bn E Bn',   J_i = tr(blockdiag(Q_i, H_l' R_il H_l) Sigma).
    """
    A, names = _m(A), list(players)
    n = A.shape[0]
    F, G, H = ({j: np.asarray(strategies[j][a], float) for j in names} for a in range(3))
    q = [F[j].shape[0] for j in names]
    p = [_m(players[j]["C"]).shape[0] for j in names]
    off = np.cumsum([n] + q)            # xi_j occupies rows off[k]:off[k+1]
    poff = np.cumsum([n] + p)           # v_j occupies noise columns poff[k]:poff[k+1]
    N = off[-1]
    Acl, Bn = np.zeros((N, N)), np.zeros((N, poff[-1]))
    Acl[:n, :n], Bn[:n, :n] = A, np.eye(n)
    for k, j in enumerate(names):
        sj = slice(off[k], off[k + 1])
        Acl[:n, sj] = _m(players[j]["B"]) @ H[j]
        Acl[sj, sj] += F[j]
        Acl[sj, :n] = G[j] @ _m(players[j]["C"])
        for kl, l in enumerate(names):
            if l != j:
                Dl = _D(players[j], l, H[l].shape[0])
                Acl[sj, off[kl]:off[kl + 1]] += G[j] @ Dl @ H[l]
        Bn[sj, poff[k]:poff[k + 1]] = G[j]
    E = block_diag(_m(W), *[_m(players[j]["V"]) for j in names])
    out = {}
    for i in names:
        M = block_diag(_m(players[i]["Q"]),
                       *[H[l].T @ _R(players[i], l, H[l].shape[0]) @ H[l] for l in names])
        out[i] = _lyap_trace(Acl, Bn, E, M)
        if out[i] is None:
            return None
    return out


def _riccati_iterate(step, X0, max_steps=200000, tol=1e-14):
    """Iterate X <- step(X) until ||X+ - X|| <= tol ||X+|| (Frobenius)."""
    X = X0
    for _ in range(max_steps):
        Xn = step(X)
        Xn = 0.5 * (Xn + Xn.T)
        if not np.all(np.isfinite(Xn)):
            break
        if np.linalg.norm(Xn - X) <= tol * max(np.linalg.norm(Xn), 1e-300):
            return Xn
        X = Xn
    raise RuntimeError("Riccati difference iteration did not converge (unbounded problem?)")


def responder_system(A, W, players, responder, strategies):
    """Linear system seen by `responder` r, state X = [x; xi_j (j != r, dict order)]:

        X+ = Abar X + Bbar u + Gw [w; v_j],     y_r = Cbar X + v_r,
        x+    = A x + sum_j B_j H_j xi_j + B_r u + w
        xi_j+ = F_j xi_j + G_j (C_j x + sum_{l != j, r} D_jl H_l xi_l + D_jr u + v_j)
        Cbar  = [C_r, D_rj H_j ...],  Qbar = blockdiag(Q_r, H_j' R_rj H_j),  R = R_rr.
    Returns (Abar, Bbar, Cbar, Wbar, V_r, Qbar, R) with Wbar = Gw blockdiag(W, V_j) Gw'.
    """
    A, n = _m(A), _m(A).shape[0]
    others = [j for j in players if j != responder]
    pr = players[responder]
    mr = _m(pr["B"]).shape[1]
    F = {j: np.asarray(strategies[j][0], float) for j in others}
    G = {j: np.asarray(strategies[j][1], float) for j in others}
    H = {j: np.asarray(strategies[j][2], float) for j in others}
    off = np.cumsum([n] + [F[j].shape[0] for j in others])
    p = [_m(players[j]["C"]).shape[0] for j in others]
    poff = np.cumsum([n] + p)
    N = off[-1]
    Ab, Bb, Gw = np.zeros((N, N)), np.zeros((N, mr)), np.zeros((N, poff[-1]))
    Ab[:n, :n], Bb[:n], Gw[:n, :n] = A, _m(pr["B"]), np.eye(n)
    Cb = np.zeros((_m(pr["C"]).shape[0], N))
    Cb[:, :n] = _m(pr["C"])
    for k, j in enumerate(others):
        sj = slice(off[k], off[k + 1])
        Ab[:n, sj] = _m(players[j]["B"]) @ H[j]
        Ab[sj, sj] += F[j]
        Ab[sj, :n] = G[j] @ _m(players[j]["C"])
        for kl, l in enumerate(others):
            if l != j:
                Ab[sj, off[kl]:off[kl + 1]] += G[j] @ _D(players[j], l, H[l].shape[0]) @ H[l]
        Bb[sj] = G[j] @ _D(players[j], responder, mr)
        Gw[sj, poff[k]:poff[k + 1]] = G[j]
        Cb[:, sj] = _D(pr, j, H[j].shape[0]) @ H[j]
    Wb = Gw @ block_diag(_m(W), *[_m(players[j]["V"]) for j in others]) @ Gw.T
    Qb = block_diag(_m(pr["Q"]), *[H[j].T @ _R(pr, j, H[j].shape[0]) @ H[j] for j in others])
    return Ab, Bb, Cb, Wb, _m(pr["V"]), Qb, _R(pr, responder, mr)


def reference_best_response(A, W, players, responder, strategies):
    """Optimal predictor-form LQG response of `responder` to the fixed `strategies`.

    Control Riccati  P <- Qbar + Abar'P Abar - Abar'P Bbar (R + Bbar'P Bbar)^-1 Bbar'P Abar  (P0 = Qbar)
    Filter Riccati   S <- Abar S Abar' + Wbar - Abar S Cbar'(V + Cbar S Cbar')^-1 Cbar S Abar' (S0 = Wbar)
    K = -(R + Bbar'P Bbar)^-1 Bbar'P Abar,   L = Abar S Cbar'(V + Cbar S Cbar')^-1,
    controller z+ = (Abar + Bbar K - L Cbar) z + L y,  u = K z.
    "value": Lyapunov on the loop [X; z] (X+ = Abar X + Bbar K z + noise, z+ = L Cbar X + F z + L v_r)
    with weight blockdiag(Qbar, K'R K); "value_separation" = tr(P Wbar) + tr(S K'(R + Bbar'P Bbar) K).
    """
    Ab, Bb, Cb, Wb, V, Qb, R = responder_system(A, W, players, responder, strategies)
    N = Ab.shape[0]
    P = _riccati_iterate(lambda P: Qb + Ab.T @ P @ Ab - Ab.T @ P @ Bb @ np.linalg.solve(
        R + Bb.T @ P @ Bb, Bb.T @ P @ Ab), Qb.copy())
    S = _riccati_iterate(lambda S: Ab @ S @ Ab.T + Wb - Ab @ S @ Cb.T @ np.linalg.solve(
        V + Cb @ S @ Cb.T, Cb @ S @ Ab.T), Wb.copy())
    RB = R + Bb.T @ P @ Bb
    if np.linalg.eigvalsh(0.5 * (RB + RB.T)).min() <= 0:
        raise RuntimeError("R + Bbar' P Bbar is not positive definite: problem unbounded")
    K = -np.linalg.solve(RB, Bb.T @ P @ Ab)
    L = np.linalg.solve(V + Cb @ S @ Cb.T, Cb @ S @ Ab.T).T   # V, Cb S Cb' symmetric
    Fz = Ab + Bb @ K - L @ Cb
    # own closed loop on [X; z], noise [process part of X (cov Wbar); v_r]
    Acl = np.block([[Ab, Bb @ K], [L @ Cb, Fz]])
    Bn = block_diag(np.eye(N), L)
    value = _lyap_trace(Acl, Bn, block_diag(Wb, V), block_diag(Qb, K.T @ R @ K))
    if value is None:
        raise RuntimeError("best-response closed loop is not Schur stable")
    return {"F": Fz, "G": L, "H": K, "K": K, "L": L, "P": P, "Sigma": S, "value": value,
            "value_separation": float(np.trace(P @ Wb) + np.trace(S @ K.T @ RB @ K))}


def reference_dynamics(A, W, players, rounds, schedule="sequential"):
    """Best-response dynamics from the all-zero profile.

    sequential: each round, players respond in dict order to the newest strategies of all others;
    simultaneous: each round, all respond to the previous round's profile, then all are replaced.
    One step dict per best response: k, player, value (and value_separation), orders, costs (of
    the profile after the step, or after the round for simultaneous; None if unstable), strategy.
    """
    n = _m(A).shape[0]
    prof = {j: zero_strategy(players[j], n) for j in players}
    steps = []
    for k in range(1, rounds + 1):
        base = dict(prof)                       # the profile answered in the simultaneous case
        for i in players:
            src = prof if schedule == "sequential" else base
            br = reference_best_response(A, W, players, i, {j: src[j] for j in players if j != i})
            prof[i] = (br["F"], br["G"], br["H"])
            step = {"k": k, "player": i, "value": br["value"],
                    "value_separation": br["value_separation"], "strategy": prof[i]}
            if schedule == "sequential":
                step["orders"] = {j: prof[j][0].shape[0] for j in players}
                step["costs"] = reference_costs(A, W, players, prof)
            steps.append(step)
        if schedule == "simultaneous":
            orders = {j: prof[j][0].shape[0] for j in players}
            costs = reference_costs(A, W, players, prof)
            for step in steps[-len(players):]:
                step["orders"], step["costs"] = orders, costs
    return steps


def reference_monte_carlo(A, W, players, strategies, runs=400, steps=3000, burn_in=300, seed=0):
    """Simulate the raw game equations over `runs` trajectories (all states start at 0).

    Per step: u_j = H_j xi_j (+ J_j y_j when a strategy is given as (F, G, H, J): then all inputs
    solve u_j = H_j xi_j + J_j (C_j x + sum_l D_jl u_l + v_j) jointly, by one dense linear solve);
    y_j = C_j x + sum_{l != j} D_jl u_l + v_j; stage costs summed for t >= burn_in;
    x+ = A x + sum B_j u_j + w; xi_j+ = F_j xi_j + G_j y_j.
    Returns name -> (mean of per-run time averages, standard error across runs).
    """
    rng = np.random.default_rng(seed)
    A, names = _m(A), list(players)
    cw = _psd_factor(W)
    cv = {j: _psd_factor(players[j]["V"]) for j in names}
    F, G, H = ({j: np.asarray(strategies[j][a], float) for j in names} for a in range(3))
    J = {j: (np.asarray(strategies[j][3], float) if len(strategies[j]) > 3 and strategies[j][3] is not None
             else np.zeros((H[j].shape[0], G[j].shape[1]))) for j in names}
    m = {j: H[j].shape[0] for j in names}
    off = dict(zip(names, np.cumsum([0] + [m[j] for j in names])[:-1], strict=True))
    big = np.eye(sum(m.values()))  # I - J D over all inputs
    for j in names:
        for l in names:
            if l != j:
                big[off[j]:off[j] + m[j], off[l]:off[l] + m[l]] -= J[j] @ _D(players[j], l, m[l])
    x = np.zeros((runs, A.shape[0]))
    xi = {j: np.zeros((runs, F[j].shape[0])) for j in names}
    tot = {i: np.zeros(runs) for i in names}
    for t in range(steps):
        v = {j: rng.standard_normal((runs, cv[j].shape[1])) @ cv[j].T for j in names}
        rhs = np.hstack([xi[j] @ H[j].T + (x @ _m(players[j]["C"]).T + v[j]) @ J[j].T for j in names])
        u_all = np.linalg.solve(big, rhs.T).T
        u = {j: u_all[:, off[j]:off[j] + m[j]] for j in names}
        y = {}
        for j in names:
            y[j] = x @ _m(players[j]["C"]).T + v[j]
            for l in names:
                if l != j:
                    y[j] += u[l] @ _D(players[j], l, u[l].shape[1]).T
        if t >= burn_in:
            for i in names:
                tot[i] += np.einsum("ri,ij,rj->r", x, _m(players[i]["Q"]), x)
                for l in names:
                    tot[i] += np.einsum("ri,ij,rj->r", u[l], _R(players[i], l, u[l].shape[1]), u[l])
        x = x @ A.T + sum(u[j] @ _m(players[j]["B"]).T for j in names) \
            + rng.standard_normal((runs, cw.shape[1])) @ cw.T
        xi = {j: xi[j] @ F[j].T + y[j] @ G[j].T for j in names}
    avg = {i: tot[i] / (steps - burn_in) for i in names}
    return {i: (float(avg[i].mean()), float(avg[i].std(ddof=1) / np.sqrt(runs))) for i in names}


def three_player_game():
    """Two pursuers p1, p2 (one coordinate each) and an evader e; e's measurement sees u_p1."""
    A = 0.95 * np.eye(2)
    W = np.eye(2)
    players = {
        "p1": {"B": [[0.5], [0.0]], "C": [[1.0, 0.0]], "V": [[1.0]], "Q": np.diag([1.0, 0.2]),
               "R": {"p1": [[1.0]]}},
        "p2": {"B": [[0.0], [0.5]], "C": [[0.0, 1.0]], "V": [[1.0]], "Q": np.diag([0.2, 1.0]),
               "R": {"p2": [[1.0]]}},
        "e": {"B": [[-0.5], [-0.5]], "C": [[1.0, 1.0]], "V": [[1.0]], "Q": -0.3 * np.eye(2),
              "R": {"e": [[4.0]]}, "D": {"p1": [[0.3]]}},
    }
    return A, W, _as_arrays(players)


def general_sum_game():
    """Two players a, b; Q_b indefinite, R_ba < 0, feedthrough both ways."""
    A = np.array([[0.6, 0.3], [-0.2, 0.7]])
    W = np.eye(2)
    players = {
        "a": {"B": [[1.0], [0.0]], "C": [[1.0, 0.0]], "V": [[0.5]], "Q": np.diag([1.0, 0.5]),
              "R": {"a": [[1.0]], "b": [[0.5]]}, "D": {"b": [[0.2]]}},
        "b": {"B": [[0.0], [1.0]], "C": [[0.0, 1.0]], "V": [[1.0]], "Q": np.diag([1.0, -0.3]),
              "R": {"b": [[2.0]], "a": [[-0.2]]}, "D": {"a": [[-0.3]]}},
    }
    return A, W, _as_arrays(players)


def _as_arrays(players):
    def conv(v):
        return {k: _m(w) for k, w in v.items()} if isinstance(v, dict) else _m(v)

    return {j: {k: conv(v) for k, v in pl.items()} for j, pl in players.items()}


def _self_check(A, W, players, rounds=4, schedule="sequential", verbose=True):
    """Run the dynamics and assert: value == value_separation (1e-9 rel), each value <= the
    responder's cost at the profile it answered, and every profile stable."""
    n = A.shape[0]
    answered = reference_costs(A, W, players, {j: zero_strategy(players[j], n) for j in players})
    steps = reference_dynamics(A, W, players, rounds, schedule)
    for idx, s in enumerate(steps):
        i = s["player"]
        rel = abs(s["value"] - s["value_separation"]) / abs(s["value"])
        assert rel < 1e-9, rel
        assert answered is None or s["value"] <= answered[i] + 1e-9 * abs(answered[i])
        assert s["costs"] is not None
        if verbose:
            print(f"{s['k']:>2} {i:>6} {s['value']:>14.8f} {rel:>12.1e}  {s['orders']}")
        if schedule == "sequential" or (idx + 1) % len(players) == 0:
            answered = s["costs"]
    return steps


if __name__ == "__main__":
    for title, game in (("three-player", three_player_game), ("general-sum", general_sum_game)):
        A, W, players = game()
        print(f"== {title} game, 4 rounds sequential ==")
        print(f"{'k':>2} {'player':>6} {'value':>14} {'rel(sep)':>12}  orders")
        steps = _self_check(A, W, players)
        prof1 = {s["player"]: s["strategy"] for s in steps[:len(players)]}
        exact, mc = reference_costs(A, W, players, prof1), reference_monte_carlo(A, W, players, prof1)
        print("   Monte Carlo (400 x 3000 steps) on the profile after round 1:")
        for i in players:
            z = (mc[i][0] - exact[i]) / mc[i][1]
            print(f"   {i:>3}: exact {exact[i]:9.5f}   mc {mc[i][0]:9.5f} +- {mc[i][1]:.5f}  ({z:+.2f} se)")
            assert abs(z) < 4
    A, W, players = general_sum_game()
    print("== general-sum game, 4 rounds simultaneous ==")
    _self_check(A, W, players, schedule="simultaneous")
    A, W, players = three_player_game()
    try:
        reference_dynamics(A, W, players, 1, "simultaneous")
    except RuntimeError as err:   # e against two idle pursuers: 4 - 0.3*0.5/0.05^2 < 0
        print("three-player simultaneous, round 1: RuntimeError as expected:", err)
