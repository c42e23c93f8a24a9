"""Reading and writing games: TOML, JSON, NPZ (never with pickle) and MATLAB .mat.

Two forms (DESIGN §9):

* the two-player zero-sum game of DESIGN §1: the matrices under their names (``A``, ``B1``, ...,
  optional ``D12``, ``D21``, ``x0_mean``, ``X0``); in TOML in one ``[game]`` table, in JSON at the
  top level or under a ``"game"`` key; NPZ and MAT files hold this form;
* a general game of N players (DESIGN §8): ``[game]`` with ``A``, ``W`` (optional ``x0_mean``,
  ``X0``) and one table ``[players.NAME]`` per player, in play order, with ``B``, ``C``, ``V``,
  ``Q``, an inline table ``R`` of weights on the players' inputs by name (a missing name means 0;
  its own is required) and an optional inline table ``D`` of feedthrough from other players'
  inputs.  In JSON ``"players"`` sits beside ``"game"`` or inside it (as in a ``result.json``,
  which is therefore a game file too).

Each matrix is a nested list of rows; a scalar is accepted for a 1 x 1 matrix and a flat list
for a row or column vector where the dimensions make it unambiguous (a flat ``B`` is a column,
a flat ``C`` a row).
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
import tempfile
import tomllib
import zipfile
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .errors import GameFileError, InvalidGameError, ResourceLimitError
from .game import LQ_KEYS, LQ_REQUIRED, Game, LQGame, PlayerSpec
from .strategy import LinearStrategy
from .validation import COMPRESSIONS, check_count, check_dimensions, check_player_name, check_players

__all__ = ["load_game", "game_from_mapping", "game_to_dict", "game_to_toml", "write_json", "write_text",
           "write_atomically", "null_nonfinite", "load_result", "SavedResult", "check_run_layout", "FORMATS"]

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
    with _naming(path):
        try:
            mapping = readers[suffix](path)
        except (GameFileError, InvalidGameError, ResourceLimitError):
            raise
        except Exception as exc:  # parse errors of four libraries: one message, no traceback
            raise GameFileError(f"{path}: cannot read {suffix[1:].upper()} file ({exc})") from None
        return game_from_mapping(mapping)


@contextlib.contextmanager
def _naming(path):
    """Errors about a file's content (a malformed entry, a size above a limit) start with its name."""
    try:
        yield
    except (InvalidGameError, ResourceLimitError) as exc:
        raise type(exc)(f"{path}: {exc}") from None


def _read_toml(path):
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    extra = sorted(set(data) - {"game", "players"})
    if extra:
        raise GameFileError(f"{path}: unknown top-level key(s) {', '.join(map(repr, extra))}; "
                            "put the matrices in one [game] table (and players in [players.NAME] tables)")
    if "game" not in data or not isinstance(data["game"], dict):
        raise GameFileError(f"{path}: no [game] table (run 'beliefgames example paper' for a template)")
    return _with_players(path, data["game"], data.get("players"))


def _with_players(path, game, players):
    if players is None:
        return game
    if "players" in game:
        raise GameFileError(f"{path}: the players are given twice (beside and inside the game table)")
    if not isinstance(players, dict):
        raise GameFileError(f"{path}: \"players\" must be a table of players by name")
    return {**game, "players": players}


def _unique_keys(pairs):
    """JSON objects with a key given twice are refused (as TOML does), never the last one taken."""
    seen = {}
    for key, value in pairs:
        if key in seen:
            raise GameFileError(f"the key {key!r} is given twice in one object")
        seen[key] = value
    return seen


#: Deepest nesting of objects and lists a JSON file may have.  The files of beliefgames nest about 8
#: levels (a step's belief model: steps, step, model, matrix, row); deeper content is refused on
#: reading, before anything walks it (deeply nested input would otherwise end in a RecursionError).
MAX_JSON_DEPTH = 32


def _json_object(path):
    """A JSON file's content, duplicated keys refused, at most :data:`MAX_JSON_DEPTH` levels deep; any
    failure a GameFileError naming the file."""
    too_deep = GameFileError(f"{path}: nested more than {MAX_JSON_DEPTH} levels deep; a game or result file holds "
                             "matrices as lists of rows (about 8 levels in all): this is not one")
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh, object_pairs_hook=_unique_keys)
    except GameFileError as exc:
        raise GameFileError(f"{path}: {exc}") from None
    except RecursionError:  # deeper than the parser's own limit (about 1000 levels)
        raise too_deep from None
    except (OSError, ValueError) as exc:  # ValueError: JSON syntax, or a file that is not UTF-8
        raise GameFileError(f"{path}: cannot read JSON file ({exc})") from None
    if not _within_depth(data, MAX_JSON_DEPTH):
        raise too_deep
    return data


