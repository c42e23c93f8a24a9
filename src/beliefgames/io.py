"""Reading and writing games: TOML, JSON, NPZ (never with pickle) and MATLAB .mat.

A game file holds the matrices of DESIGN §1 under their names (``A``, ``B1``, ...,
optional ``D12``, ``D21``, ``x0_mean``, ``X0``).  In TOML they live in one ``[game]``
table; in JSON either at the top level or under a ``"game"`` key (so a ``result.json``
is a game file too).  Each matrix is a nested list of rows; a scalar is accepted for a
1 x 1 matrix and a flat list for a row or column vector where the dimensions make it
unambiguous (``B1``, ``B2`` flat are columns, ``C1``, ``C2`` flat are rows).
"""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path

import numpy as np

from .errors import GameFileError, InvalidGameError
from .game import LQGame

__all__ = ["load_game", "game_from_mapping", "game_to_dict", "game_to_toml", "write_json", "FORMATS"]

_REQUIRED = ("A", "B1", "B2", "C1", "C2", "W", "V1", "V2", "Q", "R1", "R2")
_OPTIONAL = ("D12", "D21", "x0_mean", "X0")
FORMATS = (".toml", ".json", ".npz", ".mat")


def load_game(path):
    """Read a game from a ``.toml``, ``.json``, ``.npz`` or ``.mat`` file.

    Raises
    ------
    GameFileError
        If the file is missing, unreadable, of an unknown format, or not a game file.
    InvalidGameError
        If a matrix is missing, unknown, malformed or of the wrong definiteness; the
        message starts with the file name and names the key.
    """
    path = Path(path)
    if path.is_dir():
        raise GameFileError(f"{path}: is a directory, not a game file")
    if not path.is_file():
        raise GameFileError(f"{path}: no such file")
    suffix = path.suffix.lower()
    readers = {".toml": _read_toml, ".json": _read_json, ".npz": _read_npz, ".mat": _read_mat}
    if suffix not in readers:
        raise GameFileError(f"{path}: unknown game-file format {suffix!r}; use one of {', '.join(FORMATS)}")
    try:
        mapping = readers[suffix](path)
    except GameFileError:
        raise
    except Exception as exc:  # parse errors of four libraries: one message, no traceback
        raise GameFileError(f"{path}: cannot read {suffix[1:].upper()} file ({exc})") from None
    try:
        return game_from_mapping(mapping)
    except InvalidGameError as exc:
        raise InvalidGameError(f"{path}: {exc}") from None


def _read_toml(path):
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    extra = sorted(set(data) - {"game"})
    if extra:
        raise GameFileError(f"{path}: unknown top-level key(s) {', '.join(map(repr, extra))}; "
                            "put the matrices in one [game] table")
    if "game" not in data or not isinstance(data["game"], dict):
        raise GameFileError(f"{path}: no [game] table (run 'beliefgames example paper' for a template)")
    return data["game"]


def _read_json(path):
    with open(path, encoding="utf-8") as fh:
        data = json.load(fh)
    if not isinstance(data, dict):
        raise GameFileError(f"{path}: a JSON game file must hold an object of matrices")
    game = data.get("game", data)
    if not isinstance(game, dict):
        raise GameFileError(f"{path}: \"game\" must be an object of matrices")
    return game


def _read_npz(path):
    with np.load(path, allow_pickle=False) as archive:
        return {key: archive[key] for key in archive.files}


def _read_mat(path):
    import scipy.io

    data = scipy.io.loadmat(path)
    return {key: value for key, value in data.items() if not key.startswith("__")}


def _array(key, value):
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidGameError(f"key {key!r} must be a matrix of numbers (a nested list of rows)") from None
    if arr.ndim > 2:
        raise InvalidGameError(f"key {key!r} must be a matrix, got an array with {arr.ndim} dimensions")
    return arr


def _shape_to(key, arr, rows, cols):
    """Turn a scalar or flat list into a (rows x cols) matrix where that is unambiguous."""
    if arr.ndim == 2:
        return arr
    if arr.ndim == 0 and (rows, cols) == (1, 1):
        return arr.reshape(1, 1)
    if arr.ndim == 1 and rows == 1 and arr.size == cols:
        return arr.reshape(1, cols)
    if arr.ndim == 1 and cols == 1 and arr.size == rows:
        return arr.reshape(rows, 1)
    given = "a scalar" if arr.ndim == 0 else f"a flat list of {arr.size} numbers"
    raise InvalidGameError(f"key {key!r} is {given} but must be a {rows} x {cols} matrix; "
                           "write it as a nested list of rows")


def game_from_mapping(mapping):
    """Build an :class:`LQGame` from a mapping of matrix names to array-likes.

    Raises
    ------
    InvalidGameError
        Naming unknown keys, missing keys, and malformed entries.
    """
    unknown = sorted(set(mapping) - set(_REQUIRED) - set(_OPTIONAL))
    if unknown:
        raise InvalidGameError(f"unknown key(s) {', '.join(map(repr, unknown))}; "
                               f"a game has {', '.join(_REQUIRED + _OPTIONAL)}")
    missing = [key for key in _REQUIRED if key not in mapping]
    if missing:
        raise InvalidGameError(f"missing key(s) {', '.join(map(repr, missing))}")
    arrays = {key: _array(key, value) for key, value in mapping.items()}

    def dim(key, axis):
        """A dimension read off a matrix; a flat B is a column, a flat C a row."""
        arr = arrays[key]
        return arr.shape[axis] if arr.ndim == 2 else 1

    n = dim("A", 0)
    m1, m2, p1, p2 = dim("B1", 1), dim("B2", 1), dim("C1", 0), dim("C2", 0)
    expected = {"A": (n, n), "B1": (n, m1), "B2": (n, m2), "C1": (p1, n), "C2": (p2, n),
                "W": (n, n), "V1": (p1, p1), "V2": (p2, p2), "Q": (n, n), "R1": (m1, m1),
                "R2": (m2, m2), "D12": (p1, m2), "D21": (p2, m1), "X0": (n, n)}
    matrices = {key: (arr.reshape(-1) if key == "x0_mean" else _shape_to(key, arr, *expected[key]))
                for key, arr in arrays.items()}
    return LQGame(**matrices)


def game_to_dict(game):
    """The game's matrices as nested lists (JSON-ready), zero defaults included."""
    return {key: np.asarray(value).tolist() for key, value in game.matrices().items()}


def _toml_value(value):
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(float(value))


def game_to_toml(game, comment=None):
    """A TOML game file (one ``[game]`` table) that :func:`load_game` reads back exactly."""
    lines = [f"# {line}" for line in (comment or "").splitlines()]
    lines.append("[game]")
    for key, value in game_to_dict(game).items():
        lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _dumps(value, indent=0):
    """JSON with one key per line but every list of numbers (a matrix row) on one line."""
    pad = "  " * (indent + 1)
    if isinstance(value, dict) and value:
        items = [f"{pad}{json.dumps(k)}: {_dumps(v, indent + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + "  " * indent + "}"
    if isinstance(value, list) and value and any(isinstance(v, dict) for v in value):
        return "[\n" + ",\n".join(pad + _dumps(v, indent + 1) for v in value) + "\n" + "  " * indent + "]"
    return json.dumps(value, allow_nan=False)


def write_json(path, data):
    """Write ``data`` as JSON atomically (never a half-written file); NaN is refused."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(_dumps(data) + "\n", encoding="utf-8")
    os.replace(tmp, path)
