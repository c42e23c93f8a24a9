"""Guards of behaviours that single-point bugs used to break silently (issue 22, items 1-3).

Each test compares the library with a computation written here from the game equations of DESIGN §8
only (no solver, no system builder of the library):

* :func:`_signals` writes every signal of a finite-horizon game (state, every input and measurement,
  the internal states) as an *affine function* ``a + Z zeta + M U`` of the vector ``zeta`` of all
  primitive randomness (x0, w_t, v_j,t; standard normal, independent) and of the stacked inputs ``U``
  of one free player (the responder), by running the equations forward.  The fixed players act
  as given, filter-form feedthrough ``u = H xi + J y`` and algebraic loops through ``D`` included.
* Expected costs are then exact sums of second moments: ``E[s'Ws] = a'Wa + tr(W Z Z')``.
* :func:`_by_brute_force` minimises the responder's cost over **every** causal affine policy of
  its purified measurement history (``u_t = c_t + sum_s K_ts ybar_s``, ``s < t`` in predictor form,
  ``s <= t`` in filter form, ``ybar`` = the measurement with the responder's own inputs removed,
  a one-to-one reparametrisation of policies linear in the measurements).  In that parametrisation
  the cost is an exact quadratic of the policy, so the optimum is one dense linear solve: the value
  of the best response over all policies (against linear strategies with Gaussian noise the optimum
  is linear), with nothing of the Kalman or Riccati recursions in it.
"""

from __future__ import annotations

import numpy as np
import pytest

import beliefgames as bg


# -- the exact dense computation ----------------------------------------------------------------

def _factor(M):
    """F with F F' = M for a positive semidefinite M."""
    lam, U = np.linalg.eigh(np.asarray(M, dtype=float))
    return U * np.sqrt(np.clip(lam, 0.0, None))


def _at(M, t):
    """A strategy matrix acting at stage t (a leading time axis, or the same at every stage)."""
    if M is None:
        return None
    M = np.asarray(M, dtype=float)
    return M[t] if M.ndim == 3 else M


class _Aff:
    """A random vector ``a + Z zeta + M U``."""

    def __init__(self, a, Z, M):
        self.a, self.Z, self.M = a, Z, M

    def __add__(self, other):
        return _Aff(self.a + other.a, self.Z + other.Z, self.M + other.M)

    def left(self, X):
        X = np.asarray(X, dtype=float)
        return _Aff(X @ self.a, X @ self.Z, X @ self.M)


def _stack(parts):
    return _Aff(*(np.concatenate([getattr(p, k) for p in parts]) for k in ("a", "Z", "M")))


