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
