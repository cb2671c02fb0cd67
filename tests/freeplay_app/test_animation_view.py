"""freeplay_app.animation_view: the Player drives the cursor and the geometry sources, in place."""
from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from freeplay_app.animation_view import MotionView
from freeplay_app.study import Study


@pytest.fixture(scope="module")
def study():
    return Study(sweep_points=3, duration_s=3.0, run_sweep=False)


def test_nothing_is_computed_until_active(study):
    v = MotionView(study)
    assert v.motion is None and v.figures.object is None
    v.active = True
    assert v.motion is not None and v.motion.kind == "airfoil"
    assert v.player.end == v.motion.n_frames - 1
    assert v.player.interval == round(v.motion.plan.interval_ms)


def test_player_drives_cursor_and_geometry_in_place(study):
    v = MotionView(study, active=True)
    m = v.motion
    fig = v.figures.object
    main = v.sources[("section", "main")]
    flap_sources = [v.sources[("section", r)] for r in ("flap_free", "flap_contact")]
    for k in (0, 7, m.n_frames - 1):
        v.player.value = k
        i = m.sample(k)
        t = float(m.t[i])
        assert v.cursors and all(c.location == t for c in v.cursors)
        g = m.frame(k)["section"]
        np.testing.assert_array_equal(main.data["xs"][0], g["main"][0][:, 0])
        np.testing.assert_array_equal(main.data["ys"][0], g["main"][0][:, 1])
        drawn = [np.column_stack([s.data["xs"][0], s.data["ys"][0]]) for s in flap_sources if s.data["xs"]]
        assert len(drawn) == 1
        np.testing.assert_allclose(drawn[0][np.argmax(m.flap[:, 0])], m.trailing_edge(i), atol=1e-12)
        assert f'data-frame="{k}"' in v.caption.object
    # the same Bokeh models throughout: updated, not rebuilt
    assert v.figures.object is fig and v.sources[("section", "main")] is main


def test_slow_motion_replans_the_frames(study):
    v = MotionView(study, active=True)
    n10 = v.motion.n_frames
    v.player.value = 3
    v.slow_motion = 2.0
    assert v.motion.plan.slow_motion == 2.0 and v.motion.n_frames < n10
    assert v.player.end == v.motion.n_frames - 1
    assert v.player.interval == round(v.motion.plan.interval_ms)
    t = float(v.motion.t[v.motion.sample(v.player.value)])
    assert all(c.location == t for c in v.cursors)
    v.window = "whole run"
    assert v.motion.plan.start_s == 0.0 and v.history_range.start == 0.0


def test_a_new_run_updates_the_view(study):
    v = MotionView(study, active=True)
    fig, before = v.figures.object, v.motion
    old = study.lco
    study.speed_m_s = 17.0            # a new run (synchronous study)
    try:
        assert study.lco is not old
        assert v.motion is not before and v.motion.lco is study.lco
        assert v.figures.object is fig          # same kind of motion: same figures
        d, d0, ctr = v.motion.histories()["flap"]
        src = v.hist_sources[("hinge", 0)]
        np.testing.assert_allclose(src.data["y"], np.rad2deg(d[::max(1, d.size // 4000)]))
    finally:
        study.speed_m_s = 17.447


def test_gif_download(study):
    v = MotionView(study, active=True)
    buf = v._gif()
    with Image.open(io.BytesIO(buf.getvalue())) as im:
        assert im.format == "GIF" and im.n_frames == v.motion.n_frames


def test_app_has_a_motion_section_computed_when_opened():
    from freeplay_app.app import StudyApp
    app = StudyApp(study=Study(run_sweep=False, duration_s=2.0), sync_url=False)
    assert app.motion_card.collapsed and not app.motion_view.active and app.motion_view.motion is None
    app.motion_card.collapsed = False
    assert app.motion_view.active and app.motion_view.motion is not None
    assert app.motion_card in app.main_area().objects
