"""The envelope map of an aircraft study: pick the envelope point, see the zero-stiffness flutter map.

:class:`EnvelopeView` (a ``pn.viewable.Viewer``) draws the flight envelope
(Mach × altitude [ft], polygon ``model.meta["envelope"]["boundary"]``) with the
zero-stiffness flutter map of the selected control surface
(:func:`solver.flutter.envelope_map`, the surface at zero hinge
stiffness, every other surface nominal) and the current point (orange star).
A click on the map (HoloViews ``SingleTap`` stream) moves the study's
envelope point; a point outside the envelope is refused with the study's
usual message.

Sweep results (:meth:`EnvelopeView.set_sweep_rows`: rows with the columns of
:mod:`freeplay_app.core.results`, one list per source) add a "Map colour"
choice: any numeric output of a source as a heat map under the flutter
points (:func:`freeplay_app.sweep_map.heat_layer`), for the study's model
and surface when the rows have several.  The sources: the session's
allowable-freeplay table as its points arrive
(:class:`freeplay_app.limits_view.LimitsView`, source
:data:`LIMITS_SOURCE`) and the server's ``freeplay sweep`` results folder
(:mod:`freeplay_app.results_source`, source :data:`RESULTS_SOURCE`, re-read
while the sweep runs).

Flutter maps take about a second per grid point, so they are computed lazily
— when a session shows a surface whose map is not known yet — on one
background thread per process, point by point, and cached per model and
surface for every session (:func:`flutter_map_job`).  The page polls the job
and draws the points as they arrive, with a progress bar.
"""
from __future__ import annotations

import html
import logging
import threading
from dataclasses import dataclass, field

import holoviews as hv
import numpy as np
import panel as pn
import param

from . import plots, results_source, sweep_map
from .core import work
from .periodic import start_periodic, stop_periodic
from .core.case import SURFACE_ALL, registry_name
from .study import Study

__all__ = ["MAP_ALTITUDE_STEP_FT", "FlutterMapJob", "map_grid", "flutter_map_job", "clear_flutter_maps",
           "EnvelopeView", "FLUTTER_COLOUR", "SWEEP_SOURCE", "LIMITS_SOURCE", "RESULTS_SOURCE"]

log = logging.getLogger(__name__)

#: the map colour choice without a sweep output (the zero-stiffness flutter points alone)
FLUTTER_COLOUR = "zero-stiffness flutter"
#: the default source of :meth:`EnvelopeView.set_sweep_rows`
SWEEP_SOURCE = "sweep"
#: the source of the session's allowable-freeplay table (freeplay_app/limits_view.py)
LIMITS_SOURCE = "allowable-freeplay table"
#: the source of the server's results folder (freeplay_app/results_source.py)
RESULTS_SOURCE = "sweep results"
#: altitude step of the map grid [ft] (Mach 0.3-0.9 in steps of 0.1, as models.aero.envelope.envelope_points)
MAP_ALTITUDE_STEP_FT = 2500.0

_JOBS: dict = {}
_JOBS_LOCK = threading.Lock()
def map_grid(model, altitude_step_ft: float = MAP_ALTITUDE_STEP_FT) -> list[tuple[float, float]]:
    """(Mach, altitude [ft]) grid of the flutter map inside the model's envelope polygon."""
    from .core.jobs import envelope_map_points
    return envelope_map_points(model, altitude_step_ft)


@dataclass
class FlutterMapJob:
    """A zero-stiffness flutter map being computed (or done), shared by the sessions.

    Attributes
    ----------
    model_name, surface : str
    grid : list of (mach, altitude_ft)
    points : list of dict
        Rows of :func:`solver.flutter.envelope_map`, in grid order, as far as computed.
    error : str
        Why the map stopped ("" while fine).
    """

    model_name: str
    surface: str
    grid: list
    points: list = field(default_factory=list)
    error: str = ""
    warnings: list = field(default_factory=list)
    started: bool = False

    @property
    def done(self) -> bool:
        return bool(self.error) or len(self.points) >= len(self.grid)

    def point_at(self, mach: float, altitude_ft: float) -> dict | None:
        """The computed map row nearest to (Mach, altitude) within half a grid cell, else None."""
        best, dist = None, np.inf
        for p in list(self.points):
            d = abs(p["mach"] - mach) / 0.05 + abs(p["altitude_ft"] - altitude_ft) / (0.5 * MAP_ALTITUDE_STEP_FT)
            if d < dist:
                best, dist = p, d
        return best if dist <= 1.0 else None


