"""Gramians, Hankel singular values and Cholesky estimates, each against a second method."""

import numpy as np
import pytest
import scipy.linalg as sla

import beliefgames as bg
from beliefgames import analysis as an


@pytest.fixture(scope="module")
def models(paper_run):
    """Belief models (Abar, Bbar, Cbar) of both players at k = 1, 4, 8."""
    return [s.model for k in (0, 3, 7) for s in (paper_run.iterations[k].strategy_min,
                                                  paper_run.iterations[k].strategy_max)]


def test_gramian_factors_solve_their_lyapunov_equations(models):
    for m in models:
        s = an.spectra(m.A, m.B, m.C)
        Wc, Wo = s.Sc @ s.Sc.T, s.So @ s.So.T
        assert np.linalg.norm(m.A @ Wc @ m.A.T + m.B @ m.B.T - Wc) <= 1e-13 * np.linalg.norm(Wc)
        assert np.linalg.norm(m.A.T @ Wo @ m.A + m.C.T @ m.C - Wo) <= 1e-13 * np.linalg.norm(Wo)
        assert np.allclose(Wc, sla.solve_discrete_lyapunov(m.A, m.B @ m.B.T), rtol=1e-9, atol=1e-12)
        assert np.all(np.diff(s.wc_eigs) <= 0) and np.all(np.diff(s.hsv) <= 0)


def test_square_root_hsv_agree_with_naive_above_its_floor(models):
    for m in models:
        s = an.spectra(m.A, m.B, m.C)
        Wc, Wo = s.Sc @ s.Sc.T, s.So @ s.So.T
        naive = np.sort(np.sqrt(np.abs(np.linalg.eigvals(Wc @ Wo))))[::-1]
        resolved = s.hsv > 1e-6 * s.hsv[0]  # the naive method floors near 1e-8 of the largest
        assert np.allclose(s.hsv[resolved], naive[resolved], rtol=1e-6)


def test_square_root_method_resolves_tiny_hsv():
    """A symmetric system (A = A', C = B') has Wo = Wc, so its HSV are the eigenvalues of Wc:
    two different factor computations must agree far below the naive method's 1e-8 floor."""
    a = np.linspace(0.05, 0.6, 12)
    A, B = np.diag(a), np.ones((12, 1))
    s = an.spectra(A, B, B.T)
    assert s.hsv[-1] < 1e-18 * s.hsv[0]  # decays by 19 orders of magnitude
    assert np.allclose(s.hsv, s.wc_eigs, rtol=1e-5)  # svd(So'Sc) vs svd(Sc)^2, all 12
    Wc = s.Sc @ s.Sc.T
    naive = np.sort(np.sqrt(np.abs(np.linalg.eigvals(Wc @ Wc))))[::-1]
    assert naive[-1] > 1e-9 * naive[0]  # the naive method floors near 1e-8 and cannot see them
    assert np.sum(s.hsv < 1e-9 * s.hsv[0]) >= 4


def test_cholesky_delta_equals_ldl_diagonal(models):
    for m in models:
        lam = np.linalg.eigvals(m.A)
        L, delta, order = an.cauchy_ldl(lam)
        C = an.cauchy_matrix(lam)[np.ix_(order, order)]
        assert np.allclose(L @ np.diag(delta) @ L.conj().T, C, rtol=0, atol=1e-12 * np.abs(C).max())
        assert np.allclose(np.diag(L), 1.0) and np.all(np.abs(L) <= 1 + 1e-12)
        assert np.allclose(np.triu(L, 1), 0.0)
        formula = an._delta_by_formula(lam, order)
        assert np.allclose(formula, delta, rtol=1e-10, atol=1e-14 * delta[0])
        # greedy ordering: the chosen pivot is the largest candidate at every step
        d2, o2 = an.cholesky_estimates(lam)
        assert np.array_equal(o2, order) and np.all(np.diff(delta) <= 1e-15 * delta[0])


