"""The study component without a browser: recomputation, agreement with the solver, validation."""
from __future__ import annotations

import asyncio
import math
import re
import threading

import numpy as np
import pytest

import models
from freeplay_app.cards import result_card
from freeplay_app.core.case import SURFACE_ALL
from freeplay_app.core.jobs import scale_df_curve, sweep_speeds
from freeplay_app.study import Study, StudyInputs
from solver.study import describing_function_curve, flutter_analysis, run_lco
from solver.timedomain import Disturbance

DEFAULT_DISTURBANCE = Disturbance("modal", 0.01, mode="plunge")


def on_loop(loop, fn):
    """Schedule like ``pn.state.execute``: coroutine functions as tasks, plain functions as callbacks."""
    if asyncio.iscoroutinefunction(fn):
        return loop.create_task(fn())
    return loop.call_soon(fn)


def run_async(coro_fn):
    """Run ``coro_fn()`` on a fresh event loop in its own thread (the test thread may have one running)."""
    out = {}

    def target():
        try:
            out["value"] = asyncio.run(coro_fn())
        except BaseException as exc:  # re-raised in the test thread
            out["error"] = exc
    t = threading.Thread(target=target)
    t.start()
    t.join(120)
    assert not t.is_alive(), "the event loop did not finish"
    if "error" in out:
        raise out["error"]
    return out.get("value")


@pytest.fixture(scope="module")
def study():
    """One default study shared by the read-only tests (no sweep: it is tested separately)."""
    return Study(run_sweep=False)


def direct(speed=17.447, freeplay_deg=2.12, **kw):
    # the app integrates the gated RFA (issue 15), as every study-layer run
    return run_lco(models.build_cached("airfoil"), speed, freeplay_rad=np.deg2rad(freeplay_deg),
                   disturbance=kw.pop("disturbance", DEFAULT_DISTURBANCE), duration_s=kw.pop("duration_s", 5.0),
                   fit="auto", **kw)


def same_run(a, b):
    assert a.metrics.status == b.metrics.status
    np.testing.assert_array_equal(a.result.t, b.result.t)
    np.testing.assert_allclose(a.result.hinge, b.result.hinge, rtol=0, atol=1e-12)
    assert a.metrics.amplitude_rad == pytest.approx(b.metrics.amplitude_rad, abs=1e-12)
    if math.isfinite(b.metrics.frequency_hz):
        assert a.metrics.frequency_hz == pytest.approx(b.metrics.frequency_hz, abs=1e-9)
    assert a.allowable_freeplay_rad == b.allowable_freeplay_rad or \
        a.allowable_freeplay_rad == pytest.approx(b.allowable_freeplay_rad, rel=1e-12)


def test_default_study_is_the_brief_case_and_matches_run_lco(study):
    assert (study.model, study.surface, study.speed_m_s, study.freeplay_deg) == ("airfoil", "flap", 17.447, 2.12)
    assert (study.disturbance_kind, study.disturbance_mode, study.disturbance_modal) == ("modal", "plunge", 0.01)
    same_run(study.lco, direct())
    assert study.lco.element == "flap"
    assert study.error == ""


def test_flutter_and_df_match_the_solver(study):
    m = models.build_cached("airfoil")
    f = flutter_analysis(m)
    assert study.flutter_nominal.flutter.speed_m_s == pytest.approx(f.flutter.speed_m_s, rel=1e-12)
    f0 = flutter_analysis(m, hinge_stiffness_factor=0.0)
    assert study.flutter_free.flutter.speed_m_s == pytest.approx(f0.flutter.speed_m_s, rel=1e-12)
    c = describing_function_curve(m)
    got = study.df_curve
    assert [p.speed_m_s for p in got.points] == [p.speed_m_s for p in c.points]
    np.testing.assert_allclose([p.amplitude_rad for p in got.points], [p.amplitude_rad for p in c.points],
                               rtol=1e-9)
    assert [p.stable for p in got.points] == [p.stable for p in c.points]


def test_speed_change_recomputes_the_run_exactly_once():
    s = Study(run_sweep=False)
    before = dict(s.recomputations)
    s.speed_m_s = 10.3
    assert s.recomputations == {**before, "lco": before["lco"] + 1}
    same_run(s.lco, direct(10.3))
    s.speed_m_s = 10.3           # same value: nothing to do
    assert s.recomputations["lco"] == before["lco"] + 1


