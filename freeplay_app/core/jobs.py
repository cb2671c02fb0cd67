"""The jobs of a study, each with its JSON-ready summary: the one place the front ends call the solver from.

=====================  ======================================================
:func:`lco`            one time-domain run of a case (+ allowable freeplay by
                       the 0.12 g and, where given, the hinge-moment criterion)
:func:`flutter`        p-k V-g/V-f at one density (or the matched point)
:func:`df`             describing-function LCO amplitude over speeds
:func:`sweep`          time-domain runs over speeds
:func:`envelope_map`   zero-stiffness flutter map of an aircraft's envelope
:func:`limits`         allowable freeplay per surface (and combined) over flight points
=====================  ======================================================

Each takes a :class:`~freeplay_app.core.case.Case` (plus the job's own
settings) and returns the solver's result object and a ``dict`` summary
(SI plus labelled degrees/feet/g) that the CLI prints, the app shows and the
validation rows read.  Nothing here imports a UI library.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Callable, Mapping

import numpy as np

from solver.describing_function import amplitude_from_stiffness_ratio
from solver.study import DfCurve, FlutterStudy, LcoStudy, describing_function_curve, flutter_analysis, run_lco

from . import envelope as env
from .case import (SURFACE_ALL, Case, ResolvedCase, check_run_settings, disturbance_of, load, require_element,
                   resolve, rfa_block, rfa_gate, rfa_kwargs, surface_elements, surface_groups, table_surfaces)
from .rules import MAX_GRID_POINTS, MAX_MAP_POINTS, MAX_SPEEDS, check, check_count

__all__ = ["LcoJob", "lco", "lco_summary", "hinge_stiffness_factors", "flutter", "matched_flutter", "df",
           "sweep", "speeds_for", "envelope_map", "envelope_grid_points", "at_points", "flight_points", "limits",
           "limits_table", "point_fields", "allowable_outputs", "seat_output", "model_summary", "deck_flutter", "envelope_map_points",
           "aircraft_sweep_machs", "sweep_speeds", "scale_df_curve", "MatchedFlutterStudy", "rfa_check",
           "model_rfa_check"]


# ---------------------------------------------------------------- helpers
def seat_output(model) -> bool:
    """True if the model's acceleration criterion is a pilot-seat output."""
    acc = model.meta.get("acceleration_outputs") or []
    return bool(acc) and all(str(a).startswith("seat") for a in acc)


def hinge_stiffness_factors(model, surface: str | None, factor: float, flag: str = "surface",
                            factor_flag: str = "hinge stiffness factor") -> float | dict:
    """``hinge_stiffness_factor`` of the solver: ``factor`` on ``surface``'s elements, the others nominal
    (``None``/``"all"``: every element)."""
    factor = check("hinge_stiffness_factor", factor, factor_flag)
    if surface is None or surface == SURFACE_ALL:
        return float(factor)
    return {e: float(factor) for e in surface_elements(model, surface, flag, allow_all=False)}


def speeds_for(model, speeds, flag: str = "speeds", n: int = 60) -> np.ndarray | None:
    """Speeds [m/s] of a sweep: as given (checked, bounded), or ``None`` for the job's default.

    A model file's default is ``n`` speeds over its speed range.
    """
    if speeds is None:
        if model.meta.get("source") == "nastran-import":
            lo, hi = env.speed_range(model)
            return np.linspace(max(lo, 0.02 * hi), hi, n)
        return None
    v = np.atleast_1d(np.asarray(speeds, float))
    check_count(v.size, MAX_SPEEDS, "speeds", flag)
    if v.size == 0:
        raise ValueError(f"{flag}: no speed given")
    for x in v:
        check("speed_m_s", x, flag)
    return v


# ---------------------------------------------------------------- one run
@dataclass
class LcoJob:
    """A time-domain run of a case: the resolved case, the solver's study and the summary."""

    resolved: ResolvedCase
    study: LcoStudy
    doc: dict


def lco_summary(st: LcoStudy, rc: ResolvedCase) -> dict:
    """The run summary plus the case fields (matched point, seat acceleration, per-element amplitudes,
    hinge-moment criterion)."""
    from solver.limits import hinge_moment_allowable
    doc = st.summary()
    if st.rfa_check is not None:       # the gate of the fit the run integrated (one Mach)
        b = rfa_block(st.rfa_check)
        doc["rfa_check"] = {"passed": b["passed"], "accepted": b["accepted"], "machs": [b]}
    doc.update(rc.point)
    if rc.surface is not None:
        doc["surface"] = rc.surface
    doc["gap_offset_deg"] = rc.case.gap_offset_deg
    doc["preload_nm"] = rc.case.preload_nm
    if seat_output(st.model):
        doc["seat_accel_rms_g"] = st.metrics.acceleration_rms_g
    r = st.result
    w = r.t >= st.metrics.window_start_s
    doc["elements"] = {n: {"freeplay_deg": float(np.rad2deg(st.freeplay_rad[n])),
                           "hinge_amplitude_deg": float(np.rad2deg(np.abs(r.hinge[i][w]).max(initial=0.0)))}
                       for i, n in enumerate(r.element_names)}
    if rc.surface == SURFACE_ALL and st.metrics.is_lco and st.metrics.acceleration_rms_g:
        s = st.acceleration_limit_g / st.metrics.acceleration_rms_g
        doc["allowable_scale"] = s
        doc["allowable_freeplay_deg"] = {n: float(np.rad2deg(v * s)) for n, v in st.freeplay_rad.items() if v > 0}
    lim = rc.case.hinge_moment_limit_nm
    if lim is not None:
        ratio, allow = hinge_moment_allowable(st, lim) if st.metrics.is_lco else (None, None)
        doc["hinge_moment_limit_nm"] = lim
        doc["hinge_moment_ratio"] = ratio          # LCO hinge moment / (10 % of the limit); <= 1 meets it
        doc["allowable_freeplay_hinge_moment_deg"] = None if allow is None else math.degrees(allow)
    return doc


