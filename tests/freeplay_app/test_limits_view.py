"""The allowable-freeplay view feeding the envelope map (freeplay_app/limits_view.py → envelope_view.py), no browser:
the point events of the table become sweep rows, the heat layer draws them, publication is throttled, and the rows
follow the study's model and surface."""
from __future__ import annotations

import concurrent.futures
import math

import holoviews as hv
import numpy as np
import pytest

pytest.importorskip("panel")

from freeplay_app import sweep_map                                          # noqa: E402
from freeplay_app.core.sweep import CASE_FIELDS, OUTPUTS, analysis_outputs  # noqa: E402
from freeplay_app.envelope_view import FLUTTER_COLOUR, LIMITS_SOURCE, EnvelopeView  # noqa: E402
from freeplay_app.limits_view import LimitsView, _LiveRows, map_row         # noqa: E402
from freeplay_app.study import APP_DEFAULT, Study                           # noqa: E402


@pytest.fixture(scope="module")
def study():
    return Study(run_sweep=False, **APP_DEFAULT)


def point_event(surface, mach, altitude_ft, allowable, done=1, total=4):
    """A ``"point"`` event as freeplay_app.core.jobs.limits_table sends it (the run that arrived in ``point``)."""
    run = {"mach": mach, "altitude_ft": altitude_ft, "speed_m_s": 200.0, "density_kg_m3": 1.0, "gaf_mach": mach,
           "label": "", "allowable_freeplay_deg": allowable, "allowable_status": "lco" if allowable else "decays",
           "allowable_seat_accel_rms_g": None if allowable is None else 0.06 / allowable,
           "allowable_frequency_hz": 12.0, "allowable_hinge_amplitude_deg": 1.0, "allowable_hinge_moment_nm": 5.0}
    return {"kind": "point", "surface": surface, "done": done, "total": total, "allowable_freeplay_deg": allowable,
            "critical": {"mach": mach, "altitude_ft": altitude_ft}, "seat_accel_rms_g": None, "frequency_hz": None,
            "point": run}


def heat_cells(view: EnvelopeView) -> list:
    """The heat layer the envelope map draws now: (mach, altitude_ft, value) of each coloured cell."""
    layer = sweep_map.heat_layer(*view.sweep_pipe.data)
    return sorted(zip(layer.dimension_values("m"), layer.dimension_values("h"), layer.dimension_values("value")))


def test_a_point_event_is_a_sweep_row_of_the_allowable_analysis():
    ev = point_event("elevator", 0.5, 5000.0, 0.25)
    r = map_row("vla-bush", "bush", 0.5, 3.0, ev)
    sweep_columns = set(CASE_FIELDS) | set(analysis_outputs(["allowable"])) | {"status", "error"}
    assert set(r) <= sweep_columns                                   # the columns of a `freeplay sweep` row
    assert set(OUTPUTS["allowable"]) <= set(r)
    assert (r["model"], r["element_kind"], r["surface"], r["mach"], r["altitude_ft"]) == \
        ("vla-bush", "bush", "elevator", 0.5, 5000.0)
    assert r["allowable_freeplay_deg"] == 0.25 and r["allowable_seat_accel_rms_g"] == pytest.approx(0.24)
    assert r["freeplay_deg"] == 0.5 and r["status"] == "ok"
    live = _LiveRows("bush", "vla-bush", 0.5, 3.0)
    live.add(ev)
    live.add(point_event("elevator", 0.7, 5000.0, None, done=2))
    live.add(point_event("elevator", 0.5, 5000.0, 0.3, done=3))     # the same point again: replaced, not doubled
    assert [(m["mach"], m["allowable_freeplay_deg"]) for m in live.map_rows()] == [(0.5, 0.3), (0.7, None)]
    assert live.rows()[0]["allowable_freeplay_deg"] == 0.3           # the table's provisional row is unchanged