def test_each_input_triggers_one_recomputation_of_what_depends_on_it():
    s = Study(run_sweep=True, sweep_points=3)
    r0 = dict(s.recomputations)
    assert r0 == {"lco": 1, "flutter": 1, "df": 1, "sweep": 1}
    s.freeplay_deg = 1.5                       # run and sweep; the DF curve is rescaled, not recomputed
    assert s.recomputations == {"lco": 2, "flutter": 1, "df": 1, "sweep": 2}
    s.formulation = "offset-moment"
    assert s.recomputations == {"lco": 3, "flutter": 1, "df": 1, "sweep": 3}
    s.duration_s = 3.0
    assert s.recomputations == {"lco": 4, "flutter": 1, "df": 1, "sweep": 4}
    s.speed_m_s = 12.0                         # the sweep does not depend on the current speed
    assert s.recomputations == {"lco": 5, "flutter": 1, "df": 1, "sweep": 4}
    same_run(s.lco, direct(12.0, 1.5, formulation="offset-moment", duration_s=3.0))
    assert len(s.sweep) == 3 and s.sweep_done == 3 == s.sweep_total


def test_param_update_of_several_inputs_is_one_recomputation():
    s = Study(run_sweep=False)
    n = s.recomputations["lco"]
    s.param.update(speed_m_s=12.0, freeplay_deg=1.0, duration_s=4.0)
    assert s.recomputations["lco"] == n + 1
    same_run(s.lco, direct(12.0, 1.0, duration_s=4.0))


def test_df_curve_follows_the_freeplay_without_recomputation():
    s = Study(run_sweep=False)
    s.freeplay_deg = 1.0
    c = describing_function_curve(models.build_cached("airfoil"), freeplay_rad=np.deg2rad(1.0))
    np.testing.assert_allclose([p.amplitude_rad for p in s.df_curve.points], [p.amplitude_rad for p in c.points],
                               rtol=1e-9)
    assert s.df_curve.freeplay_rad == pytest.approx(np.deg2rad(1.0))
    assert s.recomputations["df"] == 1
    again = scale_df_curve(s.df_curve, np.deg2rad(2.0))
    assert again.points[0].amplitude_rad == pytest.approx(2 * s.df_curve.points[0].amplitude_rad)


def test_sweep_points_match_run_lco():
    s = Study(sweep_points=3)
    speeds = sweep_speeds(s.info.speed_range_m_s, 3)
    assert [p.speed_m_s for p in s.sweep] == pytest.approx(list(speeds))
    for p in s.sweep:
        ref = direct(p.speed_m_s)
        assert p.status == ref.metrics.status
        assert p.amplitude_rad == pytest.approx(ref.metrics.amplitude_rad, abs=1e-12)


def test_out_of_range_and_nan_are_rejected_and_the_last_result_stays():
    s = Study(run_sweep=False)
    good = s.lco
    with pytest.raises(ValueError, match="speed_m_s"):
        s.speed_m_s = 45.0
    with pytest.raises(ValueError):
        s.freeplay_deg = float("nan")
    assert s.lco is good
    assert not s.apply(speed_m_s=float("nan"))
    assert "Airspeed V (m/s)" in s.error and "finite" in s.error and "last good result" in s.error
    assert s.lco is good
    assert not s.apply(speed_m_s="45")
    assert "45" in s.error and "0 to 30" in s.error
    assert not s.apply(speed_m_s="fast")
    assert "must be a number" in s.error
    assert s.lco is good and s.speed_m_s == 17.447
    assert s.apply(speed_m_s="10.3") and s.error == ""
    assert s.lco.speed_m_s == 10.3


def test_solver_errors_become_messages():
    s = Study(run_sweep=False)
    good = s.lco
    s.disturbance_kind = "modal"
    s.param.disturbance_mode.objects = ["plunge", "pitch", "flap", "bogus"]   # a mode the model does not have
    s.disturbance_mode = "bogus"
    assert s.error and "Traceback" not in s.error
    assert s.lco is good


