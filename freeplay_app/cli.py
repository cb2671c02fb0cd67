"""The ``freeplay`` command line: flutter, lco, df, sweep, model, validate.

Human-readable output by default; ``--json`` prints one JSON document on
stdout for scripts.  Inputs are in the units engineers use at the interface
(degrees for freeplay, m/s for airspeed) and converted to SI at once.  Bad
input exits with status 2 and a one-line message naming the parameter.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys

import numpy as np

__all__ = ["main", "build_parser"]


def _finite(name):
    def conv(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}")
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return v
    return conv


def _speeds(text):
    """'a:b:step' or 'v1,v2,...' → array [m/s]."""
    try:
        if ":" in text:
            a, b, s = (float(x) for x in text.split(":"))
            if not (s > 0 and b > a):
                raise ValueError
            return np.arange(a, b + 0.5 * s, s)
        return np.array([float(x) for x in text.split(",")])
    except ValueError:
        raise argparse.ArgumentTypeError(f"--speeds must be 'start:stop:step' (m/s) or a comma list, got {text!r}")


def _disturbance(args):
    from solver.timedomain import Disturbance
    kind = args.disturbance
    amp = args.disturbance_amplitude
    if kind == "plunge":
        return Disturbance("modal", 0.01 if amp is None else amp, mode=0)
    if kind == "modal":
        return Disturbance("modal", 0.01 if amp is None else amp, mode=args.mode)
    if kind == "hinge":
        return Disturbance("hinge", math.radians(5.73 if amp is None else amp))
    return Disturbance("pulse", math.radians(5.73 if amp is None else amp), duration_s=0.1)


def _mach(model, args):
    """--mach, else the model's default Mach, else None (the first tabulated)."""
    if args.mach is not None:
        return args.mach
    return model.meta.get("default_mach")


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(obj, (complex, np.complexfloating)):
        return {"re": _jsonable(float(obj.real)), "im": _jsonable(float(obj.imag))}
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _print(doc, as_json, human):
    if as_json:
        json.dump(_jsonable(doc), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        human(doc)


def _matched_flutter_cmd(args, m):
    """``flutter --altitude-ft``: the matched point (Mach, altitude) of an aircraft model."""
    from models.aero.flutter_map import matched_flutter
    from models.aero.vla_model import surface_factors
    from solver.atmosphere import ft_to_m
    if args.mach is None:
        raise ValueError("--mach is required with --altitude-ft (matched point)")
    if args.density is not None:
        raise ValueError("--density cannot be combined with --altitude-ft (the density comes from the atmosphere)")
    if m.gaf.mach.size < 2 and "envelope" not in m.meta:
        raise ValueError(f"--altitude-ft needs an aircraft model with an envelope (vla-bush, vla-actuator), "
                         f"got {m.name!r}")
    from solver.atmosphere import matched_point_ft
    matched_point_ft(args.mach, args.altitude_ft)        # altitude range check, in ft
    r = matched_flutter(m, args.mach, float(ft_to_m(args.altitude_ft)),
                        surface_factors(args.surface, args.hinge_stiffness_factor))
    doc = {"model": m.name, "surface": args.surface or "all", **r.summary()}

    def human(d):
        print(f"{m.name} at Mach {d['mach']:g}, {args.altitude_ft:g} ft: V = {d['matched_speed_m_s']:.2f} m/s, "
              f"rho = {d['density_kg_m3']:.4f} kg/m^3 (GAF Mach {d['gaf_mach']:g}); "
              f"{d['surface']} hinge stiffness x{args.hinge_stiffness_factor:g}")
        if d["flutter_speed_m_s"] is None:
            print("  no flutter up to 2 x the matched speed")
        else:
            print(f"  flutter at {d['flutter_speed_m_s']:.2f} m/s, {d['flutter_frequency_hz'] or float('nan'):.3f} Hz "
                  f"({(d['flutter_mechanism'] or {}).get('mode', '')}); margin {100 * d['margin']:+.1f} %")
        print("  matched speed is " + ("BEYOND" if d["beyond_flutter_speed"] else "below") + " the flutter speed")
        for w in d["warnings"]:
            print(f"  warning: {w}")
    _print(doc, args.json, human)


def cmd_envelope_map(args):
    import models
    from models.aero.flutter_map import envelope_map, envelope_points
    m = models.build(args.model)
    pts = envelope_points(altitude_step_ft=args.altitude_step_ft)
    doc = envelope_map(m, None if args.surface == "all" else args.surface, args.hinge_stiffness_factor, points=pts)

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


def cmd_flutter(args):
    import models
    from solver.study import flutter_analysis
    m = models.build(args.model)
    if args.altitude_ft is not None:
        return _matched_flutter_cmd(args, m)
    if args.surface is not None:
        from models.aero.vla_model import SURFACE_ELEMENTS, surface_factors
        names = {e.name for e in m.elements}
        if args.surface != "all" and not set(SURFACE_ELEMENTS.get(args.surface, ("?",))) <= names:
            raise ValueError(f"--surface {args.surface!r} is not a surface of {m.name} (elements {sorted(names)})")
        factor_arg = surface_factors(args.surface, args.hinge_stiffness_factor)
    else:
        factor_arg = args.hinge_stiffness_factor
    st = flutter_analysis(m, args.speeds, density_kg_m3=args.density, mach=_mach(m, args),
                          hinge_stiffness_factor=factor_arg)
    doc = st.summary()
    doc["model"] = m.name

    def human(d):
        if d["flutter_speed_m_s"] is None:
            print(f"{m.name}: no flutter in the speed range (hinge stiffness x{args.hinge_stiffness_factor:g})")
        else:
            print(f"{m.name}: flutter at {d['flutter_speed_m_s']:.3f} m/s, {d['flutter_frequency_hz']:.3f} Hz "
                  f"(p-k; RFA state space {d['statespace_flutter_speed_m_s']:.3f} m/s), "
                  f"hinge stiffness x{args.hinge_stiffness_factor:g}")
        for c in d["crossings"]:
            print(f"  mode {c['mode'] + 1}: g = 0 at {c['speed_m_s']:.3f} m/s, {c['frequency_hz']:.3f} Hz "
                  f"({'onset' if c['onset'] else 'restabilises'})")
    _print(doc, args.json, human)


def _lco_doc(st):
    doc = st.summary()
    return doc


def cmd_lco(args):
    import models
    from solver.study import run_lco
    m = models.build(args.model)
    st = run_lco(m, args.speed, density_kg_m3=args.density, mach=_mach(m, args),
                 freeplay_rad=math.radians(args.freeplay_deg),
                 disturbance=_disturbance(args), duration_s=args.duration, dt_s=args.dt,
                 formulation=args.method, integrator=args.integrator)
    doc = _lco_doc(st)
    if args.csv:
        r = st.result
        names = [o.name for o in m.outputs]
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t_s"] + [f"hinge_{n}_rad" for n in r.element_names] +
                       [f"{o.name}_{o.unit}" for o in m.outputs])
            cols = [r.t] + list(r.hinge) + [r.output(n) for n in names]
            for row in zip(*cols):
                w.writerow([f"{v:.10g}" for v in row])
        doc["csv"] = args.csv
    if st.metrics.status == "diverges":
        from solver.study import flutter_analysis
        fl = flutter_analysis(m, density_kg_m3=args.density, mach=_mach(m, args)).flutter
        doc["explanation"] = ("flutters at nominal stiffness" +
                              (f": flutter speed {fl.speed_m_s:.3f} m/s" if fl is not None else ""))

    def human(d):
        print(f"{d['model']} at {d['speed_m_s']:g} m/s, freeplay ±{d['freeplay_deg'][st.element]:.3f} deg: "
              f"{d['status']}" + (f" ({d['explanation']})" if "explanation" in d else ""))
        if d["status"].startswith("lco"):
            acc = ("" if d["acceleration_rms_g"] is None else f"; acceleration RMS {d['acceleration_rms_g']:.4f} g")
            allow = ("" if d["allowable_freeplay_deg"] is None
                     else f"; allowable freeplay (0.12 g) ±{d['allowable_freeplay_deg']:.3f} deg")
            print(f"  hinge amplitude {d['hinge_amplitude_deg']:.3f} deg, RMS {d['hinge_rms_deg']:.3f} deg, "
                  f"{d['frequency_hz']:.3f} Hz{acc}{allow}")
        print(f"  {d['integrator']} integrator, {d['n_switches']} switches, run time {d['run_time_s'] * 1e3:.1f} ms")
    _print(doc, args.json, human)


