"""The served app: ``panel serve freeplay_app`` answers, and works in headless Chromium.

The browser tests type into the sidebar like a person, read the plots' data
back from the Bokeh document in the page, and save screenshots under build/.
"""
from __future__ import annotations

import json
import re
import time
import urllib.request
from pathlib import Path

import pytest

from freeplay_app.page_probes import FIND_JS

BUILD = Path(__file__).resolve().parents[2] / "build"
#: the airfoil's study (the app's default is the aircraft)
AIRFOIL = "?model=airfoil"


def http_get(url: str, timeout_s: float = 90.0) -> tuple[int, str]:
    with urllib.request.urlopen(url, timeout=timeout_s) as r:
        return r.status, r.read().decode("utf-8", "replace")

#: JavaScript: {column name: [length, finite count, weighted sum]} of every data source in the page
SOURCES_JS = """() => {
  const out = {};
  for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    if (m.data === undefined || m.selected === undefined) continue;
    const key = Object.keys(m.data).sort().join(',');
    const cols = {};
    for (const [k, v] of Object.entries(m.data)) {
      if (v == null || typeof v.length !== 'number' || typeof v === 'string') continue;
      let s = 0, n = 0, len = 0;          // a multi-line column (one array per line) counts its values
      const add = (y) => { const x = Number(y); if (Number.isFinite(x)) { s += x * ((len % 7) + 1); n++; } len++; };
      for (let i = 0; i < v.length; i++) {
        const x = v[i];
        if (x !== null && typeof x === 'object' && typeof x.length === 'number') { for (const y of x) add(y); } else add(x);
      }
      cols[k] = [len, n, s];
    }
    (out[key] = out[key] || []).push(cols);
  }
  return out;
}"""

#: JavaScript: true once every plot has data and the time-domain sweep has finished
COMPLETE_JS = """() => {
  if (!window.Bokeh || !Bokeh.documents.length) return false;
  const need = {hinge: false, acceleration: false, amplitude: false, damping: false};
  for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    if (m.data === undefined || m.selected === undefined) continue;
    for (const k of Object.keys(need)) if (m.data[k] !== undefined && m.data[k].length > 0) need[k] = true;
  }
  const sweep = (""" + FIND_JS + """)('.fp-sweep');
  return Object.values(need).every(Boolean) && sweep !== null && sweep.dataset.done === '1';
}"""


def pane_text(page, css: str) -> str:
    """Text of a Panel pane, whose content lives in the shadow root of the element with class ``css``."""
    return page.locator(css).first.evaluate("(el) => (el.shadowRoot || el).textContent")


def card_text(page) -> str:
    return page.locator(".fp-run-card").inner_text()


def wait_card(page, needle: str, timeout_s: float = 90.0) -> str:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        text = card_text(page)
        if needle in text:
            return text
        time.sleep(0.05)
    raise AssertionError(f"results card never showed {needle!r}; it shows:\n{card_text(page)}")


def type_into(page, css: str, value: str) -> None:
    box = page.locator(f"{css} input").first
    box.fill(value)
    box.press("Enter")


def with_columns(sources: dict, *cols) -> list:
    """The sources (column → [length, finite, sum]) that have every column of ``cols``."""
    return [c for key, group in sources.items() if set(cols) <= set(key.split(",")) for c in group]


def hinge_data(sources: dict) -> dict:
    """The hinge plot's source (the longest: a page opened on the aircraft's 3 s default keeps its stale source)."""
    return max(with_columns(sources, "hinge", "time"), key=lambda c: c["hinge"][0])


def open_page(browser, url: str):
    page = browser.new_page(viewport={"width": 1500, "height": 2300})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url, timeout=120_000)
    page.wait_for_function(COMPLETE_JS, timeout=180_000, polling=100)
    return page, errors


def test_panel_serve_answers_200(served_app):
    status, body = http_get(served_app.url)
    assert status == 200
    assert "Freeplay LCO study" in body
    assert served_app.process.poll() is None