def _within_depth(data, limit):
    """Whether no object or list in ``data`` lies more than ``limit`` levels deep (no recursion)."""
    stack = [(data, 1)] if isinstance(data, (dict, list)) else []
    while stack:  # only objects and lists are pushed
        value, depth = stack.pop()
        if depth > limit:
            return False
        for item in value.values() if isinstance(value, dict) else value:
            if isinstance(item, (dict, list)):
                stack.append((item, depth + 1))
    return True


def _read_json(path):
    data = _json_object(path)
    if not isinstance(data, dict):
        raise GameFileError(f"{path}: a JSON game file must hold an object of matrices")
    if "game" not in data:
        return data
    game = data["game"]
    if not isinstance(game, dict):
        raise GameFileError(f"{path}: \"game\" must be an object of matrices")
    players = data.get("players")
    if isinstance(players, list):  # a result.json: the list of names beside a game that holds its players
        players = None
    return _with_players(path, game, players)


def _npz_shapes(path):
    """``{key: shape}`` of an NPZ archive from its members' headers, without reading any data."""
    shapes = {}
    with zipfile.ZipFile(path) as archive:
        for member in archive.namelist():
            with archive.open(member) as fh:
                version = np.lib.format.read_magic(fh)
                read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                shapes[member.removesuffix(".npy")] = read(fh)[0]
    return shapes


def _check_declared(key, shape):
    """A file's declared array: a matrix (at most 2 dimensions) within MAX_DIMENSION, before it is read."""
    if len(shape) > 2:
        raise InvalidGameError(f"key {key!r} must be a matrix, but the file declares an array of shape {tuple(shape)}")
    check_dimensions(shape, f"key {key!r}")


@dataclass(frozen=True, eq=False)
class SavedResult:
    """What :func:`load_result` reads: the game, the saved profile, and the whole file.

    ``kind`` says which command wrote it: ``"run"`` (``result.json``: the dynamics, checked on
    loading so that analysis and figures can rely on its layout), ``"reduce"`` or ``"simulate"``.
    """

    game: Game
    profile: dict
    data: dict
    path: Path | None = None

    @property
    def kind(self):
        if isinstance(self.data.get("steps"), list):
            return "run"
        return "reduce" if "full_orders" in self.data else "simulate"

    def require_run(self, what):
        """Raise unless this is a run's ``result.json`` (``what`` needs its steps)."""
        if self.kind != "run":
            raise InvalidGameError(f"{self.path or 'this file'} is the output of `beliefgames {self.kind}`, which has "
                                   f"no dynamics to {what}: give the result.json of `beliefgames run --out DIR`")


def load_result(path, order=None):
    """Read the strategies saved by the command line: ``result.json`` of ``beliefgames run --out``
    (or ``DynamicsResult.to_dict``), ``reduce.json`` of ``reduce --out`` or ``simulation.json`` of
    ``simulate --out``.

    Parameters
    ----------
    path : str or Path
    order : int, optional
        For a ``reduce.json``: the reduced profile of this order (one of its ``orders``) instead of
        the full profile that was reduced.

    Returns
    -------
    SavedResult
        ``game``, ``profile`` (``{name: LinearStrategy}``) and ``data`` (the whole file).

    Raises
    ------
    GameFileError
        If the file cannot be read or holds no strategies (or no reduced profile of ``order``).
    InvalidGameError
        If the game or a strategy in it is malformed (naming it).
    """
    path = Path(path)
    if path.is_dir():
        hint = " (did you mean DIR/result.json?)" if (path / "result.json").is_file() else ""
        raise GameFileError(f"{path}: is a directory, not a result file{hint}")
    if not path.is_file():
        raise GameFileError(f"{path}: no such file")
    data = _json_object(path)
    if not isinstance(data, dict) or not isinstance(data.get("game"), dict):
        raise GameFileError(f"{path}: not a result file (no \"game\" object)")
    entries, where = _saved_profile(path, data, order)
    with _naming(path):
        game = game_from_mapping(data["game"])
        profile = {}
        for name, entry in entries.items():
            with _naming(f"{where}.{name}"):
                profile[name] = LinearStrategy.from_dict(entry)
        if tuple(profile) != game.names:
            raise InvalidGameError(f"the profile has players {', '.join(profile)}, the game {', '.join(game.names)}")
        saved = SavedResult(game=game, profile=profile, data=data, path=path)
        if saved.kind == "run":
            check_run_layout(data, game)
    return saved


