"""Saved results: strategies written by `run --out` load back (DESIGN §9) and are reused by
`simulate --from` and `reduce --from` instead of rerunning the dynamics."""

import json
import subprocess
import sys

import numpy as np
import pytest

import beliefgames as bg
from beliefgames.io import write_json


def _saved(tmp_path, result):
    path = tmp_path / "result.json"
    write_json(path, result.to_dict())
    return path


@pytest.mark.parametrize("name, kwargs", [
    ("paper", {"iterations": 4}),
    ("two-pursuers", {"iterations": 2, "max_order": 6}),
    ("paper", {"iterations": 3, "information": "filter"}),
])
def test_a_saved_result_loads_to_the_same_costs(tmp_path, name, kwargs):
    """The loaded strategies' exact costs equal the costs saved with them (the last step's costs are
    those of the final profile), to 1e-12; a lost matrix, a transposed one or a dropped J would not."""
    game = bg.examples.EXAMPLES[name]()
    result = bg.best_response_dynamics(game, **kwargs)
    saved = bg.load_result(_saved(tmp_path, result))
    assert saved.game.names == game.names and set(saved.profile) == set(game.names)
    costs = bg.evaluate(saved.game, saved.profile).costs
    for player, value in json.loads((tmp_path / "result.json").read_text())["steps"][-1]["costs"].items():
        assert costs[player] == pytest.approx(value, rel=1e-12)
    for player, s in result.profile.items():
        t = saved.profile[player]
        assert np.array_equal(s.F, t.F) and np.array_equal(s.G, t.G) and np.array_equal(s.H, t.H)
        assert (s.J is None) == (t.J is None) and (s.J is None or np.array_equal(s.J, t.J))


def test_strategies_of_every_shape_round_trip():
    """Empty matrices keep their shapes (an order-0 strategy, G of 0 x p), and time-varying ones their stages."""
    game = bg.examples.paper_game()
    zero = bg.LinearStrategy.zero("max", game)
    back = bg.LinearStrategy.from_dict(json.loads(json.dumps(zero.to_dict())))
    assert back.G.shape == zero.G.shape == (0, game.measurements("max")) and back.H.shape == zero.H.shape
    finite = bg.best_response_dynamics(game.replace(horizon=5), iterations=1).profile["min"]
    back = bg.LinearStrategy.from_dict(json.loads(json.dumps(finite.to_dict())))
    assert back.horizon == 5 and np.array_equal(back.F, finite.F) and np.array_equal(back.xi0, finite.xi0)
    with pytest.raises(bg.InvalidGameError, match="unknown key"):
        bg.LinearStrategy.from_dict({**zero.to_dict(), "K": [[1.0]]})
    with pytest.raises(bg.InvalidGameError, match="order"):
        bg.LinearStrategy.from_dict({**zero.to_dict(), "order": 3})


def test_a_file_without_strategies_is_refused(tmp_path):
    path = tmp_path / "game.json"
    path.write_text(json.dumps({"game": bg.io.game_to_dict(bg.examples.paper_game())}))
    with pytest.raises(bg.GameFileError, match="no strategies"):
        bg.load_result(path)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "beliefgames.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=120)


def test_simulate_from_a_saved_result_gives_the_in_process_numbers(tmp_path):
    """`simulate --from` uses the saved profile: the same seed gives the same averages as simulating
    the profile of a fresh run."""
    assert _cli("run", "--example", "paper", "-k", 3, "--out", tmp_path / "run", "-q").returncode == 0
    proc = _cli("simulate", "--from", tmp_path / "run" / "result.json", "--steps", 200, "--runs", 10, "--seed", 4,
                "--out", tmp_path / "sim")
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "sim" / "simulation.json").read_text())
    from beliefgames.simulation import simulate

    game = bg.examples.paper_game()
    direct = simulate(game, bg.best_response_dynamics(game, 3).profile, steps=200, runs=10, seed=4)
    assert data["average_costs"] == direct.average_costs
    assert data["analytic_costs"] == pytest.approx(direct.analytic_costs, rel=1e-12)


def test_reduce_from_a_saved_result_writes_reduced_strategies(tmp_path):
    assert _cli("run", "--example", "pursuit-evasion", "-k", 4, "--out", tmp_path / "run", "-q").returncode == 0
    proc = _cli("reduce", "--from", tmp_path / "run" / "result.json", "--orders", "2,4", "--out", tmp_path / "red")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads((tmp_path / "red" / "reduce.json").read_text())["orders"]
    game = bg.examples.pursuit_evasion()
    bounded = 0
    for row in rows:
        profile = {name: bg.LinearStrategy.from_dict(d) for name, d in row["profile"].items()}
        assert max(s.order for s in profile.values()) <= row["order"]
        if row["exploitability"] is None:  # a reduced pair can be infinitely exploitable: it says why
            assert row["failure"] and "unbounded" in row["failure"]
            with pytest.raises(bg.UnboundedGameError):
                bg.exploitability(game, profile["min"], profile["max"])
            continue
        ex = bg.exploitability(game, profile["min"], profile["max"])
        assert ex.total == pytest.approx(row["exploitability"], rel=1e-9)
        bounded += 1
    assert bounded >= 1


