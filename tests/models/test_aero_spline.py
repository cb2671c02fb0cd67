"""Spline: rigid-body motions exact, smooth modes interpolated; GAF cache."""
import numpy as np
import pytest

from models.aero.gaf import gaf_key, generalized_gafs
from models.aero.panels import ControlSurface, LiftingSurface, panel_surface
from models.aero.spline import box_modes, spline_region
from models.aero.spline_check import rigid_body_check, rigid_modes6


def test_rigid_body_on_vla_layout():
    res = rigid_body_check()
    assert res["max_error"] < 1e-8, res


def _wing():
    s = LiftingSurface("w", (0, 0, 0), 1.0, 1.0, 4.0, control_surfaces=(ControlSurface("ail", 0.75, 0.5, 1.0),))
    g = panel_surface(s, n_chord=8, max_aspect=1.0)
    ys = np.linspace(0, 4, 9)
    main = np.column_stack([0.4 * np.ones(9), ys, np.zeros(9)])
    hinge = np.column_stack([0.75 * np.ones(5), np.linspace(2, 4, 5), np.zeros(5)])
    return g, main, hinge


def test_bending_torsion_and_hinge_rotation():
    """A beam mode (bending w = (y/4)², twist θ_y = 0.1 y/4) and a control rotation about the hinge."""
    g, main, hinge = _wing()
    xyz = np.vstack([main, hinge])
    n = xyz.shape[0]
    m6 = np.zeros((n, 6, 2))
    y = xyz[:, 1]
    m6[:, 2, 0] = (y / 4) ** 2
    m6[:, 4, 0] = 0.1 * y / 4                 # twist R2 (about +y: trailing edge down)
    m6[9:, 4, 1] = 1.0                        # aileron: unit rotation R2 about the hinge line, hinge fixed
    ail = g.control == "ail"
    # arms reaching both edges (beam at 40 %: arm 0.65 > 0.6 chord); extrapolated boxes lose ~30 % of the slope
    regions = [spline_region("main", ~ail, main, np.arange(9), 0.65, (0, 0, 1)),
               spline_region("ail", ail, hinge, np.arange(9, 14), 0.3, (0, 0, 1))]
    bm = box_modes(g, regions, m6)
    # exact beam kinematics: w(x, y) = w(y) − θ(y)(x − x_ea) for R2 = θ (R2 > 0 moves the trailing edge down)
    def exact(p):
        return (p[:, 1] / 4) ** 2 - 0.1 * p[:, 1] / 4 * (p[:, 0] - 0.4)
    mask = ~ail
    err = np.abs(bm.h_j[mask, 0] - exact(g.offset_j[mask])).max() / np.abs(exact(g.offset_j[mask])).max()
    assert err < 0.02
    slope_exact = -0.1 * g.offset_j[mask, 1] / 4
    assert np.abs(bm.dhdx_j[mask, 0] - slope_exact).max() < 0.01
    # aileron rotation: h = −(x − x_h) on the aileron boxes, 0 on the main surface
    np.testing.assert_allclose(bm.h_j[ail, 1], -(g.offset_j[ail, 0] - 0.75), atol=1e-9)
    np.testing.assert_allclose(bm.dhdx_j[ail, 1], -1.0, atol=1e-6)
    assert np.abs(bm.h_j[~ail, 1]).max() < 1e-12


def test_every_box_needs_one_region():
    g, main, _ = _wing()
    with pytest.raises(ValueError, match="exactly one spline region"):
        box_modes(g, [spline_region("main", g.control == "", main, np.arange(9), 0.5, (0, 0, 1))],
                  np.zeros((9, 6, 1)))


def test_gaf_cache_and_bad_input(tmp_path, monkeypatch):
    monkeypatch.setenv("FREEPLAY_CACHE", str(tmp_path))
    s = LiftingSurface("w", (0, 0, 0), 1.0, 1.0, 2.0, mirror=True)
    g = panel_surface(s, n_chord=4)
    beam = np.column_stack([0.4 * np.ones(5), np.linspace(-2, 2, 5), np.zeros(5)])
    reg = [spline_region("w", np.ones(g.n, bool), beam, np.arange(5), 0.5, (0, 0, 1))]
    m6 = rigid_modes6(beam, (0.4, 0, 0))[:, :, :2]
    t1 = generalized_gafs(g, reg, m6, 1.0, mach=[0.0, 0.5], k=[0.0, 0.5])
    files = list((tmp_path / "gaf").glob("*.npz"))
    assert len(files) == 1
    t2 = generalized_gafs(g, reg, m6, 1.0, mach=[0.0, 0.5], k=[0.0, 0.5])
    np.testing.assert_array_equal(t1.q, t2.q)
    # heave: lift per unit heave acceleration... at k = 0 heave gives no force; pitch does
    assert np.abs(t1.q[0, 0, :, 0]).max() < 1e-9 and abs(t1.q[0, 0, 0, 1]) > 0.1
    # compressibility raises the steady lift slope (Prandtl-Glauert-like)
    assert abs(t1.q[1, 0, 0, 1]) > abs(t1.q[0, 0, 0, 1])
    assert gaf_key([1.0], ref_chord_m=1.0) != gaf_key([1.0], ref_chord_m=2.0)
    with pytest.raises(ValueError, match="mach"):
        generalized_gafs(g, reg, m6, 1.0, mach=[1.2], k=[0.0])
    with pytest.raises(ValueError, match="k must"):
        generalized_gafs(g, reg, m6, 1.0, mach=[0.3], k=[0.5, 0.1])