def cmd_df(args):
    import models
    from solver.study import describing_function_curve
    m = models.build(args.model)
    curve = describing_function_curve(m, args.speeds, density_kg_m3=args.density, mach=_mach(m, args),
                                      freeplay_rad=math.radians(args.freeplay_deg))
    doc = curve.summary()
    doc["model"] = m.name

    def human(d):
        print(f"{m.name}: describing-function LCO amplitude, freeplay ±{d['freeplay_deg']:.3f} deg")
        for p in d["points"]:
            print(f"  {p['speed_m_s']:8.3f} m/s  FS*={p['stiffness_ratio']:.4f}  {p['amplitude_deg']:7.3f} deg  "
                  f"{p['frequency_hz']:6.3f} Hz  {'stable' if p['stable'] else 'unstable'}")
    _print(doc, args.json, human)


def cmd_sweep(args):
    import models
    from solver.study import run_lco
    m = models.build(args.model)
    rows = []
    for v in args.speeds:
        st = run_lco(m, float(v), density_kg_m3=args.density, mach=_mach(m, args),
                     freeplay_rad=math.radians(args.freeplay_deg),
                     disturbance=_disturbance(args), duration_s=args.duration, dt_s=args.dt)
        d = st.summary()
        rows.append({k: d[k] for k in ("speed_m_s", "status", "period_multiplicity", "hinge_amplitude_deg",
                                       "hinge_rms_deg", "frequency_hz", "acceleration_rms_g", "diverged_at_s")})
    doc = {"model": m.name, "freeplay_deg": args.freeplay_deg, "rows": rows}

    def human(d):
        for r in d["rows"]:
            print(f"{r['speed_m_s']:8.3f} m/s  {r['status']:16s}  RMS {r['hinge_rms_deg']:7.3f} deg  "
                  f"{r['frequency_hz']:7.3f} Hz")
    _print(doc, args.json, human)


