"""The aircraft in the app without a browser: default study, surfaces, matched-point flutter, envelope map,
allowable-freeplay table, bush-vs-actuator comparison, exports."""
from __future__ import annotations

import csv
import io
from types import SimpleNamespace

import holoviews as hv
import numpy as np
import pytest

import models
from freeplay_app import export, plots
from freeplay_app.cards import no_lco_reason, result_card
from freeplay_app.core.jobs import MatchedFlutterStudy
from freeplay_app.study import APP_DEFAULT, Study
from solver.atmosphere import matched_point_ft
from solver.study import run_lco


@pytest.fixture(scope="module")
def air():
    """The app's default study (the aircraft's elevator), without the background sweep."""
    return Study(run_sweep=False, **APP_DEFAULT)


def test_default_study_is_the_elevator_of_the_aircraft_at_a_matched_point(air):
    assert air.model == "vla-bush" and air.surface == "elevator" and air.info.aircraft
    inp = air.inputs()
    v, rho = matched_point_ft(APP_DEFAULT["mach"], APP_DEFAULT["altitude_ft"])
    assert inp.speed_m_s == pytest.approx(v) and inp.density_kg_m3 == pytest.approx(rho)
    assert inp.flight_mach == APP_DEFAULT["mach"] and inp.aircraft
    assert dict(inp.freeplay_rad) == {"aileron_left": 0.0, "aileron_right": 0.0,
                                      "elevator": pytest.approx(np.deg2rad(0.5)), "rudder": 0.0}
    assert inp.disturbance.kind == "hinge" and inp.disturbance.amplitude == pytest.approx(np.deg2rad(1.0))
    # the app's run is run_lco of these inputs, on the gated RFA (issue 15)
    direct = run_lco(models.build_cached("vla-bush"), v, density_kg_m3=rho, mach=inp.mach,
                     freeplay_rad=dict(inp.freeplay_rad), disturbance=inp.disturbance, duration_s=3.0,
                     element="elevator", fit="auto")
    assert air.lco.rfa_check["passed"] and air.lco.rfa_check["mach"] == 0.7
    assert air.lco.metrics.status == direct.metrics.status
    np.testing.assert_allclose(air.lco.result.hinge, direct.result.hinge, rtol=0, atol=1e-12)
    card = air.card()
    assert card["point"] == "Mach 0.700, 7500 ft" and card["freeplay_deg"] == "elevator ±0.500 deg"
    assert card["status_key"] in ("lco-periodic", "lco-nonperiodic", "decays", "diverges")
    if air.lco.metrics.is_lco:
        assert card["allowable_freeplay_deg"].endswith(" deg") and " g (limit 0.12 g)" in card["acceleration_rms_g"]


def test_matched_point_flutter_is_the_flutter_map_s(air):
    from solver.flutter import matched_flutter
    from models.aero.vla_model import surface_factors
    assert isinstance(air.flutter_free, MatchedFlutterStudy) and air.flutter_free.surface == "elevator"
    ref = matched_flutter(air.model_object, 0.7, 7500 * 0.3048, surface_factors("elevator", 0.0))
    assert air.flutter_free.matched.flutter_speed_m_s == pytest.approx(ref.flutter_speed_m_s)
    assert air.flutter_free.flutters == ref.flutters
    assert air.flutter_nominal.surface is None
    # the aircraft's describing function over matched points across Mach at the altitude, as `freeplay df`
    from freeplay_app.core import jobs
    from freeplay_app.study import AIRCRAFT_DF_POINTS
    c = air.df_curve
    assert c is not None and c.element == "elevator" and len({p.speed_m_s for p in c.points}) >= 15
    machs = jobs.aircraft_sweep_machs(air.model_object, 7500.0, AIRCRAFT_DF_POINTS)
    _, ref_doc = jobs.df("vla-bush", np.rad2deg(c.freeplay_rad), surface="elevator", mach=machs, altitude_ft=7500.0)
    ref = {round(p["speed_m_s"], 6): p["amplitude_deg"] for p in ref_doc["points"] if p["stable"]}
    mine = {round(p.speed_m_s, 6): np.rad2deg(p.amplitude_rad) for p in c.points if p.stable}
    common = set(ref) & set(mine)
    assert common and all(abs(mine[v] - ref[v]) <= 1e-9 * ref[v] for v in common)


