"""The Panel study page: sidebar controls, live plots, results card, exports.

:class:`StudyApp` is a ``pn.viewable.Viewer`` around one :class:`~freeplay_app.study.Study`.
Each browser session builds its own (``freeplay_app/main.py`` calls
:func:`create_app`); only the immutable models and the result caches of
:mod:`freeplay_app.study` are shared.  The widgets are made from the study's
parameters (``from_param``), so the same study can be driven from a notebook
or a test; this module contains no numerics.

The study's plots are Bokeh figures built once per session
(:class:`freeplay_app.figures.StudyFigures`): a new result replaces the data of
their column data sources in place, so the page receives one small patch per
result and never a new figure.
"""
from __future__ import annotations

import html
import inspect
import io
import json
import logging
import time

import holoviews as hv
import numpy as np
import panel as pn
import param
from panel.io.state import set_curdoc

from . import export
from .figures import StudyFigures
from .plot_data import DISPLAY_POINTS
from .importer import ImportPanel, SessionRegistry
from .cards import flutter_card, result_card
from .core.case import SURFACE_ALL
from .study import APP_DEFAULT, ELEMENT_KINDS, INPUT_PARAMETERS, Study
from .compare_view import ComparisonView
from .animation_view import MotionView
from .envelope_view import EnvelopeView
from .limits_view import LimitsView
from .report_view import ReportView

__all__ = ["StudyApp", "create_app", "URL_PARAMETERS", "exception_handler"]

log = logging.getLogger(__name__)

# Canvas rendering: crisp lines in every browser (WebGL without a GPU draws artefacts) and in the
# HTML export; the largest glyph has a few thousand points, well within what a canvas draws fast.
hv.renderer("bokeh").webgl = False

#: study parameters encoded in the page URL (query string keys = parameter names)
URL_PARAMETERS = tuple(p for p in INPUT_PARAMETERS)

SIDEBAR_WIDTH = 330
CARD_CSS = """
.fp-card table {border-collapse: collapse; width: 100%; font-size: 0.95em;}
.fp-card td {padding: 3px 6px; border-bottom: 1px solid #e5e5e5;}
.fp-card td.k {color: #555;}
.fp-card td.v {font-weight: 600; text-align: right; font-variant-numeric: tabular-nums;}
.fp-status {display: inline-block; padding: 2px 10px; border-radius: 10px; color: white; font-weight: 700;}
.fp-lco {background: #1f77b4;} .fp-decays {background: #4c9a2a;} .fp-diverges {background: #d62728;}
.fp-none {background: #999;}
.fp-why {margin: 6px 0 8px 0; color: #333;}
"""


def exception_handler(exc: BaseException) -> None:
    """Panel exception handler: log the traceback, show only a one-line message in the page."""
    log.error("callback failed", exc_info=exc)
    text = f"{type(exc).__name__}: {exc}"
    try:
        if pn.state.notifications is not None:
            pn.state.notifications.error(text[:300], duration=8000)
    except Exception:  # never let the handler itself fail
        pass


