"""Background work of the app: one mechanism, with cancellation of stale work and progress.

A :class:`Worker` runs functions on a :class:`concurrent.futures.Executor`
(by default a small thread pool of its own; any other executor — for example
``dask.distributed.Client.get_executor()`` — plugs in unchanged) and hands
back a :class:`Task`: the future, a progress report and a cancel flag.  The
function receives its task and calls :meth:`Task.report` as it goes; a
cancelled task raises :class:`Cancelled` at its next report.  Submitting to
a *group* cancels the group's previous task first (the inputs changed: that
result would be stale).

Process-wide workers by lane (:func:`worker`): ``"study"`` (two threads: the
time-domain runs, flutter and describing function of every session) and
``"background"`` (one thread: flutter maps, bush/actuator comparisons,
allowable-freeplay tables), so that long jobs never hold up a slider; a
background task also pauses at its progress reports while the study lane
runs something (at most :attr:`Worker.max_yield_s` per report).
Nothing here imports a UI library.
"""
from __future__ import annotations

import threading
import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable

__all__ = ["Cancelled", "Task", "Worker", "worker", "LANES", "YIELDS_TO"]

#: threads of each process-wide lane
LANES = {"study": 2, "background": 1}
#: a lane whose tasks pause (at their progress reports, boundedly) while the other lane runs something
YIELDS_TO = {"background": "study"}


class Cancelled(Exception):
    """Raised inside a task's function (at :meth:`Task.report`) once the task was cancelled."""


@dataclass
class Task:
    """A function running in the background.

    Attributes
    ----------
    name : str
        What it computes (for messages and logs).
    future : concurrent.futures.Future
        Its result (or exception).
    progress : (float, str)
        Fraction done in [0, 1] and a phase text, as last reported.
    started_s : float
        ``time.monotonic()`` at submission.
    """

    name: str
    future: Future = field(default_factory=Future)
    progress: tuple = (0.0, "")
    started_s: float = field(default_factory=time.monotonic)
    _cancel: threading.Event = field(default_factory=threading.Event, repr=False)
    _inner: Future | None = field(default=None, repr=False)
    _yield: Callable | None = field(default=None, repr=False)

    def report(self, done: float, total: float = 1.0, phase: str = "") -> None:
        """Record progress (``done`` of ``total``); raises :class:`Cancelled` if the task was cancelled.

        A task of a lane that yields to another (the ``"background"`` lane to ``"study"``) first waits
        here, a bounded time, while that lane is running something (a slider's run goes first).
        """
        if self._cancel.is_set():
            raise Cancelled(self.name)
        frac = 0.0 if not total else min(max(float(done) / float(total), 0.0), 1.0)
        self.progress = (frac, phase or self.progress[1])
        if self._yield is not None:
            self._yield(self)
            if self._cancel.is_set():
                raise Cancelled(self.name)

    def check(self) -> None:
        """Raise :class:`Cancelled` if the task was cancelled (progress unchanged)."""
        if self._cancel.is_set():
            raise Cancelled(self.name)

    def cancel(self) -> None:
        """Ask the task to stop (at its next report; a task not started yet does not start)."""
        self._cancel.set()
        if self._inner is not None:
            self._inner.cancel()          # succeeds only if it has not started (then the task is cancelled)

    @property
    def cancelled(self) -> bool:
        return self._cancel.is_set()

    @property
    def done(self) -> bool:
        return self.future.done()

    def outcome(self):
        """``(ok, value)`` of a finished task: its result, or the exception it raised (never raises)."""
        if self.future.cancelled():
            return False, Cancelled(self.name)
        exc = self.future.exception()
        return (False, exc) if exc is not None else (True, self.future.result())


