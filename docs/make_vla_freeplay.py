"""Regenerate docs/vla_freeplay.md and its figures (docs/img/vla_*.png): freeplay studies on the aircraft.

    python docs/make_vla_freeplay.py [--workers 2] [--altitude-step-ft 1000]

Needs the ``docs`` extra (matplotlib).  Everything is computed here from the
models and the solver, through the same calls as ``freeplay limits`` and
``freeplay validate`` (thesis chapter 5 for our aircraft): zero-stiffness
flutter maps, the allowable-freeplay tables (per surface, bush and actuator,
combined), time histories and phase portraits, describing function vs time
domain across Mach, scaling check, hinge-moment criterion, initial-condition
table (thesis Table 5.1), per-mode modal extremes (Table 5.2), our table
beside the thesis's.  A few minutes on two cores (the run time is printed and
written into the document).
"""
from __future__ import annotations

import argparse
import datetime
import math
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import models  # noqa: E402
from freeplay_app.core.case import surface_groups, table_surfaces  # noqa: E402
from freeplay_app.core.jobs import envelope_grid_points, limits_table  # noqa: E402
from freeplay_app.validation_vla import (DF_POINTS, HARMONIC_FRACTION_MIN, df_vs_time_domain, disturbance,  # noqa: E402
                                         nearly_harmonic,
                                         harmonic_fraction)
from models.aero.envelope import ENVELOPE  # noqa: E402
from solver.lco import G0  # noqa: E402
from solver.limits import (HINGE_MOMENT_FRACTION, FlightPoint, hinge_moment_amplitude,  # noqa: E402
                           initial_condition_table, modal_extremes, run_many, scaling_check)
from solver.statespace import assemble_state_space  # noqa: E402
from solver.study import gated_rfa, run_lco  # noqa: E402
from solver.timedomain import Disturbance  # noqa: E402

DOCS = ROOT / "docs"
IMG = DOCS / "img"
MODELS = ("vla-bush", "vla-actuator")
KIND = {"vla-bush": "bush", "vla-actuator": "actuator"}
MAP_SURFACES = ("aileron", "elevator", "rudder")
DURATION_S = 5.0
LIMIT_RUN_DEG = 1.0
HISTORY_DEG = 0.4
#: thesis chapter 5 / methodology §11 (its own VLA): allowable freeplay [deg], (actuator, bush)
THESIS = {"aileron": (10.00, 8.72), "elevator": (0.44, 0.36), "rudder": (None, None),
          "combined aileron (elevator at its limit)": (2.90, 3.10)}
#: documented default of the limit hinge moment: q_D · S_cs · c_cs · |C_hδ| · δ_max
CH_DELTA_PER_RAD = 0.6          # plain unbalanced flap, magnitude (order of ESDU/DATCOM values)
DELTA_MAX_DEG = {"aileron": 20.0, "elevator": 25.0, "rudder": 30.0}


def fnum(v, fmt="{:.3f}", none="—"):
    return none if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


# ------------------------------------------------------------------ the RFA gate per Mach
def refused_machs(name, machs) -> dict:
    """{GAF Mach: the gate's one-line refusal} of the Mach numbers whose time-domain fit fails the RFA gate on
    ``name`` (its time histories are refused there, as by ``freeplay lco``; nothing is run at those points)."""
    from solver.rfa_gate import RfaGateError
    out = {}
    for mach in sorted(set(machs)):
        try:
            gated_rfa(models.build_cached(name), mach)
        except RfaGateError as exc:
            out[mach] = str(exc)
    return out


# ------------------------------------------------------------------ zero-stiffness stability maps
def stability_maps(name, points) -> dict:
    """Per surface (and ``"all"`` = nominal): growth rate of the state space with FS = 0 on the surface.

    The system the time domain integrates (the gated RFA's state space, :func:`solver.study.gated_rfa`,
    matched point, tabulated GAF Mach): it flutters when its largest eigenvalue real part is
    > 0 (`StateSpace.growth_rate`); the frequency is that eigenvalue's.
    """
    m = models.build_cached(name)
    groups = surface_groups(m)
    names = [e.name for e in m.elements]
    out = {}
    for s in list(MAP_SURFACES) + ["all"]:
        ratios = np.ones(len(names))
        if s != "all":
            for e in groups[s]:
                ratios[names.index(e)] = 0.0
        rows = []
        for p in points:
            ss = assemble_state_space(m, gated_rfa(m, p.mach, p.density_kg_m3)[0], p.density_kg_m3, p.speed_m_s)
            g, lam = ss.growth_rate(ratios)
            rows.append({"mach": p.flight_mach, "altitude_ft": p.altitude_ft, "flutters": bool(g > 0),
                         "growth_1_s": g, "flutter_frequency_hz": abs(lam.imag) / (2 * np.pi)})
        out[s] = {"points": rows}
    return out


def map_summary(mp) -> dict:
    pts = mp["points"]
    fl = [p for p in pts if p["flutters"]]
    return {"n": len(pts), "n_flutter": len(fl),
            "machs": sorted({p["mach"] for p in fl}),
            "freq_hz": [min((p["flutter_frequency_hz"] or np.nan) for p in fl),
                        max((p["flutter_frequency_hz"] or np.nan) for p in fl)] if fl else None}