def _flight_points(model, args):
    """Points for limit sweeps: --speeds (at --density/--mach), else model.meta["flight_points"]."""
    from solver.limits import FlightPoint
    if args.speeds is not None:
        rho = args.density if args.density is not None else model.meta.get("density_kg_m3")
        if rho is None:
            raise ValueError("--density is required with --speeds for this model")
        return [FlightPoint(float(v), float(rho), _mach(model, args), f"{v:g} m/s") for v in args.speeds]
    pts = model.meta.get("flight_points")
    if not pts:
        raise ValueError("this model defines no flight points; give --speeds (m/s)")
    return [FlightPoint(p["speed_m_s"], p["density_kg_m3"], p.get("mach"), p.get("label", "")) for p in pts]


def cmd_limits(args):
    import models
    from solver.limits import combined_limit, surface_limit
    m = models.build(args.model)
    names = [e.name for e in m.elements] if not args.surfaces else args.surfaces.split(",")
    points = _flight_points(m, args)
    bar = None
    if sys.stderr.isatty() and not args.json:
        def bar(done, total):
            sys.stderr.write(f"\r  {done}/{total} runs")
            sys.stderr.flush()
    limits = {}
    rows = []
    for name in names:
        if name not in [e.name for e in m.elements]:
            raise ValueError(f"--surfaces: {name!r} is not a surface of {m.name}; "
                             f"available: {[e.name for e in m.elements]}")
        lim = surface_limit(m, name, points, freeplay_rad=math.radians(args.freeplay_deg),
                            disturbance=_disturbance(args), duration_s=args.duration, workers=args.workers,
                            progress=bar)
        limits[name] = lim
        s = lim.summary()
        c = s["critical_point"] or {}
        rows.append({"surface": name, "allowable_freeplay_deg": s["allowable_freeplay_deg"],
                     "mach": c.get("mach"), "speed_m_s": c.get("speed_m_s"), "density_kg_m3": c.get("density_kg_m3"),
                     "label": c.get("label"), "seat_accel_rms_g": s["seat_accel_rms_g"], "points": s["points"]})
    doc = {"model": m.name, "criterion_g": 0.12, "surfaces": rows}
    if args.combined:
        with_lco = {k: v for k, v in limits.items() if v.allowable_rad is not None}
        if len(with_lco) >= 1:
            tight = min(with_lco, key=lambda k: with_lco[k].allowable_rad)
            pt = with_lco[tight].critical.point
            doc["combined"] = {meth: combined_limit(m, {k: v.allowable_rad for k, v in with_lco.items()}, pt,
                                                    method=meth, disturbance=_disturbance(args),
                                                    duration_s=args.duration).summary()
                               for meth in ("fixed-tightest", "uniform")}
        else:
            doc["combined"] = None
    if bar:
        sys.stderr.write("\n")

    def human(d):
        print(f"{d['model']}: allowable freeplay by RMS acceleration <= 0.12 g")
        for r in d["surfaces"]:
            a = r["allowable_freeplay_deg"]
            print(f"  {r['surface']:16s} " + ("no LCO at these points" if a is None else
                                               f"±{a:.3f} deg at {r['label'] or r['speed_m_s']}"))
        for meth, c in (d.get("combined") or {}).items():
            print(f"  combined ({meth}): " + ", ".join(f"{k} ±{v:.3f} deg" for k, v in c["freeplay_deg"].items()))
    _print(doc, args.json, human)


