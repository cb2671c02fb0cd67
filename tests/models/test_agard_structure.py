import numpy as np
import pytest
from scipy.linalg import eigh

from models.agard import (REFERENCE_CLAMPED_HZ, build_structure, fictitious_mass_check)
from models.agard.fe_check import fe_plate_frequencies
from models.agard.plate import AgardGeometry, AgardMaterial, build_ritz_plate, thickness_ratio


def _freqs(p, n=4):
    return np.sqrt(np.clip(eigh(p.stiffness, p.mass, eigvals_only=True)[:n], 0, None)) / (2 * np.pi)


def test_narrow_flat_plate_matches_beam_theory():
    # unswept, untapered, uniform, isotropic, ν = 0: a cantilever strip L = 1 m, b = 0.1 m, t = 5 mm
    L, b, t, e, rho = 1.0, 0.1, 0.005, 70e9, 2700.0
    g = AgardGeometry(root_chord_m=b, tip_chord_m=b, semispan_m=L, quarter_chord_sweep_deg=0.0,
                      thickness=t / b, section="uniform")
    mat = AgardMaterial(e1=e, e2=e, g12=e / 2, nu12=0.0, density=rho)
    p = build_ritz_plate(10, 4, geometry=g, material=mat)
    f = _freqs(p, 6)
    m = rho * b * t
    f_bend = 1.87510407**2 / (2 * np.pi) * np.sqrt(e * b * t**3 / 12 / (m * L**4))
    f_bend2 = 4.69409113**2 / (2 * np.pi) * np.sqrt(e * b * t**3 / 12 / (m * L**4))
    assert f[0] == pytest.approx(f_bend, rel=5e-3)
    assert f[1] == pytest.approx(f_bend2, rel=1e-2)
    # first torsion of the strip: GJ = G b t³/3, polar inertia ρ t b³/12, f = (1/4L) √(GJ/I)
    f_tors = 1 / (4 * L) * np.sqrt((e / 2) * b * t**3 / 3 / (rho * t * b**3 / 12))
    assert np.min(np.abs(f - f_tors)) / f_tors < 0.05


@pytest.mark.parametrize("theory, coarse, fine", [("kirchhoff", (8, 8), (12, 10)), ("mindlin", (10, 9), (12, 11))])
def test_ritz_converges(theory, coarse, fine):
    # the Mindlin model is used at the default 10 × 9 (three fields); 8 × 8 is within 4e-4 of 12 × 11
    np.testing.assert_allclose(_freqs(build_ritz_plate(*coarse, theory=theory)),
                               _freqs(build_ritz_plate(*fine, theory=theory)), rtol=3e-4)
    # quadrature: 32 Gauss points per direction against 96
    np.testing.assert_allclose(_freqs(build_ritz_plate(theory=theory)),
                               _freqs(build_ritz_plate(theory=theory, nq=96)), rtol=2e-4)


def test_mindlin_tends_to_kirchhoff_when_shear_is_rigid():
    # transverse shear moduli ×1e4: only the rotary inertia (≈ 0.1 %) separates the two theories; no shear locking
    mat = AgardMaterial(g13=0.4392e13, g23=0.4392e13)
    fm = _freqs(build_ritz_plate(material=mat))
    fk = _freqs(build_ritz_plate(theory="kirchhoff"))
    np.testing.assert_allclose(fm, fk, rtol=2.5e-3)
    assert np.all(fm < fk)
    # finite transverse shear only lowers the frequencies, and less than 1 % here (a thin plate, t/c = 4 %)
    f = _freqs(build_ritz_plate())
    assert np.all(f < fm) and np.all(fm - f < 0.01 * fm)


def test_mindlin_strip_shear_correction_matches_timoshenko():
    # a cantilever strip with a soft transverse shear modulus: Timoshenko's first-mode correction,
    # 1/f² ≈ 1/f_EB² + 1/f_s², f_s = first shear-beam frequency √(κGA/m) / (4L) (Dunkerley-type estimate)
    L, b, t, e, rho = 1.0, 0.2, 0.04, 70e9, 2700.0
    g = AgardGeometry(root_chord_m=b, tip_chord_m=b, semispan_m=L, quarter_chord_sweep_deg=0.0,
                      thickness=t / b, section="uniform")
    gz = e / 200
    mat = AgardMaterial(e1=e, e2=e, g12=e / 2, nu12=0.0, density=rho, g13=gz, g23=gz)
    f = _freqs(build_ritz_plate(12, 4, geometry=g, material=mat), 1)[0]
    m = rho * b * t
    f_eb = 1.87510407**2 / (2 * np.pi) * np.sqrt(e * b * t**3 / 12 / (m * L**4))
    f_s = np.sqrt(5 / 6 * gz * b * t / m) / (4 * L)
    f_dunk = 1 / np.sqrt(1 / f_eb**2 + 1 / f_s**2)
    assert f < f_eb and f == pytest.approx(f_dunk, rel=0.02)


