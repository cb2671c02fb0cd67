"""Latency of the study app: parameter change → updated plot data (airfoil and the default aircraft study).

Measurements:

* **study** — the :class:`freeplay_app.study.Study` object without a browser:
  set the airspeed, wait for the new run, build the plot elements of the run.
* **browser** — the served app (``panel serve freeplay_app``) in headless
  Chromium driven by Playwright: type a new airspeed into the sidebar, wait
  until the hinge-rotation plot's data source in the page has changed.
  Also the cold start: from launching ``panel serve`` to the first complete
  page (results card, every plot with data, speed sweep finished).
  The airfoil is opened with ``?model=airfoil`` (the app's default is the aircraft).
* **aircraft** — the app's default study (``vla-bush`` elevator,
  :data:`freeplay_app.study.APP_DEFAULT`): freeplay changes on the study
  object and typed into the served page (``--aircraft-samples``), and the
  cold start to the default page with the run plotted (``cold_start_aircraft_s``).

Usage::

    python bench/app_latency.py                 # both, human-readable
    python bench/app_latency.py --json          # {"model", "p50_s", "p95_s", "samples", "cold_start_s", ...}
    python bench/app_latency.py --no-browser    # study object only

Goals: browser p95 < 0.5 s, cold start < 10 s.  This is a benchmark, not a
test: it asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from freeplay_app.page_probes import RUN_PLOTTED_JS

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]

#: JavaScript: a signature of the hinge-rotation plot's data (columns "time" and "hinge")
HINGE_SIGNATURE_JS = """() => {
  for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    if (m.data === undefined || m.selected === undefined) continue;
    const h = m.data['hinge'];
    if (h === undefined || m.data['time'] === undefined) continue;
    const flat = [];          // one array per drawn surface (a multi-line source), or one flat column
    for (const x of h) { if (x !== null && typeof x === 'object' && x.length !== undefined) { for (const y of x) flat.push(Number(y)); } else flat.push(Number(x)); }
    let s = 0; for (let i = 0; i < flat.length; i++) s += flat[i] * ((i % 7) + 1);
    return flat.length + ':' + s.toPrecision(12);
  }
  return null;
}"""


#: JavaScript: true when every plot of the page has data and the sweep is done
COMPLETE_JS = """() => {
  if (!window.Bokeh || !Bokeh.documents.length) return false;
  let hinge = false, acc = false, df = false, vg = false;
  for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    if (m.data === undefined || m.selected === undefined) continue;
    const n = (k) => (m.data[k] !== undefined && m.data[k].length > 0);
    if (n('hinge') && n('time')) hinge = true;
    if (n('acceleration') && n('time')) acc = true;
    if (n('amplitude') && n('speed')) df = true;
    if (n('damping') && n('speed')) vg = true;
  }
  const find = (root, sel) => {
    const el = root.querySelector(sel); if (el) return el;
    for (const e of root.querySelectorAll('*')) if (e.shadowRoot) { const r = find(e.shadowRoot, sel); if (r) return r; }
    return null;
  };
  const prog = find(document, '.fp-sweep');
  const done = prog !== null && prog.dataset.done === '1';
  return hinge && acc && df && vg && done;
}"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def percentiles(samples) -> tuple[float, float]:
    a = np.asarray(samples, dtype=float)
    return float(np.percentile(a, 50)), float(np.percentile(a, 95))


def speeds(n: int, seed: int = 1) -> list[float]:
    """``n`` distinct airspeeds [m/s] inside the LCO range of the airfoil."""
    rng = np.random.default_rng(seed)
    return [round(float(v), 3) for v in rng.uniform(8.0, 22.0, n)]


def bench_study(n: int) -> dict:
    """Parameter change → new run → plot elements, on the study object (no browser)."""
    from freeplay_app import plots
    from freeplay_app.study import Study

    study = Study(run_sweep=False)
    out = []
    for v in speeds(n, seed=2):
        t0 = time.perf_counter()
        study.speed_m_s = v
        lco = study.lco
        plots.time_layout(lco)
        plots.phase_layout(lco)
        plots.current_point_plot(lco)
        plots.speed_marker(lco.speed_m_s)
        out.append(time.perf_counter() - t0)
    p50, p95 = percentiles(out)
    return {"p50_s": p50, "p95_s": p95, "samples": len(out)}


def bench_study_aircraft(n: int) -> dict:
    """Freeplay change → new aircraft run → plot elements, on the study object (the app's default study)."""
    from freeplay_app import plots
    from freeplay_app.study import APP_DEFAULT, Study

    study = Study(run_sweep=False, **APP_DEFAULT)
    out, runs = [], []
    for d0 in np.round(np.linspace(0.3, 0.7, n), 3):
        t0 = time.perf_counter()
        study.freeplay_deg = float(d0)
        lco = study.lco
        plots.time_layout(lco)
        plots.phase_layout(lco)
        out.append(time.perf_counter() - t0)
        runs.append(lco.run_time_s)
    p50, p95 = percentiles(out)
    return {"model": study.model, "p50_s": p50, "p95_s": p95, "samples": len(out),
            "run_time_p50_s": percentiles(runs)[0]}


def start_server(port: int) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "panel", "serve", "freeplay_app", "--port", str(port), "--address", "127.0.0.1",
           "--allow-websocket-origin", f"127.0.0.1:{port}"]
    log = open(os.environ["FREEPLAY_BENCH_LOG"], "w") if os.environ.get("FREEPLAY_BENCH_LOG") else subprocess.DEVNULL
    return subprocess.Popen(cmd, cwd=ROOT, stdout=log, stderr=log, env={**os.environ, "PYTHONUNBUFFERED": "1"})