def lco(case: Case, flags: Mapping | None = None) -> LcoJob:
    """One time-domain run of ``case`` (ValueError naming the parameter for bad input).

    A run that diverges gets an ``explanation``: the flutter speed at nominal
    stiffness when the linear system flutters.
    """
    rc = resolve(case, flags)
    st = run_lco(rc.model, rc.speed_m_s, **rc.run_kwargs())
    doc = lco_summary(st, rc)
    if st.metrics.status == "diverges":
        fl = flutter_analysis(rc.model, density_kg_m3=rc.density_kg_m3, mach=rc.gaf_mach).flutter
        doc["explanation"] = ("flutters at nominal stiffness" +
                              (f": flutter speed {fl.speed_m_s:.3f} m/s" if fl is not None else ""))
    return LcoJob(rc, st, doc)


# ---------------------------------------------------------------- flutter
def flutter(model_ref: str, speeds=None, density_kg_m3: float | None = None, mach: float | None = None,
            surface: str | None = None, hinge_stiffness_factor: float = 1.0, element_kind: str | None = None,
            flags: Mapping | None = None):
    """p-k flutter at one density: ``(FlutterStudy, summary)``."""
    f = dict(flags or {})
    m = load(model_ref, element_kind)
    factor = (hinge_stiffness_factors(m, surface, hinge_stiffness_factor, f.get("surface", "surface"),
                                      f.get("hinge_stiffness_factor", "hinge stiffness factor"))
              if surface is not None else check("hinge_stiffness_factor", hinge_stiffness_factor,
                                                f.get("hinge_stiffness_factor", "hinge stiffness factor")))
    if density_kg_m3 is not None:
        density_kg_m3 = check("density_kg_m3", density_kg_m3, f.get("density_kg_m3", "density"))
    if mach is None:
        mach = m.meta.get("default_mach")
    st = flutter_analysis(m, speeds_for(m, speeds, f.get("speeds", "speeds")), density_kg_m3=density_kg_m3,
                          mach=mach, hinge_stiffness_factor=factor)
    doc = st.summary()
    doc["model"] = m.name
    return st, doc


def deck_flutter(model_ref: str, mach: float | None = None, surface: str | None = None,
                 hinge_stiffness_factor: float = 1.0, flags: Mapping | None = None):
    """p-k along an imported deck's own flight conditions (PKNL path, PK lists, study ``flight_points``).

    Each path of :func:`models.nastran.flight.flutter_paths` runs through
    :func:`solver.study.flutter_path_analysis` (g interpolated between the two path points that bracket
    g = 0, as Nastran's FLUTTER SUMMARY); the flutter point is the lowest-speed one over the paths, with its
    density and dynamic pressure.  Returns the summary, or ``None`` when the model carries no flight
    conditions (then the fixed-density :func:`flutter` applies).
    """
    from models.nastran.flight import flutter_paths
    from solver.study import flutter_path_analysis
    f = dict(flags or {})
    m = load(model_ref)
    if m.meta.get("source") != "nastran-import":
        return None
    paths, source, notes = flutter_paths(m.meta, m.gaf.mach, mach)
    if not paths:
        return None
    factor = (hinge_stiffness_factors(m, surface, hinge_stiffness_factor, f.get("surface", "surface"),
                                      f.get("hinge_stiffness_factor", "hinge stiffness factor"))
              if surface is not None else check("hinge_stiffness_factor", hinge_stiffness_factor,
                                                f.get("hinge_stiffness_factor", "hinge stiffness factor")))
    runs, notes = [], list(notes)
    for p in paths:
        if len(p["speeds_m_s"]) < 2:
            notes.append(f"{p['label']}: a single point, no crossing can be bracketed; not run")
            continue
        check_count(len(p["speeds_m_s"]), MAX_SPEEDS, "path points", p["label"])
        r = flutter_path_analysis(m, p["densities_kg_m3"], p["speeds_m_s"], mach=p["mach"],
                                  hinge_stiffness_factor=factor)
        runs.append({"label": p["label"], "flutter_card": p["flutter_card"], "method": p["method"], **r.summary()})
    hits = [r for r in runs if r["flutter_speed_m_s"] is not None]
    best = min(hits, key=lambda r: r["flutter_speed_m_s"]) if hits else None
    keys = ("flutter_speed_m_s", "flutter_frequency_hz", "density_kg_m3", "dynamic_pressure_pa", "flutter_mode",
            "mach")
    return {"model": m.name, "flight_source": source, "method": "p-k along the flight conditions",
            **{k: (None if best is None else best[k]) for k in keys},
            "flutter_path": None if best is None else best["label"],
            "crossings": [dict(c, path=r["label"]) for r in runs for c in r["crossings"]],
            "hinge_stiffness_factor": hinge_stiffness_factor, "paths": runs, "notes": notes}


def matched_flutter(model_ref: str, mach: float, altitude_ft: float, surface: str | None = None,
                    hinge_stiffness_factor: float = 1.0, element_kind: str | None = None,
                    flags: Mapping | None = None):
    """p-k flutter at the matched point (Mach, altitude [ft]) of an envelope model: ``(result, summary)``."""
    from solver.flutter import matched_flutter as _matched
    from solver.atmosphere import ft_to_m
    f = dict(flags or {})
    m = load(model_ref, element_kind)
    if not env.has_envelope(m):
        raise ValueError(f"{f.get('altitude_ft', 'altitude')} needs a model with a flight envelope, got {m.name!r}")
    mach = check("mach", mach, f.get("mach", "Mach"))
    altitude_ft = check("altitude_ft", altitude_ft, f.get("altitude_ft", "altitude"))
    try:                                       # the same envelope as a time-domain run at that point
        env.flight_condition(m, mach=mach, altitude_ft=altitude_ft)
    except ValueError as exc:
        raise ValueError(f"{f.get('mach', 'Mach')}/{f.get('altitude_ft', 'altitude')}: {exc}") from None
    r = _matched(m, mach, float(ft_to_m(altitude_ft)),
                 hinge_stiffness_factors(m, surface, hinge_stiffness_factor, f.get("surface", "surface"),
                                      f.get("hinge_stiffness_factor", "hinge stiffness factor")))
    return r, {"model": m.name, "surface": surface or SURFACE_ALL, **r.summary()}


