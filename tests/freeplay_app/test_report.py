"""The clearance report (``freeplay report``, issue 19): it builds, has every section, its numbers are the CLI's
JSON for the same inputs (the report's tables parsed back), and it opens in Chromium without a request to any host.

The airfoil report is quick (a few seconds); the aircraft one is a quick report of the bush VLA on two surfaces
(envelope corners, 2 s runs; slow-marked).
"""
from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import pytest

from freeplay_app.cli import main
from freeplay_app.page_probes import FIND_JS
from freeplay_app.report import SECTIONS, parse_tables


def cli_json(*args) -> dict:
    """``freeplay ARGS --json`` in this process: the parsed JSON document."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(list(args) + ["--json"])
    assert rc == 0, buf.getvalue()[-2000:]
    return json.loads(buf.getvalue())


def numbers(values) -> str:
    """A list of floats as the CLI's comma list (repr: the same floats back)."""
    return ",".join(repr(float(v)) for v in values)


def grid(tables, name):
    return next(r["values"] for r in tables["grids"] if r["grid"] == name)


def setting(tables, key):
    return next(r["value"] for r in tables["inputs"] if r["key"] == key)


@pytest.fixture(scope="module")
def airfoil_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "airfoil.html"
    doc = cli_json("report", "--model", "airfoil", "--quick", "--workers", "1", "--out", str(out))
    text = out.read_text(encoding="utf-8")
    return out, text, parse_tables(text), doc


@pytest.fixture(scope="module")
def vla_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "vla-bush.html"
    doc = cli_json("report", "--model", "vla-bush", "--surfaces", "elevator,rudder", "--quick", "--workers", "2",
                   "--out", str(out))
    text = out.read_text(encoding="utf-8")
    return out, text, parse_tables(text), doc


def check_sections(text: str, doc: dict) -> None:
    for sid, heading in SECTIONS:
        assert re.search(rf'<section id="{sid}" data-section="{sid}"><h2>{re.escape(heading)}</h2>', text), sid
    assert doc["sections"] == [sid for sid, _ in SECTIONS]
    assert 'id="quick-note"' in text and "Quick report" in text
    assert "Traceback" not in text


# ------------------------------------------------------------------ the airfoil
def test_airfoil_report_has_every_section_and_table(airfoil_report):
    _, text, t, doc = airfoil_report
    check_sections(text, doc)
    for name in ("modes", "elements", "rfa-gate", "flutter", "flutter-crossings", "limits", "critical",
                 "td-points-flap", "validation", "provenance", "inputs", "grids"):
        assert t.get(name), f"table {name} missing or empty"
    for plot in ("vg", "time-flap", "phase-flap", "df-flap"):
        assert f'data-plot="{plot}"' in text and "{{PLOT:" not in text
    # the regenerating command is the one the report was built with, all defaults explicit
    cmd = re.search(r'data-command="([^"]+)"', text).group(1)
    assert cmd.startswith("freeplay report --model airfoil --surfaces flap --quick --freeplay-deg 2.12")
    assert doc["command"] == cmd.replace("&amp;", "&")
    assert {r["key"] for r in t["provenance"]} >= {"model_fingerprint", "code_version"}