def wait_port(port: int, timeout_s: float = 60.0) -> None:
    """Wait until the server accepts connections (a GET would build a session of its own)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                return
        except OSError:
            time.sleep(0.05)
    raise TimeoutError(f"port {port} did not open within {timeout_s} s")


def bench_browser(n: int, n_aircraft: int = 0) -> dict:
    """Cold start and typed-airspeed → new plot data in headless Chromium (then the aircraft)."""
    from playwright.sync_api import sync_playwright

    port = free_port()
    url = f"http://127.0.0.1:{port}/freeplay_app?model=airfoil"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        t0 = time.perf_counter()
        server = start_server(port)
        try:
            wait_port(port)
            page = browser.new_page(viewport={"width": 1500, "height": 2400})
            page.goto(url)
            page.wait_for_function(COMPLETE_JS, timeout=120_000, polling=50)
            cold = time.perf_counter() - t0
            speed_input = page.locator(".fp-speed input").first
            out = []
            for v in speeds(n):
                sig = page.evaluate(HINGE_SIGNATURE_JS)
                speed_input.fill(f"{v}")
                t1 = time.perf_counter()
                speed_input.press("Enter")
                page.wait_for_function(f"() => {{ const s = ({HINGE_SIGNATURE_JS})(); return s !== null && s !== {json.dumps(sig)}; }}",
                                       timeout=30_000, polling="raf")
                out.append(time.perf_counter() - t1)
                if os.environ.get("FREEPLAY_BENCH_LOG"):
                    print(f"sample {v} m/s: {out[-1]:.3f} s", file=sys.stderr)
            page.close()
            aircraft = _bench_aircraft_page(browser, url.split("?")[0], n_aircraft) if n_aircraft else {}
        finally:
            server.terminate()
            try:
                server.wait(10)
            except subprocess.TimeoutExpired:
                server.kill()
            browser.close()
    p50, p95 = percentiles(out)
    return {"p50_s": p50, "p95_s": p95, "samples": len(out), "cold_start_s": cold, **aircraft}


def _bench_aircraft_page(browser, url: str, n: int) -> dict:
    """The default (aircraft) page of a running server: first screen, then typed freeplay → new hinge data."""
    page = browser.new_page(viewport={"width": 1500, "height": 2400})
    t0 = time.perf_counter()
    page.goto(url)
    page.wait_for_function(RUN_PLOTTED_JS, timeout=300_000, polling=50)
    first = time.perf_counter() - t0
    box = page.locator(".fp-freeplay input").first
    out = []
    for d0 in np.round(np.linspace(0.3, 0.7, n), 3):
        sig = page.evaluate(HINGE_SIGNATURE_JS)
        box.fill(f"{d0}")
        t1 = time.perf_counter()
        box.press("Enter")
        page.wait_for_function(f"() => {{ const s = ({HINGE_SIGNATURE_JS})(); return s !== null && s !== {json.dumps(sig)}; }}",
                               timeout=120_000, polling="raf")
        out.append(time.perf_counter() - t1)
    page.close()
    p50, p95 = percentiles(out)
    return {"aircraft_browser": {"p50_s": p50, "p95_s": p95, "samples": len(out), "first_screen_s": first}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=20, help="parameter changes to time (default 20)")
    ap.add_argument("--json", action="store_true", help="print one JSON object (browser numbers, study under 'study')")
    ap.add_argument("--no-browser", action="store_true", help="only the study object")
    ap.add_argument("--aircraft-samples", type=int, default=5,
                    help="freeplay changes of the default aircraft study to time (default 5; 0: none)")
    args = ap.parse_args(argv)
    os.chdir(ROOT)
    study = bench_study(args.samples)
    result = {"model": "airfoil", "study": study}
    if args.aircraft_samples:
        result["aircraft_study"] = bench_study_aircraft(args.aircraft_samples)
    if not args.no_browser:
        if not Path(CHROMIUM).exists():
            print(f"{CHROMIUM} not found: browser benchmark skipped", file=sys.stderr)
        else:
            result.update(bench_browser(args.samples, args.aircraft_samples))
    if "p50_s" not in result:
        result.update({k: study[k] for k in ("p50_s", "p95_s", "samples")}, cold_start_s=None)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"study object (no browser): p50 {study['p50_s']:.3f} s, p95 {study['p95_s']:.3f} s "
          f"over {study['samples']} airspeed changes")
    if "cold_start_s" in result and result.get("cold_start_s") is not None:
        print(f"served app (Chromium):     p50 {result['p50_s']:.3f} s, p95 {result['p95_s']:.3f} s "
              f"over {result['samples']} airspeed changes (goal p95 < 0.5 s)")
        print(f"cold start of panel serve to first complete page: {result['cold_start_s']:.2f} s (goal < 10 s)")
    if "aircraft_study" in result:
        a = result["aircraft_study"]
        print(f"aircraft study object ({a['model']} elevator): p50 {a['p50_s']:.3f} s, p95 {a['p95_s']:.3f} s over "
              f"{a['samples']} freeplay changes (solver run p50 {a['run_time_p50_s']:.3f} s)")
    if "aircraft_browser" in result:
        a = result["aircraft_browser"]
        print(f"aircraft page (Chromium): first screen {a['first_screen_s']:.2f} s, typed freeplay → new hinge data "
              f"p50 {a['p50_s']:.3f} s, p95 {a['p95_s']:.3f} s over {a['samples']} changes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
