"""The app's *Clearance report* controls: build the report of the study's model in the background, then download it.

:class:`ReportBuilder` (a ``param.Parameterized``, no widgets) runs
:func:`freeplay_app.report.build_report` on the ``background`` lane of
:mod:`freeplay_app.core.work` (the page stays live; *Cancel* stops it at the
next job) and keeps the finished HTML (a :class:`freeplay_app.task_card.BackgroundJob`).  :class:`ReportView` shows *Build
report*, *Cancel*, a progress bar and the *Download report* button
(``pn.widgets.FileDownload`` whose callback hands over the built file; it is
enabled once the report of the current model is ready).
"""
from __future__ import annotations

import io
import time

import panel as pn
import param

from .report_sections import ReportSettings
from .study import Study
from .task_card import BackgroundJob, TaskCard

__all__ = ["ReportBuilder", "ReportView"]


class ReportBuilder(BackgroundJob):
    """Builds one clearance report at a time in the background."""

    quick = param.Boolean(True, label="Quick report (bounded work: coarse envelope, its corners, 2 s runs)")
    ready = param.String("", precedence=-1, doc="Model of the finished report ('' if none).")

    def __init__(self, **params):
        super().__init__(**params)
        self._html: str | None = None
        self._filename = "report.html"
        self._model = ""

    def start(self, model: str, element_kind: str | None = None) -> bool:
        """Start building the report of ``model`` (False if one is being built)."""
        if self._task is not None and not self._task.done:
            return False
        settings = ReportSettings(model=model, element_kind=element_kind, quick=self.quick, workers=1)
        self._html = None
        self._filename = f"{model}{'' if element_kind is None else '-' + element_kind}_clearance_report.html"
        self._model = model

        def run(task):
            from .report import build_report
            t0 = time.perf_counter()

            def progress(done, total, phase):
                task.report(done, total, phase)
                self._progress = (task.progress[0], f"{phase} ({100 * task.progress[0]:.0f} %)")
            text, _ = build_report(settings, progress, out=self._filename)
            self._progress = (1.0, f"ready ({time.perf_counter() - t0:.0f} s, {len(text) / 1e6:.1f} MB)")
            return text

        return self._submit(run, "clearance report", ("report", id(self)), ready="")

    def _finished(self, value) -> dict:
        self._html = value
        return {"ready": self._model}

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
        self.download = W.FileDownload(callback=b.file, filename=b.filename, label="Download report",
                                       color="primary", disabled=True, sizing_mode="stretch_width",
                                       css_classes=["fp-report-download"])
        # progress bar, status line and Cancel: the app's task card (freeplay_app/task_card.py)
        self.card = TaskCard(b, "fp-report", flag="ready", done=lambda: bool(b.ready),
                             message=lambda: b.error or b.status or "not built yet", watch=("ready",),
                             bar_height=10, text_styles={"font-size": "0.85em"})
        self.b_cancel, self.bar, self.text = self.card.b_cancel, self.card.bar, self.card.text
        self.b_build.on_click(lambda *_: self.start())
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
        self.card.start_polling()

    def close(self) -> None:
        """The session ended: cancel the build and stop polling."""
        self.card.close()

    def _on_builder(self, *_):
        b = self.builder
        self.b_build.disabled = b.running
        self.download.disabled = not b.ready

    def __panel__(self):
        return pn.Column(self.w_quick, pn.Row(self.b_build, self.b_cancel, sizing_mode="stretch_width"), self.bar,
                         self.text, self.download, sizing_mode="stretch_width")