def test_clamped_modes_against_yates():
    f = _freqs(build_ritz_plate())
    err = (f - REFERENCE_CLAMPED_HZ) / REFERENCE_CLAMPED_HZ
    # all four within 5 % (torsion +4.2 %, second torsion +4.5 %: docs/agard.md explains the torsion excess)
    assert np.all(np.abs(err) < 0.05)
    assert np.all(np.diff(f) > 0)


def test_section_thickness():
    assert thickness_ratio(0.4) == pytest.approx(0.04 * 4.995 / 5.0, rel=1e-6)
    assert thickness_ratio(0.0) == 0.0


def test_fictitious_mass_basis_reproduces_nominal_and_free_root():
    s = build_structure("all-movable", n_modes=10)
    chk = fictitious_mass_check(s)
    for case in ("nominal", "free"):
        assert max(chk[case]["error_percent"][1:]) < 0.5
        assert min(chk[case]["mac"]) > 0.999
    assert chk["free"]["fictitious_mass_hz"][0] < 1e-3
    el = s.elements[0]
    assert el.is_concentrated and el.name == "root"


def test_bad_input():
    with pytest.raises(ValueError, match="variant"):
        build_structure("hinged")
    with pytest.raises(ValueError, match="thickness"):
        AgardGeometry(thickness=-0.01)
    with pytest.raises(ValueError, match="semispan_m"):
        AgardGeometry(semispan_m=0.0)
    with pytest.raises(ValueError, match="theory"):
        build_ritz_plate(theory="thick")
    with pytest.raises(ValueError, match="g13"):
        AgardMaterial(g13=-1.0)


def test_ritz_matches_an_independent_finite_element_plate():
    # the torsion excess over Yates's FE model (+4.2 %) is not a property of the Ritz discretization: a Mindlin
    # Q4 mesh of the same plate (no shared basis, quadrature or root treatment) gives the same four modes
    fe = fe_plate_frequencies(20, 40)
    ritz = _freqs(build_ritz_plate())
    np.testing.assert_allclose(fe["frequencies_hz"], ritz, rtol=3e-3)
    assert fe["mass_kg"] == pytest.approx(build_ritz_plate().total_mass_kg(), rel=2e-3)
    assert fe["frequencies_hz"][1] > 1.04 * REFERENCE_CLAMPED_HZ[1]


def test_partial_root_clamp_does_not_explain_the_torsion_excess():
    # clamping only the root nodes between 20 % and 80 % chord (as some plate models of this wing do) softens
    # the wing, but moves the first torsion by less than 1 %
    full = fe_plate_frequencies(16, 32)["frequencies_hz"]
    part = fe_plate_frequencies(16, 32, clamp_chord=(0.2, 0.8))["frequencies_hz"]
    assert np.all(part <= full + 1e-9)
    assert abs(part[1] - full[1]) / full[1] < 0.01
    with pytest.raises(ValueError, match="clamp_chord"):
        fe_plate_frequencies(4, 4, clamp_chord=(0.5, 0.5))


def test_shipped_gaf_tables_match_the_structures_and_lattice():
    # a change of the structure or of the box layout without `python -m models.agard.make_tables` fails here
    from models.agard import build_agard
    for variant in ("clamped", "clamped-updated", "all-movable"):
        m = build_agard(variant, allow_compute=False)
        assert np.all(np.isfinite(m.gaf.q))


def test_default_lattice_is_converged_in_the_span():
    # the steady lift of the swept wing converges about linearly in the strip width; halving the default strips
    # moves it by < 0.5 % (with the 14 strips used before issue 7 it moved 1.1 %, and the flutter speed 1 %)
    from models.agard.aero import MAX_ASPECT, agard_grid
    from models.aero.dlm import qjj
    g = AgardGeometry()

    def lift_slope(grid):
        right = np.array([str(s).endswith("_right") for s in grid.surface])
        cp = (qjj(grid, 0.678, 0.0, g.root_chord_m) @ np.ones(grid.n)).real
        return np.sum((grid.area * cp)[right]) / (0.5 * (g.root_chord_m + g.tip_chord_m) * g.semispan_m)

    base = lift_slope(agard_grid(g))
    fine = lift_slope(agard_grid(g, max_aspect=MAX_ASPECT / 2))
    assert abs(fine / base - 1) < 5e-3
    coarse = lift_slope(agard_grid(g, max_aspect=1.0))
    assert abs(lift_slope(agard_grid(g, max_aspect=0.5)) / coarse - 1) > 8e-3