class Worker:
    """Runs functions in the background, with groups whose newest task supersedes the older ones.

    Parameters
    ----------
    threads : int
        Threads of its own pool (ignored with ``executor``).
    executor : concurrent.futures.Executor, optional
        Where the functions run (e.g. a Dask client's executor).
    name : str
        Thread-name prefix.
    yields_to : Worker, optional
        Its tasks pause at each :meth:`Task.report` while that worker runs a task, at most ``max_yield_s``
        [s] per report (so they always progress): the long background jobs give the CPU (two cores,
        one GIL) to a slider's run.
    max_yield_s : float
        Longest pause per report [s].
    """

    def __init__(self, threads: int = 2, executor: Executor | None = None, name: str = "freeplay-work",
                 yields_to: "Worker | None" = None, max_yield_s: float = 3.0):
        self.executor = executor or ThreadPoolExecutor(max_workers=threads, thread_name_prefix=name)
        self._groups: dict = {}
        self._lock = threading.Lock()
        self.yields_to = yields_to
        self.max_yield_s = float(max_yield_s)
        self._running = 0
        self._idle = threading.Condition(self._lock)

    @property
    def running(self) -> int:
        """How many of its tasks are executing now."""
        return self._running

    def wait_idle(self, timeout_s: float, task: "Task | None" = None) -> bool:
        """Wait until no task of this worker is executing (or ``timeout_s`` [s] passed, or ``task`` was
        cancelled); True if idle."""
        end = time.monotonic() + timeout_s
        with self._idle:
            while self._running and not (task is not None and task.cancelled):
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._idle.wait(min(left, 0.05))
        return True

    def submit(self, fn: Callable, *args, name: str = "", group=None, **kwargs) -> Task:
        """Run ``fn(task, *args, **kwargs)`` in the background; returns the :class:`Task`.

        ``group`` (any hashable): the group's previous task is cancelled first.
        """
        task = Task(name or getattr(fn, "__name__", "task"))
        other = self.yields_to
        if other is not None:
            task._yield = lambda t: other.wait_idle(self.max_yield_s, t)

        def run():
            if task.cancelled:
                raise Cancelled(task.name)
            with self._lock:
                self._running += 1
            try:
                return fn(task, *args, **kwargs)
            finally:
                with self._idle:
                    self._running -= 1
                    self._idle.notify_all()

        with self._lock:
            if group is not None:
                old = self._groups.get(group)
                if old is not None and not old.done:
                    old.cancel()
                self._groups[group] = task
        inner = task._inner = self.executor.submit(run)
        inner.add_done_callback(lambda f: _chain(f, task.future))
        if group is not None:
            task.future.add_done_callback(lambda _f: self._forget(group, task))
        return task

    def _forget(self, group, task) -> None:
        with self._lock:
            if self._groups.get(group) is task:
                del self._groups[group]

    def cancel_group(self, group) -> None:
        """Cancel the running task of ``group`` (e.g. its page was closed)."""
        with self._lock:
            task = self._groups.pop(group, None)
        if task is not None:
            task.cancel()

    def current(self, group) -> Task | None:
        """The newest unfinished task of ``group``."""
        with self._lock:
            return self._groups.get(group)


def _chain(src: Future, dst: Future) -> None:
    if dst.done():
        return
    if src.cancelled():
        dst.cancel()
        return
    exc = src.exception()
    if exc is not None:
        dst.set_exception(exc)
    else:
        dst.set_result(src.result())


_WORKERS: dict = {}
_WORKERS_LOCK = threading.Lock()


def worker(lane: str = "study") -> Worker:
    """The process-wide worker of ``lane`` (see :data:`LANES`)."""
    if lane not in LANES:
        raise ValueError(f"lane must be one of {sorted(LANES)}, got {lane!r}")
    with _WORKERS_LOCK:
        if lane not in _WORKERS:
            ahead = None
            if lane in YIELDS_TO:
                first = YIELDS_TO[lane]
                if first not in _WORKERS:
                    _WORKERS[first] = Worker(LANES[first], name=f"freeplay-{first}")
                ahead = _WORKERS[first]
            _WORKERS[lane] = Worker(LANES[lane], name=f"freeplay-{lane}", yields_to=ahead)
        return _WORKERS[lane]
