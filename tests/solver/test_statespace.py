import numpy as np
import pytest
from scipy.linalg import eigh

import models
from solver.statespace import assemble_state_space
from solver.study import prepare_rfa

from .helpers import oscillator


def test_zero_speed_gives_structural_modes_in_still_air():
    m = models.build("airfoil")
    rfa = prepare_rfa(m)
    ss = assemble_state_space(m, rfa, 0.0, 0.0)     # vacuum, at rest
    lam = np.linalg.eigvals(ss.matrix())
    osc = np.sort(np.abs(lam[np.abs(lam.imag) > 1]))
    w = np.sqrt(eigh(m.gk_nominal, m.gm, eigvals_only=True))
    # damped structural modes: |λ| = ω_n of the undamped system
    for wn in w:
        assert np.min(np.abs(osc - wn)) / wn < 0.02


def test_matrix_is_affine_in_ratios():
    m = models.build("airfoil")
    ss = assemble_state_space(m, prepare_rfa(m), 1.225, 10.0)
    a0, a1, ah = ss.matrix([0.0]), ss.matrix([1.0]), ss.matrix([0.3])
    np.testing.assert_allclose(ah, a0 + 0.3 * (a1 - a0), atol=1e-12)
    np.testing.assert_array_equal(ss.a_free, a0)


def test_oscillator_closed_form():
    m = oscillator(mass=2.0, k_hinge=50.0, c=0.4)
    ss = assemble_state_space(m, prepare_rfa(m, n_lags=1), 1.0, 3.0)   # zero aerodynamics
    lam = np.linalg.eigvals(ss.matrix())
    expected = np.roots([2.0, 0.4, 50.0])
    for e in expected:
        assert np.min(np.abs(lam - e)) < 1e-10


@pytest.mark.parametrize("rho, v, match", [(-1.0, 10.0, "density"), (1.0, -5.0, "speed"),
                                            (np.nan, 1.0, "density"), (1.0, np.inf, "speed")])
def test_bad_flight_condition(rho, v, match):
    m = models.build("airfoil")
    with pytest.raises(ValueError, match=match):
        assemble_state_space(m, prepare_rfa(m), rho, v)
