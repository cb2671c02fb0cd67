"""The served app's "Import Nastran model" card, driven like a person in headless Chromium."""
from __future__ import annotations

from pathlib import Path

import pytest

from freeplay_app.page_probes import FIND_JS

from tests.freeplay_app.test_app_served import AIRFOIL, BUILD, COMPLETE_JS, open_page, pane_text, wait_card

DATA = Path(__file__).resolve().parents[1] / "models" / "nastran" / "data"


@pytest.mark.browser
@pytest.mark.slow
def test_upload_import_and_select(served_app, browser):
    page, errors = open_page(browser, served_app.url + AIRFOIL)     # the app opens on the aircraft
    try:
        page.locator(".fp-import-card").first.scroll_into_view_if_needed()
        page.locator(".fp-import-card .card-header").first.click()
        page.locator(".fp-upload-op2 input[type=file]").set_input_files(str(DATA / "hinged_wing.op2"))
        page.locator(".fp-upload-bdf input[type=file]").set_input_files(
            [str(DATA / "hinged_wing.bdf"), str(DATA / "hinged_wing_grids.inc")])
        page.locator(".fp-upload-study input[type=file]").set_input_files(str(DATA / "hinged_wing.toml"))
        page.wait_for_timeout(1500)                    # the bytes travel over the websocket
        page.locator(".fp-import-button button").first.click()
        page.wait_for_function("() => { const el = (" + FIND_JS + ")('.fp-import'); "
                               "return el !== null && el.textContent.includes('hinged-wing'); }",
                               timeout=120_000, polling=200)
        report = pane_text(page, ".fp-import-report")
        assert "import: hinged-wing" in report and "flap (bush" in report and "56" in report
        card = wait_card(page, "42.500 m/s", timeout_s=180)       # the imported model's default airspeed
        assert "flap" in card and "17.447" not in card
        page.wait_for_function(COMPLETE_JS, timeout=180_000, polling=200)
        sel = page.locator("select").first.evaluate("(el) => el.value")
        assert "hinged-wing" in sel
        page.screenshot(path=str(BUILD / "app_import.png"), full_page=True)
        assert not errors, errors
    finally:
        page.close()