def test_diverging_case_is_explained_by_the_flutter_speed():
    s = Study(run_sweep=False)
    s.speed_m_s = 25.0
    card = result_card(s.lco, s.flutter_nominal)
    vf = flutter_analysis(models.build_cached("airfoil")).flutter.speed_m_s
    assert 25.0 > vf
    assert s.lco.metrics.status == "diverges" and card["status"] == "diverges"
    assert card["explanation"] == f"flutters at nominal stiffness: flutter speed {vf:.1f} m/s"
    assert card["flutter_speed"] == f"{vf:.1f} m/s"


def test_card_strings_have_units(study):
    card = study.card()
    assert card["status"] == "LCO"
    m = study.lco.metrics
    assert card["amplitude_deg"] == f"{np.rad2deg(m.amplitude_rad):.3f} deg"
    assert card["frequency_hz"].endswith(" Hz") and card["acceleration_rms_g"].startswith(f"{m.acceleration_rms_g:.4f} g")
    assert card["allowable_freeplay_deg"] == f"{np.rad2deg(study.lco.allowable_freeplay_rad):.3f} deg"
    assert re.fullmatch(r"\d+ ms", card["run_time"])
    assert result_card(None)["status"] == "—"


def test_zero_freeplay_is_refused_by_the_rule_of_every_front_end():
    """δ0 = 0 is the linear system (its flutter analysis is on the page): the studied surface needs
    freeplay > 0, in the app as on the command line (freeplay_app.core.rules)."""
    s = Study(run_sweep=False, speed_m_s=10.0)
    good = s.lco
    s.freeplay_deg = 0.0
    assert "Freeplay" in s.error and ">= 1e-06" in s.error and s.lco is good


def test_element_kind_is_disabled_with_the_reason(study):
    assert study.param.element_kind.constant
    assert study.info.kinds_available == ("bush",)
    assert "actuator" in study.info.kind_note and "not available" in study.info.kind_note
    assert study.param.surface.objects == ["flap"]          # no "all" with one surface


def test_model_change_adapts_and_recomputes_once():
    s = Study(run_sweep=False)
    s.speed_m_s = 12.0
    r = dict(s.recomputations)
    s.model = "airfoil-conner"
    assert s.recomputations == {**r, "lco": r["lco"] + 1, "flutter": r["flutter"] + 1, "df": r["df"] + 1}
    assert s.speed_m_s == 17.447 and s.surface == "flap"
    ref = run_lco(models.build_cached("airfoil-conner"), 17.447, freeplay_rad=np.deg2rad(2.12),
                  disturbance=DEFAULT_DISTURBANCE, fit="auto")
    same_run(s.lco, ref)


def test_two_surface_model_all_and_single(fake_registry):
    s = Study(registry=fake_registry, model="two-surface", run_sweep=False)
    assert s.param.surface.objects == ["flap", "pitch", SURFACE_ALL]
    model = fake_registry.build_cached("two-surface")
    # one surface: only it has freeplay
    s.surface = "pitch"
    s.freeplay_deg = 0.8
    assert dict(s.inputs().freeplay_rad) == {"flap": 0.0, "pitch": pytest.approx(np.deg2rad(0.8))}
    same_run(s.lco, run_lco(model, 17.447, freeplay_rad={"flap": 0.0, "pitch": float(np.deg2rad(0.8))},
                            disturbance=DEFAULT_DISTURBANCE, element="pitch", fit="auto"))
    # all: each surface its own freeplay
    s.surface = SURFACE_ALL
    s.freeplay_by_surface_deg = {"flap": 2.0, "pitch": 0.3}
    inp = s.inputs()
    assert inp.element == "flap"
    fp = {"flap": float(np.deg2rad(2.0)), "pitch": float(np.deg2rad(0.3))}
    assert dict(inp.freeplay_rad) == pytest.approx(fp)
    same_run(s.lco, run_lco(model, 17.447, freeplay_rad=fp, disturbance=DEFAULT_DISTURBANCE, element="flap",
                            fit="auto"))


