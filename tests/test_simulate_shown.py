"""What `simulate` shows (issue 31, round 3): totals against totals for a finite horizon, the players'
beliefs in the default figure, one set of defaults for Python and the command line, and the sampling
time through python-control.

Each test names the bug it catches in its docstring.  Command-line cases run in-process
(``bg.cli.main``) and assert the exit code, the named problem in the message and what is (or is not)
on disk afterwards.
"""

import json
import pickle
import re

import numpy as np
import pytest

import beliefgames as bg
from beliefgames import cli, plotting, simulation
from beliefgames.simulation import DEFAULT_RUNS, DEFAULT_STEPS, beliefs, player_beliefs, simulate

HORIZON = 5
NUMBER = r"(-?[0-9.]+(?:e[-+]?[0-9]+)?)"


def _main(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def finite_game():
    """The paper's game over a few stages, from an uncertain start (so the prior enters the total)."""
    return bg.examples.paper_game().replace(horizon=HORIZON, X0=np.eye(2), x0_mean=[1.0, -0.5])


@pytest.fixture(scope="module")
def finite_file(finite_game, tmp_path_factory):
    path = tmp_path_factory.mktemp("game") / "finite.toml"
    path.write_text(bg.game_to_toml(finite_game))
    return path


@pytest.fixture(scope="module")
def finite_profile(finite_game):
    return bg.best_response_dynamics(finite_game, 2).profile  # compressed to round-off: no belief models


# --- 1. a finite horizon shows totals against totals -------------------------------------------------

def test_finite_horizon_simulate_prints_the_total_whose_interval_holds_the_analytic_total(finite_file, finite_game,
                                                                                          tmp_path, capsys):
    """Bug caught: `simulate` of a finite-horizon game printed the per-stage average (about 1/T of the
    total, with its interval) against the analytic *total*, so it looked T times off; the totals were
    in simulation.json only.  Now the printed line is the Monte Carlo total (stages plus terminal cost)
    whose 95 % interval holds the exact expected total (bg.evaluate), the value per stage labelled beside it."""
    out_dir = tmp_path / "sim"
    code, out, err = _main(["simulate", finite_file, "-k", 2, "--runs", 3000, "--out", out_dir], capsys)
    assert code == 0, err
    saved = bg.load_result(out_dir / "simulation.json")
    exact = bg.evaluate(finite_game, saved.profile).costs["min"]  # the exact total of the simulated profile
    line = next(row for row in out.splitlines() if row.startswith("total cost"))
    match = re.search(rf"of the {HORIZON} stages \(terminal cost included\): {NUMBER}, 95% CI \[{NUMBER}, {NUMBER}\]; "
                      rf"analytic total {NUMBER}; per stage \(total / {HORIZON}\): {NUMBER}", line)
    assert match, line
    total, low, high, analytic, per_stage = (float(v) for v in match.groups())
    assert low <= exact <= high and high - low < 0.1 * abs(exact)  # an informative interval, not a vacuous one
    assert analytic == pytest.approx(exact, rel=1e-5)
    assert per_stage == pytest.approx(total / HORIZON, rel=1e-5)
    assert "average cost" not in out
    data = json.loads((out_dir / "simulation.json").read_text())
    assert data["total_costs"]["min"] == pytest.approx(total, rel=1e-5) and data["steps"] == HORIZON


def test_show_of_a_finite_horizon_simulation_compares_totals(finite_game, finite_profile, tmp_path, capsys):
    """Bug caught: `show simulation.json` of a finite horizon printed only the per-stage averages, which
    nobody could compare with the exact totals; now it prints the totals with their intervals, the
    analytic totals and, labelled, the values per stage."""
    sim = simulate(finite_game, finite_profile, runs=50, seed=3)
    path = sim.save(tmp_path / "simulation.json")
    code, out, err = _main(["show", path], capsys)
    assert code == 0, err
    total, exact = sim.total_costs["min"], sim.analytic_costs["min"]
    low, high = sim.total_ci95s["min"]
    assert f"50 runs of the {HORIZON} stages; total costs (terminal cost included) 'min' {total:.10g}" in out
    assert f"95% CI of the totals: 'min' [{low:.10g}, {high:.10g}]" in out
    assert f"analytic totals: 'min' {exact:.10g}" in out
    assert f"per stage (total / {HORIZON}): 'min' {total / HORIZON:.10g}" in out
    assert "average costs" not in out
    code, out, _ = _main(["show", "--json", path], capsys)
    info = json.loads(out)
    assert code == 0 and info["total_costs"]["min"] == total and info["analytic_costs"]["min"] == exact


@pytest.mark.parametrize("key, value, words", [
    ("total_costs", [1, 2], "total_costs must map every player (min, max) to a value"),
    ("total_ci95", {"min": [1.0], "max": [1.0, 2.0]}, "total_ci95.min must be [low, high]"),
    ("analytic_costs", {"min": "\x1b[31m", "max": 1.0}, "analytic_costs.min must be a finite number or null"),
    ("average_costs", None, "average_costs must map every player"),
])
def test_show_refuses_a_simulation_file_whose_costs_are_not_costs(finite_game, finite_profile, tmp_path, capsys,
                                                                  key, value, words):
    """Bug caught: `show` of a simulation.json whose costs were not {player: number} ended in a traceback
    (AttributeError: 'list' object has no attribute 'items'); it is refused in one line naming the key,
    with the file's text escaped."""
    path = simulate(finite_game, finite_profile, runs=5, seed=3).save(tmp_path / "simulation.json")
    data = json.loads(path.read_text())
    data[key] = value
    path.write_text(json.dumps(data))
    code, out, err = _main(["show", path], capsys)
    assert code == 2 and words in err and err.count("\n") == 1 and "Traceback" not in err and "\x1b" not in err
    assert "total costs" not in out


def test_show_of_a_stationary_simulation_gives_the_analytic_costs(paper, tmp_path, capsys):
    """Bug caught: `show` gave a simulation's Monte Carlo averages without the exact costs to compare them with."""
    sim = simulate(paper, bg.zero_profile(paper), steps=40, runs=5, seed=1)
    code, out, _ = _main(["show", sim.save(tmp_path / "simulation.json")], capsys)
    assert code == 0
    assert f"5 runs of 40 steps; average costs 'min' {sim.average_costs['min']:.10g}" in out
    assert f"analytic costs: 'min' {sim.analytic_costs['min']:.10g}" in out


def _captured_figure(monkeypatch):
    """Run a figure function with plotting.save replaced: keeps the figure to inspect, writes nothing."""
    kept = {}

    def keep(fig, out, name):
        kept[name] = fig
        return []

    monkeypatch.setattr(plotting, "save", keep)
    return kept


def test_the_figure_of_a_finite_horizon_draws_the_running_total_against_the_exact_total(
        finite_game, finite_profile, tmp_path, monkeypatch):
    """Bug caught: the simulation figure of a finite horizon drew the running per-stage average (near
    0.07) against the exact total (near 7), two numbers that cannot be compared.  Now its cost panel
    draws the running total, which ends at the Monte Carlo total, against the exact expected total."""
    sim = simulate(finite_game, finite_profile, runs=40, seed=2)
    kept = _captured_figure(monkeypatch)
    plotting.figure_simulation(sim, {name: None for name in finite_game.names}, tmp_path)
    cost_axes = kept["simulation_states"].axes[-1]
    curves = {line.get_label(): line for line in cost_axes.get_lines()}
    mean = next(line for label, line in curves.items() if "mean total" in label)
    exact = next(line for label, line in curves.items() if "exact expected total" in label)
    assert mean.get_ydata()[-1] == pytest.approx(sim.total_costs["min"], rel=1e-12)
    assert len(mean.get_xdata()) == HORIZON + 1  # t = 0..T, the terminal cost at T
    assert exact.get_ydata()[0] == pytest.approx(sim.analytic_costs["min"], rel=1e-12)
    assert f"per stage {sim.total_costs['min'] / HORIZON:.4g}" in mean.get_label()
    plotting.pyplot().close("all")


def test_running_totals_end_at_the_totals_and_charge_the_terminal_cost_at_the_end(finite_game, finite_profile):
    """Bug caught (in the new running totals): the terminal cost x_T' Qf x_T must come at t = T only; the
    running total at t is the cost of the stages before t, computed here from the stage costs directly."""
    game = finite_game.replace(Qf=3 * np.eye(2))
    sim = simulate(game, finite_profile, runs=30, seed=5)
    running = sim.running_totals["min"]
    stages = sim.costs["min"].mean(axis=0)
    assert running[0] == 0 and np.allclose(running[1:-1], np.cumsum(stages)[:-1], rtol=1e-12)
    assert running[-1] == pytest.approx(stages.sum() + sim.terminal["min"].mean(), rel=1e-12)
    assert running[-1] == pytest.approx(sim.total_costs["min"], rel=1e-12)
    assert np.allclose(sim.running_total_ci95s["min"][-1], sim.total_ci95s["min"], rtol=1e-12)


# --- 2. the beliefs of compressed strategies ---------------------------------------------------------

def _stripped(strategy):
    """The same strategy without its belief model (as compression or a saved file leaves it)."""
    return bg.LinearStrategy(strategy.F, strategy.G, strategy.H, strategy.J, player=strategy.player,
                             xi0=strategy.xi0)


@pytest.mark.parametrize("example, horizon", [("paper", None), ("paper", HORIZON), ("jamming both ways", None)])
def test_rebuilt_beliefs_are_those_of_the_full_order_best_response(paper, spoofing, example, horizon):
    """Bug caught: a strategy without a belief model (the dynamics' default, compressed to round-off) had
    no beliefs at all.  The rebuilt ones (the Kalman predictor of the player's best response to the others,
    run on its simulated measurements and inputs) must be exactly what the full-order best response holds
    in its own internal state when it plays (another computation: the strategy's F, G in the closed loop).
    With feedthrough both ways (D12, D21) and filter-form strategies the responder's own input reaches its
    measurement (the model's D), which the innovation must take out."""
    information = "predictor"
    if example == "paper":
        game = paper
    else:
        game, information = spoofing.replace(D21=0.3 * np.ones((spoofing.p2, spoofing.m1))), "filter"
    n = game.n
    if horizon is not None:
        game = game.replace(horizon=horizon, X0=np.eye(n), x0_mean=np.linspace(1.0, -0.5, n))
    full = bg.best_response_dynamics(game, 2, compression="none", information=information)
    last = full.steps[-1].player  # its model answers the others' final strategies
    steps = None if horizon is None else horizon
    played = simulate(game, full.profile, steps=30 if steps is None else None, runs=20, seed=7)
    stripped = simulate(game, {**full.profile, last: _stripped(full.profile[last])},
                        steps=30 if steps is None else None, runs=20, seed=7)
    own = beliefs(full.profile[last], played.xi[last], game.X0)
    rebuilt = player_beliefs(stripped, last)
    assert rebuilt.rebuilt and not own.rebuilt
    assert np.allclose(rebuilt.state, own.state, rtol=1e-9, atol=1e-9)
    assert np.allclose(rebuilt.state_cov, own.state_cov, rtol=1e-9, atol=1e-12)
    assert np.allclose(rebuilt.opponent_state, own.opponent_state, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("rebuild", [False, True])
def test_beliefs_of_a_finite_horizon_response_to_a_stationary_strategy(finite_game, rebuild):
    """Bug caught: the beliefs of a finite-horizon best response to a stationary strategy (the first one,
    against the zero strategy) crashed with a broadcast error: its gains carry a stage axis while its
    system does not.  Their covariances must be the a-priori covariances of its Kalman recursion; rebuilt,
    that recursion starts from the *simulated* prior (here not the game's)."""
    zero = bg.LinearStrategy.zero("max", finite_game)
    prior = finite_game.replace(X0=3 * np.eye(2), x0_mean=[-2.0, 0.5]) if rebuild else finite_game
    response = bg.best_response(prior, "min", zero)  # Sigma: its Kalman recursion from that prior
    played = bg.best_response(finite_game, "min", zero)
    profile = {"min": _stripped(played) if rebuild else played, "max": zero}
    sim = simulate(finite_game, profile, runs=4, seed=1, x0_mean=prior.x0_mean, x0_cov=prior.X0)
    b = player_beliefs(sim, "min")
    assert b.rebuilt is rebuild
    assert np.allclose(b.state_cov, response.model.Sigma[:, :2, :2], rtol=1e-10, atol=1e-12)
    if rebuild:
        assert np.allclose(b.state[:, 0], prior.x0_mean)  # the estimate starts at the simulated prior's mean


def test_rebuilt_belief_covariances_match_the_simulated_errors(paper):
    """Bug caught: rebuilt beliefs whose bands lie.  For compressed strategies (no belief model) the
    error covariance of the rebuilt estimate must be the Monte Carlo covariance of x - estimate."""
    game = paper.replace(X0=4 * np.eye(2), x0_mean=[3.0, -1.0])
    profile = bg.best_response_dynamics(game, 4).profile
    assert all(s.model is None for s in profile.values())  # compressed to round-off
    sim = simulate(game, profile, steps=25, runs=3000, seed=11)
    for name in game.names:
        b = player_beliefs(sim, name)
        error = sim.x - b.state
        empirical = np.einsum("rti,rtj->tij", error, error) / sim.runs
        cov = b.state_cov
        var = np.diagonal(cov, axis1=1, axis2=2)
        # the standard error of a Gaussian sample covariance: sqrt((S_ii S_jj + S_ij^2) / runs)
        se = np.sqrt((var[:, :, None] * var[:, None, :] + cov**2) / sim.runs)
        assert np.all(np.abs(empirical - cov) <= 4.5 * se)
        assert np.all(np.abs(error.mean(axis=0)) <= 4.5 * np.sqrt(var / sim.runs))  # unbiased


def test_the_default_simulate_figure_draws_every_players_estimates(tmp_path, capsys, monkeypatch):
    """Bug caught: the default `simulate` figure (strategies compressed to round-off, which keep no belief
    model) drew no estimates and did not say why.  Now it draws every player's rebuilt estimate, labelled
    as rebuilt, and says in words what that means."""
    kept = {}
    draw = plotting.figure_simulation  # the handler imports it when it runs

    def keep(sim, believed, out, labels=None, **kwargs):
        kept.update(believed=believed)
        return draw(sim, believed, out, labels, **kwargs)

    monkeypatch.setattr(plotting, "figure_simulation", keep)
    figures = _captured_figure(monkeypatch)
    code, out, err = _main(["simulate", "--example", "paper", "-k", 4, "--steps", 30, "--runs", 3, "--out",
                            tmp_path], capsys)
    assert code == 0, err
    assert set(kept["believed"]) == {"min", "max"} and all(b is not None and b.rebuilt
                                                           for b in kept["believed"].values())
    assert "beliefs of 'min', 'max' rebuilt" in out
    fig = figures["simulation_states"]
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert "minimiser's estimate ±1σ (rebuilt)" in labels and "maximiser's estimate ±1σ (rebuilt)" in labels
    note = " ".join(text.get_text() for text in fig.texts)
    assert "rebuilt estimates" in note and "Kalman predictor" in note
    assert (tmp_path / "simulation.json").exists()
    plotting.pyplot().close("all")


def test_a_player_without_beliefs_is_named_on_the_figure_with_the_reason(paper, tmp_path, capsys, monkeypatch):
    """Bug caught: a player whose estimates cannot be drawn left the figure silent.  Here the maximiser has
    no best response to the zero strategy (R2 = -1 is not negative enough), so nothing can be rebuilt:
    the command says so and the figure names the player and the reason; the minimiser's are drawn."""
    game = paper.replace(R2=[[-1.0]])
    saved = simulate(game, bg.zero_profile(game), steps=10, runs=3).save(tmp_path / "zero.json")
    figures = _captured_figure(monkeypatch)
    code, out, err = _main(["simulate", "--from", saved, "--steps", 20, "--runs", 3, "--out", tmp_path / "sim"],
                           capsys)
    assert code == 0, err
    assert "note: no estimates of 'max' drawn: it has no best response to rebuild them from" in out
    assert "R2 is not negative enough" in out
    fig = figures["simulation_states"]
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert any("minimiser's estimate" in label for label in labels)
    assert not any("maximiser's estimate" in label for label in labels)
    note = " ".join(text.get_text() for text in fig.texts)
    assert "no estimates of the maximiser drawn" in note and "R2 is not negative enough" in note
    assert (tmp_path / "sim" / "simulation.json").exists()
    plotting.pyplot().close("all")


def test_a_figure_given_no_beliefs_says_why_and_how_to_get_them(paper, tmp_path, monkeypatch):
    """Bug caught: figure_simulation given None for a player drew nothing for it and said nothing."""
    sim = simulate(paper, bg.zero_profile(paper), steps=10, runs=2)
    figures = _captured_figure(monkeypatch)
    plotting.figure_simulation(sim, {"min": None, "max": None}, tmp_path)
    note = " ".join(text.get_text() for text in figures["simulation_states"].texts)
    assert "no estimates of the minimiser drawn" in note and "player_beliefs" in note and "--full-order" in note
    plotting.pyplot().close("all")


# --- 3. one set of defaults ----------------------------------------------------------------------

def test_simulate_of_a_finite_game_runs_its_horizon_by_default(finite_file, tmp_path, capsys):
    """Bug caught: `simulate` refused its own default on a finite-horizon game ("a finite-horizon game is
    simulated over its 5 stages, not 1000"): --steps now defaults to the horizon, as Python's
    steps=None does; a --steps that is not the horizon is refused naming both, with nothing written."""
    code, out, err = _main(["simulate", finite_file, "-k", 1, "--runs", 3, "--out", tmp_path / "ok"], capsys)
    assert code == 0, err
    assert json.loads((tmp_path / "ok" / "simulation.json").read_text())["steps"] == HORIZON
    code, out, err = _main(["simulate", finite_file, "-k", 1, "--steps", 7, "--runs", 3, "--out", tmp_path / "bad"],
                           capsys)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert f"simulated over its {HORIZON} stages, not 7" in err
    assert not (tmp_path / "bad" / "simulation.json").exists()


def test_python_and_the_command_line_share_the_defaults_of_steps_and_runs(paper, capsys, monkeypatch):
    """Bug caught: `simulate` used 100 runs in Python and 200 on the command line.  Both read the module
    constants of beliefgames.simulation when they are used (here changed to 7 runs and 30 steps), and the
    command line's help says them; the documented values are 200 runs and 1000 steps."""
    assert (DEFAULT_RUNS, DEFAULT_STEPS) == (200, 1000)
    monkeypatch.setattr(simulation, "DEFAULT_RUNS", 7)
    monkeypatch.setattr(simulation, "DEFAULT_STEPS", 30)
    args = cli.build_parser().parse_args(["simulate", "--example", "paper", "--out", "x"])
    assert args.runs == 7 and args.steps is None  # None: the horizon of a finite game, else DEFAULT_STEPS
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "independent runs (default 7)" in text and "time steps (default 30;" in text
    sim = simulate(paper, bg.zero_profile(paper))
    assert (sim.runs, sim.steps) == (7, 30)


def test_simulate_without_k_runs_until_converged_like_run(tmp_path, capsys):
    """Bug caught: `simulate` without -k ran 6 rounds while `run`, `reduce` and best_response_dynamics(game)
    run until converged (DESIGN §12: the same word means the same in Python and on the command line)."""
    converged = bg.best_response_dynamics(bg.examples.paper_game())
    assert converged.status == "converged" and converged.rounds != 6
    code, out, err = _main(["simulate", "--example", "paper", "--steps", 20, "--runs", 2, "--out", tmp_path], capsys)
    assert code == 0, err
    assert json.loads((tmp_path / "simulation.json").read_text())["iterations"] == converged.rounds


def test_simulate_from_a_simulation_saved_in_python(paper, tmp_path, capsys):
    """Bug caught: `simulate --from` a simulation.json written by Simulation.save (no "iterations" key)
    ended in "TypeError: object of type 'int' has no len()" (its "steps" is a count, not a list of steps)."""
    saved = simulate(paper, bg.zero_profile(paper), steps=10, runs=2).save(tmp_path / "saved.json")
    assert bg.load_result(saved).rounds == 0
    code, out, err = _main(["simulate", "--from", saved, "--steps", 10, "--runs", 2, "--out", tmp_path / "again"],
                           capsys)
    assert code == 0, err
    assert json.loads((tmp_path / "again" / "simulation.json").read_text())["iterations"] == 0


# --- 4. the sampling time through python-control -------------------------------------------------

control = pytest.importorskip("control")


def test_a_strategy_keeps_its_sampling_time_through_python_control(paper):
    """Bug caught: strategy_from_statespace dropped the system's dt and to_statespace wrote dt=True, so a
    controller sampled at 0.05 s came back without its period (python-control then reads frequencies per
    sample, not per second)."""
    from beliefgames.interop import strategy_from_statespace

    s = bg.best_response(paper, "min", bg.LinearStrategy.zero("max", paper))
    sys = s.to_statespace(0.05)
    assert sys.dt == 0.05 and s.to_statespace().dt is True
    back = strategy_from_statespace(sys, player="min")
    assert back.sample_time == 0.05 and back.to_statespace().dt == 0.05
    assert back.to_statespace(0.2).dt == 0.2  # the one given wins
    unspecified = strategy_from_statespace(s.to_statespace(True))
    assert unspecified.sample_time is None and unspecified.to_statespace().dt is True
    z = np.exp(0.4j)
    assert np.allclose(back.to_statespace()(z), sys(z), rtol=1e-12)


def test_a_game_keeps_the_sampling_time_of_its_plant(spoofing):
    """Bug caught: game_from_statespace dropped the plant's dt, so the strategies of the game could not be
    given back at the plant's period; a mismatched period is an error in python-control."""
    from beliefgames.interop import game_from_statespace

    g = spoofing
    D = np.block([[np.zeros((g.p1, g.m1)), g.D12], [g.D21, np.zeros((g.p2, g.m2))]])
    plant = control.ss(g.A, np.hstack([g.B1, g.B2]), np.vstack([g.C1, g.C2]), D, 0.1)
    built = game_from_statespace(plant, g.m1, g.p1, W=g.W, V1=g.V1, V2=g.V2, Q=g.Q, R1=g.R1, R2=g.R2)
    assert built.sample_time == 0.1 and g.sample_time is None
    assert built.replace(R2=2 * g.R2).sample_time == 0.1 and pickle.loads(pickle.dumps(built)).sample_time == 0.1
    s = bg.best_response(built, "min", bg.LinearStrategy.zero("max", built))
    controller = s.to_statespace(built.sample_time)
    assert controller.dt == 0.1
    assert (plant[:g.p1, :g.m1] * controller).dt == 0.1  # connects with its plant
    with pytest.raises(ValueError, match="incompatible timebases"):
        plant[:g.p1, :g.m1] * s.to_statespace(0.2)
    unspecified = control.ss(plant.A, plant.B, plant.C, plant.D, True)
    assert game_from_statespace(unspecified, g.m1, g.p1, W=g.W, V1=g.V1, V2=g.V2, Q=g.Q, R1=g.R1,
                                R2=g.R2).sample_time is None


@pytest.mark.parametrize("dt, words", [(0, "continuous-time"), (None, "without a timebase (dt=None)")])
def test_systems_that_are_not_discrete_are_refused_by_name(paper, dt, words):
    """Bug caught: a system without a timebase (dt=None) was refused as "continuous-time"."""
    from beliefgames.interop import game_from_statespace, strategy_from_statespace

    with pytest.raises(bg.InvalidGameError, match=re.escape(words)):
        strategy_from_statespace(control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], dt))
    plant = control.ss(paper.A, np.hstack([paper.B1, paper.B2]), np.vstack([paper.C1, paper.C2]), np.zeros((2, 2)),
                       dt)
    with pytest.raises(bg.InvalidGameError, match=re.escape(words)):
        game_from_statespace(plant, 1, 1, W=paper.W, V1=paper.V1, V2=paper.V2, Q=paper.Q, R1=paper.R1, R2=paper.R2)


@pytest.mark.parametrize("dt", [0, False, -0.1, float("nan"), "0.1"])
def test_to_statespace_refuses_what_is_not_a_sampling_period(paper, dt):
    """Bug caught: to_statespace(0) silently made a continuous-time controller of a discrete strategy."""
    s = bg.best_response(paper, "min", bg.LinearStrategy.zero("max", paper))
    with pytest.raises(bg.InvalidGameError, match="sampling period"):
        s.to_statespace(dt)
    with pytest.raises(bg.InvalidGameError, match="sample_time"):
        bg.LinearStrategy(s.F, s.G, s.H, sample_time=dt)


def test_to_statespace_refuses_a_time_varying_strategy(paper):
    """Bug caught: a finite horizon's strategy reached python-control as 3-D arrays ("state-space matrix A
    must be 2-dimensional")."""
    g = paper.replace(horizon=3)
    s = bg.best_response(g, "min", bg.LinearStrategy.zero("max", g))
    with pytest.raises(bg.InvalidGameError, match="time-varying strategy"):
        s.to_statespace(0.1)
