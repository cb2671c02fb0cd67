"""The app's long computations: a job on the ``background`` lane with progress, status and cancel, and its card.

:class:`BackgroundJob` (a ``param.Parameterized``, no widgets) runs one
function at a time on the ``background`` lane of :mod:`freeplay_app.core.work`
and publishes ``progress`` (0-1), ``status``, ``running`` and ``error`` when
the page polls it (:meth:`BackgroundJob.poll`, UI thread); a subclass says
what a result and a failure mean (:meth:`BackgroundJob._finished`,
:meth:`BackgroundJob._failed`) and what it publishes while it runs
(:meth:`BackgroundJob._publish`).  :class:`TaskCard` is its progress bar,
status line and *Cancel* button, polling every ``poll_ms`` while the job
runs.  The allowable-freeplay table (:mod:`freeplay_app.limits_view`) and the
clearance report (:mod:`freeplay_app.report_view`) are the two users.
"""
from __future__ import annotations

import concurrent.futures
import html
import logging
from typing import Callable

import panel as pn
import param

from .core import work
from .periodic import start_periodic, stop_periodic

__all__ = ["BackgroundJob", "TaskCard"]

log = logging.getLogger(__name__)


class BackgroundJob(param.Parameterized):
    """One background computation at a time, its progress and its outcome (published by :meth:`poll`)."""

    progress = param.Number(0.0, bounds=(0, 1), precedence=-1)
    status = param.String("", precedence=-1)
    running = param.Boolean(False, precedence=-1)
    error = param.String("", precedence=-1)
    succeeded = param.Boolean(False, precedence=-1, doc="The last run ended with its result.")

    def __init__(self, **params):
        super().__init__(**params)
        self._task: work.Task | None = None
        self._progress = (0.0, "")

    # ------------------------------------------------------------ for the subclasses
    def _submit(self, run: Callable, name: str, group, **updates) -> bool:
        """Start ``run(task)`` (False if a run is in progress); ``updates``: parameters set as it starts."""
        if self._task is not None and not self._task.done:
            return False
        self._progress = (0.0, "starting …")
        self.param.update(running=True, error="", progress=0.0, status="starting …", succeeded=False, **updates)
        self._task = work.worker("background").submit(run, name=name, group=group)
        return True

    def _publish(self, alive: bool) -> dict:
        """Parameters to publish at each poll besides the progress (e.g. rows so far)."""
        return {}

    def _finished(self, value) -> dict:
        """Parameters to publish for the run's result ``value``."""
        return {}

    def _failed(self, exc: BaseException) -> str:
        """The page's one-line message of the exception a run raised."""
        if not isinstance(exc, ValueError):
            log.error("%s failed", type(self).__name__, exc_info=exc)
        return f"{type(exc).__name__}: {exc}"[:300]

    # ------------------------------------------------------------ the page's side
    def cancel(self) -> None:
        """Stop the run at its next progress report (a run not started does not start)."""
        if self._task is not None:
            self._task.cancel()

    def poll(self) -> bool:
        """Publish the run's progress and, once it ended, its outcome (call from the UI thread).

        Returns True while the run is in progress.
        """
        frac, text = self._progress
        t = self._task
        alive = t is not None and not t.done
        updates = {"progress": float(min(max(frac, 0.0), 1.0)), "status": text, "running": alive,
                   **self._publish(alive)}
        if t is not None and t.done:
            ok, value = t.outcome()
            if ok:
                updates.update(succeeded=True, **self._finished(value))
            elif isinstance(value, work.Cancelled):
                updates.update(status="cancelled", progress=0.0)
            else:
                updates.update(status="failed", error=self._failed(value))
            self._task = None
        self.param.update(**updates)
        return alive

    def wait(self, timeout_s: float | None = None) -> None:
        """Wait for the run and publish (tests, notebooks)."""
        if self._task is not None:
            try:
                self._task.future.result(timeout_s)
            except (concurrent.futures.TimeoutError, concurrent.futures.CancelledError, Exception):
                pass                    # the outcome is published by poll()
        self.poll()