# ---------------------------------------------------------------- describing function
def df(model_ref: str, freeplay_deg: float, speeds=None, density_kg_m3: float | None = None,
       mach=None, surface: str | None = None, element_kind: str | None = None, altitude_ft=None,
       flags: Mapping | None = None, registry=None, atmosphere=None):
    """Describing-function LCO amplitude, all branches: ``(DfCurve, summary)``.

    Airspeed cases: over ``speeds`` [m/s] at one density and GAF Mach ``mach``.  Envelope models
    (the aircraft): at the matched points of every ``mach`` × ``altitude_ft`` [ft] (each may be one value
    or a list: a Mach sweep at one altitude, or one Mach at several altitudes), each point with its
    density and nearest tabulated GAF Mach.  The studied element is ``surface``'s first (the others stay
    at nominal stiffness).
    """
    f = dict(flags or {})
    m = load(model_ref, element_kind, registry)
    require_element(m, "the describing function")
    d0 = math.radians(check("freeplay_deg", freeplay_deg, f.get("freeplay_deg", "freeplay")))
    element = None
    if surface is not None:
        element = surface_elements(m, surface, f.get("surface", "surface"), allow_all=False)[0]
    elif m.meta.get("surface_groups"):
        raise ValueError(f"{f.get('surface', 'surface')} is required for {m.name}: one of {list(surface_groups(m))}")
    kw = {} if element is None else {"element": element}
    point_rows = None
    if altitude_ft is not None:
        if not env.has_envelope(m):
            raise ValueError(f"{f.get('altitude_ft', 'altitude')} needs a model with a flight envelope, "
                             f"got {m.name!r}")
        if mach is None:
            raise ValueError(f"{f.get('mach', 'Mach')} is required with {f.get('altitude_ft', 'altitude')} "
                             f"(matched points)")
        if speeds is not None or density_kg_m3 is not None:
            raise ValueError(f"{f.get('speeds', 'speeds')} and {f.get('density_kg_m3', 'density')} cannot be "
                             f"combined with {f.get('altitude_ft', 'altitude')} (the matched points fix them)")
        machs = [check("mach", x, f.get("mach", "Mach")) for x in np.atleast_1d(mach)]
        alts = [check("altitude_ft", x, f.get("altitude_ft", "altitude")) for x in np.atleast_1d(altitude_ft)]
        check_count(len(machs) * len(alts), MAX_GRID_POINTS, "flight points", f.get("mach", "Mach"))
        pts, point_rows = [], []
        for a in alts:
            for mm in machs:
                try:
                    fc = env.flight_condition(m, mach=mm, altitude_ft=a, atmosphere=atmosphere)
                except ValueError as exc:
                    raise ValueError(f"{f.get('mach', 'Mach')}/{f.get('altitude_ft', 'altitude')}: {exc}") from None
                pts.append((fc.speed_m_s, fc.density_kg_m3, fc.mach))
                point_rows.append({"mach": mm, "altitude_ft": a, "speed_m_s": fc.speed_m_s,
                                   "density_kg_m3": fc.density_kg_m3, "gaf_mach": fc.mach})
        curve = describing_function_curve(m, freeplay_rad=d0, points=pts, **kw)
    else:
        if density_kg_m3 is not None:
            density_kg_m3 = check("density_kg_m3", density_kg_m3, f.get("density_kg_m3", "density"))
        if mach is not None and np.ndim(mach):
            raise ValueError(f"{f.get('mach', 'Mach')}: one GAF Mach for an airspeed sweep, got {mach}")
        if mach is None:
            mach = m.meta.get("default_mach")
        curve = describing_function_curve(m, speeds_for(m, speeds, f.get("speeds", "speeds")),
                                          density_kg_m3=density_kg_m3, mach=mach, freeplay_rad=d0, **kw)
    doc = curve.summary()
    doc["model"] = m.name
    if surface is not None:
        doc["surface"] = surface
        if len(surface_elements(m, surface, allow_all=False)) > 1:
            doc["note"] = (f"{surface} has {len(surface_elements(m, surface, allow_all=False))} elements: the "
                           f"describing function studies {element}, the others at nominal stiffness")
    if point_rows is not None:
        doc["flight_points"] = point_rows
    return curve, doc


# ---------------------------------------------------------------- sweep
def sweep(case: Case, speeds, flags: Mapping | None = None, progress: Callable | None = None):
    """Time-domain runs of ``case`` over ``speeds`` [m/s]: ``(list of LcoJob, summary)``."""
    f = dict(flags or {})
    m = load(case.model, case.element_kind)
    require_element(m, "a sweep")
    v = speeds_for(m, speeds, f.get("speeds", "speeds"))
    if v is None:
        raise ValueError(f"{f.get('speeds', 'speeds')} [m/s] are required")
    rc = resolve(case.replace(speed_m_s=float(v[0])), f)        # every check before the first run
    gate = rfa_gate(rc.model, [rc.gaf_mach], case.accept_rfa, rc.density_kg_m3)   # and the RFA's
    jobs, rows = [], []
    for i, s in enumerate(v):
        j = lco(case.replace(speed_m_s=float(s)), f)
        jobs.append(j)
        d = j.doc
        rows.append({k: d.get(k) for k in ("speed_m_s", "status", "period_multiplicity", "hinge_amplitude_deg",
                                           "hinge_rms_deg", "frequency_hz", "acceleration_rms_g", "diverged_at_s")})
        if progress is not None:
            progress(i + 1, len(v))
    fp = case.freeplay_deg
    return jobs, {"model": m.name, "freeplay_deg": fp, "rows": rows, "rfa_check": gate}


