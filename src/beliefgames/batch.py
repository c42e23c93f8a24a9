"""Best-response dynamics and belief spectra for many games of equal dimensions at once.

A sweep over a thousand small games is dominated by per-call overhead, not by flops.  This
module runs the same algorithms as :mod:`beliefgames.linalg` (SDA for the DAREs, the
squaring stability certificate, square-root Smith doubling for Gramian factors) on stacks
of matrices.  Two rules keep it exact and reproducible:

* every item is frozen once it has converged, so its arithmetic is the same whatever else
  is in the batch;
* an item that fails any fast check is handed to the scalar library path
  (:func:`~beliefgames.best_response.best_response`), so failures are typed and classified
  exactly as in :func:`~beliefgames.best_response_dynamics`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .best_response import best_response
from .errors import SolverError
from .linalg import STABILITY_MARGIN, batched_checked_dare, batched_radius_bound, symmetrize, with_blas_threads
from .linalg import transpose as _T
from .strategy import LinearStrategy

__all__ = ["BatchResult", "batch_dynamics", "first_maximiser_models"]

_ROLES = {"min": ("B1", "C1", "V1", "R1", 1.0), "max": ("B2", "C2", "V2", "R2", -1.0)}


def _stack(games):
    names = ("A", "B1", "B2", "C1", "C2", "W", "V1", "V2", "Q", "R1", "R2", "D12", "D21")
    return {k: np.stack([getattr(g, k) for g in games]) for k in names}


def _feed(data, measured_by):
    return data["D12"] if measured_by == "min" else data["D21"]


def _augment(data, idx, player, F, G, H):
    """Batched DESIGN §3 model of ``player`` against opponent strategies (F, G, H)[idx]."""
    other = "max" if player == "min" else "min"
    Bi, Ci, Vi, Ri, sign = _ROLES[player]
    Bj, Cj, Vj, Rj, _ = _ROLES[other]
    A, W, Q = data["A"][idx], data["W"][idx], data["Q"][idx]
    BjHj = data[Bj][idx] @ H
    top = np.concatenate([A, BjHj], axis=2)
    bottom = np.concatenate([G @ data[Cj][idx], F], axis=2)
    Abar = np.concatenate([top, bottom], axis=1)
    Bbar = np.concatenate([data[Bi][idx], G @ _feed(data, other)[idx]], axis=1)
    Cbar = np.concatenate([data[Ci][idx], _feed(data, player)[idx] @ H], axis=2)
    b, n, q = A.shape[0], A.shape[1], F.shape[1]
    Wbar = np.zeros((b, n + q, n + q))
    Wbar[:, :n, :n] = W
    Wbar[:, n:, n:] = G @ data[Vj][idx] @ _T(G)
    Qbar = np.zeros((b, n + q, n + q))
    Qbar[:, :n, :n] = Q
    Qbar[:, n:, n:] = _T(H) @ data[Rj][idx] @ H
    return Abar, Bbar, Cbar, symmetrize(Wbar), symmetrize(Qbar), data[Ri][idx], data[Vi][idx], sign


@dataclass(frozen=True, eq=False)
class _Responses:
    F: np.ndarray
    G: np.ndarray
    H: np.ndarray
    cost: np.ndarray
    model: tuple  # (Abar, Bbar, Cbar)
    ok: np.ndarray
    failures: dict  # item -> SolverError


def _batch_best_response(games, data, idx, player, F, G, H):
    """Best responses of ``player`` for the items ``idx`` against (F, G, H) (stacked over idx)."""
    Abar, Bbar, Cbar, Wbar, Qbar, R, V, sign = _augment(data, idx, player, F, G, H)
    b, N, m = Bbar.shape
    ok = np.ones(b, dtype=bool)
    if sign < 0:  # a maximiser facing an unstable model is unbounded: the scalar path says so
        ok &= batched_radius_bound(Abar) < 1 - STABILITY_MARGIN
    X, K, M, ok_c = batched_checked_dare(Abar, Bbar, sign * Qbar, sign * R)
    ok &= ok_c
    ok &= np.all(np.linalg.eigvalsh(M) > 0, axis=1)
    S, Kd, _, ok_f = batched_checked_dare(_T(Abar), _T(Cbar), Wbar, V)
    ok &= ok_f
    L = -_T(Kd)
    P, Mtrue = sign * X, sign * M
    cost = (np.einsum("bij,bji->b", P, Wbar)
            + np.einsum("bij,bji->b", S, _T(K) @ Mtrue @ K))
    Fnew = Abar + Bbar @ K - L @ Cbar
    failures = {}
    for j in np.flatnonzero(~ok):  # the scalar, fully checked path decides these items
        opponent = LinearStrategy(F[j], G[j], H[j], player="max" if player == "min" else "min")
        try:
            s = best_response(games[idx[j]], player, opponent)
        except SolverError as exc:
            failures[j] = exc
            continue
        m_ = s.model
        Abar[j], Bbar[j], Cbar[j] = m_.A, m_.B, m_.C
        Fnew[j], L[j], K[j], cost[j] = s.F, s.G, s.H, m_.cost
        ok[j] = True
    return _Responses(Fnew, L, K, cost, (Abar, Bbar, Cbar), ok, failures)


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Per-item results of :func:`batch_dynamics`.

    Attributes
    ----------
    cost_min, cost_max : list of list of float
        Per item, the values of its completed iterations (DESIGN §4).
    failures : dict
        item -> (iteration, SolverError) for the items that failed.
    models : list of dict
        Per iteration ``{"min": (Abar, Bbar, Cbar), "max": ...}`` stacked over the items
        still running at that iteration, with ``models[k]["items"]`` their indices.
    """

    cost_min: list
    cost_max: list
    failures: dict
    models: list = field(repr=False)


