"""The "Allowable freeplay" view: per surface × element kind (× combined) over the envelope.

:class:`LimitsTable` (a ``param.Parameterized``, no widgets) computes the
table of ``freeplay limits`` for each element kind of the study's aircraft
(``vla-bush``, ``vla-actuator``): for every control surface alone (aileron =
both ailerons, elevator, rudder) the allowable freeplay by the 0.12 g RMS
pilot-seat criterion at its critical envelope point, and the combined
limits (all surfaces at once, thesis 5.2.4/5.3.4).  The numbers come from
:func:`freeplay_app.cli.limits_table` (:func:`solver.limits.surface_limits`,
:func:`solver.limits.combined_limits`) on the grid of
:func:`freeplay_app.cli.envelope_grid_points`, so the app's table is the
CLI's.  The runs go to the app's Dask cluster (:mod:`freeplay_app.core.app_cluster`:
one LocalCluster per server process, started on the first table, closed at
exit) — the engine of ``freeplay limits`` — driven from a background thread
of the ``background`` lane of :mod:`freeplay_app.core.work` (the page stays
responsive; *Cancel* stops handing out runs and cancels those not started).
Rows fill in as the points arrive: each surface's running minimum over the
points done so far (marked provisional), then its final row, then the
combined rows.

Each run that arrives is also a *map row* (:func:`map_row`, in
:attr:`LimitsTable.map_rows`): the columns of a ``freeplay sweep`` row of the
``allowable`` analysis (:func:`freeplay_app.core.jobs.allowable_outputs`:
allowable freeplay, RMS seat acceleration and LCO hinge amplitude at the
run freeplay …; degrees and feet, as the sweep's case fields), so the
session's envelope map (:class:`freeplay_app.envelope_view.EnvelopeView`)
colours the table's points with the code that draws a sweep's results.

:class:`LimitsView` (a ``pn.viewable.Viewer``) shows the controls, a progress
bar, the table and the CSV download, and hands the map rows to the envelope
map at most every ``map_publish_s`` while the table runs.
"""
from __future__ import annotations

import html
import io
import logging
import math
import time

import panel as pn
import param

from . import export, sweep_map
import models as _models

from .core import case as core_case
from .core import display
from .core import jobs
from .core.case import Case
from .core.sweep import OUTPUTS
from .envelope_view import LIMITS_SOURCE, EnvelopeView
from .study import ELEMENT_KINDS, Study
from .task_card import BackgroundJob, TaskCard

__all__ = ["LimitsTable", "LimitsView", "TABLE_COLUMNS", "map_row"]

log = logging.getLogger(__name__)

#: columns of the table (keys of :attr:`LimitsTable.rows`), with their units
TABLE_COLUMNS = ("element_kind", "surface", "elements", "allowable_freeplay_deg", "mach", "altitude_ft",
                 "seat_accel_rms_g", "frequency_hz", "note")


class _Progress:
    """``progress(done, total)`` for :func:`freeplay_app.cli.limits_table` with a phase and a cancel flag."""

    def __init__(self, table: "LimitsTable", kind: str, index: int, n_kinds: int):
        self.table, self.kind, self.index, self.n_kinds = table, kind, index, n_kinds
        self.phase = ""

    def __call__(self, done: int, total: int) -> None:
        if self.table._task is not None:
            self.table._task.check()         # raises work.Cancelled once the user cancelled
        part = (0.0, 0.6) if self.phase.startswith("surfaces") else (0.6, 1.0)
        frac = part[0] + (part[1] - part[0]) * done / max(total, 1)
        self.table._progress = ((self.index + frac) / self.n_kinds,
                                f"{self.kind}: {self.phase or 'runs'} {done}/{total}")


