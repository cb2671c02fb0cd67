import numpy as np
import pytest
from scipy.linalg import eigh

import models
from models.airfoil import ZAERO_K, build_airfoil


def test_conner_coupled_frequencies_match_tang_table():
    m = models.build("airfoil-conner")
    f = np.sqrt(eigh(m.gk_nominal, m.gm, eigvals_only=True)) / (2 * np.pi)
    np.testing.assert_allclose(f, [4.455, 9.218, 19.442], rtol=0.01)


def test_conner_damping_gives_the_modal_ratios():
    m = models.build("airfoil-conner")
    w2, phi = eigh(m.gk_nominal, m.gm)
    cm = phi.T @ m.gc @ phi
    np.testing.assert_allclose(np.diag(cm) / (2 * np.sqrt(w2)), [0.0113, 0.01626, 0.0115], rtol=1e-10)


def test_parameter_sets_differ_as_documented():
    th, co = build_airfoil("thesis"), build_airfoil("conner")
    assert th.gm[0, 0] == 3.293 and co.gm[0, 0] == 3.393
    assert build_airfoil("thesis", m_hh=3.393).gm[0, 0] == 3.393


def test_zaero_k_table():
    assert ZAERO_K[0] == 0 and ZAERO_K[-1] == 3.0 and len(ZAERO_K) == 20 and np.all(np.diff(ZAERO_K) > 0)


def test_bad_input():
    with pytest.raises(ValueError, match="freeplay_deg"):
        build_airfoil(freeplay_deg=-1)
    with pytest.raises(ValueError, match="parameters"):
        build_airfoil("nasa")
    with pytest.raises(ValueError, match="model must be one of"):
        models.build("glider")
