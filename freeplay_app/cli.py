"""The ``freeplay`` command line: flutter, envelope-map, lco, df, sweep, model, limits, report, validate (and import).

Human-readable output by default; ``--json`` prints one JSON document on
stdout for scripts.  Inputs are in the units engineers use at the interface
(degrees for freeplay, m/s for airspeed, feet for altitude).  This module
only turns flags into a :class:`freeplay_app.core.Case` and prints what the
study layer's jobs (:mod:`freeplay_app.core.jobs`) return; every rule (ranges,
surfaces, default disturbance, flight condition) lives there, shared with the
app.  Bad input exits with status 2 and a one-line message naming the flag.

Every command takes ``--model NAME`` (a registry model, :data:`models.MODELS`)
or ``--model FILE.npz`` (a model written by ``freeplay import``).  Aircraft
models: ``lco --surface NAME --mach M --altitude-ft H --freeplay-deg DEG``
runs at the matched point (checked against the envelope); ``--surface all
--freeplay-deg NAME=DEG[,NAME=DEG...]`` gives every surface its own freeplay.
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import json
import math
import os
import sys

import numpy as np

from .cli_import import register as register_import
from .core import jobs
from .core.case import Case, check_output_path
from .core.display import deg3, sig
from .core.jsonify import jsonable

__all__ = ["main", "build_parser", "ProgressBar", "FLAGS", "DEFAULT_SPEEDS"]

#: how the command line names each case field in messages
FLAGS = {"model": "--model", "surface": "--surface", "freeplay_deg": "--freeplay-deg", "speed_m_s": "--speed",
         "density_kg_m3": "--density", "mach": "--mach", "altitude_ft": "--altitude-ft",
         "duration_s": "--duration", "dt_s": "--dt", "formulation": "--method", "integrator": "--integrator",
         "gap_offset_deg": "--gap-offset-deg", "preload_nm": "--preload-nm",
         "hinge_moment_limit_nm": "--hinge-moment-limit-nm", "speeds": "--speeds", "surfaces": "--surfaces",
         "altitude_step_ft": "--altitude-step-ft", "at": "--at", "workers": "--workers",
         "hinge_stiffness_factor": "--hinge-stiffness-factor", "disturbance_amplitude": "--disturbance-amplitude",
         "disturbance_mode": "--mode", "n_modes": "--n-modes"}
#: the built-in speed lists of the airspeed commands [m/s] (registry models; a model file uses its range)
DEFAULT_SPEEDS = {"flutter": np.arange(1.0, 35.0, 0.25), "df": np.arange(1.0, 30.01, 0.5),
                  "sweep": np.arange(3.0, 23.01, 0.5)}


def _parsed(flag, cast, what):
    """argparse type: ``cast(text)``, or the one-line error "``flag`` must be ``what``, got ..." on a ValueError."""
    def conv(text):
        try:
            return cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} must be {what}, got {text!r}")
    return conv


def _number(flag):
    """argparse type: a number (finiteness and range are the study layer's rules, checked with the case)."""
    return _parsed(flag, float, "a number")


def _integer(flag):
    """argparse type: a whole number (ranges are the study layer's rules)."""
    return _parsed(flag, int, "a whole number")


def _one_or_list(text):
    v = [float(x) for x in text.split(",")]
    return v[0] if len(v) == 1 else v


def _numbers(flag):
    """argparse type: one number or a comma list of numbers (ranges are the study layer's rules)."""
    return _parsed(flag, _one_or_list, "a number or a comma list of numbers")


def _speeds(text):
    """'a:b:step' or 'v1,v2,...' → array [m/s], bounded before it is built."""
    from .core.rules import MAX_SPEEDS
    try:
        if ":" in text:
            a, b, s = (float(x) for x in text.split(":"))
            if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(s) and s > 0 and b > a):
                raise ValueError
            n = int((b - a) / s) + 1
            if n > MAX_SPEEDS:
                raise argparse.ArgumentTypeError(f"--speeds {text!r}: {n:,} speeds exceed the limit of "
                                                 f"{MAX_SPEEDS:,} per request; use a coarser step")
            return np.arange(a, b + 0.5 * s, s)
        v = np.array([float(x) for x in text.split(",")])
        if v.size > MAX_SPEEDS:
            raise argparse.ArgumentTypeError(f"--speeds: {v.size:,} speeds exceed the limit of {MAX_SPEEDS:,}")
        return v
    except ValueError:
        raise argparse.ArgumentTypeError(f"--speeds must be 'start:stop:step' (m/s) or a comma list, got {text!r}")


def _freeplay_arg(text):
    """``--freeplay-deg``: ``DEG`` or ``NAME=DEG[,NAME=DEG...]`` (surface or element names)."""
    def number(name, v):
        return _parsed(f"--freeplay-deg{name}", float, "a number of degrees")(v)
    if "=" not in text:
        return number("", text.strip())
    out = {}
    for part in text.split(","):
        name, sep, v = part.partition("=")
        name = name.strip()
        if not sep or not name:
            raise argparse.ArgumentTypeError(f"--freeplay-deg must be DEG or NAME=DEG[,NAME=DEG...], got {text!r}")
        out[name] = number(f" ({name})", v.strip())
    return out


