"""Maps of sweep results: any numeric output over Mach × altitude, with the zero-stiffness flutter regions on top.

``freeplay sweep sweep.toml --plot map.html`` writes :func:`map_html`; the
app's envelope view draws :func:`sweep_map` (one panel).  A sweep whose rows
vary in more than the flight point (e.g. one row per surface and point)
gets one panel per combination of the other varying case fields
(:func:`panels`).  The flutter regions are the points where the surface flutters
at zero hinge stiffness: from the sweep's own ``flutters`` column (analysis
``flutter_margin``) or, if it has none, from a flutter map given by the caller
(:func:`freeplay_app.core.jobs.envelope_map` rows).
"""
from __future__ import annotations

import math
from typing import Callable

import holoviews as hv
import holoviews.plotting.bokeh  # noqa: F401  (registers the Bokeh backend)
import numpy as np

from .core.sweep import CASE_FIELDS, COMMON_OUTPUTS, OUTPUT_TYPES
from .plots import ALTITUDE, MACH           # the envelope axes of the app's map (and the Bokeh backend)

__all__ = ["map_outputs", "panels", "sweep_map", "sweep_map_layout", "map_html", "output_label", "flutter_for_model", "heat_layer",
           "grid_cell", "MAX_PANELS"]

#: the most panels of one map file (one per combination of the other varying case fields)
MAX_PANELS = 12
_UNITS = (("_deg", "deg"), ("_g", "g"), ("_m_s", "m/s"), ("_hz", "Hz"), ("_nm", "N m"), ("_s", "s"),
          ("_kg_m3", "kg/m^3"))
_NOT_PANEL = {"mach", "altitude_ft", "model", "element_kind", "point_id", "point_index"}


#: labels that the column name alone would mislead (the allowable analysis' run outputs are at its freeplay δ0)
_LABELS = {"flutter_margin": "flutter margin (Vf/V - 1)",
           "allowable_seat_accel_rms_g": "RMS seat acceleration at the run freeplay (g)",
           "allowable_hinge_amplitude_deg": "LCO hinge amplitude at the run freeplay (deg)",
           "allowable_frequency_hz": "LCO frequency at the run freeplay (Hz)",
           "allowable_hinge_moment_nm": "LCO hinge moment at the run freeplay (N m)"}


def output_label(name: str) -> str:
    """A label with its unit: ``allowable_freeplay_deg`` → ``allowable freeplay (deg)``."""
    if name in _LABELS:
        return _LABELS[name]
    for suffix, unit in _UNITS:
        if name.endswith(suffix):
            return f"{name[:-len(suffix)].replace('_', ' ')} ({unit})"
    return name.replace("_", " ")


def map_outputs(rows: list[dict]) -> list[str]:
    """The numeric outputs of ``rows`` a map can colour (with at least one finite value; not the flight condition)."""
    if not rows:
        return []
    out = []
    for k in rows[0]:
        if OUTPUT_TYPES.get(k) in ("float64", "int64") and k not in COMMON_OUTPUTS:
            if any(isinstance(r.get(k), (int, float)) and not isinstance(r.get(k), bool) and math.isfinite(r[k])
                   for r in rows):
                out.append(k)
    return out


def panels(rows: list[dict]) -> dict:
    """Rows grouped by the other varying case fields: ``{label: rows}`` (one group ``""`` if none vary)."""
    keys = [k for k in CASE_FIELDS if k not in _NOT_PANEL and len({repr(r.get(k)) for r in rows}) > 1]
    groups: dict = {}
    for r in rows:
        label = ", ".join(f"{k} {r.get(k)}" for k in keys)
        groups.setdefault(label, []).append(r)
    return groups


def _cell(values) -> float:
    v = np.unique(np.round(np.asarray(values, float), 9))
    d = np.diff(v)
    return float(d[d > 0].min()) if d.size and (d > 0).any() else 0.0


