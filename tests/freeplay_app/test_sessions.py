"""A closed session's study: nothing more runs, no result is published, the dispatcher drops work for a
document that is gone (freeplay_app.study.Study.close, freeplay_app.app._session_dispatcher)."""
from __future__ import annotations

import asyncio
import threading
from types import SimpleNamespace

import pytest

from freeplay_app.study import Study


def test_a_closed_study_starts_nothing_and_publishes_nothing():
    calls = []
    s = Study(dispatch=calls.append, run_sweep=False)        # the airfoil; work is dispatched, not run
    assert calls, "the study should have dispatched its background loop"
    step = s._next_step()
    assert step is not None
    job, key, fn = step
    value = fn()
    s.close()
    assert s.closed and s._next_step() is None and s._dispatch is None
    before = dict(s.recomputations)
    s._finish(job, key, True, value)                         # work that was in flight: dropped
    assert s.recomputations == before and s.lco is None
    n = len(calls)
    s.speed_m_s = 12.0                                       # a widget of a closed page: nothing happens
    s.refresh()
    s.resume()
    assert len(calls) == n and s.recomputations == before
    s._set_busy("lco", True)
    assert s.busy == []
    s.close()                                                # idempotent


def test_the_background_loop_of_a_closed_study_stops():
    loop_calls = []
    s = Study(dispatch=loop_calls.append, run_sweep=False)
    worker = loop_calls[-1]
    s.close()
    t = threading.Thread(target=lambda: asyncio.run(worker()))   # its own loop (another may run in this thread)
    t.start()
    t.join(30)
    assert not t.is_alive()                                  # returns at once: no step, nothing applied
    assert s.lco is None and not s._worker_active


def test_the_dispatcher_drops_work_for_a_destroyed_document():
    pytest.importorskip("panel")
    from freeplay_app.app import _session_dispatcher, _session_gone
    ticks = []
    live = SimpleNamespace(_roots=[], session_context=SimpleNamespace(destroyed=False),
                           add_next_tick_callback=ticks.append)
    assert not _session_gone(live)
    _session_dispatcher(live)(lambda: None)
    assert len(ticks) == 1
    gone = SimpleNamespace(session_context=None, add_next_tick_callback=ticks.append)     # Bokeh deleted _roots
    assert _session_gone(gone)
    assert _session_dispatcher(gone)(lambda: None) is None and len(ticks) == 1
    destroyed = SimpleNamespace(_roots=[], session_context=SimpleNamespace(destroyed=True),
                                add_next_tick_callback=ticks.append)
    assert _session_gone(destroyed) and _session_dispatcher(destroyed)(lambda: None) is None and len(ticks) == 1
    # a callback queued while the session was alive and run after it was destroyed does nothing
    ran = []
    _session_dispatcher(live)(lambda: ran.append(1))
    live.session_context.destroyed = True
    ticks[-1]()
    assert ran == []