def test_generator_elimination_keeps_tiny_pivots():
    """Plain elimination on the explicit Cauchy matrix loses delta below ~1e-8 delta_1;
    the generator form keeps them to relative accuracy (checked by the product formula)."""
    lam = np.linspace(0.1, 0.5, 30)
    L, delta, order = an.cauchy_ldl(lam)
    assert delta[-1] < 1e-30 * delta[0]
    formula = an._delta_by_formula(lam.astype(complex), order)
    assert np.allclose(delta, formula, rtol=1e-8)


def test_bilinear_transform_preserves_the_gramian(models):
    for m in models:
        Ac, Bc = an.bilinear_transform(m.A, m.B)
        Wc_cont = sla.solve_continuous_lyapunov(Ac, -Bc @ Bc.T)
        Wc = sla.solve_discrete_lyapunov(m.A, m.B @ m.B.T)
        assert np.allclose(Wc_cont, Wc, rtol=1e-9, atol=1e-12 * np.abs(Wc).max())
        assert np.all(np.real(np.linalg.eigvals(Ac)) < 0)


def test_printed_transform_does_not_preserve_the_gramian(paper_run):
    """The paper prints Ac = (I + A)(A - I), Bc = sqrt(2)(A + I)B: both lack an inverse."""
    m = paper_run.iterations[0].strategy_min.model
    I = np.eye(m.A.shape[0])
    Ac, Bc = (I + m.A) @ (m.A - I), np.sqrt(2) * (m.A + I) @ m.B
    printed = sla.solve_continuous_lyapunov(Ac, -Bc @ Bc.T)
    Wc = sla.solve_discrete_lyapunov(m.A, m.B @ m.B.T)
    assert np.linalg.norm(printed - Wc) > 0.1 * np.linalg.norm(Wc)


def test_theorem1_on_the_paper_example(models):
    for m in models:
        c = an.cholesky_analysis(m.A, m.B)
        assert c.reconstruction_error < 1e-10  # the full sum is the Gramian
        assert c.holds
        assert np.all(c.errors <= c.bounds + c.roundoff)
        assert np.all(c.looseness >= 1)


def test_analyse_dynamics_layout(paper_run):
    out = an.analyse_dynamics(bg.best_response_dynamics(paper_run.game, iterations=2))
    d = out[1]["max"].to_dict()
    for key in ("wc_eigs", "wo_eigs", "hsv", "cholesky_ratios", "eig_ratios", "floor"):
        assert key in d
    assert len(d["hsv"]) == out[1]["max"].order == 8
    assert d["eig_ratios"][0] == 1.0 and d["cholesky_ratios"][0] == 1.0


def test_unstable_belief_models_are_reported_not_raised(pursuit):
    """The pursuer's belief model contains the evader's closed loop with u1 = 0, which never holds the
    double integrator (rho = 1 at k = 1, unstable later); the evader's model is stable."""
    result = bg.best_response_dynamics(pursuit, iterations=2)
    out = an.analyse_dynamics(result)
    first = out[0]["min"].to_dict()
    assert first["stable"] is False and "not Schur stable" in first["reason"] and first["hsv"] is None
    assert all(not it["min"].to_dict()["stable"] for it in out)
    later = out[1]["max"].to_dict()
    assert later["stable"] is True and len(later["hsv"]) == later["order"]


def test_gramians_of_a_slowly_decaying_stable_system():
    """rho = 0.9999: too close to 1 for the squaring certificate, stable by its eigenvalues;
    the Gramian still exists and the factor must be computed, not refused."""
    theta = 0.05
    rot = 0.9999 * np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    A = np.kron(np.eye(2), rot) + np.diag([0.0, 0.5, 0.0], 1)
    B = np.ones((4, 1))
    assert bg.linalg.batched_radius_bound(A[None])[0] >= 1 and bg.linalg.is_schur_stable(A)
    s = an.spectra(A, B, B.T)
    Wc = s.Sc @ s.Sc.T
    assert np.linalg.norm(A @ Wc @ A.T + B @ B.T - Wc) <= 1e-10 * np.linalg.norm(Wc)
