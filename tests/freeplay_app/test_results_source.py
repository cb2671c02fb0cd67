"""The server's sweep results folder on the envelope map (freeplay_app/results_source.py): the server option, a
folder filling while its sweep runs, refusals shown as messages."""
from __future__ import annotations

import pytest

pytest.importorskip("panel")

from freeplay_app import results_source, sweep_map                          # noqa: E402
from freeplay_app.core import results                                       # noqa: E402
from freeplay_app.core.sweep import SweepDefinition, points                 # noqa: E402
from freeplay_app.envelope_view import RESULTS_SOURCE, EnvelopeView          # noqa: E402
from freeplay_app.study import APP_DEFAULT, Study                           # noqa: E402

GRID = [(0.5, 0.0), (0.7, 0.0), (0.5, 5000.0), (0.7, 5000.0)]


@pytest.fixture(scope="module")
def study():
    return Study(run_sweep=False, **APP_DEFAULT)


@pytest.fixture(autouse=True)
def no_folder():
    results_source.reset()
    yield
    results_source.reset()


def sweep_folder(path):
    """A results folder of an elevator sweep over four points, with no row on disk yet (rows: ``write``)."""
    d = SweepDefinition(model="vla-bush", analyses=("allowable",), base={"surface": "elevator", "freeplay_deg": 0.5},
                        cases=tuple({"mach": m, "altitude_ft": h} for m, h in GRID))
    pts = points(d)
    folder = results.open_results(path, d, pts, {"model": "0" * 40})

    def write(i, value):
        p = pts[i]
        folder.write([{**p, "point_index": i, "allowable_freeplay_deg": value, "allowable_status": "lco",
                       "status": "ok" if value is not None else "failed",
                       "error": None if value is not None else "a failed point"}])
    return write


def heat_cells(view):
    layer = sweep_map.heat_layer(*view.sweep_pipe.data)
    return sorted(zip(layer.dimension_values("m"), layer.dimension_values("h"), layer.dimension_values("value")))


def test_the_server_option():
    results_source.configure([])
    assert results_source.configured() is None and results_source.snapshot() is None
    results_source.configure(["--sweep-results", "some/dir"])
    assert results_source.configured().name == "dir" and results_source.configured().is_absolute()
    results_source.configure(["--sweep-results=other"])
    assert results_source.configured().name == "other"
    for bad, msg in ((["--sweep-results"], "needs a folder"), (["--sweep-results="], "needs a folder"),
                     (["--sweep-results", "--x"], "needs a folder"), (["--port", "1"], "unknown server option")):
        results_source.configure(bad)
        snap = results_source.snapshot()
        assert results_source.configured() is None and msg in snap.error and "--sweep-results DIR" in snap.error


def test_a_running_sweep_fills_the_map_and_polling_stops_when_complete(tmp_path, study):
    write = sweep_folder(tmp_path / "res")
    results_source.configure(["--sweep-results", str(tmp_path / "res")])
    view = EnvelopeView(study, start_map=False)
    assert view.results_text.visible and 'data-rows="0"' in view.results_text.object
    assert "0 of 4 points" in view.results_text.object and not view.colour.visible
    write(0, 0.2)
    write(1, None)                                 # a failed point: no colour
    view.poll_results()
    assert 'data-rows="2"' in view.results_text.object and "1 failed" in view.results_text.object
    assert view.colour.value == (RESULTS_SOURCE, "allowable_freeplay_deg")
    assert heat_cells(view) == [(0.5, 0.0, 0.2)]
    first = results_source.snapshot()
    assert results_source.snapshot() is first       # unchanged folder: not read again
    write(2, 0.15)
    write(3, 0.1)
    view.poll_results()
    assert heat_cells(view) == [(0.5, 0.0, 0.2), (0.5, 5000.0, 0.15), (0.7, 5000.0, 0.1)]
    assert 'data-complete="1"' in view.results_text.object and "complete" in view.results_text.object
    assert results_source.snapshot().complete and view._results_poll is None
    # another surface shows none of its points, and says so
    view.study.surface = "rudder"
    try:
        assert heat_cells(view) == [] and "no points of vla-bush / rudder" in view.colour_text.object
    finally:
        view.study.surface = "elevator"


def test_a_folder_the_readers_refuse_is_a_message(tmp_path, study):
    results_source.configure(["--sweep-results", str(tmp_path / "nothing")])
    view = EnvelopeView(study, start_map=False)
    assert "Sweep results not shown" in view.results_text.object and "not a sweep results folder" in \
        view.results_text.object and not view.colour.visible
    write = sweep_folder(tmp_path / "res")
    write(0, 0.2)
    results_source.configure(["--sweep-results", str(tmp_path / "res")])
    view.poll_results()
    assert heat_cells(view) == [(0.5, 0.0, 0.2)]
    part = next((tmp_path / "res" / "parts").glob("part-*.parquet"))
    part.write_bytes(b"not parquet")               # damaged while served: refused, the rows go
    view.poll_results()
    assert "is corrupt" in view.results_text.object and part.name in view.results_text.object
    assert heat_cells(view) == [] and not view.colour.visible
    (tmp_path / "res" / "manifest.json").write_text("{", encoding="utf-8")
    view.poll_results()
    assert "manifest.json is corrupt" in view.results_text.object
    assert "Traceback" not in view.results_text.object
