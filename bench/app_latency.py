"""Speed of the study page: widget change → every visible plot updated, first screen, cold start, page profile.

Measurements (each printed with the load average ``/proc/loadavg`` beside it — the machine may be shared):

* **profile** (in-process, no browser): the page of one session (:class:`freeplay_app.app.StudyApp` on a
  Bokeh ``Document``, work inline) for the default aircraft study and for the airfoil.  Per widget change:
  the server time of the change (the study's runs and the page's publication, ``publish_s`` the part
  spent updating the page), the size of the document patch the server would send (Bokeh ``PATCH-DOC``
  message: JSON + binary buffers), the number of patch events, and how many Bokeh models the change
  added (a rebuilt plot adds models; an update in place adds none).  Also the number of figures,
  glyph renderers, legends and legend items of the page.  ``--pyinstrument FILE`` writes a pyinstrument
  profile (text) of the aircraft changes.
* **browser** (``panel serve freeplay_app`` in headless Chromium driven by Playwright):
  - ``cold_start_s``: from launching ``panel serve`` to the complete default (aircraft) page: results
    card, hinge rotation, acceleration, phase portraits, the LCO-amplitude overlay (describing function
    and the finished time-domain sweep) and V-g/V-f, all with data;
  - ``first_screen_s``: a new session of the running server to the run plotted (hinge and acceleration),
    with ``first_screen_models`` the number of Bokeh models in the page then;
  - ``change``: a typed widget change (aircraft: freeplay; airfoil ``?model=airfoil``: airspeed) → every
    plot that the change concerns has new data in the page (hinge, acceleration, both phase portraits,
    and for a freeplay change the describing-function overlay), p50/p95, with the websocket bytes the
    page received per change.
  ``cold_start_server_cpu_s`` is the server process's CPU time until then (a figure the load bends less).
* **import**: ``python -c "import freeplay_app.app"`` in a fresh process (a part of the cold start).

Goals (issue 17, on a quiet machine): change p95 ≤ 1.0 s aircraft, ≤ 0.3 s airfoil; first screen ≤ 3 s;
cold start ≤ 8 s.  ``--baseline REV`` measures the same on the page of git revision ``REV`` (exported with
``git archive`` to a temporary directory and run by this script there) in the same run and prints
the ratios.  This is a benchmark, not a test: it asserts nothing.

Usage::

    python bench/app_latency.py                       # human-readable
    python bench/app_latency.py --json                # one JSON object
    python bench/app_latency.py --baseline 2f153a7    # with the page of that revision, same run
    python bench/app_latency.py --no-browser          # the in-process profile only
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from freeplay_app.page_probes import RUN_PLOTTED_JS  # noqa: E402  (the browser tests' probe)

ROOT = Path(os.environ.get("FREEPLAY_BENCH_ROOT") or Path(__file__).resolve().parents[1])
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
GOALS = {"aircraft_change_p95_s": 1.0, "airfoil_change_p95_s": 0.3, "first_screen_s": 3.0, "cold_start_s": 8.0}

#: JavaScript: a signature of every column ``key`` in the page's data sources (flat or one array per line)
SIGNATURES_JS = """(keys) => {
  const out = {};
  for (const k of keys) out[k] = null;
  for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    if (m.data === undefined || m.selected === undefined) continue;
    for (const k of keys) {
      const h = m.data[k];
      if (h === undefined) continue;
      let n = 0, s = 0;
      const add = (x) => { s += Number(x) * ((n % 7) + 1); n += 1; };
      for (const x of h) { if (x !== null && typeof x === 'object' && x.length !== undefined) { for (const y of x) add(y); } else add(x); }
      out[k] = (out[k] || '') + n + ':' + s.toPrecision(12) + ';';
    }
  }
  return out;
}"""
#: the hinge-rotation plot's signature alone (kept for scripts that use it)
HINGE_SIGNATURE_JS = f"() => ({SIGNATURES_JS})(['hinge'])['hinge']"

#: JavaScript: true when every plot of the page has data, the results card is there and the sweep is done
COMPLETE_JS = """() => {
  if (!window.Bokeh || !Bokeh.documents.length) return false;
  let hinge = false, acc = false, phase = false, df = false, vg = false;
  for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    if (m.data === undefined || m.selected === undefined) continue;
    const n = (k) => (m.data[k] !== undefined && m.data[k].length > 0);
    if (n('hinge') && n('time')) hinge = true;
    if (n('acceleration') && n('time')) acc = true;
    if (n('hinge_rate')) phase = true;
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
  return hinge && acc && phase && df && vg && done && find(document, '.fp-card') !== null;
}"""
#: JavaScript: the number of Bokeh models in the page (all of its documents)
MODELS_JS = "() => Bokeh.documents.reduce((n, d) => n + d.all_models.size, 0)"


def load() -> str:
    """The load average (1, 5, 15 min) as text."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def process_cpu_s(pid: int) -> float | None:
    """CPU time [s] of process ``pid`` and its reaped children (``/proc/<pid>/stat``): less sensitive to the
    machine's load than a wall time."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return sum(int(x) for x in fields[11:15]) / os.sysconf("SC_CLK_TCK")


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


def freeplays(n: int) -> list[float]:
    """``n`` elevator freeplays [deg] around the default 0.5°."""
    return [float(x) for x in np.round(np.linspace(0.3, 0.7, n), 3)]


# ------------------------------------------------------------------ in-process profile
def _patch_bytes(events) -> int:
    from bokeh.protocol import Protocol
    if not events:
        return 0
    msg = Protocol().create("PATCH-DOC", events)
    return (len(msg.header_json) + len(msg.metadata_json) + len(msg.content_json)
            + sum(len(b.to_bytes()) for b in msg.buffers))


def _counts(doc) -> dict:
    from bokeh.models import GlyphRenderer, Legend, LegendItem, Plot
    models = list(doc.models)
    return {"figures": sum(isinstance(m, Plot) for m in models),
            "renderers": sum(isinstance(m, GlyphRenderer) for m in models),
            "legends": sum(isinstance(m, Legend) for m in models),
            "legend_items": sum(isinstance(m, LegendItem) for m in models), "models": len(models)}


def profile_page(which: str, n: int, profiler=None) -> dict:
    """One session's page in-process: server time, patch size and models added per widget change."""
    from bokeh.document import Document
    from bokeh.document.events import DocumentPatchedEvent

    from freeplay_app.app import StudyApp
    from freeplay_app.study import APP_DEFAULT, Study

    t0 = time.perf_counter()
    study = Study(**(APP_DEFAULT if which == "aircraft" else {"model": "airfoil"}))
    t1 = time.perf_counter()
    app = StudyApp(study=study, sync_url=False)
    doc = Document()
    doc.add_root(app.__panel__().get_root(doc))
    t2 = time.perf_counter()
    events = []
    doc.on_change(lambda e: events.append(e) if isinstance(e, DocumentPatchedEvent) else None)
    changes = ([{"freeplay_deg": d} for d in freeplays(n)] if which == "aircraft"
               else [{"speed_m_s": v} for v in speeds(n, seed=3)])
    rows = []
    for ch in changes:
        events.clear()
        before = {m.id for m in doc.models}
        study.timings.clear()
        if profiler is not None:
            profiler.start()
        c0 = time.perf_counter()
        study.param.update(**ch)
        dt = time.perf_counter() - c0
        if profiler is not None:
            profiler.stop()
        after = {m.id for m in doc.models}
        publish = sum(p for _, _, p in study.timings)
        compute = sum(c for _, c, _ in study.timings)
        rows.append({"server_s": dt, "compute_s": compute, "publish_s": publish, "patch_bytes": _patch_bytes(events),
                     "events": len(events), "models_added": len(after - before),
                     "models_removed": len(before - after), "jobs": [j for j, _, _ in study.timings]})
    agg = lambda k: float(np.median([r[k] for r in rows]))  # noqa: E731
    return {"page": which, "build_study_s": t1 - t0, "build_page_s": t2 - t1, **_counts(doc),
            "changes": len(rows), "server_s_p50": agg("server_s"), "publish_s_p50": agg("publish_s"),
            "patch_bytes_p50": agg("patch_bytes"), "events_p50": agg("events"),
            "models_added_p50": agg("models_added"), "jobs": rows[-1]["jobs"] if rows else [],
            "load_average": load()}


