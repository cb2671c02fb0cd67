"""Validation rows: each compares one number of ours with a published reference.

``freeplay validate [--only NAME] --json`` prints ``{"rows": [...]}``; every
row has ``name, value, reference, unit, tolerance, passed, source`` (and
``details`` with the numbers behind it).  ``tolerance`` is relative unless
``tolerance_kind`` says ``"absolute"``.  ``docs/validation.md`` is generated
from these rows by ``python -m freeplay_app.validation --markdown``.

Later issues add rows by decorating a function with :func:`row`.
"""
from __future__ import annotations

import json
import sys

import numpy as np

import models
from models.theodorsen import jones_roger_coefficients
from solver.pk import statespace_flutter
from solver.rfa import RogerRFA
from solver.statespace import assemble_state_space
from solver.study import describing_function_curve, flutter_analysis, gated_rfa, prepare_rfa, run_lco
from solver.timedomain import Disturbance, simulate

__all__ = ["ValidationRow", "ROWS", "row", "run_rows", "markdown"]

CONNER = "Conner, Tang, Dowell & Virgin, J. Fluids Struct. 11 (1997) 89-109"
CONNER_FIG8 = CONNER + ", Fig. 8 (numerical RMS values read off the plot, about ±5 %)"
DIMITRIADIS = "Dimitriadis, Introduction to Nonlinear Aeroelasticity (2017): Theodorsen aerodynamics, Conner's parameters"
TANG = "Tang, Dowell & Virgin, J. Fluids Struct. 12 (1998), Table 1 (numerical)"
GAP_RAD = np.deg2rad(4.24)          # Conner normalises by the full gap 2·δ0
LCO_DISTURBANCE = Disturbance("modal", 0.01, mode=0)   # 1 cm plunge: reaches the LCO at all three speeds
LCO_DURATION_S = 30.0


from .validation_registry import ROWS, ValidationRow, row  # noqa: E402  (the registry the row modules share)


def _flutter(model_name, factor, **kw):
    m = models.build(model_name, **kw)
    return flutter_analysis(m, np.arange(1.0, 35.0, 0.25), hinge_stiffness_factor=factor)


@row("airfoil-flutter-speed", "airfoil-flutter-frequency")
def _airfoil_flutter():
    st = _flutter("airfoil-conner", 1.0)
    th = _flutter("airfoil", 1.0)
    th_3393 = _flutter("airfoil", 1.0, m_hh=3.393)
    f = st.flutter
    det = {
        "parameters": "Conner Table A.1 (m_hh 3.393 kg/m), modal damping from the zeta values, exact Theodorsen GAFs, p-k",
        "statespace_rfa_speed_m_s": st.summary()["statespace_flutter_speed_m_s"],
        "thesis_matrices_m_hh_3.293": {"speed_m_s": th.flutter.speed_m_s, "frequency_hz": th.flutter.frequency_hz},
        "thesis_matrices_m_hh_3.393": {"speed_m_s": th_3393.flutter.speed_m_s,
                                       "frequency_hz": th_3393.flutter.frequency_hz},
        "experiment": {"speed_m_s": 20.6, "frequency_hz": 5.47},
    }
    return [
        ValidationRow("airfoil-flutter-speed", f.speed_m_s, 23.9, "m/s", 0.03, CONNER + " (numerical model)", details=det),
        ValidationRow("airfoil-flutter-frequency", f.frequency_hz, 6.11, "Hz", 0.03, CONNER + " (numerical model)",
                      details=det),
    ]


@row("airfoil-flutter-speed-free")
def _airfoil_flutter_free():
    st = _flutter("airfoil-conner", 0.0)
    th = _flutter("airfoil", 0.0)
    ons = [c for c in st.pk.crossings if c.onset]
    offs = [c for c in st.pk.crossings if not c.onset]
    det = {
        "crossings_m_s": [(round(c.speed_m_s, 3), round(c.frequency_hz, 3), "onset" if c.onset else "restabilises")
                          for c in st.pk.crossings],
        "flap_pitch_onset_m_s": ons[1].speed_m_s if len(ons) > 1 else None, "flap_pitch_reference_m_s": 13.11,
        "restabilisation_m_s": offs[0].speed_m_s if offs else None, "restabilisation_reference_m_s": 25.91,
        "thesis_matrices_speed_m_s": th.flutter.speed_m_s,
        "statespace_rfa_speed_m_s": st.summary()["statespace_flutter_speed_m_s"],
        "Tang_1998_Peters_finite_state_m_s": 8.6,
    }
    return [ValidationRow("airfoil-flutter-speed-free", ons[0].speed_m_s, 6.85, "m/s", 0.03, DIMITRIADIS, details=det)]


