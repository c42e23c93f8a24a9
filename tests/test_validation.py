"""One owner per input rule (beliefgames.validation): the same value is accepted or refused the same
way from Python, from every game-file format and from the command line.

Each test is named after the inconsistency it catches; before the rules had one owner, each of these
held three or four copies that disagreed (measured: ``horizon = 3.0`` refused by ``Game`` and taken
from a file, ``--horizon 3.0`` refused by argparse, a flat ``B`` taken from a file but not by
``PlayerSpec``, a 5e-9 asymmetry refused in a game and accepted from a solver)."""

import json

import numpy as np
import pytest
import scipy.io

import beliefgames as bg
from beliefgames import cli, linalg, lqg, system, validation
from beliefgames.io import game_to_dict


def _main(args, capsys):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def _files(tmp_path, game, horizon):
    """The game with the key ``horizon`` set to ``horizon`` (as written), in TOML, JSON, NPZ and MAT."""
    data = {**game_to_dict(game), "horizon": horizon}
    toml = tmp_path / "g.toml"
    lines = [line for line in bg.game_to_toml(game).splitlines() if not line.startswith("horizon")]
    toml.write_text("\n".join(lines + [f"horizon = {horizon!r}", ""]))
    (tmp_path / "g.json").write_text(json.dumps(data))
    arrays = {k: np.asarray(v) for k, v in data.items()}
    np.savez(tmp_path / "g.npz", **arrays)
    scipy.io.savemat(tmp_path / "g.mat", arrays)  # a MATLAB number is a 1 x 1 double
    return [tmp_path / name for name in ("g.toml", "g.json", "g.npz", "g.mat")]


def test_horizon_3_0_is_the_horizon_3_from_python_every_file_and_the_command_line(tmp_path, capsys):
    """Before: Game(horizon=3.0) was refused, a file's ``horizon = 3.0`` accepted (a MAT file's refused,
    being 1 x 1) and ``run --horizon 3.0`` refused by argparse.  Now all follow check_count: 3.0 is 3."""
    paper = bg.examples.paper_game()
    games = [paper.replace(horizon=3.0), bg.LQGame(**{**paper.matrices(), "horizon": 3.0}),
             bg.Game(paper.A, paper.W, dict(paper.players), horizon=np.float64(3.0))]
    games += [bg.load_game(path) for path in _files(tmp_path, paper, 3.0)]
    for game in games:
        assert game.horizon == 3 and type(game.horizon) is int
    code, _, _ = _main(["run", "--example", "paper", "-k", 1, "--horizon", "3.0", "--out", tmp_path / "run"], capsys)
    assert code == 0
    assert json.loads((tmp_path / "run" / "result.json").read_text())["game"]["horizon"] == 3


def test_horizon_2_5_is_refused_with_one_message_from_python_every_file_and_the_command_line(tmp_path, capsys):
    """Before: three wordings (game, io and argparse) for one rule."""
    message = "horizon (the number of stages T) must be a positive integer, not 2.5"
    paper = bg.examples.paper_game()
    with pytest.raises(bg.InvalidGameError, match=message.replace("(", r"\(").replace(")", r"\)")):
        paper.replace(horizon=2.5)
    for path in _files(tmp_path, paper, 2.5):
        with pytest.raises(bg.InvalidGameError) as info:
            bg.load_game(path)
        assert message in str(info.value), path
    with pytest.raises(SystemExit) as info:
        cli.main(["run", "--example", "paper", "-k", "1", "--horizon", "2.5"])
    assert info.value.code == 2 and message in capsys.readouterr().err
    with pytest.raises(bg.InvalidGameError, match="a horizon of the study must be a positive integer, not 2.5"):
        __import__("beliefgames.paper.studies").paper.studies.horizon_study(paper, horizons=[2.5])


