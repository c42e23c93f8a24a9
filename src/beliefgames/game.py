"""The zero-sum stochastic LQ game with asymmetric noisy measurements (DESIGN §1).

    x[t+1] = A x + B1 u1 + B2 u2 + w,          w  ~ N(0, W)
    y1[t]  = C1 x + D12 u2 + v1,                v1 ~ N(0, V1)
    y2[t]  = C2 x + D21 u1 + v2,                v2 ~ N(0, V2)
    J = lim 1/T E sum_t  x'Qx + u1'R1 u1 + u2'R2 u2

Player ``"min"`` (player 1) minimises J, player ``"max"`` (player 2) maximises it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from .errors import InvalidGameError

__all__ = ["LQGame", "PLAYERS", "Player", "opponent_of", "frozen_matrix"]

#: The two players, in the order of the paper (player 1 minimises, player 2 maximises).
PLAYERS = ("min", "max")

#: Relative tolerance of the symmetry checks on W, V1, V2, Q, R1, R2.
SYMMETRY_RTOL = 1e-9

_DESCRIPTION = {
    "A": "the state matrix",
    "B1": "the minimiser's input matrix",
    "B2": "the maximiser's input matrix",
    "C1": "the minimiser's output matrix",
    "C2": "the maximiser's output matrix",
    "W": "the process-noise covariance",
    "V1": "the minimiser's measurement-noise covariance",
    "V2": "the maximiser's measurement-noise covariance",
    "Q": "the state weight",
    "R1": "the minimiser's input weight",
    "R2": "the maximiser's input weight",
    "D12": "the feedthrough of the maximiser's input into the minimiser's measurement",
    "D21": "the feedthrough of the minimiser's input into the maximiser's measurement",
    "x0_mean": "the mean of the initial state",
    "X0": "the covariance of the initial state",
}

# matrix name -> (row dimension, column dimension) in terms of n, m1, m2, p1, p2
_SHAPES = {
    "A": ("n", "n"),
    "B1": ("n", "m1"),
    "B2": ("n", "m2"),
    "C1": ("p1", "n"),
    "C2": ("p2", "n"),
    "W": ("n", "n"),
    "V1": ("p1", "p1"),
    "V2": ("p2", "p2"),
    "Q": ("n", "n"),
    "R1": ("m1", "m1"),
    "R2": ("m2", "m2"),
    "D12": ("p1", "m2"),
    "D21": ("p2", "m1"),
    "X0": ("n", "n"),
}

# matrix name -> required definiteness ("psd", "pd", "nd")
_DEFINITENESS = {"W": "psd", "V1": "pd", "V2": "pd", "Q": "psd", "R1": "pd", "R2": "nd", "X0": "psd"}


def opponent_of(player):
    """The other player's name."""
    _check_player(player)
    return "max" if player == "min" else "min"


def _check_player(player):
    if player not in PLAYERS:
        raise InvalidGameError(f"player must be 'min' or 'max', not {player!r}")


def frozen_matrix(value, what):
    """``value`` as a read-only finite 2-D float array; ``what`` names it in errors."""
    try:
        M = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidGameError(f"{what} must be a real matrix of numbers") from None
    if M.ndim != 2:
        raise InvalidGameError(f"{what} must be a 2-D matrix, got an array with {M.ndim} dimension(s)")
    if not np.all(np.isfinite(M)):
        raise InvalidGameError(f"{what} has non-finite entries (NaN or infinity)")
    M.flags.writeable = False
    return M


def _as_matrix(name, value):
    return frozen_matrix(value, f"{name} ({_DESCRIPTION[name]})")


