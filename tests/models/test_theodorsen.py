import numpy as np
import pytest

from models.theodorsen import (jones_roger_coefficients, section_aero_matrices, t_functions,
                               theodorsen_function, theodorsen_gaf)
from solver.rfa import roger_basis

B, A, C = 0.127, -0.5, 0.5


def test_theodorsen_function_known_values():
    ck = theodorsen_function([0.0, 0.1, 0.5, 1.0, 100.0])
    assert ck[0] == 1.0
    # tabulated values (e.g. Bisplinghoff, Ashley & Halfman, Table 5-1)
    assert ck[1] == pytest.approx(0.8319 - 0.1723j, abs=2e-4)
    assert ck[2] == pytest.approx(0.5979 - 0.1507j, abs=2e-4)
    assert ck[3] == pytest.approx(0.5394 - 0.1003j, abs=2e-4)
    assert ck[4].real == pytest.approx(0.5, abs=1e-3)


def test_steady_lift_and_flap_effectiveness_match_thin_airfoil_theory():
    q0 = theodorsen_gaf([0.0], B, A, C)[0]
    # downward force per q per rad of pitch = −2π c
    assert q0[0, 1] == pytest.approx(-2 * np.pi * 2 * B)
    # quarter-chord elastic axis: no steady pitching moment from α
    assert q0[1, 1] == pytest.approx(0.0, abs=1e-14)
    # C_Lδ = 2(π − θ_h) + 2 sin θ_h, with cos θ_h = 1 − 2 x_h/c, x_h = 0.75 c
    th = np.arccos(1 - 2 * 0.75)
    assert -q0[0, 2] / (2 * B) == pytest.approx(2 * (np.pi - th) + 2 * np.sin(th), rel=1e-12)


def test_noncirculatory_mass_is_symmetric():
    m = section_aero_matrices(B, A, C)
    np.testing.assert_allclose(m.m_nc, m.m_nc.T, atol=1e-15)
    t = t_functions(C, A)
    assert t[6] == t[2]


def test_jones_form_is_the_theodorsen_forces_with_jones_c():
    # the Roger coefficients of jones_roger_coefficients are exact for C_J(k) = 1 − Σ A_n ik/(ik + β_n)
    k = np.linspace(0, 3, 61)
    roots, co = jones_roger_coefficients(B, A, C)
    qj = np.einsum("kp,pij->kij", roger_basis(k, roots), co)
    s = 1j * k[:, None, None]
    cj = 1 - 0.165 * s / (s + 0.0455) - 0.335 * s / (s + 0.3)
    m = section_aero_matrices(B, A, C)
    ref = -2 * (m.m_nc * s * s + B * m.b_nc * s + B * B * m.k_nc) + cj * (m.x_circ + m.y_circ * s)
    np.testing.assert_allclose(qj, ref, atol=1e-12)
    # and Jones's C_J is within 0.015 of Theodorsen's C over the table (a known property of it)
    assert np.abs(cj[:, 0, 0] - theodorsen_function(k)).max() < 0.015


def test_bad_input():
    with pytest.raises(ValueError, match="hinge"):
        t_functions(1.2, A)
    with pytest.raises(ValueError, match="empty"):
        theodorsen_gaf([], B, A, C)
