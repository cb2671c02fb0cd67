"""The bush-vs-actuator comparison view of an aircraft study (thesis section 5.4, Table 5.2).

:class:`KindComparison` (a ``param.Parameterized``, no widgets) runs the
study's current inputs — surface, freeplay, envelope point, disturbance,
duration — once with each element kind (``<family>-bush`` and
``<family>-actuator``) through the study's own run job
(:func:`solver.study.run_lco`), and tabulates side by side the LCO amplitude,
frequency, RMS seat acceleration and allowable freeplay, and the per-mode
maximum modal displacement, velocity and acceleration over the converged
window (:func:`solver.limits.modal_extremes`).

:class:`ComparisonView` (a ``pn.viewable.Viewer``) shows both hinge rotations
and seat accelerations in one plot each and the two tables; it recomputes
in the background when the study's run changes while the view is active.
"""
from __future__ import annotations

import html
import io
import logging
import math
from dataclasses import replace

import holoviews as hv
import panel as pn
import param

from . import export, plots
from .core import case as core_case
from .core import work
from .periodic import start_periodic, stop_periodic
from .cards import STATUS_LABELS
from .study import Study, _lco_job, load_model

__all__ = ["KindComparison", "ComparisonView", "comparison_rows", "modal_rows"]

log = logging.getLogger(__name__)


def comparison_rows(runs: dict) -> list[dict]:
    """Side-by-side metrics of ``{kind: LcoStudy}`` (display strings with units)."""
    def fmt(kind, lco):
        m = lco.metrics
        a = lco.allowable_freeplay_rad
        return {
            "status": STATUS_LABELS.get(m.status, m.status),
            "LCO amplitude max|δ| (deg)": "—" if m.status == "diverges" else f"{math.degrees(m.amplitude_rad):.4f}",
            "frequency (Hz)": f"{m.frequency_hz:.3f}" if (m.is_lco and math.isfinite(m.frequency_hz)) else "—",
            "seat RMS acceleration (g)": "—" if m.acceleration_rms_g is None else f"{m.acceleration_rms_g:.4f}",
            "allowable freeplay 0.12 g (deg)": ("—" if a is None else "∞ (decays)" if math.isinf(a)
                                                else f"{math.degrees(a):.4f}"),
            "run time (ms)": f"{1e3 * lco.run_time_s:.0f}",
        }
    cols = {k: fmt(k, v) for k, v in runs.items() if v is not None}
    if not cols:
        return []
    keys = list(next(iter(cols.values())))
    return [{"quantity": q, **{k: cols[k][q] for k in cols}} for q in keys]


def modal_rows(runs: dict) -> list[dict]:
    """Per mode: max |ξ|, |ξ'|, |ξ''| of each kind over the converged window (thesis Table 5.2).

    Diverging runs have no converged window and are left out.
    """
    from solver.limits import modal_extremes
    tables = {k: modal_extremes(v) for k, v in runs.items() if v is not None and v.metrics.status != "diverges"}
    if not tables:
        return []
    n = min(len(t) for t in tables.values())
    out = []
    for i in range(n):
        row = {"mode": next(iter(tables.values()))[i]["mode"]}
        for q, tag in (("max_displacement", "max |ξ|"), ("max_velocity", "max |ξ'| (1/s)"),
                       ("max_acceleration", "max |ξ''| (1/s²)")):
            for k, t in tables.items():
                row[f"{tag} {k}"] = float(t[i][q])
        out.append(row)
    return out


class KindComparison(param.Parameterized):
    """The study's current case with each element kind.

    Parameters
    ----------
    study : Study
        The study whose inputs are compared (an aircraft with ``-bush``/``-actuator`` models).
    """

    study = param.ClassSelector(class_=Study, constant=True)
    runs = param.Dict(default={}, precedence=-1, doc="{kind: LcoStudy} of the last comparison.")
    running = param.Boolean(False, precedence=-1)
    error = param.String("", precedence=-1)

    def __init__(self, study: Study, **params):
        super().__init__(study=study, **params)
        self._task = None
        self._result = None
        self._key = None

    def family_models(self) -> dict:
        """{kind: registry name} of the study's model family ({} if the model has no kind siblings)."""
        s = self.study
        sib = core_case.family_members(s.model, s._registry)
        return sib if len(sib) > 1 else {}

    def compute(self) -> dict:
        """Run both kinds inline; returns ``{kind: LcoStudy}``.

        Raises
        ------
        ValueError
            The study's inputs are invalid, or its model has no bush/actuator pair.
        """
        fam = self.family_models()
        if not fam:
            raise ValueError(f"{self.study.model} has no bush/actuator pair of models to compare")
        inp = self.study.inputs()
        out = {}
        for kind, name in fam.items():
            model = load_model(name, None, self.study._registry)
            out[kind] = _lco_job(model, replace(inp, model=name, element_kind=kind))
        return out

    def start(self) -> bool:
        """Compute in a background thread (the result is published by :meth:`poll`)."""
        if self._task is not None and not self._task.done:
            return False
        try:
            key = self.study.inputs().key("lco")
        except (ValueError, KeyError) as exc:
            self.error = exc.args[0] if exc.args else str(exc)
            return False
        if key == self._key and self.runs:
            return False
        self._key = key
        self.running = True

        def run(task):
            try:
                self._result = self.compute()
            except (ValueError, KeyError) as exc:
                self._result = ValueError(exc.args[0] if exc.args else str(exc))
            except Exception as exc:   # a message, never a traceback
                log.exception("bush/actuator comparison failed")
                self._result = RuntimeError(f"{type(exc).__name__}: {exc}")
        # a newer comparison of this view supersedes the previous one (one background mechanism)
        self._task = work.worker("background").submit(run, name="bush/actuator comparison",
                                                        group=("compare", id(self)))
        return True

    def poll(self) -> bool:
        """Publish a finished comparison; True while one is running."""
        alive = self._task is not None and not self._task.done
        res = self._result
        if not alive and res is not None:
            self._result = None
            if isinstance(res, Exception):
                self.param.update(error=str(res), running=False)
            else:
                self.param.update(runs=res, error="", running=False)
        elif not alive and self.running:
            self.running = False
        return alive

    def wait(self, timeout_s: float | None = None) -> None:
        if self._task is not None:
            import concurrent.futures
            try:
                self._task.future.result(timeout_s)
            except (concurrent.futures.TimeoutError, concurrent.futures.CancelledError, work.Cancelled):
                pass
        self.poll()