def test_surfaces_and_the_aileron_pair():
    s = Study(run_sweep=False, **APP_DEFAULT)
    assert s.param.surface.objects == ["aileron", "aileron_left", "aileron_right", "elevator", "rudder", "all"]
    n = s.recomputations["lco"]
    s.surface = "aileron"
    fp = s.lco.freeplay_rad
    assert fp["aileron_left"] == fp["aileron_right"] == pytest.approx(np.deg2rad(0.5)) and fp["elevator"] == 0.0
    assert s.lco.element == "aileron_left" and s.recomputations["lco"] == n + 1
    assert s.flutter_free.surface == "aileron"
    assert s.flutter_free.matched.factors == {"aileron_left": 0.0, "aileron_right": 0.0, "elevator": 1.0,
                                              "rudder": 1.0}


def test_bush_actuator_switch_keeps_the_case():
    s = Study(run_sweep=False, **APP_DEFAULT)
    s.element_kind = "actuator"
    assert s.model == "vla-actuator" and s.surface == "elevator" and s.freeplay_deg == 0.5
    assert (s.mach, s.altitude_ft) == (APP_DEFAULT["mach"], APP_DEFAULT["altitude_ft"])
    # the actuator aircraft's Mach 0.7 table has no RFA that passes the gate against p-k (issue 15: the
    # flutter-band Roger fit that passed in band had a 2 kHz root unstable from 129 m/s, every run diverged):
    # no result, the message says why
    assert s.lco is None and s.error.startswith("time-domain run: RFA gate failed at Mach 0.7")
    s.mach = 0.5
    assert s.lco.model.name == "vla-actuator" and all(e.kind == "actuator" for e in s.lco.model.elements)
    assert s.lco.rfa_check["passed"] and not s.error


def test_points_outside_the_envelope_are_refused_with_a_message(air):
    good = air.lco
    air.apply(altitude_ft=14000.0)             # Mach 0.7 tops out at about 9,000 ft
    assert "outside the flight envelope" in air.error and "last good result" in air.error
    assert air.lco is good
    air.apply(mach=0.95)
    assert "Mach" in air.error and "0.3 to 0.9" in air.error and air.lco is good
    air.apply(altitude_ft=APP_DEFAULT["altitude_ft"])
    assert not air.error and air.lco is good


def test_aircraft_sweep_runs_across_mach_at_the_altitude():
    s = Study(sweep_points=3, **{**APP_DEFAULT, "mach": 0.5, "altitude_ft": 13075.0})
    assert len(s.sweep) == 3 and s.sweep_done == 3
    v = [matched_point_ft(m, 13075.0)[0] for m in (0.3, 0.4, 0.5)]
    np.testing.assert_allclose([p.speed_m_s for p in s.sweep], v, rtol=1e-9)


def test_no_lco_reason_says_why():
    free = MatchedFlutterStudy(pk=None, statespace=[], stiffness_ratios=np.zeros(1), density_kg_m3=1.0, mach=0.5,
                               matched=SimpleNamespace(flutters=False, flutter_speed_m_s=250.0, speed_m_s=150.0),
                               surface="rudder")
    lco = SimpleNamespace(metrics=SimpleNamespace(is_lco=False, status="decays"))
    text = no_lco_reason(lco, free)
    assert "no LCO" in text and "rudder free" in text and "250.0 m/s" in text and "flutter map" in text
    free.matched.flutter_speed_m_s = None
    assert "no zero-stiffness flutter up to twice the matched speed" in no_lco_reason(lco, free)
    assert no_lco_reason(SimpleNamespace(metrics=SimpleNamespace(is_lco=True, status="lco-periodic")), free) == ""


def test_diverging_aircraft_run_is_a_result(air):
    lco = SimpleNamespace(metrics=SimpleNamespace(status="diverges", is_lco=False, diverged_at_s=0.5,
                                                  acceleration_rms_g=None, amplitude_rad=1.0, frequency_hz=np.nan),
                          allowable_freeplay_rad=None, model=air.lco.model, run_time_s=0.1, speed_m_s=200.0,
                          acceleration_limit_g=0.12, freeplay_rad={"elevator": 0.01}, element="elevator")
    nominal = MatchedFlutterStudy(pk=SimpleNamespace(flutter=None), statespace=[], stiffness_ratios=np.ones(4), density_kg_m3=1.0, mach=0.5,
                                  matched=SimpleNamespace(flutters=True, flutter_speed_m_s=180.0, speed_m_s=200.0,
                                                          mach=0.5, altitude_m=1000.0))
    card = result_card(lco, nominal)
    assert card["status"] == "diverges" and "flutters at nominal stiffness" in card["explanation"]


