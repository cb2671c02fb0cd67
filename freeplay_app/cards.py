"""The results and flutter cards of a run: display strings with units (the app's cards, its CSV summary, tests).

UI-free text only: :func:`result_card` turns an :class:`solver.study.LcoStudy` and its flutter analyses into
strings, :func:`flutter_card` the flutter analyses alone; the page lays them out (:mod:`freeplay_app.app`).
"""
from __future__ import annotations

import math

import numpy as np

from solver.atmosphere import m_to_ft
from solver.study import FlutterStudy, LcoStudy

from .core.display import deg3, flight_point, sig, with_unit
from .core.jobs import MatchedFlutterStudy

__all__ = ["STATUS_LABELS", "no_lco_reason", "result_card", "df_amplitude_text", "rfa_badge", "flutter_card"]


STATUS_LABELS = {"lco-periodic": "LCO (periodic)", "lco-nonperiodic": "LCO (non-periodic)",
                 "decays": "decays", "diverges": "diverges", "unresolved": "numerically unresolved"}


def no_lco_reason(lco: LcoStudy | None, free: FlutterStudy | None) -> str:
    """Why an aircraft run has no LCO, from the matched-point flutter with the surface free ("" if n/a).

    An LCO needs the system with the surface in its gap (zero hinge
    stiffness) to flutter: when it does not at this point, the motion decays.
    """
    if lco is None or not isinstance(free, MatchedFlutterStudy) or lco.metrics.is_lco:
        return ""
    if lco.metrics.status == "diverges":
        return ""
    mf = free.matched
    surface = free.surface or "the surfaces"
    if not free.flutters:
        vf = mf.flutter_speed_m_s
        beyond = (f"its zero-stiffness flutter speed {vf:.1f} m/s is above the matched {mf.speed_m_s:.1f} m/s"
                  if vf is not None else "no zero-stiffness flutter up to twice the matched speed")
        return (f"no LCO: with the {surface} free (zero hinge stiffness) the aircraft does not flutter at this "
                f"point ({beyond}); an LCO needs zero-stiffness flutter — see the flutter map of the envelope")
    return (f"the {surface} free flutters at this point, but this run decays: try a larger initial disturbance "
            f"or a longer run")


def df_amplitude_text(df_curve, speed_m_s: float, tolerance: float = 0.05) -> str:
    """The describing function's stable LCO amplitude(s) at the DF point nearest ``speed_m_s`` (within
    ``tolerance`` relative), as text ("" when there is no curve or no stable branch there)."""
    if df_curve is None or not df_curve.points:
        return ""
    v = min({p.speed_m_s for p in df_curve.points}, key=lambda x: abs(x - speed_m_s))
    if abs(v - speed_m_s) > tolerance * max(speed_m_s, 1e-9):
        return ""
    amps = sorted(np.rad2deg(p.amplitude_rad) for p in df_curve.points if p.speed_m_s == v and p.stable)
    if not amps:
        return f"no stable LCO (at {v:.1f} m/s)"
    return " / ".join(f"{deg3(a)}" for a in amps) + f" deg (stable branch{'es' if len(amps) > 1 else ''} at {v:.1f} m/s)"


