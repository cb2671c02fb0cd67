"""The page's periodic callbacks (polling background work), started only in a served page.

Every view that polls background work (the task card, the envelope map, the served results folder, the
bush-vs-actuator comparison) starts and stops its callback through these two functions.
"""
from __future__ import annotations

from typing import Callable

import panel as pn

__all__ = ["start_periodic", "stop_periodic"]


def start_periodic(fn: Callable[[], object], period_ms: int):
    """``fn`` every ``period_ms`` [ms] on the session's document; ``None`` outside a served page (a test or a
    notebook then calls ``fn`` by hand) or when the document refuses it."""
    try:
        if pn.state.curdoc is not None and pn.state.curdoc.session_context is not None:
            return pn.state.add_periodic_callback(fn, period=int(period_ms))
    except Exception:
        pass
    return None


def stop_periodic(callback) -> None:
    """Stop a callback of :func:`start_periodic` (``None``: nothing to stop); never raises."""
    if callback is not None:
        try:
            callback.stop()
        except Exception:
            pass
