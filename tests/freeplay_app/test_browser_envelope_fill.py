"""The envelope map filling in headless Chromium: the server's results folder (``panel serve freeplay_app --args
--sweep-results DIR``) shown and re-read while it grows, and the allowable-freeplay table colouring the map as it
runs (the smallest table the view allows: bush only, 15000 ft altitude step, 0.5 s runs, no combined limits).

Screenshot: build/app_envelope_fill.png.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from freeplay_app.page_probes import FIND_JS, HEAT_CELLS_JS, RUN_PLOTTED_JS

from tests.freeplay_app.served import serve_app

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"

#: JavaScript: an attribute of the first element with a CSS class (looking into shadow roots), or null
ATTR_JS = ("([sel, attr]) => { const el = (" + FIND_JS + ")(sel); "
           "return el ? [el.getAttribute(attr), el.textContent] : null; }")


def wait_for(predicate, what: str, timeout_s: float):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        v = predicate()
        if v:
            return v
        time.sleep(0.3)
    raise AssertionError(f"{what} did not happen within {timeout_s:g} s")


@pytest.fixture(scope="module")
def results_dir(tmp_path_factory):
    """A results folder of an elevator sweep of vla-bush over four points, two of them on disk."""
    from freeplay_app.core import results
    from freeplay_app.core.sweep import SweepDefinition, points
    d = SweepDefinition(model="vla-bush", analyses=("allowable",), base={"surface": "elevator", "freeplay_deg": 0.5},
                        cases=tuple({"mach": m, "altitude_ft": h} for m, h in
                                    ((0.5, 0.0), (0.7, 0.0), (0.5, 5000.0), (0.7, 5000.0))))
    pts = points(d)
    path = tmp_path_factory.mktemp("sweep") / "results"
    folder = results.open_results(path, d, pts, {"model": "0" * 40})

    def write(i, value):
        folder.write([{**pts[i], "point_index": i, "allowable_freeplay_deg": value, "allowable_status": "lco",
                       "status": "ok", "error": None}])
    write(0, 0.2)
    write(1, 0.3)
    return path, write


@pytest.fixture(scope="module")
def results_server(results_dir):
    """``panel serve freeplay_app --args --sweep-results DIR`` (port ``FREEPLAY_RESULTS_TEST_PORT`` or a free one)."""
    BUILD.mkdir(exist_ok=True)
    port = int(os.environ.get("FREEPLAY_RESULTS_TEST_PORT") or 0) or None
    with serve_app(port, BUILD / "panel_serve_envelope_fill.log", args=("--sweep-results", results_dir[0])) as srv:
        yield srv.url


@pytest.mark.browser
@pytest.mark.slow
def test_the_map_fills_from_the_results_folder_and_the_table(results_server, results_dir, browser):
    page = browser.new_page(viewport={"width": 1500, "height": 2300})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(results_server, timeout=300_000)
        page.wait_for_function(RUN_PLOTTED_JS, timeout=300_000, polling=200)
        # the server's folder: its elevator points coloured (the study's surface), then more as the sweep writes
        note = wait_for(lambda: (a := page.evaluate(ATTR_JS, [".fp-sweep-results-note", "data-rows"])) and a,
                        "the results folder note", 60)
        assert note[0] == "2" and "2 of 4 points" in note[1] and "vla-bush" in note[1]
        wait_for(lambda: page.evaluate(HEAT_CELLS_JS) == 2, "two coloured cells of the results folder", 60)
        results_dir[1](2, 0.15)
        results_dir[1](3, 0.1)
        wait_for(lambda: page.evaluate(HEAT_CELLS_JS) == 4, "the cells of the rows written later", 60)
        # the note is a separate model of the same poll: it may reach the page a moment after the cells
        note = wait_for(lambda: (a := page.evaluate(ATTR_JS, [".fp-sweep-results-note", "data-complete"]))
                        and a[0] == "1" and a, "the results note saying the folder is complete", 30)
        assert "complete" in note[1] and "4 of 4 points" in note[1]

        # the smallest allowable-freeplay table: its runs colour the map (the table's colour chosen)
        card = page.locator(".fp-limits-card")
        card.locator(".fp-limits-kinds label", has_text="actuator").locator("input").uncheck()
        for cls, v in ((".fp-limits-step", "15000"), (".fp-limits-duration", "0.5")):
            box = card.locator(f"{cls} input").first
            box.fill(v)
            box.press("Enter")
        card.locator(".fp-limits-combined input").uncheck()
        time.sleep(1.0)                                 # the settings reach the server before the click
        card.locator(".fp-limits-run button").click()
        page.locator(".fp-map-colour select").select_option(label="allowable freeplay (deg) — allowable-freeplay table")
        wait_for(lambda: (a := page.evaluate(ATTR_JS, [".fp-limits", "data-done"])) and a[0] == "1",
                 "the table", 240)
        text = page.evaluate(ATTR_JS, [".fp-limits", "data-done"])[1]
        assert text.startswith("done"), text
        cells = wait_for(lambda: (a := page.evaluate(ATTR_JS, [".fp-map-colour-note", "data-cells"]))
                         and "(allowable-freeplay table)" in a[1] and int(a[0]) > 0 and a, "the table's map", 30)
        n = int(cells[0])
        wait_for(lambda: page.evaluate(HEAT_CELLS_JS) == n, f"{n} coloured cells of the table", 30)
        page.screenshot(path=str(BUILD / "app_envelope_fill.png"), full_page=True)
        assert "Traceback" not in page.content() and not errors, errors
    finally:
        page.close()