def grid_cell(points) -> tuple[float, float]:
    """The cell of a Mach × altitude grid: (Mach step, altitude step [ft]), the smallest spacing of ``points``
    (dicts or objects with ``mach``/``flight_mach`` and ``altitude_ft``; 0.1 / 2500 ft where one value only)."""
    def get(p, k):
        return p.get(k) if isinstance(p, dict) else getattr(p, k, None)
    ms, hs = [], []
    for p in points:
        m = get(p, "flight_mach")                # a solver.limits.FlightPoint: its envelope Mach
        m = get(p, "mach") if m is None else m
        if m is not None:
            ms.append(m)
        if get(p, "altitude_ft") is not None:
            hs.append(get(p, "altitude_ft"))
    return (_cell(ms) if ms else 0.0) or 0.1, (_cell(hs) if hs else 0.0) or 2500.0


def _cells(pts: list[dict], output: str, cell: tuple | None = None) -> tuple[list, list]:
    """(cells with a finite value, cells without) of rows with ``mach``/``altitude_ft``: ``(x0, y0, x1, y1, value,
    mach, altitude_ft, note)``, each cell the grid step wide (``cell`` = (Mach step, altitude step [ft]) of the
    whole grid, default: from ``pts``, which may be a grid's first points only)."""
    dm, dh = cell if cell is not None else grid_cell(pts)
    good, bad = [], []
    for r in pts:
        v = r.get(output)
        box = (r["mach"] - dm / 2, r["altitude_ft"] - dh / 2, r["mach"] + dm / 2, r["altitude_ft"] + dh / 2)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            good.append((*box, float(v), r["mach"], r["altitude_ft"], r.get("status") or ""))
        else:
            bad.append((*box, np.nan, r["mach"], r["altitude_ft"], r.get("error") or r.get("status") or "no value"))
    return good, bad


def heat_layer(rows: list[dict], output: str | None, cell: tuple | None = None) -> hv.Rectangles:
    """The heat cells of ``output`` alone (one element of a fixed structure, empty for ``output=None``): the
    layer the app's envelope view draws under its flutter map (``cell``: as for :func:`grid_cell`)."""
    pts = [r for r in rows if r.get("mach") is not None and r.get("altitude_ft") is not None] if output else []
    good, _ = _cells(pts, output, cell) if output else ([], [])
    label = output_label(output) if output else "sweep output"
    vd = [hv.Dimension("value", label=label), "m", "h", "note"]
    return hv.Rectangles(good, [MACH, ALTITUDE, "x1", "y1"], vd).opts(
        color=hv.dim("value"), cmap="RdBu" if output == "flutter_margin" else "viridis", colorbar=bool(good),
        line_color="white", line_width=0.5, alpha=0.85, tools=["hover"], clabel=label,
        hover_tooltips=[("Mach", "@m"), ("altitude (ft)", "@h"), (label, "@value")])


