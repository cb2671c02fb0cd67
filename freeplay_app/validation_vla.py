"""Validation rows of the freeplay studies on the aircraft (registered into :mod:`freeplay_app.validation`).

* ``vla-method-identity`` — equivalent stiffness (RK evaluating FS(δ)·GK_e
  every step, tight tolerances) against the offset-moment formulation (exact
  piecewise-affine propagator) on the bush model: for a bush both are the
  same piecewise-linear restoring moment (methodology §5), so the responses
  agree to solver tolerance.
* ``vla-homogeneity`` — doubling δ0 (and the disturbance) doubles the hinge
  amplitude and the RMS seat acceleration (methodology §10,
  :func:`solver.limits.scaling_check`); the bush must hold within 1e-3, the
  actuator's ratio is reported in the details.
* ``vla-df-vs-time-domain`` — describing-function LCO amplitude
  (methodology §9) against the time-domain amplitude across Mach, compared
  where the LCO is nearly harmonic (periodic, and the fundamental carries at least
  :data:`HARMONIC_FRACTION_MIN` of the variance of δ in the converged
  window); the other points are listed with their harmonic fraction.

The points and helpers are shared with ``docs/make_vla_freeplay.py``.
"""
from __future__ import annotations

import numpy as np

import models
from solver.atmosphere import matched_point_ft
from solver.limits import FlightPoint, scaling_check
from solver.statespace import assemble_state_space
from solver.study import describing_function_curve, gated_rfa, run_lco
from solver.timedomain import Disturbance, simulate

from .validation_registry import ValidationRow, row

__all__ = ["IDENTITY_POINT", "DF_POINTS", "VLA_FREEPLAY_RAD", "HARMONIC_FRACTION_MIN", "matched", "disturbance",
           "harmonic_fraction", "nearly_harmonic", "df_vs_time_domain"]

#: envelope point of the identity and homogeneity rows: (Mach, altitude [ft]) — an envelope corner
IDENTITY_POINT = (0.5, 13075.0)
#: (Mach, altitude [ft]) of the describing-function comparison: two altitudes inside the envelope per GAF Mach
DF_POINTS = [(0.3, 11000.0), (0.3, 14000.0), (0.5, 3000.0), (0.5, 10000.0), (0.7, 2000.0), (0.7, 7000.0),
             (0.9, 1000.0), (0.9, 4000.0)]
#: elevator freeplay of the rows [rad] (0.4 deg; the responses scale with it)
VLA_FREEPLAY_RAD = float(np.deg2rad(0.4))
#: share of the variance of δ(t) in the fundamental for a "nearly harmonic" LCO
HARMONIC_FRACTION_MIN = 0.95
DURATION_S = 5.0
METHODOLOGY = "methodology §4-§5 (thesis 3.31-3.46): same freeplay law, two formulations"


def matched(mach: float, altitude_ft: float) -> FlightPoint:
    """The matched point (V = M a(h), ρ(h)) at a tabulated GAF Mach."""
    v, rho = matched_point_ft(mach, altitude_ft)
    return FlightPoint(v, rho, mach, f"M {mach:g}, {altitude_ft:g} ft", flight_mach=mach, altitude_ft=altitude_ft)


def disturbance(element: str, freeplay_rad: float) -> Disturbance:
    """The CLI's default aircraft disturbance: a hinge rotation of 2 δ0 of ``element``."""
    return Disturbance("hinge", 2.0 * freeplay_rad, element=element)


def nearly_harmonic(point: dict) -> bool:
    """A row of :func:`df_vs_time_domain` whose LCO the describing function describes: periodic, and the
    fundamental carries at least :data:`HARMONIC_FRACTION_MIN` of the variance of δ.  An aperiodic LCO
    (amplitude-modulated, intermittent) is not a single harmonic whatever its spectrum — the airfoil's row
    leaves out its aperiodic band for the same reason (Dimitriadis; Tang, Dowell & Virgin 1998)."""
    return (point["status"] == "lco-periodic" and np.isfinite(point.get("relative_difference", np.nan))
            and point["harmonic_fraction"] >= HARMONIC_FRACTION_MIN)


