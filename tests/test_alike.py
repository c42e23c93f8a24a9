"""Python and MATLAB alike, two players and N alike ("the outer ring", part 6).

* ``bg.save_game`` writes every format ``bg.load_game`` reads (.toml, .json, .npz, .mat), for the
  zero-sum game and for general games, and the file reads back exactly;
* ``bg.save_profile`` / ``bg.load_profile`` keep strategies exactly in .json and .mat, and a .mat
  file is what MATLAB's ``load`` can read (checked with scipy.io: plain numbers, char and cells);
* every function or property that only means something for the two-player zero-sum game refuses
  another game with an InvalidGameError that names it and the N-player form to use instead.
"""

import dataclasses
import json
import re

import numpy as np
import pytest
import scipy.io

import beliefgames as bg
from beliefgames.examples import EXAMPLES

FORMATS = (".toml", ".json", ".npz", ".mat")
MATLAB_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,62}")


@pytest.fixture(scope="module")
def examples():
    return {name: make() for name, make in EXAMPLES.items()}


def finite(game):
    """``game`` with a horizon, a prior and (for some players only) terminal weights."""
    n = game.n
    mean, cov = np.linspace(-1.0, 2.0, n), np.eye(n) + 0.25 * np.ones((n, n))
    if isinstance(game, bg.LQGame):
        return game.replace(horizon=3, Qf=np.diag(np.arange(1.0, n + 1)), x0_mean=mean, X0=cov)
    players = dict(game.players)
    first = game.names[0]
    players[first] = dataclasses.replace(players[first], Qf=np.diag(np.arange(1.0, n + 1)))
    return game.replace(horizon=3, players=players, x0_mean=mean, X0=cov)


def assert_same_game(a, b):
    """Every matrix of two games exactly equal, with the same form, players, given entries and horizon."""
    assert type(a) is type(b) and a.names == b.names and a.horizon == b.horizon
    da, db = a.data, b.data
    for key in ("A", "W", "x0_mean", "X0"):
        x, y = getattr(da, key), getattr(db, key)
        assert x.shape == y.shape and np.array_equal(x, y), key
    for key in ("B", "C", "V", "Q", "R", "D", "Qf"):
        x, y = getattr(da, key), getattr(db, key)
        assert x.keys() == y.keys(), key
        for k in x:
            assert x[k].shape == y[k].shape and np.array_equal(x[k], y[k]), (key, k)
    for name in a.names:  # entries given (not only their zero defaults)
        pa, pb = a.players[name], b.players[name]
        assert set(pa.R) == set(pb.R) and set(pa.D) == set(pb.D)
        if a.horizon is not None:
            assert (pa.Qf is None) == (pb.Qf is None)


# -- games: every example, every format, exactly -----------------------------------------------

@pytest.mark.parametrize("suffix", FORMATS)
@pytest.mark.parametrize("horizon", ["stationary", "finite"])
@pytest.mark.parametrize("example", sorted(EXAMPLES))
def test_game_round_trip_is_exact(examples, tmp_path, example, horizon, suffix):
    """Bug caught: a writer that loses, rounds, reshapes or transposes an entry (x0_mean, a feedthrough
    D, a player's Qf, the horizon: MAT stores it as a 1 x 1 matrix), writes a layout the reader does not
    accept (the NPZ and MAT readers knew only the two-player names), or turns an LQGame into a Game."""
    game = examples[example] if horizon == "stationary" else finite(examples[example])
    path = bg.save_game(game, tmp_path / f"game{suffix}")
    assert path == tmp_path / f"game{suffix}" and not list(tmp_path.glob(".*.tmp"))
    assert_same_game(game, bg.load_game(path))


def cell_strings(cell):
    return [str(item.reshape(-1)[0]) for item in cell.reshape(-1)]