def _card_html(card: dict) -> str:
    key = card.get("status_key", "")
    cls = ("fp-lco" if key.startswith("lco") else "fp-decays" if key == "decays"
           else "fp-diverges" if key == "diverges" else "fp-none")
    rows = [("LCO amplitude (hinge)", card["amplitude_deg"])] + (
        [("LCO amplitude (describing function)", card["df_amplitude_deg"])] if card.get("df_amplitude_deg") else []
    ) + [("frequency", card["frequency_hz"]),
            ("RMS acceleration", card["acceleration_rms_g"]),
            ("allowable freeplay (0.12 g)", card["allowable_freeplay_deg"])] + (
            [("hinge moment (10 % criterion)", card["hinge_moment"])] if card.get("hinge_moment") else []) + [
            ("airspeed", card["speed"])] + ([("envelope point", card["point"])] if card.get("point") else []) + [
            ("freeplay ±δ0", card["freeplay_deg"]),
            ("flutter speed (nominal)", card["flutter_speed"]), ("run time", card["run_time"])]
    body = "".join(f'<tr><td class="k">{html.escape(k)}</td><td class="v">{html.escape(str(v))}</td></tr>'
                   for k, v in rows)
    return (f'<div class="fp-card fp-run-card" data-status="{html.escape(key)}">'
            f'<span class="fp-status {cls}">{html.escape(card["status"])}</span>' + (
                f' <span class="fp-rfa" data-rfa="{html.escape(card["rfa_key"])}" '
                f'title="{html.escape(card["rfa_detail"])}">{html.escape(card["rfa"])}</span>'
                f'<details class="fp-rfa-detail"><summary>RFA check</summary>{html.escape(card["rfa_detail"])}'
                f'</details>' if card.get("rfa") else "") +
            f'<div class="fp-why">{html.escape(card["explanation"])}</div><table>{body}</table></div>')


def _flutter_card_html(card: dict) -> str:
    """The flutter summary (:func:`freeplay_app.cards.flutter_card`) as a card like the results card."""
    key = card.get("status_key", "")
    cls = {"flutters": "fp-diverges", "free-flutters": "fp-lco", "stable": "fp-decays"}.get(key, "fp-none")
    body = "".join(f'<tr><td class="k">{html.escape(k)}</td><td class="v">{html.escape(str(v))}</td></tr>'
                   for k, v in card["rows"])
    return (f'<div class="fp-card fp-flutter-summary" data-status="{html.escape(key)}">'
            f'<span class="fp-status {cls}">{html.escape(card["status"])}</span>'
            f'<div class="fp-why">{html.escape(card["explanation"])}</div><table>{body}</table></div>')


