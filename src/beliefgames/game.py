"""Games: N players with their own costs (DESIGN §8), and the zero-sum game of the paper (§1).

    x[t+1] = A x + sum_i B_i u_i + w,                  w   ~ N(0, W)
    y_i[t] = C_i x + sum_{j != i} D_ij u_j + v_i,       v_i ~ N(0, V_i)
    J_i    = lim 1/T E sum_t  x'Q_i x + sum_j u_j' R_ij u_j       (player i minimises J_i)

:class:`Game` holds any number of named players (the order given is the order of play);
:class:`LQGame` keeps the paper's call and builds the two-player zero-sum case
``Q_min = Q, R_min = (R1, R2)``, ``Q_max = -Q, R_max = (-R1, -R2)``: the maximiser minimises
``-J``, so no sign flag exists anywhere in the library.  Every matrix is validated at
construction (shape, finiteness, symmetry, definiteness) and stored read-only.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

from .errors import InvalidGameError, ResourceLimitError

__all__ = ["Game", "PlayerSpec", "LQGame", "GameData", "frozen_matrix", "stack_games", "MAX_PLAYERS",
           "MAX_NAME_LENGTH", "check_players", "check_player_name", "random_generator"]

#: Relative tolerance of the symmetry checks.
SYMMETRY_RTOL = 1e-9
#: Relative tolerance of the test that two players' costs are exact negatives (zero-sum).
ZERO_SUM_RTOL = 1e-12


#: Largest magnitude of a game's entries: products and squares of such numbers stay finite in
#: every solve (1e308 entries would overflow already in the symmetrisation).  Scale the game instead.
MAX_ENTRY = 1e150
#: Largest dimension (states, inputs, measurements) a game may have; checked before its matrices are
#: converted or factorised (an n = 12000 game would take hours to validate and GBs to hold).  A module
#: constant so that a user with the memory can raise it: ``beliefgames.game.MAX_DIMENSION = 5000``.
MAX_DIMENSION = 2000
#: Most players a game may have.  The weight table alone has N^2 blocks, every round has N best responses,
#: and a best response faces the internal states of all N - 1 others: with 100 players, strategies of
#: order 20 already reach the order limit of a best response (``beliefgames.dynamics.ORDER_LIMIT``, 2000).
#: Checked before anything of the players is read; a module constant a user may raise.
MAX_PLAYERS = 100
#: Longest player name (characters).  Names are data from files: they go to the terminal, into figures
#: and into saved files, so a name is refused unless it is a string of at most this many printable
#: characters (``str.isprintable``: no control characters such as ESC, BEL or a newline, no format or
#: line-separator characters such as U+202E or U+2028; the plain space is allowed).
MAX_NAME_LENGTH = 64
#: Deepest nesting of lists a numeric array may have (a matrix is a list of rows; strategies over a
#: horizon add a stage axis): anything deeper is refused before it is walked.
MAX_NESTING = 8
_KINDS = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "byte strings", "M": "dates",
          "m": "time spans", "V": "raw records"}


def _leaf_problem(value):
    """Why a scalar is not a real number (None when it is one): no booleans, complex numbers,
    strings or dates are taken for numbers, however they would convert."""
    if isinstance(value, (bool, np.bool_)):
        return f"a boolean ({value!r})"
    if isinstance(value, numbers.Integral):  # digits from the bit length: str() of a huge int is refused by Python
        return None if abs(int(value)) <= MAX_ENTRY else f"an integer of about {int(int(value).bit_length() * 0.30103) + 1} digits"
    if isinstance(value, numbers.Real):
        return None
    if isinstance(value, numbers.Complex):
        return f"a complex number ({value!r})"
    if isinstance(value, (str, bytes)):
        return f"a string ({value[:20]!r})"
    return f"a {type(value).__name__}"


def _kind_problem(array):
    """Why an array is not one of real numbers (None when it is)."""
    kind = array.dtype.kind
    return None if kind not in _KINDS else f"an array of {_KINDS[kind]} (dtype {array.dtype})"


def _first_problem(value, index=()):
    """(index, reason) of the first entry of a nested list that is not a real number, or None.
    Entries may be lists, tuples, numpy arrays (rows of a matrix) or numbers."""
    if isinstance(value, np.ma.MaskedArray):  # np.ma.masked included: never drop a mask silently
        return index, _MASKED
    if hasattr(value, "__array__") and not isinstance(value, (np.ndarray, np.generic)):
        value = np.asarray(value)  # array-likes (a DataFrame, a tensor): judged by their dtype
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "O":
            return _first_problem(value.tolist(), index)
        reason = _kind_problem(value)
        return (index, reason) if reason else None
    if isinstance(value, (list, tuple, range)):
        for k, item in enumerate(value):
            found = _first_problem(item, index + (k,))
            if found:
                return found
        return None
    reason = _leaf_problem(value)
    return (index, reason) if reason else None


def _list_shape(value):
    """The leading sizes of a nested list, read off its first elements (cheap, before any walk)."""
    shape = []
    while isinstance(value, (list, tuple)):
        shape.append(len(value))
        value = value[0] if value else None
    return tuple(shape)


def check_dimensions(shape, what):
    """Refuse, before any allocation, a matrix with a side above :data:`MAX_DIMENSION`.  Only the
    matrix sides (the last two axes) count: a leading time axis (T stages of a finite-horizon
    strategy) is bounded by the memory estimate of the dynamics, not by this limit."""
    if any(int(d) > MAX_DIMENSION for d in shape[-2:]):
        raise ResourceLimitError(
            f"{what} is {' x '.join(map(str, shape))}, above the limit of {MAX_DIMENSION} per dimension "
            f"(about {8 * MAX_DIMENSION**2 / 2**20:.0f} MiB per matrix and minutes per factorisation); reduce the "
            "model first, or raise beliefgames.game.MAX_DIMENSION if this machine has the memory")


_MASKED = "a masked array (its mask would be ignored and the hidden entries used)"


def real_array(value, what):
    """``value`` as a float array of real, finite numbers of at most :data:`MAX_ENTRY` in magnitude.

    Strict at the boundary: booleans, complex numbers (also with a zero imaginary part), strings
    ("1.0"), dates and objects are refused, naming ``what`` and the entry, never converted.  A numpy
    masked array is refused too (converting it would drop the mask and use the hidden entries): fill
    it first (``value.filled(...)``).  Lists nested deeper than :data:`MAX_NESTING` are refused before
    they are walked.
    """
    if isinstance(value, np.ma.MaskedArray):
        raise InvalidGameError(f"{what} is {_MASKED}; give plain numbers, e.g. value.filled(0.0) or the "
                               "entries without the masked ones")
    if hasattr(value, "__array__") and not isinstance(value, np.ndarray):
        value = np.asarray(value)
    shape = value.shape if isinstance(value, np.ndarray) else _list_shape(value)
    if len(shape) > MAX_NESTING:
        raise InvalidGameError(f"{what} is nested {len(shape)} levels deep; a matrix is a list of rows (a stage axis "
                               f"adds one level, at most {MAX_NESTING} are accepted)")
    check_dimensions(shape, what)
    if isinstance(value, np.ndarray) and value.dtype.kind in _KINDS:
        raise InvalidGameError(f"{what} must hold real numbers, not {_KINDS[value.dtype.kind]} "
                               f"(an array of dtype {value.dtype})")
    try:
        found = None if isinstance(value, np.ndarray) and value.dtype.kind != "O" else _first_problem(value)
    except RecursionError:  # nested deeply below a shallow first entry: [1, [[[[...]]]]]
        raise InvalidGameError(f"{what} is nested too deeply to be a matrix (a matrix is a list of rows)") from None
    if found:
        index, reason = found
        at = "".join(f"[{k}]" for k in index)
        raise InvalidGameError(f"{what} must hold real numbers; its entry{' ' + at if at else ''} is {reason}")
    try:
        M = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError, RecursionError):
        raise InvalidGameError(f"{what} must be a real matrix of numbers (a nested list of rows of equal length)") \
            from None
    if not np.all(np.isfinite(M)):
        raise InvalidGameError(f"{what} has non-finite entries (NaN or infinity)")
    if M.size and np.max(np.abs(M)) > MAX_ENTRY:
        raise InvalidGameError(f"{what} has an entry of magnitude {np.max(np.abs(M)):.3g}, above {MAX_ENTRY:g}; "
                               "scale the game (its solutions scale with it)")
    return M


def check_count(value, what, minimum=0):
    """``value`` as an int if it is a whole number >= ``minimum`` (2.0 is accepted, 1.5, True, NaN,
    infinity and strings are not); an InvalidGameError naming ``what`` otherwise."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if (isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real)
            or not (isinstance(value, numbers.Integral) or math.isfinite(value)) or int(value) != value
            or value < minimum):
        kind = {0: "a non-negative integer", 1: "a positive integer"}.get(minimum, f"an integer >= {minimum}")
        raise InvalidGameError(f"{what} must be {kind}, not {value!r}")
    return int(value)


