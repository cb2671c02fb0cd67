import numpy as np
import pytest

from solver.describing_function import amplitude_from_stiffness_ratio, freeplay_describing_function
from solver.freeplay import freeplay_moment


@pytest.mark.parametrize("amp", [0.021, 0.03, 0.05, 0.2, 2.0])
def test_describing_function_matches_fourier_first_harmonic(amp):
    d0 = 0.02
    th = np.linspace(0, 2 * np.pi, 20001)[:-1]
    t = freeplay_moment(amp * np.sin(th), 1.0, d0)
    first = 2 * np.mean(t * np.sin(th)) / amp      # first-harmonic gain / K
    assert freeplay_describing_function(amp, d0) == pytest.approx(first, abs=1e-6)


def test_limits_and_inverse():
    d0 = 0.037
    assert freeplay_describing_function(d0, d0) == 0.0
    assert freeplay_describing_function(0.5 * d0, d0) == 0.0
    assert freeplay_describing_function(1e6, d0) == pytest.approx(1.0, abs=1e-6)
    for r in [0.0, 0.05, 0.3, 0.7, 0.99]:
        a = amplitude_from_stiffness_ratio(r, d0)
        assert freeplay_describing_function(a, d0) == pytest.approx(r, abs=1e-12)
    assert np.isinf(amplitude_from_stiffness_ratio(1.0, d0))
    with pytest.raises(ValueError):
        amplitude_from_stiffness_ratio(-0.1, d0)
    with pytest.raises(ValueError):
        freeplay_describing_function(1.0, -1.0)


# ------------------------------------------------------------------ LCO by the loop gain (methodology §9)
import models  # noqa: E402
from solver.atmosphere import matched_point_ft  # noqa: E402
from solver.describing_function import (_df_lco_reference, critical_stiffness_ratios, df_lco,  # noqa: E402
                                        element_loop, freeplay_ratio, loop_gain, neutral_crossings)
from solver.freeplay import actuator_stiffness_ratio  # noqa: E402
from solver.model import GafTable, ModalModel, NonlinearElement  # noqa: E402
from solver.rfa import RogerRFA  # noqa: E402
from solver.statespace import assemble_state_space  # noqa: E402

#: 2-DOF binary case: unit masses, hinge spring K on DOF 1, DOF 2 spring k2 and damping c2, an aerodynamic
#: negative damping c1 on DOF 1 and circulatory coupling stiffnesses a, b (ρ = 1, V = 10, c = 2: q = 50)
BINARY = dict(K=400.0, k2=100.0, c2=1.0, c1=-0.2, a=30.0, b=30.0, rho=1.0, v=10.0, chord=2.0)


def _binary(kind="bush", backups=(np.inf, np.inf)):
    p = BINARY
    q = 0.5 * p["rho"] * p["v"] ** 2
    row = np.array([1.0, 0.0])
    el = NonlinearElement("hinge", kind, p["K"], 0.02, p["K"] * np.outer(row, row), row,
                          backup_main=backups[0], backup_cs=backups[1])
    gaf = GafTable(mach=[0.0], k=[0.0, 1.0], q=np.zeros((1, 2, 2, 2)), ref_chord_m=p["chord"])
    m = ModalModel("binary", ["hinge", "plunge"], np.eye(2), np.diag([0.0, p["c2"]]), np.diag([0.0, p["k2"]]),
                   [el], gaf)
    coeffs = np.zeros((3, 2, 2))
    coeffs[1, 0, 0] = -p["c1"] / (0.5 * p["rho"] * (p["chord"] / 2) * p["v"])   # BS = GC − ½ρ(c/2)V A1
    coeffs[0, 0, 1] = -p["a"] / q                                               # KS = GK − q A0
    coeffs[0, 1, 0] = -p["b"] / q
    rfa = RogerRFA(lag_roots=np.zeros(0), coeffs=coeffs, ref_chord_m=p["chord"], mach=0.0, k_fit=np.array([0.0]),
                   max_error=0.0, rms_error=0.0, element_max_error=np.zeros((2, 2)))
    return m, rfa


def _binary_closed_form():
    """Neutral stability of det(−ω² I + iω C + K(FS)) = 0 with C = diag(c1, c2), K = [[FS K, a], [b, k2]]:
    for ω > 0 the imaginary part gives P = FS K − ω² = −c1 Q / c2 with Q = k2 − ω², the real part
    P Q − ω² c1 c2 − a b = 0, so x = ω² solves x² − (2 k2 − c2²) x + k2² − (c2/|c1|) a b = 0; at ω = 0
    (a real eigenvalue through the origin, static divergence) det K(FS) = 0: FS = a b / (K k2)."""
    p = BINARY
    ab, c1, c2, k2 = p["a"] * p["b"], p["c1"], p["c2"], p["k2"]
    x = np.roots([1.0, -(2 * k2 - c2 ** 2), k2 ** 2 - (c2 / abs(c1)) * ab]).real
    fs = (x - c1 * (k2 - x) / c2) / p["K"]
    return sorted([(ab / (p["K"] * k2), 0.0)] + list(zip(fs, np.sqrt(x))))