def sweep_map(rows: list[dict], output: str, boundary=None, flutter: list | None = None, title: str = "") -> hv.Overlay:
    """Heat map of ``output`` over Mach × altitude [ft] with the zero-stiffness flutter regions on top.

    Parameters
    ----------
    rows : list of dict
        Sweep rows with ``mach``, ``altitude_ft`` and ``output`` (a failed point or a missing value: grey).
    output : str
        The numeric output to colour.
    boundary : list of [mach, altitude_ft], optional
        The envelope polygon.
    flutter : list of dict, optional
        ``{"mach", "altitude_ft", "flutters"}`` rows (default: ``rows``' own ``flutters``, if any).
    title : str
    """
    pts = [r for r in rows if r.get("mach") is not None and r.get("altitude_ft") is not None]
    if not pts and rows:
        raise ValueError("plot: the sweep's points have no Mach and altitude (an envelope sweep maps); "
                         "give [envelope] or grid mach and altitude_ft")
    good, bad = _cells(pts, output)
    vd = [hv.Dimension(output, label=output_label(output)), "m", "h", "note"]
    tips = [("Mach", "@m"), ("altitude (ft)", "@h"), (output_label(output), f"@{{{output}}}"), ("", "@note")]
    cmap = "RdBu" if output == "flutter_margin" else "viridis"
    layers = [hv.Rectangles(good, [MACH, ALTITUDE, "x1", "y1"], vd).opts(
        color=hv.dim(output), cmap=cmap, colorbar=True, line_color="white", line_width=0.5, tools=["hover"],
        hover_tooltips=tips, clabel=output_label(output))]
    if bad:
        layers.append(hv.Rectangles(bad, [MACH, ALTITUDE, "x1", "y1"], vd,
                                    label="no value (e.g. no LCO) or failed").opts(
            color="#bbbbbb", line_color="white", tools=["hover"], hover_tooltips=tips))
    if boundary is not None and len(boundary):
        b = np.asarray(boundary, float)
        layers.append(hv.Path([{"mach": b[:, 0], "altitude_ft": b[:, 1]}], [MACH, ALTITUDE], label="envelope").opts(
            color="#1f4e79", line_width=2))
    fl = flutter if flutter is not None else [r for r in pts if r.get("flutters") is not None]
    hot = [(p["mach"], p["altitude_ft"]) for p in fl if p.get("flutters")]
    layers.append(hv.Points(hot, [MACH, ALTITUDE], label="flutters at zero hinge stiffness").opts(
        color="#d62728", marker="x", size=14, line_width=3))
    return hv.Overlay(layers).opts(
        hv.opts.Overlay(title=title or output_label(output), xlabel="Mach", ylabel="altitude (ft)", show_grid=True,
                        legend_position="bottom", width=560, height=420))


def sweep_map_layout(rows: list[dict], output: str, boundary=None,
                     flutter_for: Callable | None = None) -> hv.Layout:
    """One :func:`sweep_map` per panel (:func:`panels`); ``flutter_for(panel_rows)`` gives a panel's flutter rows
    when the sweep has no ``flutters`` column."""
    groups = panels(rows)
    if len(groups) > MAX_PANELS:
        raise ValueError(f"plot: {len(groups)} panels (combinations of the varying case fields other than Mach "
                         f"and altitude) exceed the limit of {MAX_PANELS}; map a smaller sweep")
    maps = []
    for label, rs in groups.items():
        fl = None
        if not any(r.get("flutters") is not None for r in rs) and flutter_for is not None:
            fl = flutter_for(rs)
        maps.append(sweep_map(rs, output, boundary, fl, title=f"{output_label(output)}{': ' + label if label else ''}"))
    return hv.Layout(maps).cols(2)


def map_html(rows: list[dict], output: str, boundary=None, flutter_for: Callable | None = None,
             title: str = "Sweep map") -> str:
    """Standalone HTML (Bokeh resources inlined, works offline) of :func:`sweep_map_layout`."""
    from bokeh.embed import file_html
    from bokeh.resources import INLINE
    numeric = [k for k in (rows[0] if rows else {}) if OUTPUT_TYPES.get(k) in ("float64", "int64")]
    if output not in numeric:
        raise ValueError(f"plot output must be one of {numeric} (the sweep's numeric outputs), got {output!r}")
    layout = sweep_map_layout(rows, output, boundary, flutter_for)
    return file_html(hv.render(layout, backend="bokeh"), INLINE, title)


def flutter_for_model(model_ref: str, element_kind: str | None = None, altitude_step_ft: float = 2500.0) -> Callable:
    """``flutter_for(panel_rows)``: the zero-stiffness flutter map (:func:`freeplay_app.core.jobs.envelope_map`)
    of the panel's surface (``all`` if the rows name none), computed once per surface."""
    from .core import jobs
    cache: dict = {}

    def flutter_for(rs: list[dict]):
        surface = rs[0].get("surface") or "all"
        if surface not in cache:
            cache[surface] = jobs.envelope_map(model_ref, surface, 0.0, altitude_step_ft, element_kind)["points"]
        return cache[surface]
    return flutter_for

