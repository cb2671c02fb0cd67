"""The served app's motion section in headless Chromium: opened, it draws the aircraft and plays.

Screenshot: build/app_motion.png.
"""
from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from freeplay_app.page_probes import FIND_JS

BUILD = Path(__file__).resolve().parents[2] / "build"

#: JavaScript: outerHTML of the first element matching a selector, looking into shadow roots
HTML_JS = "(sel) => { const el = (" + FIND_JS + ")(sel); return el ? el.outerHTML : null; }"


def _frame(page):
    html = page.evaluate(HTML_JS, "[data-frame]")
    if not html:
        return None
    return int(re.search(r'data-frame="(\d+)"', html).group(1)), html


@pytest.mark.browser
@pytest.mark.slow
def test_motion_section_draws_and_plays(served_app, browser):
    page = browser.new_page(viewport={"width": 1500, "height": 2300})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(served_app.url, timeout=300_000)
        card = page.locator(".fp-motion-card")
        card.wait_for(timeout=300_000)
        assert _frame(page) is None                       # nothing computed while closed
        card.locator("button").first.click()
        end = time.monotonic() + 300
        while (f := _frame(page)) is None and time.monotonic() < end:
            time.sleep(0.2)
        assert f is not None, "the motion did not appear"
        assert f[0] == 0 and "deflection ×" in f[1]
        # the stick model is drawn: the views' canvases exist
        end = time.monotonic() + 120
        while page.locator(".fp-motion-figures canvas").count() == 0 and time.monotonic() < end:
            time.sleep(0.2)
        assert page.locator(".fp-motion-figures canvas").count() >= 1
        page.locator(".fp-motion-player button.play").dispatch_event("click")
        end = time.monotonic() + 60
        while (g := _frame(page)) is not None and g[0] < 3 and time.monotonic() < end:
            time.sleep(0.2)
        page.locator(".fp-motion-player button.pause").dispatch_event("click")
        assert g is not None and g[0] >= 3, "the player did not advance the frames"
        faster = page.locator(".fp-motion-player button.faster")       # the speed is the slow-motion factor
        assert faster.count() == 0 or not faster.first.is_visible()
        card.screenshot(path=str(BUILD / "app_motion.png"))
        assert not errors, errors
    finally:
        page.close()