def test_saved_belief_models_give_the_in_process_analysis(tmp_path):
    """`run --analyse --from` analyses the saved models: the same spectra and Cholesky ratios as
    analysing the run itself (JSON keeps every float, so to 1e-12 relative and usually exactly);
    a saved model that was transposed, or of the wrong step, would differ."""
    from beliefgames.analysis import analyse_dynamics

    result = bg.best_response_dynamics(bg.examples.paper_game(), iterations=4, compression="none")
    direct = analyse_dynamics(result)
    assert _cli("run", "--from", _saved(tmp_path, result), "--analyse", "--plot", "--out", tmp_path / "a"
                ).returncode == 0
    rows = json.loads((tmp_path / "a" / "result.json").read_text())["iterations"]
    assert len(rows) == len(direct) == 4
    for row, expected in zip(rows, direct, strict=True):
        for player in ("min", "max"):
            got, want = row["analysis"][player], expected[player]
            assert got["order"] == want.order
            for key in ("wc_eigs", "wo_eigs", "hsv"):
                assert np.allclose(got[key], getattr(want.spectra, key), rtol=1e-12, atol=0)
            assert np.allclose(got["cholesky_ratios"], want.cholesky.ratios, rtol=1e-12, atol=0)
    for name in ("dynamics", "spectra", "cholesky"):
        assert (tmp_path / "a" / f"{name}.png").stat().st_size > 10_000


def test_run_from_refuses_what_it_cannot_do(tmp_path):
    """--from with settings of a new run, without --analyse/--plot, or from a file without models:
    one line, exit 2, nothing written."""
    result = bg.best_response_dynamics(bg.examples.paper_game(), iterations=2, compression="none")
    path = _saved(tmp_path, result)
    for extra, words in ((["-k", 3, "--analyse"], "-k: not with --from"),
                         (["--schedule", "simultaneous", "--plot"], "--schedule: not with --from"),
                         ([], "analyses (--analyse) or plots (--plot)")):
        proc = _cli("run", "--from", path, "--out", tmp_path / "x", *extra)
        assert proc.returncode == 2 and words in proc.stderr and "Traceback" not in proc.stderr
    data = json.loads(path.read_text())
    del data["steps"][1]["model"]
    path.write_text(json.dumps(data))
    proc = _cli("run", "--from", path, "--analyse", "--out", tmp_path / "x")
    assert proc.returncode == 2 and "steps[1]" in proc.stderr and "no belief model" in proc.stderr
    assert not (tmp_path / "x").exists()


def test_plot_dynamics_draws_the_saved_numbers(tmp_path):
    """The dynamics figure of a run, of its saved file and of its mapping shows the run's own values
    (cost_min, cost_max, gap, orders; for a general game each player's costs)."""
    from beliefgames.plotting import plot_dynamics

    result = bg.best_response_dynamics(bg.examples.paper_game(), iterations=3)
    its = result.iterations
    for source in (result, bg.load_result(_saved(tmp_path, result)), result.to_dict()):
        costs, gap, orders = plot_dynamics(source).axes
        assert list(costs.lines[0].get_ydata()) == [it.cost_min for it in its]
        assert list(costs.lines[1].get_ydata()) == [it.cost_max for it in its]
        assert list(gap.lines[0].get_ydata()) == [it.gap for it in its]
        assert list(orders.lines[1].get_ydata()) == [it.order_max for it in its]
    general = bg.best_response_dynamics(bg.examples.EXAMPLES["general-sum"](), iterations=2)
    costs = plot_dynamics(general).axes[0]
    for line, name in zip(costs.lines, general.players, strict=True):
        assert list(line.get_ydata()) == [s.costs[name] for s in general.steps]