def test_mat_game_is_plain_matlab_data_in_the_documented_layout(tmp_path):
    """Bug caught: a MAT game whose layout differs from the documented one in a way that the round trip
    cannot see (the reader making the same mistake: R{j,i} for R{i,j}, a cell per name instead of per
    position, a vector saved as a row), or that MATLAB cannot load: names as variable or field names
    (not identifiers), objects, anything but double, char and cell."""
    game = finite(bg.examples.general_sum())
    path = bg.save_game(game, tmp_path / "g.mat")
    classes = {name: kind for name, _, kind in scipy.io.whosmat(path)}
    assert set(classes.values()) <= {"double", "cell"} and all(MATLAB_NAME.fullmatch(k) for k in classes)
    data = scipy.io.loadmat(path)
    assert cell_strings(data["players"]) == list(game.names) and data["players"].shape == (1, 2)
    assert data["x0_mean"].shape == (game.n, 1) and data["horizon"].shape == (1, 1) and data["horizon"][0, 0] == 3
    for i, name in enumerate(game.names):
        spec = game.players[name]
        for key in ("B", "C", "V", "Q"):
            assert np.array_equal(data[key][0, i], getattr(spec, key))
        assert data["Qf"][0, i].size == 0 if spec.Qf is None else np.array_equal(data["Qf"][0, i], spec.Qf)
        for j, other in enumerate(game.names):
            for key, table in (("R", spec.R), ("D", spec.D)):
                cell = data[key][i, j]
                assert cell.size == 0 if other not in table else np.array_equal(cell, table[other]), (key, i, j)
    assert data["D"][0, 1][0, 0] == 0.2 and data["D"][1, 0][0, 0] == -0.3  # D{a,b} = D_ab: b's input, a's sensor
    zero_sum = scipy.io.loadmat(bg.save_game(bg.examples.paper_game(), tmp_path / "p.mat"))
    assert {k for k in zero_sum if not k.startswith("__")} == {
        "A", "B1", "B2", "C1", "C2", "W", "V1", "V2", "Q", "R1", "R2", "D12", "D21", "x0_mean", "X0"}


def test_npz_game_holds_no_pickle_and_the_documented_members(tmp_path):
    """Bug caught: an NPZ game that needs pickle (an object array of names or tables) or whose members
    are not the documented ``B[i]``, ``R[i,j]`` by position."""
    game = bg.examples.two_pursuers()
    with np.load(bg.save_game(game, tmp_path / "g.npz"), allow_pickle=False) as archive:
        members = {key: archive[key] for key in archive.files}
    assert list(members["players"]) == ["p1", "p2", "e"]
    assert {"B[0]", "R[2,2]", "D[2,0]"} <= set(members) and "R[0,1]" not in members  # only the entries given
    assert np.array_equal(members["D[2,0]"], game.players["e"].D["p1"])


def _cell(items, shape=None):
    from beliefgames.io import mat_cell

    return mat_cell(items, shape)


MALFORMED_MAT = {
    "R a row of cells": (lambda d: {**d, "R": d["B"]}, "R must be a 3 x 3 cell"),
    "names as numbers": (lambda d: {**d, "players": np.array([[1.0, 2.0, 3.0]])}, "'players' must be a cell"),
    "a name twice": (lambda d: {**d, "players": _cell(["a", "a", "b"])}, "'a' more than once"),
    "fewer names": (lambda d: {**d, "players": _cell(["a", "b"])}, "B must be a 1 x 2 cell"),
    "an unknown variable": (lambda d: {**d, "B1": d["A"]}, "unknown variable.*'B1'"),
    "no B": (lambda d: {k: v for k, v in d.items() if k != "B"}, "missing variable.*'B'"),
    "a cell in a cell": (lambda d: {**d, "B": _cell([_cell([np.eye(2)]), *d["B"].flat[1:]])}, "player 'p1': B"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED_MAT))
def test_malformed_n_player_mat_files_are_refused_naming_the_variable(tmp_path, case):
    """Bug caught: the N-player MAT reader indexing past a short cell (a raw IndexError), merging two
    players of one name, or taking an unknown variable for part of the game."""
    path = bg.save_game(bg.examples.two_pursuers(), tmp_path / "g.mat")
    data = {k: v for k, v in scipy.io.loadmat(path).items() if not k.startswith("__")}
    change, words = MALFORMED_MAT[case]
    scipy.io.savemat(path, change(data))
    with pytest.raises(bg.InvalidGameError, match=words):
        bg.load_game(path)


def test_malformed_n_player_npz_files_are_refused_naming_the_member(tmp_path):
    """Bug caught: an NPZ member for a position past the players (or of another name) ignored, names
    that are not strings taken."""
    path = bg.save_game(bg.examples.two_pursuers(), tmp_path / "g.npz")
    with np.load(path) as archive:
        members = dict(archive)
    for extra, words in (({"B[3]": members["B[0]"]}, r"'B\[3\]'.*0 to 2"), ({"R[0]": members["B[0]"]}, r"'R\[0\]'"),
                         ({"players": np.arange(3.0)}, "names \\(strings\\)")):
        np.savez(tmp_path / "bad.npz", **{**members, **extra})
        with pytest.raises(bg.InvalidGameError, match=words):
            bg.load_game(tmp_path / "bad.npz")