def test_gaf_fingerprint_tolerates_rounding_and_sees_changes():
    from dataclasses import replace

    import models.agard as A
    from models.agard.aero import AGARD_K, AGARD_MACH, LATTICE, agard_grid
    s = A.build_structure("clamped", n_modes=A.N_MODES["clamped"])
    nc, asp = LATTICE["clamped"]
    grid = agard_grid(s.plate.geometry, n_chord=nc, max_aspect=asp)
    fp = A.gaf_fingerprint(s, AGARD_MACH, AGARD_K, grid)
    rng = np.random.default_rng(0)
    near = replace(s, phi=s.phi * (1 + 1e-8 * rng.standard_normal(s.phi.shape)))
    assert np.max(np.abs(A.gaf_fingerprint(near, AGARD_MACH, AGARD_K, grid) - fp)) < A.FINGERPRINT_TOL
    flipped = replace(s, phi=s.phi * np.array([1, -1, 1, 1, 1, 1]))
    assert np.max(np.abs(A.gaf_fingerprint(flipped, AGARD_MACH, AGARD_K, grid) - fp)) > 100 * A.FINGERPRINT_TOL


def test_one_lattice_for_both_variants_and_the_default_point_is_in_the_lco_window():
    # issue 7: the all-movable wing is on the clamped wing's converged lattice, and its default (app, CLI) point
    # satisfies Kholodar's criterion there (free root flutters, nominal root stable; docs/agard.md)
    from models.agard import LCO_DEFAULT, build_agard
    from models.agard.aero import LATTICE
    from solver.pk import max_growth_rate
    from solver.study import gated_rfa
    assert LATTICE["all-movable"] == LATTICE["clamped"]
    m = build_agard("all-movable", allow_compute=False)
    assert m.meta["default_speed_m_s"] == LCO_DEFAULT["speed_m_s"]
    rfa = gated_rfa(m, LCO_DEFAULT["mach"])[0]          # the fit the time domain integrates (issue 15)
    rho, v = LCO_DEFAULT["density_kg_m3"], LCO_DEFAULT["speed_m_s"]
    assert max_growth_rate(m, rfa, rho, v, [0.0])[0] > 0 > max_growth_rate(m, rfa, rho, v, [1.0])[0]


def test_updated_plate_matches_the_reference_bending_and_torsion():
    # issue 15: E1 and G12 scaled so that the first bending and torsion are Yates's 9.566 / 38.165 Hz (Newton);
    # the second bending and torsion are reported (docs/agard.md), checked here for sanity only
    from models.agard.updating import UPDATE_TARGETS_HZ, update_material
    u = update_material()
    mat, mat0 = u["material"], AgardMaterial()
    f = _freqs(build_ritz_plate(material=mat))
    np.testing.assert_allclose(f[:2], UPDATE_TARGETS_HZ, rtol=1e-3)
    np.testing.assert_allclose(u["frequencies_hz"], f, rtol=1e-6)       # eigen-solver rounding ~1e-8
    # bending was 0.8 % low and torsion 4.2 % high: E1 up, G12 down; the other constants are kept
    assert mat.e1 > mat0.e1 and mat.g12 < mat0.g12
    assert (mat.e2, mat.nu12, mat.density, mat.g13, mat.g23) == (mat0.e2, mat0.nu12, mat0.density, None, None)
    assert np.all(np.diff(f) > 0)
    ref = np.asarray(REFERENCE_CLAMPED_HZ)
    assert np.all(np.abs(f[2:] - ref[2:]) / ref[2:] < 0.05)
    # the structure variant carries the updated material; the unmodified plate is unchanged
    s = build_structure("clamped-updated", n_modes=4)
    np.testing.assert_allclose(np.sqrt(np.diag(s.gk_free) / np.diag(s.gm)) / (2 * np.pi), f, rtol=1e-6)
    assert s.meta["material"]["e1_pa"] == pytest.approx(mat.e1)
    assert build_structure("clamped", n_modes=1).plate.material == mat0


def test_model_updating_bad_input():
    from models.agard.updating import update_material
    with pytest.raises(ValueError, match="targets_hz"):
        update_material((38.0, 9.5))
    with pytest.raises(ValueError, match="targets_hz"):
        update_material((9.5,))
    with pytest.raises(ValueError, match="material"):
        build_structure("clamped-updated", material=AgardMaterial())
