import numpy as np
import pytest

import models
from solver.rfa import default_lag_roots, fit_roger, roger_basis


def test_recovers_exact_roger_function():
    rng = np.random.default_rng(1)
    roots = np.array([0.1, 0.5, 1.2])
    coeffs = rng.normal(size=(6, 2, 2))
    k = np.linspace(0, 2, 15)
    q = np.einsum("kp,pij->kij", roger_basis(k, roots), coeffs)
    rfa = fit_roger(k, q, roots, ref_chord_m=1.0)
    np.testing.assert_allclose(rfa.coeffs, coeffs, atol=1e-8)
    assert rfa.max_error < 1e-10


def test_any_number_of_lags_and_error_report():
    m = models.build("airfoil")
    errs = []
    for n in (0, 1, 2, 4, 6):
        rfa = fit_roger(m.gaf.k, m.gaf.q[0], default_lag_roots(m.gaf.k, n), 0.254)
        assert rfa.coeffs.shape == (n + 3, 3, 3)
        errs.append(rfa.max_error)
    assert errs[-1] < errs[0] and errs[-1] < 5e-3      # more lags fit better; 6 lags well under 1 %


def test_default_roots_beat_quadratic_spacing_on_theodorsen():
    m = models.build("airfoil")
    k = m.gaf.k
    tiffany = 1.7 * k.max() * (np.arange(1, 5) / 5.0) ** 2
    e_ours = fit_roger(k, m.gaf.q[0], default_lag_roots(k, 4), 0.254).max_error
    e_tiff = fit_roger(k, m.gaf.q[0], tiffany, 0.254).max_error
    assert e_ours < 0.3 * e_tiff


def test_bad_input():
    k = np.linspace(0, 1, 5)
    q = np.zeros((5, 2, 2), complex)
    with pytest.raises(ValueError, match="fewer than the 7 RFA unknowns"):
        fit_roger(k[:3], q[:3], [0.1, 0.2, 0.3, 0.4], 1.0)
    with pytest.raises(ValueError, match="empty"):
        fit_roger([], np.zeros((0, 2, 2)), [0.1], 1.0)
    with pytest.raises(ValueError, match="finite"):
        fit_roger(k, np.full((5, 2, 2), np.nan), [0.1], 1.0)
    with pytest.raises(ValueError, match="lag_roots"):
        fit_roger(k, q, [-0.1], 1.0)
    with pytest.raises(ValueError, match="ref_chord_m"):
        fit_roger(k, q, [0.1], 0.0)


def test_optimised_roots_recover_an_exact_roger_function():
    from solver.rfa import optimise_lag_roots
    rng = np.random.default_rng(3)
    roots = np.array([0.08, 0.4, 1.5])
    coeffs = rng.normal(size=(6, 3, 3))
    k = np.array([0.0, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0, 1.4, 2.0, 3.0])
    q = np.einsum("kp,pij->kij", roger_basis(k, roots), coeffs)
    found = optimise_lag_roots(k, q, 3)
    assert fit_roger(k, q, default_lag_roots(k, 3), 1.0).max_error > 1e-3    # the geometric start is off
    np.testing.assert_allclose(found, roots, rtol=1e-5)
    assert fit_roger(k, q, found, 1.0, weights="per-k").max_error < 1e-7
    assert np.all(np.diff(np.log(optimise_lag_roots(k, q, 3, min_ratio=5.0))) >= np.log(5.0) - 1e-12)
    with pytest.raises(ValueError, match="min_ratio"):
        optimise_lag_roots(k, q, 3, min_ratio=1.0)
    with pytest.raises(ValueError, match="weights"):
        fit_roger(k, q, roots, 1.0, weights="uniform")
