"""The layout rule of the served page in headless Chromium: no two plot frames overlap, and no legend
covers another plot's frame — at 1366×768 and 1920×1080, on the default (aircraft) page and the airfoil page.

The boxes come from the page's Bokeh views (:data:`freeplay_app.page_probes.PLOT_BOXES_JS`: each plot's
frame from its ``frame_view.bbox`` on its canvas, each legend from its DOM element, in page pixels).
Screenshots: build/app_layout_<page>_<width>x<height>.png (the viewport) and ..._full.png (the whole page
at the same width).
"""
from __future__ import annotations

import time
from pathlib import Path

import pytest

from freeplay_app.page_probes import FIND_JS, PLOT_BOXES_JS, RUN_PLOTTED_JS

BUILD = Path(__file__).resolve().parents[2] / "build"
VIEWPORTS = ((1366, 768), (1920, 1080))
PAGES = (("aircraft", ""), ("airfoil", "?model=airfoil"))
#: overlap below this area [px²] is a shared border line, not a covered plot
TOLERANCE_PX2 = 4.0

SWEEP_DONE_JS = "() => { const el = (" + FIND_JS + ")('.fp-sweep'); return el !== null && el.dataset.done === '1'; }"


def overlap(a: dict, b: dict) -> float:
    """Area [px²] of the intersection of two boxes ``{"x0", "y0", "x1", "y1"}``."""
    w = min(a["x1"], b["x1"]) - max(a["x0"], b["x0"])
    h = min(a["y1"], b["y1"]) - max(a["y0"], b["y0"])
    return w * h if w > 0 and h > 0 else 0.0


def layout_violations(boxes: dict, tolerance_px2: float = TOLERANCE_PX2) -> list[str]:
    """Every pair of overlapping plot frames and every legend over a foreign plot frame, as text."""
    frames, legends = boxes["frames"], boxes["legends"]
    out = []
    for i, a in enumerate(frames):
        for b in frames[i + 1:]:
            if (area := overlap(a, b)) > tolerance_px2:
                out.append(f"frames of plot {a['plot']} {a['title']!r} and plot {b['plot']} {b['title']!r} "
                           f"overlap by {area:.0f} px²")
    for leg in legends:
        for f in frames:
            if f["plot"] != leg["plot"] and (area := overlap(leg, f)) > tolerance_px2:
                out.append(f"the legend of plot {leg['plot']} {leg['title']!r} covers {area:.0f} px² of the frame "
                           f"of plot {f['plot']} {f['title']!r}")
    return out


def test_the_rule_itself():
    a = {"plot": 0, "title": "a", "x0": 0, "y0": 0, "x1": 100, "y1": 100}
    b = {"plot": 1, "title": "b", "x0": 100, "y0": 0, "x1": 200, "y1": 100}      # touching: fine
    c = {"plot": 2, "title": "c", "x0": 150, "y0": 50, "x1": 250, "y1": 150}     # overlaps b
    assert layout_violations({"frames": [a, b], "legends": []}) == []
    assert len(layout_violations({"frames": [a, b, c], "legends": []})) == 1
    own = {"plot": 0, "title": "a", "x0": 10, "y0": 10, "x1": 50, "y1": 50}     # over its own plot: allowed
    foreign = {"plot": 0, "title": "a", "x0": 90, "y0": 10, "x1": 130, "y1": 50}
    assert layout_violations({"frames": [a, b], "legends": [own]}) == []
    assert "covers 1200 px²" in layout_violations({"frames": [a, b], "legends": [foreign]})[0]


@pytest.mark.browser
@pytest.mark.slow
@pytest.mark.parametrize("width,height", VIEWPORTS, ids=[f"{w}x{h}" for w, h in VIEWPORTS])
@pytest.mark.parametrize("name,query", PAGES, ids=[p for p, _ in PAGES])
def test_no_plot_or_legend_covers_another_plot(served_app, browser, name, query, width, height):
    page = browser.new_page(viewport={"width": width, "height": height})
    try:
        page.goto(served_app.url + query, timeout=600_000)
        page.wait_for_function(RUN_PLOTTED_JS, timeout=600_000, polling=500)
        page.wait_for_function(SWEEP_DONE_JS, timeout=900_000, polling=1000)
        # the plots settle (legends, axes) after the last data: wait until two reads 2 s apart agree
        prev, end = None, time.monotonic() + 120
        while time.monotonic() < end:
            boxes = page.evaluate(PLOT_BOXES_JS)
            if boxes is not None and boxes == prev:
                break
            prev = boxes
            time.sleep(2.0)
        page.screenshot(path=str(BUILD / f"app_layout_{name}_{width}x{height}.png"), full_page=True)
        bad = layout_violations(boxes) if boxes is not None else []
        # the main area scrolls inside the page: a second screenshot of the whole page at the same width
        page.set_viewport_size({"width": width, "height": 3400})
        time.sleep(2.0)
        page.screenshot(path=str(BUILD / f"app_layout_{name}_{width}x{height}_full.png"), full_page=True)
        assert boxes is not None and len(boxes["frames"]) >= 5, boxes     # run, phase, DF, V-g, V-f at least
        assert not bad, "\n".join(bad)
    finally:
        page.close()