class ComparisonView(pn.viewable.Viewer):
    """Plots and tables of a :class:`KindComparison`; recomputes when the study's run changes and
    the view is active (``active``, set by the app's tabs)."""

    study = param.ClassSelector(class_=Study, constant=True)
    active = param.Boolean(False)

    def __init__(self, study: Study, **params):
        super().__init__(study=study, **params)
        self.cmp = KindComparison(study)
        self.pipe = hv.streams.Pipe(data={}, rename={"data": "runs"})
        kw = dict(sizing_mode="stretch_width", min_height=280, linked_axes=False)
        self.hinge_pane = pn.pane.HoloViews(hv.DynamicMap(plots.comparison_hinge_plot, streams=[self.pipe]),
                                            css_classes=["fp-compare-hinge"], **kw)
        self.acc_pane = pn.pane.HoloViews(hv.DynamicMap(plots.comparison_acceleration_plot, streams=[self.pipe]),
                                          css_classes=["fp-compare-acc"], **kw)
        import pandas as pd
        self.metrics = pn.widgets.Tabulator(pd.DataFrame({"quantity": []}), disabled=True, show_index=False, sizing_mode="stretch_width",
                                            css_classes=["fp-compare-table"])
        self.modal = pn.widgets.Tabulator(pd.DataFrame({"mode": []}), disabled=True, show_index=False, sizing_mode="stretch_width",
                                          height=360, css_classes=["fp-compare-modal"], layout="fit_data_table")
        self.text = pn.pane.HTML("", css_classes=["fp-compare-status"], sizing_mode="stretch_width")
        self.b_run = pn.widgets.Button(label="Compare bush and actuator", color="primary",
                                       css_classes=["fp-compare-run"])
        self.b_run.on_click(lambda *_: self.refresh(force=True))
        self.download = pn.widgets.FileDownload(
            callback=lambda: io.StringIO(export.modal_extremes_csv(modal_rows(self.cmp.runs))),
            filename="modal_extremes.csv", label="Modal extremes (CSV)", color="primary",
            variant="outline")
        self._poll = None
        self.cmp.param.watch(self._on_runs, ["runs", "error", "running"])
        study.param.watch(lambda *_: self.refresh(), ["lco"])
        self.param.watch(lambda *_: self.refresh(), ["active"])
        self._on_runs()

    def refresh(self, force: bool = False):
        """Start a comparison of the current inputs if the view is active (or ``force``)."""
        if not (self.active or force):
            return
        if not self.cmp.family_models():
            self.text.object = "The comparison needs an aircraft model with bush and actuator variants."
            return
        if self.cmp.start():
            self._on_runs()
            if self._poll is None:
                self._poll = start_periodic(self._tick, 300)

    def close(self) -> None:
        """The session ended: cancel the comparison of this view and stop polling."""
        self.active = False
        if self.cmp._task is not None:
            self.cmp._task.cancel()
        stop_periodic(self._poll)
        self._poll = None

    def _tick(self):
        if not self.cmp.poll():
            stop_periodic(self._poll)
            self._poll = None

    def _on_runs(self, *_):
        c = self.cmp
        import pandas as pd
        if c.runs:
            self.pipe.send(c.runs)
            self.metrics.value = pd.DataFrame(comparison_rows(c.runs))
            rows = modal_rows(c.runs)
            self.modal.value = pd.DataFrame(rows) if rows else pd.DataFrame({"mode": []})
        state = "computing …" if c.running else ("done" if c.runs else "not computed yet")
        msg = f'<span class="fp-compare" data-done="{int(bool(c.runs) and not c.running)}">{state}</span>'
        if c.error:
            msg += f" — <b>{html.escape(c.error)}</b>"
        self.text.object = msg

    def __panel__(self):
        intro = pn.pane.Markdown(
            "The current study (surface, freeplay, envelope point, disturbance) with **bush** (hinge spring) and "
            "with **actuator** (rod in series with the back-up structure) elements. Table 2: the largest modal "
            "displacement, velocity and acceleration of each mode over the converged window (thesis Table 5.2; "
            "modal units: the modes are mass-normalised).", sizing_mode="stretch_width")
        return pn.Column(intro, pn.Row(self.b_run, self.download), self.text,
                         pn.Row(self.hinge_pane, self.acc_pane, sizing_mode="stretch_width"),
                         "#### LCO side by side", self.metrics, "#### Maximum modal response per mode", self.modal,
                         sizing_mode="stretch_width")
