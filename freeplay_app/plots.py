"""HoloViews plots of the aircraft views: the envelope map and the bush-vs-actuator comparison.

Pure functions from results to HoloViews elements with labelled axes and
units (angles in degrees, accelerations in g; the result objects stay SI).
The study's own plots (hinge rotation, acceleration, phase portraits, the
LCO-amplitude overlay, V-g/V-f) are Bokeh figures updated in place:
:mod:`freeplay_app.figures`, with their columns from :mod:`freeplay_app.plot_data`.

Plots
-----
* :func:`envelope_map_plot`, :func:`current_envelope_point` — the envelope with the zero-stiffness flutter map.
* :func:`comparison_hinge_plot`, :func:`comparison_acceleration_plot` — bush vs actuator.
"""
from __future__ import annotations

import holoviews as hv
import holoviews.plotting.bokeh  # noqa: F401  (registers the Bokeh backend)
import numpy as np

from solver.lco import G0

from .plot_data import TITLE_SIZE, flutter_speeds_text  # noqa: F401  (flutter_speeds_text: the page's header)

__all__ = ["MACH", "ALTITUDE", "KIND_COLORS", "envelope_map_plot", "current_envelope_point",
           "comparison_hinge_plot", "comparison_acceleration_plot", "flutter_speeds_text"]

hv.Store.set_current_backend("bokeh")

MACH = hv.Dimension("mach", label="Mach")
ALTITUDE = hv.Dimension("altitude_ft", label="altitude", unit="ft")
KIND_COLORS = {"bush": "#1f77b4", "actuator": "#ff7f0e"}
#: the comparison's axes have their own names (not linked to, nor mistaken for, the study's plots)
TIME_CMP = hv.Dimension("time_compare", label="time", unit="s")
HINGE_CMP = hv.Dimension("hinge_compare", label="hinge rotation δ", unit="deg")
ACCEL_CMP = hv.Dimension("acceleration_compare", label="acceleration |a|", unit="g")
HEIGHT = 260
_COMMON = dict(responsive=True, height=HEIGHT, show_grid=True, framewise=True, toolbar="above")


def _deg(x):
    return np.rad2deg(np.asarray(x, dtype=float))


# ------------------------------------------------------------------ envelope map (aircraft)
MAP_CLASSES = (("flutters", "flutters with the surface free", "#d62728"),
               ("stable", "no zero-stiffness flutter", "#2ca02c"),
               ("pending", "not computed yet", "#bbbbbb"))


def envelope_map_plot(boundary, points, surface: str = "", grid=None) -> hv.Overlay:
    """The flight envelope (Mach × altitude [ft]) with the zero-stiffness flutter map of a surface.

    Parameters
    ----------
    boundary : list of [mach, altitude_ft]
        Closed polygon of the envelope (``model.meta["envelope"]["boundary"]``).
    points : list of dict
        Rows of :func:`solver.flutter.envelope_map` (``mach``, ``altitude_ft``,
        ``flutters``, ``margin``, ``flutter_speed_m_s``, ``flutter_frequency_hz``, ``mode``).
    surface : str
        The surface at zero hinge stiffness (for the title).
    grid : list of (mach, altitude_ft), optional
        Every grid point of the map (those not in ``points`` are drawn as pending).
    """
    b = np.asarray(boundary if boundary is not None and len(boundary) else [[0, 0]], float)
    poly = hv.Polygons([{("mach"): b[:, 0], "altitude_ft": b[:, 1]}], [MACH, ALTITUDE]).opts(
        fill_color="#1f77b4", fill_alpha=0.06, line_color="#1f4e79", line_width=1.5)
    vdims = ["margin_pct", "flutter_speed", "flutter_frequency", "mode"]
    done = {(round(p["mach"], 6), round(p["altitude_ft"], 3)) for p in points}
    rows = {"flutters": [], "stable": [], "pending": []}
    for p in points:
        m = p.get("margin")
        rows["flutters" if p.get("flutters") else "stable"].append(
            (p["mach"], p["altitude_ft"], np.nan if m is None else 100.0 * m,
             np.nan if p.get("flutter_speed_m_s") is None else p["flutter_speed_m_s"],
             np.nan if p.get("flutter_frequency_hz") is None else p["flutter_frequency_hz"], p.get("mode") or "—"))
    for m, h in grid or []:
        if (round(m, 6), round(h, 3)) not in done:
            rows["pending"].append((m, h, np.nan, np.nan, np.nan, "—"))
    layers = [poly]
    for key, label, color in MAP_CLASSES:
        layers.append(hv.Points(rows[key], [MACH, ALTITUDE], vdims, label=label).opts(
            color=color, size=9, marker="circle", line_color="white",
            tools=["hover"], hover_tooltips=[("Mach", "@mach"), ("altitude (ft)", "@altitude_ft"),
                                             ("margin Vf/V-1 (%)", "@margin_pct"),
                                             ("flutter speed (m/s)", "@flutter_speed"),
                                             ("frequency (Hz)", "@flutter_frequency"), ("branch", "@mode")]))
    title = f"Envelope: zero-stiffness flutter of the {surface}" if surface else "Envelope"
    return hv.Overlay(layers).opts(
        hv.opts.Overlay(title=title, xlabel="Mach", ylabel="altitude (ft)", show_legend=False,
                        responsive=True, height=300, show_grid=True, toolbar="above", active_tools=["tap"],
                        fontsize={"title": TITLE_SIZE, "legend": "7pt", "labels": "8pt", "xticks": "7pt",
                                  "yticks": "7pt"}),
        hv.opts.Polygons(tools=["tap"]))


