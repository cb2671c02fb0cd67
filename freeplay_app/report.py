"""The clearance report (issue 19): one self-contained HTML file that regenerates a clearance study.

``freeplay report --model M [--element-kind K] [--sweep RESULTS] [--out report.html] [--quick]``
and the app's *Download report* button call :func:`build_report`; the
numbers come from :func:`freeplay_app.report_sections.compute` (the study
layer's jobs, the same dictionaries the CLI prints with ``--json``), the
plots from :mod:`freeplay_app.plots`.  The sections read as the thesis's
chapter 5:

1. ``#model`` — modes with the fictitious-mass check, control-loop and back-up stiffnesses, the RFA gate;
2. ``#lco-existence`` — where LCO can exist: zero-stiffness flutter maps per surface over the envelope
   (airspeed models: V-g/V-f at nominal and zero hinge stiffness), V-g/V-f at the critical points;
3. ``#allowable-freeplay`` — per surface and combined, critical points, modal cut-off flag, hinge-moment
   criterion where given;
4. ``#critical-points`` — hinge rotation, seat acceleration, phase portrait, describing function vs time
   domain at each surface's critical point;
5. ``#validation`` and ``#provenance`` — the validation rows bearing on the model (which were run), the
   inputs, code version, model fingerprint and the regenerating command.

Every table is machine-readable: ``<table data-table="NAME">``, each cell
``data-key`` (the JSON key) and ``data-value`` (the JSON value, exact);
:func:`parse_tables` reads them back.  Bokeh is inlined
(:func:`inline_resources`): the file opens offline and requests
nothing from any host.
"""
from __future__ import annotations

import html
import json
import math
from html.parser import HTMLParser

from .core.display import deg3, sig
from .core.jsonify import jsonable
from .report_sections import ReportData, ReportSettings, compute

__all__ = ["build_report", "render", "parse_tables", "SECTIONS", "ReportSettings"]

#: (id, heading) of the report's sections, in order
SECTIONS = (("model", "1 The model"), ("lco-existence", "2 Where LCO can exist"),
            ("allowable-freeplay", "3 Allowable freeplay"), ("critical-points", "4 At the critical points"),
            ("validation", "5 Validation"), ("provenance", "Inputs, code version and how to regenerate"))

CSS = """
body {font-family: system-ui, -apple-system, "Segoe UI", sans-serif; max-width: 1200px; margin: 0 auto;
      padding: 0 18px 40px 18px; color: #222; line-height: 1.4;}
h1 {color: #1f4e79; border-bottom: 2px solid #1f4e79; padding-bottom: 4px;}
h2 {color: #1f4e79; margin-top: 2em; border-bottom: 1px solid #ccc;}
h3 {margin-top: 1.4em;}
table {border-collapse: collapse; margin: 6px 0 14px 0; font-size: 0.88em;}
th, td {border: 1px solid #ddd; padding: 3px 7px; text-align: right; font-variant-numeric: tabular-nums;}
th {background: #f0f4f8;} td.t {text-align: left;}
caption {caption-side: top; text-align: left; font-weight: 600; padding: 4px 0;}
.pass {color: #2a7a2a; font-weight: 600;} .fail {color: #c0392b; font-weight: 700;}
.note {color: #555; font-size: 0.9em;} .quick {background: #fff4d6; border: 1px solid #e0b84c; padding: 6px 10px;}
code, pre {background: #f5f5f5; padding: 1px 4px;} pre {padding: 8px; white-space: pre-wrap;}
.plot {margin: 8px 0 18px 0;}
nav a {margin-right: 14px;}
"""


# ---------------------------------------------------------------- tables
def _fmt(v, kind: str = "sig") -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        if kind == "deg":
            return deg3(v)
        if kind == "pct":
            return "—" if not math.isfinite(v) else f"{100 * v:+.1f} %"
        if kind == "int":
            return f"{int(v)}"
        if kind == "f4":
            return f"{v:.4f}"
        return sig(v, 4)
    if isinstance(v, (list, tuple)):
        return ", ".join(_fmt(x, kind) for x in v)
    if isinstance(v, dict):
        return ", ".join(f"{k} {_fmt(x, kind)}" for k, x in v.items())
    return str(v)


