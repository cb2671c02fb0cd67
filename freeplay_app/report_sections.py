"""The computations of the clearance report (issue 19), section by section, all through :mod:`freeplay_app.core.jobs`.

:func:`compute` turns :class:`ReportSettings` into a :class:`ReportData`: the
JSON summaries of the jobs (the numbers the report's tables show, the same
dictionaries the CLI prints with ``--json``) and the solver's result objects
(for the plots).  Nothing here computes numerics of its own: the sections are

1. the model — :func:`jobs.model_summary` (modes, fictitious-mass check,
   control-loop stiffnesses) and :func:`jobs.rfa_check` (the RFA gate);
2. where LCO can exist — :func:`jobs.envelope_map` per surface at zero hinge
   stiffness (aircraft), or p-k V-g/V-f at nominal and zero hinge stiffness
   over airspeed (:func:`jobs.flutter`, airspeed models such as the airfoil),
   and V-g/V-f at each surface's critical point (:func:`jobs.matched_flutter`);
3. the allowable freeplay — :func:`jobs.limits` (per surface, combined), or a
   sweep results folder (``--sweep``, :func:`freeplay_app.core.results.read_rows`);
4. each surface's critical point — :func:`jobs.lco` at the allowable freeplay
   and :func:`jobs.df` (describing function) with time-domain runs beside it;
5. the validation rows that bear on the model (:mod:`freeplay_app.validation`),
   run within a time budget, and the provenance (inputs, code version, model
   fingerprint, the command).

The work is bounded before it starts: :func:`plan` lists every job with its
size, and ``quick`` selects a coarser envelope, fewer points and shorter runs.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Callable

import numpy as np

from .core import jobs
from .core import envelope as env
from .core.case import TIME_DOMAIN_FIT, Case, load, surface_elements, table_surfaces
from .core.rules import MAX_MAP_POINTS, check, check_count

__all__ = ["ReportSettings", "ReportData", "compute", "plan", "settings_for", "relevant_validation_rows",
           "QUICK", "FULL", "command_line"]

#: the bounded settings of a quick report (tests, CI, the app's default) and of a full one
QUICK = {"map_altitude_step_ft": 5000.0, "limits_points": "corners", "limits_altitude_step_ft": 2500.0,
         "duration_s": 2.0, "airfoil_speeds": 9, "df_points": 10, "td_points": 4, "validation_budget_s": 15.0,
         "rfa_machs": "critical"}
FULL = {"map_altitude_step_ft": 2500.0, "limits_points": "grid", "limits_altitude_step_ft": 2500.0,
        "duration_s": 5.0, "airfoil_speeds": 25, "df_points": 20, "td_points": 8, "validation_budget_s": 120.0,
        "rfa_machs": "all"}


@dataclass(frozen=True)
class ReportSettings:
    """What a report computes (interface units: degrees, feet, seconds).

    Attributes
    ----------
    model : str
        Registry name or model file (``.npz``).
    element_kind : str, optional
        Element kind of the model's family (``bush``/``actuator``).
    surfaces : tuple of str, optional
        Surfaces of the allowable-freeplay table (default: the model's table surfaces).
    sweep : str, optional
        A sweep results folder: the allowable-freeplay section reads it instead of computing.
    quick : bool
        Bounded work (:data:`QUICK`): coarser envelope, envelope corners, shorter runs; the report says so.
    freeplay_deg : float, optional
        δ0 of the limit runs [deg] (the result scales with it; default 0.5 for aircraft, the model's own
        element freeplay otherwise).
    duration_s : float, optional
        Simulated time of every run [s] (default from :data:`QUICK` / :data:`FULL`).
    map_altitude_step_ft, limits_altitude_step_ft : float, optional
        Altitude steps [ft] of the flutter maps and of the limits grid.
    limits_points : {"grid", "corners"}, optional
        Envelope points of the limits table.
    hinge_moment_limit_nm : float, optional
        Limit hinge moment [N·m]: the 10 % criterion beside the 0.12 g one.
    workers : int
        Local processes of the limits runs.
    """

    model: str
    element_kind: str | None = None
    surfaces: tuple | None = None
    sweep: str | None = None
    quick: bool = False
    freeplay_deg: float | None = None
    duration_s: float | None = None
    map_altitude_step_ft: float | None = None
    limits_altitude_step_ft: float | None = None
    limits_points: str | None = None
    hinge_moment_limit_nm: float | None = None
    workers: int = 1

    def level(self) -> dict:
        """The bounds of this report (:data:`QUICK` or :data:`FULL`, with the explicit settings applied)."""
        lv = dict(QUICK if self.quick else FULL)
        for k in ("duration_s", "map_altitude_step_ft", "limits_altitude_step_ft", "limits_points"):
            if getattr(self, k) is not None:
                lv[k] = getattr(self, k)
        return lv


def settings_for(settings: ReportSettings, model) -> ReportSettings:
    """``settings`` with every default made explicit for ``model`` (what the regenerating command carries)."""
    lv = settings.level()
    fp = settings.freeplay_deg
    if fp is None:
        fp = 0.5 if env.has_envelope(model) else round(math.degrees(model.elements[0].freeplay_rad), 6)
    check("freeplay_deg", fp, "--freeplay-deg")
    check("duration_s", lv["duration_s"], "--duration")
    check("altitude_step_ft", lv["map_altitude_step_ft"], "--map-altitude-step-ft")
    check("altitude_step_ft", lv["limits_altitude_step_ft"], "--altitude-step-ft")
    if lv["limits_points"] not in ("grid", "corners"):
        raise ValueError(f"--points must be 'grid' or 'corners', got {lv['limits_points']!r}")
    if settings.hinge_moment_limit_nm is not None:
        check("hinge_moment_limit_nm", settings.hinge_moment_limit_nm, "--hinge-moment-limit-nm")
    surfaces = tuple(settings.surfaces) if settings.surfaces else tuple(table_surfaces(model))
    for s in surfaces:
        surface_elements(model, s, "--surfaces", allow_all=False)
    check("workers", settings.workers, "--workers", integer=True)
    return replace(settings, surfaces=surfaces, freeplay_deg=float(fp), duration_s=float(lv["duration_s"]),
                   map_altitude_step_ft=float(lv["map_altitude_step_ft"]),
                   limits_altitude_step_ft=float(lv["limits_altitude_step_ft"]),
                   limits_points=lv["limits_points"])


def command_line(s: ReportSettings, out: str = "report.html", envelope: bool = True) -> str:
    """The ``freeplay report`` command that regenerates a report of the explicit settings ``s``
    (``envelope``: the model has a flight envelope, so the envelope settings are given too)."""
    parts = ["freeplay report", f"--model {s.model}"]
    if s.element_kind:
        parts.append(f"--element-kind {s.element_kind}")
    if s.surfaces:
        parts.append(f"--surfaces {','.join(s.surfaces)}")
    if s.sweep:
        parts.append(f"--sweep {s.sweep}")
    if s.quick:
        parts.append("--quick")
    parts += [f"--freeplay-deg {s.freeplay_deg!r}", f"--duration {s.duration_s!r}"]
    if envelope:
        parts += [f"--map-altitude-step-ft {s.map_altitude_step_ft!r}",
                  f"--altitude-step-ft {s.limits_altitude_step_ft!r}", f"--points {s.limits_points}"]
    if s.hinge_moment_limit_nm is not None:
        parts.append(f"--hinge-moment-limit-nm {s.hinge_moment_limit_nm!r}")
    parts.append(f"--out {out}")
    return " ".join(parts)


@dataclass
class ReportData:
    """Everything a report shows: ``doc`` (JSON-ready, by section) and ``objects`` (solver results, for plots)."""

    settings: ReportSettings
    aircraft: bool
    doc: dict = field(default_factory=dict)
    objects: dict = field(default_factory=dict)
    timings_s: dict = field(default_factory=dict)


# ---------------------------------------------------------------- plan (bounded before it starts)
def plan(settings: ReportSettings, model) -> list[tuple[str, int]]:
    """The report's jobs and their sizes (runs or matched points), before any of them runs."""
    lv = settings.level()
    n_surf = len(settings.surfaces or table_surfaces(model))
    steps = [("model summary", 1)]
    if env.has_envelope(model) and model.meta.get("kind") == "aircraft":
        n_map = len(jobs.envelope_map_points(model, settings.map_altitude_step_ft or lv["map_altitude_step_ft"],
                                             flag="--map-altitude-step-ft"))
        check_count(n_map, MAX_MAP_POINTS, "matched points of a flutter map", "--map-altitude-step-ft")
        if settings.sweep is None:
            pts = jobs.flight_points(model, points=lv["limits_points"],
                                     altitude_step_ft=settings.limits_altitude_step_ft or lv["limits_altitude_step_ft"],
                                     flags={"altitude_step_ft": "--altitude-step-ft"})
            steps.append(("allowable freeplay", n_surf * len(pts)))
        steps += [(f"flutter map, {n_surf} surfaces", n_surf * n_map), ("critical points", n_surf * (2 + lv["td_points"])),
                  ("RFA gate", 1), ("validation", 1)]
    else:
        if settings.sweep is None:
            steps.append(("allowable freeplay", n_surf * lv["airfoil_speeds"]))
        steps += [("flutter", 2), ("critical points", n_surf * (2 + lv["td_points"])), ("RFA gate", 1),
                  ("validation", 1)]
    return steps


# ---------------------------------------------------------------- the sections
def _model_section(data: ReportData, model) -> None:
    s = data.settings
    ref = s.model
    if s.element_kind is not None and not str(ref).lower().endswith(".npz"):
        import models
        ref = models.variant(ref, s.element_kind)
    data.doc["model"] = jobs.model_summary(ref)
    data.doc["model"]["elements_nominal"] = [
        {"name": e.name, "kind": e.kind, "stiffness_nm_per_rad": e.stiffness,
         "total_stiffness_nm_per_rad": e.total_stiffness, "freeplay_deg": math.degrees(e.freeplay_rad)}
        for e in model.elements]


def _rfa_section(data: ReportData, model, critical_machs) -> None:
    s = data.settings
    tab = [float(x) for x in np.atleast_1d(model.gaf.mach)]
    if data.settings.level()["rfa_machs"] == "all" or not critical_machs:
        machs = tab
    else:                       # quick: the GAF Mach of the tightest critical point
        machs = [min(tab, key=lambda t: abs(t - critical_machs[0]))]
    data.doc["rfa"] = jobs.rfa_check(s.model, machs, TIME_DOMAIN_FIT, s.element_kind)   # the fit the runs integrate
    data.doc["rfa"]["checked_machs"] = machs
    data.doc["rfa"]["tabulated_machs"] = tab


def _limits_from_sweep(data: ReportData, model) -> dict:
    """The allowable-freeplay rows of a sweep results folder (:mod:`freeplay_app.core.results`), refused
    unless the folder is of this very model (its fingerprint) and kept the ``allowable`` analysis."""
    from solver.rfa_gate import model_fingerprint

    from .core import results
    folder = data.settings.sweep
    try:
        manifest = results.read_manifest(folder)
        rows = results.read_rows(folder)
    except ValueError as exc:
        raise ValueError(f"--sweep: {exc}") from None
    fps = set((manifest.get("model_fingerprints") or {}).values())
    if model_fingerprint(model) not in fps:
        raise ValueError(f"--sweep: the results folder {str(folder)!r} is of model {manifest.get('model')!r} "
                         f"(fingerprints {sorted(fps)}), not of this report's {model.name} "
                         f"({model_fingerprint(model)})")
    if not any("allowable_freeplay_deg" in r for r in rows):
        raise ValueError(f"--sweep: the results folder {str(folder)!r} has no allowable_freeplay_deg output: run the "
                         f"sweep with analyses = [\"allowable\", ...]")
    data.doc["sweep_manifest"] = manifest
    return results_limits(manifest, rows, model, data.settings.surfaces)


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def results_limits(manifest: dict, rows: list[dict], model, surfaces) -> dict:
    """The per-surface allowable freeplay of a sweep's rows (the ``allowable`` analysis of
    :mod:`freeplay_app.core.sweep`): for each surface the point with the smallest allowable freeplay (its
    critical point), in the keys of :func:`jobs.limits`'s rows."""
    out = []
    for name in surfaces:
        mine = [r for r in rows if r.get("surface") == name]
        ok = [r for r in mine if r.get("status") == "ok" and _finite(r.get("allowable_freeplay_deg"))]
        c = min(ok, key=lambda r: r["allowable_freeplay_deg"]) if ok else None

        def fields(r):
            mach, alt = r.get("mach"), r.get("altitude_ft")
            v = r.get("point_speed_m_s", r.get("speed_m_s"))
            label = (f"M {mach:g}, {alt:g} ft" if _finite(mach) and _finite(alt)
                     else (f"{v:g} m/s" if _finite(v) else None))
            return {"mach": mach, "altitude_ft": alt, "speed_m_s": v, "density_kg_m3": r.get("point_density_kg_m3"),
                    "gaf_mach": r.get("gaf_mach"), "label": label}
        row = {"surface": name, "elements": list(surface_elements(model, name, "--surfaces", allow_all=False)),
               "allowable_freeplay_deg": None if c is None else c["allowable_freeplay_deg"],
               **(fields(c) if c is not None else {k: None for k in ("mach", "altitude_ft", "speed_m_s",
                                                                     "density_kg_m3", "gaf_mach", "label")}),
               "seat_accel_rms_g": None if c is None else c.get("allowable_seat_accel_rms_g"),
               "frequency_hz": None if c is None else c.get("allowable_frequency_hz"),
               "hinge_amplitude_deg": None if c is None else c.get("allowable_hinge_amplitude_deg"),
               "points": [{**fields(r), "status": r.get("allowable_status") if r.get("status") == "ok"
                           else f"failed: {r.get('error')}", "seat_accel_rms_g": r.get("allowable_seat_accel_rms_g"),
                           "frequency_hz": r.get("allowable_frequency_hz"),
                           "allowable_freeplay_deg": r.get("allowable_freeplay_deg")} for r in mine],
               "n_failed": sum(1 for r in mine if r.get("status") != "ok")}
        if not mine:
            row["note"] = "no row of this surface in the sweep"
        out.append(row)
    return {"model": model.name, "criterion_g": 0.12, "n_points": len(rows), "surfaces": out,
            "source": "sweep results folder", "runs": len(rows)}


def _limits_section(data: ReportData, model, progress) -> None:
    s = data.settings
    if s.sweep is not None:
        data.doc["limits"] = _limits_from_sweep(data, model)
        return
    lv = s.level()
    case = Case(model=s.model, element_kind=s.element_kind, freeplay_deg=s.freeplay_deg, duration_s=s.duration_s,
                hinge_moment_limit_nm=s.hinge_moment_limit_nm)
    kw = dict(surfaces=list(s.surfaces), combined=len(s.surfaces) > 1, workers=s.workers, progress=progress)
    if data.aircraft:
        doc = jobs.limits(case, points=s.limits_points, altitude_step_ft=s.limits_altitude_step_ft, **kw)
    else:
        speeds = data.doc["flutter"]["limits_speeds_m_s"]
        doc = jobs.limits(case, speeds=speeds, **kw)
        doc["speeds_m_s"] = list(speeds)
    doc.pop("time_s", None)
    data.doc["limits"] = doc


def _airspeed_flutter_section(data: ReportData, model) -> None:
    """p-k over airspeed at nominal and zero hinge stiffness (models without an envelope)."""
    s = data.settings
    lo, hi = env.speed_range(model)
    speeds = np.linspace(max(lo, 0.02 * hi, 0.5), hi, 120)
    nom, dnom = jobs.flutter(s.model, speeds, element_kind=s.element_kind)
    free, dfree = jobs.flutter(s.model, speeds, hinge_stiffness_factor=0.0, element_kind=s.element_kind)
    for d in (dnom, dfree):
        d.pop("vg_table", None)
    vf = dnom["flutter_speed_m_s"]
    top = hi if vf is None else min(hi, 0.95 * vf)
    n = s.level()["airfoil_speeds"]
    limit_speeds = [float(v) for v in np.round(np.linspace(max(lo, 0.1 * hi), top, n), 4)]
    data.doc["flutter"] = {"kind": "airspeed", "speeds_m_s": [float(v) for v in speeds],
                           "nominal": dnom, "zero_hinge_stiffness": dfree, "limits_speeds_m_s": limit_speeds,
                           "note": "speeds of the allowable-freeplay table: up to 0.95 x the nominal flutter speed "
                                   "(above it the linear system flutters: no freeplay LCO)"}
    data.objects["flutter"] = (nom, free)


def _map_section(data: ReportData, model, progress) -> None:
    s = data.settings
    maps = {}
    for i, surf in enumerate(s.surfaces):
        d = jobs.envelope_map(s.model, surf, 0.0, s.map_altitude_step_ft, s.element_kind)
        maps[surf] = d
        if progress is not None:
            progress(i + 1, len(s.surfaces))
    data.doc["flutter"] = {"kind": "envelope", "altitude_step_ft": s.map_altitude_step_ft, "maps": maps}


def _critical_section(data: ReportData, model, progress) -> None:
    """At each surface's critical point: the run at its allowable freeplay, the describing function and
    time-domain runs around it, and (aircraft) matched-point V-g/V-f at nominal and zero stiffness."""
    from .study import SweepPoint
    s = data.settings
    lv = s.level()
    out, objs = {}, {}
    rows = data.doc["limits"]["surfaces"]
    for k, r in enumerate(rows):
        surf, allow = r["surface"], r.get("allowable_freeplay_deg")
        if allow is None or r.get("speed_m_s") is None:
            out[surf] = {"surface": surf, "note": "no LCO at the points of the table: no critical point"}
            continue
        fp = float(allow)
        if data.aircraft:
            mach, alt = float(r["mach"]), float(r["altitude_ft"])
            run = jobs.lco(Case(model=s.model, element_kind=s.element_kind, surface=surf, freeplay_deg=fp, mach=mach,
                                altitude_ft=alt, duration_s=s.duration_s, hinge_moment_limit_nm=s.hinge_moment_limit_nm))
            machs = sorted(set(jobs.aircraft_sweep_machs(model, alt, lv["df_points"])) | {mach})
            curve, ddoc = jobs.df(s.model, fp, mach=machs, altitude_ft=alt, surface=surf, element_kind=s.element_kind)
            td_machs = [float(x) for x in np.round(np.linspace(machs[0], machs[-1], lv["td_points"]), 6)]
            td = []
            for m_td in td_machs:
                j = jobs.lco(Case(model=s.model, element_kind=s.element_kind, surface=surf, freeplay_deg=fp,
                                  mach=m_td, altitude_ft=alt, duration_s=s.duration_s))
                td.append(j)
            nom, dn = jobs.matched_flutter(s.model, mach, alt, None, 1.0, s.element_kind)
            free, dz = jobs.matched_flutter(s.model, mach, alt, surf, 0.0, s.element_kind)
            studies = []
            for mf, sf in ((nom, None), (free, surf)):
                studies.append(jobs.MatchedFlutterStudy(pk=mf.pk, statespace=[],
                                                        stiffness_ratios=np.array(list(mf.factors.values())),
                                                        density_kg_m3=mf.density_kg_m3, mach=mf.gaf_mach,
                                                        matched=mf, surface=sf))
            for d in (dn, dz):
                d.pop("vg_table", None)
            flutter_doc = {"nominal": dn, "zero_hinge_stiffness": dz}
            where = {"mach": mach, "altitude_ft": alt}
            grids = {"df_machs": machs, "td_machs": td_machs}
        else:
            v = float(r["speed_m_s"])
            run = jobs.lco(Case(model=s.model, element_kind=s.element_kind, surface=surf, freeplay_deg=fp, speed_m_s=v,
                                duration_s=s.duration_s, hinge_moment_limit_nm=s.hinge_moment_limit_nm))
            lim_speeds = data.doc["flutter"]["limits_speeds_m_s"]
            dspeeds = sorted(set(np.round(np.linspace(lim_speeds[0], data.doc["flutter"]["speeds_m_s"][-1],
                                                      4 * lv["df_points"]), 4).tolist()) | {v})
            curve, ddoc = jobs.df(s.model, fp, speeds=dspeeds, surface=surf, element_kind=s.element_kind)
            td_speeds = [float(x) for x in np.round(np.linspace(lim_speeds[0], lim_speeds[-1], lv["td_points"]), 4)]
            _, sdoc = jobs.sweep(Case(model=s.model, element_kind=s.element_kind, surface=surf, freeplay_deg=fp,
                                      duration_s=s.duration_s), td_speeds)
            td = sdoc["rows"]
            studies = list(data.objects["flutter"])
            flutter_doc = None
            where = {"speed_m_s": v}
            grids = {"df_speeds_m_s": dspeeds, "td_speeds_m_s": td_speeds}
        doc = run.doc
        sweep_pts = []
        td_rows = []
        for j in td:
            d = j.doc if hasattr(j, "doc") else j
            amp = d.get("hinge_amplitude_deg")
            sweep_pts.append(SweepPoint(float(d["speed_m_s"]), d["status"],
                                        math.radians(amp) if amp is not None else float("nan"),
                                        float(d.get("frequency_hz") or float("nan")),
                                        d.get("acceleration_rms_g")))
            td_rows.append({k2: d.get(k2) for k2 in ("mach", "altitude_ft", "speed_m_s", "status",
                                                      "hinge_amplitude_deg", "frequency_hz", "acceleration_rms_g")})
        at = [p for p in ddoc["points"] if abs(p["speed_m_s"] - run.doc["speed_m_s"]) <= 1e-6 * max(1.0, p["speed_m_s"])]
        stable = [p for p in at if p["stable"]]
        out[surf] = {"surface": surf, **where, "freeplay_deg": fp, "run": doc, "df": ddoc, "df_at_point": at,
                     "df_stable_amplitude_deg": [p["amplitude_deg"] for p in stable],
                     "time_domain_points": td_rows, "flutter": flutter_doc, "grids": grids}
        objs[surf] = {"lco": run.study, "df": curve, "sweep": sweep_pts, "flutter": tuple(studies)}
        if progress is not None:
            progress(k + 1, len(rows))
    data.doc["critical"] = out
    data.objects["critical"] = objs


# ---------------------------------------------------------------- validation
#: rows never run by a report: the RFA gate rows (section 1 computes this model's gate itself, for this model only;
#: the rows' function runs every model's gate)
NOT_RUN = ("rfa-gate-",)
#: expected cost [s] of a row function (by its first row's name), measured with ``freeplay validate --only NAME``
#: on the 2-core development machine under a load average of about 9 (other rows: :data:`UNKNOWN_COST_S`); a row
#: runs only if its expected cost fits in what is left of the report's validation budget
EXPECTED_COST_S = {"airfoil-flutter-speed": 1.1, "airfoil-flutter-speed-free": 0.8, "airfoil-modes": 0.01,
                   "airfoil-rfa-vs-jones": 0.1, "airfoil-lco-6.453": 1.1, "airfoil-lco-10.3": 0.3,
                   "airfoil-lco-17.447": 0.3, "method-identity": 0.7, "homogeneity": 0.1, "df-vs-time-domain": 0.4,
                   "dlm-vs-theodorsen": 45.0, "spline-rigid-body": 0.3, "fm-frequencies": 0.1,
                   "bush-vs-actuator-mac": 0.7, "backup-stiffness-identification": 0.4, "vla-method-identity": 7.0,
                   "vla-homogeneity": 59.0, "vla-df-vs-time-domain": 2.4}
UNKNOWN_COST_S = 30.0


def relevant_validation_rows(model) -> list[str]:
    """Names of the validation rows (:data:`freeplay_app.validation.ROWS`) that bear on ``model``."""
    from . import validation
    name = model.name
    kind = model.meta.get("kind")
    names = list(validation.ROWS)
    if kind == "airfoil" or name.startswith("airfoil"):
        pick = [n for n in names if n.startswith(("airfoil-", "rfa-gate-airfoil"))
                or n in ("method-identity", "homogeneity", "df-vs-time-domain")]
    elif name.startswith("vla"):
        pick = [n for n in names if n.startswith(("vla-", "fm-", f"rfa-gate-{name}"))
                or n in ("bush-vs-actuator-mac", "backup-stiffness-identification", "dlm-vs-theodorsen",
                         "spline-rigid-body")]
    elif name.startswith("agard"):
        pick = [n for n in names if n.startswith(("agard", "rfa-gate-agard"))]
    else:
        pick = [n for n in names if n.startswith(("nastran-", "bah-", "rfa-gate-bah"))] \
            if model.meta.get("source") == "nastran-import" else []
    return pick


def _validation_section(data: ReportData, model) -> None:
    from . import validation
    budget = data.settings.level()["validation_budget_s"]
    names = relevant_validation_rows(model)
    rows, seen, spent = {}, set(), 0.0
    skipped = []
    for n in names:
        fn = validation.ROWS[n]
        if fn in seen:
            continue
        seen.add(fn)
        group = [m for m in names if validation.ROWS[m] is fn]
        if n.startswith(NOT_RUN):
            skipped += [(m, "not run by the report" + (" (the RFA gate of this model is section 1)"
                                                        if m.startswith("rfa-gate-") else
                                                        " (costs tens of seconds; see docs/validation.md)"))
                        for m in group]
            continue
        cost = EXPECTED_COST_S.get(group[0], UNKNOWN_COST_S)
        if spent + cost > budget:
            skipped += [(m, f"not run: expected to take about {cost:g} s, more than is left of the report's "
                            f"validation budget of {budget:g} s (a full report runs it)") for m in group]
            continue
        t0 = time.perf_counter()
        try:
            got = fn()
        except Exception as exc:       # a failing row is reported as such, not hidden
            got = []
            skipped += [(m, f"error: {type(exc).__name__}: {exc}") for m in group]
        dt = time.perf_counter() - t0
        spent += dt
        for r in got:
            if r.name in group:
                d = r.as_dict()
                d.pop("details", None)
                rows[r.name] = {**d, "run": True, "time_s": dt}
    out = []
    for n in names:
        if n in rows:
            out.append(rows[n])
    for n, why in skipped:
        out.append({"name": n, "run": False, "passed": None, "note": why,
                    "command": f"freeplay validate --only {n} --json"})
    data.doc["validation"] = {"budget_s": budget, "spent_s": spent, "rows": out,
                              "n_run": sum(1 for r in out if r["run"]),
                              "n_passed": sum(1 for r in out if r["run"] and r["passed"])}


def _provenance(data: ReportData, model, out: str) -> None:
    import datetime
    import platform

    from solver.rfa_gate import model_fingerprint
    data.doc["provenance"] = {
        "generated_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S"),
        "code_version": code_version(), "python": platform.python_version(),
        "numpy": np.__version__, "scipy": __import__("scipy").__version__,
        "model": model.name, "model_fingerprint": model_fingerprint(model),
        "settings": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(data.settings).items()},
        "bounds": data.settings.level(), "quick": data.settings.quick,
        "command": command_line(data.settings, out, data.aircraft),
    }