class LimitsTable(BackgroundJob):
    """The allowable-freeplay table of an aircraft family over its envelope.

    Parameters
    ----------
    family : str
        Family key of the registry's ``FAMILIES``, e.g. ``"vla"`` (models ``vla-bush``, ``vla-actuator``).
    registry : module-like, optional
        As for :class:`freeplay_app.study.Study`.
    """

    family = param.String("vla", doc="Family key of the registry's FAMILIES (its models differ in element kind).")
    kinds = param.ListSelector(default=list(ELEMENT_KINDS), objects=list(ELEMENT_KINDS), label="Element kinds")
    altitude_step_ft = param.Number(2500.0, bounds=(500.0, 15000.0), step=500.0, label="Altitude step (ft)",
                                    doc="Grid of the envelope: the tabulated GAF Mach numbers × this altitude step.")
    freeplay_deg = param.Number(0.5, bounds=(0.01, 5.0), step=0.01, label="Freeplay of the runs ±δ0 (deg)",
                                doc="δ0 of the limit runs; the allowable freeplay scales out of it.")
    duration_s = param.Number(3.0, bounds=(0.5, 10.0), step=0.5, label="Simulated duration per run (s)")
    combined = param.Boolean(True, label="Combined limits (all surfaces at once)")

    rows = param.List(default=[], precedence=-1, doc="The table (dicts with the keys of TABLE_COLUMNS).")
    map_rows = param.List(default=[], precedence=-1,
                          doc="One row per surface and point run so far, with the columns of a sweep row (map_row).")
    map_cells = param.Dict(default={}, precedence=-1,
                           doc="Registry model name -> (Mach step, altitude step [ft]) of its grid.")

    def __init__(self, registry=None, executor=None, **params):
        super().__init__(**params)
        self._registry = registry
        self._executor = executor
        self._partial: list = []
        self._map_partial: list = []
        self._cells: dict = {}

    # ------------------------------------------------------------ compute
    def model_names(self) -> list[str]:
        """Registry names of the selected kinds of the family (the registry's ``FAMILIES``)."""
        members = (getattr(self._registry or _models, "FAMILIES", None) or {}).get(self.family, {})
        return [members[k] for k in self.kinds if k in members]

    def compute(self) -> list[dict]:
        """Compute the table in the calling thread; returns the rows.

        Raises
        ------
        freeplay_app.core.work.Cancelled
            If :meth:`cancel` was called.
        ValueError
            Bad settings (no kind selected, a model without envelope …).
        """
        if not self.kinds:
            raise ValueError("select at least one element kind")
        for v, name in ((self.freeplay_deg, "freeplay"), (self.altitude_step_ft, "altitude step"),
                        (self.duration_s, "duration")):
            if v is None or not math.isfinite(v) or v <= 0:
                raise ValueError(f"{name} must be a finite number > 0, got {v}")
        rows = []
        names = self.model_names()
        reg = self._registry or _models
        ex = self._executor
        if ex is None:
            from .core.app_cluster import cluster_executor
            ex = cluster_executor()
        self._partial, self._map_partial, self._cells = [], [], {}
        map_done: list = []
        for i, name in enumerate(names):
            model = core_case.load(name, registry=reg)
            kind = model.elements[0].kind
            bar = _Progress(self, kind, i, len(names))
            case = Case(model=name, freeplay_deg=self.freeplay_deg, duration_s=self.duration_s)
            live = _LiveRows(kind, name, self.freeplay_deg, self.duration_s)
            try:        # the map cells of the whole grid (not of the first points to arrive)
                self._cells = {**self._cells, name: sweep_map.grid_cell(
                    jobs.envelope_grid_points(model, self.altitude_step_ft))}
            except ValueError:
                pass                   # bad settings: jobs.limits says so
            doc = jobs.limits(case, altitude_step_ft=self.altitude_step_ft, combined=self.combined,
                              progress=bar, registry=reg, executor=ex,
                              on_row=lambda ev, live=live: self._arrived(rows, map_done, live, ev))
            rows.extend(_rows(kind, doc))
            map_done.extend(live.map_rows())
            self._partial, self._map_partial = list(rows), list(map_done)
        return rows

    def _arrived(self, done_rows: list, map_done: list, live: "_LiveRows", event: dict) -> None:
        """A result of the running kind arrived: publish the rows so far (read by :meth:`poll`)."""
        if self._task is not None:
            self._task.check()
        live.add(event)
        self._partial = list(done_rows) + live.rows()
        if event["kind"] == "point":
            self._map_partial = list(map_done) + live.map_rows()

    def start(self) -> bool:
        """Start :meth:`compute` on a background thread (False if one is running)."""
        if self._task is not None and not self._task.done:
            return False
        self._map_partial, self._cells = [], {}

        def run(task):
            t0 = time.perf_counter()
            rows = self.compute()
            self._progress = (1.0, f"done in {time.perf_counter() - t0:.0f} s")
            return rows
        return self._submit(run, "allowable-freeplay table", ("limits", id(self)), map_rows=[], map_cells={})

    def _publish(self, alive: bool) -> dict:
        updates = {}
        if alive and self._partial != self.rows:
            updates["rows"] = list(self._partial)          # the rows so far (provisional ones marked)
        if self._cells != self.map_cells:
            updates["map_cells"] = dict(self._cells)
        if len(self._map_partial) != len(self.map_rows):
            updates["map_rows"] = list(self._map_partial)  # each point run so far (also of a cancelled table)
        return updates

    def _finished(self, value) -> dict:
        return {"rows": list(value)}

    def _failed(self, exc: BaseException) -> str:
        if isinstance(exc, (ValueError, KeyError)):        # bad settings: their message
            return str(exc.args[0] if exc.args else exc)
        log.error("allowable-freeplay table failed", exc_info=exc)
        return f"{type(exc).__name__}: {exc}"

    def csv(self) -> str:
        """The table as CSV (:func:`freeplay_app.export.limits_csv`)."""
        return export.limits_csv(self.rows)