def test_binary_case_neutral_stability_matches_the_closed_form():
    m, rfa = _binary()
    ss = assemble_state_space(m, rfa, BINARY["rho"], BINARY["v"])
    exact = _binary_closed_form()
    assert all(0 < fs < 1 for fs, _ in exact) and len(exact) == 3      # the case is built to have three
    found = sorted((fs, w) for fs, w, _ in neutral_crossings(loop_gain(ss)))
    assert len(found) == 3
    for (fs, w), (fs_x, w_x) in zip(found, exact):
        assert fs == pytest.approx(fs_x, rel=1e-12)
        assert w == pytest.approx(w_x, rel=1e-12, abs=1e-12)
    # the classification against eigenvalues of A(FS) just above and below each crossing
    pts = df_lco(m, rfa, BINARY["rho"], [BINARY["v"]], 0, 0.02)
    growth = lambda fs: ss.growth_rate([fs])[0]
    expected = [(fs, w) for fs, w in exact if (growth(fs - 1e-6) > 0) != (growth(fs + 1e-6) > 0)]
    assert [p.element_ratio for p in pts] == pytest.approx([fs for fs, _ in expected], rel=1e-12)
    assert len(expected) >= 2
    for p, (fs, w) in zip(pts, expected):
        assert p.frequency_hz == pytest.approx(w / (2 * np.pi), rel=1e-12, abs=1e-12)
        assert p.stable == (growth(fs - 1e-6) > 0)
        assert p.amplitude_rad == pytest.approx(amplitude_from_stiffness_ratio(fs, 0.02), rel=1e-12)


def test_actuator_amplitude_through_the_series_law():
    backups = (600.0, 1200.0)
    m, rfa = _binary("actuator", backups)
    pts = df_lco(m, rfa, BINARY["rho"], [BINARY["v"]], 0, 0.02)
    bush = df_lco(*_binary(), BINARY["rho"], [BINARY["v"]], 0, 0.02)
    assert pts and [p.element_ratio for p in pts] == pytest.approx([p.element_ratio for p in bush], rel=1e-13)
    el = m.elements[0]
    for p in pts:
        # the freeplay law's ratio N(A)/K_total maps back to the rod's ratio through solver.freeplay's law
        assert freeplay_describing_function(p.amplitude_rad, 0.02) == pytest.approx(p.stiffness_ratio, rel=1e-10)
        assert actuator_stiffness_ratio(p.stiffness_ratio, el.stiffness, *backups) == pytest.approx(
            p.element_ratio, rel=1e-12)
        assert p.stiffness_ratio > p.element_ratio          # the back-ups stiffen the loop: a larger total ratio
    assert freeplay_ratio(el, 0.0) == 0.0 and freeplay_ratio(el, 1.0) == pytest.approx(1.0, rel=1e-14)


def test_loop_gain_is_the_rank_one_transfer_function():
    m = models.build_cached("airfoil")
    rfa = prepare_rfa_airfoil()
    ss = assemble_state_space(m, rfa, 1.225, 12.0)
    b, c = element_loop(ss, 0)
    fs = 0.3
    np.testing.assert_allclose(ss.matrix([fs]), ss.matrix() + (fs - 1.0) * np.outer(b, c), atol=1e-12)
    g = loop_gain(ss)
    for w in (0.5, 30.0, 60.0, 200.0):
        direct = c @ np.linalg.solve(1j * w * np.eye(ss.n_states) - ss.matrix(), b)
        assert g(1j * w) == pytest.approx(direct, rel=1e-10)


def prepare_rfa_airfoil():
    from solver.study import prepare_rfa
    return prepare_rfa(models.build_cached("airfoil"))


def _match(new, ref):
    """For each reference point, the new point at the same condition with the nearest ratio."""
    pairs = []
    for q in ref:
        same = [p for p in new if p.speed_m_s == q.speed_m_s and p.density_kg_m3 == q.density_kg_m3]
        assert same, f"no point at {q.speed_m_s} m/s where the reference has one"
        pairs.append((min(same, key=lambda p: abs(p.element_ratio - q.element_ratio)), q))
    return pairs


def _assert_same_branches(new, ref):
    for p, q in _match(new, ref):
        assert p.stable == q.stable
        assert p.element_ratio == pytest.approx(q.element_ratio, rel=1e-6)
        assert p.amplitude_rad == pytest.approx(q.amplitude_rad, rel=1e-6)
        assert p.frequency_hz == pytest.approx(q.frequency_hz, rel=1e-6)