def _check_definiteness(name, M):
    scale = float(np.max(np.abs(M))) if M.size else 0.0
    if np.linalg.norm(M - M.T) > SYMMETRY_RTOL * max(np.linalg.norm(M), np.finfo(float).tiny):
        raise InvalidGameError(
            f"{name} ({_DESCRIPTION[name]}) must be symmetric; "
            f"its largest asymmetry |{name} - {name}'| is {np.max(np.abs(M - M.T)):.3g}"
        )
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    kind = _DEFINITENESS[name]
    floor = 100 * M.shape[0] * np.finfo(float).eps * scale
    if kind == "psd" and eig[0] < -floor:
        raise InvalidGameError(
            f"{name} ({_DESCRIPTION[name]}) must be positive semidefinite; "
            f"its smallest eigenvalue is {eig[0]:.6g}"
        )
    if kind == "pd" and not eig[0] > floor:
        raise InvalidGameError(
            f"{name} ({_DESCRIPTION[name]}) must be positive definite; its smallest eigenvalue is {eig[0]:.6g}"
        )
    if kind == "nd" and not eig[-1] < -floor:
        raise InvalidGameError(
            f"{name} ({_DESCRIPTION[name]}) must be negative definite; its largest eigenvalue is {eig[-1]:.6g}"
        )


@dataclass(frozen=True, eq=False)
class Player:
    """One player's view of the game: its input, measurement and cost data.

    Attributes
    ----------
    name : {"min", "max"}
    B : ndarray
        How the player's input enters the state.
    C : ndarray
        The player's output matrix.
    V : ndarray
        The player's measurement-noise covariance.
    R : ndarray
        The player's input weight in J.
    sign : float
        +1 for the minimiser, -1 for the maximiser: the player minimises ``sign * J``.
    """

    name: str
    B: np.ndarray
    C: np.ndarray
    V: np.ndarray
    R: np.ndarray
    sign: float