def code_version() -> str:
    """The package version and, in a git checkout, the commit (``+dirty`` with local changes), as text
    (:func:`freeplay_app.core.results.code_version`, the one the sweep manifests record)."""
    from .core.results import code_version as _version
    v = _version()
    return f"{v['package'] or 'unknown'}" + (f" (git {v['commit']})" if v.get("commit") else "")


# ---------------------------------------------------------------- all of it
def compute(settings: ReportSettings, progress: Callable | None = None, out: str = "report.html") -> ReportData:
    """Every section's numbers and result objects.

    ``progress(done, total, phase)`` is called between jobs (a :class:`freeplay_app.core.work.Task`'s
    ``report`` fits, and cancels the report at the next job).
    """
    model = load(settings.model, settings.element_kind)
    if not model.elements:
        raise ValueError(f"--model: {model.name} has no nonlinear element: a clearance report needs one")
    settings = settings_for(settings, model)
    aircraft = env.has_envelope(model) and model.meta.get("kind") == "aircraft"
    steps = plan(settings, model)
    total = sum(n for _, n in steps)
    done = [0]
    data = ReportData(settings, aircraft)
    data.doc["plan"] = [{"job": j, "size": n} for j, n in steps]

    def step(name, size, fn, *args, inner=False):
        t0 = time.perf_counter()
        base = done[0]
        if progress is not None:
            progress(base, total, name)
        sub = None
        if inner and progress is not None:
            def sub(d, t):
                progress(base + size * d / max(t, 1), total, name)
        fn(*args, sub) if inner else fn(*args)
        done[0] = base + size
        data.timings_s[name] = time.perf_counter() - t0

    sizes = dict(steps)
    step("model summary", 1, _model_section, data, model)
    if aircraft:
        step("allowable freeplay", sizes.get("allowable freeplay", 1), _limits_section, data, model, inner=True)
        map_step = next(k for k in sizes if k.startswith("flutter map"))
        step(map_step, sizes[map_step], _map_section, data, model, inner=True)
    else:
        step("flutter", 2, _airspeed_flutter_section, data, model)
        step("allowable freeplay", sizes.get("allowable freeplay", 1), _limits_section, data, model, inner=True)
    step("critical points", sizes["critical points"], _critical_section, data, model, inner=True)
    crit = sorted((c["freeplay_deg"], c["run"].get("gaf_mach")) for c in data.doc["critical"].values() if "run" in c)
    step("RFA gate", 1, _rfa_section, data, model, [m for _, m in crit if m is not None])
    step("validation", 1, _validation_section, data, model)
    _provenance(data, model, out)
    data.doc["timings_s"] = dict(data.timings_s)
    if progress is not None:
        progress(total, total, "done")
    return data