def test_airfoil_matches_the_eigensolve_reference_and_finds_what_it_misses():
    m = models.build_cached("airfoil")
    rfa = prepare_rfa_airfoil()
    speeds = np.linspace(0.6, 30.0, 80)                # the default speeds of describing_function_curve
    new = df_lco(m, rfa, 1.225, speeds, 0, 0.01)
    ref = _df_lco_reference(m, rfa, 1.225, speeds, 0, 0.01)
    assert len(ref) > 40
    _assert_same_branches(new, ref)
    # the points the reference's 41-point grid misses (a pair of crossings inside one grid step) are genuine:
    # A(FS*) has the eigenvalues ±iω* there
    matched = {id(p) for p, _ in _match(new, ref)}
    extra = [p for p in new if id(p) not in matched]
    assert extra
    for p in extra:
        lam = np.linalg.eigvals(assemble_state_space(m, rfa, 1.225, p.speed_m_s).matrix([p.element_ratio]))
        assert np.min(np.abs(lam - 2j * np.pi * p.frequency_hz)) < 1e-9 * abs(2 * np.pi * p.frequency_hz)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["vla-bush", "vla-actuator"])
def test_aircraft_elevator_matches_the_eigensolve_reference(name):
    from solver.study import prepare_rfa
    m = models.build_cached(name)
    ie = [e.name for e in m.elements].index("elevator")
    for mach, h in ((0.3, 7500.0), (0.7, 7500.0)):
        v, rho = matched_point_ft(mach, h)
        rfa = prepare_rfa(m, mach)
        new = df_lco(m, rfa, rho, [v], ie, 0.007)
        ref = _df_lco_reference(m, rfa, rho, [v], ie, 0.007)
        assert len(ref) >= 1 and len(new) == len(ref)
        _assert_same_branches(new, ref)


def test_critical_stiffness_ratios_and_bad_input():
    m, rfa = _binary()
    crit = critical_stiffness_ratios(m, rfa, BINARY["rho"], BINARY["v"])
    assert [c[0] for c in crit] == pytest.approx([p.element_ratio for p in df_lco(m, rfa, 1.0, [10.0])])
    with pytest.raises(ValueError, match="element"):
        df_lco(m, rfa, 1.0, [10.0], element=1)
    with pytest.raises(ValueError, match="density"):
        df_lco(m, rfa, [1.0, 1.0], [10.0, 11.0, 12.0])
    el = m.elements[0]
    two = ModalModel("binary2", m.mode_names, m.gm, m.gc, m.gk_free,
                     [el.with_freeplay(gk=np.diag([400.0, 50.0]))], m.gaf)
    with pytest.raises(ValueError, match="rank-one"):
        df_lco(two, rfa, 1.0, [10.0])


def test_no_lco_at_rest_or_for_a_conservative_system():
    # at V = 0 the airfoil is damped and stable for every FS; without its damping it is conservative (every
    # eigenvalue on the imaginary axis moves along it as FS changes): neither has a crossing, and FS → 0
    # (the free flap, the eigenvalue 0 exactly) is not one either
    import warnings
    m = models.build("airfoil")
    rfa = prepare_rfa_airfoil()
    undamped = m.with_elements(m.elements)
    undamped.gc[:] = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert df_lco(m, rfa, 1.225, [0.0, 1e-6], 0, 0.01) == []
        assert df_lco(undamped, rfa, 1.225, [0.0], 0, 0.01) == []
        assert df_lco(m, rfa, 0.0, [10.0], 0, 0.01) == []


@pytest.mark.slow
@pytest.mark.parametrize("mach, altitude_ft", [(0.5, 3000.0)])
def test_actuator_df_amplitude_agrees_with_the_time_domain(mach, altitude_ft):
    # vla-actuator elevator ±0.4°: periodic, nearly harmonic LCOs (docs/vla_freeplay.md §4).  With the
    # amplitude from the freeplay law's total ratio (series law) the DF is within 0.9 % of the time domain at
    # Mach 0.5 (reading the rod's ratio as the freeplay law's, the method before, gave 7.8 %).  The time domain
    # integrates the gated fit (run_lco's default); the actuator's Mach 0.7 table (the second point before, 1.2 %)
    # has none (issue 15), and on the gated fit Mach 0.9 / 1,000 ft decays.
    import math

    from solver.study import describing_function_curve, run_lco
    from solver.timedomain import Disturbance
    m = models.build_cached("vla-actuator")
    d0 = math.radians(0.4)
    v, rho = matched_point_ft(mach, altitude_ft)
    st = run_lco(m, v, density_kg_m3=rho, mach=mach, freeplay_rad={"elevator": d0},
                 disturbance=Disturbance("hinge", 2 * d0, element="elevator"), duration_s=5.0, element="elevator")
    assert st.metrics.status == "lco-periodic"
    df = describing_function_curve(m, [v], density_kg_m3=rho, freeplay_rad=d0, element="elevator", mach=mach)
    stable = df.stable_points()
    assert len(stable) == 1
    assert stable[0].amplitude_rad == pytest.approx(st.metrics.amplitude_rad, rel=0.02)
    assert stable[0].frequency_hz == pytest.approx(st.metrics.frequency_hz, rel=0.01)
