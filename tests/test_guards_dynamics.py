"""Guards of the dynamics' stopping rule on a general-sum game and of Table I's pooling (issue 22, items 5
and 7), against the independent N-player reference (tests/reference/nplayer.py: Riccati difference
iterations, no library code) and spectra computed here."""

from __future__ import annotations

import numpy as np
import pytest
from reference.nplayer import (general_sum_game, reference_best_response, reference_costs, reference_dynamics,
                               reference_of, zero_strategy)

import beliefgames as bg
from beliefgames.paper.experiments import SPECTRA, THRESHOLDS, SweepSettings, instance_game, run_chunk

# -- 5. rtol is relative to the largest |cost| of the round ------------------------------------------

#: Player a's weights are multiplied by this: its costs are about 230 times b's (same best responses).
_HEAVY = 100.0


def _lopsided():
    """The reference's general-sum game with player a's cost scaled up: (A, W, players) and the Game."""
    A, W, players = general_sum_game()
    players = {k: dict(p) for k, p in players.items()}
    players["a"]["Q"] = _HEAVY * players["a"]["Q"]
    players["a"]["R"] = {j: _HEAVY * M for j, M in players["a"]["R"].items()}
    specs = {k: bg.PlayerSpec(B=p["B"], C=p["C"], V=p["V"], Q=p["Q"], R=p["R"], D=p.get("D", {}))
             for k, p in players.items()}
    return A, W, players, bg.Game(A=A, W=W, players=specs)


def _stopping_round(rounds, rtol, scale_of):
    """The first round whose certificate (every step's improvement and the epsilon of the profile after
    the round) is at most ``rtol * scale_of(|costs| of the round)``, from the reference's dynamics."""
    A, W, players, _ = _lopsided()
    steps = reference_dynamics(A, W, players, rounds)
    n = A.shape[0]
    before = reference_costs(A, W, players, {j: zero_strategy(players[j], n) for j in players})
    profile = {}
    for k in range(1, rounds + 1):
        these = [s for s in steps if s["k"] == k]
        improvements = []
        for s in these:
            improvements.append(before[s["player"]] - s["value"])
            before = s["costs"]
            profile[s["player"]] = s["strategy"]
        epsilon = max(before[i] - reference_best_response(A, W, players, i, {j: profile[j] for j in players if j != i})
                      ["value"] for i in players)
        scale = scale_of([abs(c) for s in these for c in s["costs"].values()])
        if max(improvements + [epsilon]) <= rtol * scale:
            return k, epsilon
    return None, None


def test_rtol_is_relative_to_the_largest_cost_of_a_general_sum_round():
    """Behaviour 5 (mutant ``scale-smallest-cost``): ``rtol`` (and the round-off stop) are relative to the
    *largest* |cost| of the round.  On a general-sum game whose two players' costs differ ~230-fold, the
    run with rtol=1e-7 stops at the round the reference dynamics say (round 4; relative to the smallest
    |cost| it would be round 5), converged by its tolerance, with the reference's NashConv epsilon."""
    rtol = 1e-7
    expected, epsilon = _stopping_round(6, rtol, max)
    smallest, _ = _stopping_round(6, rtol, min)
    assert expected == 4 and smallest == 5  # the two scales give different answers on this game
    _, _, _, g = _lopsided()
    result = bg.best_response_dynamics(g, None, rtol=rtol)
    assert (result.rounds, result.status, result.stopped_by) == (expected, "converged", "tol")
    assert result.nash_conv.epsilon == pytest.approx(epsilon, rel=1e-3)


# -- 7. Table I pools every iteration ----------------------------------------------------------------

def _gramian_factor(A, B, steps=80):
    """S with S S' = sum_k A^k B B' A'^k, by squared Smith doubling with QR compression (square-root
    form, so small eigenvalues keep their relative accuracy): S <- R' of qr([S, A^(2^j) S]')."""
    S, Ak = B.copy(), A.copy()
    for _ in range(steps):
        S = np.linalg.qr(np.hstack([S, Ak @ S]).T, mode="r").T
        Ak = Ak @ Ak
        if np.max(np.abs(Ak)) < 1e-300:
            break
    return S


def _spectra(Ab, Bb, Cb):
    """(Wc eigenvalues, Wo eigenvalues, Hankel singular values) of one model."""
    Sc, So = _gramian_factor(Ab, Bb), _gramian_factor(Ab.T, Cb.T)
    return (np.linalg.svd(Sc, compute_uv=False) ** 2, np.linalg.svd(So, compute_uv=False) ** 2,
            np.linalg.svd(So.T @ Sc, compute_uv=False))


def _models(game, iterations):
    """The belief models (Abar, Bbar, Cbar) each player faced in each iteration of the paper's dynamics
    (the minimiser answers the maximiser's previous strategy), from the reference."""
    from reference.nplayer import responder_system

    A, W, players = reference_of(game)
    steps = reference_dynamics(A, W, players, iterations)
    strategy = {j: zero_strategy(players[j], A.shape[0]) for j in players}
    out = []
    for s in steps:
        other = "max" if s["player"] == "min" else "min"
        Ab, Bb, Cb, *_ = responder_system(A, W, players, s["player"], {other: strategy[other]})
        out.append((s["k"], s["player"], Ab, Bb, Cb))
        strategy[s["player"]] = s["strategy"]
    return out


def test_table1_records_pool_every_iteration():
    """Behaviour 7 (mutant ``table1-last-iteration``): a sweep record's Table I counts add up over all K
    iterations (the paper pools them).  For every game of a small sweep the models of each iteration are
    rebuilt by the reference dynamics, their Gramian eigenvalues and Hankel singular values computed here,
    and counted: the record's totals are the sums over the K iterations (not the last iteration's), and
    its counts below 1e-5 and 1e-10 agree (a value within 1 % of a threshold may fall either way)."""
    settings = SweepSettings(instances=3, iterations=3, n=2, chunk_size=3, seed=0)
    which = {"wc": 0, "wo": 1, "hsv": 2}
    for index, record in run_chunk(settings.to_dict(), 0, settings.instances):
        assert record["status"] == "completed" and record["spectra_missing"] == 0, record.get("reason")
        game = instance_game(settings, index, r2=-record["r2"])
        models = _models(game, settings.iterations)
        assert len(models) == 2 * settings.iterations
        for name, player, kind in SPECTRA:
            values = np.concatenate([_spectra(Ab, Bb, Cb)[which[kind]] for _, p, Ab, Bb, Cb in models if p == player])
            counts = record["spectra"][name]
            last = sum(Ab.shape[0] for k, p, Ab, _, _ in models if p == player and k == settings.iterations)
            assert counts["unreliable_systems"] == 0
            assert counts["total"] == values.size > last, (index, name)
            for t in THRESHOLDS:
                surely, maybe = int(np.sum(values <= 0.99 * t)), int(np.sum(values <= 1.01 * t))
                assert surely <= counts[f"below_{t:g}"] <= maybe, (index, name, t, counts, values)