class StudyApp(pn.viewable.Viewer):
    """One session's study page.

    Parameters
    ----------
    study : Study, optional
        The study to show (default: a new one running its work in the
        background of this session).
    sync_url : bool
        Keep the settings in the page URL (``pn.state.location``).
    """

    study = param.ClassSelector(class_=Study, constant=True)

    def __init__(self, study: Study | None = None, sync_url: bool = True, **params):
        if study is None:
            # the default study of the app: the aircraft's elevator at its critical envelope point
            study = Study(registry=SessionRegistry(), dispatch=_session_dispatcher(pn.state.curdoc), defer=True,
                          batch=_batch, **APP_DEFAULT)
        # the page's own study: the flutter map waits until its first results are on the screen
        self._defer_map = study is None
        super().__init__(study=study, **params)
        reg = getattr(study, "_registry", None)          # the Nastran import card (freeplay_app/importer.py)
        self.import_panel = ImportPanel(study, reg) if isinstance(reg, SessionRegistry) else None
        self._build_widgets()
        self._build_outputs()
        self._build_plots()
        s = self.study
        s.param.watch(self._on_lco, ["lco"])
        s.param.watch(self._on_flutter, ["flutter_nominal", "flutter_free"])
        self.compare_card.param.watch(self._on_section, ["collapsed"])
        self.motion_card.param.watch(self._on_section, ["collapsed"])
        s.param.watch(self._on_df, ["df_curve"])
        s.param.watch(self._on_sweep, ["sweep", "sweep_done", "sweep_total"])
        s.param.watch(self._on_error, ["error", "note"])
        s.param.watch(self._on_busy, ["busy"])
        s.param.watch(self._on_info, ["info", "surface", "disturbance_kind"])
        s.param.watch(self._on_freeplays, ["freeplay_by_surface_deg"])
        self._on_info()
        self._on_error()
        self._on_sweep()
        self._update_headers()
        self._update_card()
        self._update_filenames()
        self._location = None
        if sync_url and pn.state.location is not None and pn.state.curdoc is not None \
                and pn.state.curdoc.session_context is not None:
            self._location = loc = pn.state.location
            loc.sync(s, {p: p for p in URL_PARAMETERS}, on_error=lambda bad: s.apply(**bad))
            loc.param.watch(self._complete_url, "search")
        pn.state.onload(self._loaded)
        if pn.state.curdoc is not None and pn.state.curdoc.session_context is not None:
            pn.state.curdoc.on_session_destroyed(self._session_destroyed)

    def _session_destroyed(self, session_context) -> None:
        """Free this session's state when its browser session ends (Bokeh calls it after the
        unused-session lifetime): stop the study (work in flight finishes into nothing), cancel the
        session's background tasks, stop its periodic callbacks and let go of every result, so
        that nothing shared (caches, workers, callbacks) refers to the closed document."""
        try:
            self.study.close()
            self.limits_view.close()
            if self._compare_view is not None:
                self._compare_view.close()
            self.envelope_view.close()
            self.report_view.close()          # a report being built for this page is cancelled
            self._location = None
        except Exception:          # cleaning up must never raise into Bokeh's session teardown
            log.exception("freeing a closed session failed")

    # ------------------------------------------------------------ widgets
    def _build_widgets(self) -> None:
        s = self.study
        W = pn.widgets
        self.w_model = W.Select.from_param(s.param.model, sizing_mode="stretch_width")
        self.w_kind = W.Select.from_param(s.param.element_kind, sizing_mode="stretch_width", css_classes=["fp-kind"])
        self.kind_note = pn.pane.Markdown("", styles={"font-size": "0.85em", "color": "#666"}, margin=(0, 10))
        self.w_surface = W.Select.from_param(s.param.surface, sizing_mode="stretch_width")
        self.w_freeplay = _number(s.param.freeplay_deg, "fp-freeplay")
        self.surface_freeplays = pn.Column(sizing_mode="stretch_width", margin=0)
        self.w_speed = _number(s.param.speed_m_s, "fp-speed")
        self.w_mach = _number(s.param.mach, "fp-mach")
        self.w_alt = _number(s.param.altitude_ft, "fp-altitude")
        self.w_gaf_mach = W.Select.from_param(s.param.gaf_mach, sizing_mode="stretch_width")
        self.w_formulation = W.Select.from_param(s.param.formulation, sizing_mode="stretch_width")
        self.w_dist = W.Select.from_param(s.param.disturbance_kind, sizing_mode="stretch_width")
        self.w_mode = W.Select.from_param(s.param.disturbance_mode, sizing_mode="stretch_width")
        self.w_modal = W.FloatInput.from_param(s.param.disturbance_modal, sizing_mode="stretch_width")
        self.w_dist_deg = W.FloatInput.from_param(s.param.disturbance_deg, sizing_mode="stretch_width")
        self.w_pulse = W.FloatInput.from_param(s.param.pulse_s, sizing_mode="stretch_width")
        self.w_duration = _number(s.param.duration_s, "fp-duration")
        # the rest of the freeplay law and the hinge-moment criterion
        self.w_offset = _number(s.param.gap_offset_deg, "fp-gap-offset")
        self.w_preload = W.FloatInput.from_param(s.param.preload_nm, sizing_mode="stretch_width",
                                                 css_classes=["fp-preload"])
        self.w_hm_limit = W.FloatInput.from_param(s.param.hinge_moment_limit_nm, sizing_mode="stretch_width",
                                                  css_classes=["fp-hinge-moment-limit"])
        # aircraft: the envelope map (click or drag the point; the zero-stiffness flutter map of the surface)
        self.envelope_view = EnvelopeView(s, start_map=not self._defer_map)
        # the map is sent after the first screen (its HoloViews render was about half of the page's build)
        # and only for a model with an envelope (hidden otherwise): see _show_deferred
        self.map_slot = pn.Column(sizing_mode="stretch_width", margin=0, css_classes=["fp-map-slot"])
        self._page_loaded = pn.state.curdoc is None or pn.state.curdoc.session_context is None
        self.w_sweep_n = W.IntSlider.from_param(s.param.sweep_points, throttled=True, sizing_mode="stretch_width")

        self.dl_time = W.FileDownload(callback=self._csv_time, filename="time_histories.csv",
                                      label="Time histories (CSV)", color="primary", variant="outline",
                                      sizing_mode="stretch_width")
        self.dl_summary = W.FileDownload(callback=self._csv_summary, filename="summary.csv",
                                         label="Summary (CSV)", color="primary", variant="outline",
                                         sizing_mode="stretch_width")
        self.dl_html = W.FileDownload(callback=self._html_plots, filename="plots.html",
                                      label="Plots (standalone HTML)", color="primary",
                                      variant="outline", sizing_mode="stretch_width")
        # the clearance report of the model (freeplay_app/report_view.py: built in the background, then downloaded)
        self.report_view = ReportView(s)
        md = dict(styles={"font-size": "0.85em", "color": "#666"}, margin=(0, 10))
        self.sidebar = pn.Column(
            "### Case", self.w_model, self.w_surface, self.w_freeplay, self.surface_freeplays,
            self.w_kind, self.kind_note,
            pn.Card(self.w_offset, self.w_preload, self.w_hm_limit, title="Freeplay law and hinge moment",
                    collapsed=True, sizing_mode="stretch_width", css_classes=["fp-law-card"]),
            "### Envelope point", self.w_speed, self.w_mach, self.w_alt, self.w_gaf_mach, self.map_slot,
            "### Simulation", self.w_formulation, self.w_dist, self.w_mode, self.w_modal, self.w_dist_deg,
            self.w_pulse, self.w_duration, self.w_sweep_n,
            "### Export", self.dl_time, self.dl_summary, self.dl_html,
            pn.Card(self.report_view, title="Clearance report (one HTML file)", collapsed=True,
                    sizing_mode="stretch_width", css_classes=["fp-report-card"]),
            pn.pane.Markdown("PNG: the save tool in each plot's toolbar. The page URL encodes every setting: "
                             "copy it to share this study.", **md),
            sizing_mode="stretch_width",
        )
        if getattr(self, "import_panel", None) is not None:
            self.sidebar.append(self.import_panel.card)

    def _build_outputs(self) -> None:
        self.alert = pn.pane.Alert("", alert_type="warning", visible=False, sizing_mode="stretch_width",
                                   css_classes=["fp-error"])
        self.note = pn.pane.Alert("", alert_type="info", visible=False, sizing_mode="stretch_width",
                                  css_classes=["fp-note"])
        self.card = pn.pane.HTML("", stylesheets=[CARD_CSS], css_classes=["fp-results"], width=360,
                                 min_height=300)
        self.progress = pn.indicators.Progress(value=0, max=1, bar_color="info", sizing_mode="stretch_width",
                                               height=14, css_classes=["fp-progress"])
        self.df_header = pn.pane.Markdown("### Describing function vs time domain", margin=(0, 10))
        self.flutter_header = pn.pane.Markdown("### Flutter (p-k)", margin=(0, 10))
        self.flutter_card = pn.pane.HTML("", stylesheets=[CARD_CSS], css_classes=["fp-flutter-card"], width=560)
        self.progress_text = pn.pane.HTML("", margin=(0, 10), styles={"font-size": "0.85em"},
                                          css_classes=["fp-progress-text"])
        self.limits_view = LimitsView(self.study, envelope=self.envelope_view)   # its points fill the map
        self._compare_view = self._motion_view = None      # built when their section is first opened
        # the aircraft's views, below the study (HoloViews layouts do not size inside pn.Tabs)
        # (its view is put in when the page is on the screen and the model is an aircraft: _show_deferred)
        self.limits_card = pn.Card(title="Allowable freeplay over the envelope (0.12 g)",
                                   collapsed=False, sizing_mode="stretch_width", css_classes=["fp-limits-card"])
        # its plots are sent to the page when the section is first opened (not with the first screen)
        self.compare_card = pn.Card(title="Bush vs actuator", collapsed=True,
                                    sizing_mode="stretch_width", css_classes=["fp-compare-card"])
        # the motion on screen (freeplay_app/animation_view.py): built and sent when the section is first
        # opened, computed only while it is open
        self.motion_card = pn.Card(title="Motion (play the run)", collapsed=True,
                                   sizing_mode="stretch_width", css_classes=["fp-motion-card"])

    @property
    def compare_view(self) -> ComparisonView:
        """The bush-vs-actuator view (built on first use: its section starts collapsed)."""
        if self._compare_view is None:
            self._compare_view = ComparisonView(self.study)
        return self._compare_view

    @property
    def motion_view(self) -> MotionView:
        """The motion view (built on first use: its section starts collapsed)."""
        if self._motion_view is None:
            self._motion_view = MotionView(self.study)
        return self._motion_view

    # ------------------------------------------------------------ plots
    def _shown_elements(self, lco):
        """Elements whose hinge rotation is drawn: the studied surface, or all of them."""
        if lco is None:
            return None
        return list(lco.result.element_names) if self.study.surface == SURFACE_ALL else [lco.element]

    def _build_plots(self) -> None:
        """Create the figures and their panes once per session; results only replace their data
        (:class:`freeplay_app.figures.StudyFigures`)."""
        s = self.study
        # the page draws each line at display resolution (peaks kept, float32); the exports every sample
        self.figures = figs = StudyFigures(self._model_or_none(), all_modes=False, display_points=DISPLAY_POINTS)
        kw = dict(sizing_mode="stretch_width")
        self.time_pane = pn.Column(pn.pane.Bokeh(figs.hinge_fig, **kw), pn.pane.Bokeh(figs.acc_fig, **kw),
                                   css_classes=["fp-time"], min_height=540, **kw)
        self.phase_pane = pn.Row(pn.pane.Bokeh(figs.hinge_phase_fig, **kw), pn.pane.Bokeh(figs.acc_phase_fig, **kw),
                                 css_classes=["fp-phase"], min_height=280, **kw)
        # (a loading indicator goes on the layouts: on a Bokeh pane itself Panel 1.9 fails to set it)
        self.df_pane = pn.Column(pn.pane.Bokeh(figs.df_fig, **kw), css_classes=["fp-df"], min_height=340, **kw)
        self.w_all_modes = pn.widgets.Checkbox(label="all modes (V-g/V-f: every branch, not only the key ones)",
                                               value=False, css_classes=["fp-all-modes"])
        self.w_all_modes.param.watch(lambda e: self.figures.set_all_modes(e.new), "value")
        self.flutter_pane = pn.Column(self.w_all_modes, pn.pane.Bokeh(figs.vg_fig, **kw),
                                      pn.pane.Bokeh(figs.vf_fig, **kw), css_classes=["fp-flutter"], min_height=540,
                                      **kw)
        figs.set_run(s.lco, self._shown_elements(s.lco))
        figs.set_df(s.df_curve)
        figs.set_sweep(s.sweep)
        figs.set_flutter(s.flutter_nominal, s.flutter_free)

    def _model_or_none(self):
        try:
            return self.study.model_object
        except (ValueError, KeyError):
            return None

    # ------------------------------------------------------------ reactions
    def _on_lco(self, *_):
        lco = self.study.lco
        self.figures.set_run(lco, self._shown_elements(lco))
        self._update_card()
        self._update_filenames()

    def _update_filenames(self):
        lco = self.study.lco
        self.dl_time.filename = export.export_filename(lco, "time", "csv")
        self.dl_summary.filename = export.export_filename(lco, "summary", "csv")
        self.dl_html.filename = export.export_filename(lco, "plots", "html")

    def _on_flutter(self, *_):
        s = self.study
        self.figures.set_model(self._model_or_none())
        self.figures.set_flutter(s.flutter_nominal, s.flutter_free)
        self._update_headers()
        self._update_card()

    def _update_headers(self):
        s = self.study
        aircraft = s.info is not None and s.info.aircraft
        self.flutter_card.object = _flutter_card_html(flutter_card(s.flutter_nominal, s.flutter_free))
        if aircraft:
            self.flutter_header.object = f"### Flutter (p-k, matched point at {s.altitude_ft:,.0f} ft)"
            c = s.df_curve
            self.df_header.object = (
                f"#### LCO amplitude across Mach at {s.altitude_ft:g} ft: describing function vs time domain"
                + ("" if c is None else f" (δ0 = {np.rad2deg(c.freeplay_rad):.2f}°, {c.element})"))
            return
        self.flutter_header.object = "### Flutter (p-k)"
        c = s.df_curve
        self.df_header.object = ("### LCO amplitude: describing function vs time domain"
                                 + ("" if c is None else f" (δ0 = {np.rad2deg(c.freeplay_rad):.2f}°, {c.element})"))

    def _on_df(self, *_):
        self.figures.set_df(self.study.df_curve)
        self._update_headers()
        self._update_card()          # the DF amplitude at the current point beside the time-domain one

    def _on_sweep(self, *_):
        s = self.study
        new_points = getattr(self, "_sweep_shown", None) != s.sweep
        if new_points:
            self._sweep_shown = list(s.sweep)
            self.figures.set_sweep(self._sweep_shown)
        running = s.sweep_done < s.sweep_total
        now = time.monotonic()
        if running and not new_points and s.sweep_done and now - getattr(self, "_progress_shown", 0.0) < \
                s.sweep_publish_s:
            return       # a point's progress alone: shown with the next points (each change costs the browser)
        self._progress_shown = now
        total = max(s.sweep_total, 1)
        self.progress.max = total
        self.progress.value = min(s.sweep_done, total)
        self.progress.active = False
        self.progress.bar_color = "info" if running else "success"
        what = "Mach numbers" if (s.info is not None and s.info.aircraft) else "speeds"
        text = f"Time-domain sweep: {s.sweep_done}/{s.sweep_total} {what}" + (" …" if running else " (done)")
        self.progress_text.object = (f'<span class="fp-sweep" data-done="{int(not running)}">'
                                     f'{html.escape(text)}</span>')
        if not running and s.sweep_total:
            self._start_map()

    def _start_map(self):
        """Let the envelope view compute its flutter map (after the study's first results: the map's
        ~1 s per point must not compete with the first screen and the sweep)."""
        if not self.envelope_view.start_map:
            self.envelope_view.start_map = True

    def _on_error(self, *_):
        e, n = self.study.error, self.study.note
        self.alert.object = html.escape(e) if e else ""
        self.alert.visible = bool(e)
        self.note.object = html.escape(n) if n else ""
        self.note.visible = bool(n)

    def _on_busy(self, *_):
        busy = set(self.study.busy)
        model = "model" in busy              # a model being built: everything will change
        self.time_pane.loading = model or "lco" in busy
        self.phase_pane.loading = model or "lco" in busy
        self.flutter_pane.loading = model or "flutter" in busy
        self.df_pane.loading = model or "df" in busy

    def _show_deferred(self) -> None:
        """Put the envelope view in the sidebar and the allowable-freeplay view in its section once the page
        is on the screen (a page without a server session: at once), and only for a model they apply to
        (an envelope; an aircraft): not part of the first screen, hidden otherwise."""
        info = self.study.info
        if not self._page_loaded or info is None:
            return
        if info.envelope and not len(self.map_slot):
            self.map_slot.objects = [self.envelope_view]
        if info.aircraft and not len(self.limits_card):
            self.limits_card.objects = [self.limits_view]

    def _on_info(self, *_):
        s = self.study
        info = s.info
        if info is None:
            return
        envelope = info.envelope
        self._show_deferred()
        # the allowable-freeplay table and the bush/actuator comparison are the aircraft's
        self.limits_card.visible = self.compare_card.visible = bool(info.aircraft)
        self.w_speed.visible = not envelope
        self.w_mach.visible = envelope
        self.w_alt.visible = envelope
        self.w_gaf_mach.visible = not envelope and len(s.param.gaf_mach.objects) > 1
        all_surfaces = s.surface == SURFACE_ALL
        self.w_freeplay.visible = not all_surfaces and bool(info.element_names)
        self.surface_freeplays.visible = all_surfaces
        if all_surfaces and len(self.surface_freeplays) != len(info.element_names):
            self._build_surface_freeplays()
        missing = [k for k in ELEMENT_KINDS if k not in info.kinds_available]
        self.w_kind.disabled_options = missing if len(missing) < len(ELEMENT_KINDS) else []
        self.kind_note.object = info.kind_note
        self.kind_note.visible = bool(info.kind_note)
        kind = s.disturbance_kind
        self.w_mode.visible = self.w_modal.visible = kind == "modal"
        self.w_dist_deg.visible = kind in ("hinge", "pulse")
        self.w_pulse.visible = kind == "pulse"

    def _build_surface_freeplays(self):
        s = self.study
        hi = s.param.freeplay_deg.bounds[1]
        ws = []
        for name in s.info.element_names:
            w = pn.widgets.FloatInput(name=f"{name} freeplay ±δ0 (deg)", start=0.0, end=hi, step=0.01,
                                      value=float(s.freeplay_by_surface_deg.get(name, 0.0)),
                                      sizing_mode="stretch_width", css_classes=[f"fp-freeplay-{name}"])
            w.param.watch(lambda e, name=name: self._set_surface_freeplay(name, e.new), "value")
            ws.append(w)
        self.surface_freeplays.objects = ws

    def _set_surface_freeplay(self, name, value):
        s = self.study
        s.freeplay_by_surface_deg = {**s.freeplay_by_surface_deg, name: float(value)}

    def _on_freeplays(self, *_):
        s = self.study
        for w, name in zip(self.surface_freeplays, s.info.element_names if s.info else ()):
            v = s.freeplay_by_surface_deg.get(name)
            if v is not None and w.value != v:
                w.value = v

    def _update_card(self):
        s = self.study
        card = result_card(s.lco, s.flutter_nominal, s.flutter_free, df_curve=s.df_curve)
        if s.info is not None and s.info.aircraft and s.lco is not None:
            card["acceleration_rms_g"] = card["acceleration_rms_g"] + " (pilot seat)"
        self.card.object = _card_html(card)

    def _loaded(self):
        self._page_loaded = True
        self._show_deferred()
        self.study.resume()
        s = self.study
        if not s.run_sweep or s.info is None or not s.info.element_names:
            self._start_map()                   # no sweep to wait for

    def _complete_url(self, *_):
        """Put every setting in the URL (the browser reports its own, shorter, search on load)."""
        loc = self._location
        q = loc.query_params
        missing = [p for p in URL_PARAMETERS if p not in q]
        if not missing:
            return
        s = self.study
        values = {}
        for p in URL_PARAMETERS:
            v = getattr(s, p)
            try:
                v = s.param[p].serialize(v)
            except Exception:
                pass
            values[p] = v if isinstance(v, str) else json.dumps(v)
        loc.update_query(**values)

    # ------------------------------------------------------------ exports
    def _settings(self) -> dict:
        s = self.study
        return {p: getattr(s, p) for p in URL_PARAMETERS}

    def _csv_time(self):
        lco = self.study.lco
        if lco is None:
            return io.StringIO("no result\n")
        return io.StringIO(export.time_history_csv(lco))

    def _csv_summary(self):
        s = self.study
        return io.StringIO(export.summary_csv(s.lco, s.flutter_nominal, s.flutter_free, self._settings()))

    def _html_plots(self):
        s = self.study
        return io.StringIO(export.plots_html(s.lco, s.flutter_nominal, s.flutter_free, s.df_curve, s.sweep))

    # ------------------------------------------------------------ layout
    def main_area(self) -> pn.Column:
        intro = pn.pane.Markdown(
            "Freeplay limit-cycle oscillation of a control surface by the equivalent-stiffness method. "
            "Change the case in the sidebar; the plots follow. See docs/app.md for what each plot shows.",
            margin=(0, 10))
        top = pn.Row(pn.Column("### Results", self.card, width=380), pn.Column("### Time histories",
                     self.time_pane, sizing_mode="stretch_width"), sizing_mode="stretch_width")
        return pn.Column(intro, self.alert, self.note, top, self.motion_card,
                         "### Phase portraits (converged window)", self.phase_pane,
                         self.df_header, self.progress_text, self.progress, self.df_pane,
                         self.flutter_header, self.flutter_card, self.flutter_pane, self.limits_card,
                         self.compare_card, sizing_mode="stretch_width")

    def _on_section(self, *_):
        """The comparison and the motion are built and drawn when their section is first opened (not with
        the first screen); they compute only while their section is open."""
        for card, view in ((self.compare_card, "compare_view"), (self.motion_card, "motion_view")):
            if not card.collapsed and not len(card):
                card.objects = [getattr(self, view)]
            if getattr(self, "_" + view) is not None:
                getattr(self, view).active = not card.collapsed

    def template(self) -> pn.template.BaseTemplate:
        """The full page (sidebar + main area) as a Panel template."""
        return pn.template.BootstrapTemplate(
            title="Freeplay LCO study", sidebar=[self.sidebar], main=[self.main_area()],
            sidebar_width=SIDEBAR_WIDTH, header_background="#1f4e79",
        )

    def __panel__(self):
        return pn.Row(pn.Column(self.sidebar, width=SIDEBAR_WIDTH), self.main_area(), sizing_mode="stretch_width")