# ------------------------------------------------------------------ browser
def start_server(port: int, root: Path = ROOT) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "panel", "serve", "freeplay_app", "--port", str(port), "--address", "127.0.0.1",
           "--allow-websocket-origin", f"127.0.0.1:{port}"]
    log = open(os.environ["FREEPLAY_BENCH_LOG"], "w") if os.environ.get("FREEPLAY_BENCH_LOG") else subprocess.DEVNULL
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(root)}
    return subprocess.Popen(cmd, cwd=root, stdout=log, stderr=log, env=env)


def wait_port(port: int, timeout_s: float = 120.0) -> None:
    """Wait until the server accepts connections (a GET would build a session of its own)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                return
        except OSError:
            time.sleep(0.05)
    raise TimeoutError(f"port {port} did not open within {timeout_s} s")


def _changes(page, selector: str, values, keys, frames) -> dict:
    """Type each value into ``selector`` and wait until every column of ``keys`` has new data."""
    box = page.locator(selector).first
    out, sizes = [], []
    for v in values:
        sig = page.evaluate(SIGNATURES_JS, keys)
        frames.clear()
        box.fill(f"{v}")
        t1 = time.perf_counter()
        box.press("Enter")
        page.wait_for_function(
            f"(a) => {{ const s = ({SIGNATURES_JS})(a.keys); return a.keys.every(k => s[k] !== null && s[k] !== a.sig[k]); }}",
            arg={"keys": keys, "sig": sig}, timeout=300_000, polling="raf")
        out.append(time.perf_counter() - t1)
        sizes.append(sum(frames))
        page.wait_for_timeout(300)
    p50, p95 = percentiles(out)
    return {"p50_s": p50, "p95_s": p95, "samples": len(out), "ws_bytes_p50": float(np.median(sizes)),
            "load_average": load()}


def bench_browser(n_aircraft: int, n_airfoil: int, root: Path = ROOT, port: int = 0) -> dict:
    """Cold start, first screen and typed changes on the served page (aircraft default, then airfoil);
    ``port`` 0: a free one."""
    from playwright.sync_api import sync_playwright

    port = port or free_port()
    url = f"http://127.0.0.1:{port}/freeplay_app"
    out = {}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        load0 = load()
        t0 = time.perf_counter()
        server = start_server(port, root)
        try:
            wait_port(port)
            page = browser.new_page(viewport={"width": 1500, "height": 2400})
            page.goto(url, timeout=300_000)
            page.wait_for_function(COMPLETE_JS, timeout=600_000, polling=50)
            out["cold_start_s"] = time.perf_counter() - t0
            out["cold_start_server_cpu_s"] = process_cpu_s(server.pid)
            out["cold_start_load_average"] = f"{load0} (start), {load()} (end)"
            page.close()
            for which, query, selector, values, keys in (
                    ("aircraft", "", ".fp-freeplay input", freeplays(n_aircraft),
                     ["hinge", "acceleration", "hinge_rate", "jerk", "amplitude"]),
                    ("airfoil", "?model=airfoil", ".fp-speed input", speeds(n_airfoil),
                     ["hinge", "acceleration", "hinge_rate", "jerk"])):
                if not values:
                    continue
                page = browser.new_page(viewport={"width": 1500, "height": 2400})
                frames = []
                page.on("websocket", lambda ws: ws.on("framereceived", lambda f: frames.append(len(f))))
                try:
                    t1 = time.perf_counter()
                    page.goto(url + query, timeout=300_000)
                    page.wait_for_function(RUN_PLOTTED_JS, timeout=300_000, polling=50)
                    first = time.perf_counter() - t1
                    out[which] = {"first_screen_s": first, "first_screen_load_average": load(),
                                  "first_screen_models": page.evaluate(MODELS_JS)}
                    page.wait_for_function(COMPLETE_JS, timeout=600_000, polling=100)
                    out[which]["change"] = _changes(page, selector, values, keys, frames)
                except Exception as exc:       # a page that never completes (a timeout): say so, go on
                    out.setdefault(which, {})["error"] = f"{type(exc).__name__}: {str(exc).splitlines()[0]}"
                page.close()
        finally:
            server.terminate()
            try:
                server.wait(10)
            except subprocess.TimeoutExpired:
                server.kill()
            browser.close()
    return out


def bench_import(root: Path = ROOT) -> dict:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import freeplay_app.app"], cwd=root, check=True,
                   env={**os.environ, "PYTHONPATH": str(root)}, capture_output=True)
    return {"import_app_s": time.perf_counter() - t0, "load_average": load()}


# ------------------------------------------------------------------ baseline
def run_baseline(rev: str, argv: list[str]) -> dict:
    """This script's measurements on the page of git revision ``rev`` (exported to a temporary directory)."""
    tmp = Path(tempfile.mkdtemp(prefix="freeplay_baseline_"))
    archive = subprocess.run(["git", "archive", rev], cwd=ROOT, check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive, check=True)
    env = {**os.environ, "PYTHONPATH": str(tmp), "FREEPLAY_BENCH_ROOT": str(tmp)}
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), *argv, "--json"], cwd=tmp, env=env,
                         capture_output=True, text=True)
    if out.returncode != 0:
        return {"revision": rev, "error": out.stderr.strip().splitlines()[-1] if out.stderr.strip() else "failed"}
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["revision"] = rev
    return result