# ---------------------------------------------------------------- envelope
def envelope_grid_points(model, altitude_step_ft: float = 500.0, mach_values=None, flag: str = "altitude step"):
    """Matched flight points on a Mach x altitude grid inside the model's envelope polygon.

    Parameters
    ----------
    model : ModalModel
        A model with ``meta["envelope"]``.
    altitude_step_ft : float
        Altitude step [ft] (rule ``altitude_step_ft``); the grid starts at the envelope's lowest altitude.
    mach_values : sequence of float, optional
        Mach numbers of the grid (default: the tabulated GAF Mach numbers inside the envelope's Mach range).

    Returns
    -------
    list of solver.limits.FlightPoint
        V = M a(h), rho = rho(h) (US 1976 atmosphere), ``flight_mach``, ``altitude_ft`` set.
    """
    from solver.limits import FlightPoint
    if not env.has_envelope(model):
        raise ValueError(f"{model.name} has no flight envelope; give speeds (m/s)")
    step = check("altitude_step_ft", altitude_step_ft, flag)
    (m_lo, m_hi), (a_lo, a_hi) = env.envelope_ranges(model)
    if mach_values is None:
        mach_values = [x for x in env.gaf_machs(model) if m_lo - 1e-9 <= x <= m_hi + 1e-9]
    check_count(len(mach_values) * (int((a_hi - a_lo) / step) + 1), MAX_GRID_POINTS, "grid points", flag)
    boundary = model.meta["envelope"].get("boundary")
    pts = []
    for mach in mach_values:
        for h in np.arange(a_lo, a_hi + 1e-6, step):
            h = float(h)
            if boundary is not None and not env.inside_boundary(mach, h, boundary):
                continue
            fc = env.flight_condition(model, mach=float(mach), altitude_ft=h)
            pts.append(FlightPoint(fc.speed_m_s, fc.density_kg_m3, fc.mach, f"M {mach:g}, {h:g} ft",
                                   flight_mach=float(mach), altitude_ft=h))
    if not pts:
        raise ValueError(f"no grid point inside the envelope of {model.name} (altitude step {step:g} ft)")
    return pts


def at_points(model, texts, flag: str = "--at"):
    """``MACH,ALT_FT`` texts → matched FlightPoints, each checked against the envelope."""
    from solver.limits import FlightPoint
    if not env.has_envelope(model):
        raise ValueError(f"{flag} needs a model with a flight envelope, got {model.name!r}; give speeds (m/s)")
    check_count(len(texts), MAX_GRID_POINTS, "points", flag)
    pts = []
    for t in texts:
        try:
            mach, h = (float(x) for x in str(t).split(","))
        except ValueError:
            raise ValueError(f"{flag} must be MACH,ALTITUDE_FT (e.g. 0.5,13075), got {t!r}") from None
        try:
            fc = env.flight_condition(model, mach=mach, altitude_ft=h)
        except ValueError as exc:
            raise ValueError(f"{flag} {t}: {exc}") from None
        pts.append(FlightPoint(fc.speed_m_s, fc.density_kg_m3, fc.mach, f"M {mach:g}, {h:g} ft",
                               flight_mach=mach, altitude_ft=h))
    return pts


def flight_points(model, speeds=None, density_kg_m3=None, mach=None, at=None, points: str = "grid",
                  altitude_step_ft: float = 500.0, flags: Mapping | None = None):
    """Points of a limits table: speeds (at a density/Mach), explicit matched points, the envelope grid or
    corners (envelope models), else ``model.meta["flight_points"]``."""
    from solver.limits import FlightPoint
    f = dict(flags or {})
    if speeds is not None:
        v = speeds_for(model, speeds, f.get("speeds", "speeds"))
        rho = density_kg_m3 if density_kg_m3 is not None else model.meta.get("density_kg_m3")
        if rho is None:
            raise ValueError(f"{f.get('density_kg_m3', 'density')} is required with speeds for this model")
        rho = check("density_kg_m3", rho, f.get("density_kg_m3", "density"))
        gm = mach if mach is not None else model.meta.get("default_mach")
        return [FlightPoint(float(s), float(rho), gm, f"{s:g} m/s") for s in v]
    if mach is not None and env.has_envelope(model):
        raise ValueError(f"{f.get('mach', 'mach')} applies with speeds only; matched points take the Mach of "
                         f"each point ({f.get('at', 'at')} MACH,ALT_FT)")
    if at:
        return at_points(model, at, f.get("at", "at"))
    if env.has_envelope(model):
        if points == "corners":
            return at_points(model, [f"{m:g},{h:g}" for m, h in model.meta["envelope"]["boundary"][:-1]],
                             f.get("at", "at"))
        return envelope_grid_points(model, altitude_step_ft, flag=f.get("altitude_step_ft", "altitude step"))
    pts = model.meta.get("flight_points")
    if not pts:
        raise ValueError(f"{model.name} defines no flight points; give {f.get('speeds', 'speeds')} (m/s)")
    return [FlightPoint(p["speed_m_s"], p["density_kg_m3"], p.get("mach"), p.get("label", "")) for p in pts]


def envelope_map_points(model, altitude_step_ft: float = 2500.0, mach_step: float = 0.1,
                        flag: str = "altitude step") -> list[tuple[float, float]]:
    """(Mach, altitude [ft]) grid of a flutter map: Mach steps of ``mach_step`` over the envelope's Mach
    range × altitude steps over its altitude range, inside its boundary polygon."""
    step = check("altitude_step_ft", altitude_step_ft, flag)
    (m_lo, m_hi), (a_lo, a_hi) = env.envelope_ranges(model)
    ms = np.round(np.arange(m_lo, m_hi + 1e-9, mach_step), 6)
    hs = np.arange(a_lo, a_hi + 1e-9, step)
    check_count(ms.size * hs.size, MAX_GRID_POINTS, "grid points", flag)
    boundary = model.meta["envelope"].get("boundary")
    return [(float(m), float(h)) for m in ms for h in hs
            if boundary is None or env.inside_boundary(float(m), float(h), boundary)]