class TaskCard(pn.viewable.Viewer):
    """Progress bar, status line and *Cancel* of a :class:`BackgroundJob`; polls it while it runs.

    Parameters
    ----------
    job : BackgroundJob
    css : str
        Prefix of the CSS classes (``<css>-cancel``, ``<css>-progress``, ``<css>-status``; the status line is a
        ``<span class="<css>">`` with ``data-<flag>`` = 1 when :attr:`done` says so).
    flag : str
        Name of the status line's data attribute (e.g. ``done``, ``ready``).
    idle : str
        Status text before the first run.
    done : callable, optional
        ``done()``: the job's result is there (the bar turns green, ``data-<flag>`` = 1); default: the last
        run ended with its result (:attr:`BackgroundJob.succeeded`).
    message : callable, optional
        ``message()``: the status line's text (default: the job's status, else ``idle``).
    watch : sequence of str
        More parameters of the job that change :attr:`done` or :attr:`message`.
    on_tick : callable, optional
        Called after each poll (e.g. to hand partial results on).
    poll_ms : int
        Poll period while the job runs [ms].
    bar_height : int
        Height of the progress bar [px].
    """

    job = param.ClassSelector(class_=BackgroundJob, constant=True)

    def __init__(self, job: BackgroundJob, css: str, flag: str = "done", idle: str = "not started",
                 done: Callable[[], bool] | None = None, message: Callable[[], str] | None = None,
                 watch: tuple = (), on_tick: Callable[[], None] | None = None, poll_ms: int = 500,
                 bar_height: int = 14, text_styles: dict | None = None, **params):
        super().__init__(job=job, **params)
        self._css, self._flag, self._poll_ms = css, flag, poll_ms
        self._done = done or (lambda: job.succeeded)
        self._message = message or (lambda: job.status or idle)
        self._on_tick = on_tick
        self._poll = None
        self.b_cancel = pn.widgets.Button(label="Cancel", color="warning", disabled=True, css_classes=[f"{css}-cancel"])
        self.b_cancel.on_click(lambda *_: job.cancel())
        self.bar = pn.indicators.Progress(value=0, max=1000, bar_color="info", sizing_mode="stretch_width",
                                          height=bar_height, css_classes=[f"{css}-progress"])
        self.text = pn.pane.HTML("", css_classes=[f"{css}-status"], sizing_mode="stretch_width",
                                 **({"styles": text_styles} if text_styles else {}))
        job.param.watch(lambda *_: self.refresh(), ["progress", "status", "running", "error", "succeeded", *watch])
        self.refresh()

    def refresh(self) -> None:
        """Show the job's state."""
        j = self.job
        done = bool(self._done())
        self.bar.value = int(1000 * j.progress)
        self.bar.bar_color = "danger" if j.error else ("success" if done else "info")
        self.b_cancel.disabled = not j.running
        self.text.object = (f'<span class="{self._css}" data-{self._flag}="{int(done)}">'
                            f'{html.escape(self._message())}</span>')

    def start_polling(self) -> None:
        """Poll the job every ``poll_ms`` until it ends (in a served page; by hand elsewhere)."""
        if self._poll is None:
            self._poll = start_periodic(self.tick, self._poll_ms)   # None without a server: tick() by hand

    def tick(self) -> bool:
        """One poll: publish the job; stop polling when it ended. True while it runs."""
        alive = self.job.poll()
        if self._on_tick is not None:
            self._on_tick()
        if not alive:
            self.stop_polling()
        return alive

    def stop_polling(self) -> None:
        stop_periodic(self._poll)
        self._poll = None

    def close(self) -> None:
        """The session ended: cancel the job (it stops at its next report) and stop polling."""
        self.job.cancel()
        self.stop_polling()

    def __panel__(self):
        return pn.Column(self.bar, self.text, sizing_mode="stretch_width", margin=0)