# ------------------------------------------------------------------ main
def measure(args) -> dict:
    os.chdir(ROOT)
    result = {"root": str(ROOT), "import": bench_import()}
    profiler = None
    if args.pyinstrument:
        from pyinstrument import Profiler
        profiler = Profiler(interval=0.001)
    result["profile"] = {"aircraft": profile_page("aircraft", args.aircraft_samples or 3, profiler),
                         "airfoil": profile_page("airfoil", args.samples or 5)}
    if profiler is not None:
        Path(args.pyinstrument).write_text(profiler.output_text(unicode=True, show_all=False))
    if not args.no_browser:
        if not Path(CHROMIUM).exists():
            print(f"{CHROMIUM} not found: browser benchmark skipped", file=sys.stderr)
        else:
            result["browser"] = bench_browser(args.aircraft_samples, args.samples, port=args.port)
    return result


def _goal(value, goal) -> str:
    return "—" if value is None else f"{value:.2f} s (goal ≤ {goal:g} s: {'met' if value <= goal else 'NOT met'})"


def report(r: dict, base: dict | None) -> None:
    def ratio(get):
        """The baseline's figure and baseline / now (``get`` reads the same figure from either result)."""
        if not base:
            return ""
        try:
            a, b = get(r), get(base)
        except (KeyError, TypeError):
            return ""
        return f"  [baseline {b:.3g}" + (f", baseline/now {b / a:.2g}]" if a else "]")
    print(f"import freeplay_app.app: {r['import']['import_app_s']:.2f} s{ratio(lambda x: x['import']['import_app_s'])}"
          f"  (load {r['import']['load_average']})")
    for which in ("aircraft", "airfoil"):
        pr = r["profile"][which]
        g = lambda k, w=which: (lambda x: x["profile"][w][k])  # noqa: E731
        print(f"profile {which}: {pr['figures']} figures, {pr['renderers']} renderers{ratio(g('renderers'))}, "
              f"{pr['legends']} legends / {pr['legend_items']} items{ratio(g('legend_items'))}, {pr['models']} models")
        print(f"  per change: server {pr['server_s_p50']:.3f} s{ratio(g('server_s_p50'))}, of which page "
              f"{pr['publish_s_p50']:.3f} s{ratio(g('publish_s_p50'))}; patch {pr['patch_bytes_p50'] / 1e3:.1f} kB"
              f"{ratio(g('patch_bytes_p50'))}, {pr['events_p50']:.0f} events, {pr['models_added_p50']:.0f} models "
              f"added{ratio(g('models_added_p50'))}  (load {pr['load_average']})")
    b = r.get("browser")
    if b:
        print(f"cold start of panel serve to the complete default page: {_goal(b['cold_start_s'], GOALS['cold_start_s'])}"
              f"{ratio(lambda x: x['browser']['cold_start_s'])}  (load {b['cold_start_load_average']})")
        if b.get("cold_start_server_cpu_s") is not None:
            print(f"  server CPU time until then: {b['cold_start_server_cpu_s']:.2f} s"
                  f"{ratio(lambda x: x['browser']['cold_start_server_cpu_s'])}")
        for which in ("aircraft", "airfoil"):
            if which not in b:
                continue
            w = b[which]
            if "error" in w:
                print(f"{which} page: {w['error']}")
            if "change" not in w:
                continue
            c = w["change"]
            g = lambda k, w=which: (lambda x: x["browser"][w]["change"][k])  # noqa: E731
            print(f"{which} page: first screen {_goal(w['first_screen_s'], GOALS['first_screen_s'])}"
                  f"{ratio(lambda x, w=which: x['browser'][w]['first_screen_s'])}, "
                  f"{w.get('first_screen_models', '?')} Bokeh models then  (load {w['first_screen_load_average']})")
            print(f"  change → every plot updated: p50 {c['p50_s']:.3f} s, p95 {_goal(c['p95_s'], GOALS[which + '_change_p95_s'])}"
                  f"{ratio(g('p95_s'))} over {c['samples']}; websocket {c['ws_bytes_p50'] / 1e3:.1f} kB per change"
                  f"{ratio(g('ws_bytes_p50'))}  (load {c['load_average']})")
    print("The machine may be shared: read the figures with the load averages beside them.")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=10, help="airfoil airspeed changes to time (default 10)")
    ap.add_argument("--aircraft-samples", type=int, default=5, help="aircraft freeplay changes (default 5)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--port", type=int, default=0, help="port of the served page (default: a free one)")
    ap.add_argument("--no-browser", action="store_true", help="only the import time and the in-process profile")
    ap.add_argument("--baseline", metavar="REV", help="also measure the page of git revision REV, same run")
    ap.add_argument("--pyinstrument", metavar="FILE", help="write a pyinstrument profile of the aircraft changes")
    args = ap.parse_args(argv)
    base = None
    if args.baseline:
        passed = [a for a in (argv if argv is not None else sys.argv[1:]) if a not in ("--json",)]
        i = passed.index("--baseline")
        passed = passed[:i] + passed[i + 2:]
        passed = [a for j, a in enumerate(passed) if not (a == "--pyinstrument" or (j and passed[j - 1] == "--pyinstrument"))]
        base = run_baseline(args.baseline, passed)
    result = measure(args)
    if base is not None:
        result["baseline"] = base
    if args.json:
        print(json.dumps(result))
        return 0
    if base is not None and "error" in base:
        print(f"baseline {args.baseline}: {base['error']}")
        base = None
    report(result, base)
    return 0


if __name__ == "__main__":
    sys.exit(main())
