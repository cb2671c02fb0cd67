"""freeplay_app.core.motion: the frames are the run's states drawn (airfoil section, VLA stick model)."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from freeplay_app.core.case import Case
from freeplay_app.core.jobs import lco as lco_job
from freeplay_app.core.motion import (AUTO_DEFLECTION_FRACTION, AircraftMotion, AirfoilMotion, aircraft_mode_shapes,
                                      frame_plan, motion_of, nice_scale)


@pytest.fixture(scope="module")
def airfoil_run():
    return lco_job(Case(model="airfoil", speed_m_s=17.447, freeplay_deg=2.12, duration_s=3.0)).study


@pytest.fixture(scope="module")
def offset_run():
    return lco_job(Case(model="airfoil", speed_m_s=17.447, freeplay_deg=2.12, gap_offset_deg=0.7,
                        duration_s=1.5)).study


@pytest.fixture(scope="module")
def vla_run():
    return lco_job(Case(model="vla-bush", surface="elevator", mach=0.5, altitude_ft=13075.0, freeplay_deg=0.4,
                        duration_s=1.0)).study


# ---------------------------------------------------------------- frame plan
def test_frame_plan_speed_is_the_slow_motion_factor():
    t = np.arange(0, 2.0 + 1e-9, 1e-3)
    for slow in (1.0, 7.0, 10.0, 100.0):
        p = frame_plan(t, 0.5, 1.5, slow)
        dt_frames = np.diff(t[p.indices])
        assert np.allclose(dt_frames, p.stride * 1e-3)
        assert p.interval_ms == pytest.approx(1e3 * p.stride * 1e-3 * slow)
        assert p.start_s >= 0.5 - 1e-12 and p.end_s <= 1.5 + 1e-12
        assert p.indices[0] == 500
    assert frame_plan(t, slow_motion=1.0).stride == 40          # 40 ms of wall clock = 40 samples
    assert frame_plan(t, 0.0, 1.0, slow_motion=100.0).stride == 1


def test_frame_plan_is_bounded_and_refuses_bad_input():
    t = np.arange(0, 10.0, 1e-4)
    p = frame_plan(t, slow_motion=100.0, max_frames=500)
    assert p.n_frames <= 500 and p.note and "500" in p.note
    assert p.interval_ms == pytest.approx(1e3 * p.stride * 1e-4 * 100.0)
    with pytest.raises(ValueError, match="slow_motion"):
        frame_plan(t, slow_motion=0.0)
    with pytest.raises(ValueError, match="no samples"):
        frame_plan(t, 20.0, 30.0)


def test_nice_scale_ladder():
    assert [nice_scale(x) for x in (1.0, 1.9, 2.0, 4.99, 5.0, 73.0, 0.013)] == [1, 1, 2, 2, 5, 50, 0.01]


# ---------------------------------------------------------------- airfoil
def _closed_form(b, a, c, h, al, be):
    """Leading edge, hinge and trailing edge of the section (x aft from mid-chord, z up; h down +,
    α nose up, β trailing edge down relative to the airfoil)."""
    xea = a * b
    le = (xea + (-b - xea) * math.cos(al), -h - (-b - xea) * math.sin(al))
    hinge = (xea + (c - a) * b * math.cos(al), -h - (c - a) * b * math.sin(al))
    te = (hinge[0] + (1 - c) * b * math.cos(al + be), hinge[1] - (1 - c) * b * math.sin(al + be))
    return np.array(le), np.array(hinge), np.array(te)


def test_airfoil_frames_match_the_time_histories(airfoil_run):
    st = airfoil_run
    m = motion_of(st)
    assert isinstance(m, AirfoilMotion)
    meta = st.model.meta
    b, a, c = meta["semichord_m"], meta["elastic_axis_a"], meta["hinge_c"]
    r = st.result
    # the first frame is the start of the converged window
    assert m.plan.start_s == pytest.approx(st.metrics.window_start_s, abs=r.t[1] - r.t[0])
    for k in (0, m.n_frames // 3, m.n_frames - 1):
        i = m.sample(k)
        h, al, be = (float(r.output(n)[i]) for n in ("plunge", "pitch", "flap"))
        assert be == pytest.approx(float(r.hinge_of("flap")[i]), abs=1e-15)     # δ = β for this model
        le, hinge, te = _closed_form(b, a, c, h, al, be)
        g = m.frame(k)["section"]
        np.testing.assert_allclose(m.trailing_edge(i), te, atol=1e-12)
        main = g["main"][0]
        np.testing.assert_allclose(main[np.argmin(np.abs(main[:, 0] - le[0]) + np.abs(main[:, 1] - le[1]))], le,
                                   atol=1e-12)
        np.testing.assert_allclose(g["gap"][0][0], hinge, atol=1e-12)     # the wedge's apex is the hinge
        # the section is drawn to scale: chord 2b, trailing edge (1 - c) b behind the hinge
        assert np.linalg.norm(te - hinge) == pytest.approx((1 - c) * b, rel=1e-12)
    # a frame is not the same picture at every instant: the geometry moves with the states
    assert not np.allclose(m.trailing_edge(m.sample(0)), m.trailing_edge(m.sample(m.n_frames // 3)))


def test_airfoil_whole_run_starts_at_the_initial_state(airfoil_run):
    m = motion_of(airfoil_run, window="whole run")
    assert m.sample(0) == 0 and m.t[0] == 0.0
    r = airfoil_run.result
    meta = airfoil_run.model.meta
    _, _, te = _closed_form(meta["semichord_m"], meta["elastic_axis_a"], meta["hinge_c"],
                            *(float(r.output(n)[0]) for n in ("plunge", "pitch", "flap")))
    np.testing.assert_allclose(m.trailing_edge(0), te, atol=1e-12)
    # the disturbance (the airfoil's default: an initial plunge) is in the first picture
    assert airfoil_run.disturbance.kind == "modal" and float(r.output("plunge")[0]) == airfoil_run.disturbance.amplitude
    assert m.trailing_edge(0)[1] == pytest.approx(-airfoil_run.disturbance.amplitude, abs=1e-15)


def test_airfoil_gap_is_drawn_at_the_hinge_with_its_offset(offset_run):
    st = offset_run
    m = motion_of(st, window="whole run")
    e = st.result.state_space.model.element("flap")
    d0, ctr = e.freeplay_rad, e.gap_center_rad
    assert ctr == pytest.approx(math.radians(0.7))
    seen = set()
    for k in range(0, m.n_frames, 7):
        i = m.sample(k)
        g = m.frame(k)["section"]
        al = float(st.result.output("pitch")[i])
        wedge = g["gap"][0]
        apex = wedge[0]
        # edge angles, clockwise from the body's x axis (trailing edge down +), in the airfoil's frame
        angles = [math.atan2(-(p[1] - apex[1]), p[0] - apex[0]) - al for p in (wedge[1], wedge[-1])]
        assert angles == pytest.approx([ctr - d0, ctr + d0], abs=1e-12)
        inside = abs(float(st.result.hinge_of("flap")[i]) - ctr) < d0
        assert bool(g["flap_free"]) == inside and bool(g["flap_contact"]) == (not inside)
        seen.add(inside)
    assert seen == {True, False}           # the LCO crosses the gap: both states are drawn


def test_a_model_without_section_geometry_is_refused(airfoil_run):
    st = airfoil_run
    model = st.result.state_space.model
    bare = replace(model, meta={k: v for k, v in model.meta.items() if k != "hinge_c"})
    fake = replace(st, result=replace(st.result, state_space=replace(st.result.state_space, model=bare)))
    with pytest.raises(ValueError, match="hinge_c"):
        AirfoilMotion(fake)


# ---------------------------------------------------------------- aircraft
def test_aircraft_points_move_by_the_mode_shapes_times_q(vla_run):
    st = vla_run
    m = motion_of(st)
    assert isinstance(m, AircraftMotion)
    structure, basis = aircraft_mode_shapes(st.result.state_space.model)
    tip = structure.beam_lines["elevator"][-1]
    phi_tip = structure.grid_modes([tip])[0, :3, :] @ basis          # (3, n_model_modes)
    # the tip grid is a point of the elevator's beam line part
    part = next(p for p in m.stick.parts if p[0] == "elevator" and p[1] == "structure")
    j = part[2][-1]
    np.testing.assert_allclose(m.stick.points[j], structure.grids[tip])
    n = st.result.state_space.n_modes
    for k in (0, m.n_frames // 2):
        i = m.sample(k)
        q = st.result.x[:n, i]
        u = phi_tip @ q
        np.testing.assert_allclose(m.displacement(i)[j], u, rtol=1e-10, atol=1e-15)
        p = m.stick.points[j] + m.scale * u
        g = m.frame(k)
        np.testing.assert_allclose(g["top"]["structure"][[q[0] for q in m.stick.parts if q[1] == "structure"]
                                                         .index("elevator")][-1], [p[1], -p[0]], atol=1e-12)
        np.testing.assert_allclose(g["side"]["structure"][[q[0] for q in m.stick.parts if q[1] == "structure"]
                                                          .index("elevator")][-1], [p[0], p[2]], atol=1e-12)
    # the hinge rotation of the time history is the model's own output row on the same q
    i = m.sample(0)
    np.testing.assert_allclose(st.result.output("hinge_elevator")[i],
                               structure.output("hinge_elevator").row @ basis @ st.result.x[:n, i], rtol=1e-9)


def test_aircraft_highlights_the_surface_in_freeplay(vla_run):
    m = motion_of(vla_run)
    assert m.freeplay_elements == ["elevator"]
    seen = set()
    for k in range(0, m.n_frames, 5):
        g = m.frame(k)["top"]
        assert len(g["freeplay"]) + len(g["freeplay_contact"]) == 1
        inside = m.inside_gap("elevator", m.sample(k))
        assert bool(g["freeplay"]) == inside
        seen.add(inside)
        # the other control surfaces are drawn plain
        assert len(g["control"]) == len([p for p in m.stick.parts if p[1] == "control"]) - 1
    assert seen == {True, False}


def test_aircraft_deflection_scale_auto_and_user(vla_run):
    m = motion_of(vla_run)
    u = np.array([np.linalg.norm(m.displacement(i), axis=1).max() for i in m.plan.indices]).max()
    target = AUTO_DEFLECTION_FRACTION * m.stick.span_m
    assert target / 2.5 < m.scale * u <= target * (1 + 1e-9)
    assert "deflection ×" in m.caption(0)
    m.set_scale(3.0)
    i = m.sample(1)
    np.testing.assert_allclose(m.geometry(i)["rear"]["structure"][0],
                               (m.stick.points + 3.0 * m.displacement(i))[m.stick.parts[0][2]][:, [1, 2]])
    with pytest.raises(ValueError, match="deflection_scale"):
        m.set_scale(0.0)


def test_aircraft_mode_shapes_are_checked_against_the_model(vla_run):
    model = vla_run.result.state_space.model
    outs = list(model.outputs)
    outs[0] = replace(outs[0], row=outs[0].row * 1.01)
    with pytest.raises(ValueError, match="do not match"):
        aircraft_mode_shapes(replace(model, outputs=outs))
    with pytest.raises(ValueError, match="no stick model"):
        aircraft_mode_shapes(replace(model, meta={**model.meta, "kind": "wing"}))