def map_row(model: str, kind: str, freeplay_deg: float, duration_s: float, event: dict) -> dict:
    """The sweep row of the run a ``"point"`` event of :func:`freeplay_app.core.jobs.limits_table` carries.

    Parameters
    ----------
    model : str
        Registry name of the table's model (e.g. ``"vla-bush"``).
    kind : str
        Its element kind.
    freeplay_deg : float
        δ0 of the limit runs [deg].
    duration_s : float
        Simulated time per run [s].
    event : dict
        ``{"kind": "point", "surface", "point": {mach, altitude_ft [ft], speed_m_s, density_kg_m3, gaf_mach,
        allowable_* outputs}}``.

    Returns
    -------
    dict
        The case fields (``model``, ``element_kind``, ``surface``, ``mach``, ``altitude_ft``, ``freeplay_deg``,
        ``duration_s``), the common outputs (``point_speed_m_s``, ``point_density_kg_m3``, ``gaf_mach``), the
        ``allowable`` analysis' outputs and ``status`` / ``error``: a row as :mod:`freeplay_app.core.results`
        stores it for a sweep of the ``allowable`` analysis over the envelope.
    """
    p = event["point"]
    outputs = {k: p.get(k) for k in OUTPUTS["allowable"]}
    return {"model": model, "element_kind": kind, "surface": event["surface"], "mach": p["mach"],
            "altitude_ft": p["altitude_ft"], "freeplay_deg": freeplay_deg, "duration_s": duration_s,
            "point_speed_m_s": p.get("speed_m_s"), "point_density_kg_m3": p.get("density_kg_m3"),
            "gaf_mach": p.get("gaf_mach"), **outputs, "status": "ok", "error": None}


class _LiveRows:
    """The rows of one element kind while its table runs: each surface's running minimum, then its row;
    and the map row of every point run (:func:`map_row`)."""

    def __init__(self, kind: str, model: str = "", freeplay_deg: float = 0.0, duration_s: float = 0.0):
        self.kind, self.model, self.freeplay_deg, self.duration_s = kind, model, freeplay_deg, duration_s
        self.surfaces: dict = {}           # surface -> row (provisional or final)
        self.points: dict = {}             # (surface, mach, altitude_ft) -> map row

    def add(self, ev: dict) -> None:
        if ev["kind"] == "point":
            if ev.get("point") is not None:
                r = map_row(self.model, self.kind, self.freeplay_deg, self.duration_s, ev)
                self.points[(r["surface"], r["mach"], r["altitude_ft"])] = r
            a = ev["allowable_freeplay_deg"]
            self.surfaces[ev["surface"]] = {
                "element_kind": self.kind, "surface": ev["surface"], "elements": "",
                "allowable_freeplay_deg": a, **_fmt_point(ev["critical"]),
                "seat_accel_rms_g": ev["seat_accel_rms_g"], "frequency_hz": ev["frequency_hz"],
                "note": f"provisional: {ev['done']} of {ev['total']} points done"
                        + ("" if a is not None else ", no LCO yet")}
        elif ev["kind"] == "surface":
            self.surfaces[ev["row"]["surface"]] = _rows(self.kind, {"surfaces": [ev["row"]]})[0]

    def rows(self) -> list:
        return list(self.surfaces.values())

    def map_rows(self) -> list:
        return list(self.points.values())


def _fmt_point(p: dict) -> dict:
    return {"mach": p.get("mach"), "altitude_ft": p.get("altitude_ft")}