def _signals(game, strategies, responder=None):
    """Run the equations of a finite-horizon game forward on affine signals.

    ``strategies[j]`` (a LinearStrategy, stationary or time-varying, with ``xi0`` or of order 0) for
    every player but ``responder``, whose inputs are the free variables ``U`` (stage-major).
    Returns ``(terms, ys)``: ``terms[i]`` the list of ``(signal, weight)`` of player i's total cost
    (``x_t'Q_i x_t``, ``u_j,t'R_ij u_j,t`` for t < T, and ``x_T'Qf_i x_T``); ``ys[t]`` the
    responder's measurement at stage t.
    """
    P, names, n, T = game.players, game.names, game.n, game.horizon
    m = {j: P[j].B.shape[1] for j in names}
    p = {j: P[j].C.shape[0] for j in names}
    fixed = [j for j in names if j != responder]
    mr = m[responder] if responder is not None else 0
    d = n + T * n + T * sum(p.values())
    cols = iter(range(d))

    def fresh(k, scale):  # a new block of primitive noise with covariance scale scale'
        idx = [next(cols) for _ in range(k)]
        Z = np.zeros((scale.shape[0], d))
        Z[:, idx] = scale
        return _Aff(np.zeros(scale.shape[0]), Z, np.zeros((scale.shape[0], T * mr)))

    def const(a):
        a = np.asarray(a, dtype=float).reshape(-1)
        return _Aff(a, np.zeros((a.size, d)), np.zeros((a.size, T * mr)))

    D = {(i, j): np.asarray(P[i].D[j], dtype=float) for i in names for j in P[i].D}
    x = const(game.x0_mean) + fresh(n, _factor(game.X0))
    xi = {j: const(strategies[j].xi0 if strategies[j].xi0 is not None else np.zeros(strategies[j].order))
          for j in fixed}
    terms = {i: [] for i in names}
    ys = []
    for t in range(T):
        v = {j: fresh(p[j], _factor(P[j].V)) for j in names}
        u = {}
        if responder is not None:
            M = np.zeros((mr, T * mr))
            M[:, t * mr:(t + 1) * mr] = np.eye(mr)
            u[responder] = _Aff(np.zeros(mr), np.zeros((mr, d)), M)
        # the fixed players' inputs at once: u_j = H_j xi_j + J_j (C_j x + sum_l D_jl u_l + v_j)
        sizes = np.cumsum([0] + [m[j] for j in fixed])
        loop = np.eye(sizes[-1])
        rhs = []
        for a, j in enumerate(fixed):
            s = strategies[j]
            H, J = _at(s.H, t), _at(s.J, t)
            part = xi[j].left(H)
            if J is not None:
                y_known = x.left(P[j].C) + v[j]
                if responder is not None and (j, responder) in D:
                    y_known = y_known + u[responder].left(D[(j, responder)])
                part = part + y_known.left(J)
                for c, l in enumerate(fixed):
                    if (j, l) in D:
                        loop[sizes[a]:sizes[a + 1], sizes[c]:sizes[c + 1]] -= J @ D[(j, l)]
            rhs.append(part)
        if fixed:
            solved = _stack(rhs).left(np.linalg.inv(loop))
            for a, j in enumerate(fixed):
                u[j] = _Aff(solved.a[sizes[a]:sizes[a + 1]], solved.Z[sizes[a]:sizes[a + 1]],
                            solved.M[sizes[a]:sizes[a + 1]])
        y = {}
        for j in names:
            y[j] = x.left(P[j].C) + v[j]
            for l in names:
                if (j, l) in D:
                    y[j] = y[j] + u[l].left(D[(j, l)])
        if responder is not None:
            ys.append(y[responder])
        for i in names:
            terms[i].append((x, P[i].Q))
            for j in names:
                if j in P[i].R:
                    terms[i].append((u[j], P[i].R[j]))
        w = fresh(n, _factor(game.W))
        nxt = x.left(game.A) + w
        for j in names:
            nxt = nxt + u[j].left(P[j].B)
        x = nxt
        for j in fixed:
            s = strategies[j]
            xi[j] = xi[j].left(_at(s.F, t)) + y[j].left(_at(s.G, t))
    for i in names:
        if P[i].Qf is not None:
            terms[i].append((x, P[i].Qf))
    return terms, ys


def _expected(terms):
    """``sum E[s'Ws]`` of signals without free inputs (M = 0 or U substituted)."""
    return float(sum(s.a @ W @ s.a + np.sum((W @ s.Z) * s.Z) for s, W in terms))


def exact_costs(game, profile):
    """Every player's exact expected total cost under a profile of (time-varying) linear strategies."""
    terms, _ = _signals(game, dict(profile))
    return {i: _expected(terms[i]) for i in game.names}


def _by_brute_force(game, responder, profile, information):
    """The least expected total cost of ``responder`` over every causal affine policy of its measurement
    history (see the module notes) against the others' strategies in ``profile``."""
    others = {j: s for j, s in profile.items() if j != responder}
    terms, ys = _signals(game, others, responder)
    T = game.horizon
    m, p = game.inputs(responder), game.measurements(responder)
    ybar = _Aff(np.concatenate([y.a for y in ys]), np.concatenate([y.Z for y in ys]), None)
    mask = np.zeros((T * m, T * p), dtype=bool)  # K_ts may be non-zero for s < t (predictor), s <= t (filter)
    for t in range(T):
        last = t + 1 if information == "filter" else t
        mask[t * m:(t + 1) * m, :last * p] = True
    size = T * m + int(mask.sum())

    def policy(theta):  # U = c + K ybar = U0 + Uz zeta
        c, K = theta[:T * m], np.zeros((T * m, T * p))
        K[mask] = theta[T * m:]
        return c + K @ ybar.a, K @ ybar.Z

    def substituted(theta, i):
        U0, Uz = policy(theta)
        return [(_Aff(s.a + s.M @ U0, s.Z + s.M @ Uz, None), W) for s, W in terms[i]]

    # the responder's own cost is an exact quadratic of theta: build it from its affine pieces
    base = substituted(np.zeros(size), responder)
    unit = [substituted(np.eye(size)[k], responder) for k in range(size)]
    H, g = np.zeros((size, size)), np.zeros(size)
    for idx, (s0, W) in enumerate(base):
        Phi = np.stack([unit[k][idx][0].a - s0.a for k in range(size)], axis=1)
        Psi = np.stack([(unit[k][idx][0].Z - s0.Z).ravel() for k in range(size)], axis=1)
        WZ = np.kron(W, np.eye(s0.Z.shape[1]))  # vec (row-major) of W Z
        H += 2 * (Phi.T @ W @ Phi + Psi.T @ WZ @ Psi)
        g += 2 * (Phi.T @ W @ s0.a + Psi.T @ WZ @ s0.Z.ravel())
    assert np.linalg.eigvalsh(0.5 * (H + H.T))[0] > 0, "the responder's problem must be strictly convex here"
    theta = np.linalg.solve(H, -g)
    return _expected(substituted(theta, responder))


