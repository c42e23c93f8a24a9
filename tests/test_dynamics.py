"""Best-response dynamics: orders, brackets, stopping, failures, and invariants on random games."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beliefgames as bg


def test_orders_grow_as_in_the_paper(paper_run):
    n = paper_run.game.n
    for it in paper_run.iterations:
        assert it.order_min == (2 * it.k - 1) * n
        assert it.order_max == 2 * it.k * n
        assert it.strategy_min.order == it.order_min and it.strategy_max.order == it.order_max


def test_gap_is_exploitability_of_the_answered_pair(paper, paper_run):
    """gap[k] = exploitability(s_min_k, s_max_{k-1}) recomputed from scratch."""
    previous = bg.LinearStrategy.zero("max", paper)
    for it in paper_run.iterations[:4]:
        ex = bg.exploitability(paper, it.strategy_min, previous)
        assert ex.total == pytest.approx(it.gap, rel=1e-8, abs=1e-13)
        assert ex.upper == pytest.approx(it.cost_max, rel=1e-12)
        assert ex.lower == pytest.approx(it.cost_min, rel=1e-12)
        assert ex.min_improvement == pytest.approx(0.0, abs=1e-12)  # s_min_k is already a best response
        assert ex.max_improvement == pytest.approx(it.gap, rel=1e-8)
        previous = it.strategy_max


def test_value_bracket_contains_every_iteration(paper_run):
    low, high = paper_run.value_bracket
    assert low == max(it.cost_min for it in paper_run.iterations)
    assert high == min(it.cost_max for it in paper_run.iterations)
    assert 0 <= high - low < 5e-6
    gaps = [it.gap for it in paper_run.iterations]
    assert all(b < a for a, b in zip(gaps, gaps[1:], strict=False))  # this example contracts monotonically


def test_first_max_brackets_the_same_value(paper, paper_run):
    other = bg.best_response_dynamics(paper, iterations=12, first="max")
    assert other.iterations[0].order_max == paper.n and other.iterations[0].order_min == 2 * paper.n
    low, high = other.value_bracket
    low0, high0 = paper_run.value_bracket
    assert max(low, low0) <= min(high, high0) + 1e-12  # both intervals contain the value
    ex = bg.exploitability(paper, bg.LinearStrategy.zero("min", paper), other.iterations[0].strategy_max)
    assert ex.total == pytest.approx(other.iterations[0].gap, rel=1e-9)


def test_tol_stops_early(pursuit):
    result = bg.best_response_dynamics(pursuit, iterations=20, tol=1e-6)
    assert result.status == "converged"
    assert result.last.gap <= 1e-6 and all(it.gap > 1e-6 for it in result.iterations[:-1])
    assert len(result.iterations) == 6


def test_until_converged_and_not_converged(pursuit):
    """iterations=None runs until tol is met (the same rounds as a long run); a tolerance the rounds
    cannot meet ends as not_converged, and without tol the status stays completed."""
    until = bg.best_response_dynamics(pursuit, iterations=None, tol=1e-6)
    assert until.status == "converged" and len(until.iterations) == 6
    long = bg.best_response_dynamics(pursuit, iterations=6)
    assert [it.gap for it in until.iterations] == pytest.approx([it.gap for it in long.iterations], rel=1e-12)
    assert until.last.gap <= 1e-6 < until.iterations[-2].gap
    short = bg.best_response_dynamics(pursuit, iterations=2, tol=1e-6)
    assert short.status == "not_converged" and len(short.iterations) == 2 and short.last.gap > 1e-6
    assert bg.best_response_dynamics(pursuit, iterations=2).status == "completed"
    # the default is until converged to a relative 1e-9, as `beliefgames run` without -k (DESIGN §12)
    default = bg.best_response_dynamics(pursuit)
    assert default.rtol == 1e-9 and default.tol is None and default.status == "converged"
    scale = max(abs(default.last.cost_min), abs(default.last.cost_max))
    assert default.last.gap <= 1e-9 * scale < default.iterations[-2].gap


def test_failure_keeps_finished_iterations(paper):
    """R2 = -5 is bounded for two iterations; the maximiser's third best response is not."""
    g = paper.replace(R2=[[-5.0]])
    result = bg.best_response_dynamics(g, iterations=5, throw=False)
    assert result.status == "failed" and len(result.iterations) == 2
    assert isinstance(result.failure, bg.UnboundedGameError)
    assert result.failure.iteration == 3 and result.failure.player == "max"
    data = result.to_dict()
    assert data["failure"]["iteration"] == 3 and len(data["iterations"]) == 2
    with pytest.raises(bg.UnboundedGameError) as info:
        bg.best_response_dynamics(g, iterations=5)
    assert len(info.value.result.iterations) == 2