def test_live_rows_reach_the_heat_layer_throttled_and_follow_the_study(study):
    env = EnvelopeView(study, start_map=False)
    view = LimitsView(study, envelope=env, map_publish_s=30.0)
    t = view.table
    sent = []
    real = env.set_sweep_rows
    env.set_sweep_rows = lambda rows, source="sweep", cell=None: (sent.append(len(rows)), real(rows, source, cell))
    live = _LiveRows("bush", "vla-bush", 0.5, 3.0)
    rows = []
    t.param.update(running=True, map_cells={"vla-bush": (0.2, 2500.0)})
    for i, (s, m, h, a) in enumerate([("elevator", 0.5, 0.0, 0.2), ("rudder", 0.5, 0.0, 0.9),
                                      ("elevator", 0.7, 0.0, None), ("elevator", 0.7, 2500.0, 0.15)]):
        live.add(point_event(s, m, h, a, done=i + 1))
        rows = live.map_rows()
        t._map_partial = list(rows)                 # what the worker thread leaves ...
        t.map_rows = list(rows)                     # ... and poll() publishes while the table runs
    # four arrivals while running: the first was sent, the rest wait for map_publish_s
    assert sent[-1] == 1 and env.sweep_rows(LIMITS_SOURCE) and len(env.sweep_rows(LIMITS_SOURCE)) == 1
    t.running = False
    view.card.tick()                                   # the table stopped: what waited is sent at once
    assert len(env.sweep_rows(LIMITS_SOURCE)) == 4 and sent.count(4) == 1
    # the map shows the allowable freeplay of the study's surface (elevator), in cells of the table's grid
    assert env.colour.visible and env.colour.value == (LIMITS_SOURCE, "allowable_freeplay_deg")
    assert heat_cells(env) == [(0.5, 0.0, 0.2), (0.7, 2500.0, 0.15)]
    layer = sweep_map.heat_layer(*env.sweep_pipe.data)
    x0, x1 = layer.dimension_values(0)[0], layer.dimension_values(2)[0]
    assert x1 - x0 == pytest.approx(0.2)
    assert 'data-cells="2"' in env.colour_text.object and "2 of 3 points" in env.colour_text.object
    hv.render(env.pane.object)
    # the RMS seat acceleration at the run freeplay, from the same rows
    env.colour.value = (LIMITS_SOURCE, "allowable_seat_accel_rms_g")
    assert [round(v, 6) for *_, v in heat_cells(env)] == [round(0.06 / 0.2, 6), round(0.06 / 0.15, 6)]
    # the study's surface selects the surface; another kind of the family shows none of the bush rows
    study.surface = "rudder"
    try:
        assert heat_cells(env) == [(0.5, 0.0, pytest.approx(0.06 / 0.9))]
    finally:
        study.surface = "elevator"
    # a new table clears the map at once (not after map_publish_s)
    t.param.update(running=True, map_rows=[])
    assert env.sweep_rows(LIMITS_SOURCE) == [] and env.colour.value == FLUTTER_COLOUR and not env.colour.visible
    assert env.sweep_pipe.data == ([], None, None)


def test_rows_of_another_model_are_not_drawn(study):
    env = EnvelopeView(study, start_map=False)
    env.set_sweep_rows([map_row("vla-actuator", "actuator", 0.5, 3.0, point_event("elevator", 0.5, 0.0, 0.4))],
                       LIMITS_SOURCE)
    assert env.colour.value == (LIMITS_SOURCE, "allowable_freeplay_deg") and heat_cells(env) == []
    assert "no points of vla-bush / elevator" in env.colour_text.object


@pytest.mark.slow
def test_a_small_table_fills_the_map_with_its_runs(study):
    """A real (small) table: every run of every surface is a map row, equal to the table's own point list."""
    import models
    from freeplay_app.core.jobs import envelope_grid_points
    env = EnvelopeView(study, start_map=False)
    view = LimitsView(study, envelope=env)
    t = view.table
    t._executor = concurrent.futures.ThreadPoolExecutor(1)
    t.param.update(kinds=["bush"], altitude_step_ft=15000.0, duration_s=0.5, combined=False)
    assert view.table.start()
    t.wait(600)
    view.card.tick()
    assert not t.error and t.status.startswith("done"), t.status
    grid = envelope_grid_points(models.build_cached("vla-bush"), 15000.0)
    rows = env.sweep_rows(LIMITS_SOURCE)
    assert len(rows) == 3 * len(grid) == len(t.map_rows)           # aileron, elevator, rudder at every point
    assert {(r["mach"], r["altitude_ft"]) for r in rows} == {(p.flight_mach, p.altitude_ft) for p in grid}
    # each surface's table row is the minimum of its map rows
    for row in t.rows:
        mine = [r["allowable_freeplay_deg"] for r in rows if r["surface"] == row["surface"]
                and r["allowable_freeplay_deg"] is not None]
        assert (min(mine) if mine else None) == row["allowable_freeplay_deg"]
        crit = [r for r in rows if r["surface"] == row["surface"] and r["allowable_freeplay_deg"] == min(mine)]
        assert (crit[0]["mach"], crit[0]["altitude_ft"]) == (row["mach"], row["altitude_ft"])
        # homogeneity in δ0: allowable = δ0 · 0.12 g / a_rms at every run with an LCO
        for r in rows:
            if r["surface"] == row["surface"] and r["allowable_freeplay_deg"] is not None:
                assert r["allowable_freeplay_deg"] == pytest.approx(0.5 * 0.12 / r["allowable_seat_accel_rms_g"])
    cells = heat_cells(env)
    elev = [r for r in rows if r["surface"] == "elevator" and r["allowable_freeplay_deg"] is not None]
    assert len(cells) == len(elev) > 0
    assert all(math.isfinite(v) for *_, v in cells)
    assert sorted(np.round([v for *_, v in cells], 12)) == sorted(np.round([r["allowable_freeplay_deg"]
                                                                             for r in elev], 12))
