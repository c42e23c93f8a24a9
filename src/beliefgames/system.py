"""The system a player faces when the other players' strategies are fixed (DESIGN §3, §8).

This is the only place that assembles belief dynamics.  Against fixed strategies
``xi_j+ = F_j xi_j + G_j y_j``, ``u_j = H_j xi_j`` a responder i sees a linear system on
``X = [x; xi_j for the fixed players j]`` (any number of them), with

    A_X = [[A,          B_j H_j                      ],
           [G_j C_j,    F_j  (+ G_j D_jl H_l off the diagonal, feedthrough between fixed players)]]
    B_X = [B_i; G_j D_ji]             C_X = [C_i, D_ij H_j]
    N   = blockdiag(I, G_j)           noise [w; v_j],  cov blockdiag(W, V_j)
    weight of player k on X:  blockdiag(Q_k, H_j' R_kj H_j)

With no responder the same construction is the closed loop of a whole profile, on which
:func:`beliefgames.evaluate` solves one Lyapunov equation for every player's cost.  All arrays
may carry a leading batch axis (a stack of equal-sized games, :func:`~beliefgames.game.stack_games`),
so sweeps over many games use this very code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .linalg import transpose

__all__ = ["FacedSystem", "faced_system", "state_weight", "block_diag"]


@dataclass(frozen=True, eq=False)
class FacedSystem:
    """``X+ = A X + B u + N e``, ``y = C X + v`` with ``cov(e) = noise_cov``, ``cov(v) = V``.

    Attributes
    ----------
    A, N, noise_cov : ndarray
        Dynamics and process noise (for the closed loop of a profile: the whole closed loop).
    B, C, V : ndarray or None
        The responder's input map, measurement map and measurement-noise covariance
        (None for a closed loop).
    Q, R : ndarray or None
        The responder's own state weight on X and input weight ``R_ii`` (None for a closed loop;
        use :func:`state_weight` for any player's weight).
    responder : str or None
    fixed : tuple of str
        The fixed players, in the order their internal states follow ``x`` in X.
    """

    A: np.ndarray
    B: np.ndarray | None
    C: np.ndarray | None
    N: np.ndarray
    noise_cov: np.ndarray
    V: np.ndarray | None
    Q: np.ndarray | None
    R: np.ndarray | None
    responder: str | None
    fixed: tuple

    @property
    def process_cov(self):
        """``N noise_cov N'``."""
        return self.N @ self.noise_cov @ transpose(self.N)


def block_diag(*blocks):
    """Block-diagonal matrix of 2-D blocks, or of stacks of them (empty blocks allowed; scipy's
    is slow for small blocks and has no batch axis)."""
    lead = np.broadcast_shapes(*(b.shape[:-2] for b in blocks))
    rows = sum(b.shape[-2] for b in blocks)
    cols = sum(b.shape[-1] for b in blocks)
    out = np.zeros(lead + (rows, cols))
    r = c = 0
    for b in blocks:
        out[..., r:r + b.shape[-2], c:c + b.shape[-1]] = b
        r, c = r + b.shape[-2], c + b.shape[-1]
    return out


def _blocks(n, fixed):
    starts = [n]
    for _, F, _, _ in fixed:
        starts.append(starts[-1] + F.shape[-1])
    return [slice(starts[j], starts[j + 1]) for j in range(len(fixed))], starts[-1]


def state_weight(data, fixed, player):
    """Player ``player``'s weight on ``X = [x; xi_j]``: ``blockdiag(Q_player, H_j' R_player,j H_j)``."""
    return block_diag(data.Q[player], *[transpose(H) @ data.R[(player, j)] @ H for j, _, _, H in fixed])


def faced_system(data, fixed, responder=None):
    """The system faced by ``responder`` when the players in ``fixed`` play fixed strategies.

    Parameters
    ----------
    data : GameData
        A game's :attr:`~beliefgames.Game.data`, or a stack of games.
    fixed : sequence of (name, F, G, H)
        The fixed players and their strategy matrices (stacked like ``data``), in the order
        their internal states are stacked after ``x``.
    responder : str, optional
        The best-responding player; None builds the closed loop of ``fixed`` alone.

    Returns
    -------
    FacedSystem
    """
    n = data.n
    blocks, size = _blocks(n, fixed)
    lead = data.A.shape[:-2]
    A = np.zeros(lead + (size, size))
    A[..., :n, :n] = data.A
    for (j, Fj, Gj, Hj), bj in zip(fixed, blocks):
        A[..., :n, bj] = data.B[j] @ Hj
        A[..., bj, :n] = Gj @ data.C[j]
        A[..., bj, bj] = Fj
        for (l, _, _, Hl), bl in zip(fixed, blocks):
            if (j, l) in data.D:
                A[..., bj, bl] = Gj @ data.D[(j, l)] @ Hl
    N = block_diag(np.eye(n), *[G for _, _, G, _ in fixed])
    noise_cov = block_diag(data.W, *[data.V[j] for j, _, _, _ in fixed])
    names = tuple(j for j, _, _, _ in fixed)
    if responder is None:
        return FacedSystem(A, None, None, N, noise_cov, None, None, None, None, names)
    i = responder
    m, p = data.B[i].shape[-1], data.C[i].shape[-2]
    B = np.zeros(lead + (size, m))
    B[..., :n, :] = data.B[i]
    C = np.zeros(lead + (p, size))
    C[..., :, :n] = data.C[i]
    for (j, _, Gj, Hj), bj in zip(fixed, blocks):
        if (j, i) in data.D:
            B[..., bj, :] = Gj @ data.D[(j, i)]
        if (i, j) in data.D:
            C[..., :, bj] = data.D[(i, j)] @ Hj
    return FacedSystem(A, B, C, N, noise_cov, data.V[i], state_weight(data, fixed, i), data.R[(i, i)], i, names)