def test_information_Filter_is_refused_alike_by_every_function_and_the_command_line(capsys):
    """Before: lqg, best_response and cli each had the two words (and two wordings of the refusal)."""
    game = bg.examples.general_sum()
    zero = bg.zero_profile(game)
    message = "information must be one of 'predictor', 'filter', not 'Filter'"
    calls = [lambda: bg.best_response(game, "a", zero, information="Filter"),
             lambda: bg.best_response_dynamics(game, 1, information="Filter"),
             lambda: bg.nash_conv(game, zero, information="Filter"),
             lambda: bg.exploitability(bg.examples.paper_game(), *bg.zero_profile(bg.examples.paper_game()).values(),
                                       information="Filter")]
    for call in calls:
        with pytest.raises(bg.InvalidGameError) as info:
            call()
        assert str(info.value) == message
    with pytest.raises(bg.InvalidGameError) as info:
        bg.best_response_dynamics(game, 1, information={"a": "Filter"})
    per_player = str(info.value)
    assert per_player == "information of player 'a' must be one of 'predictor', 'filter', not 'Filter'"
    for words, said in (("Filter", message), ("a=Filter", per_player)):
        with pytest.raises(SystemExit) as exit_info:
            cli.main(["run", "--example", "general-sum", "-k", "1", "--information", words])
        assert exit_info.value.code == 2 and said in capsys.readouterr().err


def test_schedule_and_compression_have_one_vocabulary(capsys):
    """Before: the schedules were spelled in dynamics.py and again in the parser, the compressions in
    reduction.py (read by dynamics and io)."""
    game = bg.examples.general_sum()
    for key, word, words in (("schedule", "Sequential", validation.SCHEDULES),
                             ("compression", "full", validation.COMPRESSIONS)):
        with pytest.raises(bg.InvalidGameError) as info:
            bg.best_response_dynamics(game, 1, **{key: word})
        assert str(info.value) == f"{key} must be one of {', '.join(map(repr, words))}, not {word!r}"
    assert bg.dynamics.SCHEDULES is validation.SCHEDULES and bg.reduction.COMPRESSIONS is validation.COMPRESSIONS
    with pytest.raises(SystemExit):
        cli.main(["run", "--example", "general-sum", "-k", "1", "--schedule", "Sequential"])
    assert "invalid choice" in capsys.readouterr().err


def test_a_count_of_2_0_is_2_in_python_and_on_the_command_line(tmp_path, capsys):
    """Before: iterations=2.0 ran two rounds from Python while `-k 2.0` was refused by argparse (and
    `--tol inf` was accepted by argparse while tol=inf was refused)."""
    game = bg.examples.paper_game()
    assert len(bg.best_response_dynamics(game, 2.0).iterations) == 2
    code, _, _ = _main(["run", "--example", "paper", "-k", "2.0", "--out", tmp_path / "run"], capsys)
    assert code == 0 and len(json.loads((tmp_path / "run" / "result.json").read_text())["iterations"]) == 2
    for python, words, said in (
            (lambda: bg.best_response_dynamics(game, 2.5), ["-k", "2.5"], "expected a positive integer, got '2.5'"),
            (lambda: bg.best_response_dynamics(game, 1, tol=float("inf")), ["-k", "1", "--tol", "inf"],
             "expected a finite non-negative number, got 'inf'")):
        with pytest.raises(bg.InvalidGameError):
            python()
        with pytest.raises(SystemExit) as info:
            cli.main(["run", "--example", "paper", *words])
        assert info.value.code == 2 and said in capsys.readouterr().err


_SHORT = """[game]
A = [[0.6, 0.3], [-0.2, 0.7]]
W = [[1.0, 0.0], [0.0, 1.0]]
x0_mean = [1.0, -1.0]
horizon = 4

[players.a]
B = [1.0, 0.5]
C = [1.0, 0.0]
V = 0.5
Q = [[1.0, 0.0], [0.0, 0.5]]
R = { a = 1.0, b = 0.5 }
D = { b = 0.2 }
Qf = [[2.0, 0.0], [0.0, 1.0]]

[players.b]
B = [[0.0], [1.0]]
C = [[0.0, 1.0]]
V = [[1.0]]
Q = [[1.0, 0.0], [0.0, -0.3]]
R = { b = [[2.0]], a = -0.2 }
D = { a = [-0.3] }
"""