@row("airfoil-modes")
def _airfoil_modes():
    from scipy.linalg import eigh
    m = models.build("airfoil-conner")
    f = np.sqrt(eigh(m.gk_nominal, m.gm, eigvals_only=True)) / (2 * np.pi)
    ref = np.array([4.455, 9.218, 19.442])
    err = np.abs(f - ref) / ref
    return [ValidationRow("airfoil-modes", float(err.max()), 0.0, "max relative error", 0.02, TANG,
                          tolerance_kind="absolute",
                          details={"ours_hz": f.round(4).tolist(), "reference_hz": ref.tolist()})]


@row("airfoil-rfa-vs-jones")
def _rfa_vs_jones():
    m = models.build("airfoil-conner")
    rfa = prepare_rfa(m)
    roots, co = jones_roger_coefficients(0.127, -0.5, 0.5)
    jones = RogerRFA(roots, co, 0.254, 0.0, m.gaf.k, 0.0, 0.0, np.zeros((3, 3)))
    speeds = np.arange(1.0, 35.0, 0.25)
    ours = statespace_flutter(m, rfa, 1.225, speeds)[0]
    ref = statespace_flutter(m, jones, 1.225, speeds)[0]
    return [ValidationRow(
        "airfoil-rfa-vs-jones", ours.speed_m_s, ref.speed_m_s, "m/s", 0.02,
        "Jones two-lag Wagner approximation in the state-space form of Edwards, Ashley & Breakwell (AIAA J. 1979)"
        " — the aerodynamics Conner used",
        details={"rfa_fit_max_error": rfa.max_error, "lag_roots": rfa.lag_roots.tolist(),
                 "ours_frequency_hz": ours.frequency_hz, "jones_frequency_hz": ref.frequency_hz})]


CONNER_LCO = {  # U: (A_rms, B_rms, H_rms, f_hz), Conner Fig. 8 as collected in reference_facts.md §1
    6.453: (0.026, 0.38, 0.085, 4.7),
    10.3: (0.07, 0.46, 0.20, 4.95),
    17.447: (0.069, 0.63, 0.027, 11.5),
}


def _lco_rows(speed):
    tol = 0.25 if speed == 10.3 else 0.15
    out = {}
    for name in ("airfoil-conner", "airfoil"):
        st = run_lco(models.build(name), speed, disturbance=LCO_DISTURBANCE, duration_s=LCO_DURATION_S)
        r = st.result
        w = r.t >= st.metrics.window_start_s
        rms = lambda y: float(np.sqrt(np.mean(y[w] ** 2)))
        out[name] = {
            "status": st.metrics.status, "period": st.metrics.period_multiplicity,
            "A_rms": rms(r.output("pitch")) / GAP_RAD, "B_rms": rms(r.output("flap")) / GAP_RAD,
            "H_rms": rms(r.output("plunge")) / 0.127 / GAP_RAD, "frequency_hz": st.metrics.frequency_hz,
            "window_s": [st.metrics.window_start_s, st.metrics.window_end_s],
        }
    c = out["airfoil-conner"]
    ref = CONNER_LCO[speed]
    det = {"conner_parameters": c, "thesis_parameters": out["airfoil"],
           "disturbance": "1 cm plunge (modal displacement of h)", "duration_s": LCO_DURATION_S,
           "normalisation": "RMS / full gap 4.24 deg; plunge as h/b"}
    src = CONNER_FIG8
    base = f"airfoil-lco-{speed:g}"
    return [
        ValidationRow(base, c["B_rms"], ref[1], "flap RMS / gap", tol, src, details=det),
        ValidationRow(base + "-pitch", c["A_rms"], ref[0], "pitch RMS / gap", tol, src, details=det),
        ValidationRow(base + "-plunge", c["H_rms"], ref[2], "plunge RMS (h/b) / gap", tol, src, details=det),
        ValidationRow(base + "-frequency", c["frequency_hz"], ref[3], "Hz", 0.05, src, details=det),
    ]