def envelope_map(model_ref: str, surface: str | None = "all", hinge_stiffness_factor: float = 0.0,
                 altitude_step_ft: float = 2500.0, element_kind: str | None = None, flags: Mapping | None = None):
    """Flutter map of an aircraft's envelope with ``surface`` at ``hinge_stiffness_factor`` × nominal
    (:func:`solver.flutter.envelope_map` over :func:`envelope_map_points`)."""
    from solver.flutter import envelope_map as _map
    f = dict(flags or {})
    m = load(model_ref, element_kind)
    if not env.has_envelope(m) or m.meta.get("kind") != "aircraft":
        raise ValueError(f"{f.get('model', 'model')}: the envelope map needs an aircraft model with a flight "
                         f"envelope, got {m.name!r}")
    factors = hinge_stiffness_factors(m, None if surface == SURFACE_ALL else surface, hinge_stiffness_factor,
                                      f.get("surface", "surface"),
                                      f.get("hinge_stiffness_factor", "hinge stiffness factor"))
    pts = envelope_map_points(m, altitude_step_ft, flag=f.get("altitude_step_ft", "altitude step"))
    check_count(len(pts), MAX_MAP_POINTS, "matched points of a flutter map", f.get("altitude_step_ft", "altitude step"))
    return {"surface": surface or SURFACE_ALL, "hinge_stiffness_factor": float(hinge_stiffness_factor),
            "envelope": m.meta["envelope"]["boundary"], **_map(m, pts, factors)}


# ---------------------------------------------------------------- the app's sweeps and curves
def aircraft_sweep_machs(model, altitude_ft: float, n: int) -> list[float]:
    """Up to ``n`` flight Mach numbers of the envelope at ``altitude_ft`` [ft] (the aircraft's sweep)."""
    (m_lo, m_hi), _ = env.envelope_ranges(model)
    boundary = model.meta["envelope"].get("boundary")
    ms = np.round(np.linspace(m_lo, m_hi, 601), 6)
    inside = [float(m) for m in ms if boundary is None or env.inside_boundary(float(m), float(altitude_ft), boundary)]
    if not inside:
        return []
    return [float(m) for m in np.round(np.linspace(inside[0], inside[-1], int(n)), 6)]


def sweep_speeds(speed_range_m_s, n: int) -> np.ndarray:
    """``n`` sweep speeds [m/s] over the model's range (from 10 % of the top speed)."""
    lo, hi = speed_range_m_s
    return np.linspace(max(lo, 0.1 * hi), hi, int(n))


def scale_df_curve(curve: DfCurve, freeplay_rad: float) -> DfCurve:
    """The describing-function curve at another freeplay δ0 [rad].

    The critical stiffness ratios do not depend on δ0; the amplitudes follow
    from :func:`solver.describing_function.amplitude_from_stiffness_ratio`.
    """
    pts = [replace(p, amplitude_rad=float(amplitude_from_stiffness_ratio(p.stiffness_ratio, freeplay_rad)))
           for p in curve.points]
    return DfCurve(element=curve.element, freeplay_rad=float(freeplay_rad), density_kg_m3=curve.density_kg_m3,
                   points=pts)


@dataclass
class MatchedFlutterStudy(FlutterStudy):
    """:class:`solver.study.FlutterStudy` of an aircraft's matched point (p-k of
    :func:`solver.flutter.matched_flutter`, no state-space boundary).

    ``matched`` is the :class:`solver.flutter.MatchedFlutter`
    (verdict at the matched speed, margin, mechanism); ``surface`` the
    control surface at zero stiffness (``None``: the nominal aircraft).
    """

    matched: object = None
    surface: str | None = None

    @property
    def flutters(self) -> bool:
        """The aircraft is unstable at the matched speed."""
        return bool(self.matched is not None and self.matched.flutters)



# ---------------------------------------------------------------- limits
def point_fields(p) -> dict:
    """The JSON fields of a flight point: flight Mach and altitude (matched points), speed, density, GAF Mach."""
    if p is None:
        return {"mach": None, "altitude_ft": None, "speed_m_s": None, "density_kg_m3": None, "gaf_mach": None,
                "label": None}
    return {"mach": p.flight_mach if p.flight_mach is not None else p.mach, "altitude_ft": p.altitude_ft,
            "speed_m_s": p.speed_m_s, "density_kg_m3": p.density_kg_m3, "gaf_mach": p.mach, "label": p.label}


def allowable_outputs(r) -> dict:
    """The outputs of the sweep analysis ``allowable`` (:data:`freeplay_app.core.sweep.OUTPUTS`) of one run.

    Parameters
    ----------
    r : solver.limits.PointResult
        The limit run of one surface at one flight point (freeplay δ0 of the run).

    Returns
    -------
    dict
        ``allowable_freeplay_deg`` [deg] (None: no LCO), ``allowable_status``, ``allowable_seat_accel_rms_g``
        [g] (RMS pilot-seat acceleration at δ0), ``allowable_frequency_hz`` [Hz], ``allowable_hinge_amplitude_deg``
        [deg] (LCO hinge amplitude at δ0) and ``allowable_hinge_moment_nm`` [N·m] — the same columns for a
        ``freeplay sweep`` row and a point of the app's allowable-freeplay table.
    """
    return {"allowable_freeplay_deg": None if r.allowable_rad is None else math.degrees(r.allowable_rad),
            "allowable_status": r.status, "allowable_seat_accel_rms_g": r.acceleration_rms_g,
            "allowable_frequency_hz": r.frequency_hz,
            "allowable_hinge_amplitude_deg": math.degrees(r.hinge_amplitude_rad),
            "allowable_hinge_moment_nm": r.hinge_moment_nm}