# -- the games --------------------------------------------------------------------------------------

def _feedthrough_game(T=4):
    """Two states; the responder ``r`` sees the opponent's input through D_ro, the opponent ``o`` sees
    r's input through D_or; prior and terminal weights that count."""
    players = {
        "r": bg.PlayerSpec(B=[[1.0], [0.3]], C=[[1.0, 0.5]], V=[[0.4]], Q=[[1.0, 0.2], [0.2, 0.6]],
                           R={"r": [[0.7]], "o": [[0.3]]}, D={"o": [[0.9]]}, Qf=[[2.0, 0.0], [0.0, 1.0]]),
        "o": bg.PlayerSpec(B=[[0.2], [1.0]], C=[[0.4, 1.0]], V=[[0.5]], Q=[[0.5, 0.0], [0.0, 1.0]],
                           R={"o": [[1.0]], "r": [[0.1]]}, D={"r": [[-0.4]]}, Qf=[[1.0, 0.0], [0.0, 1.0]]),
    }
    return bg.Game(A=[[0.9, 0.3], [-0.2, 0.8]], W=[[0.6, 0.1], [0.1, 0.4]], players=players, horizon=T,
                   x0_mean=[1.0, -0.5], X0=[[0.5, 0.1], [0.1, 0.3]])


def _filter_opponent():
    """A first-order opponent that acts on its newest measurement (J != 0), with its own initial state."""
    return bg.LinearStrategy([[0.5]], [[0.7]], [[-0.6]], J=[[0.8]], player="o", xi0=[0.3])


def test_the_dense_reference_sees_a_worse_policy():
    """The reference can fail: the zero policy costs visibly more than the optimum it finds, and the
    reference's cost of a fixed profile is the library's forward recursion (two independent codes)."""
    g, opp = _feedthrough_game(), _filter_opponent()
    best = _by_brute_force(g, "r", {"o": opp}, "predictor")
    zero = exact_costs(g, {"r": bg.LinearStrategy.zero("r", g), "o": opp})
    assert zero["r"] > best + 0.1
    assert bg.evaluate(g, {"r": bg.LinearStrategy.zero("r", g), "o": opp}).costs == pytest.approx(zero, rel=1e-12)


@pytest.mark.parametrize("information", ["predictor", "filter"])
def test_finite_horizon_best_response_against_a_feedthrough_opponent(information):
    """Behaviour 1 (mutant ``finite-kalman-cross-cov``): against an opponent in filter form
    (u = H xi + J y) whose input reaches the responder's measurement (D != 0), the responder's process
    and measurement noises are correlated (both carry the opponent's J v_o).  The finite-horizon
    best response must carry that cross-covariance in the forward Kalman recursion at every stage:
    its value equals the least cost over every causal linear policy of the measurements, computed
    densely here (relative 1e-9), and the strategy it returns achieves that value when evaluated."""
    g, opp = _feedthrough_game(), _filter_opponent()
    br = bg.best_response(g, "r", {"o": opp}, information=information)
    best = _by_brute_force(g, "r", {"o": opp}, information)
    assert br.model.cost == pytest.approx(best, rel=1e-9)
    achieved = exact_costs(g, {"r": br, "o": opp})
    assert achieved["r"] == pytest.approx(best, rel=1e-9)


