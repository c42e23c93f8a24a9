"""Hostile input, round 3 (issue 31): shapes in game files, tampered saved files, paths and names.

Each test rebuilds one case of the third hostile probe; its docstring names the bug it catches.  Every
command-line case asserts the exit code, the named problem in the message and what is (or is not) on
disk afterwards.  Refusals that must come before any work are checked structurally (the work is
replaced by a function that fails the test if it is called), never by a clock."""

import json
import re

import numpy as np
import pytest

import beliefgames as bg
from beliefgames import cli
from beliefgames.io import game_to_dict, game_to_toml
from beliefgames.validation import MAX_NAME_LENGTH, MAX_PLAYERS


def _main(args, capsys):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def _no_work(*args, **kwargs):
    raise AssertionError("the work ran although the input should have been refused before it")


def _json(path, data):
    path.write_text(json.dumps(data))
    return path


# --- 1. shapes in game files: the shape a matrix must have, and the fix ----------------------------

def _five_states():
    """The TOML of a zero-sum game with n = 5, m1 = 1, m2 = 2, p1 = 1, p2 = 2 (every dimension distinct
    from the others where it can be)."""
    n = 5
    game = bg.LQGame(A=0.5 * np.eye(n), B1=np.ones((n, 1)), B2=np.ones((n, 2)), C1=np.ones((1, n)),
                     C2=np.eye(2, n), W=np.eye(n), V1=[[1.0]], V2=np.eye(2), Q=np.eye(n), R1=[[1.0]],
                     R2=-10 * np.eye(2))
    return game_to_toml(game)


def _with(text, key, value):
    """``text`` (a game file) with the line of ``key`` replaced by ``value`` (TOML)."""
    edited, count = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, flags=re.M)
    assert count == 1
    return edited