def limits_table(model, surfaces, points, freeplay_rad, disturbance_for, duration_s, executor=None, combined=True,
                 progress=None, combined_tol: float = 1e-3, candidates: str = "critical", dt_s: float = 1e-3,
                 hinge_moment_limit_nm: float | None = None, accept_rfa: bool = False, on_row=None) -> dict:
    """The allowable-freeplay table (``freeplay limits``, the app's view, the benchmark and the docs).

    Parameters
    ----------
    model : ModalModel
    surfaces : list of str
        Surface names (:func:`~freeplay_app.core.case.surface_groups`).
    points : list of solver.limits.FlightPoint
    freeplay_rad : float
        δ0 of the limit runs [rad] (> 0; the result scales with it).
    disturbance_for : callable
        ``disturbance_for(freeplay_rad)`` → Disturbance (element ``None``: the surface's first element).
    duration_s : float
        Simulated time per run [s].
    executor : concurrent.futures.Executor, optional
        Where the runs go (the Dask executor of :func:`freeplay_app.core.engine.executor`); default: this
        process, one run after the other.
    combined : bool
        Also the combined limits (:func:`solver.limits.combined_limits`), searched over the same points.
    progress : callable, optional
        ``progress(done, total)``; a ``phase`` attribute is set if it has one.
    combined_tol : float
        Relative tolerance of the fixed-tightest bisection.
    candidates : {"critical", "uniform"}
        Points of the fixed-tightest search.
    dt_s : float
        Output step of the runs [s].
    hinge_moment_limit_nm : float, optional
        Limit hinge moment [N·m]: each surface row also gets the allowable freeplay by the 10 % criterion
        at its critical point.
    accept_rfa : bool
        Run even where the time-domain RFA fails its gate (:func:`~freeplay_app.core.case.rfa_gate`, checked
        at every GAF Mach of ``points`` before the first run; refused otherwise).
    on_row : callable, optional
        ``on_row(event)`` in the calling thread as results arrive: ``{"kind": "point", "surface", "done",
        "total", "allowable_freeplay_deg", "critical": point fields}`` (the surface's running minimum over
        the points done so far; ``"point"``: the run that arrived, its point fields and
        :func:`allowable_outputs`), then ``{"kind": "surface", "row": surface row}`` per surface and
        ``{"kind": "combined", "combined": {...}}`` at the end.

    Returns
    -------
    dict
        ``{"surfaces": [...], "combined": {...} or None, "runs": int, "rfa_check": {...}}`` plus
        ``"combined_search"``.
    """
    from solver.limits import combined_limits, surface_limits
    groups = {s: surface_elements(model, s, "surfaces", allow_all=False) for s in surfaces}
    if progress is not None and hasattr(progress, "phase"):
        progress.phase = "surfaces alone"
    run_kw = {"dt_s": dt_s} if dt_s != 1e-3 else {}
    run_kw.update(rfa_kwargs(accept_rfa))
    gate = _points_gate(model, points, accept_rfa)      # before the first run (and the workers inherit the fits)
    seen = {s: [] for s in groups}

    def on_point(name, r):
        if on_row is None:
            return
        seen[name].append(r)
        ok = [x for x in seen[name] if x.allowable_rad is not None]
        best = min(ok, key=lambda x: x.allowable_rad) if ok else None
        on_row({"kind": "point", "surface": name, "done": len(seen[name]), "total": len(points),
                "allowable_freeplay_deg": None if best is None else math.degrees(best.allowable_rad),
                "critical": point_fields(None if best is None else best.point),
                "seat_accel_rms_g": None if best is None else best.acceleration_rms_g,
                "frequency_hz": None if best is None else best.frequency_hz,
                "point": {**point_fields(r.point), **allowable_outputs(r)}})
    lims = surface_limits(model, groups, points, freeplay_rad=freeplay_rad, disturbance=disturbance_for(freeplay_rad),
                          duration_s=duration_s, executor=executor, progress=progress, on_point=on_point, **run_kw)
    runs = len(groups) * len(points)
    rows = []
    cutoff = model.meta.get("cutoff_hz")
    for name, lim in lims.items():
        c = lim.critical
        band = {}
        if cutoff is not None:
            # the structure is verified up to its modal cut-off: a critical LCO above it is flagged, and the
            # limit over the points whose LCO is within the cut-off is given beside it
            a_in, c_in = lim.within_frequency(float(cutoff))
            band = {"model_cutoff_hz": float(cutoff),
                    "critical_above_cutoff": bool(c is not None and c.frequency_hz > float(cutoff)),
                    "allowable_within_cutoff_deg": None if a_in is None else math.degrees(a_in),
                    "critical_within_cutoff": None if c_in is None else {**point_fields(c_in.point),
                                                                         "frequency_hz": c_in.frequency_hz}}
        row = {"surface": name, "elements": list(groups[name]),
               "allowable_freeplay_deg": None if lim.allowable_rad is None else math.degrees(lim.allowable_rad),
               **point_fields(None if c is None else c.point),
               "seat_accel_rms_g": None if c is None else c.acceleration_rms_g,
               "frequency_hz": None if c is None else c.frequency_hz,
               "hinge_amplitude_deg": None if c is None else math.degrees(c.hinge_amplitude_rad),
               "points": [{**point_fields(p.point), "status": p.status,
                           "seat_accel_rms_g": p.acceleration_rms_g, "frequency_hz": p.frequency_hz,
                           "allowable_freeplay_deg": None if p.allowable_rad is None
                           else math.degrees(p.allowable_rad)} for p in lim.points], **band}
        if hinge_moment_limit_nm is not None:
            row.update(_hinge_moment_row(model, groups[name], c, freeplay_rad, disturbance_for, duration_s,
                                         hinge_moment_limit_nm, run_kw))
        rows.append(row)
        if on_row is not None:
            on_row({"kind": "surface", "row": row})
    doc = {"surfaces": rows, "combined": None, "runs": runs, "rfa_check": gate}
    with_lco = {k: v.allowable_rad for k, v in lims.items() if v.allowable_rad is not None}
    if combined and with_lco:
        if progress is not None and hasattr(progress, "phase"):
            progress.phase = "combined"
        tight = min(with_lco, key=with_lco.get)
        if candidates not in ("critical", "uniform"):
            raise ValueError(f"candidates must be 'critical' or 'uniform', got {candidates!r}")
        cands = [lims[k].critical.point for k in with_lco] if candidates == "critical" else []
        res = combined_limits(model, with_lco, points, groups=groups, candidates=cands,
                              disturbance=disturbance_for(with_lco[tight]), duration_s=duration_s,
                              executor=executor, progress=progress, tol=combined_tol,
                              # two runs in flight per worker: a worker never waits for the round trip
                              slots=2 * (getattr(executor, "n_workers", None) or 1), **run_kw)
        doc["combined"] = {}
        for meth in ("fixed-tightest", "uniform"):
            c = res[meth]
            doc["combined"][meth] = {
                "method": meth, "tightest_surface": tight,
                "freeplay_deg": {k: math.degrees(c.freeplay_rad[groups[k][0]]) for k in with_lco},
                **point_fields(c.point), "seat_accel_rms_g": c.acceleration_rms_g, "note": c.note}
        doc["combined_search"] = {
            "surfaces_without_lco": [k for k in lims if k not in with_lco],
            "fixed_tightest_candidates": [p.label for p in cands],
            "speculative_unused": res["speculative_unused"], "longest_search_runs": res["longest_search_runs"],
            "uniform_points": [{**point_fields(r["point"]), "status": r["status"],
                                "seat_accel_rms_g": r["acceleration_rms_g"], "scale": r["scale"]}
                               for r in res["uniform_points"]]}
        doc["runs"] += res["runs"]
        if on_row is not None:
            on_row({"kind": "combined", "combined": doc["combined"]})
    return doc


