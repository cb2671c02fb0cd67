import numpy as np
import pytest

import models
from solver.study import allowable_freeplay, describing_function_curve, run_lco
from solver.timedomain import Disturbance


def test_default_case_is_an_lco_with_allowable_freeplay():
    st = run_lco(models.build("airfoil"), 17.447)
    assert st.metrics.is_lco and st.metrics.converged
    assert st.allowable_freeplay_rad == pytest.approx(
        st.freeplay_rad["flap"] * 0.12 / st.metrics.acceleration_rms_g)
    s = st.summary()
    assert s["status"].startswith("lco") and s["hinge_amplitude_deg"] > 2.12


def test_allowable_freeplay_scaling_check():
    m = models.build("airfoil")
    a = run_lco(m, 17.447, freeplay_rad=np.deg2rad(1.0), disturbance=Disturbance("modal", 0.01))
    b = run_lco(m, 17.447, freeplay_rad=np.deg2rad(2.0), disturbance=Disturbance("modal", 0.02))
    assert b.metrics.acceleration_rms_g / a.metrics.acceleration_rms_g == pytest.approx(2.0, rel=1e-9)
    assert a.allowable_freeplay_rad == pytest.approx(b.allowable_freeplay_rad, rel=1e-9)


def test_initial_condition_dependence_at_6453():
    # Conner: at 6.453 m/s the LCO needs a finite disturbance
    m = models.build("airfoil")
    small = run_lco(m, 6.453, disturbance=Disturbance("modal", 0.001), duration_s=10)
    large = run_lco(m, 6.453, disturbance=Disturbance("modal", 0.01), duration_s=10)
    assert small.metrics.status == "decays" and large.metrics.is_lco


def test_decaying_run_has_unbounded_allowable_freeplay():
    st = run_lco(models.build("airfoil"), 3.0)
    assert st.metrics.status == "decays" and np.isinf(st.allowable_freeplay_rad)


def test_df_amplitude_proportional_to_freeplay():
    m = models.build("airfoil")
    a = describing_function_curve(m, [17.447], freeplay_rad=0.01)
    b = describing_function_curve(m, [17.447], freeplay_rad=0.03)
    assert len(a.points) == len(b.points) == 1
    assert b.points[0].amplitude_rad == pytest.approx(3 * a.points[0].amplitude_rad, rel=1e-9)
    assert allowable_freeplay(0.0, 0.2) is None


@pytest.mark.parametrize("kw, match", [(dict(speed_m_s=-1.0), "speed"), (dict(speed_m_s=np.nan), "speed"),
                                       (dict(density_kg_m3=-1.0), "density"),
                                       (dict(freeplay_rad=-0.01), "freeplay_rad"),
                                       (dict(freeplay_rad={"flap": np.inf}), "freeplay_rad")])
def test_bad_input(kw, match):
    args = dict(model=models.build("airfoil"), speed_m_s=10.0)
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        run_lco(**args)


def test_df_curve_at_matched_points_of_the_aircraft():
    from solver.atmosphere import matched_point_ft
    from solver.describing_function import df_lco
    from solver.study import prepare_rfa
    m = models.build_cached("vla-bush")
    pts = [(*matched_point_ft(0.3, h), 0.3) for h in (4000.0, 9000.0)] + [(*matched_point_ft(0.5, 6000.0), 0.5)]
    c = describing_function_curve(m, points=pts, element="elevator", freeplay_rad=0.007)
    assert c.element == "elevator" and c.density_kg_m3 is None and c.points
    ie = [e.name for e in m.elements].index("elevator")
    want = []
    for v, rho, mach in pts:
        want += df_lco(m, prepare_rfa(m, mach), rho, [v], ie, 0.007)
    assert [(p.speed_m_s, p.density_kg_m3, p.gaf_mach, p.amplitude_rad, p.stable) for p in c.points] == \
        [(p.speed_m_s, p.density_kg_m3, p.gaf_mach, p.amplitude_rad, p.stable) for p in want]
    s = c.summary()
    assert s["points"][0]["gaf_mach"] == 0.3 and s["points"][0]["density_kg_m3"] == pts[0][1]


@pytest.mark.parametrize("kw, match", [(dict(element="nope"), "element"),
                                       (dict(points=[(10.0, 1.2)], speeds_m_s=[10.0]), "points"),
                                       (dict(points=[(10.0, -1.0)]), "density"),
                                       (dict(points=[(10.0,)]), "points"),
                                       (dict(points=[]), "points")])
def test_df_curve_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        describing_function_curve(models.build("airfoil"), **kw)


@pytest.mark.parametrize("kw, match", [(dict(speed_m_s=0.0), r"speed must be > 0 m/s \(at rest"),
                                       (dict(density_kg_m3=0.0), "density must be > 0"),
                                       (dict(duration_s=5.0, dt_s=1e-9), "exceeds the limit 2,000,000")])
def test_flight_condition_and_grid_refused_before_the_run(kw, match):
    args = dict(model=models.build_cached("airfoil"), speed_m_s=10.0)
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        run_lco(**args)


def test_reduced_frequency_outside_the_table_is_flagged():
    from solver.model import GafTable
    from solver.study import reduced_frequency_warning
    m = models.build_cached("airfoil")
    assert reduced_frequency_warning(m, 11.3, 17.447) is None                   # k = 0.52 in [0, 3]
    w = reduced_frequency_warning(m, 11.3, 1.0)
    assert w.startswith("LCO reduced frequency k = 9.02") and "above the GAF table's k_max 3" in w
    # the same LCO (k = 0.52) with the table cut at k = 0.4: the run is flagged, not refused
    keep = m.gaf.k <= 0.4
    cut = GafTable(mach=m.gaf.mach, k=m.gaf.k[keep], q=m.gaf.q[:, keep], ref_chord_m=m.gaf.ref_chord_m)
    m2 = type(m)(**{**m.__dict__, "gaf": cut})
    # fit="roger" (ungated): this test is of the integrator's reduced-frequency check on a synthetic, cut table
    # (no fit of it passes the gate at "flap at 0.25"; the default fit="auto" refuses it)
    st = run_lco(m2, 17.447, disturbance=Disturbance("modal", 0.01), duration_s=3.0, fit="roger")
    assert st.metrics.is_lco
    assert any("above the GAF table's k_max 0.4: the RFA is extrapolated" in x for x in st.summary()["warnings"])
    assert not any("reduced frequency" in x for x in run_lco(m, 17.447, duration_s=3.0).warnings)


@pytest.mark.parametrize("freeplay", [0.0, -0.01, np.nan])
def test_df_refuses_zero_freeplay_by_its_name(freeplay):
    with pytest.raises(ValueError, match=r"^freeplay \(half gap\) must be > 0, got .* rad \(.* deg\)"):
        describing_function_curve(models.build_cached("airfoil"), [17.447], freeplay_rad=freeplay)
