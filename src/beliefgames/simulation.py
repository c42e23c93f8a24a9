"""Monte Carlo simulation of the closed loop and what each player believes.

Array layout of simulated signals: ``[run, time, component]``.  States and internal
states have ``steps + 1`` time points (t = 0..T), inputs, measurements and stage costs
``steps`` (t = 0..T-1).  At time t: ``u = H xi_t`` (so u depends on y up to t - 1, the
paper's predictor class), ``y_t = C x_t + D u_other_t + v_t``, then ``xi_{t+1} = F xi_t + G y_t``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidGameError
from .evaluation import evaluate
from .linalg import psd_factor

__all__ = ["Simulation", "simulate", "initial_state", "Beliefs", "beliefs"]


def initial_state(strategy, x0_mean):
    """A strategy's internal state at t = 0, consistent with its structure.

    A best response's state is its predictor estimate of ``[x; xi_opponent]``; before any
    measurement it is the prior mean ``[x0_mean; xi_opponent_0]``, with the opponent's
    initial state obtained the same way (it is a deterministic function of the prior).
    A strategy without a belief model (e.g. a reduced one) starts at zero.
    """
    model = strategy.model
    if model is None or strategy.order == 0:
        return np.zeros(strategy.order)
    opponent = model.opponent
    rest = initial_state(opponent, x0_mean) if opponent is not None else np.zeros(strategy.order - x0_mean.size)
    return np.concatenate([x0_mean, rest])


@dataclass(frozen=True, eq=False)
class Simulation:
    """Simulated trajectories (layout ``[run, time, component]``) and the average cost.

    Attributes
    ----------
    x, xi_min, xi_max : ndarray
        States and both internal states, ``steps + 1`` time points.
    u_min, u_max, y_min, y_max : ndarray
        Inputs and measurements, ``steps`` time points.
    cost : ndarray
        Stage costs ``[run, time]``.
    running_average : ndarray
        ``[time]``: mean over runs of the running time-average of the stage cost.
    running_ci95 : ndarray
        ``[time, 2]``: 95 % confidence band of ``running_average`` (across independent runs).
    average_cost : float
        Mean over runs of each run's time-average over ``t >= burn_in``.
    ci95 : tuple of float
        95 % confidence interval of ``average_cost`` (normal approximation over runs).
    burn_in : int
    analytic_cost : float or None
        ``evaluate(...)`` of the pair (None if the closed loop is unstable).
    """

    x: np.ndarray
    xi_min: np.ndarray
    xi_max: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    y_min: np.ndarray
    y_max: np.ndarray
    cost: np.ndarray
    running_average: np.ndarray
    running_ci95: np.ndarray
    average_cost: float
    ci95: tuple
    burn_in: int
    analytic_cost: float | None

    def to_dict(self):
        return {"average_cost": self.average_cost, "ci95": list(self.ci95), "analytic_cost": self.analytic_cost,
                "runs": int(self.x.shape[0]), "steps": int(self.cost.shape[1]), "burn_in": self.burn_in}


def simulate(game, strategy_min, strategy_max, steps=1000, runs=100, seed=0, x0_mean=None, x0_cov=None,
             burn_in=None):
    """Simulate the real closed loop of a strategy pair, batched over runs.

    Parameters
    ----------
    game : LQGame
    strategy_min, strategy_max : LinearStrategy
    steps, runs : int
    seed : int
        Seed of ``numpy.random.default_rng``.
    x0_mean, x0_cov : array_like, optional
        Initial-state distribution (default: the game's ``x0_mean`` and ``X0``).
    burn_in : int, optional
        Steps left out of ``average_cost`` (default ``steps // 5``).

    Returns
    -------
    Simulation
    """
    strategy_min.check_for(game, "min")
    strategy_max.check_for(game, "max")
    if steps < 1 or runs < 2:
        raise InvalidGameError("simulate needs steps >= 1 and runs >= 2 (for a confidence interval)")
    # validated like the game's own x0_mean and X0 (shape, finiteness, symmetric PSD)
    prior = game.replace(x0_mean=game.x0_mean if x0_mean is None else x0_mean, X0=game.X0 if x0_cov is None else x0_cov)
    x0_mean, x0_cov = prior.x0_mean, prior.X0
    burn_in = steps // 5 if burn_in is None else int(burn_in)
    if not 0 <= burn_in < steps:
        raise InvalidGameError(f"burn_in must lie in [0, steps), not {burn_in}")
    rng = np.random.default_rng(seed)
    n = game.n
    cw, c1, c2, c0 = (psd_factor(M) for M in (game.W, game.V1, game.V2, x0_cov))
    x = np.empty((runs, steps + 1, n))
    xi1 = np.empty((runs, steps + 1, strategy_min.order))
    xi2 = np.empty((runs, steps + 1, strategy_max.order))
    u1 = np.empty((runs, steps, game.m1))
    u2 = np.empty((runs, steps, game.m2))
    y1 = np.empty((runs, steps, game.p1))
    y2 = np.empty((runs, steps, game.p2))
    x[:, 0] = x0_mean + rng.standard_normal((runs, n)) @ c0.T
    xi1[:, 0] = initial_state(strategy_min, x0_mean)
    xi2[:, 0] = initial_state(strategy_max, x0_mean)
    s1, s2 = strategy_min, strategy_max
    for t in range(steps):
        u1[:, t] = xi1[:, t] @ s1.H.T
        u2[:, t] = xi2[:, t] @ s2.H.T
        y1[:, t] = x[:, t] @ game.C1.T + u2[:, t] @ game.D12.T + rng.standard_normal((runs, game.p1)) @ c1.T
        y2[:, t] = x[:, t] @ game.C2.T + u1[:, t] @ game.D21.T + rng.standard_normal((runs, game.p2)) @ c2.T
        x[:, t + 1] = (x[:, t] @ game.A.T + u1[:, t] @ game.B1.T + u2[:, t] @ game.B2.T
                       + rng.standard_normal((runs, n)) @ cw.T)
        xi1[:, t + 1] = xi1[:, t] @ s1.F.T + y1[:, t] @ s1.G.T
        xi2[:, t + 1] = xi2[:, t] @ s2.F.T + y2[:, t] @ s2.G.T
    X = x[:, :steps]
    cost = (np.einsum("rti,ij,rtj->rt", X, game.Q, X) + np.einsum("rti,ij,rtj->rt", u1, game.R1, u1)
            + np.einsum("rti,ij,rtj->rt", u2, game.R2, u2))
    per_run_running = np.cumsum(cost, axis=1) / np.arange(1, steps + 1)
    mean_running = per_run_running.mean(axis=0)
    half = 1.96 * per_run_running.std(axis=0, ddof=1) / np.sqrt(runs)
    per_run = cost[:, burn_in:].mean(axis=1)
    mean = float(per_run.mean())
    se = float(per_run.std(ddof=1) / np.sqrt(runs))
    analytic = evaluate(game, strategy_min, strategy_max).cost
    return Simulation(x, xi1, xi2, u1, u2, y1, y2, cost, mean_running,
                      np.stack([mean_running - half, mean_running + half], axis=1), mean,
                      (mean - 1.96 * se, mean + 1.96 * se), burn_in, analytic)


@dataclass(frozen=True, eq=False)
class Beliefs:
    """A best responder's beliefs along simulated trajectories.

    Attributes
    ----------
    state : ndarray
        ``[run, time, n]``: the player's estimate of the true state x.
    state_cov : ndarray
        ``[time, n, n]``: covariance of that estimate's error (exact for the fixed-gain
        predictor started at the prior; it tends to the block of the steady-state Sigma).
    opponent_state : ndarray or None
        ``[run, time, n]``: the player's estimate of the opponent's estimate of x (a
        higher-order belief), when the opponent is itself a best response.
    opponent_state_cov : ndarray or None
        Covariance of the error of ``opponent_state`` relative to the opponent's actual estimate.
    """

    state: np.ndarray
    state_cov: np.ndarray
    opponent_state: np.ndarray | None
    opponent_state_cov: np.ndarray | None


def beliefs(strategy, xi, x0_cov):
    """What a best-response strategy believes, from its simulated internal states ``xi``.

    The error ``e = X - z`` of the predictor ``z+ = Abar z + Bbar u + L (y - Cbar z)`` evolves
    as ``e+ = (Abar - L Cbar) e + N noise - L v``; its covariance starts at
    ``blockdiag(x0_cov, 0)`` (the opponent's initial state is known) and is propagated exactly.
    """
    model = strategy.model
    if model is None:
        raise InvalidGameError("beliefs need a best-response strategy (one with a belief model)")
    n = np.asarray(x0_cov).shape[0]
    steps = xi.shape[1]
    N = model.A.shape[0]
    Acl = model.A - model.L @ model.C
    noise = model.process_cov + model.L @ model.V @ model.L.T
    P = np.zeros((N, N))
    P[:n, :n] = x0_cov
    covs = np.empty((steps, N, N))
    for t in range(steps):
        covs[t] = P
        P = Acl @ P @ Acl.T + noise
    opp = model.opponent
    higher = opp is not None and opp.model is not None and opp.order >= n
    return Beliefs(
        state=xi[:, :, :n], state_cov=covs[:, :n, :n],
        opponent_state=xi[:, :, n:2 * n] if higher else None,
        opponent_state_cov=covs[:, n:2 * n, n:2 * n] if higher else None,
    )