def test_airfoil_report_numbers_are_the_cli_json(airfoil_report):
    _, _, t, _ = airfoil_report
    fp, dur = setting(t, "freeplay_deg"), setting(t, "duration_s")

    # 1 the model and its RFA gate
    m = cli_json("model", "--model", "airfoil")
    assert [r["frequency_hz"] for r in t["modes"]] == [x["frequency_hz"] for x in m["modes"]]
    rfa = cli_json("rfa-check", "--model", "airfoil")
    assert [(r["mach"], r["max_error"], r["passed"]) for r in t["rfa-gate"]] == \
        [(x["mach"], x["max_error"], x["passed"]) for x in rfa["machs"]]

    # 2 flutter at nominal and zero hinge stiffness over the report's speeds
    speeds = numbers(grid(t, "flutter_speeds_m_s"))
    nom = cli_json("flutter", "--model", "airfoil", "--speeds", speeds)
    free = cli_json("flutter", "--model", "airfoil", "--speeds", speeds, "--hinge-stiffness-factor", "0")
    rows = {r["case"]: r for r in t["flutter"]}
    assert rows["nominal"]["flutter_speed_m_s"] == nom["flutter_speed_m_s"]
    assert rows["nominal"]["flutter_frequency_hz"] == nom["flutter_frequency_hz"]
    assert rows["zero hinge stiffness"]["flutter_speed_m_s"] == free["flutter_speed_m_s"]

    # 3 the allowable freeplay
    lim = cli_json("limits", "--model", "airfoil", "--speeds", numbers(grid(t, "limits_speeds_m_s")),
                   "--freeplay-deg", repr(fp), "--duration", repr(dur), "--surfaces", "flap", "--workers", "1")
    (row,) = t["limits"]
    (ref,) = lim["surfaces"]
    for k in ("allowable_freeplay_deg", "speed_m_s", "seat_accel_rms_g", "frequency_hz", "hinge_amplitude_deg"):
        assert row[k] == ref[k], k
    assert row["allowable_freeplay_deg"] is not None

    # 4 the critical point: the run at the allowable freeplay, the describing function and the time-domain points
    (crit,) = t["critical"]
    a = repr(row["allowable_freeplay_deg"])
    run = cli_json("lco", "--model", "airfoil", "--surface", "flap", "--speed", repr(row["speed_m_s"]),
                   "--freeplay-deg", a, "--duration", repr(dur))
    for k in ("status", "hinge_amplitude_deg", "hinge_rms_deg", "frequency_hz", "acceleration_rms_g"):
        assert crit[k] == run[k], k
    assert crit["acceleration_rms_g"] == pytest.approx(0.12, rel=1e-9)     # homogeneity: the criterion, met
    df = cli_json("df", "--model", "airfoil", "--surface", "flap", "--freeplay-deg", a,
                  "--speeds", numbers(grid(t, "flap.df_speeds_m_s")))
    at = [p["amplitude_deg"] for p in df["points"] if p["speed_m_s"] == row["speed_m_s"] and p["stable"]]
    assert crit["df_stable_amplitude_deg"] == at
    sw = cli_json("sweep", "--model", "airfoil", "--surface", "flap", "--freeplay-deg", a, "--duration", repr(dur),
                  "--speeds", numbers(grid(t, "flap.td_speeds_m_s")))
    assert [(r["speed_m_s"], r["status"], r["hinge_amplitude_deg"]) for r in t["td-points-flap"]] == \
        [(r["speed_m_s"], r["status"], r["hinge_amplitude_deg"]) for r in sw["rows"]]

    # 5 validation rows run here are the registry's
    rows = {r["name"]: r for r in t["validation"]}
    assert all(r["run"] for n, r in rows.items() if not n.startswith("rfa-gate-")), "the airfoil's rows are cheap"
    assert not rows["rfa-gate-airfoil-0"]["run"] and "section 1" in rows["rfa-gate-airfoil-0"]["note"]
    v = cli_json("validate", "--only", "airfoil-modes")["rows"][0]
    assert rows["airfoil-modes"]["value"] == v["value"] and rows["airfoil-modes"]["passed"] is True


def test_report_refuses_bad_input_before_work(tmp_path, capsys):
    assert main(["report", "--model", "airfoil", "--quick", "--duration", "-1", "--out", str(tmp_path / "r.html")]) == 2
    assert "--duration" in capsys.readouterr().err
    assert main(["report", "--model", "vla-bush", "--surfaces", "canard", "--out", str(tmp_path / "r.html")]) == 2
    assert "--surfaces" in capsys.readouterr().err
    assert main(["report", "--model", "airfoil", "--out", str(tmp_path / "missing" / "r.html")]) == 2
    assert "--out" in capsys.readouterr().err
    assert not (tmp_path / "r.html").exists()


# ------------------------------------------------------------------ the bush aircraft
@pytest.mark.slow
def test_vla_report_has_every_section_and_table(vla_report):
    _, text, t, doc = vla_report
    check_sections(text, doc)
    for name in ("modes", "fictitious-mass", "control-loop", "rfa-gate", "flutter-map-summary",
                 "flutter-map-elevator", "flutter-map-rudder", "limits", "limits-combined", "critical",
                 "validation", "provenance"):
        assert t.get(name), f"table {name} missing or empty"
    assert {r["surface"] for r in t["limits"]} == {"elevator", "rudder"}
    assert 'data-plot="map-elevator"' in text and 'data-plot="map-rudder"' in text
    # the validation rows of the aircraft: which ran, which did not and why
    rows = {r["name"]: r for r in t["validation"]}
    assert rows["fm-frequencies"]["run"] and rows["fm-frequencies"]["passed"]
    assert not rows["vla-homogeneity"]["run"] and "budget" in rows["vla-homogeneity"]["note"]
    assert all(not r["run"] and "section 1" in r["note"] for n, r in rows.items() if n.startswith("rfa-gate-"))


