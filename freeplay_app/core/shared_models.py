"""Models reach each Dask worker once: an executor that scatters the ModalModels of its tasks.

:func:`solver.limits.run_many` takes any :class:`concurrent.futures.Executor`
and its tasks carry the model (1.4 MB pickled for the 34-mode aircraft, about
20 ms to pickle on this machine): sent with every task, a 309-run table
would ship 0.4 GB.  :class:`ModelSharingExecutor` wraps the executor of
:func:`freeplay_app.core.engine.executor`: the first time a task names a
model, the model is broadcast to every worker (``Client.scatter``) and every
task gets the worker's copy in its place (Dask substitutes the future inside
the task's arguments).  It also warms the compiled kernels on every worker
before the first task.  Any other executor passes through unchanged.  The
solver never imports dask.
"""
from __future__ import annotations

import contextlib
import threading
from concurrent.futures import Executor

__all__ = ["ModelSharingExecutor", "sharing_models", "cluster"]


def _warm() -> None:
    from solver.timedomain.warmup import compile_kernels
    compile_kernels()


class ModelSharingExecutor(Executor):
    """An executor whose tasks' :class:`~solver.model.ModalModel` arguments are scattered once per model.

    Parameters
    ----------
    inner : concurrent.futures.Executor
        A Dask client's executor (``Client.get_executor``); any other executor is used as it is.
    """

    def __init__(self, inner: Executor):
        self.inner = inner
        self.client = getattr(inner, "_client", None)
        if self.client is not None and not hasattr(self.client, "scatter"):
            self.client = None
        self._shared: dict = {}
        self._lock = threading.Lock()
        self.n_workers = None
        if self.client is not None:
            self.n_workers = len(self.client.scheduler_info().get("workers", {})) or None
            self.client.run(_warm)                       # kernels warm on every worker before the first task

    def _share(self, obj):
        from solver.model import ModalModel
        if isinstance(obj, ModalModel):
            with self._lock:
                hit = self._shared.get(id(obj))
                if hit is None:
                    hit = self._shared[id(obj)] = (obj, self.client.scatter(obj, broadcast=True, hash=False))
            return hit[1]
        if isinstance(obj, tuple):
            return tuple(self._share(x) for x in obj)
        if isinstance(obj, list):
            return [self._share(x) for x in obj]
        return obj

    def submit(self, fn, /, *args, **kwargs):
        if self.client is None:
            return self.inner.submit(fn, *args, **kwargs)
        return self.inner.submit(fn, *[self._share(a) for a in args], **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._shared.clear()


@contextlib.contextmanager
def sharing_models(executor: Executor):
    """``with sharing_models(ex) as shared:`` a :class:`ModelSharingExecutor` over ``ex`` (released on exit)."""
    shared = ModelSharingExecutor(executor)
    try:
        yield shared
    finally:
        shared.shutdown()




class _LazyCluster(Executor):
    """The executor of :func:`cluster`: starts the cluster at the first task (bad input fails before)."""

    def __init__(self, scheduler, workers):
        self.scheduler, self.workers = scheduler, workers
        self._stack = contextlib.ExitStack()
        self._ex = None
        self._lock = threading.Lock()

    def _started(self) -> ModelSharingExecutor:
        with self._lock:
            if self._ex is None:
                from .engine import executor
                inner = self._stack.enter_context(executor(scheduler=self.scheduler, workers=self.workers))
                self._ex = self._stack.enter_context(sharing_models(inner))
            return self._ex

    @property
    def n_workers(self):
        return self._started().n_workers

    def submit(self, fn, /, *args, **kwargs):
        return self._started().submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._ex = None
        self._stack.close()


@contextlib.contextmanager
def cluster(scheduler: str | None = None, workers: int | None = None):
    """A model-sharing executor on the Dask cluster of :func:`freeplay_app.core.engine.executor` (the
    scheduler at ``scheduler``, else a LocalCluster of ``workers`` processes), started at its first task
    and closed on exit."""
    ex = _LazyCluster(scheduler, workers)
    try:
        yield ex
    finally:
        ex.shutdown()