def test_envelope_model_uses_mach_and_altitude(fake_registry, fake_atmosphere):
    s = Study(registry=fake_registry, model="envelope", atmosphere=fake_atmosphere, run_sweep=False)
    assert (s.mach, s.altitude_ft) == (0.05, 0.0)
    assert s.param.mach.bounds == (0.01, 0.06) and s.param.altitude_ft.bounds == (0.0, 10000.0)
    s.param.update(mach=0.04, altitude_ft=2000.0)
    v, rho = fake_atmosphere(0.04, 2000.0)
    inp = s.inputs()
    assert inp.speed_m_s == pytest.approx(v) and inp.density_kg_m3 == pytest.approx(rho)
    assert s.lco.speed_m_s == pytest.approx(v) and s.lco.density_kg_m3 == pytest.approx(rho)
    with pytest.raises(ValueError):
        s.mach = 0.5                               # outside the Mach range
    assert not s.apply(altitude_ft=9000.0, mach=0.06)   # inside the ranges, outside the polygon
    assert "outside the flight envelope" in s.error


def test_inputs_are_hashable_keys():
    s = Study(run_sweep=False)
    inp = s.inputs()
    assert isinstance(inp, StudyInputs)
    assert hash(inp.key("lco")) == hash(s.inputs().key("lco"))
    assert inp.key("sweep") == s.inputs().key("sweep")


def test_background_mode_supersedes_stale_work():
    async def scenario():
        loop = asyncio.get_running_loop()
        s = Study(dispatch=lambda fn: on_loop(loop, fn), run_sweep=False)

        async def idle():
            for _ in range(500):
                await asyncio.sleep(0.01)
                if not s.pending:
                    return
            raise AssertionError("background work did not finish")
        await idle()
        first = s.lco
        n = s.recomputations["lco"]
        for v in (9.0, 10.0, 11.0, 12.0, 13.0):   # a drag: only the last value matters
            s.speed_m_s = v
        await idle()
        assert s.lco is not first and s.lco.speed_m_s == 13.0
        assert s.recomputations["lco"] - n <= 2        # the one running when the drag started, then the last
        same_run(s.lco, direct(13.0))
        return s
    run_async(scenario)


def test_deferred_sweep_starts_on_resume():
    calls = []

    async def scenario():
        loop = asyncio.get_running_loop()
        s = Study(dispatch=lambda fn: calls.append(on_loop(loop, fn)), defer=True, sweep_points=3)
        assert s.lco is not None and s.df_curve is not None and s.sweep == []   # fast results inline
        assert s.sweep_total == 3 and s.sweep_done == 0
        s.resume()
        for _ in range(1000):
            await asyncio.sleep(0.01)
            if not s.pending:
                break
        assert s.sweep_done == 3 and len(s.sweep) == 3
    run_async(scenario)
    assert calls


def test_a_model_that_cannot_be_built_is_reported_and_undone(fake_registry):
    s = Study(registry=fake_registry, run_sweep=False)
    good = s.lco
    s.model = "broken"
    assert s.model == "airfoil" and s.lco is good
    assert "broken could not be built" in s.error and "under construction" in s.error
    s.speed_m_s = 12.0
    assert s.error == "" and s.lco.speed_m_s == 12.0


def test_bush_and_actuator_registry_pair_is_one_model_with_a_kind_selector(fake_registry):
    s = Study(registry=fake_registry, model="pair-bush", run_sweep=False, duration_s=1.0)
    assert s.info.kinds_available == ("bush", "actuator") and not s.param.element_kind.constant
    assert s.element_kind == "bush" and s.lco.model.elements[0].kind == "bush"
    s.element_kind = "actuator"
    assert s.model == "pair-actuator" and s.element_kind == "actuator"
    assert s.lco.model.elements[0].kind == "actuator" and s.lco.result.integrator == "exponential"
    assert s.param.formulation.constant and s.formulation == "equivalent-stiffness"
    s.element_kind = "bush"
    assert s.model == "pair-bush" and s.lco.model.elements[0].kind == "bush"


def test_model_and_values_in_one_batch_keep_the_values():
    s = Study(run_sweep=False)
    s.param.update(model="airfoil-conner", speed_m_s=12.0, freeplay_deg=1.0)
    assert (s.model, s.speed_m_s, s.freeplay_deg) == ("airfoil-conner", 12.0, 1.0)
    assert s.lco.speed_m_s == 12.0 and s.lco.model.name == "airfoil-conner"