for _u in CONNER_LCO:
    _names = [f"airfoil-lco-{_u:g}" + s for s in ("", "-pitch", "-plunge", "-frequency")]
    row(*_names)(lambda u=_u: _lco_rows(u))


@row("method-identity")
def _method_identity():
    m = models.build("airfoil")
    rfa, chk = gated_rfa(m, None)                 # the fit the time domain integrates
    ss = assemble_state_space(m, rfa, 1.225, 17.447)
    d = LCO_DISTURBANCE
    es = simulate(ss, d, duration_s=1.0, formulation="equivalent-stiffness", integrator="rk", rtol=1e-12, atol=1e-14)
    om = simulate(ss, d, duration_s=1.0, formulation="offset-moment", integrator="exact")
    err = float(np.abs(es.hinge[0] - om.hinge[0]).max() / np.abs(om.hinge[0]).max())
    return [ValidationRow(
        "method-identity", err, 0.0, "max abs(Δδ) / max abs(δ) over 1 s", 1e-6,
        "methodology §5: for a bush the equivalent-stiffness and offset-moment laws are the same function",
        tolerance_kind="absolute",
        details={"equivalent_stiffness": "RK (DOP853, rtol 1e-12) evaluating FS(δ)·GK_e every step",
                 "offset_moment": "exact piecewise-affine propagator with offset moments",
                 "speed_m_s": 17.447, "switches": [len(es.switch_times), len(om.switch_times)],
                 "rfa": f"{chk.method}, {chk.aero_states} aerodynamic states (gated)"})]


@row("homogeneity")
def _homogeneity():
    m = models.build("airfoil")
    st1 = run_lco(m, 17.447, disturbance=LCO_DISTURBANCE, duration_s=5.0)
    m2 = m.with_freeplay(2 * m.elements[0].freeplay_rad)
    st2 = run_lco(m2, 17.447, disturbance=LCO_DISTURBANCE.scaled(2.0), duration_s=5.0)
    d1, d2 = st1.result.hinge[0], st2.result.hinge[0]
    err = float(np.abs(d2 - 2 * d1).max() / np.abs(2 * d1).max())
    m3 = m.with_freeplay(3 * m.elements[0].freeplay_rad)
    st3 = run_lco(m3, 17.447, disturbance=LCO_DISTURBANCE.scaled(3.0), duration_s=5.0)
    err3 = float(np.abs(st3.result.hinge[0] - 3 * d1).max() / np.abs(3 * d1).max())
    a1, a2 = st1.metrics.acceleration_rms_g, st2.metrics.acceleration_rms_g
    return [ValidationRow(
        "homogeneity", err, 0.0, "max abs(δ(2δ0) − 2δ(δ0)) / max abs(2δ(δ0)) over 5 s", 1e-6,
        "methodology §9-10: the freeplay system is homogeneous in δ0 and the disturbance",
        tolerance_kind="absolute",
        details={"factor_3_error": err3, "note": "a factor 2 is exact in binary floating point, so the "
                 "factor-2 error is 0 to the last bit; the factor-3 error shows the rounding level",
                 "acceleration_rms_ratio": a2 / a1, "allowable_freeplay_deg": [
            np.rad2deg(st1.allowable_freeplay_rad), np.rad2deg(st2.allowable_freeplay_rad)]})]


def _df_td_points(m, speeds, df):
    pts = []
    for v in speeds:
        st = run_lco(m, v, disturbance=LCO_DISTURBANCE, duration_s=10.0)
        stable = [p for p in df.points if p.speed_m_s == v and p.stable]
        amp_df = max(p.amplitude_rad for p in stable) if stable else float("nan")
        pts.append({"speed_m_s": v, "status": st.metrics.status,
                    "time_domain_deg": float(np.rad2deg(st.metrics.amplitude_rad)),
                    "describing_function_deg": float(np.rad2deg(amp_df)),
                    "time_domain_hz": st.metrics.frequency_hz,
                    "describing_function_hz": max((p.frequency_hz for p in stable), default=float("nan"))})
    return pts