def _number(parameter, css: str) -> pn.Row:
    """A throttled slider (acts on release) beside a number box, both made from ``parameter``.

    The box gets the CSS class ``css`` (tests and benchmarks type into ``.css input``).
    Two Python-linked widgets instead of an ``EditableFloatSlider``: its JavaScript
    link costs ~0.1 s of page build per widget.
    """
    slider = pn.widgets.FloatSlider.from_param(parameter, throttled=True, show_value=False,
                                               sizing_mode="stretch_width", css_classes=[f"{css}-slider"])
    box = pn.widgets.FloatInput.from_param(parameter, name="", width=95, css_classes=[css], align="end")
    row = pn.Row(slider, box, sizing_mode="stretch_width")
    row.slider, row.box = slider, box
    return row


def _session_dispatcher(doc):
    """``dispatch`` for a session's study: coroutine functions via ``pn.state.execute`` (background
    work), plain functions as document-locked next-tick callbacks of the session's document."""
    def dispatch(fn):
        if doc is not None and _session_gone(doc):
            return None                  # the session ended: nothing runs for its document any more
        if inspect.iscoroutinefunction(fn) or doc is None or doc.session_context is None:
            return pn.state.execute(fn)

        def locked():
            if _session_gone(doc):
                return
            with set_curdoc(doc):
                fn()
        doc.add_next_tick_callback(locked)
    return dispatch


def _session_gone(doc) -> bool:
    """True once Bokeh destroyed the session of ``doc`` (its roots are deleted then)."""
    ctx = doc.session_context
    return not hasattr(doc, "_roots") or (ctx is not None and getattr(ctx, "destroyed", False))


def _batch():
    """Hold the document while a result is published: one message, one model-graph recompute."""
    return pn.io.hold(freeze=True)


def create_app(study: Study | None = None) -> pn.template.BaseTemplate:
    """Build one session's page (called by ``freeplay_app/main.py`` for every browser session)."""
    return StudyApp(study=study).template()