def renamed(game, names):
    """``game`` with its players renamed (weights and feedthrough follow)."""
    new = dict(zip(game.names, names, strict=True))
    players = {new[k]: dataclasses.replace(s, R={new[j]: M for j, M in s.R.items()},
                                           D={new[j]: M for j, M in s.D.items()}) for k, s in game.players.items()}
    return game.replace(players=players)


@pytest.mark.parametrize("suffix", FORMATS)
def test_names_with_spaces_and_unicode_survive(tmp_path, suffix):
    """Bug caught: names used as MATLAB variable or field names (a space, an accent or a CJK character
    is not an identifier), or TOML keys written with JSON's \\u escapes (a surrogate pair is invalid TOML)."""
    names = ("pursuer 1", "évadé \"2\"", "追跡者 🦊") if suffix != ".mat" else ("pursuer 1", "évadé \"2\"", "追跡者 3")
    game = renamed(bg.examples.two_pursuers(), names)
    loaded = bg.load_game(bg.save_game(game, tmp_path / f"g{suffix}"))
    assert loaded.names == names
    assert_same_game(game, loaded)


def test_mat_refuses_names_matlab_cannot_read(tmp_path):
    """Bug caught: a name outside the Basic Multilingual Plane written to a MAT file, where scipy declares
    one character and MATLAB's UTF-16 char needs two (the file would not read back as written in MATLAB)."""
    game = renamed(bg.examples.two_pursuers(), ("p1", "p2", "🦊"))
    with pytest.raises(bg.GameFileError, match="Basic Multilingual Plane.*json"):
        bg.save_game(game, tmp_path / "g.mat")
    with pytest.raises(bg.GameFileError, match="Basic Multilingual Plane"):
        bg.save_profile({"🦊": bg.LinearStrategy.zero("🦊", game)}, tmp_path / "p.mat")
    assert not list(tmp_path.iterdir())