@row("df-vs-time-domain")
def _df_vs_td():
    m = models.build("airfoil")
    high = [12.0, 14.0, 16.0, 17.447, 19.0, 21.0]
    low = [5.0, 6.453, 8.0, 9.0, 10.3]
    df = describing_function_curve(m, high + low)
    pts = _df_td_points(m, high, df)
    low_pts = _df_td_points(m, low, df)
    errs = [abs(p["describing_function_deg"] - p["time_domain_deg"]) / p["time_domain_deg"] for p in pts]
    return [ValidationRow(
        "df-vs-time-domain", float(max(errs)), 0.0,
        "max relative amplitude difference, high-frequency branch 12-21 m/s", 0.10,
        "Tang, Dowell & Virgin 1998: describing function and time integration agree well where the LCO is "
        "nearly harmonic; Dimitriadis: equivalent linearisation misses the aperiodic band",
        tolerance_kind="absolute", details={"points": pts, "low_frequency_branch": low_pts})]


BAH_SOURCE = "MSC Nastran 2008 r1 SOL 145 PK, BAH wing (models/nastran/data/bah_plane): F06 FLUTTER SUMMARY"
BAH_ROWS = (["nastran-bah-qhh-pk", "bah-pk-vs-nastran-sc2-flutter-speed", "bah-pk-vs-nastran-sc2-flutter-frequency",
             "bah-pk-vs-nastran-sc1-divergence-p2", "bah-pk-vs-nastran-sc1-divergence-p3"]
            + [f"bah-pk-vs-nastran-sc1-p{i}" for i in range(4, 11)] + [f"bah-pk-vs-nastran-sc2-p{i}" for i in range(3, 11)])


@row(*BAH_ROWS)
def _bah_pk_vs_nastran():
    """Route (a): our p-k on Nastran's own QHH, GM, GK imported by models.nastran.importer
    (``freeplay import --op2 --op4 --bdf --f06``) vs the F06, goal <= 1 %.  ``nastran-bah-qhh-pk`` is the
    worst of the per-root rows ``bah-pk-vs-nastran-*``."""
    from models.nastran.compare import compare_bah
    res = compare_bah()
    rows = []
    for case in res["cases"]:
        sc = case["subcase"]
        for p in case["points"]:
            if not p["acceptance"]:
                continue
            name = f"bah-pk-vs-nastran-sc{sc}-{'divergence-' if p['kind'] == 'real' else ''}p{p['point']}"
            if name not in BAH_ROWS:
                continue
            rows.append(ValidationRow(
                name, p["max_rel_error"], 0.0, f"max relative eigenvalue error over V (M {case['mach']:g}, {p['kind']} root)",
                0.01, BAH_SOURCE, tolerance_kind="absolute",
                details={k: p[k] for k in ("kind", "velocities", "nastran", "ours") if k in p}))
        for cr in case["crossings"]:
            det = dict(cr, mach=case["mach"], method="g interpolated linearly on the F06 velocity grid for both")
            rows.append(ValidationRow(f"bah-pk-vs-nastran-sc{sc}-flutter-speed", cr["ours_speed_m_s"],
                                      cr["nastran_speed_m_s"], "m/s", 0.01, BAH_SOURCE, details=det))
            rows.append(ValidationRow(f"bah-pk-vs-nastran-sc{sc}-flutter-frequency", cr["ours_frequency_hz"],
                                      cr["nastran_frequency_hz"], "Hz", 0.01, BAH_SOURCE, details=det))
    worst = max(rows, key=lambda r: r.error)
    skipped = [{"subcase": c["subcase"], "point": p["point"], "note": p.get("note")}
               for c in res["cases"] for p in c["points"] if not p["acceptance"]]
    rows.insert(0, ValidationRow("nastran-bah-qhh-pk", worst.error, 0.0,
                                 f"worst relative error of the BAH rows ({worst.name})", 0.01, BAH_SOURCE,
                                 tolerance_kind="absolute",
                                 details={"worst_row": worst.name, "n_rows": len(rows), "not_compared": skipped}))
    return rows