def _almost_zero_sum(T=3):
    """Stage weights that are exact negatives (Q_b = -Q_a, R_bj = -R_aj), terminal weights that are not:
    both players want the final state small.  Not zero-sum: J_a + J_b = E[x_T'(Qf_a + Qf_b) x_T] > 0."""
    Q, R1, R2 = np.array([[1.0, 0.2], [0.2, 0.5]]), np.array([[1.0]]), np.array([[-4.0]])
    players = {
        "a": bg.PlayerSpec(B=[[1.0], [0.0]], C=[[1.0, 0.3]], V=[[0.5]], Q=Q, R={"a": R1, "b": R2},
                           D={"b": [[0.2]]}, Qf=[[2.0, 0.0], [0.0, 1.0]]),
        "b": bg.PlayerSpec(B=[[0.3], [1.0]], C=[[0.0, 1.0]], V=[[0.8]], Q=-Q, R={"a": -R1, "b": -R2},
                           Qf=[[0.5, 0.0], [0.0, 0.5]]),
    }
    return bg.Game(A=[[0.9, 0.2], [-0.1, 0.8]], W=np.eye(2), players=players, horizon=T, x0_mean=[1.0, 1.0],
                   X0=[[0.4, 0.0], [0.0, 0.2]])


def test_stage_weights_that_are_negatives_do_not_make_a_game_zero_sum():
    """Behaviour 2 (mutant ``zero-sum-ignores-Qf``): every cost term enters the zero-sum decision.  A
    game whose stage weights are exact negatives but whose terminal weights are not is general-sum:
    its NashConv is the sum of the players' own improvements, each a profile cost minus the least cost
    over every linear policy of the player's measurements (both computed densely here), not -(sum of
    the best-response values), which is off by E[x_T'(Qf_a + Qf_b)x_T]."""
    g = _almost_zero_sum()
    assert not g.zero_sum and not g.replace(horizon=5).zero_sum
    profile = {"a": bg.LinearStrategy([[0.4]], [[0.5]], [[-0.5]], player="a", xi0=[0.1]),
               "b": bg.LinearStrategy([[0.3]], [[0.6]], [[0.2]], player="b", xi0=[-0.2])}
    costs = exact_costs(g, profile)
    best = {i: _by_brute_force(g, i, profile, "predictor") for i in g.names}
    gains = {i: costs[i] - best[i] for i in g.names}
    assert costs["a"] + costs["b"] > 1.0  # what taking it for zero-sum would drop
    nc = bg.nash_conv(g, profile)
    assert nc.costs == pytest.approx(costs, rel=1e-10)
    assert nc.values == pytest.approx(best, rel=1e-9)
    assert nc.improvements == pytest.approx(gains, rel=1e-8, abs=1e-10)
    assert nc.total == pytest.approx(sum(gains.values()), rel=1e-8)


def test_dynamics_report_both_players_costs_of_a_general_sum_game():
    """Behaviour 2 (mutant ``zero-sum-ignores-Qf``): the dynamics of that game record each step's costs
    of *both* players as computed densely here for the profile after the step (a zero-sum shortcut
    would give the second player minus the first player's cost), and each step's value is the least
    cost of its responder against the profile it answered."""
    g = _almost_zero_sum()
    result = bg.best_response_dynamics(g, 2)
    profile = {i: bg.LinearStrategy.zero(i, g) for i in g.names}
    for step in result.steps:
        best = _by_brute_force(g, step.player, profile, "predictor")
        assert step.value == pytest.approx(best, rel=1e-9)
        profile[step.player] = step.strategy
        costs = exact_costs(g, profile)
        assert step.costs == pytest.approx(costs, rel=1e-9)
        assert abs(costs["a"] + costs["b"]) > 1.0