def _band_note(r: dict) -> str:
    """Note of a surface row whose critical LCO is above the model's modal cut-off ("" otherwise)."""
    if not r.get("critical_above_cutoff"):
        return ""
    cut, a_in, c_in = r["model_cutoff_hz"], r.get("allowable_within_cutoff_deg"), r.get("critical_within_cutoff")
    msg = (f"critical LCO at {display.with_unit(r['frequency_hz'], 'Hz')}, above the model's {cut:g} Hz modal "
           "cut-off (modes not verified there)")
    if a_in is None:
        return msg + f"; no LCO within {cut:g} Hz at the grid points"
    return (msg + f"; within {cut:g} Hz: ±{display.with_unit(a_in, 'deg')} at "
            f"{display.flight_point(c_in['mach'], c_in['altitude_ft'])} "
            f"({display.with_unit(c_in['frequency_hz'], 'Hz')})")


def _rows(kind: str, doc: dict) -> list[dict]:
    """Rows of the app's table from the ``limits_table`` document of one element kind."""
    out = []
    for r in doc["surfaces"]:
        a = r["allowable_freeplay_deg"]
        out.append({"element_kind": kind, "surface": r["surface"], "elements": " + ".join(r["elements"]),
                    "allowable_freeplay_deg": a, **_fmt_point(r), "seat_accel_rms_g": r.get("seat_accel_rms_g"),
                    "frequency_hz": r.get("frequency_hz"),
                    "note": _band_note(r) if a is not None
                    else "no LCO at the grid points (no zero-stiffness flutter)"})
    for meth, c in (doc.get("combined") or {}).items():
        if not c:
            continue
        fp = ", ".join(f"{k} ±{display.sig(v)}" for k, v in c["freeplay_deg"].items())
        out.append({"element_kind": kind, "surface": f"combined ({meth})", "elements": fp + " deg",
                    "allowable_freeplay_deg": min(c["freeplay_deg"].values()) if c["freeplay_deg"] else None,
                    **_fmt_point(c), "seat_accel_rms_g": c.get("seat_accel_rms_g"), "frequency_hz": None,
                    "note": c.get("note", "")})
    return out