def result_card(lco: LcoStudy | None, flutter: FlutterStudy | None = None, free: FlutterStudy | None = None,
                hinge_moment_limit_nm: float | None = None, df_curve=None) -> dict:
    """Display strings of a run: status, amplitude, frequency, RMS acceleration, allowable freeplay.

    Returns
    -------
    dict
        ``status`` (LCO / decays / diverges), ``status_key``, ``explanation``,
        ``amplitude_deg``, ``frequency_hz``, ``acceleration_rms_g``,
        ``allowable_freeplay_deg`` (by the 0.12 g RMS criterion), ``run_time``,
        ``flutter_speed`` — all strings with units.
    """
    if lco is None:
        return {"status": "—", "status_key": "", "explanation": "no result yet", "amplitude_deg": "—",
                "frequency_hz": "—", "acceleration_rms_g": "—", "allowable_freeplay_deg": "—", "run_time": "—",
                "flutter_speed": "—", "speed": "—", "freeplay_deg": "—", "point": ""}
    m = lco.metrics
    vf = flutter.flutter.speed_m_s if (flutter is not None and flutter.flutter is not None) else None
    matched = isinstance(flutter, MatchedFlutterStudy)
    if matched:
        vf = flutter.matched.flutter_speed_m_s
    if m.status == "diverges":
        if matched and flutter.flutters:
            why = (f"flutters at nominal stiffness: flutter speed {vf:.1f} m/s at this altitude, below the "
                   f"matched {flutter.matched.speed_m_s:.1f} m/s")
        elif vf is not None and not matched and lco.speed_m_s >= vf - 1e-9:
            why = f"flutters at nominal stiffness: flutter speed {vf:.1f} m/s"
        else:
            t = f" at t = {m.diverged_at_s:.2f} s" if m.diverged_at_s is not None else ""
            why = f"diverged{t}: the hinge rotation exceeded the divergence bound"
    elif m.status == "unresolved":
        why = (f"not a result the solver can vouch for: {getattr(m, 'reason', '') or 'numerically unresolved'}"
               " — nothing is concluded from this run")
    elif m.status == "decays":
        why = (no_lco_reason(lco, free)
               or "decays: the motion settles inside the free band (no LCO at this point)")
    else:
        why = f"{STATUS_LABELS[m.status]} over the converged window {m.window_start_s:.2f}-{m.window_end_s:.2f} s"
    lco_like = m.is_lco
    allow = lco.allowable_freeplay_rad
    if not lco.model.meta.get("acceleration_criterion", True):
        allow_s = "n/a (no pilot-seat criterion for this model)"
    elif allow is None:
        allow_s = "—"
    elif math.isinf(allow):
        allow_s = "∞ (decays)"
    else:
        allow_s = f"{np.rad2deg(allow):.3f} deg"
    acc = m.acceleration_rms_g
    return {
        "status": STATUS_LABELS.get(m.status, m.status).split(" (")[0] if lco_like else STATUS_LABELS[m.status],
        "status_key": m.status,
        "explanation": why,
        "amplitude_deg": (f"{np.rad2deg(m.amplitude_rad):.3f} deg" if m.status not in ("diverges", "unresolved")
                          else "—"),
        "frequency_hz": f"{m.frequency_hz:.3f} Hz" if (lco_like and math.isfinite(m.frequency_hz)) else "—",
        "acceleration_rms_g": (f"{acc:.4f} g (limit {lco.acceleration_limit_g:g} g)" if acc is not None else "—"),
        "allowable_freeplay_deg": allow_s,
        "run_time": f"{1e3 * lco.run_time_s:.0f} ms",
        "flutter_speed": f"{vf:.1f} m/s" if vf is not None else "none in range",
        "speed": f"{lco.speed_m_s:.3f} m/s",
        "point": (f"Mach {flutter.matched.mach:.3f}, {m_to_ft(flutter.matched.altitude_m):.0f} ft"
                  if matched else ""),
        "freeplay_deg": ", ".join(f"{k} ±{deg3(np.rad2deg(v))}" for k, v in lco.freeplay_rad.items()
                                  if v > 0 or k == lco.element) + " deg",
        "hinge_moment": _hinge_moment_text(lco, hinge_moment_limit_nm),
        "df_amplitude_deg": df_amplitude_text(df_curve, lco.speed_m_s),
        **rfa_badge(lco),
    }


def rfa_badge(lco: LcoStudy) -> dict:
    """``rfa`` (badge: the RFA the run integrated was checked against p-k, or accepted although it failed)
    and ``rfa_detail`` (the fit and the gate's margins, shown on demand)."""
    chk = getattr(lco, "rfa_check", None)
    if chk is None:
        return {"rfa": "RFA not checked", "rfa_key": "none",
                "rfa_detail": "this run's rational approximation was not checked against p-k"}
    cases = chk["cases"]
    dv = max((abs(c["d_speed"]) for c in cases if c.get("d_speed") is not None), default=None)
    df = max((abs(c["d_frequency"]) for c in cases if c.get("d_frequency") is not None), default=None)
    margins = "" if dv is None else f"; worst |ΔV| {dv:.1%}, |Δf| {df:.1%} (limit {chk['tolerance']:.0%})"
    detail = (f"Mach {chk['mach']:g}: {chk['method']} fit, {chk['aero_states']} aerodynamic states, fit error "
              f"max {chk['max_error']:.1%} RMS {chk['rms_error']:.1%}; state space vs p-k over "
              f"{len(cases)} cases{margins}")
    if chk["passed"]:
        return {"rfa": "RFA checked", "rfa_key": "passed", "rfa_detail": detail}
    return {"rfa": "RFA failed its check (accepted)", "rfa_key": "accepted",
            "rfa_detail": detail + ". " + (chk.get("failure") or "")}