def table(name: str, columns, rows, caption: str = "", row_keys: tuple = ()) -> str:
    """A machine-readable HTML table.

    Parameters
    ----------
    name : str
        ``data-table`` (and ``id="t-<name>"``).
    columns : list of (key, header[, kind])
        ``key`` in each row dict; ``kind`` formats the shown text (``sig``, ``deg``, ``pct``, ``int``, ``f4``,
        ``text``, ``passfail``).
    rows : list of dict
    """
    head = "".join(f"<th>{html.escape(c[1])}</th>" for c in columns)
    body = []
    for r in rows:
        cells = []
        for c in columns:
            key, kind = c[0], (c[2] if len(c) > 2 else "sig")
            v = r.get(key)
            val = html.escape(json.dumps(jsonable(v), allow_nan=False), quote=True)
            if kind == "passfail":
                text = ("—" if v is None else ("pass" if v else "FAIL"))
                cls = "" if v is None else ("pass" if v else "fail")
                cells.append(f'<td class="t {cls}" data-key="{key}" data-value="{val}">{text}</td>')
            else:
                cells.append(f'<td class="{"t" if kind == "text" or isinstance(v, str) else ""}" data-key="{key}" '
                             f'data-value="{val}">{html.escape(_fmt(v, kind))}</td>')
        body.append("<tr>" + "".join(cells) + "</tr>")
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return (f'<table id="t-{name}" data-table="{name}">{cap}<thead><tr>{head}</tr></thead>'
            f'<tbody>{"".join(body)}</tbody></table>')


