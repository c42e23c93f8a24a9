"""Linear dynamic output-feedback strategies (DESIGN §2).

A strategy of order q is the controller

    xi[t+1] = F xi + G y,      u = H xi          (xi in R^q; q = 0 is the zero strategy)

The paper's belief filter ``z+ = Abar z + Bbar u + L (y - Cbar z)``, ``u = K z`` is the
case ``F = Abar + Bbar K - L Cbar``, ``G = L``, ``H = K``.  A best response keeps the
:class:`BeliefModel` it was computed from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidGameError
from .game import frozen_matrix

__all__ = ["LinearStrategy", "BeliefModel"]


@dataclass(frozen=True, eq=False)
class BeliefModel:
    """The augmented LQG problem a best response solved (DESIGN §3), with its solution.

    The best responder's state is ``X = [x; xi_opponent]``; its model is

        X+ = A X + B u + N [w; v_opponent],   cov [w; v_opponent] = noise_cov
        y  = C X + v
        stage cost  X' Q X + u' R u   (signs of J; the maximiser maximises it)

    Attributes
    ----------
    player : {"min", "max"}
    A, B, C : ndarray
        The paper's Abar, Bbar, Cbar.
    N, noise_cov : ndarray
        Process-noise map and covariance; ``process_cov = N noise_cov N'`` (paper F Wbar F').
    V : ndarray
        Measurement-noise covariance of the best responder.
    Q, R : ndarray
        Stage-cost weights in the sign of J (Q is indefinite for the minimiser from
        the second iteration on).
    K, L : ndarray
        Regulator gain (``u = K z``) and predictor gain.
    P : ndarray
        Cost-to-go matrix of J (for the maximiser the negative of the solution of
        "minimise -J").
    Sigma : ndarray
        A-priori (predictor) error covariance.
    cost : float
        The best responder's optimal value of J, ``tr(P N W N') + tr(Sigma K'(R + B'PB) K)``.
    opponent : LinearStrategy or None
        The opponent strategy the model was built against (its internal state is the part
        ``X[n:]`` of the augmented state), so beliefs can be started from the prior.
    """

    player: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    N: np.ndarray
    noise_cov: np.ndarray
    V: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    K: np.ndarray
    L: np.ndarray
    P: np.ndarray
    Sigma: np.ndarray
    cost: float
    opponent: "LinearStrategy | None" = None

    @property
    def process_cov(self):
        """Covariance ``N noise_cov N'`` of the augmented process noise."""
        return self.N @ self.noise_cov @ self.N.T

    @property
    def order(self):
        """Dimension of the augmented state (the best response's order)."""
        return self.A.shape[0]


@dataclass(frozen=True, eq=False)
class LinearStrategy:
    """A linear dynamic output-feedback strategy ``xi+ = F xi + G y``, ``u = H xi``.

    Parameters
    ----------
    F : (q, q) array_like
    G : (q, p) array_like
    H : (m, q) array_like
    player : {"min", "max"}, optional
        Whose strategy this is (checked against the game when evaluated).
    model : BeliefModel, optional
        The belief model the strategy was built from, for best responses.

    Examples
    --------
    >>> import beliefgames as bg
    >>> game = bg.examples.paper_game()
    >>> bg.LinearStrategy.zero("max", game).order
    0
    """

    F: np.ndarray
    G: np.ndarray
    H: np.ndarray
    player: str | None = None
    model: BeliefModel | None = None

    def __post_init__(self):
        for name in ("F", "G", "H"):
            object.__setattr__(self, name, frozen_matrix(getattr(self, name), f"strategy matrix {name}"))
        q = self.F.shape[0]
        if self.F.shape != (q, q):
            raise InvalidGameError(f"strategy matrix F must be square, got shape {self.F.shape}")
        if self.G.shape[0] != q:
            raise InvalidGameError(f"strategy matrix G must have q = {q} rows (the order of F), got {self.G.shape[0]}")
        if self.H.shape[1] != q:
            raise InvalidGameError(f"strategy matrix H must have q = {q} columns (the order of F), got {self.H.shape[1]}")
        if self.player not in (None, "min", "max"):
            raise InvalidGameError(f"strategy player must be 'min', 'max' or None, not {self.player!r}")

    @classmethod
    def zero(cls, player, game):
        """The order-0 strategy ``u = 0`` of ``player`` in ``game``."""
        view = game.player(player)
        m, p = view.B.shape[1], view.C.shape[0]
        return cls(np.zeros((0, 0)), np.zeros((0, p)), np.zeros((m, 0)), player=player)

    @classmethod
    def from_belief_filter(cls, A, B, C, K, L, *, player=None, model=None):
        """The strategy of the filter ``z+ = A z + B u + L (y - C z)``, ``u = K z``."""
        A, B, C, K, L = (np.asarray(M, dtype=float) for M in (A, B, C, K, L))
        return cls(A + B @ K - L @ C, L, K, player=player, model=model)

    @property
    def order(self):
        """Dimension q of the internal state."""
        return self.F.shape[0]

    @property
    def n_inputs(self):
        """Dimension of the player's input u (rows of H)."""
        return self.H.shape[0]

    @property
    def n_outputs(self):
        """Dimension of the measurement y the strategy reads (columns of G)."""
        return self.G.shape[1]

    def check_for(self, game, player):
        """Raise :class:`InvalidGameError` unless this can be ``player``'s strategy in ``game``."""
        if self.player is not None and self.player != player:
            raise InvalidGameError(f"a strategy of player {self.player!r} was given as player {player!r}'s strategy")
        view = game.player(player)
        m, p = view.B.shape[1], view.C.shape[0]
        if self.n_inputs != m or self.n_outputs != p:
            raise InvalidGameError(
                f"player {player!r}'s strategy must map {p} measurement(s) to {m} input(s); "
                f"this one maps {self.n_outputs} to {self.n_inputs}"
            )

    def to_statespace(self, dt=True):
        """This strategy as a discrete ``control.StateSpace`` (needs python-control)."""
        from .interop import to_statespace

        return to_statespace(self, dt)

    def to_dict(self):
        """Plain-list form for JSON."""
        return {"player": self.player, "order": self.order, "F": self.F.tolist(),
                "G": self.G.tolist(), "H": self.H.tolist()}

    def __repr__(self):
        who = f", player={self.player!r}" if self.player else ""
        return f"LinearStrategy(order={self.order}, inputs={self.n_inputs}, outputs={self.n_outputs}{who})"