@pytest.mark.parametrize("bad", [{"iterations": 0}, {"first": "both"}, {"tol": -1.0}, {"iterations": 1.5}])
def test_bad_arguments(paper, bad):
    kwargs = {"iterations": 2, **bad}
    with pytest.raises(bg.InvalidGameError):
        bg.best_response_dynamics(paper, **kwargs)


def test_result_to_dict_layout(paper_run):
    data = paper_run.to_dict()
    assert set(data) >= {"game", "iterations", "value_bracket"}
    assert set(data["iterations"][0]) >= {"k", "order_min", "order_max", "cost_min", "cost_max", "gap", "seconds"}
    assert data["value_bracket"] == list(paper_run.value_bracket)


def _check_invariants(g, iterations):
    result = bg.best_response_dynamics(g, iterations=iterations, throw=False)
    for it in result.iterations:
        scale = max(1.0, abs(it.cost_max))
        assert it.gap >= -1e-9 * scale
        assert it.cost_min <= it.cost_max + 1e-9 * scale
    if result.iterations:
        low, high = result.value_bracket
        assert low <= high + 1e-9 * max(1.0, abs(high))
    return result


def test_invariants_on_random_games():
    """Gap >= 0 and cost_min <= cost_max on random games of every small shape; the invariants must
    really be checked (on at least two iterations, all that ran) on most of the drawn games, not skipped because a
    game failed at k = 1."""
    iterations_checked = []

    @settings(max_examples=25, deadline=None, database=None)
    @given(seed=st.integers(0, 10_000), n=st.integers(1, 3), m1=st.integers(1, 2), m2=st.integers(1, 2),
           p1=st.integers(1, 2), p2=st.integers(1, 2))
    def check(seed, n, m1, m2, p1, p2):
        g = bg.examples.random_game(seed=seed, n=n, m1=m1, m2=m2, p1=p1, p2=p2)
        result = _check_invariants(g, iterations=4)
        iterations_checked.append(len(result.iterations) if result.status in ("completed", "converged") else 0)

    check()
    assert len(iterations_checked) >= 25
    assert sum(k >= 2 for k in iterations_checked) >= 20, iterations_checked


def test_random_games_mostly_succeed():
    """The automatic R2 (3x the H-infinity threshold) keeps most random games bounded."""
    statuses = [_check_invariants(bg.examples.random_game(seed=s, n=2), 6).status for s in range(30)]
    assert statuses.count("completed") + statuses.count("converged") >= 25  # converged: gap at round-off


def test_best_response_values_bound_random_perturbations():
    """Both halves of optimality, on perturbed strategies of every matrix (F, G, H):
    cost_min[k] <= J(pi, s_max_{k-1}) for perturbed pi, and J(s_min_k, mu) <= cost_max[k] for
    perturbed mu.  A best response that is not optimal (a wrong gain, a swapped answer) breaks one;
    each half must be checked on at least 15 stable perturbations."""
    rng = np.random.default_rng(5)
    g = bg.examples.random_game(seed=11, n=3, m1=2, m2=1, p1=2, p2=1)
    first, second = bg.best_response_dynamics(g, iterations=2).iterations

    def perturbed(s, scale=1e-3):
        return bg.LinearStrategy(*(M + scale * rng.standard_normal(M.shape) for M in (s.F, s.G, s.H)),
                                 player=s.player)

    checked = {"min": 0, "max": 0}
    for _ in range(20):
        e = bg.evaluate(g, perturbed(second.strategy_min), first.strategy_max)  # the pair cost_min[2] answered
        if e.stable:
            assert e.cost >= second.cost_min - 1e-10 * abs(second.cost_min)
            checked["min"] += 1
        e = bg.evaluate(g, second.strategy_min, perturbed(second.strategy_max))
        if e.stable:
            assert e.cost <= second.cost_max + 1e-10 * abs(second.cost_max)
            checked["max"] += 1
    assert min(checked.values()) >= 15, checked