def test_background_model_switch_builds_off_the_event_loop(fake_registry):
    async def scenario():
        loop = asyncio.get_running_loop()
        s = Study(registry=fake_registry, dispatch=lambda fn: on_loop(loop, fn), run_sweep=False)
        for _ in range(500):
            await asyncio.sleep(0.01)
            if not s.pending:
                break
        s.model = "broken"                      # built in the background, fails, is undone
        assert s.model == "broken"              # not yet: the build has not run
        for _ in range(500):
            await asyncio.sleep(0.01)
            if s.model == "airfoil" and s.error:
                break
        assert s.model == "airfoil" and "could not be built" in s.error
        s.model = "two-surface"
        for _ in range(500):
            await asyncio.sleep(0.01)
            if s.lco is not None and s.lco.model.name == "two-surface" and not s.pending:
                break
        assert s.param.surface.objects == ["flap", "pitch", "all"] and s.error == ""
    run_async(scenario)


def test_card_shows_the_df_amplitude_beside_the_time_domain_one():
    from freeplay_app.cards import df_amplitude_text
    s = Study(run_sweep=False)
    card = s.card()
    v = min({p.speed_m_s for p in s.df_curve.points}, key=lambda x: abs(x - s.lco.speed_m_s))
    stable = [np.rad2deg(p.amplitude_rad) for p in s.df_curve.points if p.speed_m_s == v and p.stable]
    assert stable and card["df_amplitude_deg"].startswith(f"{stable[0]:.3f}")
    assert df_amplitude_text(None, 10.0) == "" and df_amplitude_text(s.df_curve, 1e4) == ""


def test_a_result_being_computed_is_not_computed_again_by_a_second_caller():
    """The server's warm-up and the first session ask for the same result at once: it is computed once."""
    import threading
    from freeplay_app import study as study_module
    cache, calls, started, release = {}, [], threading.Event(), threading.Event()
    model = object()

    def fn():
        calls.append(1)
        started.set()
        release.wait(30)
        return "value"

    out = []
    first = threading.Thread(target=lambda: out.append(study_module._cached(cache, 4, "k", model, fn)))
    first.start()
    assert started.wait(30)
    second = threading.Thread(target=lambda: out.append(study_module._cached(cache, 4, "k", model, fn)))
    second.start()
    second.join(0.5)                     # (time for it to reach the cache: it then waits, not computes)
    release.set()
    first.join(30)
    second.join(30)
    assert out == ["value", "value"] and len(calls) == 1


def test_a_change_does_not_wait_for_a_stale_sweep_run(monkeypatch):
    """A freeplay change while a sweep run of the old freeplay is in flight: the new run starts (on the
    study lane's other thread) and is published while the stale sweep run is still running."""
    from freeplay_app import study as study_module
    real, gate, started = study_module._sweep_job, threading.Event(), threading.Event()

    def held_sweep(model, inp, speed_m_s, gaf_mach=None):
        started.set()
        gate.wait(60)
        return real(model, inp, speed_m_s, gaf_mach)
    monkeypatch.setattr(study_module, "_sweep_job", held_sweep)

    async def scenario():
        loop = asyncio.get_running_loop()
        s = Study(dispatch=lambda fn: on_loop(loop, fn), sweep_points=3)
        for _ in range(3000):
            await asyncio.sleep(0.01)
            if started.is_set():
                break
        assert started.is_set() and s.lco is not None
        first = s.lco
        s.freeplay_deg = 1.7                         # the sweep run in flight is now stale
        for _ in range(3000):
            await asyncio.sleep(0.01)
            if s.lco is not first:
                break
        held = not gate.is_set()
        gate.set()
        assert held and s.lco is not first           # published while the stale run was still held
        assert math.isclose(np.rad2deg(s.lco.model.element(s.lco.element).freeplay_rad), 1.7)
        for _ in range(3000):
            await asyncio.sleep(0.01)
            if not s.pending:
                break
        assert s.sweep_done == 3 and s.sweep_total == 3   # the new freeplay's sweep, complete
        s.close()
    run_async(scenario)