def _points_gate(model, points, accept_rfa: bool) -> dict:
    """:func:`~freeplay_app.core.case.rfa_gate` at the GAF Mach of every point (and, for a model without a
    density of its own, at each density of the points)."""
    if "density_kg_m3" in model.meta:
        return rfa_gate(model, sorted({p.mach for p in points}, key=lambda x: -1 if x is None else x), accept_rfa)
    out = {"passed": True, "accepted": False, "machs": []}
    for rho in sorted({p.density_kg_m3 for p in points}):
        g = rfa_gate(model, sorted({p.mach for p in points if p.density_kg_m3 == rho},
                                   key=lambda x: -1 if x is None else x), accept_rfa, rho)
        out["passed"] &= g["passed"]
        out["accepted"] |= g["accepted"]
        out["machs"] += [dict(b, density_kg_m3=rho) for b in g["machs"]]
    return out


def _hinge_moment_row(model, elements, critical, freeplay_rad, disturbance_for, duration_s, limit_nm, run_kw):
    """The 10 % limit-hinge-moment criterion at a surface's critical point (one more run)."""
    from solver.limits import hinge_moment_allowable
    if critical is None:
        return {"hinge_moment_limit_nm": limit_nm, "hinge_moment_ratio": None,
                "allowable_freeplay_hinge_moment_deg": None}
    p = critical.point
    fp = {e.name: (freeplay_rad if e.name in elements else 0.0) for e in model.elements}
    dist = disturbance_for(freeplay_rad)
    if dist is not None and dist.kind in ("hinge", "pulse") and dist.element is None:
        from solver.timedomain import Disturbance
        dist = Disturbance(dist.kind, dist.amplitude, elements[0], dist.mode, dist.duration_s)
    st = run_lco(model, p.speed_m_s, density_kg_m3=p.density_kg_m3, mach=p.mach, freeplay_rad=fp,
                 disturbance=dist, duration_s=duration_s, element=elements[0], **run_kw)
    ratio, allow = hinge_moment_allowable(st, limit_nm) if st.metrics.is_lco else (None, None)
    return {"hinge_moment_limit_nm": limit_nm, "hinge_moment_ratio": ratio,
            "allowable_freeplay_hinge_moment_deg": None if allow is None else math.degrees(allow)}


def limits(case: Case, surfaces=None, speeds=None, at=None, points: str = "grid", altitude_step_ft: float = 500.0,
           combined: bool = False, workers: int = 1, progress=None, flags: Mapping | None = None,
           registry=None, executor=None, on_row=None) -> dict:
    """Allowable freeplay per surface (and combined) of ``case``'s model over flight points.

    ``case`` gives the model, element kind, freeplay of the limit runs (one angle, the result scales
    with it), the disturbance, duration, output step and the hinge-moment limit.

    Where the runs go: ``executor`` — any :class:`concurrent.futures.Executor`, normally the Dask
    executor of :func:`freeplay_app.core.engine.executor` wrapped by
    :func:`~freeplay_app.core.shared_models.sharing_models` (``freeplay limits`` and the app's view);
    default: this process.  ``workers`` (checked, recorded in the document) is the number of workers
    behind it.  ``on_row``: see :func:`limits_table`.
    """
    f = dict(flags or {})
    m = load(case.model, case.element_kind, registry)
    require_element(m, "the allowable-freeplay table")
    fp_deg = 1.0 if case.freeplay_deg is None else case.freeplay_deg
    if isinstance(fp_deg, Mapping):
        raise ValueError(f"{f.get('freeplay_deg', 'freeplay')}: the limit runs take one angle (the result scales "
                         f"with it)")
    d0 = math.radians(check("freeplay_deg", fp_deg, f.get("freeplay_deg", "freeplay")))
    workers = check("workers", workers, f.get("workers", "workers"), integer=True)
    surfaces = table_surfaces(m) if not surfaces else list(surfaces)
    for name in surfaces:
        surface_elements(m, name, f.get("surfaces", "surfaces"), allow_all=False)
    pts = flight_points(m, speeds=speeds, density_kg_m3=case.density_kg_m3, mach=case.mach, at=at, points=points,
                        altitude_step_ft=altitude_step_ft, flags=f)
    check_run_settings(case, f)
    first = {name: surface_elements(m, name, "surfaces", allow_all=False)[0] for name in surfaces}

    def disturbance_for(delta0):
        # the case's disturbance (default: the model's) scaled to δ0; a hinge disturbance acts on each
        # surface's first element (solver.limits places it)
        dist = disturbance_of(case, m, first[surfaces[0]], delta0, f)
        return replace(dist, element=None) if dist.kind in ("hinge", "pulse") else dist

    disturbance_for(d0)                  # the disturbance's rules, before the first run
    tic = time.perf_counter()

    def table(ex):
        return limits_table(m, surfaces, pts, d0, disturbance_for, case.duration_s, ex, combined=combined,
                            progress=progress, dt_s=case.dt_s, hinge_moment_limit_nm=case.hinge_moment_limit_nm,
                            on_row=on_row, accept_rfa=case.accept_rfa)
    doc = table(executor)
    workers = getattr(executor, "n_workers", None) or workers
    doc = {"model": m.name, "criterion_g": 0.12, "n_points": len(pts), "workers": workers,
           "engine": "serial" if executor is None else "executor", "time_s": time.perf_counter() - tic, **doc}
    if not combined:
        doc.pop("combined")
        doc.pop("combined_search", None)
    return doc