def _hinge_moment_text(lco: LcoStudy, limit_nm: float | None) -> str:
    """The 10 % limit-hinge-moment criterion of a run as text ("" without a limit)."""
    if not limit_nm:
        return ""
    if not lco.metrics.is_lco:
        return "no LCO"
    from solver.limits import hinge_moment_allowable, hinge_moment_amplitude
    ratio, allow = hinge_moment_allowable(lco, float(limit_nm))
    allow = np.rad2deg(allow)
    return (f"{sig(hinge_moment_amplitude(lco))} N m = {sig(10 * ratio)} % of {sig(limit_nm)} N m; "
            f"allowable ±{sig(allow)} deg")



def _flutter_speed_text(st: FlutterStudy | None) -> str:
    """"123 m/s at 32.7 Hz (mode 12)" of a flutter analysis; the matched point's "none up to 2 × matched"."""
    if st is None:
        return "—"
    if isinstance(st, MatchedFlutterStudy):
        mf = st.matched
        mech = mf.mechanism()
        if mech is None:
            return "none up to 2 × matched"
        return (f"{with_unit(mf.flutter_speed_m_s, 'm/s')} at {with_unit(mech['frequency_hz'], 'Hz')} "
                f"({mech['mode']})")
    f = st.flutter
    if f is None:
        return "none in range"
    label = st.pk.mode_labels[f.mode] if 0 <= f.mode < len(st.pk.mode_labels) else f"mode {f.mode}"
    return f"{with_unit(f.speed_m_s, 'm/s')} at {with_unit(f.frequency_hz, 'Hz')} ({label})"


def flutter_card(nominal: FlutterStudy | None, free: FlutterStudy | None) -> dict:
    """The flutter summary as a card: a verdict and rows of (quantity, value with unit).

    Parameters
    ----------
    nominal, free : FlutterStudy or None
        p-k at nominal hinge stiffness and with the surface free (zero hinge stiffness); for an aircraft
        :class:`~freeplay_app.core.jobs.MatchedFlutterStudy` of the matched point.

    Returns
    -------
    dict
        ``status`` (short verdict), ``status_key`` (``"flutters"``, ``"free-flutters"``, ``"stable"`` or
        ``""`` without a result), ``explanation`` (one sentence) and ``rows``: a list of
        (label, value) strings — speeds in m/s, frequencies in Hz, density in kg/m³, the point as
        ``Mach 0.70 / 7,500 ft``.
    """
    if nominal is None:
        return {"status": "—", "status_key": "", "explanation": "no flutter analysis yet", "rows": []}
    matched = isinstance(nominal, MatchedFlutterStudy)
    free_name = (getattr(free, "surface", None) or "surface") + " free" if matched else "zero hinge stiffness"
    rows = []
    if matched:
        mf = nominal.matched
        rows += [("envelope point", flight_point(mf.mach, m_to_ft(mf.altitude_m))),
                 ("matched airspeed", with_unit(mf.speed_m_s, "m/s")),
                 ("density", with_unit(mf.density_kg_m3, "kg/m³"))]
        nom_fl = nominal.flutters
        free_fl = isinstance(free, MatchedFlutterStudy) and free.flutters
    else:
        rows += [("density", with_unit(nominal.density_kg_m3, "kg/m³"))]
        nom_fl = nominal.flutter is not None
        free_fl = free is not None and free.flutter is not None
    rows.append(("flutter speed, nominal stiffness", _flutter_speed_text(nominal)))
    if free is not None:
        rows.append((f"flutter speed, {free_name}", _flutter_speed_text(free)))
    if matched:
        for label, st in (("margin, nominal", nominal), (f"margin, {free_name}", free)):
            m = None if st is None else st.matched.margin
            if m is not None:
                rows.append((label, f"{sig(100 * m)} % of the matched airspeed"))
    if matched:
        if nom_fl:
            key, status, why = "flutters", "flutters", "flutters at the matched airspeed even at nominal stiffness"
        elif free_fl:
            key, status, why = ("free-flutters", f"flutters with the {free_name}",
                                f"stable at nominal stiffness; with the {free_name} it flutters at the matched "
                                "airspeed, so freeplay can give an LCO here")
        else:
            key, status, why = ("stable", "no flutter",
                                f"stable at the matched airspeed, at nominal stiffness and with the {free_name}")
    else:
        if nom_fl:
            key, status, why = "flutters", "flutters", "a branch goes unstable at nominal hinge stiffness in range"
        elif free_fl:
            key, status, why = ("free-flutters", "flutters at zero stiffness",
                                "stable at nominal hinge stiffness; unstable at zero hinge stiffness in range")
        else:
            key, status, why = "stable", "no flutter", "no branch goes unstable in the speed range"
    return {"status": status, "status_key": key, "explanation": why, "rows": rows}