def _real(value, where, none=False):
    if value is None and none:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise InvalidGameError(f"{where} must be a finite number{' or null' if none else ''}, not {value!r}")


def _whole(value, where, least=0):
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise InvalidGameError(f"{where} must be a whole number >= {least}, not {value!r}")


def _by_player(value, where, names, check):
    if not isinstance(value, dict) or set(value) != set(names):
        raise InvalidGameError(f"{where} must map every player ({', '.join(names)}) to a value, not {value!r}")
    for name in names:
        check(value[name], f"{where}.{name}")


def check_run_layout(data, game):
    """Check the dynamics part of a saved ``result.json`` (the layout of ``DynamicsResult.to_dict``)
    that the analysis and the figures read; the first defect is raised, naming its place.

    Raises
    ------
    InvalidGameError
    """
    names = game.names
    if data.get("players") != list(names):
        raise InvalidGameError(f"\"players\" must be the game's players {list(names)}, not {data.get('players')!r}")
    if data.get("compression", "none") not in COMPRESSIONS:  # runs saved before compression existed: full order
        raise InvalidGameError(f"\"compression\" must be one of {', '.join(map(repr, COMPRESSIONS))}, not "
                               f"{data.get('compression')!r}")
    steps, seen = data["steps"], set()
    for i, row in enumerate(steps):
        where = f"steps[{i}]"
        if not isinstance(row, dict):
            raise InvalidGameError(f"{where} must be an object, not {type(row).__name__}")
        _whole(row.get("k"), f"{where}.k", 1)
        if row.get("player") not in names:
            raise InvalidGameError(f"{where}.player must be one of {', '.join(names)}, not {row.get('player')!r}")
        allowed = (steps[i - 1]["k"], steps[i - 1]["k"] + 1) if i else (1,)
        if (row["k"], row["player"]) in seen or row["k"] not in allowed:
            raise InvalidGameError(f"{where}: round {row['k']} of {row['player']!r} is repeated or out of order")
        seen.add((row["k"], row["player"]))
        _by_player(row.get("orders"), f"{where}.orders", names, _whole)
        if row.get("costs") is not None:
            _by_player(row["costs"], f"{where}.costs", names, _real)
        _real(row.get("value"), f"{where}.value")
        _real(row.get("improvement"), f"{where}.improvement", none=True)
    _real(data.get("nash_conv"), "nash_conv", none=True)
    if not game.zero_sum:
        return
    iterations = data.get("iterations")
    if not isinstance(iterations, list) or len(iterations) > len(steps) // 2:
        raise InvalidGameError("\"iterations\" must be a list of at most one row per completed round")
    for i, row in enumerate(iterations):
        where = f"iterations[{i}]"
        if not isinstance(row, dict) or row.get("k") != i + 1:
            raise InvalidGameError(f"{where} must be the object of iteration k = {i + 1}")
        for key in ("order_min", "order_max"):
            _whole(row.get(key), f"{where}.{key}")
        for key in ("cost_min", "cost_max", "gap"):
            _real(row.get(key), f"{where}.{key}")
    bracket = data.get("value_bracket")
    if bracket is not None:
        if not isinstance(bracket, list) or len(bracket) != 2:
            raise InvalidGameError(f"value_bracket must be [low, high] or null, not {bracket!r}")
        for j, value in enumerate(bracket):
            _real(value, f"value_bracket[{j}]")


def _saved_profile(path, data, order):
    """(the saved profile's mapping, its place in the file) of a result, reduce or simulation file."""
    if order is None:
        if not isinstance(data.get("profile"), dict):
            raise GameFileError(f"{path}: holds no strategies (no \"profile\"; results written before strategies "
                                "were saved): rerun `beliefgames run ... --out DIR`")
        return data["profile"], "profile"
    rows = data.get("orders")
    if not isinstance(rows, list):
        raise GameFileError(f"{path}: has no reduced profiles (an order is for the reduce.json of "
                            "`beliefgames reduce --out DIR`)")
    check_count(order, "order", 0)
    for i, row in enumerate(rows):
        if isinstance(row, dict) and row.get("order") == order:
            if not isinstance(row.get("profile"), dict):
                raise GameFileError(f"{path}: the reduced profile of order {order} was not saved "
                                    f"({row.get('failure') or 'no profile'})")
            return row["profile"], f"orders[{i}].profile"
    have = ", ".join(str(row.get("order")) for row in rows if isinstance(row, dict))
    raise GameFileError(f"{path}: no reduced profile of order {order}; it has orders {have or 'none'}")


