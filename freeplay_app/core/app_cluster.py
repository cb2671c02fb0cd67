"""The app's Dask cluster: one LocalCluster per server process, started on first use, closed at exit.

The study app runs its envelope-scale work (the allowable-freeplay table
over the envelope) on the same engine as ``freeplay limits`` and
``freeplay sweep`` (:func:`freeplay_app.core.engine.executor`): a
``LocalCluster`` sized to the machine, started the first time a view needs
it (not when the server starts: a page that never asks for a table costs
nothing), shared by every session of the process and closed when the
process exits (``atexit``).  The executor scatters the models of its tasks
once per worker (:class:`~freeplay_app.core.shared_models.ModelSharingExecutor`).
Scheduling stays with :mod:`freeplay_app.core.work`: a view submits its
driver (the loop that hands runs to this executor and collects them) to a
:class:`~freeplay_app.core.work.Worker` lane, as before.
"""
from __future__ import annotations

import atexit
import contextlib
import threading

__all__ = ["cluster_executor", "close"]

_LOCK = threading.Lock()
_STATE: dict = {"stack": None, "executor": None}


def cluster_executor(workers: int | None = None):
    """The process-wide executor on the app's LocalCluster (started on the first call).

    Parameters
    ----------
    workers : int, optional
        Worker processes of the cluster when it is started (default: CPU count); ignored afterwards.
    """
    with _LOCK:
        if _STATE["executor"] is None:
            from .shared_models import cluster
            stack = contextlib.ExitStack()
            ex = stack.enter_context(cluster(workers=workers))        # started at its first task
            _STATE.update(stack=stack, executor=ex)
            atexit.register(close)
        return _STATE["executor"]


def close() -> None:
    """Close the cluster (at exit; a later :func:`cluster_executor` starts a new one)."""
    with _LOCK:
        stack = _STATE["stack"]
        _STATE.update(stack=None, executor=None)
    if stack is not None:
        with contextlib.suppress(Exception):
            stack.close()