def _run_map(model, job: FlutterMapJob, task=None) -> None:
    from solver.flutter import envelope_map

    from .core.jobs import hinge_stiffness_factors
    factors = hinge_stiffness_factors(model, None if job.surface == SURFACE_ALL else job.surface, 0.0)
    try:
        for m, h in job.grid[len(job.points):]:
            r = envelope_map(model, [(m, h)], factors)
            job.points = job.points + r["points"]
            job.warnings = sorted(set(job.warnings) | set(r["warnings"]))
            if task is not None:
                task.report(len(job.points), len(job.grid), "flutter map")
    except Exception as exc:   # shown in the page as a message
        log.exception("flutter map of %s / %s failed", job.model_name, job.surface)
        job.error = f"flutter map failed ({type(exc).__name__}: {exc})"


def flutter_map_job(model, surface: str, start: bool = True, inline: bool = False) -> FlutterMapJob:
    """The process-wide zero-stiffness flutter map of ``surface`` on ``model`` (started if ``start``).

    ``inline`` computes it in the calling thread (tests, notebooks).
    """
    key = (id(model), model.name, surface)
    with _JOBS_LOCK:
        job = _JOBS.get(key)
        if job is None:
            job = _JOBS[key] = FlutterMapJob(model.name, surface, map_grid(model))
        launch = start and not job.started
        if launch:
            job.started = True
    if launch:
        if inline:
            _run_map(model, job)
        else:
            work.worker("background").submit(lambda task: _run_map(model, job, task),
                                             name=f"flutter map {model.name} {surface}")
    elif inline and not job.done:
        _run_map(model, job)
    return job


def clear_flutter_maps() -> None:
    """Forget the cached flutter maps (maps being computed finish into the forgotten job)."""
    with _JOBS_LOCK:
        _JOBS.clear()