def _read_npz(path):
    for key, shape in _npz_shapes(path).items():  # refuse a huge declared array before it is allocated
        _check_declared(key, shape)
    with np.load(path, allow_pickle=False) as archive:
        return {key: archive[key] for key in archive.files}


def _read_mat(path):
    import scipy.io

    for key, shape, _ in scipy.io.whosmat(path):  # declared sizes first, before anything is read
        _check_declared(key, shape)
    data = {key: value for key, value in scipy.io.loadmat(path).items() if not key.startswith("__")}
    if "horizon" in data and data["horizon"].size == 1:  # MAT has no scalars: a number is a 1 x 1 double
        data["horizon"] = data["horizon"].reshape(())
    return data


def game_from_mapping(mapping):
    """Build a game from a mapping: an :class:`LQGame` from the DESIGN §1 matrix names, a
    :class:`Game` when the mapping has ``players`` (see the module notes).

    The keys and tables are checked here; every value goes unconverted to :class:`LQGame`,
    :class:`PlayerSpec` and :class:`Game`, so a file accepts exactly what Python does (the shorthands
    and the rules of :mod:`beliefgames.validation`).

    Raises
    ------
    InvalidGameError
        Naming unknown keys, missing keys, and malformed entries (with the player).
    """
    _no_nulls(mapping, "")
    if "players" in mapping:
        return _general_game(mapping)
    unknown = sorted(set(mapping) - set(LQ_KEYS))
    if unknown:
        raise InvalidGameError(f"unknown key(s) {', '.join(map(repr, unknown))}; a game has {', '.join(LQ_KEYS)}")
    missing = [key for key in LQ_REQUIRED if key not in mapping]
    if missing:
        raise InvalidGameError(f"missing key(s) {', '.join(map(repr, missing))}")
    return LQGame(**mapping)


def _no_nulls(table, where):
    """A JSON null is no matrix: refused naming its key (in Python None means the default, in a file
    the default is a key left out)."""
    for key, value in table.items():
        if value is None:
            raise InvalidGameError(f"key {where + key!r} is null; leave the key out for its default, or give a value")


_GAME_KEYS = ("A", "W", "x0_mean", "X0", "horizon", "players")
_PLAYER_KEYS = tuple(f.name for f in fields(PlayerSpec))


def _general_game(mapping):
    unknown = sorted(set(mapping) - set(_GAME_KEYS))
    if unknown:
        raise InvalidGameError(f"unknown key(s) {', '.join(map(repr, unknown))}; a game with players has "
                               f"{', '.join(_GAME_KEYS)} (the two-player names B1, C1, ... belong to the other form)")
    missing = [key for key in ("A", "W") if key not in mapping]
    if missing:
        raise InvalidGameError(f"missing key(s) {', '.join(map(repr, missing))}")
    players = mapping["players"]
    if not isinstance(players, dict) or not players:
        raise InvalidGameError("'players' must be a non-empty table of players by name")
    check_players(list(players))  # the count and the names first: both reach every message below
    for name, table in players.items():
        for key in ("R", "D"):
            if isinstance(table, dict) and isinstance(table.get(key), dict):
                for j in table[key]:
                    try:
                        check_player_name(j)
                    except InvalidGameError as exc:
                        raise InvalidGameError(f"players.{name}.{key}: {exc}") from None
    specs = {}
    for name, table in players.items():
        where = f"players.{name}"
        if not isinstance(table, dict):
            raise InvalidGameError(f"{where} must be a table with B, C, V, Q, R")
        unknown = sorted(set(table) - set(_PLAYER_KEYS))
        if unknown:
            raise InvalidGameError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; "
                                   f"a player has {', '.join(_PLAYER_KEYS)}")
        missing = [key for key in ("B", "C", "V", "Q", "R") if key not in table]
        if missing:
            raise InvalidGameError(f"{where}: missing key(s) {', '.join(map(repr, missing))}")
        _no_nulls(table, f"{where}.")
        for key in ("R", "D"):
            if not isinstance(table.get(key, {}), dict):
                raise InvalidGameError(f"{where}.{key} must be an (inline) table of matrices by player name")
            _no_nulls(table.get(key, {}), f"{where}.{key}.")
        specs[name] = PlayerSpec(**table)
    optional = {key: mapping[key] for key in ("horizon", "x0_mean", "X0") if key in mapping}
    return Game(mapping["A"], mapping["W"], specs, **optional)