BAH_DLM_SOURCE = BAH_SOURCE + "; our DLM (PanelAero via models.aero.dlm) on the deck's CAERO1/SPLINE2 cards"


@row("nastran-bah-dlm-pk", "nastran-bah-dlm-pk-frequency", "nastran-bah-dlm-qhh")
def _bah_dlm_pk():
    """Route (b): GAFs from our DLM on the BAH deck's aero cards (modes recomputed from its stick model, the
    OP2 has none) vs Nastran's QHH and the F06 flutter crossing (subcase 2, M 0.2); goal <= 1 %."""
    from models.nastran.compare import compare_bah_dlm
    r = compare_bah_dlm()
    fl = r["flutter"]
    ours = fl["ours_dlm"] or {"speed_m_s": float("nan"), "frequency_hz": float("nan")}
    det = {"flutter": fl, "frequencies": r["frequencies"], "qhh_max_rel_error": r["qhh"]["max_rel_error"],
           "why": "the QHH agrees to ~1e-5 and Nastran's QHH restricted to the same 8 eigenmodes gives the same "
                  "crossing as ours: the remaining difference is Nastran's 2 residual vectors (modes 9-10), which "
                  "our eigenmode basis does not have",
           "aero": {k: v for k, v in r["aero"].items() if k != "caero"}}
    return [
        ValidationRow("nastran-bah-dlm-pk", ours["speed_m_s"], fl["f06"]["speed_m_s"], "m/s", 0.01, BAH_DLM_SOURCE,
                      details=det),
        ValidationRow("nastran-bah-dlm-pk-frequency", ours["frequency_hz"], fl["f06"]["frequency_hz"], "Hz", 0.01,
                      BAH_DLM_SOURCE, details=det),
        ValidationRow("nastran-bah-dlm-qhh", r["qhh"]["max_rel_error"], 0.0,
                      "max relative error of the elastic QHH block over k (M 0.2, modes 3-8, sign-aligned)", 0.01,
                      BAH_DLM_SOURCE, tolerance_kind="absolute", details={"qhh": r["qhh"]}),
    ]


@row("dlm-vs-theodorsen")
def _dlm_vs_theodorsen():
    """PanelAero DLM chain on ZAERO's 100 m wing (root strip) vs Theodorsen's typical-section GAFs."""
    from models.aero.strip_check import theodorsen_strip_check
    k = [0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0]
    res = theodorsen_strip_check(k)
    return [ValidationRow(
        "dlm-vs-theodorsen", float(res["error"].max()), 0.0,
        "max over k <= 3 of max_ij abs(Q_DLM - Q_Th) / max_ij abs(Q_Th)", 0.03,
        "Theodorsen, NACA Report 496 (b = 0.127 m, a = -0.5, c = 0.5); 100 m x 0.254 m wing, flap from 75 % chord, "
        "Mach 0, 16 chordwise boxes, forces on the mid-span strip (ZAERO's model of the 3-DOF section)",
        tolerance_kind="absolute",
        details={"k": k, "error_vs_k": res["error"].round(5).tolist(),
                 "column_error_h_alpha_beta": res["column_error"].round(5).tolist()})]


@row("spline-rigid-body")
def _spline_rigid_body():
    from models.aero.spline_check import rigid_body_check
    res = rigid_body_check()
    return [ValidationRow(
        "spline-rigid-body", res["max_error"], 0.0,
        "max box displacement/slope error of heave, pitch, roll, yaw (relative to the motion's max)", 1e-8,
        "exact rigid-body kinematics (a thin-plate spline with linear polynomial reproduces them)",
        tolerance_kind="absolute", details=res)]


THESIS_FM = ("Thesis (Aydın 2023) Tables 4.9-4.16: fictitious-mass modes vs direct Nastran modes, frequency error "
             "about 1 % or less, MAC 1.00, for nominal, elevator-, rudder- and all-ailerons-free stiffness")