@pytest.mark.slow
def test_vla_report_numbers_are_the_cli_json(vla_report):
    _, _, t, _ = vla_report
    fp, dur = setting(t, "freeplay_deg"), setting(t, "duration_s")
    m = cli_json("model", "--model", "vla-bush")
    assert [r["frequency_hz"] for r in t["modes"]] == [x["frequency_hz"] for x in m["modes"]]
    assert {r["case"]: r["min_mac"] for r in t["fictitious-mass"]} == \
        {k: v["min_mac"] for k, v in m["fictitious_mass_check"].items()}
    assert {r["element"]: r["total"] for r in t["control-loop"]} == \
        {k: v["total"] for k, v in m["control_loop_stiffness_nm_per_rad"].items()}

    emap = cli_json("envelope-map", "--model", "vla-bush", "--surface", "elevator",
                    "--altitude-step-ft", repr(setting(t, "map_altitude_step_ft")))
    assert [(r["mach"], r["altitude_ft"], r["flutters"], r["margin"]) for r in t["flutter-map-elevator"]] == \
        [(p["mach"], p["altitude_ft"], p["flutters"], p["margin"]) for p in emap["points"]]

    lim = cli_json("limits", "--model", "vla-bush", "--surfaces", "elevator,rudder", "--points", "corners",
                   "--freeplay-deg", repr(fp), "--duration", repr(dur), "--combined", "--workers", "2")
    keys = ("allowable_freeplay_deg", "mach", "altitude_ft", "seat_accel_rms_g", "frequency_hz")
    assert [tuple(r[k] for k in keys) for r in t["limits"]] == [tuple(r[k] for k in keys) for r in lim["surfaces"]]
    comb = [(r["method"], r["surface"], r["freeplay_deg"]) for r in t["limits-combined"]]
    assert comb == [(meth, s, v) for meth, c in lim["combined"].items() for s, v in c["freeplay_deg"].items()]

    crit = {r["surface"]: r for r in t["critical"]}
    for r in t["limits"]:
        if r["allowable_freeplay_deg"] is None:
            continue
        run = cli_json("lco", "--model", "vla-bush", "--surface", r["surface"], "--mach", repr(r["mach"]),
                       "--altitude-ft", repr(r["altitude_ft"]), "--freeplay-deg", repr(r["allowable_freeplay_deg"]),
                       "--duration", repr(dur))
        c = crit[r["surface"]]
        for k in ("status", "hinge_amplitude_deg", "frequency_hz", "acceleration_rms_g"):
            assert c[k] == run[k], (r["surface"], k)
        break                                     # one critical point is enough for the identity

    rfa_row = t["rfa-gate"][0]
    rfa = cli_json("rfa-check", "--model", "vla-bush", "--mach", repr(rfa_row["mach"]))
    assert (rfa_row["max_error"], rfa_row["passed"]) == (rfa["machs"][0]["max_error"], rfa["machs"][0]["passed"])


#: the small sweep of the --sweep report: the elevator's allowable freeplay at three envelope corners
SWEEP = {"model": "vla-bush", "analyses": ["allowable"], "base": {"freeplay_deg": 0.5, "duration_s": 2.0},
         "grid": {"surface": ["elevator"]},
         "cases": [{"mach": 0.5, "altitude_ft": 0.0}, {"mach": 0.9, "altitude_ft": 5000.0},
                   {"mach": 0.5, "altitude_ft": 13075.0}]}


@pytest.mark.slow
def test_vla_report_from_a_sweep_results_folder(tmp_path, capsys):
    from freeplay_app.core.engine import run_sweep
    from freeplay_app.core.sweep import SweepDefinition
    folder = tmp_path / "results"
    run = run_sweep(SweepDefinition.from_dict(SWEEP), folder, serial=True)
    assert run.failed == 0
    out = tmp_path / "r.html"
    doc = cli_json("report", "--model", "vla-bush", "--surfaces", "elevator", "--quick", "--sweep", str(folder),
                   "--out", str(out))
    text = out.read_text(encoding="utf-8")
    t = parse_tables(text)
    check_sections(text, doc)
    assert "--sweep " + str(folder) in doc["command"] and "From the sweep results folder" in text
    # the sweep's critical point is the one `freeplay limits` finds at the same points
    at = [x for c in SWEEP["cases"] for x in ("--at", f"{c['mach']!r},{c['altitude_ft']!r}")]
    lim = cli_json("limits", "--model", "vla-bush", "--surfaces", "elevator", *at, "--freeplay-deg", "0.5",
                   "--duration", "2", "--workers", "1")
    (row,) = t["limits"]
    (ref,) = lim["surfaces"]
    for k in ("allowable_freeplay_deg", "mach", "altitude_ft", "seat_accel_rms_g", "frequency_hz"):
        assert row[k] == ref[k], k
    assert row["n_failed"] == 0 and len(t["limits-points"]) == 3
    # a folder of another model is refused, naming the flag
    capsys.readouterr()
    assert main(["report", "--model", "vla-actuator", "--surfaces", "elevator", "--quick", "--sweep", str(folder),
                 "--out", str(tmp_path / "other.html")]) == 2
    err = capsys.readouterr().err
    assert "--sweep" in err and "not of this report's vla-actuator" in err, err
    assert not (tmp_path / "other.html").exists()