# ---------------------------------------------------------------- model summary
def model_summary(model_ref: str, n_modes: int | None = None, areas_mm2: Mapping | None = None, cache: bool = True,
                  flags: Mapping | None = None) -> dict:
    """Modal summary of a model (``freeplay model``).

    The VLA family: the structural stick model (fictitious-mass modes, control-loop stiffnesses, the
    fictitious-mass check; ``n_modes`` and rod areas [mm²] may be changed).  Any other model (registry or
    file): its modes from GM/GK (free structure plus nominal elements), its elements and GAF table.
    """
    import models as _models
    f = dict(flags or {})
    areas = {k: check("actuator_area_mm2", v, f"--{k}-area-mm2") * 1e-6
             for k, v in (areas_mm2 or {}).items() if v is not None}
    if n_modes is not None:
        n_modes = check("n_modes", n_modes, f.get("n_modes", "--n-modes"), integer=True)
    if model_ref in _models.MODELS and _models.family_of(model_ref) == "vla":
        from models.vla import build_structure
        s = build_structure(_models.kind_of(model_ref), n_modes=40 if n_modes is None else n_modes,
                            actuator_areas=areas or None, cache=cache)
        doc = {"model": model_ref, **s.summary()}
        if n_modes is None and not areas:           # the registry model: the fits its time domain integrates
            doc["rfa_check"] = model_rfa_check(_models.build_cached(model_ref))
        return doc
    if areas or n_modes is not None:
        raise ValueError(f"{f.get('n_modes', '--n-modes')} and the rod areas apply to the VLA structure only "
                         f"(vla-bush, vla-actuator), not {model_ref!r}")
    from scipy.linalg import eigh
    m = load(model_ref)
    w2 = eigh(m.gk_nominal, m.gm, eigvals_only=True)
    freqs = np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)
    return {"model": m.name, "description": m.description, "n_modes": len(m.mode_names),
            "modes": [{"frequency_hz": float(fr), "description": "rigid body" if fr < 1e-3 else "elastic"}
                      for fr in freqs],
            "mode_names": list(m.mode_names),
            "elements": [{"name": e.name, "kind": e.kind, "stiffness_nm_per_rad": e.stiffness,
                          "total_stiffness_nm_per_rad": e.total_stiffness,
                          "freeplay_deg": math.degrees(e.freeplay_rad), "concentrated": e.is_concentrated}
                         for e in m.elements],
            "gaf": {"mach": [float(x) for x in np.atleast_1d(m.gaf.mach)], "k": [float(x) for x in m.gaf.k],
                    "ref_chord_m": m.gaf.ref_chord_m},
            "source": m.meta.get("source", "registry"), "rfa_check": model_rfa_check(m)}


# ---------------------------------------------------------------- RFA gate
def model_rfa_check(model) -> dict:
    """The ``rfa_check`` block of a model at every tabulated Mach (the fit its time domain integrates and its
    gate, :func:`~freeplay_app.core.case.rfa_gate` without refusing), as ``freeplay model`` shows it and
    ``freeplay import`` stores it (``meta["rfa_check"]``).  A block stored in the model file is used when its
    fingerprint is the model's and its code version the current one; a model without a density of its own
    (an import without flight defaults) has none: ``{"passed": None, "note": ...}``."""
    from solver.rfa_cache import CODE_VERSION
    from solver.rfa_gate import model_fingerprint
    fp = model_fingerprint(model)
    stored = model.meta.get("rfa_check")
    if isinstance(stored, dict) and stored.get("model_fingerprint") == fp and stored.get("code") == CODE_VERSION:
        return stored
    if "density_kg_m3" not in model.meta:
        return {"passed": None, "machs": [], "model_fingerprint": fp, "code": CODE_VERSION,
                "note": "no density of its own: each time-domain run is gated at its own density"}
    return {**rfa_gate(model, [float(x) for x in np.atleast_1d(model.gaf.mach)], accept=True),
            "model_fingerprint": fp, "code": CODE_VERSION}


def rfa_check(model_ref: str, mach=None, fit: str = "auto", element_kind: str | None = None,
              flags: Mapping | None = None) -> dict:
    """The RFA gate (:mod:`solver.rfa_gate`) at ``mach`` (one, a list, or every tabulated Mach):
    the state space of the fit against p-k on the tabulated GAFs — nominal system and every element at
    0, 0.25, 0.5 × its stiffness — as the JSON ``rfa_check`` block.

    ``fit``: ``"auto"`` (default) the fit the time domain integrates, the one with the fewest aerodynamic
    states that passes (:func:`solver.study.checked_rfa`); ``"roger"`` the former default (4 geometric lags).
    """
    from solver.study import RFA_FITS
    from solver.study import rfa_check as _check
    f = dict(flags or {})
    if fit not in RFA_FITS:
        raise ValueError(f"{f.get('fit', 'fit')} must be one of {list(RFA_FITS)}, got {fit!r}")
    m = load(model_ref, element_kind)
    tab = [float(x) for x in np.atleast_1d(m.gaf.mach)]
    machs = tab if mach is None else [check("mach", x, f.get("mach", "Mach")) for x in np.atleast_1d(mach)]
    for x in machs:
        if min(abs(x - t) for t in tab) > 1e-6:
            raise ValueError(f"{f.get('mach', 'Mach')} {x:g} is not a tabulated GAF Mach of {m.name}; available: {tab}")
    return _check(m, machs, fit=fit).summary()