def test_unknown_suffixes_are_refused_naming_the_accepted_ones(tmp_path):
    """Bug caught: a file of another format written anyway (or a raw KeyError), the accepted suffixes
    not named."""
    game = bg.examples.paper_game()
    with pytest.raises(bg.GameFileError, match=r"'\.xlsx'.*\.toml, \.json, \.npz, \.mat"):
        bg.save_game(game, tmp_path / "g.xlsx")
    with pytest.raises(bg.GameFileError, match=r"\.toml, \.json, \.npz, \.mat"):
        bg.save_game(game, tmp_path / "g")
    with pytest.raises(bg.GameFileError, match=r"'\.npz'.*\.json, \.mat"):
        bg.save_profile(bg.zero_profile(game), tmp_path / "p.npz")
    (tmp_path / "p.toml").write_text("[game]\n")
    with pytest.raises(bg.GameFileError, match=r"'\.toml'.*\.json, \.mat"):
        bg.load_profile(tmp_path / "p.toml")
    with pytest.raises(bg.InvalidGameError, match="needs a Game"):
        bg.save_game({"A": [[1.0]]}, tmp_path / "g.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]


# -- profiles ----------------------------------------------------------------------------------

def assert_same_profile(a, b):
    assert list(a) == list(b)
    for name in a:
        s, t = a[name], b[name]
        assert t.player == name and t.horizon == s.horizon
        for key in ("F", "G", "H", "J", "xi0"):
            x, y = getattr(s, key), getattr(t, key)
            assert (x is None) == (y is None), (name, key)
            assert x is None or (x.shape == y.shape and np.array_equal(x, y)), (name, key)


@pytest.fixture(scope="module")
def profiles():
    paper = bg.examples.paper_game()
    pursuers = bg.examples.two_pursuers()
    finite_game = pursuers.replace(horizon=4, x0_mean=[1.0, -0.5])
    return {
        "zero": (paper, bg.zero_profile(paper)),  # order 0: empty F, G, H that must keep their shapes
        "stationary": (paper, bg.best_response_dynamics(paper, iterations=2).profile),
        "filter": (bg.examples.general_sum(),  # feedthrough J
                   bg.best_response_dynamics(bg.examples.general_sum(), iterations=2, information="filter").profile),
        "finite": (finite_game, bg.best_response_dynamics(finite_game, iterations=1).profile),  # stages and xi0
    }


@pytest.mark.parametrize("suffix", [".json", ".mat"])
@pytest.mark.parametrize("kind", ["zero", "stationary", "filter", "finite"])
def test_profile_round_trip_is_exact(profiles, tmp_path, kind, suffix):
    """Bug caught: a strategy matrix lost or reshaped (J, xi0, the empty matrices of an order-0 strategy,
    the stage axis of a finite-horizon strategy), or a profile that no longer evaluates to the same costs."""
    game, profile = profiles[kind]
    if kind == "finite":
        assert all(s.horizon == 4 and s.xi0 is not None for s in profile.values())
    if kind == "filter":
        assert any(s.J is not None for s in profile.values())
    loaded = bg.load_profile(bg.save_profile(profile, tmp_path / f"p{suffix}"))
    assert_same_profile(profile, loaded)
    assert bg.evaluate(game, loaded).costs == bg.evaluate(game, profile).costs


def test_profile_mat_is_what_matlab_load_reads(profiles, tmp_path):
    """Bug caught: a profile MATLAB cannot load or would misread: names as variable names, objects or
    pickled data, the stage axis first (numpy's T x q x q, where MATLAB indexes F(:,:,t)), xi0 a row."""
    _, profile = profiles["finite"]
    path = bg.save_profile(profile, tmp_path / "p.mat")
    classes = {name: kind for name, _, kind in scipy.io.whosmat(path)}
    assert set(classes.values()) <= {"double", "char", "cell"} and all(MATLAB_NAME.fullmatch(k) for k in classes)
    data = scipy.io.loadmat(path)
    assert cell_strings(data["players"]) == list(profile) and data["format_version"][0, 0] == 1
    assert list(data["stages"].reshape(-1)) == [4.0] * len(profile)
    for i, s in enumerate(profile.values()):
        F, G, H, xi0 = (data[key][0, i] for key in ("F", "G", "H", "xi0"))
        assert F.shape == (s.order, s.order, 4) and G.shape == (s.order, 1, 4) and H.shape == (1, s.order, 4)
        for t in range(4):
            assert np.array_equal(F[:, :, t], s.F[t]) and np.array_equal(H[:, :, t], s.H[t])
        assert xi0.shape == (s.order, 1) and np.array_equal(xi0[:, 0], s.xi0)
        assert data["J"][0, i].size == 0  # predictor form: no feedthrough
    for item in data.values():
        if isinstance(item, np.ndarray) and item.dtype == object:
            assert all(isinstance(x, np.ndarray) and x.dtype.kind in "fU" for x in item.flat)


def test_profile_json_layout_and_refusals(profiles, tmp_path):
    """Bug caught: a profile file without its provenance (DESIGN §12), a strategy saved under another
    player's name, or a file of a later version read as if it were this one."""
    game, profile = profiles["stationary"]
    path = bg.save_profile(profile, tmp_path / "p.json")
    data = json.loads(path.read_text())
    assert data["players"] == ["min", "max"] and data["format_version"] == 1
    assert {"kind", "version", "created", "command"} <= set(data) and data["kind"] == "profile"
    assert data["profile"]["max"] == profile["max"].to_dict()
    with pytest.raises(bg.InvalidGameError, match="player 'min'.*'max'"):
        bg.save_profile({"min": profile["max"], "max": profile["max"]}, tmp_path / "q.json")
    path.write_text(json.dumps({**data, "format_version": 2}))
    with pytest.raises(bg.GameFileError, match="file format 2.*reads formats up to 1"):
        bg.load_profile(path)
    with pytest.raises(bg.GameFileError, match="not a profile file"):
        bg.load_profile(bg.save_game(game, tmp_path / "g.mat"))


# -- two-player-only names on other games ------------------------------------------------------

@pytest.fixture(scope="module")
def three():
    game = bg.examples.two_pursuers()
    profile = bg.zero_profile(game)
    return game, profile, bg.best_response_dynamics(game, iterations=1)


def _simulated(game, profile):
    from beliefgames.simulation import simulate

    return simulate(game, profile, steps=5, runs=2)


def _order_row(game, profile):
    from beliefgames.reduction import order_study

    return order_study(game, profile, [0])[0]


def _perfect(game):
    from beliefgames.perfect_information import perfect_information_game

    return perfect_information_game(game)


TWO_PLAYER_ONLY = {
    "exploitability": (lambda g, p, r: bg.exploitability(g, p), "bg.nash_conv(game, profile)"),
    "exploitability pair": (lambda g, p, r: bg.exploitability(g, p["p1"], p["p2"]), "bg.nash_conv(game, profile)"),
    "exploitability_from": (lambda g, p, r: bg.evaluation.exploitability_from(g, None), "NashConv"),  # checked first
    "Evaluation.cost": (lambda g, p, r: bg.evaluate(g, p).cost, "evaluate(game, profile).costs"),
    "result.iterations": (lambda g, p, r: r.iterations, "result.steps"),
    "result.value_bracket": (lambda g, p, r: r.value_bracket, "result.nash_conv"),
    "result.last": (lambda g, p, r: r.last, "result.steps[-1]"),
    "Iteration.from_steps": (lambda g, p, r: bg.Iteration.from_steps(g, r.steps), "result.steps"),
    "Simulation.cost": (lambda g, p, r: _simulated(g, p).cost, ".costs"),
    "Simulation.u_max": (lambda g, p, r: _simulated(g, p).u_max, ".u"),
    "Simulation.analytic_cost": (lambda g, p, r: _simulated(g, p).analytic_cost, ".analytic_costs"),
    "OrderResult.order_min": (lambda g, p, r: _order_row(g, p).order_min, ".orders"),
    "OrderResult.error_bound_max": (lambda g, p, r: _order_row(g, p).error_bound_max, ".error_bounds"),
    "OrderResult.exploitability": (lambda g, p, r: _order_row(g, p).exploitability, ".nash_conv"),
    "PerfectInformation.value": (lambda g, p, r: _perfect(g).value, ".values"),
    "PerfectInformation.K_min": (lambda g, p, r: _perfect(g).K_min, ".K"),
    "boundedness_threshold": (lambda g, p, r: bg.boundedness_threshold(g, 1), "bg.best_response_dynamics"),
    "batch_dynamics": (lambda g, p, r: bg.batch.batch_dynamics([g], 1), "bg.best_response_dynamics(game)"),
    "the information study": (lambda g, p, r: bg.paper.studies.information_study(g), "information="),
    "the horizon study": (lambda g, p, r: bg.paper.studies.check_horizon_study(g, [1, 2], 2),
                          "game.replace(horizon=T)"),
    "Game.other": (lambda g, p, r: g.other("e"), "game.names"),
}


@pytest.mark.parametrize("what", sorted(TWO_PLAYER_ONLY))
def test_two_player_only_names_refuse_three_players(three, what):
    """Bug caught: a two-player-only function used on three players ending in a raw TypeError
    (``exploitability(game, profile)`` had no second argument), a ValueError from unpacking
    ``first, second = game.names``, an AttributeError, or an error that does not say what to use."""
    game, profile, result = three
    call, alternative = TWO_PLAYER_ONLY[what]
    with pytest.raises(bg.InvalidGameError) as info:
        call(game, profile, result)
    message = str(info.value)
    name = what.split()[0] if what.startswith("exploitability") else what
    assert name in message and "3 players ('p1', 'p2', 'e')" in message and alternative in message, message


def test_two_player_general_sum_is_named_general_sum():
    """Bug caught: a general-sum two-player game told it has the wrong number of players."""
    game = bg.examples.general_sum()
    with pytest.raises(bg.InvalidGameError, match="exploitability .* is general-sum .* bg.nash_conv"):
        bg.exploitability(game, bg.zero_profile(game))
    with pytest.raises(bg.InvalidGameError, match="Evaluation.cost .* general-sum"):
        bg.evaluate(game, bg.zero_profile(game)).cost  # noqa: B018 (the attribute access itself must raise)


def test_design_calling_forms_still_work_for_the_zero_sum_game(paper, tmp_path):
    """Bug caught: the guards refusing the game they are for, or the new optional second argument of
    exploitability changing what the DESIGN §9 forms compute."""
    bg.LinearStrategy.zero("min", paper)  # the §9 form for the minimiser builds
    z_max = bg.LinearStrategy.zero("max", paper)
    br = bg.best_response(paper, "min", z_max)
    assert bg.best_response(paper, "min", {"max": z_max}).model.cost == br.model.cost
    e = bg.evaluate(paper, br, z_max)
    assert e.cost == e.costs["min"] == bg.evaluate(paper, {"min": br, "max": z_max}).costs["min"]
    ex = bg.exploitability(paper, br, z_max)
    assert bg.exploitability(paper, {"min": br, "max": z_max}).total == ex.total
    assert bg.exploitability(paper, br, z_max, "predictor").total == ex.total
    assert bg.nash_conv(paper, {"min": br, "max": z_max}).total == pytest.approx(ex.total, rel=1e-12)
    result = bg.best_response_dynamics(paper, iterations=2, first="min", tol=None)
    it = result.iterations[0]
    assert (it.k, it.order_min, it.order_max) == (1, 2, 4) and it.gap == it.cost_max - it.cost_min
    assert result.last is result.iterations[-1] or result.last.k == 2
    low, high = result.value_bracket
    assert low <= high and bg.Iteration.from_steps(paper, result.steps[:2]).cost_min == it.cost_min
    assert bg.load_game(bg.save_game(paper, tmp_path / "paper.mat")).R2[0, 0] == -7.5
    assert _perfect(paper).value > 0 and _simulated(paper, result.profile).cost.shape[0] == 2
    assert _order_row(paper, result.profile).order_min == 0