def check_tolerance(value, what, *, positive=False):
    """``value`` as a float if it is a finite number >= 0 (> 0 with ``positive``); an InvalidGameError
    naming ``what`` otherwise."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if (isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real) or not math.isfinite(value)
            or value < 0 or (positive and value == 0)):
        kind = "positive" if positive else "non-negative"
        raise InvalidGameError(f"{what} must be a finite {kind} number, not {value!r}")
    return float(value)


def random_generator(seed, what="seed"):
    """``numpy.random.default_rng(seed)`` with the seed checked: anything it takes (an integer >= 0, a
    sequence of them, a SeedSequence or Generator, None), but no boolean and no negative integer, and
    every refusal an InvalidGameError naming ``what`` (numpy's own are TypeError or ValueError)."""
    if isinstance(seed, (bool, np.bool_)) or (isinstance(seed, numbers.Integral) and seed < 0):
        raise InvalidGameError(f"{what} must be a non-negative integer (or anything numpy.random.default_rng takes), "
                               f"not {seed!r}")
    try:
        return np.random.default_rng(seed)
    except (TypeError, ValueError) as exc:
        raise InvalidGameError(f"{what} {seed!r} is not a seed numpy.random.default_rng takes ({exc})") from None


def check_players(names):
    """Refuse, before anything of the players is read, more than :data:`MAX_PLAYERS` players or a name
    that is not a safe player name (:func:`check_player_name`)."""
    count = len(names)
    if count > MAX_PLAYERS:
        raise ResourceLimitError(
            f"a game of {count} players is above the limit of {MAX_PLAYERS} (the weights alone are {count}^2 blocks "
            "and every best response faces the internal states of all the others); model groups of players as one "
            "player with several inputs, or raise beliefgames.game.MAX_PLAYERS if this machine has the time")
    for name in names:
        check_player_name(name)


def check_player_name(name):
    """``name`` if it is a safe player name: a non-empty string of at most :data:`MAX_NAME_LENGTH`
    printable characters (see there); an InvalidGameError showing it escaped (``repr``) otherwise.

    Names come from files and are printed, drawn and saved: a control character (ESC, BEL, a
    newline) would reach the terminal, and a format character (U+202E) reorders what is shown."""
    if not isinstance(name, str) or not name:
        raise InvalidGameError(f"player names must be non-empty strings, not {name!r}")
    if len(name) > MAX_NAME_LENGTH:
        raise InvalidGameError(f"player name {name[:20]!r}... has {len(name)} characters, above the limit of "
                               f"{MAX_NAME_LENGTH}; use a shorter name")
    if not name.isprintable():
        bad = next(c for c in name if not c.isprintable())
        raise InvalidGameError(f"player name {name!r} has the non-printable character {bad!r} (U+{ord(bad):04X}); "
                               "names may hold printable characters only (letters, digits, punctuation, spaces)")
    return name


def frozen_matrix(value, what):
    """``value`` as a read-only finite 2-D float array; ``what`` names it in errors."""
    M = real_array(value, what)
    if M.ndim != 2:
        raise InvalidGameError(f"{what} must be a 2-D matrix, got an array with {M.ndim} dimension(s)")
    M.flags.writeable = False
    return M


def _frozen(M):
    M = np.ascontiguousarray(M, dtype=float)
    M.flags.writeable = False
    return M


def _symmetric(M, what, kind=None):
    """Check symmetry (relative) and, if asked, definiteness (``"psd"``, ``"pd"``, ``"nd"``);
    return the symmetrised, read-only matrix."""
    norm = np.linalg.norm(M)
    if np.linalg.norm(M - M.T) > SYMMETRY_RTOL * max(norm, np.finfo(float).tiny):
        raise InvalidGameError(f"{what} must be symmetric; its largest asymmetry is {np.max(np.abs(M - M.T)):.3g}")
    S = 0.5 * (M + M.T)
    if kind is not None and S.size:
        eig = np.linalg.eigvalsh(S)
        floor = 100 * S.shape[0] * np.finfo(float).eps * float(np.max(np.abs(S)))
        if kind == "psd" and eig[0] < -floor:
            raise InvalidGameError(f"{what} must be positive semidefinite; its smallest eigenvalue is {eig[0]:.6g}")
        if kind == "pd" and not eig[0] > floor:
            raise InvalidGameError(f"{what} must be positive definite; its smallest eigenvalue is {eig[0]:.6g}")
        if kind == "nd" and not eig[-1] < -floor:
            raise InvalidGameError(f"{what} must be negative definite; its largest eigenvalue is {eig[-1]:.6g}")
    return _frozen(S)


def _shape(M, want, what, hint):
    if M.shape != want:
        raise InvalidGameError(f"{what} must be {want[0]} x {want[1]} ({hint}), got {M.shape[0]} x {M.shape[1]}")


def _horizon(value):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidGameError(f"horizon must be a positive integer (the number of stages T), not {value!r}")
    return int(value)


def _initial_mean(value, n):
    if value is None:
        return _frozen(np.zeros(n))
    mean = real_array(value, "x0_mean (the mean of the initial state)").reshape(-1)
    if mean.shape != (n,):
        raise InvalidGameError(f"x0_mean (the mean of the initial state) must have n = {n} entries, got {mean.size}")
    return _frozen(mean)


@dataclass(frozen=True, eq=False)
class PlayerSpec:
    """One player's data in a :class:`Game`.

    Parameters
    ----------
    B : (n, m) array_like
        How the player's input enters the state.
    C : (p, n) array_like
        The player's output matrix.
    V : (p, p) array_like
        Its measurement-noise covariance (positive definite).
    Q : (n, n) array_like
        Its state weight (symmetric; may be indefinite).
    R : mapping of player name to array_like
        Its weights on the players' inputs, ``R[j]`` of size m_j x m_j; its own entry is
        required and positive definite, a missing name means zero.
    D : mapping of player name to array_like, optional
        Feedthrough ``D[j]`` (p x m_j) of player j's input into this player's measurement
        (sensor jamming or spoofing); a missing name means zero.
    Qf : (n, n) array_like, optional
        Terminal weight ``x_T' Qf x_T`` of a finite-horizon game (default 0; symmetric).

    Notes
    -----
    Inside a game the arrays are validated and read-only, and ``R`` and ``D`` hold exactly the
    entries given (use :meth:`Game.weight` and :meth:`Game.feedthrough` for the zero defaults).
    """

    B: np.ndarray
    C: np.ndarray
    V: np.ndarray
    Q: np.ndarray
    R: Mapping = field(default_factory=dict)
    D: Mapping = field(default_factory=dict)
    Qf: np.ndarray | None = None

    def __reduce__(self):  # its weight tables may be read-only mapping proxies, which do not pickle
        return (PlayerSpec, (self.B, self.C, self.V, self.Q, dict(self.R), dict(self.D), self.Qf))

    @property
    def m(self):
        """Number of the player's inputs."""
        return np.shape(self.B)[1]

    @property
    def p(self):
        """Number of the player's measurements."""
        return np.shape(self.C)[0]


@dataclass(frozen=True, eq=False)
class GameData:
    """The arrays of a game, or of a stack of equal-sized games (a leading batch axis), in the
    form the system builder reads (:mod:`beliefgames.system`).

    ``R[(i, j)]`` is player i's weight on player j's input for every pair (zeros included);
    ``D[(i, j)]`` holds only the non-zero feedthrough blocks.
    """

    names: tuple
    n: int
    A: np.ndarray
    W: np.ndarray
    B: dict
    C: dict
    V: dict
    Q: dict
    R: dict
    D: dict
    Qf: dict = None
    horizon: int | None = None
    x0_mean: np.ndarray = None
    X0: np.ndarray = None

    @property
    def size(self):
        """Number of games in the stack (1 for a single game)."""
        return self.A.shape[0] if self.A.ndim == 3 else 1

    def take(self, items):
        """The sub-stack of the given items (a stack only)."""
        def pick(table):
            return {key: value[items] for key, value in table.items()}

        return GameData(self.names, self.n, self.A[items], self.W[items], pick(self.B), pick(self.C),
                        pick(self.V), pick(self.Q), pick(self.R), pick(self.D), pick(self.Qf), self.horizon,
                        self.x0_mean[items], self.X0[items])


class Game:
    """A stochastic LQ dynamic game with N players, each minimising its own cost (DESIGN §8).

    Parameters
    ----------
    A : (n, n) array_like
        State matrix.
    W : (n, n) array_like
        Process-noise covariance (positive semidefinite).
    players : mapping of name to PlayerSpec
        The players in the order of play (the order of the mapping).
    horizon : int, optional
        A finite horizon T: stages t = 0..T-1 and the cost ``J_i = E[sum_{t<T} stage + x_T' Qf_i x_T]``
        (a total, not an average).  None (default) is the stationary, average-cost game.
    x0_mean, X0 : array_like, optional
        Mean and covariance of the initial state.  Default 0 and, with a horizon, I (the prior then
        enters the cost), without one 0 (the ergodic costs do not depend on it; simulations start
        from it).

    Raises
    ------
    InvalidGameError
        Naming the player and the key of the first malformed entry.

    Examples
    --------
    >>> import beliefgames as bg
    >>> g = bg.Game(A=[[0.9]], W=[[1.0]], players={
    ...     "a": bg.PlayerSpec(B=[[1.0]], C=[[1.0]], V=[[1.0]], Q=[[1.0]], R={"a": [[1.0]]}),
    ...     "b": bg.PlayerSpec(B=[[0.5]], C=[[1.0]], V=[[2.0]], Q=[[0.5]], R={"b": [[1.0]], "a": [[0.1]]})})
    >>> g.names, g.n, g.zero_sum
    (('a', 'b'), 1, False)
    """

    def __init__(self, A, W, players, *, horizon=None, x0_mean=None, X0=None):
        self._setup(A, W, players, x0_mean, X0, checked=False, horizon=horizon)

    # -- construction --------------------------------------------------------------------
    def _setup(self, A, W, players, x0_mean, X0, checked, horizon=None):
        self._horizon = _horizon(horizon)
        explicit_X0 = X0 is not None
        A = frozen_matrix(A, "A (the state matrix)")
        if A.shape[0] != A.shape[1] or A.shape[0] == 0:
            raise InvalidGameError(f"A (the state matrix) must be square and non-empty, got shape {A.shape}")
        n = A.shape[0]
        W = frozen_matrix(W, "W (the process-noise covariance)")
        _shape(W, (n, n), "W (the process-noise covariance)", "n x n, n from A")
        W = _symmetric(W, "W (the process-noise covariance)", None if checked else "psd")
        if not isinstance(players, Mapping) or not players:
            raise InvalidGameError("players must be a non-empty mapping of player names to PlayerSpec")
        names = tuple(players)
        check_players(names)
        for name in names:
            if not isinstance(players[name], PlayerSpec):
                raise InvalidGameError(f"player {name!r} must be a PlayerSpec, not {type(players[name]).__name__}")
        dims = {}
        specs = {}
        for name in names:  # B and C first: they fix every player's dimensions
            spec = players[name]
            B = frozen_matrix(spec.B, f"player {name!r}: B (its input matrix)")
            C = frozen_matrix(spec.C, f"player {name!r}: C (its output matrix)")
            if B.shape[0] != n:
                raise InvalidGameError(f"player {name!r}: B (its input matrix) must have n = {n} rows, got {B.shape[0]}")
            if C.shape[1] != n:
                raise InvalidGameError(f"player {name!r}: C (its output matrix) must have n = {n} columns, "
                                       f"got {C.shape[1]}")
            if B.shape[1] == 0 or C.shape[0] == 0:
                raise InvalidGameError(f"player {name!r} needs at least one input and one measurement "
                                       f"(B is {B.shape[0]} x {B.shape[1]}, C is {C.shape[0]} x {C.shape[1]})")
            dims[name] = (B.shape[1], C.shape[0])
            specs[name] = (B, C)
        validated = {}
        for name in names:
            validated[name] = self._player(name, players[name], specs[name], dims, n, checked)
        self._A, self._W, self._n = A, W, n
        self._players = MappingProxyType(validated)
        self._names = names
        self._dims = dims
        self._x0_mean = _initial_mean(x0_mean, n)
        X0 = (np.zeros((n, n)) if self._horizon is None else np.eye(n)) if X0 is None else X0
        X0 = frozen_matrix(X0, "X0 (the covariance of the initial state)")
        _shape(X0, (n, n), "X0 (the covariance of the initial state)", "n x n")
        self._X0 = _symmetric(X0, "X0 (the covariance of the initial state)", "psd")
        if not hasattr(self, "_x0_given"):
            self._x0_given = X0 is not None and explicit_X0
        self._data = self._build_data()
        self._zero_sum = self._is_zero_sum()
        self._sealed = True

    @staticmethod
    def _player(name, spec, BC, dims, n, checked):
        B, C = BC
        m, p = dims[name]
        who = f"player {name!r}"
        V = frozen_matrix(spec.V, f"{who}: V (its measurement-noise covariance)")
        _shape(V, (p, p), f"{who}: V (its measurement-noise covariance)", "p x p, p from its C")
        V = _symmetric(V, f"{who}: V (its measurement-noise covariance)", None if checked else "pd")
        Q = frozen_matrix(spec.Q, f"{who}: Q (its state weight)")
        _shape(Q, (n, n), f"{who}: Q (its state weight)", "n x n")
        Q = _symmetric(Q, f"{who}: Q (its state weight)")
        for key, table in (("R", spec.R), ("D", spec.D)):
            if not isinstance(table, Mapping):
                raise InvalidGameError(f"{who}: {key} must be a mapping of player names to matrices")
            unknown = [j for j in table if j not in dims]
            if unknown:
                raise InvalidGameError(f"{who}: {key} names unknown player(s) {', '.join(map(repr, unknown))}; "
                                       f"the players are {', '.join(map(repr, dims))}")
        if name not in spec.R:
            raise InvalidGameError(f"{who}: R must contain its own input weight R[{name!r}] (positive definite)")
        R = {}
        for j, value in spec.R.items():
            what = f"{who}: R[{j!r}] (its weight on {'its own' if j == name else f'player {j!r}' + chr(39) + 's'} input)"
            M = frozen_matrix(value, what)
            _shape(M, (dims[j][0], dims[j][0]), what, f"m x m, m the number of player {j!r}'s inputs")
            R[j] = _symmetric(M, what, "pd" if (j == name and not checked) else None)
        Qf = None
        if spec.Qf is not None:
            Qf = frozen_matrix(spec.Qf, f"{who}: Qf (its terminal weight)")
            _shape(Qf, (n, n), f"{who}: Qf (its terminal weight)", "n x n")
            Qf = _symmetric(Qf, f"{who}: Qf (its terminal weight)")
        D = {}
        for j, value in spec.D.items():
            what = f"{who}: D[{j!r}] (the feedthrough of player {j!r}'s input into its measurement)"
            if j == name:
                raise InvalidGameError(f"{who}: D may not contain its own name: a player's input does not enter "
                                       "its own measurement")
            M = frozen_matrix(value, what)
            _shape(M, (p, dims[j][0]), what, f"p x m, p its measurements, m player {j!r}'s inputs")
            D[j] = M
        return PlayerSpec(B=B, C=C, V=V, Q=Q, R=MappingProxyType(R), D=MappingProxyType(D), Qf=Qf)

    def _build_data(self):
        P = self._players
        zeros = {j: _frozen(np.zeros((self._dims[j][0],) * 2)) for j in self._names}
        R = {(i, j): P[i].R.get(j, zeros[j]) for i in self._names for j in self._names}
        D = {(i, j): M for i in self._names for j, M in P[i].D.items() if np.any(M)}
        zero = _frozen(np.zeros((self._n, self._n)))
        Qf = {i: zero if P[i].Qf is None else P[i].Qf for i in self._names}
        return GameData(self._names, self._n, self._A, self._W, {i: P[i].B for i in self._names},
                        {i: P[i].C for i in self._names}, {i: P[i].V for i in self._names},
                        {i: P[i].Q for i in self._names}, R, D, Qf, self._horizon, self._x0_mean, self._X0)

    def _is_zero_sum(self):
        if len(self._names) != 2:
            return False
        a, b = self._names
        d = self._data

        def negatives(X, Y):
            return np.allclose(X, -Y, rtol=ZERO_SUM_RTOL, atol=0.0)

        return (negatives(d.Q[a], d.Q[b]) and negatives(d.Qf[a], d.Qf[b])
                and all(negatives(d.R[(a, j)], d.R[(b, j)]) for j in (a, b)))

    def __setattr__(self, name, value):
        if not self.__dict__.get("_sealed"):
            object.__setattr__(self, name, value)
            return
        raise AttributeError(f"{type(self).__name__} is read-only; use replace() for a modified copy")

    # -- data -----------------------------------------------------------------------------
    @property
    def A(self):
        """State matrix."""
        return self._A

    @property
    def W(self):
        """Process-noise covariance."""
        return self._W

    @property
    def n(self):
        """State dimension."""
        return self._n

    @property
    def x0_mean(self):
        """Mean of the initial state."""
        return self._x0_mean

    @property
    def X0(self):
        """Covariance of the initial state."""
        return self._X0

    @property
    def horizon(self):
        """The finite horizon T, or None for the stationary (average-cost) game."""
        return self._horizon

    @property
    def players(self):
        """The validated players, name -> :class:`PlayerSpec`, in the order of play."""
        return self._players

    @property
    def names(self):
        """The players' names in the order of play."""
        return self._names

    @property
    def data(self):
        """The :class:`GameData` the system builder reads."""
        return self._data

    @property
    def zero_sum(self):
        """True for two players whose costs are exact negatives (``Q_2 = -Q_1``, ``R_2j = -R_1j``):
        the first player minimises ``J = J_1`` and the second maximises it, so the two-player
        conveniences (value bracket, exploitability, ``cost_min``/``cost_max``) apply."""
        return self._zero_sum

    def check_player(self, name):
        """Raise :class:`InvalidGameError` unless ``name`` is one of the players."""
        if name not in self._players:
            raise InvalidGameError(f"unknown player {name!r}; the players are {', '.join(map(repr, self._names))}")

    def player(self, name):
        """The :class:`PlayerSpec` of player ``name``."""
        self.check_player(name)
        return self._players[name]

    def inputs(self, name):
        """Number of player ``name``'s inputs."""
        self.check_player(name)
        return self._dims[name][0]

    def measurements(self, name):
        """Number of player ``name``'s measurements."""
        self.check_player(name)
        return self._dims[name][1]

    def weight(self, i, j):
        """Player i's weight ``R_ij`` on player j's input (zero if the game gives none)."""
        self.check_player(i)
        self.check_player(j)
        return self._data.R[(i, j)]

    def feedthrough(self, measured_by, acting):
        """``D_ij``: how player ``acting``'s input enters ``measured_by``'s measurement (zero if none)."""
        self.check_player(measured_by)
        self.check_player(acting)
        if measured_by == acting:
            raise InvalidGameError("a player's input does not enter its own measurement")
        return self._players[measured_by].D.get(acting, np.zeros((self._dims[measured_by][1], self._dims[acting][0])))

    def other(self, name):
        """The other player of a two-player game."""
        self.check_player(name)
        if len(self._names) != 2:
            raise InvalidGameError(f"Game.other ('the other player') needs a two-player game, but this game has "
                                   f"{len(self._names)} players ({', '.join(map(repr, self._names))}); use "
                                   f"[j for j in game.names if j != {name!r}]")
        return self._names[1] if name == self._names[0] else self._names[0]

    def _arguments(self):
        """The constructor's arguments that rebuild this game (defaults left to the constructor)."""
        return {"A": self._A, "W": self._W, "players": dict(self._players), "horizon": self._horizon,
                "x0_mean": self._x0_mean, "X0": self._X0 if self._x0_given else None}

    def __reduce__(self):
        """Pickling rebuilds the game through its validating constructor: an unpickled game is
        checked again and read-only like any other (never a writeable copy of the arrays)."""
        return (_rebuild, (type(self), self._arguments()))

    def replace(self, **changes):
        """A validated copy with some data changed (``A``, ``W``, ``players``, ``horizon``, ``x0_mean``, ``X0``)."""
        data = self._arguments()
        unknown = sorted(set(changes) - set(data))
        if unknown:
            raise InvalidGameError(f"unknown field(s) {', '.join(map(repr, unknown))}; a Game has {', '.join(data)}")
        data.update(changes)
        return Game(data.pop("A"), data.pop("W"), data.pop("players"), **data)

    def __repr__(self):
        parts = ", ".join(f"{k}: m={m}, p={p}" for k, (m, p) in self._dims.items())
        kind = ", zero-sum" if self._zero_sum else ""
        horizon = "" if self._horizon is None else f", horizon={self._horizon}"
        return f"Game(n={self._n}, players={{{parts}}}{kind}{horizon})"


_LQ_DESCRIPTION = {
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
    "Qf": "the terminal weight",
}
_LQ_SHAPES = {"A": ("n", "n"), "B1": ("n", "m1"), "B2": ("n", "m2"), "C1": ("p1", "n"), "C2": ("p2", "n"),
              "W": ("n", "n"), "V1": ("p1", "p1"), "V2": ("p2", "p2"), "Q": ("n", "n"), "R1": ("m1", "m1"),
              "R2": ("m2", "m2"), "D12": ("p1", "m2"), "D21": ("p2", "m1"), "X0": ("n", "n"), "Qf": ("n", "n")}
_LQ_DEFINITENESS = {"W": "psd", "V1": "pd", "V2": "pd", "Q": "psd", "R1": "pd", "R2": "nd", "X0": "psd", "Qf": "psd"}
_LQ_NAMES = ("A", "B1", "B2", "C1", "C2", "W", "V1", "V2", "Q", "R1", "R2", "D12", "D21", "x0_mean", "X0", "Qf",
             "horizon")


class LQGame(Game):
    """The paper's two-player zero-sum game with partial, asymmetric information (DESIGN §1).

    ``x+ = A x + B1 u1 + B2 u2 + w``, ``y1 = C1 x + D12 u2 + v1``, ``y2 = C2 x + D21 u1 + v2``,
    ``J = lim 1/T E sum x'Qx + u1'R1 u1 + u2'R2 u2``; player ``"min"`` minimises J, player
    ``"max"`` maximises it.  It is the :class:`Game` with players ``"min"`` (``Q``, ``R1``, ``R2``)
    and ``"max"`` (``-Q``, ``-R1``, ``-R2``), so everything that takes a game takes it.

    All matrices are validated (shapes, finiteness, symmetry and definiteness: W, Q >= 0;
    V1, V2, R1 > 0; R2 < 0) with messages that use the names above.

    Parameters
    ----------
    A, B1, B2, C1, C2, W, V1, V2, Q, R1, R2 : array_like
        The data of DESIGN §1.
    D12, D21 : array_like, optional
        Feedthrough of the maximiser's input into the minimiser's measurement (p1 x m2) and of
        the minimiser's input into the maximiser's measurement (p2 x m1); zero by default.
    x0_mean, X0 : array_like, optional
        Mean and covariance of the initial state (default 0, and X0 = 0 for the stationary game,
        I with a horizon).
    Qf : array_like, optional
        Terminal weight ``x_T' Qf x_T`` of a finite-horizon game (positive semidefinite; default 0).
    horizon : int, optional
        A finite horizon T (the cost is then the expected total over t = 0..T-1 plus the terminal term).

    Examples
    --------
    >>> import beliefgames as bg
    >>> g = bg.LQGame(A=[[0.5]], B1=[[1]], B2=[[1]], C1=[[1]], C2=[[1]], W=[[1]],
    ...               V1=[[1]], V2=[[1]], Q=[[1]], R1=[[1]], R2=[[-10]])
    >>> g.n, g.m1, g.m2, g.p1, g.p2, g.names, g.zero_sum
    (1, 1, 1, 1, 1, ('min', 'max'), True)
    """

    def __init__(self, A, B1, B2, C1, C2, W, V1, V2, Q, R1, R2, D12=None, D21=None, x0_mean=None, X0=None, Qf=None,
                 horizon=None):
        M = {name: frozen_matrix(value, f"{name} ({_LQ_DESCRIPTION[name]})")
             for name, value in (("A", A), ("B1", B1), ("B2", B2), ("C1", C1), ("C2", C2), ("W", W), ("V1", V1),
                                 ("V2", V2), ("Q", Q), ("R1", R1), ("R2", R2))}
        if M["A"].shape[0] != M["A"].shape[1] or M["A"].shape[0] == 0:
            raise InvalidGameError(f"A (the state matrix) must be square and non-empty, got shape {M['A'].shape}")
        dims = {"n": M["A"].shape[0], "m1": M["B1"].shape[1], "m2": M["B2"].shape[1],
                "p1": M["C1"].shape[0], "p2": M["C2"].shape[0]}
        n = dims["n"]
        object.__setattr__(self, "_x0_given", X0 is not None)  # replace() keeps only an X0 that was given
        X0 = (np.zeros((n, n)) if horizon is None else np.eye(n)) if X0 is None else X0
        for name, value, default in (("D12", D12, (dims["p1"], dims["m2"])), ("D21", D21, (dims["p2"], dims["m1"])),
                                     ("X0", X0, (n, n)), ("Qf", Qf, (n, n))):
            M[name] = frozen_matrix(np.zeros(default) if value is None else value, f"{name} ({_LQ_DESCRIPTION[name]})")
        for name, (rows, cols) in _LQ_SHAPES.items():
            want = (dims[rows], dims[cols])
            if M[name].shape != want:
                raise InvalidGameError(
                    f"{name} ({_LQ_DESCRIPTION[name]}) must be {rows} x {cols} = {want[0]} x {want[1]} "
                    f"(n from A, m1/m2 from B1/B2, p1/p2 from C1/C2), got {M[name].shape[0]} x {M[name].shape[1]}")
        for name, kind in _LQ_DEFINITENESS.items():
            M[name] = _symmetric(M[name], f"{name} ({_LQ_DESCRIPTION[name]})", kind)
        players = {
            "min": PlayerSpec(B=M["B1"], C=M["C1"], V=M["V1"], Q=M["Q"], R={"min": M["R1"], "max": M["R2"]},
                              D={"max": M["D12"]}, Qf=M["Qf"]),
            "max": PlayerSpec(B=M["B2"], C=M["C2"], V=M["V2"], Q=_frozen(-M["Q"]),
                              R={"min": _frozen(-M["R1"]), "max": _frozen(-M["R2"])}, D={"min": M["D21"]},
                              Qf=_frozen(-M["Qf"])),
        }
        self._setup(M["A"], M["W"], players, x0_mean, M["X0"], checked=True, horizon=horizon)
        object.__setattr__(self, "_matrices", {**M, "x0_mean": self._x0_mean, "X0": self._X0, "horizon": self._horizon})

    def __getattr__(self, name):
        # the paper's names: game.B1, game.R2, ... (only reached when normal lookup fails)
        matrices = self.__dict__.get("_matrices")
        if matrices is not None and name in matrices:
            return matrices[name]
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")

    @property
    def m1(self):
        """Number of the minimiser's inputs."""
        return self._dims["min"][0]

    @property
    def m2(self):
        """Number of the maximiser's inputs."""
        return self._dims["max"][0]

    @property
    def p1(self):
        """Number of the minimiser's measurements."""
        return self._dims["min"][1]

    @property
    def p2(self):
        """Number of the maximiser's measurements."""
        return self._dims["max"][1]

    def matrices(self):
        """All matrices by their DESIGN §1 names (zero defaults included), e.g. for a game file."""
        return {name: self._matrices[name] for name in _LQ_NAMES}

    def _arguments(self):
        data = self.matrices()
        if not self._x0_given:
            data["X0"] = None  # the default follows the horizon (0 stationary, I finite)
        return data

    def replace(self, **changes):
        """A validated copy with some matrices changed, e.g. ``game.replace(R2=[[-0.5]])``."""
        unknown = sorted(set(changes) - set(_LQ_NAMES))
        if unknown:
            raise InvalidGameError(f"unknown matrix name(s) {', '.join(map(repr, unknown))}; "
                                   f"an LQGame has {', '.join(_LQ_NAMES)}")
        data = self._arguments()
        data.update(changes)
        return LQGame(**data)

    def __repr__(self):
        horizon = "" if self.horizon is None else f", horizon={self.horizon}"
        return f"LQGame(n={self.n}, m1={self.m1}, m2={self.m2}, p1={self.p1}, p2={self.p2}{horizon})"


def stack_games(games):
    """The :class:`GameData` of equal-sized games stacked on a leading batch axis.

    Raises
    ------
    InvalidGameError
        If the games do not have the same players, dimensions and feedthrough pattern.
    """
    games = list(games)
    if not games:
        raise InvalidGameError("stack_games needs at least one game")
    first = games[0].data
    for g in games[1:]:
        d = g.data
        if (d.names != first.names or d.A.shape != first.A.shape or set(d.D) != set(first.D) or d.horizon != first.horizon
                or any(d.B[i].shape != first.B[i].shape or d.C[i].shape != first.C[i].shape for i in d.names)):
            raise InvalidGameError("stacked games must have the same players, dimensions and feedthrough pattern")
    data = [g.data for g in games]

    def stack(key):
        return {k: np.stack([getattr(d, key)[k] for d in data]) for k in getattr(first, key)}

    return GameData(first.names, first.n, np.stack([d.A for d in data]), np.stack([d.W for d in data]),
                    stack("B"), stack("C"), stack("V"), stack("Q"), stack("R"), stack("D"), stack("Qf"), first.horizon,
                    np.stack([d.x0_mean for d in data]), np.stack([d.X0 for d in data]))


def _rebuild(cls, arguments):
    """Unpickling: the validating constructor of ``cls`` (see :meth:`Game.__reduce__`)."""
    arguments = dict(arguments)
    if cls is LQGame or issubclass(cls, LQGame):
        return cls(**arguments)
    return cls(arguments.pop("A"), arguments.pop("W"), arguments.pop("players"), **arguments)