class EnvelopeView(pn.viewable.Viewer):
    """The envelope map of one session's study (visible for models with a Mach/altitude envelope).

    Parameters
    ----------
    study : Study
    poll_s : float
        How often the page looks for new flutter-map points while a map is computed [s].
    """

    study = param.ClassSelector(class_=Study, constant=True)
    poll_s = param.Number(0.7, bounds=(0.05, 10))
    results_poll_s = param.Number(2.0, bounds=(0.1, 60),
                                  doc="How often the page looks for new rows of the server's results folder [s].")
    start_map = param.Boolean(True, doc="Compute a surface's flutter map when it is shown (the page sets it "
                                        "once its study's first results are in: the map waits for the first paint).")

    def __init__(self, study: Study, **params):
        super().__init__(study=study, **params)
        self._job: FlutterMapJob | None = None
        self._shown = -1
        self._poll = None
        self.map_pipe = hv.streams.Pipe(data=self._map_data(), rename={"data": "map"})
        self.point_pipe = hv.streams.Pipe(data=(study.mach, study.altitude_ft), rename={"data": "point"})
        self._sources: dict = {}            # source -> {"rows": [...], "cell": (Mach step, altitude step) or None}
        self.sweep_pipe = hv.streams.Pipe(data=([], None, None), rename={"data": "sweep"})
        heat = hv.DynamicMap(lambda sweep: sweep_map.heat_layer(*sweep), streams=[self.sweep_pipe])
        self.colour = pn.widgets.Select(label="Map colour", options={FLUTTER_COLOUR: FLUTTER_COLOUR},
                                        value=FLUTTER_COLOUR, visible=False, sizing_mode="stretch_width",
                                        css_classes=["fp-map-colour"])
        self.colour.param.watch(lambda *_: self._send_sweep(), "value")
        # rows of the model and surface that still differ in other case fields (e.g. a sweep over freeplay)
        self.panel_select = pn.widgets.Select(label="Map panel", options=[], visible=False,
                                              sizing_mode="stretch_width", css_classes=["fp-map-panel"])
        self.panel_select.param.watch(lambda *_: self._send_sweep(), "value")
        # the colour scale as text: a colour bar added to the live plot later is not drawn by Bokeh
        self.colour_text = pn.pane.HTML("", visible=False, sizing_mode="stretch_width",
                                        styles={"font-size": "0.85em"}, css_classes=["fp-map-colour-text"])
        base = hv.DynamicMap(lambda map: plots.envelope_map_plot(*map), streams=[self.map_pipe])
        current = hv.DynamicMap(lambda point: plots.current_envelope_point(*point), streams=[self.point_pipe])
        # the tap stream hangs on the star's layer: on the map's DynamicMap (which returns an Overlay,
        # itself overlaid with the star) the Bokeh tap never reached Python (holoviews#3533; checked in
        # headless Chromium by tests/freeplay_app/test_browser_aircraft.py)
        self.tap = hv.streams.SingleTap(source=current, x=None, y=None)
        self.tap.add_subscriber(self._on_tap)
        self._doc = pn.state.curdoc          # the session's document (None outside a server)
        # (dragging the star with a PointDraw stream was dropped: its tool competes for the tap gesture)
        self.pane = pn.pane.HoloViews((heat * base * current).opts(hv.opts.Overlay(active_tools=["tap"], show_legend=False)),
                                      sizing_mode="stretch_width", min_height=300, css_classes=["fp-envelope-map"],
                                      linked_axes=False)
        self.progress = pn.indicators.Progress(value=0, max=1, bar_color="info", sizing_mode="stretch_width",
                                               height=10, css_classes=["fp-map-progress"])
        self.text = pn.pane.HTML("", sizing_mode="stretch_width", styles={"font-size": "0.85em"},
                                 css_classes=["fp-map-text"])
        self.results_text = pn.pane.HTML("", visible=False, sizing_mode="stretch_width",
                                         styles={"font-size": "0.85em"}, css_classes=["fp-sweep-results"])
        self.layout = pn.Column(self.colour, self.panel_select, self.colour_text, self.pane, self.progress, self.text,
                                self.results_text, sizing_mode="stretch_width", margin=0)
        self._results_poll = None
        self._results_version = None
        study.param.watch(self._on_point, ["mach", "altitude_ft"])
        study.param.watch(self._on_surface, ["surface", "info"])
        self.param.watch(self._on_surface, ["start_map"])
        self._on_surface()
        self.poll_results()

    # ------------------------------------------------------------ data
    def _model(self):
        from .core.envelope import has_envelope
        try:
            m = self.study.model_object
        except Exception:
            return None
        return m if has_envelope(m) else None

    def _map_data(self):
        s = self.study
        model = self._model()
        if model is None:
            return ([], [], "", [])
        job = self._job
        pts = list(job.points) if job is not None else []
        return (model.meta["envelope"].get("boundary") or [], pts, s.surface,
                job.grid if job is not None else [])

    # ------------------------------------------------------------ sweep outputs
    def set_sweep_rows(self, rows: list, source: str = SWEEP_SOURCE, cell: tuple | None = None) -> None:
        """Rows of ``source`` (with ``mach``, ``altitude_ft``) whose numeric outputs the map may colour.

        Parameters
        ----------
        rows : list of dict
            Sweep rows (the columns of :mod:`freeplay_app.core.results`); ``[]`` removes the source.
        source : str
            Where they come from (the colour choice names it).
        cell : (float, float), optional
            (Mach step, altitude step [ft]) of the source's whole grid (default: from the rows so far).
        """
        rows = list(rows or [])
        had = bool(self._sources.get(source))
        if rows:
            self._sources[source] = {"rows": rows, "cell": cell}
        else:
            self._sources.pop(source, None)
        self._update_colours(first=source if rows and not had else None)
        self._send_sweep()

    def sweep_rows(self, source: str = SWEEP_SOURCE) -> list:
        """The rows of ``source`` (all models and surfaces)."""
        return list((self._sources.get(source) or {}).get("rows", []))

    def _update_colours(self, first: str | None = None) -> None:
        """The colour choices of every source; a source's first rows show its allowable freeplay (or its
        first output) unless another output is chosen."""
        options = {FLUTTER_COLOUR: FLUTTER_COLOUR}
        for source, src in self._sources.items():
            for out in sweep_map.map_outputs(src["rows"]):
                options[f"{sweep_map.output_label(out)} — {source}"] = (source, out)
        value = self.colour.value if self.colour.value in options.values() else FLUTTER_COLOUR
        if first is not None and value == FLUTTER_COLOUR:
            mine = [v for v in options.values() if isinstance(v, tuple) and v[0] == first]
            pick = [v for v in mine if v[1] == "allowable_freeplay_deg"] or mine
            if pick:
                value = pick[0]
        if options != self.colour.options:
            self.colour.options = options
        self.colour.value = value
        self.colour.visible = len(options) > 1

    def _study_rows(self, rows: list) -> list:
        """The rows of the study's model (registry name of their ``model``/``element_kind``) and surface."""
        s = self.study
        names: dict = {}
        reg = getattr(s, "_registry", None)

        def model_of(r):
            key = (r.get("model"), r.get("element_kind"))
            if key not in names:
                try:
                    names[key] = None if key[0] is None else registry_name(key[0], key[1], reg)
                except (ValueError, KeyError):
                    names[key] = key[0]
            return names[key]
        rows = [r for r in rows if r.get("model") is None or model_of(r) == s.model]
        if any(r.get("surface") is not None for r in rows):
            rows = [r for r in rows if r.get("surface") == s.surface]
        return rows

    def _sweep_data(self):
        """(rows, output, cell) of the heat layer and the rows' description for the colour text."""
        v = self.colour.value
        src = self._sources.get(v[0]) if isinstance(v, tuple) else None
        if src is None:
            self.panel_select.visible = False
            return ([], None, None)
        rows = self._study_rows(src["rows"])
        groups = sweep_map.panels(rows)
        if len(groups) > 1:
            labels = list(groups)
            if self.panel_select.options != labels:
                self.panel_select.options = labels
            if self.panel_select.value not in labels:
                self.panel_select.value = labels[0]
            rows = groups[self.panel_select.value]
        self.panel_select.visible = len(groups) > 1
        return (rows, v[1], src["cell"])

    def _send_sweep(self):
        data = self._sweep_data()
        rows, out, _ = data
        vals = [r[out] for r in rows if isinstance(r.get(out), (int, float)) and not isinstance(r.get(out), bool)
                and np.isfinite(r[out])] if out else []
        self.colour_text.visible = out is not None
        if out is not None:
            scale = "RdBu: red → blue" if out == "flutter_margin" else "viridis: dark blue → yellow"
            source = self.colour.value[0]
            if not rows:
                text = (f"Colour: {sweep_map.output_label(out)}; the {source} has no points of "
                        f"{self.study.model} / {self.study.surface} (yet)")
            else:
                rng = f"{min(vals):.3g} … {max(vals):.3g} ({scale})" if vals else "no value at these points"
                text = (f"Colour: {sweep_map.output_label(out)}, {rng}; {len(vals)} of {len(rows)} points with a "
                        f"value ({source})")
            self.colour_text.object = (f'<span class="fp-map-colour-note" data-cells="{len(vals)}">'
                                       f'{html.escape(text)}</span>')
        if data != self.sweep_pipe.data:
            self.sweep_pipe.send(data)

    # ------------------------------------------------------------ the server's results folder
    def poll_results(self) -> None:
        """Show the server's results folder as it is now (:func:`freeplay_app.results_source.snapshot`);
        keeps polling (every ``results_poll_s``) until its sweep is complete."""
        snap = results_source.snapshot()
        if snap is None:
            self.results_text.visible = False
            self._stop_results_polling()
            return
        if snap.version != self._results_version:
            self._results_version = snap.version
            if snap.error:
                self.set_sweep_rows([], RESULTS_SOURCE)
                msg = f"<b>Sweep results not shown: {html.escape(snap.error)}</b>"
            else:
                self.set_sweep_rows(snap.rows, RESULTS_SOURCE)
                models = sorted({str(r.get("model")) for r in snap.rows})
                state = "complete" if snap.complete else "running or stopped: re-read as it fills"
                msg = html.escape(f"Sweep results {snap.folder.name}: {len(snap.rows)} of {snap.n_points} points "
                                  f"({snap.failed} failed; {state}); model {', '.join(models) or '—'}")
            self.results_text.object = (f'<span class="fp-sweep-results-note" data-rows="{len(snap.rows)}" '
                                        f'data-complete="{int(snap.complete)}">{msg}</span>')
            self.results_text.visible = True
        if snap.complete:
            self._stop_results_polling()
        else:
            self._start_results_polling()

    def _start_results_polling(self):
        if self._results_poll is None:     # None without a server: poll_results() is called by hand
            self._results_poll = start_periodic(self.poll_results, 1000 * self.results_poll_s)

    def _stop_results_polling(self):
        stop_periodic(self._results_poll)
        self._results_poll = None

    def _on_surface(self, *_):
        if self._sources:
            self._send_sweep()
        try:
            self._show_map()
        except Exception as exc:   # the map must never stop the study
            log.exception("envelope map failed")
            self.text.object = html.escape(f"envelope map unavailable ({type(exc).__name__}: {exc})")

    def _show_map(self):
        model = self._model()
        self.layout.visible = model is not None
        if model is None:
            self._job = None
            return
        self._job = flutter_map_job(model, self.study.surface, start=self.start_map)
        self._shown = -1
        self._refresh()
        if not self._job.done and self._job.started:
            self._start_polling()

    def _start_polling(self):
        if self._poll is None:             # None without a server: _refresh() is called by hand
            self._poll = start_periodic(self._refresh, 1000 * self.poll_s)

    def _stop_polling(self):
        stop_periodic(self._poll)
        self._poll = None

    def close(self) -> None:
        """The session ended: stop polling and let go of its document (the shared map job continues)."""
        self._stop_polling()
        self._stop_results_polling()
        self._doc = None
        self._job = None

    def _refresh(self):
        """Draw the points computed since the last call; stop polling when the map is complete."""
        job = self._job
        if job is None:
            self._stop_polling()
            return
        n = len(job.points)
        if n != self._shown:
            self._shown = n
            self.map_pipe.send(self._map_data())
        total = max(len(job.grid), 1)
        self.progress.max = total
        self.progress.value = min(n, total)
        self.progress.bar_color = "danger" if job.error else ("success" if job.done else "info")
        flutters = sum(1 for p in job.points if p["flutters"])
        surf = job.surface if job.surface != SURFACE_ALL else "every surface"
        state = "done" if job.done else "computing …"
        msg = (f'<span class="fp-map" data-done="{int(job.done)}">Zero-stiffness flutter map ({html.escape(surf)} '
               f'free): {n}/{len(job.grid)} points, {state}; '
               f'<b style="color:#d62728">●</b> flutters with the surface free ({flutters}), '
               f'<b style="color:#2ca02c">●</b> no zero-stiffness flutter ({n - flutters}), '
               f'<b style="color:#bbbbbb">●</b> not computed yet, <b style="color:#ff7f0e">★</b> current point. '
               f'Click the map to move the envelope point.</span>')
        if job.error:
            msg += f"<br><b>{html.escape(job.error)}</b>"
        self.text.object = msg
        if job.done:
            self._stop_polling()

    # ------------------------------------------------------------ interaction
    def _on_point(self, *_):
        s = self.study
        if self.point_pipe.data != (s.mach, s.altitude_ft):
            self.point_pipe.send((s.mach, s.altitude_ft))

    def move_to(self, mach: float, altitude_ft: float) -> bool:
        """Set the study's envelope point (Mach rounded to 0.001, altitude to 25 ft); False if refused."""
        if mach is None or altitude_ft is None or not (np.isfinite(mach) and np.isfinite(altitude_ft)):
            return False
        s = self.study
        m = round(float(mach), 3)
        h = round(float(altitude_ft) / 25.0) * 25.0
        (m_lo, m_hi), (h_lo, h_hi) = s.param.mach.bounds, s.param.altitude_ft.bounds
        from .core.envelope import inside_boundary
        model = self._model()
        boundary = None if model is None else model.meta["envelope"].get("boundary")
        if not (m_lo <= m <= m_hi and h_lo <= h <= h_hi) or (boundary is not None
                                                             and not inside_boundary(m, h, boundary)):
            s.error = (f"Mach {m:g} at {h:g} ft is outside the flight envelope (the polygon of the map; "
                       f"Mach {m_lo:g}-{m_hi:g}, {h_lo:g}-{h_hi:g} ft) — showing the last good result")
            return False
        s.param.update(mach=m, altitude_ft=h)     # one change: one run
        return not s.error

    def _on_tap(self, x=None, y=None, **_):
        if x is None or y is None:
            return
        doc = self._doc
        if doc is not None and doc.session_context is not None:
            # HoloViews delivers the tap while it holds the document: changes made in this call (the
            # study's point, the URL, the new run) were not sent to the browser.  Move on the next tick.
            doc.add_next_tick_callback(lambda: self.move_to(x, y))
        else:
            self.move_to(x, y)

    def __panel__(self):
        return self.layout