def test_strategy_dimensions_are_named_as_in_python_control():
    """A strategy maps measurements (python-control: the controller's *inputs*) to controls (its
    *outputs*); the old names n_inputs/n_outputs meant the opposite and now warn, and files written
    with the old key "inputs" still load."""
    game = bg.examples.EXAMPLES["spoofing"]()  # 4 controls, 2 measurements: a swap shows
    s = bg.best_response_dynamics(game, 1).profile["min"]
    assert (s.n_controls, s.n_measurements) == (game.inputs("min"), game.measurements("min")) == (4, 2)
    with pytest.warns(DeprecationWarning, match="n_controls"):
        assert s.n_inputs == 4
    with pytest.warns(DeprecationWarning, match="n_measurements"):
        assert s.n_outputs == 2
    d = s.to_dict()
    assert (d["controls"], d["measurements"]) == (4, 2) and "inputs" not in d
    old = {("inputs" if key == "controls" else key): value for key, value in d.items()}
    assert np.array_equal(bg.LinearStrategy.from_dict(old).H, s.H)
    with pytest.raises(bg.InvalidGameError, match="both"):
        bg.LinearStrategy.from_dict({**d, "inputs": 4})
    ss = s.to_statespace()  # python-control is a test dependency: missing fails here, it is not skipped
    assert (ss.ninputs, ss.noutputs) == (s.n_measurements, s.n_controls)


def test_simulate_a_reduced_profile_from_reduce_json(tmp_path):
    """`simulate --from reduce.json --order R` simulates the reduced pair of order R (its analytic
    cost is the exact cost of that pair, not of the full one), and simulation.json can be used again."""
    assert _cli("run", "--example", "paper", "-k", 4, "--out", tmp_path / "run", "-q").returncode == 0
    assert _cli("reduce", "--from", tmp_path / "run" / "result.json", "--orders", "1,3", "--out", tmp_path / "red"
                ).returncode == 0
    rows = {row["order"]: row for row in json.loads((tmp_path / "red" / "reduce.json").read_text())["orders"]}
    game = bg.examples.paper_game()
    reduced = {name: bg.LinearStrategy.from_dict(d) for name, d in rows[1]["profile"].items()}
    exact = bg.evaluate(game, reduced).costs
    full = bg.evaluate(game, bg.load_result(tmp_path / "red" / "reduce.json").profile).costs
    assert abs(exact["min"] - full["min"]) > 1e-4  # order 1 is visibly not the full pair: the test can tell
    proc = _cli("simulate", "--from", tmp_path / "red" / "reduce.json", "--order", 1, "--steps", 100, "--runs", 5,
                "--out", tmp_path / "sim")
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "sim" / "simulation.json").read_text())
    assert data["analytic_costs"]["min"] == pytest.approx(exact["min"], rel=1e-12)
    assert data["orders"] == {"min": reduced["min"].order, "max": reduced["max"].order}
    again = bg.load_result(tmp_path / "sim" / "simulation.json")
    assert bg.evaluate(again.game, again.profile).costs["min"] == pytest.approx(exact["min"], rel=1e-12)
    proc = _cli("simulate", "--from", tmp_path / "red" / "reduce.json", "--order", 2, "--out", tmp_path / "x")
    assert proc.returncode == 2 and "it has orders 1, 3" in proc.stderr and not (tmp_path / "x").exists()


@pytest.fixture(scope="module")
def saved_files(tmp_path_factory):
    """result.json of a paper run, and the reduce.json and simulation.json made from it."""
    d = tmp_path_factory.mktemp("saved")
    assert _cli("run", "--example", "paper", "-k", 3, "--full-order", "--out", d / "run", "-q").returncode == 0
    assert _cli("reduce", "--from", d / "run" / "result.json", "--orders", "2", "--out", d / "red").returncode == 0
    assert _cli("simulate", "--from", d / "run" / "result.json", "--steps", 50, "--runs", 3, "--out", d / "sim"
                ).returncode == 0
    return d


