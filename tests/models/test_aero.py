"""Panel layout, PanelAero glue (k conversion, sign conventions) and DLM vs Theodorsen."""
import numpy as np
import pytest

from models.aero.dlm import modal_gaf, nastran_k, panelaero_k, qjj
from models.aero.panels import ControlSurface, LiftingSurface, check_layout, max_box_chord, panel_surface
from models.aero.strip_check import theodorsen_strip_check


def test_k_conversion():
    assert panelaero_k(1.0, 0.254) == pytest.approx(1.0 / 0.127)
    assert nastran_k(panelaero_k(0.37, 1.3), 1.3) == pytest.approx(0.37)
    with pytest.raises(ValueError, match="ref_chord_m"):
        panelaero_k(1.0, 0.0)


def test_thesis_box_rule():
    # thesis eq. 4.24: 0.08 * 0.3 * 322.2 m/s / 54 Hz = 143.2 mm
    assert max_box_chord(0.3 * 322.2, 54.0) == pytest.approx(0.1432, abs=1e-4)


def test_layout_rules_and_mirror():
    s = LiftingSurface("wing", (1.0, 0.5, 0.0), 1.4, 1.0, 4.0, sweep_le_deg=5.0, dihedral_deg=4.0,
                       control_surfaces=(ControlSurface("aileron", 0.75, 0.6, 0.95),), mirror=True)
    g = panel_surface(s, n_chord=6, dx_max_m=0.2)
    chk = check_layout(g, dx_max_m=0.2001)
    assert chk["ok"], chk
    assert np.all(g.normal[:, 2] > 0)                       # both halves: left-to-right, N up
    right = np.array([str(x).endswith("right") for x in g.surface])
    assert np.all(g.offset_j[right, 1] > 0) and np.all(g.offset_j[~right, 1] < 0)
    # explicit mirror: same areas, mirrored points
    np.testing.assert_allclose(g.area[right], g.area[~right])
    np.testing.assert_allclose(g.offset_l[right] * [1, -1, 1], g.offset_l[~right])
    # stream-wise box edges: corners 1-2 and 4-3 share y
    np.testing.assert_allclose(g.corners[:, 0, 1], g.corners[:, 1, 1])
    # aileron boxes aft of the 75 % hinge line only, inside its span range
    ail = np.array([c == "aileron_right" for c in g.control])
    assert ail.any()
    span_y = 4.0 * np.cos(np.radians(4.0))
    assert np.all(g.offset_k[ail, 1] - 0.5 > 0.6 * span_y - 1e-9)
    assert np.all(g.offset_k[ail, 1] - 0.5 < 0.95 * span_y + 1e-9)
    # total area = in-plane trapezoid area of both halves
    assert g.area.sum() == pytest.approx(2 * 0.5 * (1.4 + 1.0) * 4.0, rel=1e-9)
    with pytest.raises(ValueError, match="n_chord"):
        panel_surface(s, n_chord=3)


def test_steady_lift_sign_and_magnitude():
    """k = 0: a rectangular AR-6 wing at 1 rad has C_L ≈ 2πA/(A+2) (± 10 %) and positive lift for z = −x."""
    s = LiftingSurface("w", (0, 0, 0), 1.0, 1.0, 3.0, mirror=True)
    g = panel_surface(s, n_chord=4, max_aspect=1.0)
    z_l = np.ones((g.n, 1))                                  # lift measured along +z (N)
    dz = -np.ones((g.n, 1))                                  # nose up: z = −x, slope −1
    q = modal_gaf(g, z_l, -g.offset_j[:, :1], dz, [0.0], [0.0], 1.0)[0, 0, 0, 0]
    cl = q.real / g.area.sum()
    assert cl > 0
    assert cl == pytest.approx(2 * np.pi * 6 / 8, rel=0.1)


def test_bad_mach():
    s = LiftingSurface("w", (0, 0, 0), 1.0, 1.0, 2.0)
    g = panel_surface(s, n_chord=4)
    with pytest.raises(ValueError, match="mach"):
        qjj(g, 1.2, 0.1, 1.0)


def test_dlm_vs_theodorsen_root_strip():
    """ZAERO's check of the typical section: 100 m wing, flap from 75 %, root strip only (coarse layout)."""
    res = theodorsen_strip_check([0.0, 0.1, 0.5, 1.0], n_chord=12, centre_width_m=0.06)
    assert np.all(res["error"] < 0.03), res["error"]
    # plunge column (h positive down): lift per unit plunge velocity is −2πρVb·… : Im Q_hh = −2π k C(k) sign check
    q, th = res["dlm"], res["theodorsen"]
    assert np.sign(q[1, 0, 0].imag) == np.sign(th[1, 0, 0].imag) == -1
    assert np.sign(q[0, 0, 1].real) == np.sign(th[0, 0, 1].real)
    # without the k conversion the unsteady part is wrong by far more than the tolerance
    from models.aero import strip_check
    wrong = strip_check.dlm_strip_gaf([0.5 * 0.127], n_chord=12, centre_width_m=0.06)
    assert np.abs(wrong[0] - th[2]).max() / np.abs(th[2]).max() > 0.1
