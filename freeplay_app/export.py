"""Exports of a study: CSV time histories, CSV summary, standalone HTML of the plots.

The CSV functions only need NumPy; :func:`plots_html` imports Bokeh when
called.  Column names carry their units.
"""
from __future__ import annotations

import csv
import io
import json
import math

import numpy as np

from solver.lco import G0

__all__ = ["time_history_csv", "summary_rows", "summary_csv", "plots_html", "export_filename", "limits_csv",
           "modal_extremes_csv", "LIMITS_CSV_COLUMNS"]


def _unit_tag(unit: str) -> str:
    return unit.replace("^", "").replace("/", "_").replace("·", "").replace(" ", "") or "1"


def _hinge_rates(lco) -> np.ndarray:
    ss = lco.result.state_space
    rows = np.array([ss.state_row(e.hinge_row, derivative=1) for e in ss.model.elements]).reshape(-1, ss.n_states)
    return rows @ lco.result.x


def time_history_csv(lco) -> str:
    """CSV of a run's time histories.

    Columns: ``t_s``; per element ``hinge_<name>_deg`` and
    ``hinge_rate_<name>_deg_s``; every model output ``<name>_<unit>`` (SI);
    the acceleration criterion outputs again in g (``<name>_g``).
    """
    res = lco.result
    cols = {"t_s": res.t}
    rates = _hinge_rates(lco)
    for i, nm in enumerate(res.element_names):
        cols[f"hinge_{nm}_deg"] = np.rad2deg(res.hinge[i])
        cols[f"hinge_rate_{nm}_deg_s"] = np.rad2deg(rates[i])
    for o in lco.model.outputs:
        cols[f"{o.name}_{_unit_tag(o.unit)}"] = res.output(o.name)
    for nm in lco.acceleration_outputs:
        cols[f"{nm}_g"] = res.output(nm) / G0
    buf = io.StringIO()
    buf.write(",".join(cols) + "\n")
    np.savetxt(buf, np.column_stack(list(cols.values())), delimiter=",", fmt="%.9g")
    return buf.getvalue()


def _flatten(prefix: str, value, rows: list) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, rows)
    elif isinstance(value, (list, tuple)):
        rows.append((prefix, json.dumps(value, default=float)))
    elif isinstance(value, float) and not math.isfinite(value):
        rows.append((prefix, str(value)))
    else:
        rows.append((prefix, "" if value is None else value))


def summary_rows(lco, flutter_nominal=None, flutter_free=None, settings: dict | None = None) -> list[tuple]:
    """(key, value) rows: the app settings, the run summary and the flutter speeds."""
    rows: list = []
    if settings:
        _flatten("settings", settings, rows)
    if lco is not None:
        _flatten("run", lco.summary(), rows)
    for tag, fl in (("flutter_nominal", flutter_nominal), ("flutter_zero_hinge_stiffness", flutter_free)):
        if fl is not None:
            f = fl.flutter
            rows.append((f"{tag}.speed_m_s", "" if f is None else f.speed_m_s))
            rows.append((f"{tag}.frequency_hz", "" if f is None else f.frequency_hz))
    return rows


def summary_csv(lco, flutter_nominal=None, flutter_free=None, settings: dict | None = None) -> str:
    """CSV (``key,value``) of :func:`summary_rows`."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["key", "value"])
    w.writerows(summary_rows(lco, flutter_nominal, flutter_free, settings))
    return buf.getvalue()


def plots_html(lco, flutter_nominal=None, flutter_free=None, df_curve=None, sweep=None,
               title: str = "Freeplay LCO study") -> str:
    """Standalone HTML (Bokeh resources inlined, works offline) of every plot of the study: the page's
    figures (:class:`freeplay_app.figures.StudyFigures`), drawn once with these results."""
    from bokeh.embed import file_html
    from bokeh.resources import INLINE

    from .figures import StudyFigures
    figs = StudyFigures(None if lco is None else lco.model)
    figs.set_run(lco)
    figs.set_df(df_curve)
    figs.set_sweep(sweep)
    figs.set_flutter(flutter_nominal, flutter_free)
    return file_html(figs.layout(), INLINE, title)


def export_filename(lco, what: str, ext: str) -> str:
    """File name like ``airfoil-thesis_V17.45_time.csv``."""
    if lco is None:
        return f"freeplay_{what}.{ext}"
    return f"{lco.model.name}_V{lco.speed_m_s:.2f}_{what}.{ext}"


#: columns of the allowable-freeplay CSV: (row key, CSV header with unit)
LIMITS_CSV_COLUMNS = (("element_kind", "element_kind"), ("surface", "surface"), ("elements", "elements_or_freeplays"),
                      ("allowable_freeplay_deg", "allowable_freeplay_deg"), ("mach", "critical_mach"),
                      ("altitude_ft", "critical_altitude_ft"), ("seat_accel_rms_g", "seat_accel_rms_g_at_run_freeplay"),
                      ("frequency_hz", "lco_frequency_hz"), ("note", "note"))


def limits_csv(rows: list[dict]) -> str:
    """CSV of the app's allowable-freeplay table (:class:`freeplay_app.limits_view.LimitsTable` rows).

    One row per element kind × surface (and combined method); empty cells
    where a value does not exist (no LCO anywhere: no allowable freeplay).
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([h for _, h in LIMITS_CSV_COLUMNS])
    for r in rows:
        w.writerow(["" if r.get(k) is None else r.get(k) for k, _ in LIMITS_CSV_COLUMNS])
    return buf.getvalue()


def modal_extremes_csv(rows: list[dict]) -> str:
    """CSV of the bush-vs-actuator modal extremes table (thesis Table 5.2; modal units)."""
    buf = io.StringIO()
    if not rows:
        return "mode\n"
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()