def test_a_player_spec_takes_the_shorthands_of_a_game_file(tmp_path):
    """Before: a file's flat B (one input column), flat C (one row) and scalar V, R, D were accepted by
    io's own conversion, and refused by PlayerSpec ("must be a 2-D matrix").  Now the file is read
    through PlayerSpec, so both give the same game, equal to the one written out in full."""
    path = tmp_path / "short.toml"
    path.write_text(_SHORT)
    from_file = bg.load_game(path)
    players = {"a": bg.PlayerSpec(B=[1.0, 0.5], C=[1.0, 0.0], V=0.5, Q=[[1.0, 0.0], [0.0, 0.5]],
                                  R={"a": 1.0, "b": 0.5}, D={"b": 0.2}, Qf=[[2.0, 0.0], [0.0, 1.0]]),
               "b": bg.PlayerSpec(B=[[0.0], [1.0]], C=[[0.0, 1.0]], V=[[1.0]], Q=[[1.0, 0.0], [0.0, -0.3]],
                                  R={"b": [[2.0]], "a": -0.2}, D={"a": [-0.3]})}
    assert players["a"].m == 1 and players["a"].p == 1  # before: IndexError on a flat B
    short = bg.Game(A=[[0.6, 0.3], [-0.2, 0.7]], W=np.eye(2), players=players, x0_mean=[1.0, -1.0], horizon=4)
    full = bg.Game(A=[[0.6, 0.3], [-0.2, 0.7]], W=np.eye(2), x0_mean=[1.0, -1.0], horizon=4, players={
        "a": bg.PlayerSpec(B=[[1.0], [0.5]], C=[[1.0, 0.0]], V=[[0.5]], Q=np.diag([1.0, 0.5]),
                           R={"a": [[1.0]], "b": [[0.5]]}, D={"b": [[0.2]]}, Qf=np.diag([2.0, 1.0])),
        "b": bg.PlayerSpec(B=[[0.0], [1.0]], C=[[0.0, 1.0]], V=[[1.0]], Q=np.diag([1.0, -0.3]),
                           R={"b": [[2.0]], "a": [[-0.2]]}, D={"a": [[-0.3]]})})
    for game in (from_file, short):
        d, e = game.data, full.data
        assert game.names == full.names and game.horizon == full.horizon
        for key in ("A", "W", "x0_mean", "X0"):
            assert np.array_equal(getattr(d, key), getattr(e, key)), key
        for key in ("B", "C", "V", "Q", "R", "D", "Qf"):
            table, want = getattr(d, key), getattr(e, key)
            assert set(table) == set(want), key
            for k in want:
                assert table[k].shape == want[k].shape and np.array_equal(table[k], want[k]), (key, k)


def test_the_two_player_form_takes_the_same_shorthands_in_python_and_in_a_file(tmp_path, paper):
    """Before: io.py had its own copy of the two-player shape table to expand a file's shorthands;
    LQGame took none.  Now LQGame reads them by the one table, and a file goes through LQGame."""
    short = {"A": paper.A, "B1": [1, 1], "B2": [1, 1], "C1": [1, 1], "C2": [1, 1], "W": paper.W, "V1": 1,
             "V2": 1.0, "Q": paper.Q, "R1": 1, "R2": -7.5}
    path = tmp_path / "short.json"
    path.write_text(json.dumps({k: np.asarray(v).tolist() for k, v in short.items()}))
    for game in (bg.LQGame(**short), bg.load_game(path)):
        assert game_to_dict(game) == game_to_dict(paper)


