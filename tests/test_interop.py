"""python-control bridge (part of the test extra; skipped only where python-control is absent)."""

import numpy as np
import pytest

import beliefgames as bg

control = pytest.importorskip("control")
from beliefgames.interop import game_from_statespace, strategy_from_statespace  # noqa: E402


def test_first_iteration_matches_dlqe_and_dlqr(pursuit):
    br = bg.best_response(pursuit, "min", bg.LinearStrategy.zero("max", pursuit))
    L, P, _ = control.dlqe(pursuit.A, np.eye(4), pursuit.C1, pursuit.W, pursuit.V1)
    G, S, _ = control.dlqr(pursuit.A, pursuit.B1, pursuit.Q, pursuit.R1)
    assert np.allclose(br.model.L, L, rtol=1e-8, atol=1e-12)  # predictor form on both sides
    assert np.allclose(br.model.Sigma, P, rtol=1e-8)
    assert np.allclose(br.model.K, -G, rtol=1e-8, atol=1e-12)  # python-control: u = -G x
    assert np.allclose(br.model.P, S, rtol=1e-8)


def test_strategy_round_trip(paper_run):
    s = paper_run.iterations[1].strategy_max
    sys = s.to_statespace()
    assert sys.isdtime() and sys.nstates == s.order
    back = strategy_from_statespace(sys, player="max")
    assert np.array_equal(back.F, s.F) and np.array_equal(back.G, s.G) and np.array_equal(back.H, s.H)
    z = np.exp(0.7j)
    ours = s.H @ np.linalg.solve(z * np.eye(s.order) - s.F, s.G)
    assert np.allclose(sys(z), ours, rtol=1e-10)


def test_filter_form_strategy_round_trip_keeps_the_feedthrough(paper):
    """A filter-form best response has D = J in python-control; dropping it would lose the newest
    measurement's term (its frequency response would differ)."""
    s = bg.best_response(paper, "min", bg.LinearStrategy.zero("max", paper), information="filter")
    assert s.feedthrough
    sys = s.to_statespace()
    assert np.array_equal(np.asarray(sys.D), s.J)
    back = strategy_from_statespace(sys, player="min")
    assert np.array_equal(back.J, s.J)
    z = np.exp(0.3j)
    assert np.allclose(sys(z), s.H @ np.linalg.solve(z * np.eye(s.order) - s.F, s.G) + s.J, rtol=1e-10)


def test_game_from_statespace_reproduces_the_spoofing_game(spoofing):
    g = spoofing
    D = np.block([[np.zeros((g.p1, g.m1)), g.D12], [g.D21, np.zeros((g.p2, g.m2))]])
    plant = control.ss(g.A, np.hstack([g.B1, g.B2]), np.vstack([g.C1, g.C2]), D, 0.1)
    built = game_from_statespace(plant, g.m1, g.p1, W=g.W, V1=g.V1, V2=g.V2, Q=g.Q, R1=g.R1, R2=g.R2)
    a = bg.best_response_dynamics(built, 3)
    b = bg.best_response_dynamics(g, 3)
    assert [it.cost_max for it in a.iterations] == pytest.approx([it.cost_max for it in b.iterations], rel=1e-12)


def test_bad_statespace_inputs(paper):
    with pytest.raises(bg.InvalidGameError, match="discrete-time"):
        strategy_from_statespace(control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]]))
    plant = control.ss(paper.A, np.hstack([paper.B1, paper.B2]), np.vstack([paper.C1, paper.C2]),
                       [[1.0, 0], [0, 0]], True)
    with pytest.raises(bg.InvalidGameError, match="D11 = 0"):
        game_from_statespace(plant, 1, 1, W=paper.W, V1=paper.V1, V2=paper.V2, Q=paper.Q, R1=paper.R1, R2=paper.R2)