def _moments(game, profile):
    """Exact forward recursion of the mean and covariance of the joint state s = [x; xi_a; xi_b] of a
    finite-horizon game whose two players play stationary predictor-form strategies (no D, no J):
    ``x+ = A x + sum_j B_j H_j xi_j + w``, ``xi_j+ = F_j xi_j + G_j (C_j x + v_j)``.  Returns the second
    moments ``E[s_t s_t']`` for t = 0..T."""
    P, names, n = game.players, game.names, game.n
    q = [profile[j].order for j in names]
    off = np.cumsum([n] + q)
    size = off[-1]
    Acl, Nn = np.zeros((size, size)), []
    Acl[:n, :n] = game.A
    noise = [np.asarray(game.W)]
    Nw = np.zeros((size, n))
    Nw[:n] = np.eye(n)
    Nn.append(Nw)
    for k, j in enumerate(names):
        s, blk = profile[j], slice(off[k], off[k + 1])
        Acl[:n, blk] = P[j].B @ s.H
        Acl[blk, blk] = s.F
        Acl[blk, :n] = s.G @ P[j].C
        Nv = np.zeros((size, P[j].C.shape[0]))
        Nv[blk] = s.G
        Nn.append(Nv)
        noise.append(np.asarray(P[j].V))
    drive = sum(N @ V @ N.T for N, V in zip(Nn, noise, strict=True))
    mean = np.concatenate([game.x0_mean] + [profile[j].xi0 for j in names])
    cov = np.zeros((size, size))
    cov[:n, :n] = game.X0
    second = []
    for _ in range(game.horizon + 1):
        second.append(cov + np.outer(mean, mean))
        mean, cov = Acl @ mean, Acl @ cov @ Acl.T + drive
    return second


def test_a_simulated_total_charges_the_terminal_weight_at_stage_T():
    """Behaviour 3 (mutant ``terminal-stage-early``): the Monte Carlo total of a finite-horizon simulation
    is sum_{t<T} (x_t'Q x_t + u'Ru) + x_T'Qf x_T.  On a game whose terminal weight dominates and whose
    state grows, the mean total of 20000 runs must equal the exact forward recursion written here within
    4 standard errors; charging x_{T-1}'Qf x_{T-1} instead moves it by more than 20 of them."""
    T = 5
    players = {
        "a": bg.PlayerSpec(B=[[1.0], [0.0]], C=[[1.0, 0.0]], V=[[0.5]], Q=[[1.0, 0.0], [0.0, 0.2]],
                           R={"a": [[0.5]], "b": [[0.1]]}, Qf=[[40.0, 0.0], [0.0, 40.0]]),
        "b": bg.PlayerSpec(B=[[0.0], [1.0]], C=[[0.0, 1.0]], V=[[0.3]], Q=[[0.3, 0.0], [0.0, 1.0]],
                           R={"b": [[1.0]]}, Qf=[[10.0, 5.0], [5.0, 30.0]]),
    }
    g = bg.Game(A=[[1.15, 0.1], [0.0, 1.1]], W=np.eye(2), players=players, horizon=T, x0_mean=[0.5, -0.5],
                X0=0.3 * np.eye(2))
    profile = {"a": bg.LinearStrategy([[0.5]], [[0.4]], [[-0.3]], player="a", xi0=[0.2]),
               "b": bg.LinearStrategy([[0.2]], [[0.5]], [[-0.2]], player="b", xi0=[0.0])}
    second = _moments(g, profile)
    P, n = g.players, g.n
    H = {"a": np.hstack([np.zeros((1, n)), profile["a"].H, np.zeros((1, 1))]),
         "b": np.hstack([np.zeros((1, n + 1)), profile["b"].H])}

    def stage_cost(i, S):
        return float(np.sum(P[i].Q * S[:n, :n]) + sum(np.sum((H[j].T @ P[i].R[j] @ H[j]) * S) for j in P[i].R))

    exact = {i: sum(stage_cost(i, second[t]) for t in range(T)) + float(np.sum(P[i].Qf * second[T][:n, :n]))
             for i in g.names}
    early = {i: exact[i] - float(np.sum(P[i].Qf * (second[T] - second[T - 1])[:n, :n])) for i in g.names}
    from beliefgames.simulation import simulate

    sim = simulate(g, profile, runs=20000, seed=3)
    x, u = sim.x, sim.u  # the raw trajectories: x at t = 0..T, u at t = 0..T-1
    for i in g.names:
        per_run = (np.einsum("rti,ij,rtj->r", x[:, :T], P[i].Q, x[:, :T])
                   + sum(np.einsum("rti,ij,rtj->r", u[j], P[i].R[j], u[j]) for j in P[i].R)
                   + np.einsum("ri,ij,rj->r", x[:, T], P[i].Qf, x[:, T]))
        se = per_run.std(ddof=1) / np.sqrt(per_run.size)
        assert sim.total_costs[i] == pytest.approx(per_run.mean(), rel=1e-12)
        assert abs(sim.total_costs[i] - exact[i]) < 4 * se, (i, sim.total_costs[i], exact[i], se)
        assert abs(early[i] - exact[i]) > 20 * se  # the test can tell the two stages apart