@pytest.mark.parametrize("edit, words", [
    (lambda d: d["steps"][1].pop("k"), "steps[1].k must be a whole number"),
    (lambda d: d["steps"][0]["orders"].pop("max"), "steps[0].orders must map every player"),
    (lambda d: d["steps"][2]["costs"].update(min="abc"), "steps[2].costs.min must be a finite number"),
    (lambda d: d["steps"].insert(1, dict(d["steps"][0])), "repeated or out of order"),
    (lambda d: [row.update(k=row["k"] + 1) for row in d["steps"]], "steps[0]: round 2 of 'min' is repeated or out"),
    (lambda d: d["iterations"][0].pop("k"), "iterations[0] must be the object of iteration k = 1"),
    (lambda d: d.update(value_bracket=[1.0]), "value_bracket must be [low, high]"),
    (lambda d: d.update(nash_conv="x"), "nash_conv must be a finite number or null"),
    (lambda d: d.update(players=5), "\"players\" must be the game's players"),
    (lambda d: d["steps"][0].update(model={"A": [[1.0]], "B": [[1.0]], "C": [[1.0]], "D": 0}),
     "must be an object with exactly A, B and C"),
    (lambda d: d["steps"][0].update(model={"A": [[2.0]], "B": [[1.0]], "C": [[1.0]]}), "needs A N x N (N >= n"),
])
def test_a_malformed_saved_run_is_refused_before_anything_is_written(tmp_path, saved_files, edit, words):
    """`run --from` reads what the figures and the analysis rely on, and refuses a defect with its
    place, exit 2 and no output (these used to end in tracebacks, or half-written directories)."""
    data = json.loads((saved_files / "run" / "result.json").read_text())
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    proc = _cli("run", "--from", path, "--analyse", "--plot", "--out", tmp_path / "o")
    assert proc.returncode == 2 and words in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("which, words", [
    ("red/reduce.json", "is the output of `beliefgames reduce`"),
    ("sim/simulation.json", "is the output of `beliefgames simulate`"),
    ("run", "is a directory, not a result file (did you mean DIR/result.json?)"),
])
def test_run_from_needs_a_run(tmp_path, saved_files, which, words):
    proc = _cli("run", "--from", saved_files / which, "--plot", "--out", tmp_path / "o")
    assert proc.returncode == 2 and words in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_no_models_keeps_the_file_small_and_says_why_it_cannot_be_analysed(tmp_path):
    game = bg.examples.paper_game()
    result = bg.best_response_dynamics(game, 6, compression="none")
    small, full = result.to_dict(models=False), result.to_dict()
    assert all("model" not in s for s in small["steps"]) and all("model" in s for s in full["steps"])
    assert len(json.dumps(small)) < 0.5 * len(json.dumps(full))  # the models are most of the file already at k = 6
    assert _cli("run", "--example", "paper", "-k", 3, "--full-order", "--no-models", "--out", tmp_path / "r",
                "-q").returncode == 0
    proc = _cli("run", "--from", tmp_path / "r" / "result.json", "--analyse", "--out", tmp_path / "a")
    assert proc.returncode == 2 and "--no-models" in proc.stderr
    proc = _cli("run", "--from", tmp_path / "r" / "result.json", "--plot", "--out", tmp_path / "p")
    assert proc.returncode == 0 and "--analyse adds the spectra" in proc.stdout
    finite = bg.best_response_dynamics(game.replace(horizon=5), 2).to_dict()
    assert all("model" not in s for s in finite["steps"])  # time-varying strategies: nothing to analyse


def test_a_failed_run_is_still_drawn_and_analysed(tmp_path):
    """The paper's game with R2 = -1 fails in round 1 after the minimiser's step: its figure shows
    that step, its analysis is written on the step (not lost with the missing iteration), and
    reusing it says that it failed."""
    from beliefgames.analysis import analyse_dynamics
    from beliefgames.plotting import plot_dynamics

    game = bg.examples.paper_game().replace(R2=[[-1.0]])
    result = bg.best_response_dynamics(game, 3, throw=False, compression="none")
    assert result.status == "failed" and len(result.steps) == 1 and not result.iterations
    costs = plot_dynamics(result).axes[0]
    assert list(costs.lines[0].get_ydata()) == [result.steps[0].costs["min"]]
    data = result.to_dict(analysis=analyse_dynamics(result))
    assert data["steps"][0]["analysis"]["order"] == result.steps[0].best_response.order
    path = _saved(tmp_path, result)
    proc = _cli("run", "--from", path, "--analyse", "--plot", "--out", tmp_path / "o")
    assert proc.returncode == 0 and "note: the saved run failed" in proc.stdout, proc.stderr


def test_figures_refuse_players_that_were_not_analysed_and_explain_empty_panels():
    from beliefgames.analysis import analyse_dynamics
    from beliefgames.plotting import plot_cholesky, plot_spectra

    analysis = analyse_dynamics(bg.best_response_dynamics(bg.examples.pursuit_evasion(), 2, compression="none"))
    with pytest.raises(bg.InvalidGameError, match="no analysed player 'mni'"):
        plot_spectra(analysis, players=["mni"])
    with pytest.raises(bg.InvalidGameError, match="no analysed player 'mni'"):
        plot_cholesky(analysis, "mni")
    with pytest.raises(bg.InvalidGameError, match="no rounds"):
        plot_spectra([])
    # every minimiser model of pursuit-evasion is unstable: the panel says so instead of staying blank
    texts = [t.get_text() for t in plot_cholesky(analysis, "min").axes[0].texts]
    assert texts and "no Schur-stable belief model" in texts[0]
    assert not plot_cholesky(analysis, "max").axes[0].texts