@pytest.mark.parametrize("key, value, words", [
    ("V", [1.0, 2.0], ["V (its measurement-noise covariance) is a flat list of 2 numbers", "1 x 1"]),
    ("B", [1.0, 2.0, 3.0], ["B (its input matrix) is a flat list of 3 numbers", "2 x 1"]),
    ("Q", 1.0, ["Q (its state weight) is a scalar", "2 x 2"]),
])
def test_an_ambiguous_shorthand_is_refused_alike_in_python_and_in_a_file(tmp_path, key, value, words):
    """A shorthand the shape does not make unambiguous: the same refusal, with the same words."""
    data = game_to_dict(bg.examples.general_sum())
    data["players"]["a"][key] = value
    path = tmp_path / "g.json"
    path.write_text(json.dumps(data))
    game = bg.examples.general_sum()
    players = dict(game.players)
    players["a"] = bg.PlayerSpec(**{**{f: getattr(players["a"], f) for f in ("B", "C", "V", "Q", "R", "D")},
                                    key: value})
    messages = []
    for call in (lambda: bg.load_game(path), lambda: bg.Game(game.A, game.W, players)):
        with pytest.raises(bg.InvalidGameError) as info:
            call()
        messages.append(str(info.value))
    assert messages[0] == f"{path}: {messages[1]}"
    for word in words:
        assert word in messages[1]


def _asymmetric(S, relative):
    """``S`` plus an antisymmetric part making ``||M - M'||_F / ||M||_F`` equal ``relative``."""
    K = np.zeros_like(S)
    K[0, 1], K[1, 0] = 1.0, -1.0
    t = relative * np.linalg.norm(S) / np.linalg.norm(2 * K)
    M = S + t * K
    assert np.linalg.norm(M - M.T) / np.linalg.norm(M) == pytest.approx(relative, rel=1e-6)
    return M


def test_one_symmetry_tolerance_for_a_games_matrices_and_a_solvers_output(monkeypatch, paper):
    """Before: game.py refused a relative asymmetry above 1e-9, linalg.py a solver's above 1e-8, so a
    matrix asymmetric at 5e-9 was refused as a weight and accepted as a Riccati solution.  Now both
    read validation.SYMMETRY_RTOL (1e-8): accepted by both at 5e-9, refused by both at 2e-8."""
    A, B, Q, R = paper.A, paper.B1, paper.Q, paper.R1
    X = linalg.solve_control_dare(A, B, Q, R).X
    for relative, accepted in ((5e-9, True), (2e-8, False)):
        weight = _asymmetric(np.array([[2.0, 0.3], [0.3, 1.0]]), relative)
        raw = _asymmetric(X, relative)
        monkeypatch.setattr(linalg.sla, "solve_discrete_are", lambda *args, raw=raw, **kwargs: raw.copy())
        if accepted:
            assert np.array_equal(paper.replace(Q=weight).Q, 0.5 * (weight + weight.T))
            assert np.allclose(linalg._scipy_dare(A, B, Q, R, "P").X, X, rtol=1e-6)
        else:
            with pytest.raises(bg.InvalidGameError, match="Q .* must be symmetric"):
                paper.replace(Q=weight)
            with pytest.raises(bg.RiccatiError, match="not symmetric"):
                linalg._scipy_dare(A, B, Q, R, "P")


def test_one_well_posedness_threshold_for_both_algebraic_loops():
    """Before: WELL_POSED_RCOND was defined in lqg.py and again in system.py (equal only by luck)."""
    assert lqg.WELL_POSED_RCOND is validation.WELL_POSED_RCOND
    assert system.WELL_POSED_RCOND is validation.WELL_POSED_RCOND


def test_a_limit_raised_in_its_one_home_reaches_every_check(monkeypatch, tmp_path):
    """The documented ``beliefgames.validation.MAX_DIMENSION = ...`` sets the one constant every check
    reads (Game, the game files); no other module keeps a copy that would stay at 2000."""
    assert not hasattr(bg.game, "MAX_DIMENSION") and not hasattr(bg.io, "MAX_DIMENSION")
    monkeypatch.setattr(validation, "MAX_DIMENSION", 50)
    game = bg.examples.random_game(seed=0, n=2)
    with pytest.raises(bg.ResourceLimitError, match="60 x 60, above the limit of 50.*validation.MAX_DIMENSION"):
        game.replace(A=0.5 * np.eye(60))
    path = tmp_path / "big.npz"
    np.savez(path, **{**{k: np.asarray(v) for k, v in game_to_dict(game).items()}, "A": 0.5 * np.eye(60)})
    with pytest.raises(bg.ResourceLimitError, match="above the limit of 50"):
        bg.load_game(path)
    monkeypatch.setattr(validation, "MAX_PLAYERS", 1)
    with pytest.raises(bg.ResourceLimitError, match="2 players is above the limit of 1"):
        bg.examples.general_sum().replace()