def game_to_dict(game):
    """The game's data as nested lists (JSON-ready), zero defaults included: the DESIGN §1 names
    for an :class:`LQGame`, else ``A``, ``W``, ``x0_mean``, ``X0`` and ``players``."""
    finite = game.horizon is not None  # Qf and horizon only where they mean something
    if isinstance(game, LQGame):
        out = {key: np.asarray(value).tolist() for key, value in game.matrices().items()
               if key not in ("horizon", "Qf")}
        if finite:
            out.update(Qf=game.Qf.tolist(), horizon=game.horizon)
        return out
    players = {}
    for name, spec in game.players.items():
        entry = {"B": spec.B.tolist(), "C": spec.C.tolist(), "V": spec.V.tolist(), "Q": spec.Q.tolist(),
                 "R": {j: M.tolist() for j, M in spec.R.items()}}
        if spec.D:
            entry["D"] = {j: M.tolist() for j, M in spec.D.items()}
        if finite and spec.Qf is not None:
            entry["Qf"] = spec.Qf.tolist()
        players[name] = entry
    out = {"A": game.A.tolist(), "W": game.W.tolist(), "x0_mean": game.x0_mean.tolist(), "X0": game.X0.tolist()}
    if finite:
        out["horizon"] = game.horizon
    out["players"] = players
    return out


def _toml_value(value):
    if isinstance(value, bool):
        raise TypeError("booleans have no place in a game file")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(float(value) + 0.0)  # + 0.0 writes -0.0 as 0.0


def _toml_key(key):
    bare = key and all(c.isascii() and (c.isalnum() or c in "-_") for c in key)
    return key if bare else json.dumps(key)


def game_to_toml(game, comment=None):
    """A TOML game file that :func:`load_game` reads back exactly (one ``[game]`` table, and one
    ``[players.NAME]`` table per player for a general game)."""
    lines = [f"# {line}" for line in (comment or "").splitlines()]
    lines.append("[game]")
    data = game_to_dict(game)
    players = data.pop("players", None)
    for key, value in data.items():
        lines.append(f"{key} = {_toml_value(value)}")
    for name, entry in (players or {}).items():
        lines.extend(["", f"[players.{_toml_key(name)}]"])
        lines.extend(f"{key} = {_toml_value(value)}" for key, value in entry.items())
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


def null_nonfinite(data, reason):
    """``data`` with every non-finite float replaced by None, and ``{path: reason}`` of the replaced
    ones (JSON has no NaN or infinity; a number is written finite or as null with its reason)."""
    reasons = {}

    def clean(value, where):
        if isinstance(value, dict):
            return {k: clean(v, f"{where}.{k}" if where else str(k)) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if isinstance(value, (float, np.floating)) and not np.isfinite(value):
            reasons[where] = reason
            return None
        return value

    return clean(data, ""), reasons


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _umask()  # read once, at import (os.umask can only be read by setting it)


def _mode_for(path):
    """The permissions a rewritten file keeps (its own, if it is a regular file), else those a new
    file gets under the umask."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return 0o666 & ~_UMASK
    return stat.S_IMODE(st.st_mode) if stat.S_ISREG(st.st_mode) else 0o666 & ~_UMASK


def write_atomically(path, write, *, binary=False):
    """Write a file so that ``path`` is never half-written and nothing else is touched.

    ``write(fh)`` fills a new temporary file in the target directory, created exclusively under a
    unique name (``O_CREAT | O_EXCL``: a symlink planted there is never followed, two writers never
    share it); it is flushed to disk and then renamed over ``path`` (``os.replace``, which replaces a
    symlink at ``path`` itself, not its target).  On any failure the temporary file is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8"})) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _mode_for(path))  # mkstemp's 0600 would ignore the umask and the file's own mode
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def write_text(path, text):
    """Write ``text`` to ``path`` atomically (see :func:`write_atomically`)."""
    return write_atomically(path, lambda fh: fh.write(text))


def write_json(path, data):
    """Write ``data`` as JSON atomically (never a half-written file); NaN and infinity are refused
    (callers write None with a reason instead)."""
    text = _dumps(data) + "\n"  # before the file exists: a refused value leaves nothing behind
    return write_text(path, text)
