"""The app's background jobs and their task card (freeplay_app/task_card.py): result, failure, cancel."""
from __future__ import annotations

import threading
import time

import pytest

pytest.importorskip("panel")

from freeplay_app.task_card import BackgroundJob, TaskCard      # noqa: E402


class Job(BackgroundJob):
    def __init__(self):
        super().__init__()
        self.value = None
        self.gate = threading.Event()

    def start(self, fn):
        def run(task):
            self._progress = (0.5, "half way")
            self.gate.wait(30)
            task.report(1, 2, "checked")           # raises work.Cancelled once cancelled
            return fn()
        return self._submit(run, "test job", ("test", id(self)))

    def _finished(self, value):
        self.value = value
        self._progress = (1.0, "done")
        return {"status": "done"}


def _until(cond, timeout_s: float = 120.0) -> None:
    """Wait for ``cond()``: the job runs on the process's one background lane, which an earlier test's work
    (e.g. a flutter map) may still hold for a while."""
    end = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < end, "the background job did not report in time"
        time.sleep(0.02)


def test_result_failure_and_cancel_on_the_card():
    job = Job()
    card = TaskCard(job, "fp-test", idle="not run yet")
    assert 'data-done="0"' in card.text.object and "not run yet" in card.text.object and card.b_cancel.disabled
    assert job.start(lambda: 42)
    assert not job.start(lambda: 0)                 # one at a time
    assert job.running and not card.b_cancel.disabled
    _until(lambda: card.tick() and job.status == "half way")
    assert card.bar.value == 500
    job.gate.set()
    job.wait(120)
    assert job.value == 42 and not job.running and job.status == "done" and not job.error
    assert 'data-done="1"' in card.text.object and card.bar.bar_color == "success" and card.b_cancel.disabled

    job = Job()
    card = TaskCard(job, "fp-test")
    job.start(lambda: int("x"))
    job.gate.set()
    job.wait(120)
    assert job.status == "failed" and job.error.startswith("ValueError: invalid literal")
    assert card.bar.bar_color == "danger" and 'data-done="0"' in card.text.object

    job = Job()
    card = TaskCard(job, "fp-test")
    job.start(lambda: 1)
    card.b_cancel.clicks += 1                       # the user's Cancel
    job.gate.set()
    job.wait(120)
    assert job.status == "cancelled" and job.progress == 0.0 and job.value is None and not job.error
    assert not card.tick()                          # nothing runs: polling stops