def _print(doc, as_json, human):
    if as_json:
        json.dump(jsonable(doc), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        human(doc)


def _freeplay(args):
    """--freeplay-deg (repeatable) → the case's ``freeplay_deg``: one angle, or {name: deg}."""
    given = args.freeplay_deg
    if given is None or not isinstance(given, list):
        return given
    plain = [v for v in given if not isinstance(v, dict)]
    named = {}
    for v in given:
        if isinstance(v, dict):
            named.update(v)
    if len(plain) > 1:
        raise ValueError("--freeplay-deg: give one plain angle, or NAME=DEG pairs")
    if plain and named:
        raise ValueError("--freeplay-deg: give either one angle (for --surface) or NAME=DEG pairs, not both")
    return named or (plain[0] if plain else None)


def _case(args) -> Case:
    """The case of a command's flags (fields a command does not have keep their defaults)."""
    g = lambda name, default=None: getattr(args, name, default)  # noqa: E731
    kw = dict(model=args.model, element_kind=g("element_kind"), surface=g("surface"), freeplay_deg=_freeplay(args),
              speed_m_s=g("speed"), density_kg_m3=g("density"), mach=g("mach"), altitude_ft=g("altitude_ft"),
              disturbance=g("disturbance"), disturbance_amplitude=g("disturbance_amplitude"),
              disturbance_mode=g("mode", 0), formulation=g("method", "equivalent-stiffness"),
              integrator=g("integrator", "auto"), duration_s=g("duration", 5.0), dt_s=g("dt", 1e-3),
              gap_offset_deg=g("gap_offset_deg", 0.0), preload_nm=g("preload_nm", 0.0),
              hinge_moment_limit_nm=g("hinge_moment_limit_nm"), accept_rfa=bool(g("accept_rfa", False)))
    return Case(**kw)


def _speeds_of(args, command):
    """--speeds, else the command's built-in list (registry models) or None (a model file: its range)."""
    if args.speeds is not None:
        return args.speeds
    return DEFAULT_SPEEDS[command] if not str(args.model).lower().endswith(".npz") else None


# ---------------------------------------------------------------- commands
def cmd_flutter(args):
    if args.altitude_ft is not None:
        if args.mach is None:
            raise ValueError("--mach is required with --altitude-ft (matched point)")
        if args.density is not None:
            raise ValueError("--density cannot be combined with --altitude-ft (the density comes from the atmosphere)")
        r, doc = jobs.matched_flutter(args.model, args.mach, args.altitude_ft, args.surface,
                                      args.hinge_stiffness_factor, args.element_kind, FLAGS)

        def human(d):
            print(f"{d['model']} at Mach {d['mach']:g}, {args.altitude_ft:g} ft: V = {d['matched_speed_m_s']:.2f} "
                  f"m/s, rho = {d['density_kg_m3']:.4f} kg/m^3 (GAF Mach {d['gaf_mach']:g}); "
                  f"{d['surface']} hinge stiffness x{args.hinge_stiffness_factor:g}")
            if d["flutter_speed_m_s"] is None:
                print("  no flutter up to 2 x the matched speed")
            else:
                print(f"  flutter at {d['flutter_speed_m_s']:.2f} m/s, {d['flutter_frequency_hz'] or float('nan'):.3f} "
                      f"Hz ({(d['flutter_mechanism'] or {}).get('mode', '')}); margin {100 * d['margin']:+.1f} %")
            print("  matched speed is " + ("BEYOND" if d["beyond_flutter_speed"] else "below") + " the flutter speed")
            for w in d["warnings"]:
                print(f"  warning: {w}")
        return _print(doc, args.json, human)
    if args.density is None and args.speeds is None:
        # a model file imported from a deck: its own flight conditions (PKNL path, PK lists, flight_points)
        doc = jobs.deck_flutter(args.model, args.mach, args.surface, args.hinge_stiffness_factor, FLAGS)
        if doc is not None:
            return _print(doc, args.json, lambda d: _print_deck_flutter(d, args.hinge_stiffness_factor))
    st, doc = jobs.flutter(args.model, _speeds_of(args, "flutter"), args.density, args.mach, args.surface,
                           args.hinge_stiffness_factor, args.element_kind, FLAGS)

    def human(d):
        if d["flutter_speed_m_s"] is None:
            print(f"{d['model']}: no flutter in the speed range (hinge stiffness x{args.hinge_stiffness_factor:g})")
        else:
            print(f"{d['model']}: flutter at {d['flutter_speed_m_s']:.3f} m/s, {d['flutter_frequency_hz']:.3f} Hz "
                  f"(p-k; RFA state space " + ("no flutter" if d['statespace_flutter_speed_m_s'] is None
                                                   else f"{d['statespace_flutter_speed_m_s']:.3f} m/s") + "), "
                  f"hinge stiffness x{args.hinge_stiffness_factor:g}")
        for c in d["crossings"]:
            print(f"  mode {c['mode'] + 1}: g = 0 at {c['speed_m_s']:.3f} m/s, {c['frequency_hz']:.3f} Hz "
                  f"({'onset' if c['onset'] else 'restabilises'})")
    _print(doc, args.json, human)


def _print_deck_flutter(d, factor):
    what = {"deck": "the deck's FLUTTER cards", "deck K-method": "the deck's densities (K-method cards)",
            "study flight_points": "the study file's flight_points"}.get(d["flight_source"], d["flight_source"])
    if d["flutter_speed_m_s"] is None:
        print(f"{d['model']}: no flutter along {what} (hinge stiffness x{factor:g})")
    else:
        print(f"{d['model']}: flutter at {d['flutter_speed_m_s']:.3f} m/s, {d['flutter_frequency_hz']:.3f} Hz, "
              f"density {d['density_kg_m3']:.5g} kg/m^3, dynamic pressure {d['dynamic_pressure_pa']:.6g} Pa "
              f"(mode {d['flutter_mode'] + 1}, {d['flutter_path']}; p-k along {what}, g interpolated between "
              f"points as Nastran), hinge stiffness x{factor:g}")
    for r in d["paths"]:
        print(f"  {r['label']}: {r['n_points']} points at GAF Mach {r['mach']:g}"
              + ("" if r["crossings"] else ", no crossing")
              + ("" if not r["unstable_at_start"] else
                 f"; unstable at its first point: modes {[j + 1 for j in r['unstable_at_start']]}"))
        for c in r["crossings"]:
            print(f"    mode {c['mode'] + 1}: g = 0 at {c['speed_m_s']:.3f} m/s, {c['frequency_hz']:.4g} Hz, "
                  f"{c['density_kg_m3']:.5g} kg/m^3, {c['dynamic_pressure_pa']:.6g} Pa "
                  f"({'onset' if c['onset'] else 'restabilises'}"
                  + ("" if c["in_table"] else f"; k = {c['reduced_frequency']:.2g} below the GAF table, "
                                              "not taken as flutter") + ")")
    for n in d["notes"]:
        print(f"  note: {n}")


def cmd_envelope_map(args):
    doc = jobs.envelope_map(args.model, args.surface, args.hinge_stiffness_factor, args.altitude_step_ft,
                            args.element_kind, FLAGS)

    def human(d):
        print(f"{d['model']}: {d['surface']} hinge stiffness x{d['hinge_stiffness_factor']:g}; "
              f"X = flutters at the matched point, . = flutter-free (margin V_f/V - 1)")
        for p in d["points"]:
            mg = "> +100 %" if p["margin"] is None else f"{100 * p['margin']:+.1f} %"
            print(f"  M {p['mach']:.2f} {p['altitude_ft']:7.0f} ft  {'X' if p['flutters'] else '.'}  {mg:>9s}"
                  + (f"  {p['flutter_frequency_hz']:.2f} Hz {p['mode']}" if p["mode"] else ""))
        for w in d["warnings"]:
            print(f"  warning: {w}")
    _print(doc, args.json, human)


def _write_csv(path, st):
    r, m = st.result, st.model
    names = [o.name for o in m.outputs]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s"] + [f"hinge_{n}_rad" for n in r.element_names] + [f"{o.name}_{o.unit}" for o in m.outputs])
        cols = [r.t] + list(r.hinge) + [r.output(n) for n in names]
        for row in zip(*cols):
            w.writerow([f"{v:.10g}" for v in row])


def cmd_lco(args):
    if args.csv:
        check_output_path(args.csv, "--csv")
    if args.animation:
        from .animation_export import check_animation_args
        check_animation_args(args.animation, args.slow_motion, args.deflection_scale)
    run = jobs.lco(_case(args), FLAGS)
    doc = run.doc
    if args.csv:
        _write_csv(args.csv, run.study)
        doc["csv"] = args.csv
    if args.animation:
        from .animation_export import export_run
        doc["animation"] = export_run(run.study, args.animation, args.slow_motion, args.deflection_scale)

    def human(d):
        where = (f"Mach {d['mach']:g}, {d['altitude_ft']:g} ft ({d['speed_m_s']:.2f} m/s)" if "altitude_ft" in d
                 else f"{d['speed_m_s']:g} m/s")
        fps = ", ".join(f"{k} ±{deg3(v)}" for k, v in d["freeplay_deg"].items() if v > 0) or "none"
        print(f"{d['model']} at {where}, freeplay {fps} deg: {d['status']}"
              + (f" ({d['explanation']})" if "explanation" in d else "")
              + (f" ({d['reason']})" if d.get("reason") else ""))
        if d["status"].startswith("lco"):
            acc = ("" if d["acceleration_rms_g"] is None else f"; acceleration RMS {d['acceleration_rms_g']:.4f} g")
            allow = d["allowable_freeplay_deg"]
            allow = ("" if allow is None else f"; allowable freeplay (0.12 g) ±{sig(allow)} deg"
                     if not isinstance(allow, dict) else "; allowable (uniform, 0.12 g) " +
                     ", ".join(f"{k} ±{sig(v)}" for k, v in allow.items()) + " deg")
            print(f"  {d['element']} hinge amplitude {sig(d['hinge_amplitude_deg'])} deg, "
                  f"RMS {sig(d['hinge_rms_deg'])} deg, {d['frequency_hz']:.3f} Hz{acc}{allow}")
            if d.get("hinge_moment_ratio") is not None:
                print(f"  hinge moment {10 * d['hinge_moment_ratio']:.1f} % of the limit "
                      f"{d['hinge_moment_limit_nm']:g} N m; allowable (10 % criterion) "
                      f"±{sig(d['allowable_freeplay_hinge_moment_deg'])} deg")
        _print_rfa(d.get("rfa_check"))
        for w in d.get("warnings") or []:
            print(f"  warning: {w}")
        print(f"  {d['integrator']} integrator, {d['n_switches']} switches, run time {d['run_time_s'] * 1e3:.1f} ms")
        if d.get("animation"):
            an = d["animation"]
            print(f"  animation: {an['file']} ({an['frames']} frames, {an['start_s']:.3f}-{an['end_s']:.3f} s, "
                  f"slow motion ×{an['slow_motion']:g}"
                  + (f", deflection ×{an['deflection_scale']:g}" if "deflection_scale" in an else "") + ")")
    _print(doc, args.json, human)


def _print_rfa(block):
    """One line per Mach of a command's ``rfa_check`` block (the fit the time domain integrated)."""
    for b in (block or {}).get("machs", []):
        dv, df = b.get("d_speed"), b.get("d_frequency")
        worst = "" if dv is None else f", worst dV {dv:+.2%} df {df:+.2%}"
        print(f"  RFA at Mach {b['mach']:g}: {b['method']} fit, {b['aero_states']} aerodynamic states, fit error max "
              f"{b['max_fit_error']:.1%} -> gate " + ("passed" if b["passed"] else "FAILED (accepted: --accept-rfa)")
              + worst)


def cmd_df(args):
    matched = args.altitude_ft is not None
    curve, doc = jobs.df(args.model, args.freeplay_deg, None if matched else _speeds_of(args, "df"), args.density,
                         args.mach, args.surface, args.element_kind, args.altitude_ft, FLAGS)

    def human(d):
        print(f"{d['model']}: describing-function LCO amplitude, {d['element']} freeplay ±{sig(d['freeplay_deg'])} deg")
        for p in d["points"]:
            rho = p.get("density_kg_m3")
            print(f"  {p['speed_m_s']:8.3f} m/s" + (f"  rho {rho:.4f}" if rho is not None and matched else "")
                  + f"  FS*={p['stiffness_ratio']:.4f}  {p['amplitude_deg']:7.3f} deg  "
                  f"{p['frequency_hz']:6.3f} Hz  {'stable' if p['stable'] else 'unstable'}")
        if d.get("note"):
            print(f"  note: {d['note']}")
    _print(doc, args.json, human)


#: the flags of the speeds shorthand of ``freeplay sweep`` (not combined with a definition file)
_SWEEP_SHORTHAND = ("model", "element_kind", "density", "mach", "freeplay_deg", "speeds", "surface", "duration", "dt",
                    "disturbance", "disturbance_amplitude", "mode", "gap_offset_deg", "preload_nm",
                    "hinge_moment_limit_nm")
#: the rows of the speeds shorthand (its output before sweep definitions)
_SPEED_ROW = (("speed_m_s", "speed_m_s"), ("status", "lco_status"), ("period_multiplicity", "period_multiplicity"),
              ("hinge_amplitude_deg", "hinge_amplitude_deg"), ("hinge_rms_deg", "hinge_rms_deg"),
              ("frequency_hz", "frequency_hz"), ("acceleration_rms_g", "acceleration_rms_g"),
              ("diverged_at_s", "diverged_at_s"))


def _engine_kw(args) -> dict:
    serial = args.serial or (args.scheduler is None and args.workers is None and args.definition is None)
    if args.serial and (args.scheduler is not None or args.workers is not None):
        raise ValueError("--serial runs in this process: drop --scheduler / --workers")
    return {"scheduler": args.scheduler, "workers": args.workers, "serial": serial}


def _sweep_speeds(args):
    """``freeplay sweep --model ... --speeds ...``: a sweep definition of the case over the speeds (in this process
    unless --workers/--scheduler), printed as before definitions existed."""
    from .core.case import load, require_element, resolve, rfa_gate
    from .core.engine import run_sweep
    from .core.sweep import speeds_definition
    case = _case(args)
    m = load(case.model, case.element_kind)
    require_element(m, "a sweep")
    v = jobs.speeds_for(m, _speeds_of(args, "sweep"), FLAGS["speeds"])
    if v is None:
        raise ValueError(f"{FLAGS['speeds']} [m/s] are required")
    for s in v:                                              # every check before the first run
        rc = resolve(case.replace(speed_m_s=float(s)), FLAGS)
    gate = rfa_gate(rc.model, [rc.gaf_mach], case.accept_rfa, rc.density_kg_m3)   # and the RFA's (as jobs.sweep)
    if args.plot:
        raise ValueError("--plot maps a Mach x altitude sweep: give a sweep definition file")
    if len(set(float(s) for s in v)) < len(v):              # a repeated speed: the runs as given
        _, doc = jobs.sweep(case, v, FLAGS)
    else:
        bar = ProgressBar("points")
        try:
            run = run_sweep(speeds_definition(case, v), args.results, progress=bar, **_engine_kw(args))
        finally:
            bar.close()
        for r in run.rows:
            if r["status"] != "ok":
                raise ValueError(f"{FLAGS['speeds']} {r['speed_m_s']:g}: {r['error']}")
        doc = {"model": m.name, "freeplay_deg": case.freeplay_deg,
               "rows": [{k: r[c] for k, c in _SPEED_ROW} for r in run.rows], "rfa_check": gate}

    def human(d):
        for r in d["rows"]:
            print(f"{r['speed_m_s']:8.3f} m/s  {r['status']:16s}  RMS {r['hinge_rms_deg']:7.3f} deg  "
                  f"{r['frequency_hz']:7.3f} Hz")
        _print_rfa(d.get("rfa_check"))
    _print(doc, args.json, human)


def cmd_sweep(args):
    if args.definition is None:
        return _sweep_speeds(args)
    from pathlib import Path

    from .core import sweep as _sweep
    from .core.engine import run_sweep
    def differs(v, default):
        if isinstance(v, np.ndarray) or isinstance(default, np.ndarray):
            return not (isinstance(v, np.ndarray) and isinstance(default, np.ndarray) and np.array_equal(v, default))
        return v != default
    given = [f"--{k.replace('_', '-')}" for k in _SWEEP_SHORTHAND
             if differs(getattr(args, k), args.shorthand_defaults[k])]
    if given:
        raise ValueError(f"{', '.join(given)}: the definition file {args.definition} sets the model and the points; "
                         f"drop the flags or the file")
    defn = _sweep.load(args.definition)
    out = None
    if args.plot:
        out = check_output_path(args.plot, "--plot")
        if not all(p.get("mach") is not None and p.get("altitude_ft") is not None for p in _sweep.points(defn)):
            raise ValueError("--plot maps over Mach x altitude: every point needs mach and altitude_ft "
                             "([envelope], or grid/base mach and altitude_ft)")
        numeric = [o for o in defn.kept_outputs
                   if _sweep.OUTPUT_TYPES[o] in ("float64", "int64") and o not in _sweep.COMMON_OUTPUTS]
        if not numeric:
            raise ValueError(f"--plot: the definition keeps no numeric output to map "
                             f"(outputs {list(defn.kept_outputs)})")
        if args.plot_output is not None:
            if args.plot_output not in numeric:
                raise ValueError(f"--plot-output must be one of {numeric} (the definition's numeric outputs), "
                                 f"got {args.plot_output!r}")
    results = args.results or str(Path(args.definition).with_suffix(".results"))
    bar = ProgressBar("points")
    try:
        run = run_sweep(defn, results, progress=bar, **_engine_kw(args))
    finally:
        bar.close()
    if out is not None:
        from . import sweep_map
        from .core.case import load
        m = load(defn.model, defn.element_kind)
        names = sweep_map.map_outputs(run.rows)
        output = args.plot_output or (names[0] if names else numeric[0])
        flutter_for = (sweep_map.flutter_for_model(defn.model, defn.element_kind)
                       if m.meta.get("kind") == "aircraft" else None)
        html = sweep_map.map_html(run.rows, output, (m.meta.get("envelope") or {}).get("boundary"), flutter_for,
                                  title=f"{m.name}: {sweep_map.output_label(output)}")
        out.write_text(html, encoding="utf-8")
    doc = {"definition": str(args.definition), "model": defn.model, **run.summary(),
           "plot": None if out is None else str(out), "rows": run.rows}

    def human(d):
        print(f"{d['definition']}: {d['model']}, {d['total']} points: {d['computed']} computed, {d['skipped']} "
              f"already in the results, {d['failed']} failed ({d['time_s']:.1f} s, {d['workers']} worker(s), "
              f"{d['batch_size']} point(s) per task)")
        print(f"  results: {d['folder']}")
        bad = [r for r in d["rows"] if r["status"] != "ok"]
        for r in bad[:5]:
            print(f"  failed point {r['point_index']}: {r['error']}")
        if len(bad) > 5:
            print(f"  ... {len(bad) - 5} more failed points (column error of the results)")
        if d["lost"]:
            print(f"  {d['lost']} points lost with their workers: run the command again to compute them")
        if d["plot"]:
            print(f"  map: {d['plot']}")
    _print(doc, args.json, human)
    if run.lost:
        sys.exit(1)


class ProgressBar:
    """``progress(done, total)`` drawing a tqdm bar on stderr, only when stderr is a terminal (never on stdout:
    ``--json`` output stays clean); a ``phase`` attribute names the current phase."""

    def __init__(self, label: str = "runs", stream=None):
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.label, self.phase, self._bar = label, "", None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        from tqdm import tqdm
        if self._bar is None:
            import shutil
            wide = shutil.get_terminal_size((0, 0)).columns > 0           # a terminal without a size: 80
            self._bar = tqdm(total=total, unit=f" {self.label}", file=self.stream, dynamic_ncols=wide,
                             ncols=None if wide else 80, leave=True)
        if self._bar.total != total:
            self._bar.total = total
        if self._bar.desc != self.phase:
            self._bar.set_description_str(self.phase, refresh=False)
        self._bar.update(done - self._bar.n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


@contextlib.contextmanager
def _limits_engine(args):
    """The Dask executor of ``freeplay limits`` (--scheduler, or a LocalCluster of --workers; 1: this process)."""
    if args.scheduler is None and args.workers == 1:
        yield None
        return
    from .core.shared_models import cluster
    with cluster(scheduler=args.scheduler, workers=args.workers) as ex:      # started at the first run
        yield ex


def cmd_limits(args):
    surfaces = None if not args.surfaces else [x.strip() for x in args.surfaces.split(",")]
    bar = ProgressBar()
    try:
        with _limits_engine(args) as ex:
            doc = jobs.limits(_case(args), surfaces=surfaces, speeds=args.speeds, at=args.at, points=args.points,
                              altitude_step_ft=args.altitude_step_ft, combined=args.combined, workers=args.workers,
                              progress=bar, flags=FLAGS, executor=ex)
        if ex is not None:
            doc["engine"] = args.scheduler or "local-cluster"
    finally:
        bar.close()

    def human(d):
        print(f"{d['model']}: allowable freeplay by RMS seat acceleration <= 0.12 g over {d['n_points']} points "
              f"({d['time_s']:.1f} s, {d['workers']} workers)")
        for r in d["surfaces"]:
            a = r["allowable_freeplay_deg"]
            print(f"  {r['surface']:16s} " + ("no LCO at these points" if a is None else
                                               f"±{sig(a)} deg at {r['label']}"))
            if r.get("allowable_freeplay_hinge_moment_deg") is not None:
                print(f"  {'':16s} ±{sig(r['allowable_freeplay_hinge_moment_deg'])} deg by the 10 % limit-hinge-"
                      f"moment criterion ({r['hinge_moment_limit_nm']:g} N m)")
        for meth, c in (d.get("combined") or {}).items():
            if c:
                print(f"  combined ({meth}) at {c['label']}: "
                      + ", ".join(f"{k} ±{sig(v)} deg" for k, v in c["freeplay_deg"].items()))
        _print_rfa(d.get("rfa_check"))
    _print(doc, args.json, human)


def cmd_rfa_check(args):
    doc = jobs.rfa_check(args.model, args.mach, args.fit, args.element_kind, {**FLAGS, "fit": "--fit"})

    def human(d):
        print(f"{d['model']}: RFA state space vs p-k on the tabulated GAFs ({'passed' if d['passed'] else 'FAILED'})")
        for m in d["machs"]:
            worst = max((max(abs(c.get("d_speed") or 0), abs(c.get("d_frequency") or 0)) for c in m["cases"]),
                        default=0.0)
            print(f"  Mach {m['mach']:g}: {m['method']} ({m['aero_states']} aero states), fit error max "
                  f"{100 * m['max_error']:.1f} % rms {100 * m['rms_error']:.1f} %, worst case {100 * worst:.1f} % "
                  f"-> {'pass' if m['passed'] else 'FAIL'}")
            if m["failure"]:
                print(f"    {m['failure']}")
    _print(doc, args.json, human)
    if not doc["passed"] and args.strict:
        sys.exit(1)


def cmd_report(args):
    from .report import SECTIONS, build_report
    from .report_sections import ReportSettings
    check_output_path(args.out, "--out")
    if args.pdf:
        check_output_path(args.pdf, "--pdf")
    surfaces = None if not args.surfaces else tuple(x.strip() for x in args.surfaces.split(","))
    settings = ReportSettings(model=args.model, element_kind=args.element_kind, surfaces=surfaces, sweep=args.sweep,
                              quick=args.quick, freeplay_deg=args.freeplay_deg, duration_s=args.duration,
                              map_altitude_step_ft=args.map_altitude_step_ft,
                              limits_altitude_step_ft=args.altitude_step_ft, limits_points=args.points,
                              hinge_moment_limit_nm=args.hinge_moment_limit_nm, workers=args.workers)
    bar = ProgressBar("work")
    try:
        def progress(done, total, phase):
            bar.phase = phase
            bar(int(done), total)
        text, data = build_report(settings, progress, out=args.out)
    finally:
        bar.close()
    with open(args.out, "w", encoding="utf-8") as fh:
        fh.write(text)
    doc = {"out": args.out, "bytes": len(text.encode()), "quick": settings.quick,
           "sections": [sid for sid, _ in SECTIONS],
           "command": data.doc["provenance"]["command"], "timings_s": data.doc["timings_s"]}
    if args.pdf:
        from .report_pdf import print_pdf
        print_pdf(args.out, args.pdf)
        doc["pdf"] = args.pdf
    _print(doc, args.json, lambda d: print(f"wrote {d['out']} ({d['bytes'] / 1e6:.1f} MB"
                                           + (", quick" if d["quick"] else "") + ")"
                                           + (f" and {d['pdf']}" if d.get("pdf") else "")
                                           + f"; regenerate with: {d['command']}"))


def cmd_validate(args):
    from freeplay_app.validation import markdown, run_rows
    rows = run_rows(args.only)
    doc = {"rows": [r.as_dict() for r in rows]}
    _print(doc, args.json, lambda d: print(markdown(rows)))
    if args.strict and not all(r.passed for r in rows):
        sys.exit(1)


def cmd_model(args):
    from .core.jobs import model_summary
    doc = model_summary(args.model, n_modes=args.n_modes,
                        areas_mm2={"aileron": args.aileron_area_mm2, "elevator": args.elevator_area_mm2,
                                   "rudder": args.rudder_area_mm2}, cache=not args.no_cache, flags=FLAGS)

    def human(d):
        print(f"{d['model']}: {d['n_modes']} modes" + (f", mass {d['mass_kg']:.1f} kg" if "mass_kg" in d else "")
              + (f"; modes up to {d['cutoff_hz']:g} Hz:" if d.get("cutoff_hz") else ":"))
        for i, m in enumerate(d["modes"]):
            print(f"  {i + 1:3d} {m['frequency_hz']:8.2f} Hz  {m['description']}")
        if d.get("control_loop_stiffness_nm_per_rad"):
            print("control-loop stiffness [N m/rad]: surface, actuator, main back-up, cs back-up, total")
            for k, v in d["control_loop_stiffness_nm_per_rad"].items():
                print(f"  {k:14s} {v['actuator']:10.4g} {v['backup_main']:10.4g} {v['backup_cs']:10.4g} "
                      f"{v['total']:10.4g}")
        if d.get("fictitious_mass_check"):
            print("fictitious-mass check (elastic modes below the cut-off): max |frequency error| %, min MAC")
            for k, v in d["fictitious_mass_check"].items():
                print(f"  {k:14s} {v['max_frequency_error_pct']:.3f} %  {v['min_mac']:.4f}")
        for e in d.get("elements") or []:
            print(f"  element {e['name']} ({e['kind']}): {e['stiffness_nm_per_rad']:.4g} N m/rad, "
                  f"freeplay ±{sig(e['freeplay_deg'])} deg")
        rc = d.get("rfa_check")
        if rc:
            print("time-domain RFA per Mach (gated against p-k):" if rc.get("machs") else
                  f"time-domain RFA: {rc.get('note', 'not checked')}")
            _print_rfa(rc)
    _print(doc, args.json, human)


# ---------------------------------------------------------------- parser
def _model_arg(text: str) -> str:
    import models
    if text in models.MODELS or text.lower().endswith(".npz"):
        return text
    raise argparse.ArgumentTypeError(f"--model must be one of {sorted(models.MODELS)} or a model .npz file "
                                     f"(freeplay import --out), got {text!r}")


class _Parser(argparse.ArgumentParser):
    """argparse, with a bad flag reported as one line (exit 2) like every other input error."""

    def error(self, message):
        self.exit(2, f"freeplay: error: {self.prog}: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    import models
    p = _Parser(prog="freeplay", description="Control-surface freeplay LCO studies")
    sub = p.add_subparsers(dest="command", required=True)

    def model_opts(sp, default=models.DEFAULT_MODEL):
        sp.add_argument("--model", default=default, type=_model_arg,
                        help=f"one of {', '.join(sorted(models.MODELS))}, or a model .npz from 'freeplay import'")
        sp.add_argument("--element-kind", choices=["bush", "actuator"], default=None,
                        help="element kind of the model's family (e.g. the VLA: bush or actuator rod)")
        sp.add_argument("--json", action="store_true", help="print JSON")

    def air_opts(sp, freeplay=False, speeds=False):
        sp.add_argument("--density", type=_number("--density"), default=None, help="air density [kg/m^3]")
        sp.add_argument("--mach", type=_number("--mach"), default=None,
                        help="Mach number (of the GAF table; with --altitude-ft the flight Mach)")
        if freeplay:
            sp.add_argument("--freeplay-deg", type=_number("--freeplay-deg"), default=2.12,
                            help="freeplay, half gap [deg] (default 2.12)")
        if speeds:
            sp.add_argument("--speeds", type=_speeds, default=None,
                            help="'start:stop:step' or list [m/s] (default: the command's list; model files: "
                                 "their speed range)")

    def law_opts(sp):
        sp.add_argument("--gap-offset-deg", type=_number("--gap-offset-deg"), default=0.0,
                        help="centre of the free band [deg] (asymmetric freeplay, |offset| <= freeplay)")
        sp.add_argument("--preload-nm", type=_number("--preload-nm"), default=0.0,
                        help="constant hinge moment on the surface [N m]")
        sp.add_argument("--hinge-moment-limit-nm", type=_number("--hinge-moment-limit-nm"), default=None,
                        help="limit hinge moment [N m]: also the allowable freeplay by the 10 %% criterion")

    def run_opts(sp):
        sp.add_argument("--duration", type=_number("--duration"), default=5.0, help="simulated time [s]")
        sp.add_argument("--dt", type=_number("--dt"), default=1e-3, help="output step [s]")
        sp.add_argument("--disturbance", choices=["plunge", "modal", "hinge", "pulse"], default=None,
                        help="initial disturbance (default: the model's; airfoil 1 cm plunge, aircraft a hinge "
                             "rotation of the surface of 2 x its freeplay)")
        sp.add_argument("--disturbance-amplitude", type=_number("--disturbance-amplitude"), default=None,
                        help="m (plunge) / modal unit (modal) / deg (hinge, pulse)")
        sp.add_argument("--mode", type=_integer("--mode"), default=0, help="mode index for --disturbance modal")
        law_opts(sp)
        sp.add_argument("--accept-rfa", action="store_true",
                        help="run even where the time-domain RFA fails its check against p-k at the Mach used "
                             "(refused otherwise, exit 2; the result carries the failed check: rfa_check)")

    surface_help = "control surface (aircraft: aileron, aileron_left, aileron_right, elevator, rudder; all)"

    sp = sub.add_parser("flutter", help="p-k flutter (V-g, V-f)")
    model_opts(sp)
    air_opts(sp, speeds=True)
    sp.add_argument("--hinge-stiffness-factor", type=_number("--hinge-stiffness-factor"), default=1.0)
    sp.add_argument("--altitude-ft", type=_number("--altitude-ft"), default=None,
                    help="matched point at --mach and this altitude [ft] (envelope models; density from the "
                         "US 1976 atmosphere, speeds 0.25-2 x the matched speed, --speeds ignored)")
    sp.add_argument("--surface", default=None, help="apply --hinge-stiffness-factor to this surface only; "
                                                    + surface_help)
    sp.set_defaults(func=cmd_flutter)

    sp = sub.add_parser("envelope-map", help="flutter map of the flight envelope (aircraft models)")
    model_opts(sp, default="vla-bush")
    sp.add_argument("--surface", default="all", help=surface_help)
    sp.add_argument("--hinge-stiffness-factor", type=_number("--hinge-stiffness-factor"), default=0.0,
                    help="factor on the surface's hinge stiffness (default 0: free surface; 1 with --surface all: "
                         "the nominal aircraft)")
    sp.add_argument("--altitude-step-ft", type=_number("--altitude-step-ft"), default=2500.0,
                    help="altitude step of the grid [ft] (Mach 0.3-0.9 step 0.1)")
    sp.set_defaults(func=cmd_envelope_map)

    sp = sub.add_parser("lco", help="one time-domain freeplay run",
                        description="One time-domain freeplay run. Aircraft models: --surface NAME with "
                                    "--freeplay-deg DEG, or --surface all with --freeplay-deg NAME=DEG[,NAME=DEG...] "
                                    "(repeatable; surfaces left out get no freeplay), at the matched point "
                                    "--mach/--altitude-ft.")
    model_opts(sp)
    air_opts(sp)
    sp.add_argument("--speed", type=_number("--speed"), default=None,
                    help="airspeed [m/s] (aircraft: give --mach and --altitude-ft instead)")
    sp.add_argument("--altitude-ft", type=_number("--altitude-ft"), default=None,
                    help="matched point at --mach and this altitude [ft], inside the model's envelope")
    sp.add_argument("--surface", default=None, help="control surface with freeplay; " + surface_help)
    sp.add_argument("--freeplay-deg", type=_freeplay_arg, action="append", default=None,
                    help="freeplay, half gap [deg] > 0: DEG, or NAME=DEG[,NAME=DEG...] with --surface all "
                         "(default: the model's own, airfoil 2.12)")
    run_opts(sp)
    sp.add_argument("--method", choices=["equivalent-stiffness", "offset-moment"], default="equivalent-stiffness")
    sp.add_argument("--integrator", choices=["auto", "exact", "rk"], default="auto")
    sp.add_argument("--csv", help="write the time histories to this CSV file")
    sp.add_argument("--animation", help="write the motion (airfoil section / aircraft stick model) of the run's "
                                        "converged window to this GIF file (needs Pillow)")
    sp.add_argument("--slow-motion", type=_number("--slow-motion"), default=10.0,
                    help="with --animation: wall-clock seconds per simulated second (default 10)")
    sp.add_argument("--deflection-scale", type=_number("--deflection-scale"), default=None,
                    help="with --animation, aircraft: factor on the drawn deflections (default automatic)")
    sp.set_defaults(func=cmd_lco)

    sp = sub.add_parser("df", help="describing-function LCO amplitude vs speed (or over matched points)",
                        description="Describing-function LCO amplitude, all branches. Airspeed models: over "
                                    "--speeds at --density. Aircraft: --surface NAME at the matched points of "
                                    "--mach M[,M...] x --altitude-ft H[,H...] (a Mach sweep at one altitude, or "
                                    "one Mach at several altitudes).")
    model_opts(sp)
    sp.add_argument("--density", type=_number("--density"), default=None, help="air density [kg/m^3]")
    sp.add_argument("--mach", type=_numbers("--mach"), default=None,
                    help="GAF Mach (airspeed models), or flight Mach number(s) M[,M...] with --altitude-ft")
    sp.add_argument("--altitude-ft", type=_numbers("--altitude-ft"), default=None,
                    help="altitude(s) [ft] H[,H...] of the matched points (envelope models)")
    sp.add_argument("--freeplay-deg", type=_number("--freeplay-deg"), default=2.12,
                    help="freeplay, half gap [deg] (default 2.12)")
    sp.add_argument("--speeds", type=_speeds, default=None,
                    help="'start:stop:step' or list [m/s] (airspeed models; default: the command's list, "
                         "model files: their speed range)")
    sp.add_argument("--surface", default=None, help="the surface whose freeplay is studied; " + surface_help)
    sp.set_defaults(func=cmd_df)

    sp = sub.add_parser("sweep", help="a sweep definition (TOML) on dask, resumable; or time-domain runs over "
                                      "speeds (--model/--speeds shorthand)",
                        description="freeplay sweep SWEEP.toml runs a sweep definition (docs/sweeps.md) on a local "
                                    "dask cluster (or --scheduler), rows to a resumable results folder. Without a "
                                    "file: time-domain runs of one case over --speeds (the regime map).")
    sp.add_argument("definition", nargs="?", default=None, help="sweep definition TOML file (docs/sweeps.md)")
    model_opts(sp)
    air_opts(sp, freeplay=True, speeds=True)
    sp.add_argument("--surface", default=None, help="control surface with freeplay; " + surface_help)
    run_opts(sp)
    sp.add_argument("--results", default=None,
                    help="results folder (default: the definition's name with .results; resumed if it holds this "
                         "definition's rows)")
    sp.add_argument("--scheduler", default=None, help="dask scheduler address tcp://host:port (default: a local "
                                                      "cluster)")
    sp.add_argument("--workers", type=_integer("--workers"), default=None,
                    help="worker processes of the local cluster (default: CPU count)")
    sp.add_argument("--serial", action="store_true", help="run in this process (no dask)")
    sp.add_argument("--plot", default=None, metavar="MAP.html",
                    help="write a heat map of --plot-output over Mach x altitude with the zero-stiffness flutter "
                         "regions")
    sp.add_argument("--plot-output", default=None, help="output the map colours (default: the first numeric one)")
    sp.set_defaults(func=cmd_sweep, shorthand_defaults={k: sp.get_default(k) for k in _SWEEP_SHORTHAND})

    sp = sub.add_parser("model", help="modal summary of a model (the VLA stick model: modes, control loop, "
                                      "fictitious-mass check)")
    model_opts(sp, default="vla-actuator")
    sp.add_argument("--n-modes", type=_integer("--n-modes"), default=None,
                    help="fictitious-mass modes kept (VLA structure; default 40)")
    for cs in ("aileron", "elevator", "rudder"):
        sp.add_argument(f"--{cs}-area-mm2", type=_number(f"--{cs}-area-mm2"), default=None,
                        help=f"{cs} actuator rod area [mm^2] (default: models.vla.DEFAULT_ACTUATOR_AREAS_M2)")
    sp.add_argument("--no-cache", action="store_true", help="rebuild, ignoring the on-disk cache")
    sp.set_defaults(func=cmd_model)

    sp = sub.add_parser("limits", help="allowable freeplay per surface (and combined) over flight points")
    model_opts(sp)
    air_opts(sp)
    sp.add_argument("--speeds", type=_speeds, default=None,
                    help="airspeeds [m/s] at --density/--mach (default: the model's flight points)")
    run_opts(sp)
    sp.add_argument("--freeplay-deg", type=_number("--freeplay-deg"), default=1.0,
                    help="freeplay of the limit runs [deg] (the result scales with it; default 1)")
    sp.add_argument("--surfaces", default=None,
                    help="comma-separated surfaces (default: aircraft aileron,elevator,rudder; else every element)")
    sp.add_argument("--points", choices=["grid", "corners"], default="grid",
                    help="envelope models: matched points on a Mach x altitude grid inside the envelope (default) "
                         "or its corners")
    sp.add_argument("--altitude-step-ft", type=_number("--altitude-step-ft"), default=500.0,
                    help="altitude step of the grid [ft] (default 500: 68 points on the VLA, at its GAF Mach "
                         "numbers 0.3, 0.5, 0.7, 0.9)")
    sp.add_argument("--at", action="append", default=None, metavar="MACH,ALT_FT",
                    help="explicit matched point (repeatable), must be inside the envelope")
    sp.add_argument("--combined", action="store_true", help="also the combined limits (all surfaces at once)")
    sp.add_argument("--workers", type=_integer("--workers"), default=os.cpu_count() or 1,
                    help="worker processes of the local Dask cluster (default: CPU count; 1: in this process)")
    sp.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                    help="run on this Dask scheduler instead of a local cluster")
    sp.set_defaults(func=cmd_limits)

    sp = sub.add_parser("rfa-check", help="the RFA gate: state space against p-k per tabulated Mach",
                        description="The rational approximation of the GAFs that every time-domain result uses, "
                                    "checked against p-k on the tabulated GAFs (flutter speed and frequency of the "
                                    "nominal system and of every element at 0, 0.25, 0.5 x its stiffness, within "
                                    "2 %, and no instability p-k does not have). --fit auto: the fit with the fewest "
                                    "aerodynamic states that passes (the default; the time domain's). Cached: the aircraft costs "
                                    "10-600 s per Mach once, then nothing (solver.rfa_cache).")
    model_opts(sp)
    sp.add_argument("--mach", type=_numbers("--mach"), default=None, help="tabulated GAF Mach(s) (default: all)")
    sp.add_argument("--fit", choices=["roger", "auto"], default="auto",
                    help="auto (default): the fit the time domain integrates, the gated choice; roger: the former "
                         "default fit (4 geometric lags)")
    sp.add_argument("--strict", action="store_true", help="exit 1 if a Mach fails")
    sp.set_defaults(func=cmd_rfa_check)

    sp = sub.add_parser("report", help="the clearance report: one self-contained HTML file",
                        description="The clearance report of a model (one self-contained HTML file, opens offline): "
                                    "the model and its RFA gate, where LCO can exist (zero-stiffness flutter maps), "
                                    "the allowable freeplay per surface and combined, the critical points, the "
                                    "validation rows and the command that regenerates it. --quick bounds the work "
                                    "(coarser envelope, its corners, 2 s runs) and the report says so.")
    sp.add_argument("--model", default=models.DEFAULT_MODEL, type=_model_arg,
                    help=f"one of {', '.join(sorted(models.MODELS))}, or a model .npz from 'freeplay import'")
    sp.add_argument("--element-kind", choices=["bush", "actuator"], default=None,
                    help="element kind of the model's family (e.g. the VLA: bush or actuator rod)")
    sp.add_argument("--surfaces", default=None, help="comma-separated surfaces of the allowable-freeplay table "
                                                     "(default: aircraft aileron,elevator,rudder; else every element)")
    sp.add_argument("--sweep", default=None, metavar="RESULTS",
                    help="a sweep results folder: the allowable-freeplay section reads it instead of computing")
    sp.add_argument("--out", default="report.html", help="the HTML file to write (default report.html)")
    sp.add_argument("--pdf", default=None, help="also print the report to this PDF (headless Chromium)")
    sp.add_argument("--quick", action="store_true", help="bounded work: coarser envelope, its corners, 2 s runs")
    sp.add_argument("--freeplay-deg", type=_number("--freeplay-deg"), default=None,
                    help="freeplay of the limit runs [deg] (the result scales with it; default aircraft 0.5, "
                         "else the model's own)")
    sp.add_argument("--duration", type=_number("--duration"), default=None,
                    help="simulated time per run [s] (default 5, --quick 2)")
    sp.add_argument("--map-altitude-step-ft", type=_number("--map-altitude-step-ft"), default=None,
                    help="altitude step of the flutter maps [ft] (default 2500, --quick 5000)")
    sp.add_argument("--altitude-step-ft", type=_number("--altitude-step-ft"), default=None,
                    help="altitude step of the allowable-freeplay grid [ft] (default 2500)")
    sp.add_argument("--points", choices=["grid", "corners"], default=None,
                    help="envelope points of the allowable-freeplay table (default grid, --quick corners)")
    sp.add_argument("--hinge-moment-limit-nm", type=_number("--hinge-moment-limit-nm"), default=None,
                    help="limit hinge moment [N m]: also the allowable freeplay by the 10 %% criterion")
    sp.add_argument("--workers", type=_integer("--workers"), default=os.cpu_count() or 1,
                    help="local processes for the allowable-freeplay runs")
    sp.add_argument("--json", action="store_true", help="print a JSON summary (file, sections, command)")
    sp.set_defaults(func=cmd_report)

    sp = sub.add_parser("validate", help="validation rows against published references")
    sp.add_argument("--only", help="one row name")
    sp.add_argument("--json", action="store_true")
    sp.add_argument("--strict", action="store_true", help="exit 1 if a row fails")
    sp.set_defaults(func=cmd_validate)

    register_import(sub)          # freeplay import (Nastran), freeplay_app/cli_import.py
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except ValueError as exc:
        print(f"freeplay: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
