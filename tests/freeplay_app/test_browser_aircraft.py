"""The served app's default study, the aircraft, in headless Chromium: the elevator LCO on the first screen,
the envelope map, the bush/actuator switch, the allowable-freeplay and comparison views.

Screenshots: build/app_aircraft.png (first screen), build/app_aircraft_changed.png (after the click and the switch).
"""
from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from freeplay_app.page_probes import FIND_JS, RUN_PLOTTED_JS

BUILD = Path(__file__).resolve().parents[2] / "build"

#: JavaScript: text of the first element with a CSS class, looking into shadow roots
TEXT_JS = "(sel) => { const el = (" + FIND_JS + ")(sel); return el ? el.textContent : null; }"


def card(page) -> str:
    return page.locator(".fp-run-card").inner_text()


def wait_for(page, predicate, what: str, timeout_s: float = 300.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        v = predicate()
        if v:
            return v
        time.sleep(0.2)
    raise AssertionError(f"{what} did not happen within {timeout_s:g} s; card:\n{card(page)}")


@pytest.mark.browser
@pytest.mark.slow
def test_default_page_is_the_elevator_lco_of_the_aircraft(served_app, browser):
    page = browser.new_page(viewport={"width": 1500, "height": 2300})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(served_app.url, timeout=300_000)
        page.wait_for_function(RUN_PLOTTED_JS, timeout=300_000, polling=200)
        text = wait_for(page, lambda: (t := card(page)) and "envelope point" in t and t, "the matched-point flutter")
        from freeplay_app.study import APP_DEFAULT
        assert "elevator ±0.500 deg" in text and "pilot seat" in text
        assert f"Mach {APP_DEFAULT['mach']:.3f}, {APP_DEFAULT['altitude_ft']:.0f} ft" in text
        assert re.search(r"LCO|decays|diverges", text) and "Traceback" not in page.content()
        assert "allowable freeplay (0.12 g)" in text
        assert "model=vla-bush" in page.url and "surface=elevator" in page.url
        maptext = page.evaluate(TEXT_JS, ".fp-map")
        assert maptext and "Zero-stiffness flutter map (elevator free)" in maptext
        page.screenshot(path=str(BUILD / "app_aircraft.png"), full_page=True)

        # the bush/actuator switch
        page.locator(".fp-kind select").first.select_option("actuator")
        wait_for(page, lambda: page.locator("select").first.evaluate("(el) => el.value") == "vla-actuator",
                 "the switch to the actuator model")
        wait_for(page, lambda: "model=vla-actuator" in page.url and "element_kind=actuator" in page.url,
                 "the URL following the switch", timeout_s=60)
        # the actuator's run, or (where its RFA fails the gate against p-k: Mach 0.7, issue 15) the refusal
        # with no result in the card
        def ran_or_refused():
            return (("run time" in card(page) and "elevator ±0.500 deg" in card(page))
                    or ("RFA gate failed at Mach" in page.content() and "no result yet" in card(page)))
        wait_for(page, ran_or_refused, "the actuator run (or its RFA refusal)")
        page.screenshot(path=str(BUILD / "app_aircraft_changed.png"), full_page=True)

        # the allowable-freeplay view and the comparison exist, not yet computed
        assert "not computed yet" in page.evaluate(TEXT_JS, ".fp-limits")
        assert not errors, errors
    finally:
        page.close()


@pytest.mark.browser
@pytest.mark.slow
def test_a_click_on_the_envelope_map_moves_the_point(served_app, browser):
    from freeplay_app.study import APP_DEFAULT
    page = browser.new_page(viewport={"width": 1500, "height": 2300})
    try:
        page.goto(served_app.url, timeout=300_000)
        page.wait_for_function(RUN_PLOTTED_JS, timeout=300_000, polling=200)
        wait_for(page, lambda: (t := page.evaluate(TEXT_JS, ".fp-map")) and "points" in t, "the map text")
        box = page.locator(".fp-envelope-map").first.bounding_box()

        def moved_in_url():
            return (f"altitude_ft={APP_DEFAULT['altitude_ft']}&" not in page.url
                    or f"&mach={APP_DEFAULT['mach']}&" not in page.url)
        # a click before the map's plot has finished rendering in the browser is not delivered (as for a
        # user, who clicks again): up to three clicks at points inside the envelope, 20 s apart
        for fx, fy in ((0.5, 0.6), (0.45, 0.6), (0.4, 0.55)):
            page.mouse.click(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
            try:
                wait_for(page, moved_in_url, "the envelope point moving", timeout_s=20)
                break
            except AssertionError:
                continue
        wait_for(page, moved_in_url, "the envelope point moving", timeout_s=60)
        moved = wait_for(page, lambda: (t := card(page)) and "envelope point" in t
                         and f"Mach {APP_DEFAULT['mach']:.3f}, {APP_DEFAULT['altitude_ft']:.0f} ft" not in t and t,
                         "the card following the new point")
        assert "elevator ±0.500 deg" in moved
    finally:
        page.close()