def _toml(tmp_path, text):
    path = tmp_path / "game.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("key, value, words", [
    ("C2", np.eye(2, 5).T.tolist(), ["C2", "must be 2 x 5", "p2 = 2 from V2", "n = 5 from A", "got 5 x 2",
                                      "it is transposed"]),
    ("B2", np.ones((2, 5)).tolist(), ["B2", "must be 5 x 2", "m2 = 2 from B2", "got 2 x 5", "it is transposed"]),
    ("C1", np.ones((5, 1)).tolist(), ["C1", "must be 1 x 5", "p1 = 1 from V1", "got 5 x 1", "it is transposed"]),
])
def test_a_transposed_matrix_in_a_game_file_is_refused_with_the_shape_it_must_have(tmp_path, capsys, key, value,
                                                                                     words):
    """Before: a 5 x 2 C2 with p2 = 2 (V2 is 2 x 2) was refused as "C2 must be 5 x 5": p2 was read off the
    transposed C2 itself, so the target shape was wrong and the fix (transpose it) never said.  Now p
    comes from V where C does not have its n columns, m from B's other side, and the message names where
    each dimension comes from and that the matrix is transposed."""
    path = _toml(tmp_path, _with(_five_states(), key, value))
    code, out, err = _main(["run", path, "-k", 1, "--out", tmp_path / "out"], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1 and str(path) in err
    for word in words:
        assert word in err, err
    assert not (tmp_path / "out").exists()


def test_a_transposed_matrix_of_a_general_game_is_refused_with_the_shape_it_must_have(tmp_path, capsys):
    """The same rule for a player's C in a game with players: p from its V, not from the transposed C."""
    data = game_to_dict(bg.examples.two_pursuers())
    data["players"]["p1"]["C"] = np.array(data["players"]["p1"]["C"]).T.tolist()  # 2 x 1 where 1 x 2 belongs
    path = _json(tmp_path / "game.json", data)
    code, _, err = _main(["run", path, "-k", 1], capsys)
    assert code == 2 and "player 'p1': C (its output matrix) must be 1 x 2" in err
    assert "p = 1 from its V" in err and "it is transposed" in err


@pytest.mark.parametrize("key, value, words, wrong", [
    ("B1", [1.0, 1.0, 1.0, 1.0], ["B1", "flat list of 4 numbers", "5 x 1", "a column of 5 numbers: 1 number missing"],
     "nested list"),
    ("C2", [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.0]],
     ["C2", "row [0] has 4 numbers and its row [1] 5 numbers", "a number is missing", "it must be 2 x 5",
      "p2 = 2 from V2"], None),
    ("B2", np.ones((4, 2)).tolist(), ["B2", "must be 5 x 2", "got 4 x 2: 1 row missing"], None),
    ("C2", np.ones((2, 4)).tolist(), ["C2", "must be 2 x 5", "each row has 1 number too few"], None),
])
def test_a_missing_number_in_a_game_file_gets_the_fix_that_applies(tmp_path, key, value, words, wrong):
    """Before: a flat B1 with one of its 5 numbers missing was told to "write it as a nested list of rows
    (a 2-D matrix)", which does not help, and a row with a number missing gave only "a nested list of
    rows of equal length", with neither the row nor the shape.  Now the message counts what is missing
    (a number of a column, a row, a number in each row, or which row is short) and states the shape."""
    path = _toml(tmp_path, _with(_five_states(), key, json.dumps(value)))
    with pytest.raises(bg.InvalidGameError) as info:
        bg.load_game(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    for word in words:
        assert word in message, message
    assert wrong is None or wrong not in message


# --- 5. API types ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("first", [["min"], {"min": 1}, 3])
def test_first_that_is_not_a_player_name_is_refused(first):
    """Before: best_response_dynamics(game, first=["min"]) raised "TypeError: unhashable type: 'list'".
    Now Game.check_player refuses anything but a name, listing the players."""
    with pytest.raises(bg.InvalidGameError, match=r"a player is named by a string, one of 'min', 'max'; not"):
        bg.best_response_dynamics(bg.examples.paper_game(), 1, first=first)


def test_names_that_differ_only_in_unicode_normalisation_are_refused(tmp_path, capsys):
    """Before: players "\\u00e9" and "e\\u0301" (both shown as é) were two players that no table, figure or
    message could tell apart.  Now validation's name rule refuses them, showing both escaped, from Python
    and from a file; a weight table naming a player in another normalisation says so."""
    players = _scalar_players(["\u00e9", "e\u0301"])
    with pytest.raises(bg.InvalidGameError, match=re.escape("player names '\\xe9' and 'e\\u0301' differ only in "
                                                             "their Unicode normalisation")):
        bg.Game(A=0.5, W=1.0, players=players)
    data = {"game": {"A": 0.5, "W": 1.0, "players": {name: {"B": 1.0, "C": 1.0, "V": 1.0, "Q": 1.0,
                                                            "R": {name: 1.0}} for name in players}}}
    code, _, err = _main(["run", _json(tmp_path / "g.json", data), "-k", 1, "--out", tmp_path / "out"], capsys)
    assert code == 2 and "differ only in their Unicode normalisation" in err and not (tmp_path / "out").exists()
    one = {**_scalar_players(["\u00e9"]), "b": bg.PlayerSpec(B=1.0, C=1.0, V=1.0, Q=1.0, R={"b": 1.0, "e\u0301": 0.1})}
    with pytest.raises(bg.InvalidGameError, match=re.escape("'e\\u0301' is '\\xe9' in another Unicode normalisation")):
        bg.Game(A=0.5, W=1.0, players=one)


# --- 6. untested edges ------------------------------------------------------------------------------


def _scalar_players(names):
    return {name: bg.PlayerSpec(B=1.0, C=1.0, V=1.0, Q=1.0, R={name: 1.0}) for name in names}


def test_a_name_of_exactly_the_maximum_length_is_accepted_and_one_more_refused():
    """The name limit is inclusive: MAX_NAME_LENGTH characters are a name, one more is refused."""
    longest = "n" * MAX_NAME_LENGTH
    assert bg.Game(A=0.5, W=1.0, players=_scalar_players([longest])).names == (longest,)
    with pytest.raises(bg.InvalidGameError, match=f"has {MAX_NAME_LENGTH + 1} characters, above the limit"):
        bg.Game(A=0.5, W=1.0, players=_scalar_players([longest + "n"]))


def test_exactly_max_players_are_accepted_and_one_more_refused():
    """The player limit is inclusive (n = 1 and scalar players: built in milliseconds)."""
    names = [f"p{i}" for i in range(MAX_PLAYERS)]
    assert len(bg.Game(A=0.5, W=1.0, players=_scalar_players(names)).names) == MAX_PLAYERS
    with pytest.raises(bg.ResourceLimitError, match=f"a game of {MAX_PLAYERS + 1} players is above the limit"):
        bg.Game(A=0.5, W=1.0, players=_scalar_players(names + ["one more"]))