# --- the rules the command-line split moved to one owner ------------------------------------------

def test_one_cost_scale_for_every_relative_tolerance(paper):
    """The largest |cost| had three copies (dynamics, equilibrium search, `reduce`); a copy that took
    the smallest, or counted an unstable closed loop's None, would scale tolerances differently."""
    from beliefgames.evaluation import cost_scale

    assert cost_scale({"a": -3.0, "b": None}, None, {"c": 2.0}) == 3.0
    assert cost_scale() == 1.0 and cost_scale(None, {"a": None}) == 1.0
    costs = bg.evaluate(paper, bg.best_response_dynamics(paper, 2).profile).costs
    assert cost_scale(costs) == max(abs(c) for c in costs.values()) > 3.0  # the value, about 3.26


def test_one_escape_of_data_for_the_terminal_and_the_figures():
    """The terminal's escaping and the figures' had two copies; the figures add only mathtext's $."""
    from beliefgames.plotting import plain_text

    name = "a\x1b[31m\u202eb$_c\n"
    assert validation.printable(name) == "a\\x1b[31m\\u202eb$_c\\n"
    assert plain_text(name) == validation.printable(name).replace("$", r"\$")


def test_a_restated_failure_keeps_its_type_and_location():
    """A study that tells a failure in its own words (information pattern, threshold scale, feedback Nash
    sweep) keeps what the failure was and where: it used to rebuild it by hand in three places."""
    failure = bg.UnboundedGameError("R2 + B'PB is not negative definite", matrix="R2 + B'PB", player="max",
                                    iteration=3)
    told = failure.restated(f"pattern pf: {failure.condition}")
    assert type(told) is bg.UnboundedGameError and (told.matrix, told.player, told.iteration) == ("R2 + B'PB",
                                                                                                  "max", 3)
    assert str(told) == "iteration 3, player 'max': matrix R2 + B'PB: pattern pf: R2 + B'PB is not negative definite"
    assert failure.restated("x", player="min").player == "min"


def test_one_rule_for_a_files_format_by_its_suffix(tmp_path, paper):
    """Games and profiles, read and written: one message naming the formats (three copies before)."""
    profile = bg.zero_profile(paper)
    (tmp_path / "g.yaml").write_text("A: 1")
    calls = [lambda: bg.load_game(tmp_path / "g.yaml"), lambda: bg.save_game(paper, tmp_path / "h.yaml"),
             lambda: bg.save_profile(profile, tmp_path / "p.yaml"), lambda: bg.load_profile(tmp_path / "g.yaml")]
    for call, action in zip(calls, ["read a game file", "write a game file", "write a profile file",
                                    "read a profile file"], strict=True):
        with pytest.raises(bg.GameFileError, match=f"cannot {action} of format '.yaml'; use one of .*\\.json"):
            call()
    assert not (tmp_path / "h.yaml").exists() and not (tmp_path / "p.yaml").exists()


def test_a_profile_files_header_is_checked_as_a_result_files(tmp_path, paper):
    """Profile files had their own version check; now results.check_header is the one, with its message."""
    path = bg.save_profile(bg.zero_profile(paper), tmp_path / "p.json")
    data = json.loads(path.read_text())
    for version, words in [(2, "in file format 2; this beliefgames .* reads formats up to 1"),
                           ("1", "must be a whole number >= 1"), (0, "must be a whole number >= 1")]:
        path.write_text(json.dumps({**data, "format_version": version}))
        with pytest.raises(bg.GameFileError, match=words):
            bg.load_profile(path)
    path.write_text(json.dumps({**data, "format_version": 1.0}))  # a whole float, as MATLAB writes it
    assert list(bg.load_profile(path)) == list(paper.names)
    path.write_text(json.dumps({**data, "kind": "run"}))
    with pytest.raises(bg.GameFileError, match="a file of kind 'run', where 'profile' is read"):
        bg.load_profile(path)