# ------------------------------------------------------------------ envelope map
def test_envelope_view_moves_the_point_in_one_change(air):
    pytest.importorskip("panel")
    from freeplay_app.envelope_view import EnvelopeView, FlutterMapJob, _run_map, map_grid
    view = EnvelopeView(air)
    assert view.layout.visible and len(view._job.grid) == len(map_grid(air.model_object)) > 10
    n = air.recomputations["lco"]
    assert view.move_to(0.7, 3010.0)
    assert (air.mach, air.altitude_ft) == (0.7, 3000.0) and air.recomputations["lco"] == n + 1
    assert view.point_pipe.data == (0.7, 3000.0)
    assert not view.move_to(0.3, 0.0) and "outside the flight envelope" in air.error
    assert (air.mach, air.altitude_ft) == (0.7, 3000.0)
    view._on_tap(x=0.5, y=13075.0)
    assert (air.mach, air.altitude_ft) == (0.5, 13075.0) and not air.error
    # one map point, computed as the page does it, equals the matched-point flutter with the elevator free
    from solver.atmosphere import ft_to_m
    from solver.flutter import matched_flutter
    job = FlutterMapJob("vla-bush", "elevator", [(0.5, 5000.0)])
    _run_map(air.model_object, job)
    ref = matched_flutter(air.model_object, 0.5, float(ft_to_m(5000.0)), {"elevator": 0.0})
    assert job.done and job.points[0]["flutters"] == ref.flutters
    assert job.points[0]["margin"] == pytest.approx(ref.margin)
    assert job.point_at(0.51, 5200.0) is job.points[0] and job.point_at(0.9, 0.0) is None
    assert view.move_to(APP_DEFAULT["mach"], APP_DEFAULT["altitude_ft"])


def test_envelope_and_comparison_plots_render():
    boundary = models.build_cached("vla-bush").meta["envelope"]["boundary"]
    pts = [{"mach": 0.5, "altitude_ft": 5000.0, "flutters": True, "margin": -0.2, "flutter_speed_m_s": 130.0,
            "flutter_frequency_hz": 30.0, "mode": "mode 12"},
           {"mach": 0.9, "altitude_ft": 0.0, "flutters": False, "margin": None, "flutter_speed_m_s": None,
            "flutter_frequency_hz": None, "mode": None}]
    ov = plots.envelope_map_plot(boundary, pts, "elevator", grid=[(0.5, 5000.0), (0.7, 0.0)])
    hv.render(ov * plots.current_envelope_point(0.5, 5000.0))
    labels = [el.label for el in ov if isinstance(el, hv.Points)]
    assert labels == ["flutters with the surface free", "no zero-stiffness flutter", "not computed yet"]
    assert [len(el) for el in ov if isinstance(el, hv.Points)] == [1, 1, 1]
    hv.render(plots.comparison_hinge_plot({}))
    hv.render(plots.comparison_acceleration_plot({}))


# ------------------------------------------------------------------ comparison, table, exports
def test_bush_vs_actuator_comparison(air):
    from freeplay_app.compare_view import KindComparison, comparison_rows, modal_rows
    cmp = KindComparison(air)
    assert cmp.family_models() == {"bush": "vla-bush", "actuator": "vla-actuator"}
    # at the shared fixture's own point (Mach 0.7, 7,500 ft) the actuator's fit fails the gate (issue 15)
    with pytest.raises(ValueError, match="RFA gate failed at Mach 0.7"):
        cmp.compute()
    # a study of its own at Mach 0.5 (both kinds' fits pass there); the shared fixture is left as it is
    air = Study(run_sweep=False, **{**APP_DEFAULT, "mach": 0.5})
    runs = KindComparison(air).compute()
    assert set(runs) == {"bush", "actuator"}
    assert runs["bush"].model.name == "vla-bush" and runs["actuator"].model.name == "vla-actuator"
    np.testing.assert_allclose(runs["bush"].result.hinge, air.lco.result.hinge, rtol=0, atol=1e-12)
    rows = comparison_rows(runs)
    assert [r["quantity"] for r in rows][:4] == ["status", "LCO amplitude max|δ| (deg)", "frequency (Hz)",
                                                 "seat RMS acceleration (g)"]
    modal = modal_rows(runs)
    ok = [k for k, v in runs.items() if v.metrics.status != "diverges"]
    if ok:
        assert len(modal) == air.lco.model.n_modes and f"max |ξ| {ok[0]}" in modal[0]
        assert export.modal_extremes_csv(modal).startswith("mode,")
    hv.render(plots.comparison_hinge_plot(runs) + plots.comparison_acceleration_plot(runs))