@pytest.mark.browser
@pytest.mark.slow
def test_page_shows_the_airfoil_study_and_follows_the_controls(served_app, browser):
    # the app opens on the aircraft (test_browser_aircraft.py); the airfoil's brief case is one URL away
    page, errors = open_page(browser, served_app.url + AIRFOIL)
    try:
        text0 = card_text(page)
        assert "LCO" in text0 and "17.447 m/s" in text0 and "flap ±2.120 deg" in text0
        assert "Traceback" not in page.content()
        src0 = page.evaluate(SOURCES_JS)
        h0 = hinge_data(src0)
        assert h0["hinge"][0] == h0["time"][0] > 1000 and h0["hinge"][1] == h0["hinge"][0]   # finite, not empty
        for key in ("acceleration,time", "hinge_rate,hinge_window", "amplitude,speed", "damping,speed",
                    "frequency,speed"):
            cols = key.split(",")
            found = with_columns(src0, *cols)
            assert found and max(c[cols[0]][0] for c in found) > 0, key
        canvases = page.evaluate("""() => { const out = []; const walk = (root) => {
            for (const e of root.querySelectorAll('*')) { if (e.tagName === 'CANVAS') out.push([e.width, e.height]);
              if (e.shadowRoot) walk(e.shadowRoot); } }; walk(document); return out; }""")
        assert sum(1 for w, h in canvases if w > 100 and h > 100) >= 7
        assert "speed_m_s=17.447" in page.url and "freeplay_deg=2.12" in page.url
        page.screenshot(path=str(BUILD / "app.png"), full_page=True)

        # the freeplay angle
        type_into(page, ".fp-freeplay", "1.5")
        text1 = wait_card(page, "flap ±1.500 deg")
        src1 = page.evaluate(SOURCES_JS)
        assert hinge_data(src1)["hinge"] != h0["hinge"]
        assert text1 != text0

        # the envelope point (airspeed)
        type_into(page, ".fp-speed", "10.3")
        text2 = wait_card(page, "10.300 m/s")
        page.wait_for_function(COMPLETE_JS, timeout=180_000, polling=100)
        src2 = page.evaluate(SOURCES_JS)
        h2 = hinge_data(src2)
        assert h2["hinge"] != hinge_data(src1)["hinge"] and h2["hinge"][1] == h2["hinge"][0] > 1000
        assert with_columns(src2, "amplitude", "speed") != with_columns(src0, "amplitude", "speed")  # the star moved
        assert text2 != text1 and re.search(r"LCO|decays|diverges", text2)
        page.wait_for_function("() => window.location.search.includes('speed_m_s=10.3')", timeout=60_000)
        assert "freeplay_deg=1.5" in page.url
        page.screenshot(path=str(BUILD / "app_changed.png"), full_page=True)
        assert not errors, errors
    finally:
        page.close()


@pytest.mark.browser
@pytest.mark.slow
def test_bad_input_and_diverging_case_and_separate_sessions(served_app, browser):
    # an out-of-range value in the URL: a message, the default (last good) study stays
    bad, errors_bad = open_page(browser, served_app.url + AIRFOIL + "&speed_m_s=45")
    diverging, errors_div = open_page(browser, served_app.url + AIRFOIL + "&speed_m_s=25")
    try:
        alert = bad.locator(".fp-error").first
        alert.wait_for(state="visible", timeout=60_000)
        msg = pane_text(bad, ".fp-error")
        assert "Airspeed V (m/s)" in msg and "45" in msg and "last good result" in msg
        assert "17.447 m/s" in card_text(bad) and "LCO" in card_text(bad)
        assert "Traceback" not in bad.content()

        text = wait_card(diverging, "diverges")
        assert re.search(r"flutters at nominal stiffness: flutter speed \d+\.\d m/s", text), text
        assert "25.000 m/s" in text
        diverging.screenshot(path=str(BUILD / "app_diverging.png"), full_page=True)

        # the sessions are independent: changing one leaves the other as it was
        type_into(diverging, ".fp-speed", "12")
        wait_card(diverging, "12.000 m/s")
        assert "17.447 m/s" in card_text(bad)
        assert not errors_bad and not errors_div, (errors_bad, errors_div)
    finally:
        bad.close()
        diverging.close()


@pytest.mark.browser
@pytest.mark.slow
def test_url_reproduces_a_study(served_app, browser):
    query = {"model": "airfoil", "speed_m_s": "12.5", "freeplay_deg": "1.8", "duration_s": "4.0"}
    url = served_app.url + "?" + "&".join(f"{k}={v}" for k, v in query.items())
    page, errors = open_page(browser, url)
    try:
        text = wait_card(page, "12.500 m/s")
        assert "flap ±1.800 deg" in text
        assert not page.locator(".fp-error").first.is_visible()
        for k, v in query.items():
            assert f"{k}={v}" in page.url
        assert json.loads(page.evaluate("() => JSON.stringify(new URLSearchParams(window.location.search).get('model'))")) == "airfoil"
        assert not errors, errors
    finally:
        page.close()