def cmd_validate(args):
    from freeplay_app.validation import markdown, run_rows
    rows = run_rows(args.only)
    doc = {"rows": [r.as_dict() for r in rows]}
    _print(doc, args.json, lambda d: print(markdown(rows)))
    if args.strict and not all(r.passed for r in rows):
        sys.exit(1)


def cmd_model(args):
    from models.vla import build_structure
    variant = args.model.split("-", 1)[1]
    areas = {k: v * 1e-6 for k, v in (("aileron", args.aileron_area_mm2), ("elevator", args.elevator_area_mm2),
                                       ("rudder", args.rudder_area_mm2)) if v is not None}
    s = build_structure(variant, n_modes=args.n_modes, actuator_areas=areas or None, cache=not args.no_cache)
    doc = {"model": args.model, **s.summary()}

    def human(d):
        print(f"{d['model']}: {d['n_modes']} fictitious-mass modes, mass {d['mass_kg']:.1f} kg; "
              f"modes up to {d['cutoff_hz']:g} Hz:")
        for i, m in enumerate(d["modes"]):
            print(f"  {i + 1:3d} {m['frequency_hz']:8.2f} Hz  {m['description']}")
        print("control-loop stiffness [N m/rad]: surface, actuator, main back-up, cs back-up, total")
        for k, v in d["control_loop_stiffness_nm_per_rad"].items():
            print(f"  {k:14s} {v['actuator']:10.4g} {v['backup_main']:10.4g} {v['backup_cs']:10.4g} {v['total']:10.4g}")
        print("fictitious-mass check (elastic modes below the cut-off): max |frequency error| %, min MAC")
        for k, v in d["fictitious_mass_check"].items():
            print(f"  {k:14s} {v['max_frequency_error_pct']:.3f} %  {v['min_mac']:.4f}")
    _print(doc, args.json, human)