@dataclass(frozen=True, eq=False)
class LQGame:
    """A two-player zero-sum stochastic LQ game with partial, asymmetric information.

    All matrices are validated at construction (shapes, finiteness, symmetry and
    definiteness: W, Q >= 0; V1, V2, R1 > 0; R2 < 0) and stored read-only.

    Parameters
    ----------
    A, B1, B2, C1, C2, W, V1, V2, Q, R1, R2 : array_like
        The data of DESIGN §1.
    D12, D21 : array_like, optional
        Feedthrough of the maximiser's input into the minimiser's measurement (p1 x m2)
        and of the minimiser's input into the maximiser's measurement (p2 x m1);
        zero by default (the paper's case).
    x0_mean, X0 : array_like, optional
        Mean (n,) and covariance of the initial state; used only by simulation
        (the ergodic cost does not depend on them). Zero by default.

    Raises
    ------
    InvalidGameError
        Naming the first matrix that is malformed and what is wrong with it.

    Examples
    --------
    >>> import beliefgames as bg
    >>> g = bg.LQGame(A=[[0.5]], B1=[[1]], B2=[[1]], C1=[[1]], C2=[[1]], W=[[1]],
    ...               V1=[[1]], V2=[[1]], Q=[[1]], R1=[[1]], R2=[[-10]])
    >>> g.n, g.m1, g.m2, g.p1, g.p2
    (1, 1, 1, 1, 1)
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    W: np.ndarray
    V1: np.ndarray
    V2: np.ndarray
    Q: np.ndarray
    R1: np.ndarray
    R2: np.ndarray
    D12: np.ndarray | None = None
    D21: np.ndarray | None = None
    x0_mean: np.ndarray | None = None
    X0: np.ndarray | None = None
    _dims: dict = field(init=False, repr=False)

    def __post_init__(self):
        for name in ("A", "B1", "B2", "C1", "C2", "W", "V1", "V2", "Q", "R1", "R2"):
            object.__setattr__(self, name, _as_matrix(name, getattr(self, name)))
        A = self.A
        if A.shape[0] != A.shape[1] or A.shape[0] == 0:
            raise InvalidGameError(f"A (the state matrix) must be square and non-empty, got shape {A.shape}")
        dims = {
            "n": A.shape[0],
            "m1": self.B1.shape[1],
            "m2": self.B2.shape[1],
            "p1": self.C1.shape[0],
            "p2": self.C2.shape[0],
        }
        object.__setattr__(self, "_dims", dims)
        if self.D12 is None:
            object.__setattr__(self, "D12", np.zeros((dims["p1"], dims["m2"])))
        if self.D21 is None:
            object.__setattr__(self, "D21", np.zeros((dims["p2"], dims["m1"])))
        if self.X0 is None:
            object.__setattr__(self, "X0", np.zeros((dims["n"], dims["n"])))
        for name in ("D12", "D21", "X0"):
            object.__setattr__(self, name, _as_matrix(name, getattr(self, name)))
        object.__setattr__(self, "x0_mean", self._initial_mean(self.x0_mean, dims["n"]))
        for name, (rows, cols) in _SHAPES.items():
            self._check_shape(name, rows, cols)
        for name in _DEFINITENESS:
            _check_definiteness(name, getattr(self, name))
            sym = 0.5 * (getattr(self, name) + getattr(self, name).T)
            sym.flags.writeable = False
            object.__setattr__(self, name, sym)

    @staticmethod
    def _initial_mean(value, n):
        if value is None:
            mean = np.zeros(n)
        else:
            try:
                mean = np.array(value, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                raise InvalidGameError("x0_mean (the mean of the initial state) must be a vector of numbers") from None
            if mean.shape != (n,):
                raise InvalidGameError(f"x0_mean (the mean of the initial state) must have n = {n} entries, got {mean.size}")
            if not np.all(np.isfinite(mean)):
                raise InvalidGameError("x0_mean (the mean of the initial state) has non-finite entries")
        mean.flags.writeable = False
        return mean

    def _check_shape(self, name, rows, cols):
        M = getattr(self, name)
        want = (self._dims[rows], self._dims[cols])
        if M.shape != want:
            raise InvalidGameError(
                f"{name} ({_DESCRIPTION[name]}) must be {rows} x {cols} = {want[0]} x {want[1]} "
                f"(n from A, m1/m2 from B1/B2, p1/p2 from C1/C2), got {M.shape[0]} x {M.shape[1]}"
            )

    # -- dimensions ---------------------------------------------------------------
    @property
    def n(self):
        """State dimension."""
        return self._dims["n"]

    @property
    def m1(self):
        """Number of the minimiser's inputs."""
        return self._dims["m1"]

    @property
    def m2(self):
        """Number of the maximiser's inputs."""
        return self._dims["m2"]

    @property
    def p1(self):
        """Number of the minimiser's measurements."""
        return self._dims["p1"]

    @property
    def p2(self):
        """Number of the maximiser's measurements."""
        return self._dims["p2"]

    # -- per-player views (DESIGN §8: best responses are written per player) -------
    def player(self, name):
        """The :class:`Player` view of ``"min"`` or ``"max"``."""
        _check_player(name)
        if name == "min":
            return Player("min", self.B1, self.C1, self.V1, self.R1, 1.0)
        return Player("max", self.B2, self.C2, self.V2, self.R2, -1.0)

    def feedthrough(self, measured_by, acting):
        """Matrix through which player ``acting``'s input enters ``measured_by``'s measurement."""
        _check_player(measured_by)
        _check_player(acting)
        if measured_by == acting:
            raise InvalidGameError("a player's input does not enter its own measurement")
        return self.D12 if measured_by == "min" else self.D21

    def matrices(self):
        """All matrices by name (DESIGN §1 names), e.g. for writing a game file."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.init}

    def replace(self, **changes):
        """A validated copy with some matrices changed, e.g. ``game.replace(R2=[[-0.5]])``."""
        data = self.matrices()
        data.update(changes)
        return LQGame(**data)

    def __repr__(self):
        return f"LQGame(n={self.n}, m1={self.m1}, m2={self.m2}, p1={self.p1}, p2={self.p2})"
