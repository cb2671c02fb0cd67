"""The clearance report as PDF (``freeplay report --pdf FILE``): the HTML file printed by headless Chromium.

Needs the Playwright Python client (extra ``test``) and a Chromium: ``FREEPLAY_CHROMIUM`` or Debian's
``/usr/bin/chromium`` (the one the browser tests use).  Without them the command stops with one line saying
what is missing; the HTML report is written first either way.
"""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["print_pdf", "chromium_path"]

#: Chromium flags of a headless print (no network of its own: no sync, component updates, background fetches)
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
#: JavaScript: true once ``n`` canvases (Bokeh plots) are drawn, looking into shadow roots
CANVASES_JS = """(n) => { let c = 0; const f = (r) => { for (const e of r.querySelectorAll('*')) {
  if (e.tagName === 'CANVAS') c++; if (e.shadowRoot) f(e.shadowRoot); } }; f(document); return c >= n; }"""


def chromium_path() -> str | None:
    """The Chromium to print with (``FREEPLAY_CHROMIUM``, else ``/usr/bin/chromium``), or None."""
    for p in (os.environ.get("FREEPLAY_CHROMIUM"), "/usr/bin/chromium"):
        if p and Path(p).exists():
            return p
    return None


def print_pdf(html_path, pdf_path, timeout_s: float = 120.0) -> None:
    """Print the report ``html_path`` to ``pdf_path`` (A4, backgrounds) once its plots are drawn.

    Raises
    ------
    ValueError
        No Playwright client or no Chromium (one line, naming ``--pdf``).
    """
    exe = chromium_path()
    if exe is None:
        raise ValueError("--pdf needs Chromium: set FREEPLAY_CHROMIUM or install Debian's chromium "
                         "(apt-get install chromium); the HTML report was written")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise ValueError("--pdf needs the Playwright Python client (pip install -e '.[test]'); the HTML report "
                         "was written") from None
    n_plots = Path(html_path).read_text(encoding="utf-8").count('class="plot"')
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 900})
            page.goto(Path(html_path).resolve().as_uri(), timeout=timeout_s * 1e3)
            page.wait_for_function(CANVASES_JS, arg=n_plots, timeout=timeout_s * 1e3, polling=250)
            page.emulate_media(media="print")
            page.pdf(path=str(pdf_path), format="A4", print_background=True,
                     margin={"top": "12mm", "bottom": "12mm", "left": "10mm", "right": "10mm"})
        finally:
            browser.close()