class _TableParser(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tables: dict = {}
        self._name = None
        self._row = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table" and "data-table" in a:
            self._name = a["data-table"]
            self.tables[self._name] = []
        elif tag == "tr" and self._name is not None:
            self._row = {}
        elif tag == "td" and self._row is not None and "data-key" in a:
            self._row[a["data-key"]] = json.loads(a["data-value"])

    def handle_endtag(self, tag):
        if tag == "tr" and self._row is not None:
            if self._row:
                self.tables[self._name].append(self._row)
            self._row = None
        elif tag == "table":
            self._name = None


def parse_tables(text: str) -> dict:
    """``{data-table name: [row dict]}`` of a report (the exact JSON values of every cell)."""
    p = _TableParser()
    p.feed(text)
    return p.tables


# ---------------------------------------------------------------- plots
class _Plots:
    """Collects Bokeh models (the page's :class:`~freeplay_app.figures.StudyFigures`) and HoloViews objects
    (rendered to Bokeh), embedded together at the end."""

    def __init__(self):
        self.items: list = []

    def add(self, obj, name: str) -> str:
        self.items.append((name, obj))
        return f'<div class="plot" id="plot-{name}" data-plot="{name}">{{{{PLOT:{name}}}}}</div>'

    def embed(self, body: str) -> tuple[str, str]:
        import holoviews as hv
        from bokeh.embed import components
        from bokeh.model import Model
        models = {name: obj if isinstance(obj, Model) else hv.render(obj, backend="bokeh") for name, obj in self.items}
        if not models:
            return body, ""
        script, divs = components(models)
        for name, div in divs.items():
            body = body.replace(f"{{{{PLOT:{name}}}}}", div)
        return body, script


def _p(text: str) -> str:
    return f"<p>{html.escape(text)}</p>"


def _note(text: str) -> str:
    return f'<p class="note">{html.escape(text)}</p>'


# ---------------------------------------------------------------- sections
def _section_model(d: ReportData) -> str:
    m = d.doc["model"]
    out = [_p(f"{m.get('model')}: {m.get('n_modes')} modes"
              + (f", mass {m['mass_kg']:.1f} kg" if m.get("mass_kg") else "")
              + (f"; structure verified up to the modal cut-off {m['cutoff_hz']:g} Hz" if m.get("cutoff_hz") else "")
              + (f". {m['description']}" if m.get("description") else "."))]
    modes = [{"mode": i + 1, **x} for i, x in enumerate(m.get("modes") or [])]
    out.append(table("modes", [("mode", "mode", "int"), ("frequency_hz", "frequency (Hz)", "f4"),
                               ("description", "description", "text")], modes, "Normal modes"))
    fm = m.get("fictitious_mass_check")
    if fm:
        out.append(table("fictitious-mass", [("case", "case", "text"),
                                             ("max_frequency_error_pct", "max |frequency error| (%)"),
                                             ("min_mac", "min MAC", "f4")],
                         [{"case": k, **v} for k, v in fm.items()],
                         "Fictitious-mass check (elastic modes below the cut-off against direct modes)"))
    cl = m.get("control_loop_stiffness_nm_per_rad")
    if cl:
        out.append(table("control-loop", [("element", "element", "text"), ("actuator", "actuator (N·m/rad)"),
                                          ("backup_main", "main back-up (N·m/rad)"),
                                          ("backup_cs", "control-surface back-up (N·m/rad)"),
                                          ("total", "total (N·m/rad)")],
                         [{"element": k, **v} for k, v in cl.items()], "Control-loop and back-up stiffnesses"))
    out.append(table("elements", [("name", "element", "text"), ("kind", "kind", "text"),
                                  ("stiffness_nm_per_rad", "stiffness (N·m/rad)"),
                                  ("total_stiffness_nm_per_rad", "total stiffness (N·m/rad)"),
                                  ("freeplay_deg", "model freeplay ±δ0 (deg)", "deg")],
                     d.doc["model"]["elements_nominal"], "Nonlinear elements"))
    rfa = d.doc["rfa"]
    out.append("<h3>The RFA gate</h3>")
    out.append(_p("The rational approximation of the GAFs that every time-domain result uses, checked against p-k "
                  "on the tabulated GAFs: flutter speed and frequency of the nominal system and of every element at "
                  "0, 0.25 and 0.5 × its stiffness within 2 %, and no state-space instability p-k does not have "
                  f"(jobs.rfa_check). Overall: {'passed' if rfa['passed'] else 'FAILED'}."))
    if rfa["checked_machs"] != rfa["tabulated_machs"]:
        out.append(_note(f"Checked at the GAF Mach numbers of the critical points, {rfa['checked_machs']}, of the "
                         f"tabulated {rfa['tabulated_machs']} (quick report; a full report checks every Mach)."))
    rows = [{k: x.get(k) for k in ("mach", "method", "aero_states", "max_error", "rms_error", "passed")} for x in
            rfa["machs"]]
    out.append(table("rfa-gate", [("mach", "GAF Mach"), ("method", "fit", "text"), ("aero_states", "aero states", "int"),
                                  ("max_error", "max fit error"), ("rms_error", "RMS fit error"),
                                  ("passed", "gate", "passfail")], rows, "RFA gate per Mach"))
    cases = [{"mach": x["mach"], **{k: c.get(k) for k in ("name", "pk_speed_m_s", "ss_speed_m_s", "d_speed",
                                                          "pk_frequency_hz", "ss_frequency_hz", "d_frequency",
                                                          "spurious_speed_m_s", "passed")}}
             for x in rfa["machs"] for c in x["cases"]]
    out.append("<details><summary>Gate cases</summary>" + table(
        "rfa-gate-cases", [("mach", "GAF Mach"), ("name", "case", "text"), ("pk_speed_m_s", "p-k flutter (m/s)"),
                           ("ss_speed_m_s", "state space (m/s)"), ("d_speed", "Δ speed", "pct"),
                           ("pk_frequency_hz", "p-k (Hz)"), ("ss_frequency_hz", "state space (Hz)"),
                           ("d_frequency", "Δ frequency", "pct"), ("spurious_speed_m_s", "spurious at (m/s)"),
                           ("passed", "case", "passfail")], cases) + "</details>")
    if rfa.get("failure"):
        out.append(_note(rfa["failure"]))
    return "".join(out)


def _figures(model):
    """A fresh set of the page's figures (one per plot group: a Bokeh model has one document)."""
    from .figures import StudyFigures
    return StudyFigures(model)


def _vg(plots: _Plots, name: str, nominal, free, speed, model=None):
    from bokeh.layouts import column
    figs = _figures(model)
    figs.set_flutter(nominal, free)
    figs.set_speed(speed)
    return plots.add(column(figs.vg_fig, figs.vf_fig, sizing_mode="stretch_width"), name)


def _section_existence(d: ReportData, plots: _Plots) -> str:
    from . import plots as P
    f = d.doc["flutter"]
    out = []
    if f["kind"] == "envelope":
        out.append(_p("Freeplay LCO can exist where the aircraft flutters with the surface free (zero hinge "
                      "stiffness) but not at nominal stiffness. Zero-stiffness flutter maps per surface over the "
                      f"envelope (Mach × altitude, altitude step {f['altitude_step_ft']:g} ft; jobs.envelope_map)."))
        summ = []
        for surf, mp in f["maps"].items():
            pts = mp["points"]
            fl = [p for p in pts if p["flutters"]]
            margins = [p["margin"] for p in pts if p.get("margin") is not None]
            summ.append({"surface": surf, "n_points": len(pts), "n_flutter": len(fl),
                         "min_margin": min(margins) if margins else None,
                         "min_flutter_speed_m_s": min((p["flutter_speed_m_s"] for p in pts
                                                       if p.get("flutter_speed_m_s") is not None), default=None)})
        out.append(table("flutter-map-summary", [("surface", "surface free", "text"), ("n_points", "points", "int"),
                                                 ("n_flutter", "flutter at the matched point", "int"),
                                                 ("min_margin", "min margin V_f/V − 1", "pct"),
                                                 ("min_flutter_speed_m_s", "lowest flutter speed (m/s)")],
                         summ, "Zero-stiffness flutter over the envelope"))
        for surf, mp in f["maps"].items():
            out.append(f"<h3>{html.escape(surf)} free</h3>")
            out.append(plots.add(P.envelope_map_plot(mp["envelope"], mp["points"], surf), f"map-{surf}"))
            rows = [{k: p.get(k) for k in ("mach", "altitude_ft", "flutters", "margin", "flutter_speed_m_s",
                                            "flutter_frequency_hz", "mode")} for p in mp["points"]]
            out.append("<details><summary>Map points</summary>" + table(
                f"flutter-map-{surf}", [("mach", "Mach"), ("altitude_ft", "altitude (ft)"),
                                        ("flutters", "flutters"), ("margin", "margin", "pct"),
                                        ("flutter_speed_m_s", "flutter speed (m/s)"),
                                        ("flutter_frequency_hz", "frequency (Hz)"), ("mode", "branch", "text")],
                rows) + "</details>")
            for w in mp.get("warnings") or []:
                out.append(_note(f"warning: {w}"))
        out.append("<h3>V-g and V-f at the critical points</h3>")
        for surf, c in d.doc["critical"].items():
            obj = d.objects.get("critical", {}).get(surf)
            if obj is None:
                continue
            fn, fz = c["flutter"]["nominal"], c["flutter"]["zero_hinge_stiffness"]
            out.append(_p(f"{surf} at Mach {c['mach']:g}, {c['altitude_ft']:g} ft (matched speed "
                          f"{fn['matched_speed_m_s']:.1f} m/s): flutter "
                          + ("none up to 2 × the matched speed" if fn["flutter_speed_m_s"] is None
                             else f"{fn['flutter_speed_m_s']:.1f} m/s") + " at nominal stiffness, "
                          + ("none" if fz["flutter_speed_m_s"] is None else f"{fz['flutter_speed_m_s']:.1f} m/s")
                          + f" with the {surf} free."))
            rows = [{"case": k, **{x: v.get(x) for x in ("matched_speed_m_s", "flutter_speed_m_s",
                                                          "flutter_frequency_hz", "margin", "flutters_at_matched_point")}}
                    for k, v in (("nominal", fn), (f"{surf} free", fz))]
            out.append(table(f"vg-{surf}", [("case", "case", "text"), ("matched_speed_m_s", "matched speed (m/s)"),
                                            ("flutter_speed_m_s", "flutter speed (m/s)"),
                                            ("flutter_frequency_hz", "frequency (Hz)"), ("margin", "margin", "pct"),
                                            ("flutters_at_matched_point", "flutters at the point")], rows))
            out.append(_vg(plots, f"vg-{surf}", obj["flutter"][0], obj["flutter"][1], obj["lco"].speed_m_s,
                           obj["lco"].model))
    else:
        out.append(_p("No flight envelope (an airspeed model): p-k V-g/V-f over airspeed at the model's density, at "
                      "nominal and at zero hinge stiffness (jobs.flutter). Freeplay LCO can exist where the system "
                      "flutters with the hinge free but not at nominal stiffness."))
        rows = []
        for k, v in (("nominal", f["nominal"]), ("zero hinge stiffness", f["zero_hinge_stiffness"])):
            rows.append({"case": k, **{x: v.get(x) for x in ("flutter_speed_m_s", "flutter_frequency_hz",
                                                             "statespace_flutter_speed_m_s", "density_kg_m3")}})
        out.append(table("flutter", [("case", "hinge stiffness", "text"), ("flutter_speed_m_s", "p-k flutter speed (m/s)"),
                                     ("flutter_frequency_hz", "frequency (Hz)"),
                                     ("statespace_flutter_speed_m_s", "RFA state space (m/s)"),
                                     ("density_kg_m3", "density (kg/m³)")], rows, "Flutter speeds"))
        cr = [{"case": k, **c} for k, v in (("nominal", f["nominal"]), ("zero hinge stiffness", f["zero_hinge_stiffness"]))
              for c in v.get("crossings") or []]
        out.append(table("flutter-crossings", [("case", "hinge stiffness", "text"), ("mode", "mode index", "int"),
                                               ("speed_m_s", "g = 0 at (m/s)"), ("frequency_hz", "frequency (Hz)"),
                                               ("onset", "onset")], cr, "Damping crossings"))
        nom, free = d.objects["flutter"]
        out.append(_vg(plots, "vg", nom, free, None))
        out.append(_note(f["note"]))
    return "".join(out)


def _section_limits(d: ReportData) -> str:
    lim = d.doc["limits"]
    out = []
    if lim.get("source") == "sweep results folder":
        out.append(_p(f"From the sweep results folder {d.settings.sweep} ({lim['n_points']} rows; its manifest is in "
                      "the provenance section): per surface the row with the smallest allowable freeplay."))
    else:
        where = (f"{lim['n_points']} matched points ({d.settings.limits_points}"
                 + (f", altitude step {d.settings.limits_altitude_step_ft:g} ft" if d.settings.limits_points == "grid"
                    else "") + ")" if d.aircraft else f"{lim['n_points']} airspeeds {lim.get('speeds_m_s')} m/s")
        out.append(_p(f"The allowable freeplay by the {lim['criterion_g']:g} g RMS pilot-seat criterion (the airfoil: "
                      f"its acceleration output), per surface alone and combined, over {where}; runs of "
                      f"{d.settings.duration_s:g} s at δ0 = {d.settings.freeplay_deg:g}° (the result scales with δ0); "
                      f"{lim.get('runs')} runs (jobs.limits)."))
    cols = [("surface", "surface", "text"), ("allowable_freeplay_deg", "allowable freeplay ±δ (deg)", "deg"),
            ("label", "critical point", "text"), ("mach", "Mach"), ("altitude_ft", "altitude (ft)"),
            ("speed_m_s", "speed (m/s)"), ("seat_accel_rms_g", "RMS acceleration at δ0 (g)"),
            ("frequency_hz", "LCO frequency (Hz)"), ("hinge_amplitude_deg", "hinge amplitude at δ0 (deg)")]
    rows = lim["surfaces"]
    if any("critical_above_cutoff" in r for r in rows):
        cols += [("critical_above_cutoff", "LCO above the modal cut-off"),
                 ("allowable_within_cutoff_deg", "allowable within the cut-off (deg)", "deg")]
    if lim.get("source") == "sweep results folder":
        cols += [("n_failed", "failed points", "int"), ("note", "note", "text")]
    if any("hinge_moment_ratio" in r for r in rows):
        cols += [("hinge_moment_ratio", "hinge moment / 10 % of limit"),
                 ("allowable_freeplay_hinge_moment_deg", "allowable by hinge moment (deg)", "deg")]
    out.append(table("limits", cols, rows, "Allowable freeplay per surface"))
    if any(r.get("critical_above_cutoff") for r in rows):
        out.append(_note(f"Flagged: a critical LCO above the model's modal cut-off ({rows[0].get('model_cutoff_hz')} "
                         "Hz) is outside what the structure is verified for; the limit within the cut-off is beside it."))
    comb = lim.get("combined")
    if comb:
        crow = []
        for meth, c in comb.items():
            for surf, fp in c["freeplay_deg"].items():
                crow.append({"method": meth, "surface": surf, "freeplay_deg": fp, "label": c["label"],
                             "mach": c["mach"], "altitude_ft": c["altitude_ft"], "speed_m_s": c["speed_m_s"],
                             "seat_accel_rms_g": c["seat_accel_rms_g"], "note": c.get("note")})
        out.append(table("limits-combined", [("method", "method", "text"), ("surface", "surface", "text"),
                                             ("freeplay_deg", "allowable freeplay ±δ (deg)", "deg"),
                                             ("label", "critical point", "text"), ("mach", "Mach"),
                                             ("altitude_ft", "altitude (ft)"), ("speed_m_s", "speed (m/s)"),
                                             ("seat_accel_rms_g", "RMS acceleration (g)"), ("note", "note", "text")],
                         crow, "Combined limits (all surfaces with freeplay at once)"))
    elif len(rows) == 1:
        out.append(_note("One surface: its limit alone is the combined limit."))
    pts = [{"surface": r["surface"], **p} for r in rows for p in r.get("points") or []]
    keys = [("surface", "surface", "text"), ("label", "point", "text"), ("speed_m_s", "speed (m/s)"),
            ("status", "status", "text"), ("seat_accel_rms_g", "RMS acceleration at δ0 (g)"),
            ("frequency_hz", "frequency (Hz)"), ("allowable_freeplay_deg", "allowable (deg)", "deg")]
    out.append("<details><summary>Every point</summary>" + table("limits-points", keys, pts) + "</details>")
    return "".join(out)


def _section_critical(d: ReportData, plots: _Plots) -> str:
    from bokeh.layouts import column, row
    out = [_p("At each surface's critical point, the run at its allowable freeplay (so the RMS acceleration should "
              "equal the criterion where the response is homogeneous in δ0), its phase portraits, and the "
              "describing function against time-domain runs at the same freeplay (jobs.lco, jobs.df).")]
    summary = []
    for surf, c in d.doc["critical"].items():
        if "run" not in c:
            summary.append({"surface": surf, "note": c.get("note")})
            continue
        r = c["run"]
        summary.append({"surface": surf, "freeplay_deg": c["freeplay_deg"], "mach": r.get("mach"),
                        "altitude_ft": r.get("altitude_ft"), "speed_m_s": r.get("speed_m_s"), "status": r["status"],
                        "hinge_amplitude_deg": r.get("hinge_amplitude_deg"), "hinge_rms_deg": r.get("hinge_rms_deg"),
                        "frequency_hz": r.get("frequency_hz"), "acceleration_rms_g": r.get("acceleration_rms_g"),
                        "df_stable_amplitude_deg": c["df_stable_amplitude_deg"],
                        "hinge_moment_ratio": r.get("hinge_moment_ratio"), "note": c["df"].get("note")})
    cols = [("surface", "surface", "text"), ("freeplay_deg", "freeplay ±δ0 (deg)", "deg"),
            ("mach", "Mach"), ("altitude_ft", "altitude (ft)"), ("speed_m_s", "speed (m/s)"),
            ("status", "time domain", "text"),
            ("hinge_amplitude_deg", "hinge amplitude (deg)"), ("hinge_rms_deg", "hinge RMS (deg)"),
            ("frequency_hz", "frequency (Hz)"), ("acceleration_rms_g", "RMS acceleration (g)"),
            ("df_stable_amplitude_deg", "describing function, stable (deg)")]
    if d.settings.hinge_moment_limit_nm is not None:
        cols.append(("hinge_moment_ratio", "hinge moment / 10 % of limit"))
    cols.append(("note", "note", "text"))
    out.append(table("critical", cols, summary, "The critical points"))
    for surf, c in d.doc["critical"].items():
        obj = d.objects.get("critical", {}).get(surf)
        if obj is None:
            continue
        lco = obj["lco"]
        out.append(f"<h3>{html.escape(surf)}</h3>")
        figs = _figures(lco.model)
        figs.set_run(lco)
        figs.set_df(obj["df"])
        figs.set_sweep(obj["sweep"])
        figs.set_flutter(obj["flutter"][0], None)
        out.append(plots.add(column(figs.hinge_fig, figs.acc_fig, sizing_mode="stretch_width"), f"time-{surf}"))
        out.append(plots.add(row(figs.hinge_phase_fig, figs.acc_phase_fig, sizing_mode="stretch_width"),
                             f"phase-{surf}"))
        out.append(plots.add(figs.df_fig, f"df-{surf}"))
        out.append(table(f"td-points-{surf}", [("mach", "Mach"), ("altitude_ft", "altitude (ft)"),
                                                ("speed_m_s", "speed (m/s)"), ("status", "status", "text"),
                                                ("hinge_amplitude_deg", "hinge amplitude (deg)"),
                                                ("frequency_hz", "frequency (Hz)"),
                                                ("acceleration_rms_g", "RMS acceleration (g)")],
                         c["time_domain_points"], f"Time-domain runs beside the describing function ({surf})"))
        for w in c["run"].get("warnings") or []:
            out.append(_note(f"warning: {w}"))
    return "".join(out)


def _section_validation(d: ReportData) -> str:
    v = d.doc["validation"]
    out = [_p(f"The validation rows that bear on this model (freeplay_app.validation): {v['n_run']} run here, "
              f"{v['n_passed']} passed, in {v['spent_s']:.1f} s (budget {v['budget_s']:g} s); the others are listed "
              "with why they were not run and the command that runs them.")]
    out.append(table("validation", [("name", "row", "text"), ("run", "run here"), ("value", "ours"),
                                    ("reference", "reference"), ("unit", "unit", "text"), ("error", "error"),
                                    ("tolerance", "tolerance"), ("passed", "result", "passfail"),
                                    ("time_s", "time (s)"), ("note", "note", "text"), ("source", "source", "text")],
                     v["rows"], "Validation rows"))
    return "".join(out)


def _grids(d: ReportData) -> list[dict]:
    out = []
    f = d.doc["flutter"]
    if f["kind"] == "airspeed":
        out.append({"grid": "flutter_speeds_m_s", "values": f["speeds_m_s"]})
    if d.doc["limits"].get("speeds_m_s") is not None:
        out.append({"grid": "limits_speeds_m_s", "values": d.doc["limits"]["speeds_m_s"]})
    for surf, c in d.doc["critical"].items():
        for k, v in (c.get("grids") or {}).items():
            out.append({"grid": f"{surf}.{k}", "values": v})
    return out


def _section_provenance(d: ReportData) -> str:
    pv = d.doc["provenance"]
    rows = [{"key": k, "value": v} for k, v in pv["settings"].items()]
    out = [table("provenance", [("key", "item", "text"), ("value", "value", "text")],
                 [{"key": "model", "value": pv["model"]}, {"key": "model_fingerprint", "value": pv["model_fingerprint"]},
                  {"key": "code_version", "value": pv["code_version"]}, {"key": "generated_utc", "value": pv["generated_utc"]},
                  {"key": "python", "value": pv["python"]}, {"key": "numpy", "value": pv["numpy"]},
                  {"key": "scipy", "value": pv["scipy"]}], "Code and model"),
           table("inputs", [("key", "setting", "text"), ("value", "value", "text")], rows, "Inputs of this report"),
           table("bounds", [("key", "bound", "text"), ("value", "value", "text")],
                 [{"key": k, "value": v} for k, v in pv["bounds"].items()], "Bounds on the work"),
           table("grids", [("grid", "grid", "text"), ("values", "values", "text")], _grids(d),
                 "The grids of the jobs (exact values)"),
           table("plan", [("job", "job", "text"), ("size", "runs / points", "int")], d.doc["plan"],
                 "The jobs (sized before they ran)"),
           table("timings", [("key", "job", "text"), ("value", "time (s)")],
                 [{"key": k, "value": v} for k, v in d.doc["timings_s"].items()], "Time per job"),
           "<h3>To regenerate this report</h3>",
           f'<pre id="command" data-command="{html.escape(pv["command"], quote=True)}">'
           f'pip install -e . &amp;&amp; {html.escape(pv["command"])}</pre>']
    if d.doc.get("sweep_manifest") is not None:
        out.append("<details><summary>Sweep manifest</summary><pre>"
                   + html.escape(json.dumps(jsonable(d.doc["sweep_manifest"]), indent=1)) + "</pre></details>")
    return "".join(out)


#: BokehJS bundles the report embeds (the plots use no LaTeX: no MathJax bundle, 1.8 MB less)
BOKEH_COMPONENTS = ("bokeh", "bokeh-gl", "bokeh-widgets", "bokeh-tables")


def inline_resources() -> str:
    """``<script>``/``<style>`` tags of BokehJS, inlined.

    Only the raw (inlined) bundles of :class:`bokeh.resources.Resources` ``mode="inline"``: its
    ``js_files`` also list the external ``__javascript__`` of every imported extension (once Panel is
    imported, Panel's ES-module shim as a path relative to the page, which a saved file cannot load);
    the plots are plain Bokeh models and need none of them.
    """
    from bokeh.resources import Resources
    r = Resources(mode="inline", components=list(BOKEH_COMPONENTS))
    return ("".join(f"<style>{c}</style>" for c in r.css_raw)
            + "".join(f'<script type="text/javascript">{j}</script>' for j in r.js_raw))


def render(d: ReportData) -> str:
    """The self-contained HTML of a computed report."""
    import holoviews as hv
    hv.renderer("bokeh").webgl = False        # canvas: crisp lines everywhere (as the app)
    plots = _Plots()
    s = d.settings
    parts = {"model": _section_model(d), "lco-existence": _section_existence(d, plots),
             "allowable-freeplay": _section_limits(d), "critical-points": _section_critical(d, plots),
             "validation": _section_validation(d), "provenance": _section_provenance(d)}
    title = f"Freeplay clearance report: {d.doc['provenance']['model']}"
    shown = {k: v for k, v in s.level().items()
             if d.aircraft or k not in ("map_altitude_step_ft", "limits_points", "limits_altitude_step_ft")}
    quick = ('<p class="quick" id="quick-note">Quick report: bounded work — '
             + html.escape(", ".join(f"{k} {v}" for k, v in shown.items()))
             + ". The numbers are what these settings give; a full report (without --quick) uses the finer "
               "envelope and longer runs.</p>") if s.quick else ""
    nav = "<nav>" + "".join(f'<a href="#{sid}">{html.escape(h)}</a>' for sid, h in SECTIONS) + "</nav>"
    body = "".join(f'<section id="{sid}" data-section="{sid}"><h2>{html.escape(h)}</h2>{parts[sid]}</section>'
                   for sid, h in SECTIONS)
    body, script = plots.embed(f"<h1>{html.escape(title)}</h1>{quick}{nav}{body}")
    head = (f'<meta charset="utf-8"><title>{html.escape(title)}</title><style>{CSS}</style>'
            + inline_resources() + script)
    return f"<!DOCTYPE html>\n<html lang=\"en\"><head>{head}</head><body>{body}</body></html>\n"


def build_report(settings: ReportSettings, progress=None, out: str = "report.html") -> tuple[str, ReportData]:
    """Compute and render a report: ``(html, data)``.

    ``progress(done, total, phase)``: see :func:`freeplay_app.report_sections.compute`.
    """
    data = compute(settings, progress, out)
    return render(data), data