def harmonic_fraction(study) -> float:
    """Share of the variance of the hinge rotation in the fundamental, over whole periods of the window.

    The fundamental's Fourier coefficient at the LCO frequency f over the
    largest whole number of periods in the converged window, |c1|²/2, over the
    variance of δ there (1 for a pure sine, lower with harmonics or
    aperiodic content).
    """
    m, r = study.metrics, study.result
    i = r.element_names.index(study.element)
    if not (m.frequency_hz and np.isfinite(m.frequency_hz) and m.frequency_hz > 0):
        return float("nan")
    w = r.t >= m.window_start_s
    t, d = r.t[w], r.hinge[i][w]
    n_per = int(np.floor((t[-1] - t[0]) * m.frequency_hz))
    if n_per < 1:
        return float("nan")
    k = t < t[0] + n_per / m.frequency_hz - 0.5 * (t[1] - t[0])
    t, d = t[k], d[k] - d[k].mean()
    c1 = 2.0 * np.mean(d * np.exp(-2j * np.pi * m.frequency_hz * t))
    var = float(np.mean(d * d))
    return float(abs(c1) ** 2 / 2.0 / var) if var > 0 else float("nan")


def df_vs_time_domain(model_name: str = "vla-bush", element: str = "elevator", points=None,
                      freeplay_rad: float = VLA_FREEPLAY_RAD, duration_s: float = DURATION_S) -> list[dict]:
    """Describing-function and time-domain LCO amplitude [deg] at matched points.

    Returns one dict per point: ``mach, altitude_ft, speed_m_s, status,
    time_domain_deg`` (max abs(δ) over the converged window),
    ``describing_function_deg`` (largest stable DF amplitude, NaN if none),
    their frequencies [Hz], ``harmonic_fraction`` and ``relative_difference``.
    """
    m = models.build_cached(model_name)
    out = []
    for mach, h in (DF_POINTS if points is None else points):
        p = matched(mach, h)
        st = run_lco(m, p.speed_m_s, density_kg_m3=p.density_kg_m3, mach=p.mach,
                     freeplay_rad={element: freeplay_rad}, disturbance=disturbance(element, freeplay_rad),
                     duration_s=duration_s, element=element)
        df = describing_function_curve(m, [p.speed_m_s], density_kg_m3=p.density_kg_m3, freeplay_rad=freeplay_rad,
                                       element=element, mach=p.mach)
        stable = df.stable_points()
        amp_df = max((q.amplitude_rad for q in stable), default=float("nan"))
        f_df = max((q.frequency_hz for q in stable), default=float("nan"))
        td = float(np.rad2deg(st.metrics.amplitude_rad)) if st.metrics.is_lco else float("nan")
        dfd = float(np.rad2deg(amp_df))
        out.append({"mach": mach, "altitude_ft": h, "speed_m_s": p.speed_m_s, "status": st.metrics.status,
                    "time_domain_deg": td, "describing_function_deg": dfd,
                    "time_domain_hz": st.metrics.frequency_hz, "describing_function_hz": f_df,
                    "harmonic_fraction": harmonic_fraction(st) if st.metrics.is_lco else float("nan"),
                    "relative_difference": abs(dfd - td) / td if np.isfinite(td) and td > 0 else float("nan"),
                    "seat_accel_rms_g": st.metrics.acceleration_rms_g})
    return out


