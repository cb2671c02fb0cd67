"""Plots, exports and the Panel page object, without a browser."""
from __future__ import annotations

import csv
import io

import numpy as np
import pytest
from bokeh.document import Document
from bokeh.models import ColumnDataSource, Legend

from freeplay_app import export, plot_data
from freeplay_app.figures import StudyFigures
from freeplay_app.core import envelope
from freeplay_app.study import Study
from solver.describing_function import DfPoint
from solver.study import DfCurve


@pytest.fixture(scope="module")
def study():
    return Study(sweep_points=4)


def test_freeplay_app_package_does_not_import_panel():
    import subprocess
    import sys
    code = "import sys, freeplay_app; print(any(m == 'panel' or m.startswith('panel.') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_study_module_does_not_import_panel():
    import subprocess
    import sys
    code = ("import sys, freeplay_app.study, freeplay_app.export; "
            "print(sorted(m for m in ('panel', 'holoviews', 'bokeh') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def _figures(lco=None, study=None, **kw):
    figs = StudyFigures(None if lco is None else lco.model, **kw)
    figs.set_run(lco)
    if study is not None:
        figs.set_df(study.df_curve)
        figs.set_sweep(study.sweep)
        figs.set_flutter(study.flutter_nominal, study.flutter_free)
    return figs


def test_figures_render_with_and_without_a_result(study):
    from bokeh.embed import file_html
    from bokeh.resources import CDN
    for figs in (_figures(), _figures(study.lco, study)):
        assert len(figs.figures) == 7
        assert file_html(figs.layout(), CDN, "x").lstrip().lower().startswith("<!doctype html>")


def test_every_title_has_one_size_and_no_legend_is_inside_a_frame(study):
    figs = _figures(study.lco, study)
    for f in figs.figures:
        assert f.title.text_font_size == plot_data.TITLE_SIZE
        assert not [m for m in f.center if isinstance(m, Legend)]     # legends only in the side panels


def test_hinge_figure_is_in_degrees_with_the_band(study):
    figs = _figures(study.lco)
    d = figs.hinge_source.data
    assert len(d["hinge"]) == 1 and d["name"] == ["flap"]
    np.testing.assert_allclose(d["hinge"][0], np.rad2deg(study.lco.result.hinge[0]))
    np.testing.assert_allclose(d["time"][0], study.lco.result.t)
    assert (figs.hinge_band.bottom, figs.hinge_band.top) == pytest.approx((-2.12, 2.12))
    assert figs.hinge_fig.yaxis[0].axis_label == "hinge rotation δ (deg)"
    assert figs.hinge_fig.x_range is figs.acc_fig.x_range             # one time axis


def test_acceleration_figure_is_labelled_plunge_in_g(study):
    figs = _figures(study.lco)
    d = figs.acc_source.data
    assert "plunge acceleration" in figs.acc_fig.yaxis[0].axis_label and "(g)" in figs.acc_fig.yaxis[0].axis_label
    np.testing.assert_allclose(d["acceleration"][0], study.lco.result.output("plunge_acceleration") / 9.80665)
    lines = sorted(s.location for s in figs.acc_lines.values())
    rms = study.lco.metrics.acceleration_rms_g
    assert lines == pytest.approx(sorted([rms, -rms, 0.12, -0.12]))
    assert "no pilot seat" in plot_data.acceleration_label(study.lco)


def test_phase_portrait_is_over_the_converged_window(study):
    cols = plot_data.hinge_phase_columns(study.lco)
    t = study.lco.result.t
    n = int(np.count_nonzero(t >= study.lco.metrics.window_start_s - 1e-12))
    assert len(cols["hinge_window"]) == len(cols["hinge_rate"]) == n
    # dδ/dt from the state agrees with the finite difference of δ
    rate = plot_data.hinge_rate(study.lco)[0]
    fd = np.gradient(study.lco.result.hinge[0], t)
    assert np.max(np.abs(rate[10:-10] - fd[10:-10])) < 0.02 * np.max(np.abs(rate))


def test_df_branches_split_by_stability_and_frequency():
    pts = [DfPoint(1.0, 0.1, 0.04, 5.0, True), DfPoint(2.0, 0.1, 0.045, 5.1, True),
           DfPoint(2.0, 0.2, 0.06, 10.0, True), DfPoint(3.0, 0.2, 0.061, 10.2, True),
           DfPoint(1.0, 0.05, 0.03, 4.8, False), DfPoint(2.0, 0.05, 0.031, 4.9, False)]
    br = plot_data.df_branches(DfCurve("flap", 0.037, 1.225, pts))
    assert [list(v) for v, _ in br["stable"]] == [[1.0, 2.0], [2.0, 3.0]]
    assert [list(v) for v, _ in br["unstable"]] == [[1.0, 2.0]]
    np.testing.assert_allclose(br["stable"][0][1], np.rad2deg([0.04, 0.045]))
    assert plot_data.df_branches(None) == {"stable": [], "unstable": []}
    cols = plot_data.df_columns(DfCurve("flap", 0.037, 1.225, pts))["stable"]
    assert np.isnan(cols["speed"]).sum() == 1 and len(cols["speed"]) == 5       # two branches, one gap


def test_sweep_points(study):
    cols = plot_data.sweep_columns(study.sweep)
    shown = [p for p in study.sweep if p.status not in ("diverges", "error")]
    assert len(cols["speed"]) == len(cols["status"]) == len(shown)
    assert len(plot_data.sweep_columns([])["speed"]) == 0


def test_airfoil_vg_shows_all_of_its_few_modes(study):
    figs = _figures(study.lco, study)
    n = len(study.flutter_nominal.pk.mode_labels)
    assert n <= plot_data.FEW_BRANCHES and len(figs.g_sources["nominal"].data["mode"]) == n
    assert len(figs.g_sources["nominal_other"].data["mode"]) == 0


def test_time_history_csv(study):
    text = export.time_history_csv(study.lco)
    rows = list(csv.reader(io.StringIO(text)))
    header = rows[0]
    assert header[:3] == ["t_s", "hinge_flap_deg", "hinge_rate_flap_deg_s"]
    assert "plunge_acceleration_m_s2" in header and "plunge_acceleration_g" in header
    assert len(rows) - 1 == study.lco.result.t.size
    i = header.index("hinge_flap_deg")
    assert float(rows[100][i]) == pytest.approx(np.rad2deg(study.lco.result.hinge[0][99]), rel=1e-8)


def test_summary_csv(study):
    text = export.summary_csv(study.lco, study.flutter_nominal, study.flutter_free, {"speed_m_s": 17.447})
    rows = dict(list(csv.reader(io.StringIO(text)))[1:])
    assert rows["run.status"] == study.lco.metrics.status
    assert float(rows["settings.speed_m_s"]) == 17.447
    assert float(rows["flutter_nominal.speed_m_s"]) == pytest.approx(study.flutter_nominal.flutter.speed_m_s)
    assert float(rows["run.allowable_freeplay_deg"]) == pytest.approx(np.rad2deg(study.lco.allowable_freeplay_rad))


def test_plots_html_is_standalone(study):
    html = export.plots_html(study.lco, study.flutter_nominal, study.flutter_free, study.df_curve, study.sweep)
    assert html.lstrip().lower().startswith("<!doctype html>")
    assert "Bokeh" in html and "cdn.bokeh.org" not in html     # resources inlined: works offline


def test_envelope_helpers(fake_registry, fake_atmosphere):
    square = [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]
    assert envelope.inside_boundary(0.5, 0.5, square)
    assert envelope.inside_boundary(1.0, 0.5, square)          # on an edge
    assert not envelope.inside_boundary(1.5, 0.5, square)
    air = fake_registry.build_cached("airfoil")
    with pytest.raises(ValueError, match="airspeed 45 m/s is outside"):
        envelope.flight_condition(air, speed_m_s=45.0)
    with pytest.raises(ValueError, match="finite"):
        envelope.flight_condition(air, speed_m_s=float("nan"))
    fc = envelope.flight_condition(air, speed_m_s=10.0)
    assert (fc.speed_m_s, fc.density_kg_m3, fc.mach) == (10.0, 1.225, None)
    env_model = fake_registry.build_cached("envelope")
    fc = envelope.flight_condition(env_model, mach=0.05, altitude_ft=1000.0, atmosphere=fake_atmosphere)
    assert fc.speed_m_s == pytest.approx(17.0) and fc.mach == 0.0 and fc.altitude_ft == 1000.0
    with pytest.raises(ValueError, match="Mach"):
        envelope.flight_condition(env_model, mach=0.5, altitude_ft=0.0, atmosphere=fake_atmosphere)


# ------------------------------------------------------------------ the page object
@pytest.fixture()
def app():
    pytest.importorskip("panel")
    from freeplay_app.app import StudyApp
    return StudyApp(study=Study(run_sweep=False), sync_url=False)


def _sources(model):
    return [m for m in model.references() if isinstance(m, ColumnDataSource)]


def _flat(col):
    return np.concatenate([np.ravel(np.asarray(c, float)) for c in col]) if len(col) else np.zeros(0)


def _plot_sources(figs):
    return {"hinge": (figs.hinge_source, "hinge"), "acceleration": (figs.acc_source, "acceleration"),
            "hinge phase": (figs.hinge_phase_source, "hinge_rate"), "acceleration phase": (figs.acc_phase_source, "jerk"),
            "current run": (figs.current_source, "amplitude"), "df": (figs.df_sources["stable"], "amplitude"),
            "V-g": (figs.g_sources["nominal"], "damping"), "V-f": (figs.f_sources["nominal"], "frequency")}


def _snapshot(root, figs):
    refs = {m.id for m in root.references()}
    ids = sorted({m.id for f in figs.figures for m in f.references()})     # figures, renderers, sources, ...
    assert set(ids) <= refs                                                   # all of them in the page
    data = {k: _flat(src.data[col]).copy() for k, (src, col) in _plot_sources(figs).items()}
    return ids, data


def test_page_updates_plot_data_in_place(app):
    """A widget change replaces the data of the same Bokeh models: no new figure, renderer or source,
    and only the run's sources change (the flutter and describing-function ones are not sent again)."""
    s = app.study
    doc = Document()
    root = app.__panel__().get_root(doc)
    doc.add_root(root)
    hinge = [c for c in _sources(root) if "hinge" in c.data and "time" in c.data]
    n = min(s.lco.result.t.size, plot_data.DISPLAY_POINTS)             # the page: at display resolution
    assert len(hinge) == 1 and n // 2 < len(hinge[0].data["hinge"][0]) <= n
    ids0, data0 = _snapshot(root, app.figures)
    changed = []
    doc.on_change(lambda event: changed.append(getattr(event, "model", None)))
    app.w_speed.box.value = 10.3
    ids1, data1 = _snapshot(root, app.figures)
    assert ids1 == ids0                                     # the same models: updated, not rebuilt
    for k in ("hinge", "acceleration", "hinge phase", "acceleration phase", "current run"):
        assert not np.array_equal(data0[k], data1[k]), k
    for k in ("df", "V-g", "V-f"):
        np.testing.assert_array_equal(data0[k], data1[k])
    sent = {m.id for m in changed if m is not None}
    assert app.figures.g_sources["nominal"].id not in sent and app.figures.df_sources["stable"].id not in sent
    assert app.figures.hinge_source.id in sent
    full = np.rad2deg(s.lco.result.hinge[0])
    kept = plot_data.display_indices([full], plot_data.DISPLAY_POINTS)
    np.testing.assert_allclose(app.figures.hinge_source.data["hinge"][0], full[kept], rtol=1e-6)   # float32
    np.testing.assert_allclose(app.figures.hinge_source.data["time"][0], s.lco.result.t[kept], rtol=1e-6)
    assert "10.300 m/s" in app.card.object
    assert app.figures.g_speed.location == app.figures.f_speed.location == 10.3


def test_a_new_model_updates_every_plot_in_place(app):
    """Another model (new p-k, describing function and run) keeps every figure, source and renderer."""
    from models import MODELS
    if "airfoil-conner" not in MODELS:
        pytest.skip("no second airfoil in the registry")
    root = app.__panel__().get_root(Document())
    ids0, data0 = _snapshot(root, app.figures)
    app.study.model = "airfoil-conner"
    assert app.study.flutter_nominal is not None and app.study.lco is not None
    ids1, data1 = _snapshot(root, app.figures)
    assert ids1 == ids0
    for k in ("hinge", "acceleration", "V-g", "V-f"):
        assert not (data0[k].shape == data1[k].shape and np.allclose(data0[k], data1[k], equal_nan=True)), k


def test_all_modes_toggle_sends_the_other_branches(app):
    figs = app.figures
    assert not figs.all_modes and not figs.g_renderers["nominal_other"].visible
    app.w_all_modes.value = True
    assert figs.all_modes and figs.g_renderers["nominal_other"].visible and figs.f_renderers["free_other"].visible
    app.w_all_modes.value = False
    assert not figs.g_renderers["nominal_other"].visible


def test_page_shows_errors_and_keeps_the_result(app):
    s = app.study
    good = app.card.object
    assert not app.alert.visible
    s.apply(speed_m_s=float("nan"))
    assert app.alert.visible and "finite" in app.alert.object
    assert app.card.object == good
    s.apply(speed_m_s=12.0)
    assert not app.alert.visible


def test_sessions_do_not_share_state():
    from freeplay_app.app import StudyApp
    a = StudyApp(study=Study(run_sweep=False), sync_url=False)
    b = StudyApp(study=Study(run_sweep=False), sync_url=False)
    assert a.study is not b.study and a.w_speed is not b.w_speed and a.time_pane is not b.time_pane
    a.study.speed_m_s = 11.0
    assert b.study.speed_m_s == 17.447 and b.study.lco.speed_m_s == 17.447
    assert b.w_speed.box.value == 17.447 and a.w_speed.box.value == 11.0
    a.study.param.speed_m_s.bounds = (0.0, 20.0)          # instance-level metadata stays per session
    assert b.study.param.speed_m_s.bounds == (0.0, 30.0)


def test_widgets_come_from_the_study_parameters(app):
    s = app.study
    app.w_freeplay.box.value = 1.25
    assert s.freeplay_deg == 1.25 and s.lco.freeplay_rad["flap"] == pytest.approx(np.deg2rad(1.25))
    assert app.w_kind.disabled                      # one element kind only: shown disabled
    assert "actuator" in app.kind_note.object
    assert app.w_speed.slider.start == 0.0 and app.w_speed.slider.end == 30.0
    assert not app.w_mach.visible and app.w_speed.visible
    assert not app.limits_card.visible and not app.compare_card.visible and not app.envelope_view.layout.visible


def test_downloads(app):
    assert app._csv_time().getvalue().startswith("t_s,")
    assert "run.status" in app._csv_summary().getvalue()
    assert app.dl_time.filename.endswith(".csv") and "V17.45" in app.dl_time.filename


def test_model_without_elements_shows_flutter_only(app):
    from models import MODELS
    if "agard-clamped" not in MODELS:
        pytest.skip("no element-free model in the registry")
    s = app.study
    s.model = "agard-clamped"
    assert s.lco is None and s.flutter_nominal is not None
    assert app.note.visible and "no nonlinear element" in app.note.object
    assert not app.alert.visible
    s.model = "airfoil"
    assert s.lco is not None and not app.note.visible


def test_loading_indicators_can_be_shown_on_every_plot_pane(app):
    """The study marks a pane as loading while its job runs for long: that must not fail on any pane
    (Panel 1.9 fails to set it on a Bokeh pane rendered in a template: the plot panes are layouts)."""
    app.template().server_doc(Document())
    for busy in (["lco"], ["df"], ["flutter"], ["model"], []):
        app.study.busy = busy
    assert not app.df_pane.loading and not app.time_pane.loading