def test_limits_csv_has_units_and_empty_cells():
    rows = [{"element_kind": "bush", "surface": "elevator", "elements": "elevator", "allowable_freeplay_deg": 0.14,
             "mach": 0.5, "altitude_ft": 13075.0, "seat_accel_rms_g": 0.41, "frequency_hz": 32.7, "note": ""},
            {"element_kind": "bush", "surface": "rudder", "elements": "rudder", "allowable_freeplay_deg": None,
             "mach": None, "altitude_ft": None, "seat_accel_rms_g": None, "frequency_hz": None,
             "note": "no LCO at the grid points"}]
    out = list(csv.reader(io.StringIO(export.limits_csv(rows))))
    assert out[0] == ["element_kind", "surface", "elements_or_freeplays", "allowable_freeplay_deg", "critical_mach",
                      "critical_altitude_ft", "seat_accel_rms_g_at_run_freeplay", "lco_frequency_hz", "note"]
    assert out[1][3] == "0.14" and out[2][3] == "" and out[2][8] == "no LCO at the grid points"


@pytest.mark.slow
def test_allowable_freeplay_table_in_the_background_is_the_cli_table():
    from freeplay_app.core.case import table_surfaces
    from freeplay_app.core.jobs import envelope_grid_points, limits_table
    from freeplay_app.limits_view import LimitsTable
    from solver.timedomain import Disturbance
    t = LimitsTable(kinds=["bush"], altitude_step_ft=15000.0, combined=False, duration_s=2.0)
    assert t.start()
    t.wait(600)
    assert not t.running and not t.error and t.status.startswith("done")
    m = models.build_cached("vla-bush")
    pts = envelope_grid_points(m, 15000.0)
    ref = limits_table(m, table_surfaces(m), pts, np.deg2rad(0.5), lambda d0: Disturbance("hinge", 2 * d0), 2.0, None,
                       combined=False)
    assert [r["surface"] for r in t.rows] == [r["surface"] for r in ref["surfaces"]] == ["aileron", "elevator",
                                                                                        "rudder"]
    for mine, theirs in zip(t.rows, ref["surfaces"]):
        assert mine["allowable_freeplay_deg"] == theirs["allowable_freeplay_deg"]
        assert mine["mach"] == theirs["mach"] and mine["altitude_ft"] == theirs["altitude_ft"]
    assert t.csv().count("\n") == 4
    # cancel stops the worker
    t2 = LimitsTable(kinds=["bush"], altitude_step_ft=2500.0, combined=True, duration_s=2.0)
    t2.start()
    t2.cancel()
    t2.wait(120)
    assert t2.status == "cancelled" and not t2.rows


def test_bad_table_settings_are_messages():
    from freeplay_app.limits_view import LimitsTable
    t = LimitsTable(kinds=[])
    t.start()
    t.wait(30)
    assert t.error == "select at least one element kind" and not t.rows


def test_page_object_of_the_aircraft(air):
    pytest.importorskip("panel")
    from freeplay_app.app import StudyApp
    app = StudyApp(study=air, sync_url=False)
    html = app.card.object
    assert "envelope point" in html and "(pilot seat)" in html and "elevator ±0.500 deg" in html
    assert app.envelope_view.layout.visible and app.w_mach.visible and not app.w_speed.visible
    assert "Flutter (p-k, matched point at 7,500 ft)" in app.flutter_header.object
    assert "fp-flutter-summary" in app.flutter_card.object and "elevator free" in app.flutter_card.object
    assert "Mach 0.70 / 7,500 ft" in app.flutter_card.object
    assert "across Mach" in app.df_header.object and "describing function vs time domain" in app.df_header.object
    assert not app.limits_view.alert.visible and app.limits_view.table.family == "vla"
    assert app.limits_view.table.param.kinds.objects == ["bush", "actuator"]
    assert app.limits_card.visible and app.compare_card.visible
    assert app.compare_card.collapsed and not app.compare_view.active
    app.compare_card.collapsed = False
    assert app.compare_view.active
    app.compare_view.cmp.wait(600)
    # at the page's point (Mach 0.7) the actuator's fit fails the RFA gate (issue 15): the section says so and
    # shows no comparison (test_bush_vs_actuator_comparison runs both kinds at Mach 0.5)
    assert app.compare_view.cmp.runs == {} and "RFA gate failed at Mach 0.7" in app.compare_view.cmp.error
