"""The background-work lanes (freeplay_app/core/work.py): a background task pauses at its progress
reports while the study lane runs something, boundedly, and stops there when cancelled."""
from __future__ import annotations

import threading
import time

from freeplay_app.core import work


def _lanes(max_yield_s=5.0):
    study = work.Worker(1, name="t-study")
    background = work.Worker(1, name="t-background", yields_to=study, max_yield_s=max_yield_s)
    return study, background


def test_a_background_task_waits_at_its_report_while_the_study_lane_runs():
    study, background = _lanes()
    release, started = threading.Event(), threading.Event()
    reports = []

    def slow_study(task):
        started.set()
        release.wait(10)

    def long_job(task):
        for k in range(3):
            task.report(k, 3)
            reports.append(time.monotonic())
        return "done"

    study.submit(slow_study)
    assert started.wait(10) and study.running == 1
    t0 = time.monotonic()
    job = background.submit(long_job)
    time.sleep(0.4)
    assert reports == [] and not job.done                      # held at its first report
    release.set()
    assert job.future.result(10) == "done"
    assert reports[0] - t0 >= 0.35 and study.running == 0


def test_the_pause_is_bounded_and_a_cancel_ends_it():
    study, background = _lanes(max_yield_s=0.3)
    release = threading.Event()
    study.submit(lambda task: release.wait(10))
    time.sleep(0.05)
    t0 = time.monotonic()
    job = background.submit(lambda task: (task.report(1, 2), time.monotonic())[1])
    assert 0.25 <= job.future.result(10) - t0 < 3.0             # went on after max_yield_s
    waiting = background.submit(lambda task: [task.report(k, 10**6) for k in range(10**6)])
    time.sleep(0.1)
    waiting.cancel()
    ok, value = _outcome(waiting)
    assert not ok and isinstance(value, work.Cancelled)
    release.set()


def _outcome(task, timeout_s=10):
    end = time.monotonic() + timeout_s
    while not task.done and time.monotonic() < end:
        time.sleep(0.02)
    return task.outcome()


def test_the_process_lanes_background_yields_to_study():
    assert work.worker("background").yields_to is work.worker("study")
    assert work.worker("study").yields_to is None