def _vla_fm_rows():
    from models.vla import build_structure
    det, errs, macs = {}, [], []
    for v in ("actuator", "bush"):
        s = build_structure(v)
        for name, c in s.fm_checks.items():
            det[f"{v}/{name}"] = {"max_error_pct": c["max_error_pct"], "min_mac": c["min_mac_elastic"],
                                  "min_mac_unweighted": c["min_mac_unweighted_elastic"],
                                  "rigid_subspace_mac": c["rigid_subspace_mac"]}
            errs.append(c["max_error_pct"])
            macs.append(c["min_mac_elastic"])
    note = {"variants": det, "n_modes": 40, "cutoff_hz": s.meta["cutoff_hz"],
            "mac": "mass-weighted; the unweighted all-DOF MAC is in the details (massless horn/bracket DOFs "
                   "lower it)"}
    return [
        ValidationRow("fm-frequencies", float(max(errs)), 0.0, "max abs frequency error % (elastic modes)", 1.0,
                      THESIS_FM, tolerance_kind="absolute", details=note),
        ValidationRow("fm-mac", float(min(macs)), 1.0, "min MAC (elastic modes)", 0.01, THESIS_FM,
                      tolerance_kind="absolute", details=note),
    ]


row("fm-frequencies", "fm-mac")(_vla_fm_rows)


@row("bush-vs-actuator-mac")
def _bush_vs_actuator():
    from models.vla.checks import bush_vs_actuator
    d = bush_vs_actuator()
    return [ValidationRow("bush-vs-actuator-mac", d["min_mac"], 1.0, "min MAC, elastic modes below the cut-off",
                          0.01, "Thesis (Aydın 2023) Table 4.8: bush vs actuator implemented GFEM, MAC 1.00, "
                          "frequency differences up to 1.07 %", tolerance_kind="absolute", details=d)]


@row("backup-stiffness-identification")
def _backup_identification():
    from models.vla.checks import backup_validation, rod_formula_check
    d = backup_validation()
    worst = max(max(v["rel_diff_cs"], v["rel_diff_main"]) for v in d.values())
    return [ValidationRow(
        "backup-stiffness-identification", float(worst), 0.0,
        "max relative change of the back-up stiffnesses between two actuator areas (x100)", 1e-3,
        "Thesis (Aydın 2023) Tables 4.2-4.3: back-ups identified with 500 and 5 mm2 actuators are identical",
        tolerance_kind="absolute", details={"surfaces": d, "rod_formula": rod_formula_check()})]


def run_rows(only: str | None = None) -> list[ValidationRow]:
    """Compute all rows (or the one named ``only``)."""
    if only is not None and only not in ROWS:
        raise ValueError(f"no validation row {only!r}; available: {sorted(ROWS)}")
    done, rows = set(), []
    for name, fn in ROWS.items():
        if (only is not None and name != only) or fn in done:
            continue
        done.add(fn)
        rows.extend(r for r in fn() if only is None or r.name == only)
    return rows