def plot_maps(maps, path):
    cols = list(MAP_SURFACES) + ["all"]
    fig, axs = plt.subplots(2, 4, figsize=(14, 6.5), sharex=True, sharey=True)
    for i, name in enumerate(MODELS):
        for j, s in enumerate(cols):
            ax = axs[i, j]
            mp = maps[(name, s)]
            ax.plot(ENVELOPE[:, 0], ENVELOPE[:, 1] / 1e3, "k-", lw=1)
            for p in mp["points"]:
                if p["flutters"]:
                    ax.plot(p["mach"], p["altitude_ft"] / 1e3, "rx", ms=7)
                    ax.annotate(f"{p['flutter_frequency_hz']:.0f}", (p["mach"], p["altitude_ft"] / 1e3),
                                fontsize=6, xytext=(3, 2), textcoords="offset points")
                else:
                    ax.plot(p["mach"], p["altitude_ft"] / 1e3, "o", color="0.6", ms=3)
            ax.set_title(f"{KIND[name]}: " + ("nominal aircraft" if s == "all" else f"{s} stiffness 0"), fontsize=9)
            if i == 1:
                ax.set_xlabel("Mach")
            if j == 0:
                ax.set_ylabel("altitude [1000 ft]")
    fig.suptitle("Unstable at the matched point (x, frequency in Hz): state space with zero hinge stiffness of one "
                 "surface, and the nominal aircraft", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------ time histories
def _point(row) -> FlightPoint:
    return FlightPoint(row["speed_m_s"], row["density_kg_m3"], row["gaf_mach"], row["label"],
                       flight_mach=row["mach"], altitude_ft=row["altitude_ft"])


def history_run(name, element, point, d0=math.radians(HISTORY_DEG), dist=None, duration_s=DURATION_S):
    m = models.build_cached(name)
    return run_lco(m, point.speed_m_s, density_kg_m3=point.density_kg_m3, mach=point.mach, freeplay_rad={element: d0},
                   disturbance=dist or disturbance(element, d0), duration_s=duration_s, element=element)


def seat_resultant_g(st):
    return np.linalg.norm(st.acceleration(), axis=0) / G0


def hinge_rate(st):
    n = st.model.n_modes
    e = st.model.element(st.element)
    return e.hinge_row @ st.result.x[n:2 * n]


def plot_histories(runs, path):
    fig, axs = plt.subplots(2, 3, figsize=(14, 6.5))
    for i, (name, st) in enumerate(runs.items()):
        r = st.result
        k = r.element_names.index(st.element)
        d = np.rad2deg(r.hinge[k])
        axs[i, 0].plot(r.t, d, lw=0.6)
        axs[i, 0].axhline(HISTORY_DEG, color="k", lw=0.5, ls="--")
        axs[i, 0].axhline(-HISTORY_DEG, color="k", lw=0.5, ls="--")
        axs[i, 0].set_ylabel(f"{KIND[name]}: {st.element} δ [deg]")
        axs[i, 1].plot(r.t, seat_resultant_g(st), lw=0.6, color="C1")
        axs[i, 1].set_ylabel("seat acceleration, resultant [g]")
        w = r.t >= st.metrics.window_start_s
        axs[i, 2].plot(d[w], np.rad2deg(hinge_rate(st))[w], lw=0.5, color="C2")
        axs[i, 2].set_xlabel("δ [deg]")
        axs[i, 2].set_ylabel("dδ/dt [deg/s]")
        axs[i, 0].set_title(f"{st.metrics.status}, {st.metrics.frequency_hz:.2f} Hz, amplitude "
                            f"{np.rad2deg(st.metrics.amplitude_rad):.3f} deg", fontsize=9)
        axs[i, 1].set_title(f"RMS over the converged window {fnum(st.metrics.acceleration_rms_g, '{:.4f}')} g",
                            fontsize=9)
        axs[i, 2].set_title("phase portrait (converged window)", fontsize=9)
    for ax in axs[1, :2]:
        ax.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------ DF vs time domain
def plot_df(df, path):
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    for ax, name in zip(axs, MODELS):
        pts = df[name]
        for alt_rank, marker in ((0, "o"), (1, "s")):
            sel = [p for i, p in enumerate(pts) if i % 2 == alt_rank]
            ms = [p["mach"] for p in sel]
            ax.plot(ms, [p["time_domain_deg"] for p in sel], marker, color="C0", mfc="none",
                    label="time domain" if alt_rank == 0 else None)
            ax.plot(ms, [p["describing_function_deg"] for p in sel], marker, color="C3", ms=4,
                    label="describing function" if alt_rank == 0 else None)
        for p in pts:
            ax.annotate(f"{p['altitude_ft'] / 1e3:g}k ft", (p["mach"], p["time_domain_deg"]), fontsize=6,
                        xytext=(4, 0), textcoords="offset points")
        ax.set_xlabel("Mach")
        ax.set_title(f"{KIND[name]}: elevator, freeplay ±{HISTORY_DEG} deg", fontsize=9)
        ax.legend(fontsize=8)
    axs[0].set_ylabel("LCO amplitude max |δ| [deg]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------ hinge-moment default
def limit_hinge_moment_nm(surface: str, element: str) -> dict:
    """Documented default limit hinge moment of ``element`` [N·m]: q_D S c |C_hδ| δ_max (see the document)."""
    from models.vla import VlaParameters
    from solver.atmosphere import matched_point
    p = VlaParameters()
    c = p.controls[surface]
    pf = p.planform(c.parent)
    eta = np.linspace(c.eta_start, c.eta_end, 201)
    chord_cs = (1.0 - c.hinge_fraction) * pf.chord(eta)
    span = pf.span_m * (c.eta_end - c.eta_start)
    sides = 2 if surface == "elevator" else 1             # one elevator element joins both halves
    area = sides * span * float(np.mean(chord_cs))
    cbar = float(np.mean(chord_cs))
    v, rho = max((matched_point(m, h * 0.3048) for m, h in ENVELOPE[:-1]), key=lambda x: 0.5 * x[1] * x[0] ** 2)
    q = 0.5 * rho * v * v
    return {"area_m2": area, "chord_m": cbar, "q_pa": q, "delta_max_deg": DELTA_MAX_DEG[surface],
            "limit_nm": q * area * cbar * CH_DELTA_PER_RAD * math.radians(DELTA_MAX_DEG[surface])}


# ------------------------------------------------------------------ document
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--altitude-step-ft", type=float, default=1000.0,
                    help="altitude step of the limits grid [ft] (default 1000; `freeplay limits` uses 500)")
    ap.add_argument("--quick", action="store_true",
                    help="actuator table at the bush's critical points only, without its combined case, and its "
                         "describing-function check at one point (for a loaded machine)")
    a = ap.parse_args(argv)
    t_start = time.perf_counter()
    timing = {}
    IMG.mkdir(exist_ok=True)

    def tick(label, t0):
        timing[label] = time.perf_counter() - t0
        print(f"{label}: {timing[label]:.1f} s", flush=True)

    grid = envelope_grid_points(models.build_cached("vla-bush"), a.altitude_step_ft)
    refused = {name: refused_machs(name, [p.mach for p in grid]) for name in MODELS}
    t0 = time.perf_counter()
    maps = {}
    for name in MODELS:
        for s, mp in stability_maps(name, [p for p in grid if p.mach not in refused[name]]).items():
            maps[(name, s)] = mp
    plot_maps(maps, IMG / "vla_flutter_maps.png")
    tick("zero-stiffness stability maps", t0)

    tables = {}
    # the runs go to a local Dask cluster of --workers processes (1: this process)
    import contextlib
    stack = contextlib.ExitStack()
    ex = None
    if a.workers > 1:
        from freeplay_app.core.engine import executor
        from freeplay_app.core.shared_models import sharing_models
        ex = stack.enter_context(sharing_models(stack.enter_context(executor(workers=a.workers))))
    t0 = time.perf_counter()
    m = models.build_cached("vla-bush")
    tables["vla-bush"] = limits_table(m, table_surfaces(m), grid, math.radians(LIMIT_RUN_DEG),
                                      lambda d0: Disturbance("hinge", 2.0 * d0), DURATION_S, ex, combined=True)
    tables["vla-bush"]["n_points"] = len(grid)
    tables["vla-bush"]["points_note"] = f"{len(grid)} grid points"
    tick("limits table vla-bush", t0)
    # the actuator runs on the exponential integrator: its table is searched over the same grid as the bush's
    # (with --quick: at the bush's critical points and M 0.5 / 13,075 ft, without its combined case)
    from freeplay_app.validation_vla import IDENTITY_POINT, matched
    if a.quick:
        crit = [_point(r) for r in tables["vla-bush"]["surfaces"] if r["allowable_freeplay_deg"] is not None]
        c = tables["vla-bush"].get("combined") or {}
        crit += [_point(c[k]) for k in ("uniform", "fixed-tightest") if k in c]
        apts = []
        for p in crit + [matched(*IDENTITY_POINT)]:
            if all(p.label != q.label for q in apts):
                apts.append(p)
        note = "the bush's critical points and M 0.5, 13,075 ft, without the combined case (`--quick`): " + \
            "; ".join(p.label for p in apts)
    else:
        apts = [p for p in grid if p.mach not in refused["vla-actuator"]]
        note = (f"the same {len(grid)} grid points" if len(apts) == len(grid) else
                f"the {len(apts)} of the same {len(grid)} grid points whose GAF Mach passes the RFA gate (GAF Mach "
                + ", ".join(f"{mc:g}" for mc in refused["vla-actuator"]) + " refused, see Aerodynamics above)")
    t0 = time.perf_counter()
    m = models.build_cached("vla-actuator")
    tables["vla-actuator"] = limits_table(m, table_surfaces(m), apts, math.radians(LIMIT_RUN_DEG),
                                          lambda d0: Disturbance("hinge", 2.0 * d0), DURATION_S, ex,
                                          combined=not a.quick)
    stack.close()
    tables["vla-actuator"]["n_points"] = len(apts)
    tables["vla-actuator"]["points_note"] = note
    tick("limits table vla-actuator", t0)

    # the elevator study point: its critical point on the bush (else the M 0.5 / 13,075 ft corner)
    el_row = {r["surface"]: r for r in tables["vla-bush"]["surfaces"]}["elevator"]
    study_pt = _point(el_row) if el_row["allowable_freeplay_deg"] is not None else matched(*IDENTITY_POINT)
    study_note = "the bush elevator's critical point"
    if any(study_pt.mach in refused[name] for name in MODELS):
        study_note = (f"the bush elevator's critical point {study_pt.label} is refused for the actuator (RFA gate at "
                      f"Mach {study_pt.mach:g}), so both run at the envelope corner")
        study_pt = matched(*IDENTITY_POINT)

    t0 = time.perf_counter()
    runs = {name: history_run(name, "elevator", study_pt) for name in MODELS}
    plot_histories(runs, IMG / "vla_time_histories.png")
    tick("time histories", t0)

    t0 = time.perf_counter()
    df = {"vla-bush": df_vs_time_domain("vla-bush", "elevator", DF_POINTS, math.radians(HISTORY_DEG)),
          "vla-actuator": df_vs_time_domain("vla-actuator", "elevator",
                                            [q for q in (DF_POINTS[3:4] if a.quick else DF_POINTS[::2])
                                             if q[0] not in refused["vla-actuator"]], math.radians(HISTORY_DEG))}
    plot_df(df, IMG / "vla_df_vs_time_domain.png")
    tick("describing function vs time domain", t0)

    t0 = time.perf_counter()
    scaling, hinge = {}, {}
    for name in MODELS:
        m = models.build_cached(name)
        groups = surface_groups(m)
        for r in tables[name]["surfaces"]:
            if r["allowable_freeplay_deg"] is None or (name == "vla-actuator" and r["surface"] != "elevator"):
                continue
            el = groups[r["surface"]][0]
            pt = _point(r)
            d0 = math.radians(LIMIT_RUN_DEG)
            fp = {e: d0 for e in groups[r["surface"]]}
            st = run_lco(m, pt.speed_m_s, density_kg_m3=pt.density_kg_m3, mach=pt.mach, freeplay_rad=fp,
                         disturbance=disturbance(el, d0), duration_s=DURATION_S, element=el)
            st2 = run_lco(m, pt.speed_m_s, density_kg_m3=pt.density_kg_m3, mach=pt.mach,
                          freeplay_rad={e: 2 * d0 for e in fp}, disturbance=disturbance(el, 2 * d0),
                          duration_s=DURATION_S, element=el)
            a1, a2 = st.metrics.acceleration_rms_g, st2.metrics.acceleration_rms_g
            scaling[(name, r["surface"])] = {"amplitude_ratio": st2.metrics.amplitude_rad / st.metrics.amplitude_rad,
                                             "acceleration_ratio": (a2 / a1) if a1 else None,
                                             "status": [st.metrics.status, st2.metrics.status]}
            # hinge moment at the allowable freeplay: the moment scales with δ0 like everything else
            allow = math.radians(r["allowable_freeplay_deg"])
            hm = hinge_moment_amplitude(st) * allow / d0
            lim = limit_hinge_moment_nm(r["surface"], el)
            hinge[(name, r["surface"])] = {**lim, "lco_hinge_moment_nm": hm,
                                           "ratio": hm / (HINGE_MOMENT_FRACTION * lim["limit_nm"]),
                                           "allowable_by_hinge_deg": r["allowable_freeplay_deg"] *
                                           (HINGE_MOMENT_FRACTION * lim["limit_nm"]) / hm if hm > 0 else None}
    # the scaling_check helper itself, once, as the reference implementation of the second-δ0 check
    sc_ref = scaling_check(models.build_cached("vla-bush"), "elevator", study_pt, math.radians(HISTORY_DEG),
                           disturbance=disturbance("elevator", math.radians(HISTORY_DEG)), duration_s=DURATION_S)
    tick("scaling and hinge moment", t0)

    t0 = time.perf_counter()
    d0 = math.radians(HISTORY_DEG)
    dists = [("hinge 0.5 δ0", Disturbance("hinge", 0.5 * d0, element="elevator")),
             ("hinge 2 δ0 (default)", Disturbance("hinge", 2 * d0, element="elevator")),
             ("hinge 10 δ0", Disturbance("hinge", 10 * d0, element="elevator")),
             ("hinge 0.1 rad", Disturbance("hinge", 0.1, element="elevator")),
             ("pilot pulse 2 δ0, 0.1 s", Disturbance("pulse", 2 * d0, element="elevator", duration_s=0.1))]
    ic = {}
    for name in ("vla-bush",):
        rows = initial_condition_table(models.build_cached(name), study_pt, [d for _, d in dists],
                                       freeplay_rad={"elevator": d0}, duration_s=DURATION_S, element="elevator")
        ic[name] = [(lab, r) for (lab, _), r in zip(dists, rows)]
    extremes = {name: modal_extremes(runs[name]) for name in MODELS}
    tick("initial conditions and modal extremes", t0)

    total = time.perf_counter() - t_start
    md = document(a, maps, tables, study_pt, runs, df, scaling, sc_ref, hinge, ic, extremes, timing, total,
                  refused, study_note)
    (DOCS / "vla_freeplay.md").write_text(md)
    print(f"wrote docs/vla_freeplay.md in {total:.0f} s")
    return 0


def _surface_table(tables):
    lines = ["| surface | element | allowable freeplay (deg) | critical point | seat accel. at 1 deg (g) | LCO freq. (Hz) "
             "| within the modal cut-off (deg, point, Hz) |",
             "|---|---|---|---|---|---|---|"]
    for name in MODELS:
        for r in tables[name]["surfaces"]:
            a = r["allowable_freeplay_deg"]
            cw = r.get("critical_within_cutoff")
            band = ("—" if "model_cutoff_hz" not in r else
                    f"no LCO below {r['model_cutoff_hz']:g} Hz" if cw is None else
                    f"±{r['allowable_within_cutoff_deg']:.3f}, {cw['label']}, {cw['frequency_hz']:.1f}")
            flag = " (above the cut-off)" if r.get("critical_above_cutoff") else ""
            lines.append(f"| {r['surface']} | {KIND[name]} | {fnum(a, '±{:.3f}', 'no LCO')} | "
                         f"{r['label'] or '—'} | {fnum(r['seat_accel_rms_g'], '{:.4f}')} | "
                         f"{fnum(r['frequency_hz'], '{:.2f}')}{flag} | {band} |")
        c = tables[name].get("combined") or {}
        for meth in ("fixed-tightest", "uniform"):
            if meth in c:
                x = c[meth]
                fp = ", ".join(f"{k} ±{v:.3f}" for k, v in x["freeplay_deg"].items())
                lines.append(f"| combined ({meth}) | {KIND[name]} | {fp} | {x['label']} | "
                             f"{fnum(x['seat_accel_rms_g'], '{:.4f}')} (at these freeplays) | — | — |")
    return "\n".join(lines)


def _findings(maps, tables):
    out = []
    for name in MODELS:
        rows = {r["surface"]: r for r in tables[name]["surfaces"]}
        with_lco = {k: r["allowable_freeplay_deg"] for k, r in rows.items() if r["allowable_freeplay_deg"] is not None}
        tight = min(with_lco, key=with_lco.get) if with_lco else None
        k = KIND[name]
        if tables[name]["n_points"] < len(tables["vla-bush"]["surfaces"][0]["points"]):
            k += f" (searched at {tables[name]['n_points']} points only)"
        el_most = tight == "elevator"
        out.append(f"* **{k}: elevator most critical?** " + (
            f"yes — ±{with_lco['elevator']:.3f} deg, the smallest allowable freeplay." if el_most else
            (f"no — the tightest surface is the {tight} (±{with_lco[tight]:.3f} deg)." if tight else
             "no surface has an LCO in the envelope.")))
        ms = map_summary(maps[(name, "rudder")])
        r_no = rows.get("rudder", {}).get("allowable_freeplay_deg") is None
        expl = (f"its zero-stiffness flutter map has no flutter point inside the envelope ({ms['n']} points), "
                "so by Kholodar's criterion no LCO can exist" if ms["n_flutter"] == 0 else
                f"its zero-stiffness map flutters at {ms['n_flutter']} of {ms['n']} points (Mach "
                f"{', '.join(f'{x:g}' for x in ms['machs'])}, {ms['freq_hz'][0]:.0f}-{ms['freq_hz'][1]:.0f} Hz)")
        if r_no and ms["n_flutter"] > 0:
            tail = ("; the zero-stiffness instability is necessary for an LCO, not sufficient: at the points "
                    "searched the free rudder's motion does not settle into an LCO.")
        elif r_no:
            tail = "."
        else:
            tail = ("; the free rudder reaches an LCO there, unlike the thesis's aircraft, whose rudder map had no "
                    "flutter inside its envelope.")
        rf = rows.get("rudder", {}).get("frequency_hz")
        if not r_no and rf and ms["freq_hz"] and not (0.9 * ms["freq_hz"][0] <= rf <= 1.1 * ms["freq_hz"][1]):
            tail += (f" Its critical LCO ({rf:.1f} Hz at {rows['rudder']['label']}) is not at the zero-stiffness "
                     "flutter frequency of the map: the rudder's freeplay drives another mode (compare the "
                     "nominal aircraft's instability frequencies in §1).")
        out.append(f"* **{k}: rudder without LCO?** " + ("yes — " if r_no else "no — ") + expl + tail)
        c = tables[name].get("combined")
        if c and "fixed-tightest" in c and len(with_lco) > 1:
            ft = c["fixed-tightest"]["freeplay_deg"]
            lower = [s for s in with_lco if s != tight and ft[s] < with_lco[s] * (1 - 1e-6)]
            out.append(f"* **{k}: combined tighter than alone?** " + (
                "yes — with the " + tight + " at its limit, " + ", ".join(
                    f"{s} ±{ft[s]:.3f} deg instead of ±{with_lco[s]:.3f}" for s in lower) + "." if lower else
                "no — with the " + tight + " fixed at its limit the others keep their own limits "
                "(" + c["fixed-tightest"]["note"] + "); the uniform method gives "
                f"{', '.join(f'{s} ±{v:.3f}' for s, v in c['uniform']['freeplay_deg'].items())} deg "
                f"({c['uniform']['note']} at its critical point {c['uniform']['label']}): the surfaces' LCOs "
                "occur at different points and frequencies, so at no grid point do two of them add up."))
        elif c:
            out.append(f"* **{k}: combined tighter than alone?** only {len(with_lco)} surface(s) with an LCO: "
                       "the combined case is that surface alone.")
    return "\n".join(out)


def rfa_paragraph(machs=(0.3, 0.5, 0.7, 0.9)) -> str:
    """Which fit every time history and state-space map below integrates, per model and GAF Mach."""
    parts = []
    for name in MODELS:
        m = models.build_cached(name)
        fits = []
        for mach in machs:
            _, c = gated_rfa(m, mach, accept=True)
            if not c.passed:
                fits.append(f"Mach {mach:g} no fit passes the gate ({len(c.tried) + 1} tried): refused")
                continue
            fits.append(f"Mach {mach:g} {c.method} ({c.n_lags} lags, {c.aero_states} aerodynamic states, fit error "
                        f"{c.max_error:.1%}, gate {'passed' if c.passed else 'FAILED'})")
        parts.append(f"{KIND[name]}: " + "; ".join(fits))
    return ("Aerodynamics: every time history, allowable freeplay and state-space map below integrates the gated "
            "rational approximation of its GAF Mach (`solver.study.gated_rfa`, the fit with the fewest aerodynamic "
            "states whose state space reproduces p-k's flutter speed and frequency within 2 %, nominal and each "
            "element at 0, 0.25, 0.5 × its stiffness; the shipped table `models/data/rfa_fits`): "
            + " — ".join(parts) + ". (Before issue 15 the time domain integrated the ungated 4-lag geometric "
            "Roger fit, 136 aerodynamic states at every Mach.) The describing-function amplitudes (§4) still come "
            "from the eigenvalues of that Roger fit's state space (`solver.study.describing_function_curve`).\n")


def document(a, maps, tables, study_pt, runs, df, scaling, sc_ref, hinge, ic, extremes, timing, total,
             refused=None, study_note="the bush elevator's critical point"):
    date = datetime.date.today().isoformat()
    L = []
    add = L.append
    add("# Freeplay studies on the aircraft (thesis chapter 5, our VLA)\n")
    add(f"Generated by `python docs/make_vla_freeplay.py --workers {a.workers} --altitude-step-ft "
        f"{a.altitude_step_ft:g}{' --quick' if a.quick else ''}` on {date} in {total:.0f} s (needs the `docs` extra). Every number below is "
        "computed by that command through the same calls as `freeplay limits` and `freeplay validate`; nothing is "
        "typed in except the thesis's values (methodology §11) and the hinge-moment defaults stated below.\n")
    add("Models: `vla-bush` and `vla-actuator` (`docs/vla_model.md`, `docs/vla_aero.md`), the six rigid-body "
        "modes omitted as in the thesis (eq. 4.40), freeplay applied to one surface at a time (the others at "
        "nominal stiffness) unless *combined*. Flight points are matched (V = M a(h), ρ(h), US 1976 atmosphere) "
        "at the tabulated GAF Mach numbers 0.3, 0.5, 0.7, 0.9. Criterion: RMS of the resultant seat "
        "acceleration (seat_ax, seat_ay, seat_az) over the converged window ≤ 0.12 g; δ_allow = δ0 · 0.12 g / "
        "a_rms(δ0) (methodology §10). Runs: 5 s, exact piecewise-affine propagator where it applies, the initial "
        "disturbance a hinge rotation of 2 δ0 of the studied surface (the `freeplay` CLI default for aircraft).\n")
    add(rfa_paragraph())
    for name, bad in (refused or {}).items():
        for mach, msg in bad.items():
            add(f"**{KIND[name]}, GAF Mach {mach:g}: refused.** {msg.split('. The time domain')[0]}. No time history "
                f"of the {KIND[name]} aircraft is run at the grid points of that table (the maps and tables below leave "
                "them out; `freeplay lco` refuses them the same way, `--accept-rfa` would run them on a state space "
                "that does not reproduce p-k).\n")

    add("## Command line\n")
    add("```bash\n"
        "# one run at a matched point (adds seat_accel_rms_g and allowable_freeplay_deg to the airfoil fields)\n"
        "freeplay lco --model vla-bush --surface elevator --mach 0.5 --altitude-ft 13075 --freeplay-deg 0.4 --json\n"
        "# all surfaces at once, per-surface freeplay (NAME=DEG pairs, comma-separated or repeated flags;\n"
        "# surfaces left out get no freeplay; NAME is a surface - aileron = both ailerons - or an element)\n"
        "freeplay lco --model vla-actuator --surface all --freeplay-deg elevator=0.4,rudder=0.3 "
        "--freeplay-deg aileron=2 --mach 0.5 --altitude-ft 13075 --json\n"
        "# the allowable-freeplay table over the envelope grid (progress bar on a terminal, local processes)\n"
        "freeplay limits --model vla-bush --combined --json [--surfaces elevator,rudder] "
        "[--altitude-step-ft 500 | --points corners | --at 0.5,13075 --at 0.3,15000] [--workers 2]\n"
        "```\n")
    add("`lco --surface all` reports `allowable_scale` = 0.12 g / a_rms and `allowable_freeplay_deg` per element "
        "(all freeplays scaled by that one factor) and the hinge amplitude of every element (`elements`). "
        "`limits` prints `{\"surfaces\": [{\"surface\", \"allowable_freeplay_deg\" (null where no LCO exists), "
        "\"mach\", \"altitude_ft\", \"seat_accel_rms_g\", ...}], \"combined\": {\"fixed-tightest\": {...}, "
        "\"uniform\": {...}}}` with the critical point of each; `seat_accel_rms_g` of a surface is the value at "
        "its critical point for the run freeplay (`--freeplay-deg`, default 1 deg). Bad input (freeplay ≤ 0 or "
        "NaN, a surface the model does not have, a point outside the envelope, --mach without --altitude-ft) exits "
        "with status 2 and a message naming the parameter and its allowed range.\n")
    add("## 1. Where LCO can exist: zero-stiffness flutter maps\n")
    add("Kholodar's criterion (methodology §8): an LCO needs the aircraft with zero hinge stiffness of the surface "
        "to flutter at the point. Shown here for the system the time domain integrates: the RFA state space at "
        "each matched grid point of §2 with FS = 0 on the surface (`StateSpace.growth_rate`: unstable when its "
        "largest eigenvalue real part is > 0; frequency of that eigenvalue). The p-k maps of the same criterion "
        "are `freeplay envelope-map --surface elevator` (`docs/vla_aero.md`); they take about 15 s per point on "
        "this machine, too slow for this generator.\n")
    add("![flutter maps](img/vla_flutter_maps.png)\n")
    add("| model | map | points fluttering | Mach numbers | flutter frequency (Hz) |")
    add("|---|---|---|---|---|")
    for name in MODELS:
        for s in list(MAP_SURFACES) + ["all"]:
            ms = map_summary(maps[(name, s)])
            add(f"| {KIND[name]} | {'nominal aircraft' if s == 'all' else s + ' stiffness 0'} | "
                f"{ms['n_flutter']} / {ms['n']} | {', '.join(f'{x:g}' for x in ms['machs']) or '—'} | "
                + (f"{ms['freq_hz'][0]:.1f}-{ms['freq_hz'][1]:.1f}" if ms["freq_hz"] else "—") + " |")
    add("")

    add("## 2. Allowable freeplay per surface and element, and combined\n")
    n = tables["vla-bush"]["n_points"]
    add(f"Bush: over {n} matched grid points inside the envelope (altitude step {a.altitude_step_ft:g} ft); "
        f"actuator (exponential integrator): at {tables['vla-actuator']['points_note']}. One 5 s run "
        f"per surface and point at δ0 = {LIMIT_RUN_DEG:g} deg; the allowable freeplay is the smallest over the "
        "points (its critical point). `aileron` = both ailerons with the same freeplay (symmetric and "
        "antisymmetric motion free). Combined (thesis 5.2.4/5.3.4): *fixed-tightest* keeps the tightest surface "
        "at its own limit and lowers the others by one factor (bisection) at the candidate points (the "
        "surfaces' critical points and the uniform critical point); *uniform* scales all surfaces' own limits "
        "by one factor, searched over all grid points. Same as `freeplay limits --model vla-bush --combined "
        f"--altitude-step-ft {a.altitude_step_ft:g}`.\n")
    add(_surface_table(tables))
    add("")
    runs_n = {name: tables[name]["runs"] for name in MODELS}
    add(f"Time-domain runs: bush {runs_n['vla-bush']}, actuator {runs_n['vla-actuator']} "
        f"(limits tables {timing.get('limits table vla-bush', 0):.0f} s and "
        f"{timing.get('limits table vla-actuator', 0):.0f} s with {a.workers} workers).\n")

    add("### Our table beside the thesis's (methodology §11)\n")
    add("| | thesis actuator | thesis bush | ours actuator | ours bush |")
    add("|---|---|---|---|---|")
    rows = {name: {r["surface"]: r["allowable_freeplay_deg"] for r in tables[name]["surfaces"]} for name in MODELS}
    for s in ("aileron", "elevator", "rudder"):
        th = THESIS[s]
        add(f"| {s} | {fnum(th[0], '±{:.2f}', 'no LCO')} | {fnum(th[1], '±{:.2f}', 'no LCO')} | "
            f"{fnum(rows['vla-actuator'].get(s), '±{:.3f}', 'no LCO')} | "
            f"{fnum(rows['vla-bush'].get(s), '±{:.3f}', 'no LCO')} |")
    comb = {name: (tables[name].get("combined") or {}).get("fixed-tightest") for name in MODELS}
    th = THESIS["combined aileron (elevator at its limit)"]

    def ca(name):
        c = comb[name]
        return fnum(c["freeplay_deg"].get("aileron") if c else None, "±{:.3f}", "—")
    add(f"| combined: aileron with the tightest surface at its limit | ±{th[0]:.2f} | ±{th[1]:.2f} | "
        f"{ca('vla-actuator')} | {ca('vla-bush')} |")
    add("")
    add("Our aircraft is not the thesis's (different structure, actuator sizing and aerodynamics), so the numbers "
        "differ; the method and the qualitative findings are what we check:\n")
    add(_findings(maps, tables))
    add("")

    add("## 3. Time histories and phase portraits (thesis Figs 5.2-5.5)\n")
    add(f"Elevator, freeplay ±{HISTORY_DEG} deg, at {study_pt.label} ({study_note}), bush "
        "(top) and actuator (bottom): hinge rotation, resultant seat acceleration, phase portrait over the "
        "converged window.\n")
    add("![time histories](img/vla_time_histories.png)\n")
    add("| | status | amplitude (deg) | frequency (Hz) | seat accel. RMS (g) | harmonic fraction | allowable (deg) |")
    add("|---|---|---|---|---|---|---|")
    for name, st in runs.items():
        add(f"| {KIND[name]} | {st.metrics.status} | {np.rad2deg(st.metrics.amplitude_rad):.4f} | "
            f"{st.metrics.frequency_hz:.3f} | {fnum(st.metrics.acceleration_rms_g, '{:.4f}')} | "
            f"{fnum(harmonic_fraction(st) if st.metrics.is_lco else None, '{:.3f}')} | "
            f"{fnum(None if st.allowable_freeplay_rad is None else math.degrees(st.allowable_freeplay_rad))} |")
    add("")

    add("## 4. Describing function vs time domain across Mach (thesis Figs 5.8, 5.21)\n")
    add(f"Elevator ±{HISTORY_DEG} deg at two altitudes per GAF Mach (row `vla-df-vs-time-domain` for the bush). "
        f"Compared within 10 % where the LCO is nearly harmonic (periodic, and the fundamental carries ≥ "
        f"{HARMONIC_FRACTION_MIN:.0%} of the variance of δ; an aperiodic LCO is amplitude-modulated, which a "
        f"single harmonic does not describe).\n")
    add("![DF vs time domain](img/vla_df_vs_time_domain.png)\n")
    add("| model | Mach | altitude (ft) | status | time domain (deg) | DF (deg) | difference | harmonic fraction | "
        "TD / DF frequency (Hz) |")
    add("|---|---|---|---|---|---|---|---|---|")
    for name in MODELS:
        for p in df[name]:
            add(f"| {KIND[name]} | {p['mach']:g} | {p['altitude_ft']:g} | {p['status']} | "
                f"{fnum(p['time_domain_deg'], '{:.4f}')} | {fnum(p['describing_function_deg'], '{:.4f}')} | "
                f"{fnum(p['relative_difference'], '{:.1%}')} | {fnum(p['harmonic_fraction'], '{:.3f}')} | "
                f"{fnum(p['time_domain_hz'], '{:.2f}')} / {fnum(p['describing_function_hz'], '{:.2f}')} |")
    add("")
    add(df_explanation(df))
    add("")

    add("## 5. Scaling check (second δ0)\n")
    add(f"At each surface's critical point, δ0 = {LIMIT_RUN_DEG:g} and {2 * LIMIT_RUN_DEG:g} deg (disturbance "
        "scaled too): the ratios must be 2 if the allowable freeplay from one run is right.\n")
    add("| surface | element | amplitude ratio | seat-acceleration ratio | status |")
    add("|---|---|---|---|---|")
    for (name, s), v in scaling.items():
        add(f"| {s} | {KIND[name]} | {v['amplitude_ratio']:.6f} | {fnum(v['acceleration_ratio'], '{:.6f}')} | "
            f"{' / '.join(v['status'])} |")
    add("")
    add(f"`solver.limits.scaling_check` on the bush elevator at ±{HISTORY_DEG} deg at the same point: amplitude "
        f"ratio {sc_ref['amplitude_ratio']:.6f}, acceleration ratio {fnum(sc_ref['acceleration_ratio'], '{:.6f}')}.\n")

    add("## 6. Hinge-moment criterion\n")
    add(f"LCO hinge moment ≤ {HINGE_MOMENT_FRACTION:.0%} of the limit hinge moment (Anderson et al., the "
        "criterion the thesis left as future work; `solver.limits.hinge_moment_ratio`). **Default limit hinge "
        "moment** (an estimate, documented here; the app lets the user enter the real one): the aerodynamic "
        f"hinge moment at full deflection at the envelope's largest dynamic pressure, M_lim = q_D · S_cs · c_cs · "
        f"|C_hδ| · δ_max with |C_hδ| = {CH_DELTA_PER_RAD} /rad (a plain unbalanced flap), δ_max aileron "
        f"{DELTA_MAX_DEG['aileron']:g}, elevator {DELTA_MAX_DEG['elevator']:g}, rudder {DELTA_MAX_DEG['rudder']:g} "
        "deg, S_cs and c_cs (mean chord behind the hinge line) from `models/vla/geometry.py` (the elevator element "
        "joins both halves). The LCO hinge moment (max |T(δ)| over the converged window) is taken at the "
        "allowable freeplay of the acceleration criterion (it scales with δ0).\n")
    add("| surface | element | S_cs (m²) | c_cs (m) | q_D (kPa) | limit hinge moment (N·m) | LCO hinge moment at the "
        "allowable freeplay (N·m) | ratio to 10 % | allowable by hinge moment (deg) |")
    add("|---|---|---|---|---|---|---|---|---|")
    for (name, s), v in hinge.items():
        add(f"| {s} | {KIND[name]} | {v['area_m2']:.3f} | {v['chord_m']:.3f} | {v['q_pa'] / 1e3:.1f} | "
            f"{v['limit_nm']:.0f} | {v['lco_hinge_moment_nm']:.1f} | {v['ratio']:.3f} | "
            f"{fnum(v['allowable_by_hinge_deg'])} |")
    add("")

    add("## 7. Initial conditions (thesis Table 5.1)\n")
    add(f"Elevator ±{HISTORY_DEG} deg at {study_pt.label}: the LCO reached from different initial disturbances "
        "(time to converge = start of the converged window).\n")
    add("| element | disturbance | status | amplitude (deg) | frequency (Hz) | seat accel. RMS (g) | time to converge (s) |")
    add("|---|---|---|---|---|---|---|")
    for name in ic:
        for lab, r in ic[name]:
            add(f"| {KIND[name]} | {lab} | {r['status']} | {r['hinge_amplitude_deg']:.4f} | "
                f"{fnum(r['frequency_hz'], '{:.3f}')} | {fnum(r['acceleration_rms_g'], '{:.4f}')} | "
                f"{r['time_to_converge_s']:.2f} |")
    add("")

    add("## 8. Bush vs actuator: per-mode maximum modal response (thesis Table 5.2)\n")
    add(f"Same elevator run as §3 (±{HISTORY_DEG} deg at {study_pt.label}); max |ξ|, |ξ'|, |ξ''| over the "
        "converged window, the 10 modes with the largest displacement on the bush.\n")
    b = extremes["vla-bush"]
    ac = {r["mode"]: r for r in extremes["vla-actuator"]}
    top = sorted(b, key=lambda r: -r["max_displacement"])[:10]
    add("| mode | bush ξ | bush ξ' | bush ξ'' | actuator ξ | actuator ξ' | actuator ξ'' |")
    add("|---|---|---|---|---|---|---|")
    for r in top:
        q = ac.get(r["mode"])
        add(f"| {r['mode']} | {r['max_displacement']:.3e} | {r['max_velocity']:.3e} | {r['max_acceleration']:.3e} | "
            + (f"{q['max_displacement']:.3e} | {q['max_velocity']:.3e} | {q['max_acceleration']:.3e} |" if q else
               "— | — | — |"))
    add("\nThe two variants have their own mode sets (fictitious-mass bases of different structures), so a mode "
        "name matches only where the actuator model has a mode of that name.\n")

    add("## Run time\n")
    add("| step | s |\n|---|---|")
    for k, v in timing.items():
        add(f"| {k} | {v:.1f} |")
    add(f"| total | {total:.1f} |\n")
    return "\n".join(L)


def df_explanation(df) -> str:
    out = []
    for name in MODELS:
        pts = [p for p in df[name] if p["status"].startswith("lco")]
        harm = [p for p in pts if nearly_harmonic(p)]
        big = [p for p in pts if np.isfinite(p["relative_difference"]) and p["relative_difference"] > 0.10]
        nodf = [p for p in pts if not np.isfinite(p["describing_function_deg"])]
        worst = max((p["relative_difference"] for p in harm if np.isfinite(p["relative_difference"])), default=None)
        s = (f"* {KIND[name]}: {len(pts)} of {len(df[name])} points have an LCO; {len(harm)} are nearly harmonic"
             + (f", where the largest DF/time-domain difference is {worst:.1%}" if worst is not None else "") + ".")
        if big:
            s += (" Differences above 10 %: " + "; ".join(
                f"M {p['mach']:g} {p['altitude_ft']:g} ft {p['relative_difference']:.0%} (harmonic fraction "
                f"{p['harmonic_fraction']:.2f})" for p in big) + ". The describing function keeps only the "
                "first harmonic of a zero-mean sinusoidal δ; where the fundamental carries less of the motion "
                "(harmonics from the impacts at ±δ0, several modes taking part, a mean offset), the equivalent "
                "linearisation misses the amplitude, as on the airfoil's low-frequency branch.")
        if nodf:
            s += (" No stable describing-function solution at " + ", ".join(
                f"M {p['mach']:g} {p['altitude_ft']:g} ft" for p in nodf) + " although the time domain finds an "
                "LCO: the DF search of `solver.describing_function` lowers the stiffness ratio until the linear "
                "system flutters; a solution outside its search or only on an unstable branch is not reported.")
        out.append(s)
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