# ------------------------------------------------------------------ offline in the browser
@pytest.mark.browser
def test_report_opens_offline_without_requests_to_other_hosts(airfoil_report, browser):
    out, _, _, _ = airfoil_report
    page = browser.new_page(viewport={"width": 1300, "height": 1000})
    requests, errors = [], []
    page.on("request", lambda r: requests.append(r.url))
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    try:
        page.goto(Path(out).as_uri(), timeout=120_000)
        # every plot drew (Bokeh renders into canvases inside shadow roots)
        page.wait_for_function("""() => { let n = 0; const f = (r) => { for (const e of r.querySelectorAll('*')) {
            if (e.tagName === 'CANVAS') n++; if (e.shadowRoot) f(e.shadowRoot); } }; f(document);
            return n >= 8; }""", timeout=120_000, polling=250)
        page.wait_for_timeout(500)
        outside = [u for u in requests if not (u.startswith(("file://", "data:", "blob:", "about:"))
                                                or re.match(r"https?://(localhost|127\.0\.0\.1)[:/]", u))]
        assert not outside, outside
        assert requests and requests[0] == Path(out).as_uri()
        assert not errors, errors
        text = page.inner_text("body")
        assert "1 The model" in text and "5 Validation" in text
    finally:
        page.close()


@pytest.mark.browser
@pytest.mark.slow
def test_served_app_builds_and_downloads_the_report(served_app, browser, tmp_path):
    from tests.freeplay_app.test_app_served import AIRFOIL, open_page
    page, errors = open_page(browser, served_app.url + AIRFOIL)
    ready = "(v) => { const el = (" + FIND_JS + ")('.fp-report'); return el !== null && el.dataset.ready === v; }"
    try:
        page.locator(".fp-report-card").first.scroll_into_view_if_needed()
        page.locator(".fp-report-card .card-header").first.click()
        page.wait_for_function(ready, arg="0", timeout=30_000, polling=200)
        assert page.locator(".fp-report-download button").first.is_disabled()
        page.locator(".fp-report-build button").first.click()
        # the page stays live while the report builds: a change of the airspeed is answered
        from tests.freeplay_app.test_app_served import type_into, wait_card
        type_into(page, ".fp-speed", "12")
        wait_card(page, "12.000 m/s", timeout_s=120)
        assert page.evaluate(ready, "0"), "the new run was answered only after the report was built"
        page.wait_for_function(ready, arg="1", timeout=600_000, polling=500)
        with page.expect_download(timeout=120_000) as dl:
            page.locator(".fp-report-download button").first.click()
        path = tmp_path / "downloaded.html"
        dl.value.save_as(path)
        text = path.read_text(encoding="utf-8")
        assert all(f'<section id="{sid}"' in text for sid, _ in SECTIONS) and "airfoil" in text
        assert not errors, errors
    finally:
        page.close()


@pytest.mark.browser
def test_report_prints_to_pdf(airfoil_report, browser, tmp_path):
    from freeplay_app.report_pdf import chromium_path
    assert chromium_path() is not None          # the browser fixture found it
    import subprocess
    import sys
    out, _, _, _ = airfoil_report
    pdf = tmp_path / "report.pdf"
    # in a process of its own: the browser fixture's Playwright already runs an event loop in this one
    p = subprocess.run([sys.executable, "-c", "import sys; from freeplay_app.report_pdf import print_pdf; "
                        "print_pdf(sys.argv[1], sys.argv[2])", str(out), str(pdf)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF") and len(re.findall(rb"/Type\s*/Page[^s]", data)) >= 3


# ------------------------------------------------------------------ the app's button
def test_app_builds_the_report_in_the_background_then_offers_it():
    from freeplay_app.report_view import ReportView
    from freeplay_app.study import Study
    study = Study(model="airfoil")
    view = ReportView(study)
    assert view.download.disabled and not view.b_build.disabled
    view.start()
    assert view.builder.running and view.b_build.disabled          # started, not finished: the page is free
    view.builder.wait(600)
    assert view.builder.ready == "airfoil" and not view.download.disabled, view.builder.error
    text = view.builder.file().read()
    assert all(f'<section id="{sid}"' in text for sid, _ in SECTIONS)
    assert view.download.filename.endswith("_clearance_report.html")
