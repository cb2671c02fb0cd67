"""Tolerance studies: the allowable freeplay as a band over stiffness, damping … tolerance cases.

A clearance table gives one allowable freeplay per surface for the nominal
aircraft.  Hinge stiffness (an actuator's rod and back-up structure),
structural damping and mass balance are known to a tolerance only; a
*tolerance study* is a sweep (:mod:`freeplay_app.core.sweep`) whose points
are the envelope × the surfaces × the tolerance cases (case fields such as
``hinge_stiffness_factor`` 0.8/1.0/1.2 and ``structural_damping`` 0 … 0.03)
with the ``allowable`` analysis.  :func:`tolerance_band` turns its rows into,
per surface,

* the allowable freeplay of each tolerance case: the minimum over the
  envelope points (as in ``freeplay limits``), with its critical point;
* the band over the cases: min / median / max [deg], the case that gives the
  minimum (the design value is the minimum), and how many cases have no LCO
  at any point (no limit; left out of the band and counted).

A point that failed (``status`` ≠ ``"ok"``) makes its case unable to vouch
for a limit: the case is listed under ``failed_cases`` and left out of the
band, never silently dropped.  :func:`tolerance_study` runs a definition on
the sweep engine (:func:`freeplay_app.core.engine.run_sweep`) and returns
the band.  Mass-balance tolerances need a model parameter that the case
layer does not have yet (the models carry one mass distribution): not
covered.
"""
from __future__ import annotations

import math
import statistics
from typing import Mapping

__all__ = ["TOLERANCE_FIELDS", "tolerance_band", "tolerance_study"]

#: the case fields a tolerance case may vary (case layer: :class:`~freeplay_app.core.case.Case`)
TOLERANCE_FIELDS = ("hinge_stiffness_factor", "structural_damping")
_DEFAULTS = {"hinge_stiffness_factor": 1.0, "structural_damping": 0.0}


def _case_key(row: Mapping, fields: tuple) -> tuple:
    return tuple((f, _DEFAULTS.get(f) if row.get(f) is None else row.get(f)) for f in fields)


def tolerance_band(rows: list, fields: tuple = TOLERANCE_FIELDS) -> dict:
    """The allowable-freeplay band per surface over the tolerance cases of sweep ``rows``.

    Parameters
    ----------
    rows : list of dict
        Sweep rows (:class:`~freeplay_app.core.engine.SweepRun` ``.rows``) of the ``allowable`` analysis:
        ``surface``, the tolerance fields, the point (``mach``, ``altitude_ft`` or ``speed_m_s``),
        ``status`` and ``allowable_freeplay_deg`` [deg] (``None``: no LCO at that point).
    fields : tuple of str
        The case fields that make a tolerance case (absent: the nominal value).

    Returns
    -------
    dict
        Surface → ``{"cases": [{"case": {field: value}, "allowable_freeplay_deg", "critical": point,
        "points"}], "min_deg", "median_deg", "max_deg", "min_case", "cases_without_lco", "failed_cases"}``
        (the band over the cases with a limit; ``None`` when none has one).
    """
    if not rows:
        raise ValueError("rows: a tolerance band needs the rows of a sweep, got none")
    for f in fields:
        if f not in TOLERANCE_FIELDS:
            raise ValueError(f"fields: {f!r} is not a tolerance field; allowed: {list(TOLERANCE_FIELDS)}")
    by: dict = {}
    for r in rows:
        if "allowable_freeplay_deg" not in r:
            raise ValueError("rows: need the allowable analysis' output allowable_freeplay_deg")
        surf = r.get("surface") or r.get("element") or "(the model's element)"
        by.setdefault(surf, {}).setdefault(_case_key(r, fields), []).append(r)
    out = {}
    for surf, cases in by.items():
        res, failed = [], []
        for key, pts in cases.items():
            case = dict(key)
            bad = [p for p in pts if p.get("status", "ok") != "ok"]
            if bad:
                failed.append({"case": case, "failed_points": len(bad), "error": bad[0].get("error")})
                continue
            lim = [p for p in pts if p["allowable_freeplay_deg"] is not None
                   and math.isfinite(p["allowable_freeplay_deg"])]
            crit = min(lim, key=lambda p: p["allowable_freeplay_deg"]) if lim else None
            res.append({"case": case, "points": len(pts),
                        "allowable_freeplay_deg": None if crit is None else crit["allowable_freeplay_deg"],
                        "critical": None if crit is None else {k: crit.get(k) for k in
                                                               ("mach", "altitude_ft", "speed_m_s")}})
        vals = [c for c in res if c["allowable_freeplay_deg"] is not None]
        a = [c["allowable_freeplay_deg"] for c in vals]
        low = min(vals, key=lambda c: c["allowable_freeplay_deg"]) if vals else None
        out[surf] = {"cases": res, "min_deg": min(a) if a else None,
                     "median_deg": statistics.median(a) if a else None, "max_deg": max(a) if a else None,
                     "min_case": None if low is None else low["case"],
                     "cases_without_lco": len(res) - len(vals), "failed_cases": failed}
    return out


def tolerance_study(definition, results_dir=None, **engine_kw) -> dict:
    """Run a tolerance sweep (a :class:`~freeplay_app.core.sweep.SweepDefinition` or a TOML path) and band it.

    ``engine_kw``: :func:`~freeplay_app.core.engine.run_sweep`'s ``scheduler``, ``client``, ``workers``,
    ``progress``, ``serial``.  Returns ``{"bands": tolerance_band(...), "run": SweepRun.summary()}``.
    """
    from . import sweep
    from .engine import run_sweep
    defn = sweep.load(definition) if not isinstance(definition, sweep.SweepDefinition) else definition
    if "allowable" not in defn.analyses:
        raise ValueError(f"analyses: a tolerance study needs 'allowable', got {list(defn.analyses)}")
    run = run_sweep(defn, results_dir, **engine_kw)
    fields = tuple(f for f in TOLERANCE_FIELDS
                   if f in defn.grid or any(f in c for c in defn.cases) or f in defn.base)
    return {"bands": tolerance_band(run.rows, fields or TOLERANCE_FIELDS), "run": run.summary()}