@row("vla-method-identity")
def _vla_identity():
    m = models.build_cached("vla-bush").with_freeplay({"elevator": VLA_FREEPLAY_RAD})
    p = matched(*IDENTITY_POINT)
    rfa, chk = gated_rfa(m, p.mach, p.density_kg_m3)          # the fit the time domain integrates
    ss = assemble_state_space(m, rfa, p.density_kg_m3, p.speed_m_s)
    d = disturbance("elevator", VLA_FREEPLAY_RAD)
    es = simulate(ss, d, duration_s=1.0, formulation="equivalent-stiffness", integrator="rk", rtol=1e-12, atol=1e-14)
    om = simulate(ss, d, duration_s=1.0, formulation="offset-moment", integrator="exact")
    i = es.element_names.index("elevator")
    n = min(es.t.size, om.t.size)
    err = float(np.abs(es.hinge[i][:n] - om.hinge[i][:n]).max() / np.abs(om.hinge[i][:n]).max())
    return [ValidationRow("vla-method-identity", err, 0.0, "max abs(Δδ) / max abs(δ), elevator, 1 s", 1e-6,
                          METHODOLOGY + "; vla-bush elevator ±0.4 deg at M 0.5, 13,075 ft",
                          tolerance_kind="absolute",
                          details={"point": dict(p.__dict__), "switches": [len(es.switch_times), len(om.switch_times)],
                                   "diverged_at_s": [es.diverged_at, om.diverged_at],
                                   "equivalent_stiffness": "RK (DOP853, rtol 1e-12, atol 1e-14), FS(δ)·GK_e",
                                   "offset_moment": "exact piecewise-affine propagator, offset moments",
                                   "notes": [es.note, om.note],
                                   "rfa": f"{chk.method}, {chk.aero_states} aerodynamic states (gated)"})]


@row("vla-homogeneity")
def _vla_homogeneity():
    p = matched(*IDENTITY_POINT)
    det = {"point": dict(p.__dict__), "freeplay_deg": float(np.rad2deg(VLA_FREEPLAY_RAD)), "factor": 2.0,
           "note": "a factor 2 is exact in binary floating point: with the exact propagator (bush) the doubled "
                   "run repeats the first to the last bit; the actuator runs on the exponential integrator (its "
                   "Newton iterations and edge location stop at tolerances that are not scale-free), so its ratio "
                   "shows those tolerances"}
    for name in ("vla-bush", "vla-actuator"):
        m = models.build_cached(name)
        det[name] = scaling_check(m, "elevator", p, VLA_FREEPLAY_RAD, factor=2.0,
                                  disturbance=disturbance("elevator", VLA_FREEPLAY_RAD), duration_s=DURATION_S)
    b = det["vla-bush"]
    ratios = [b["amplitude_ratio"], b["acceleration_ratio"]]
    err = float(max(abs(r / 2.0 - 1.0) if r is not None else np.nan for r in ratios))
    a = det["vla-actuator"]
    det["actuator_relative_error"] = float(max(abs(r / 2.0 - 1.0) if r is not None else np.nan
                                               for r in (a["amplitude_ratio"], a["acceleration_ratio"])))
    return [ValidationRow("vla-homogeneity", err, 0.0,
                          "max |ratio/2 - 1| of hinge amplitude and RMS seat acceleration, δ0 → 2δ0 (bush)", 1e-3,
                          "methodology §10: the freeplay system is homogeneous in δ0 and the disturbance",
                          tolerance_kind="absolute", details=det)]


@row("vla-df-vs-time-domain")
def _vla_df_vs_td():
    pts = df_vs_time_domain()
    harmonic = [p for p in pts if nearly_harmonic(p)]
    value = float(max((p["relative_difference"] for p in harmonic), default=float("nan")))
    return [ValidationRow("vla-df-vs-time-domain", value, 0.0,
                          f"max relative amplitude difference, vla-bush elevator, nearly harmonic LCOs "
                          f"(periodic, fundamental >= {HARMONIC_FRACTION_MIN:.0%} of the variance)", 0.10,
                          "methodology §9 (thesis Figs 5.8, 5.21); Tang, Dowell & Virgin 1998: describing function "
                          "and time integration agree where the LCO is nearly harmonic",
                          tolerance_kind="absolute",
                          details={"points": pts, "n_compared": len(harmonic),
                                   "freeplay_deg": float(np.rad2deg(VLA_FREEPLAY_RAD))})]