def current_envelope_point(mach, altitude_ft) -> hv.Points:
    """The current envelope point (orange star)."""
    rows = [] if mach is None or altitude_ft is None else [(float(mach), float(altitude_ft))]
    return hv.Points(rows, [MACH, ALTITUDE], label="current point").opts(color="#ff7f0e", marker="star", size=18,
                                                                         line_color="black")


# ------------------------------------------------------------------ bush vs actuator
def _resultant_g(lco) -> np.ndarray:
    a = lco.acceleration() / G0
    return np.sqrt(np.sum(a ** 2, axis=0)) if a.size else np.zeros_like(lco.result.t)


def comparison_hinge_plot(runs: dict) -> hv.Overlay:
    """Hinge rotation δ(t) [deg] of the studied element for each element kind (``{kind: LcoStudy}``)."""
    curves = []
    for kind, lco in runs.items():
        if lco is None:
            continue
        i = lco.result.element_names.index(lco.element)
        curves.append(hv.Curve((lco.result.t, _deg(lco.result.hinge[i])), TIME_CMP, HINGE_CMP,
                               label=f"{kind}: {lco.metrics.status}").opts(color=KIND_COLORS.get(kind, "black"),
                                                                           line_width=1.1))
    if not curves:
        curves = [hv.Curve(([], []), TIME_CMP, HINGE_CMP)]
    return hv.Overlay(curves).opts(hv.opts.Curve(**_COMMON), hv.opts.Overlay(
        title="Hinge rotation: bush vs actuator", xlabel="time (s)", ylabel="hinge rotation δ (deg)",
        legend_position="right", fontsize={"title": TITLE_SIZE}))


def comparison_acceleration_plot(runs: dict, limit_g: float = 0.12) -> hv.Overlay:
    """Resultant criterion (pilot-seat) acceleration [g] for each element kind, with the limit."""
    curves = []
    for kind, lco in runs.items():
        if lco is None or not lco.acceleration_outputs:
            continue
        rms = lco.metrics.acceleration_rms_g
        curves.append(hv.Curve((lco.result.t, _resultant_g(lco)), TIME_CMP, ACCEL_CMP,
                               label=f"{kind}: RMS {'—' if rms is None else f'{rms:.3f} g'}").opts(
            color=KIND_COLORS.get(kind, "black"), line_width=1.0))
    if not curves:
        curves = [hv.Curve(([], []), TIME_CMP, ACCEL_CMP)]
    return hv.Overlay(curves + [hv.HLine(limit_g).opts(color="#d62728", line_dash="dotted", line_width=1.5)]).opts(
        hv.opts.Curve(**_COMMON), hv.opts.Overlay(title="Resultant seat acceleration |a|: bush vs actuator",
                                                  xlabel="time (s)", ylabel="acceleration |a| (g)",
                                                  legend_position="right", fontsize={"title": TITLE_SIZE}))