def markdown(rows: list[ValidationRow]) -> str:
    """The results table of ``docs/validation.md``."""
    lines = ["| row | ours | reference | unit | error | tolerance | passed | source |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        tol = f"{r.tolerance:.0%}" if r.tolerance_kind == "relative" else f"{r.tolerance:g}"
        err = f"{r.error:.1%}" if r.tolerance_kind == "relative" else f"{r.error:.2g}"
        lines.append(f"| `{r.name}` | {r.value:.4g} | {r.reference:.4g} | {r.unit} | {err} | {tol} | "
                     f"{'yes' if r.passed else '**no**'} | {r.source} |")
    return "\n".join(lines)


def write_document(path: str) -> None:
    """Fill ``docs/validation.template.md`` with freshly computed rows and write ``path``."""
    import datetime
    import runpy
    from pathlib import Path

    import scipy

    rows = run_rows()
    by = {r.name: r for r in rows}
    tpl = (Path(__file__).resolve().parent.parent / "docs" / "validation.template.md").read_text()
    d_nom = by["airfoil-flutter-speed"].details
    d_free = by["airfoil-flutter-speed-free"].details
    fmt = lambda v, f: f"{v:.2f} m/s, {f:.2f} Hz"
    lco = ["| U (m/s) | quantity | ours, Conner set | reference (Conner Fig. 8) | ours, thesis matrices |",
           "|---|---|---|---|---|"]
    for u in CONNER_LCO:
        det = by[f"airfoil-lco-{u:g}"].details
        c, t = det["conner_parameters"], det["thesis_parameters"]
        ref = CONNER_LCO[u]
        for key, i in (("A_rms", 0), ("B_rms", 1), ("H_rms", 2), ("frequency_hz", 3)):
            lco.append(f"| {u:g} | {key} | {c[key]:.4g} | {ref[i]:g} | {t[key]:.4g} |")
        lco.append(f"| {u:g} | character | {c['status']}" + (f" (period {c['period']})" if c["period"] else "") +
                   f" | {'non-periodic' if u == 10.3 else 'periodic'} | {t['status']}" +
                   (f" (period {t['period']})" if t["period"] else "") + " |")
    dft = by["df-vs-time-domain"].details
    lco.append("")
    lco.append("Describing function vs time domain on the low-frequency branch (thesis matrices):")
    lco.append("")
    lco.append("| U (m/s) | time domain max abs(δ) (deg) | describing function (deg) | character |")
    lco.append("|---|---|---|---|")
    for p in dft["low_frequency_branch"]:
        lco.append(f"| {p['speed_m_s']:g} | {p['time_domain_deg']:.3f} | {p['describing_function_deg']:.3f} | "
                   f"{p['status']} |")
    bench = runpy.run_path(str(Path(__file__).resolve().parent.parent / "bench" / "solver_speed.py"),
                           run_name="bench")["run"](repeats=5, equal_accuracy=False)
    btab = ["| case | ours (ms) | baseline (ms) | speedup | error | baseline error |", "|---|---|---|---|---|---|"]
    for c in bench["cases"]:
        btab.append(f"| {c['name']} | {c['time_s'] * 1e3:.1f} | {c['baseline_time_s'] * 1e3:.0f} | "
                    f"{c['speedup']:.0f}x | {c['error']:.1e} | {c['baseline_error']:.1e} |")
    subs = {
        "{{DATE}}": datetime.date.today().isoformat(), "{{NUMPY}}": np.__version__, "{{SCIPY}}": scipy.__version__,
        "{{TABLE}}": markdown(rows),
        "{{F_NOM}}": fmt(by["airfoil-flutter-speed"].value, by["airfoil-flutter-frequency"].value),
        "{{F_NOM_TH}}": fmt(d_nom["thesis_matrices_m_hh_3.293"]["speed_m_s"],
                            d_nom["thesis_matrices_m_hh_3.293"]["frequency_hz"]),
        "{{F_NOM_TH3393}}": fmt(d_nom["thesis_matrices_m_hh_3.393"]["speed_m_s"],
                                d_nom["thesis_matrices_m_hh_3.393"]["frequency_hz"]),
        "{{F_FREE}}": " / ".join(f"{c[0]:.2f}" for c in d_free["crossings_m_s"]) + " m/s",
        "{{F_FREE_TH}}": f"{d_free['thesis_matrices_speed_m_s']:.2f} m/s (first onset)",
        "{{LCO_TABLE}}": "\n".join(lco), "{{BENCH}}": "\n".join(btab),
    }
    for k, v in subs.items():
        tpl = tpl.replace(k, v)
    Path(path).write_text(tpl)


def _main(argv=None):
    import argparse
    p = argparse.ArgumentParser(description="print the validation table (markdown or JSON)")
    p.add_argument("--only")
    p.add_argument("--markdown", action="store_true")
    p.add_argument("--write", help="write the full validation document (docs/validation.md)")
    a = p.parse_args(argv)
    if a.write:
        write_document(a.write)
        return
    rows = run_rows(a.only)
    if a.markdown:
        print(markdown(rows))
    else:
        from .core.jsonify import jsonable
        json.dump(jsonable({"rows": [r.as_dict() for r in rows]}), sys.stdout, indent=1)


# ---------------------------------------------------------------- the RFA gate (issue 15)
#: (row name prefix, how to build the model, its tabulated GAF Mach numbers)
RFA_GATE_MODELS = [("airfoil", lambda: models.build_cached("airfoil"), (0.0,)),
                   ("agard", lambda: models.build_cached("agard"), (0.499, 0.678, 0.901, 0.954)),
                   ("vla-bush", lambda: models.build_cached("vla-bush"), (0.1, 0.3, 0.5, 0.7, 0.9)),
                   ("vla-actuator", lambda: models.build_cached("vla-actuator"), (0.1, 0.3, 0.5, 0.7, 0.9)),
                   ("bah", lambda: __import__("models.nastran.bah", fromlist=["load_bah"]).load_bah().model,
                    (0.0, 0.2))]
RFA_GATE_ROWS = [f"rfa-gate-{name}-{m:g}" for name, _, machs in RFA_GATE_MODELS for m in machs]
#: gate speeds where the model's speed range is not the one to check: the BAH deck's Mach 0.2 FLUTTER card
#: flies 30-450 m/s (its flutter point 394 m/s), its Mach 0 card 4774-5542 m/s (the model's speed range)
RFA_GATE_SPEEDS = {("bah", 0.2): np.linspace(30.0, 450.0, 60)}


def _gate_value(mach_summary: dict) -> float:
    """The worst relative difference of the state space from p-k over the gate's cases (flutter speed and
    frequency); a case that fails without a comparable pair (a flutter only one of them finds, a spurious
    state-space instability) counts as 1 (100 %)."""
    worst, tol = 0.0, mach_summary["tolerance"]
    for c in mach_summary["cases"]:
        ds = [abs(x) for x in (c.get("d_speed"), c.get("d_frequency")) if x is not None]
        d = max(ds, default=0.0)
        worst = max(worst, d if (c["passed"] or d > tol) else 1.0)
    return worst


@row(*RFA_GATE_ROWS)
def _rfa_gate_rows():
    """The fit the time domain integrates (the gated choice, solver.study.gated_rfa: the fewest aerodynamic
    states that pass) against p-k on the tabulated GAFs, per Mach (solver.rfa_gate: the nominal system and
    every element at 0, 0.25, 0.5 x its stiffness, within 2 % in flutter speed and frequency, and no
    state-space instability p-k does not have); where no fit passes, the best one tried.  The details give
    today's former default (4 geometric Roger lags) beside it."""
    from solver.study import rfa_check
    out = []
    for name, build, machs in RFA_GATE_MODELS:
        m = build()
        for mach in machs:
            speeds = RFA_GATE_SPEEDS.get((name, mach))
            kw = {} if speeds is None else {"speeds_m_s": speeds}
            ms = rfa_check(m, [mach], fit="auto", **kw).summary()["machs"][0]
            old = rfa_check(m, [mach], fit="roger", **kw).summary()["machs"][0]
            out.append(ValidationRow(
                f"rfa-gate-{name}-{ms['mach']:g}", _gate_value(ms), 0.0,
                "worst |state space / p-k - 1| (flutter speed, frequency)", 0.02,
                "the project's own frequency-domain answer: p-k on the tabulated GAFs (validated against Nastran's "
                "QHH and Theodorsen); gate of issue 15", tolerance_kind="absolute",
                details={"passed": ms["passed"], "method": ms["method"], "n_lags": ms["n_lags"],
                         "aero_states": ms["aero_states"], "max_fit_error": ms["max_error"],
                         "rms_fit_error": ms["rms_error"], "failure": ms["failure"], "cases": ms["cases"],
                         "tried": len(ms["tried"]),
                         "geometric_4_lags": {"value": _gate_value(old), "passed": old["passed"],
                                              "aero_states": old["aero_states"], "max_fit_error": old["max_error"]}},
                command=f"freeplay rfa-check --model {'<bah.npz>' if name == 'bah' else name} "
                        f"--mach {ms['mach']:g} --fit auto --json"))
    return out


# rows of other models register themselves on import (kept in their own modules)
from . import validation_agard  # noqa: E402,F401
from . import validation_vla  # noqa: E402,F401

if __name__ == "__main__":
    # run through the package module, whose registry the row modules filled
    from freeplay_app import validation as _package_module
    _package_module._main()