@with_blas_threads
def batch_dynamics(games, iterations, *, keep_models=False):
    """Best-response dynamics (``first="min"``) for a list of games of equal dimensions.

    Gives the same costs as :func:`~beliefgames.best_response_dynamics` on each game (to
    round-off; checked in the tests) at a fraction of the per-game overhead.
    """
    games = list(games)
    data = _stack(games)
    b = len(games)
    p2, m2 = data["C2"].shape[1], data["B2"].shape[2]
    F, G, H = np.zeros((b, 0, 0)), np.zeros((b, 0, p2)), np.zeros((b, m2, 0))
    alive = np.arange(b)
    cost_min, cost_max = [[] for _ in range(b)], [[] for _ in range(b)]
    failures, models = {}, []
    for k in range(1, iterations + 1):
        if alive.size == 0:
            break
        r1 = _batch_best_response(games, data, alive, "min", F, G, H)
        for j, exc in r1.failures.items():
            failures[int(alive[j])] = (k, exc.located(iteration=k))
        keep = r1.ok
        alive1 = alive[keep]
        r2 = _batch_best_response(games, data, alive1, "max", r1.F[keep], r1.G[keep], r1.H[keep])
        for j, exc in r2.failures.items():
            failures[int(alive1[j])] = (k, exc.located(iteration=k))
        both = r2.ok
        kept_cost_min = r1.cost[keep]
        for j, i in enumerate(alive1):
            if both[j]:
                cost_min[i].append(float(kept_cost_min[j]))
                cost_max[i].append(float(r2.cost[j]))
        if keep_models:
            models.append({"items": alive1[both],
                           "min": tuple(M[keep][both] for M in r1.model),
                           "max": tuple(M[both] for M in r2.model)})
        alive = alive1[both]
        F, G, H = r2.F[both], r2.G[both], r2.H[both]
    return BatchResult(cost_min, cost_max, failures, models)


@with_blas_threads
def first_maximiser_models(games):
    """The maximiser's k = 1 model (Abar, Bbar, Qbar) against the minimiser's LQG design.

    Returns the stacked matrices and the indices of the games for which the minimiser's
    first best response exists (it does not depend on R2).
    """
    games = list(games)
    data = _stack(games)
    b = len(games)
    p2, m2 = data["C2"].shape[1], data["B2"].shape[2]
    idx = np.arange(b)
    r1 = _batch_best_response(games, data, idx, "min", np.zeros((b, 0, 0)), np.zeros((b, 0, p2)),
                              np.zeros((b, m2, 0)))
    keep = idx[r1.ok]
    Abar, Bbar, _, _, Qbar, _, _, _ = _augment(data, keep, "max", r1.F[r1.ok], r1.G[r1.ok], r1.H[r1.ok])
    return Abar, Bbar, Qbar, keep
