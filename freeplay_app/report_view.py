"""The app's *Clearance report* controls: build the report of the study's model in the background, then download it.

:class:`ReportBuilder` (a ``param.Parameterized``, no widgets) runs
:func:`freeplay_app.report.build_report` on the ``background`` lane of
:mod:`freeplay_app.core.work` (the page stays live; *Cancel* stops it at the
next job) and keeps the finished HTML.  :class:`ReportView` shows *Build
report*, *Cancel*, a progress bar and the *Download report* button
(``pn.widgets.FileDownload`` whose callback hands over the built file; it is
enabled once the report of the current model is ready).
"""
from __future__ import annotations

import html
import io
import logging
import time

import panel as pn
import param

from .core import work
from .report_sections import ReportSettings
from .study import Study

__all__ = ["ReportBuilder", "ReportView"]

log = logging.getLogger(__name__)


class ReportBuilder(param.Parameterized):
    """Builds one clearance report at a time in the background."""

    quick = param.Boolean(True, label="Quick report (bounded work: coarse envelope, its corners, 2 s runs)")
    progress = param.Number(0.0, bounds=(0, 1), precedence=-1)
    status = param.String("", precedence=-1)
    running = param.Boolean(False, precedence=-1)
    error = param.String("", precedence=-1)
    ready = param.String("", precedence=-1, doc="Model of the finished report ('' if none).")

    def __init__(self, **params):
        super().__init__(**params)
        self._task: work.Task | None = None
        self._progress = (0.0, "")
        self._html: str | None = None
        self._filename = "report.html"

    def start(self, model: str, element_kind: str | None = None) -> bool:
        """Start building the report of ``model`` (False if one is being built)."""
        if self._task is not None and not self._task.done:
            return False
        settings = ReportSettings(model=model, element_kind=element_kind, quick=self.quick, workers=1)
        self._html = None
        self._filename = f"{model}{'' if element_kind is None else '-' + element_kind}_clearance_report.html"
        self._progress = (0.0, "starting …")
        self.param.update(running=True, error="", ready="", progress=0.0, status="starting …")

        def run(task):
            from .report import build_report
            t0 = time.perf_counter()

            def progress(done, total, phase):
                task.report(done, total, phase)
                self._progress = (task.progress[0], f"{phase} ({100 * task.progress[0]:.0f} %)")
            text, _ = build_report(settings, progress, out=self._filename)
            self._progress = (1.0, f"ready ({time.perf_counter() - t0:.0f} s, {len(text) / 1e6:.1f} MB)")
            return text

        self._model = model
        self._task = work.worker("background").submit(run, name="clearance report", group=("report", id(self)))
        return True

    def cancel(self) -> None:
        if self._task is not None:
            self._task.cancel()

    def poll(self) -> bool:
        """Publish the task's progress and outcome (UI thread); True while it runs."""
        frac, text = self._progress
        t = self._task
        alive = t is not None and not t.done
        updates = {"progress": float(min(max(frac, 0.0), 1.0)), "status": text, "running": alive}
        if t is not None and t.done:
            ok, value = t.outcome()
            if ok:
                self._html = value
                updates["ready"] = self._model
            elif isinstance(value, work.Cancelled):
                updates.update(status="cancelled", progress=0.0)
            else:
                if not isinstance(value, ValueError):
                    log.error("clearance report failed", exc_info=value)
                updates.update(status="failed", error=f"{type(value).__name__}: {value}"[:300])
            self._task = None
        self.param.update(**updates)
        return alive

    def wait(self, timeout_s: float | None = None) -> None:
        """Wait for the build and publish (tests)."""
        if self._task is not None:
            import concurrent.futures
            try:
                self._task.future.result(timeout_s)
            except (concurrent.futures.TimeoutError, concurrent.futures.CancelledError, work.Cancelled, Exception):
                pass
        self.poll()

    @property
    def filename(self) -> str:
        return self._filename

    def file(self) -> io.StringIO:
        """The finished report (the *Download report* callback)."""
        return io.StringIO(self._html or "<!DOCTYPE html><p>no report built yet</p>")


class ReportView(pn.viewable.Viewer):
    """*Build report* / *Cancel* / progress / *Download report* for a session's study."""

    study = param.ClassSelector(class_=Study, constant=True)

    def __init__(self, study: Study, **params):
        super().__init__(study=study, **params)
        self.builder = b = ReportBuilder()
        W = pn.widgets
        self.w_quick = W.Checkbox.from_param(b.param.quick)
        self.b_build = W.Button(label="Build report", color="primary", variant="outline",
                                sizing_mode="stretch_width", css_classes=["fp-report-build"])
        self.b_cancel = W.Button(label="Cancel", color="warning", disabled=True, css_classes=["fp-report-cancel"])
        self.download = W.FileDownload(callback=b.file, filename=b.filename, label="Download report",
                                       color="primary", disabled=True, sizing_mode="stretch_width",
                                       css_classes=["fp-report-download"])
        self.bar = pn.indicators.Progress(value=0, max=1000, bar_color="info", sizing_mode="stretch_width", height=10,
                                          css_classes=["fp-report-progress"])
        self.text = pn.pane.HTML("", css_classes=["fp-report-status"], sizing_mode="stretch_width",
                                 styles={"font-size": "0.85em"})
        self.b_build.on_click(lambda *_: self.start())
        self.b_cancel.on_click(lambda *_: self.builder.cancel())
        self._poll = None
        b.param.watch(self._on_builder, ["progress", "status", "running", "error", "ready"])
        study.param.watch(self._on_model, ["model", "element_kind"])
        self._on_builder()

    def _on_model(self, *_):
        # a report of another model is not this page's report any more
        if self.builder.ready and self.builder.ready != self.study.model:
            self.builder.ready = ""

    def start(self) -> None:
        s = self.study
        if not self.builder.start(s.model, s.element_kind):
            return
        self.download.filename = self.builder.filename
        try:
            if pn.state.curdoc is not None and pn.state.curdoc.session_context is not None:
                self._poll = pn.state.add_periodic_callback(self._tick, period=500)
        except Exception:
            self._poll = None

    def _tick(self):
        if not self.builder.poll() and self._poll is not None:
            self._poll.stop()
            self._poll = None

    def _on_builder(self, *_):
        b = self.builder
        self.bar.value = int(1000 * b.progress)
        self.bar.bar_color = "danger" if b.error else ("success" if b.ready else "info")
        self.b_build.disabled = b.running
        self.b_cancel.disabled = not b.running
        self.download.disabled = not b.ready
        msg = b.error or b.status or "not built yet"
        self.text.object = (f'<span class="fp-report" data-ready="{int(bool(b.ready))}">{html.escape(msg)}</span>')

    def __panel__(self):
        return pn.Column(self.w_quick, pn.Row(self.b_build, self.b_cancel, sizing_mode="stretch_width"), self.bar,
                         self.text, self.download, sizing_mode="stretch_width")