def build_parser() -> argparse.ArgumentParser:
    import models
    p = argparse.ArgumentParser(prog="freeplay", description="Control-surface freeplay LCO studies")
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp, speed=False, freeplay=False, speeds=None):
        sp.add_argument("--model", default=models.DEFAULT_MODEL, choices=sorted(models.MODELS))
        sp.add_argument("--density", type=_finite("--density"), default=None, help="air density [kg/m^3]")
        sp.add_argument("--mach", type=_finite("--mach"), default=None,
                        help="Mach number of the GAF table to use (default: the model's default or first)")
        if speed:
            sp.add_argument("--speed", type=_finite("--speed"), required=True, help="airspeed [m/s]")
        if freeplay:
            sp.add_argument("--freeplay-deg", type=_finite("--freeplay-deg"), default=2.12,
                            help="freeplay, half gap [deg] (default 2.12)")
        if speeds is not None:
            sp.add_argument("--speeds", type=_speeds, default=speeds, help="'start:stop:step' or list [m/s]")
        sp.add_argument("--json", action="store_true", help="print JSON")

    def run_opts(sp):
        sp.add_argument("--duration", type=_finite("--duration"), default=5.0, help="simulated time [s]")
        sp.add_argument("--dt", type=_finite("--dt"), default=1e-3, help="output step [s]")
        sp.add_argument("--disturbance", choices=["plunge", "modal", "hinge", "pulse"], default="plunge",
                        help="initial disturbance (default: 1 cm plunge, reaches the LCO at 6.453-17.447 m/s)")
        sp.add_argument("--disturbance-amplitude", type=_finite("--disturbance-amplitude"), default=None,
                        help="m (plunge) / modal unit (modal) / deg (hinge, pulse)")
        sp.add_argument("--mode", type=int, default=0, help="mode index for --disturbance modal")

    sp = sub.add_parser("flutter", help="p-k flutter (V-g, V-f)")
    common(sp, speeds=np.arange(1.0, 35.0, 0.25))
    sp.add_argument("--hinge-stiffness-factor", type=_finite("--hinge-stiffness-factor"), default=1.0)
    sp.add_argument("--altitude-ft", type=_finite("--altitude-ft"), default=None,
                    help="matched point at --mach and this altitude [ft] (aircraft models; density from the "
                         "US 1976 atmosphere, speeds 0.25-2 x the matched speed, --speeds ignored)")
    sp.add_argument("--surface", default=None,
                    choices=["all", "aileron", "aileron_left", "aileron_right", "elevator", "rudder"],
                    help="apply --hinge-stiffness-factor to this control surface only (aircraft models)")
    sp.set_defaults(func=cmd_flutter)

    sp = sub.add_parser("envelope-map", help="flutter map of the flight envelope (aircraft models)")
    sp.add_argument("--model", default="vla-bush", choices=["vla-bush", "vla-actuator"])
    sp.add_argument("--surface", default="all", choices=["all", "aileron", "aileron_left", "aileron_right",
                                                         "elevator", "rudder"])
    sp.add_argument("--hinge-stiffness-factor", type=_finite("--hinge-stiffness-factor"), default=0.0,
                    help="factor on the surface's hinge stiffness (default 0: free surface; 1 with --surface all: "
                         "the nominal aircraft)")
    sp.add_argument("--altitude-step-ft", type=_finite("--altitude-step-ft"), default=2500.0,
                    help="altitude step of the grid [ft] (Mach 0.3-0.9 step 0.1)")
    sp.add_argument("--json", action="store_true", help="print JSON")
    sp.set_defaults(func=cmd_envelope_map)

    sp = sub.add_parser("lco", help="one time-domain freeplay run")
    common(sp, speed=True, freeplay=True)
    run_opts(sp)
    sp.add_argument("--method", choices=["equivalent-stiffness", "offset-moment"], default="equivalent-stiffness")
    sp.add_argument("--integrator", choices=["auto", "exact", "rk"], default="auto")
    sp.add_argument("--csv", help="write the time histories to this CSV file")
    sp.set_defaults(func=cmd_lco)

    sp = sub.add_parser("df", help="describing-function LCO amplitude vs speed")
    common(sp, freeplay=True, speeds=np.arange(1.0, 30.01, 0.5))
    sp.set_defaults(func=cmd_df)

    sp = sub.add_parser("sweep", help="time-domain runs over speeds (regime map)")
    common(sp, freeplay=True, speeds=np.arange(3.0, 23.01, 0.5))
    run_opts(sp)
    sp.set_defaults(func=cmd_sweep)

    sp = sub.add_parser("model", help="modal summary of a structural model (VLA stick model)")
    sp.add_argument("--model", choices=["vla-actuator", "vla-bush"], default="vla-actuator")
    sp.add_argument("--n-modes", type=int, default=40, help="fictitious-mass modes kept (default 40)")
    for cs in ("aileron", "elevator", "rudder"):
        sp.add_argument(f"--{cs}-area-mm2", type=_finite(f"--{cs}-area-mm2"), default=None,
                        help=f"{cs} actuator rod area [mm^2] (default: models.vla.DEFAULT_ACTUATOR_AREAS_M2)")
    sp.add_argument("--no-cache", action="store_true", help="rebuild, ignoring the on-disk cache")
    sp.add_argument("--json", action="store_true", help="print JSON")
    sp.set_defaults(func=cmd_model)

    sp = sub.add_parser("limits", help="allowable freeplay per surface (and combined) over flight points")
    common(sp)
    sp.add_argument("--speeds", type=_speeds, default=None,
                    help="airspeeds [m/s] at --density/--mach (default: the model's flight points)")
    run_opts(sp)
    sp.add_argument("--freeplay-deg", type=_finite("--freeplay-deg"), default=1.0,
                    help="freeplay of the limit runs [deg] (the result scales with it; default 1)")
    sp.add_argument("--surfaces", default=None, help="comma-separated surfaces (default: all)")
    sp.add_argument("--combined", action="store_true", help="also the combined limits (all surfaces at once)")
    sp.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="local processes for the runs")
    sp.set_defaults(func=cmd_limits)

    sp = sub.add_parser("validate", help="validation rows against published references")
    sp.add_argument("--only", help="one row name")
    sp.add_argument("--json", action="store_true")
    sp.add_argument("--strict", action="store_true", help="exit 1 if a row fails")
    sp.set_defaults(func=cmd_validate)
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