class LimitsView(pn.viewable.Viewer):
    """Controls, progress bar, table and CSV download of a :class:`LimitsTable` for a session's study.

    Parameters
    ----------
    study : Study
    envelope : EnvelopeView, optional
        The session's envelope map: gets the table's map rows (source
        :data:`~freeplay_app.envelope_view.LIMITS_SOURCE`) as they arrive.
    map_publish_s : float
        Hand new map rows to the envelope map at most this often while the table runs [s] (the last ones
        when it stops).
    """

    study = param.ClassSelector(class_=Study, constant=True)
    envelope = param.ClassSelector(class_=EnvelopeView, default=None, allow_None=True, constant=True)
    map_publish_s = param.Number(1.0, bounds=(0, 30), precedence=-1)

    def __init__(self, study: Study, envelope: EnvelopeView | None = None, **params):
        super().__init__(study=study, envelope=envelope, **params)
        self._map_pending = False
        self._map_sent = -math.inf
        self.table = LimitsTable(registry=getattr(study, "_registry", None))
        t = self.table
        W = pn.widgets
        self.w_kinds = W.CheckBoxGroup.from_param(t.param.kinds, inline=True, css_classes=["fp-limits-kinds"])
        self.w_step = W.FloatInput.from_param(t.param.altitude_step_ft, width=160, css_classes=["fp-limits-step"])
        self.w_fp = W.FloatInput.from_param(t.param.freeplay_deg, width=160, css_classes=["fp-limits-freeplay"])
        self.w_dur = W.FloatInput.from_param(t.param.duration_s, width=160, css_classes=["fp-limits-duration"])
        self.w_comb = W.Checkbox.from_param(t.param.combined, css_classes=["fp-limits-combined"])
        self.b_run = W.Button(label="Compute over the envelope", color="primary", css_classes=["fp-limits-run"])
        self.b_run.on_click(lambda *_: self.start())
        # progress bar, status line and Cancel: the app's task card (freeplay_app/task_card.py)
        self.card = TaskCard(t, "fp-limits", flag="done", idle="not computed yet",
                             done=lambda: bool(t.rows) and not t.running, watch=("rows",), on_tick=self._publish_map)
        self.b_cancel, self.bar, self.text = self.card.b_cancel, self.card.bar, self.card.text
        self.alert = pn.pane.Alert("", alert_type="warning", visible=False, sizing_mode="stretch_width")
        self.grid = W.Tabulator(self._frame([]), disabled=True, show_index=False, sizing_mode="stretch_width",
                                css_classes=["fp-limits-table"], layout="fit_data_table")
        self.download = W.FileDownload(callback=lambda: io.StringIO(self.table.csv()), filename="allowable_freeplay.csv",
                                       label="Allowable freeplay table (CSV)", color="primary",
                                       variant="outline", disabled=True, css_classes=["fp-limits-csv"])
        t.param.watch(self._on_table, ["rows", "progress", "status", "running", "error"])
        t.param.watch(self._on_map_rows, ["map_rows", "map_cells"])
        study.param.watch(self._on_model, ["model", "info"])
        self._on_model()
        self._on_table()

    @staticmethod
    def _frame(rows):
        """The table for the page: numbers with units (:func:`freeplay_app.core.display.limits_table_text`)."""
        import pandas as pd
        cols = [h for h, _ in display.LIMITS_HEADINGS]
        return pd.DataFrame(display.limits_table_text(rows), columns=cols)

    def _on_model(self, *_):
        s = self.study
        info = s.info
        fam = core_case.family_key(s.model, s._registry)
        ok = info is not None and info.aircraft and fam is not None
        if ok:
            if fam != self.table.family and not self.table.running:
                self.table.param.update(family=fam, rows=[], map_rows=[], map_cells={})
            kinds = list(core_case.family_members(s.model, s._registry))
            self.table.param.kinds.objects = kinds
            self.table.kinds = [k for k in self.table.kinds if k in kinds] or kinds
        self.b_run.disabled = not ok or self.table.running
        self.alert.object = ("" if ok else "The allowable-freeplay table needs an aircraft model with a flight "
                             "envelope (vla-bush / vla-actuator).")
        self.alert.visible = not ok

    def start(self):
        """Start the table in the background (and poll its progress)."""
        if not self.table.start():
            return
        self.b_run.disabled = True
        self.card.start_polling()

    def close(self) -> None:
        """The session ended: cancel its table (stops after the current run) and stop polling."""
        self.card.close()

    # ------------------------------------------------------------ the envelope map
    def _on_map_rows(self, *_):
        self._map_pending = True
        self._publish_map(force=not self.table.map_rows)     # a cleared table clears the map at once

    def _publish_map(self, force: bool = False) -> bool:
        """Hand the table's map rows to the envelope map if new ones wait and ``map_publish_s`` has passed
        (at once when the table is not running or ``force``); True if sent."""
        env = self.envelope
        if env is None or not self._map_pending:
            return False
        now = time.monotonic()
        if not force and self.table.running and now - self._map_sent < self.map_publish_s:
            return False
        t = self.table
        cells = t.map_cells
        cell = cells.get(self.study.model) or next(iter(cells.values()), None)
        env.set_sweep_rows(t.map_rows, LIMITS_SOURCE, cell)
        # (clearing the map does not hold back the first rows of the next table)
        self._map_pending, self._map_sent = False, (now if t.map_rows else -math.inf)
        return True

    def _on_table(self, *_):
        t = self.table
        done = bool(t.rows) and not t.running
        if t.error:
            self.alert.object, self.alert.visible = html.escape(t.error), True
        self.b_run.disabled = t.running
        self.download.disabled = not t.rows
        frame = self._frame(t.rows)
        if self.grid.value is None or done or not frame.equals(self.grid.value):
            self.grid.value = frame

    def __panel__(self):
        intro = pn.pane.Markdown(
            "Allowable freeplay by the **0.12 g RMS pilot-seat** criterion, per control surface alone (the others "
            "without freeplay) and combined (all at once), at the critical point of a Mach × altitude grid of the "
            "envelope (the same table as `freeplay limits --combined`). The response is homogeneous in δ0, so "
            "allowable = δ0 · 0.12 g / a_rms. \"no LCO\": no LCO at any grid point.",
            sizing_mode="stretch_width")
        controls = pn.Row(self.w_kinds, self.w_step, self.w_fp, self.w_dur, self.w_comb, sizing_mode="stretch_width")
        return pn.Column(intro, controls, pn.Row(self.b_run, self.b_cancel, self.download), self.bar, self.text,
                         self.alert, self.grid, sizing_mode="stretch_width")
