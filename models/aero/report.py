"""Figures and tables of ``docs/vla_aero.md``: ``python -m models.aero.report``.

Writes ``docs/img/aero_panels.png`` (the VLA box model, boxes coloured by
surface / control surface) and prints the markdown tables (layout rule
numbers, DLM vs Theodorsen error vs k, spline rigid-body errors).
Needs matplotlib (extra ``docs``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["panels_figure", "tables", "rfa_figure", "vg_figure", "map_figure", "aircraft", "sized", "actuator_sets",
           "main"]

DOCS = Path(__file__).resolve().parents[2] / "docs"


def panels_figure(path=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    from .vla_panels import vla_aero_grid
    g = vla_aero_grid()
    colours = {"": "#c8d7ea", "aileron": "#e4572e", "flap": "#f3a712", "elevator": "#29335c", "rudder": "#669bbc"}
    fc = [colours[next((k for k in colours if k and str(c).startswith(k)), "")] for c in g.control]
    fc = ["#9fb8ad" if s == "bridge" and c == "" else f for s, c, f in zip(g.surface, g.control, fc)]
    fig = plt.figure(figsize=(9, 6))
    ax = fig.add_subplot(111, projection="3d")
    ax.add_collection3d(Poly3DCollection(g.corners, facecolors=fc, edgecolors="k", linewidths=0.2))
    ax.set_xlim(0, 7)
    ax.set_ylim(-4.5, 4.5)
    ax.set_zlim(-1.5, 2.5)
    ax.set_box_aspect((7, 9, 4))
    ax.view_init(elev=30, azim=-125)
    ax.set_xlabel("x aft [m]")
    ax.set_ylabel("y right [m]")
    ax.set_zlabel("z up [m]")
    ax.set_title(f"VLA doublet-lattice model: {g.n} boxes (bridge green; aileron red, flap orange, "
                 "elevator navy, rudder blue)", fontsize=9)
    path = Path(path) if path else DOCS / "img" / "aero_panels.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def tables() -> str:
    from .panels import check_layout
    from .spline_check import rigid_body_check
    from .strip_check import theodorsen_strip_check
    from .vla_panels import box_rule, vla_aero_grid
    out = []
    rule = box_rule()
    chk = check_layout(vla_aero_grid(), rule["dx_max_m"])
    out.append("| V_min (m/s) | f_max (Hz) | Δx_max = 0.08 V_min/f_max (m) | largest box chord (m) | "
               "largest aspect ratio | min boxes per chord | boxes |")
    out.append("|---|---|---|---|---|---|---|")
    out.append(f"| {rule['v_min_m_s']:.2f} | {rule['f_max_hz']:g} | {rule['dx_max_m']:.4f} | "
               f"{chk['max_box_chord_m']:.4f} | {chk['max_aspect_ratio']:.2f} | {chk['min_boxes_per_chord']} | "
               f"{chk['n_boxes']} |")
    out.append("")
    k = [0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0]
    r = theodorsen_strip_check(k)
    out.append("| k | error (max_ij / max abs Q) | h column | α column | β column |")
    out.append("|---|---|---|---|---|")
    for i, kk in enumerate(k):
        c = r["column_error"][i]
        out.append(f"| {kk:g} | {r['error'][i]:.4f} | {c[0]:.4f} | {c[1]:.4f} | {c[2]:.4f} |")
    out.append("")
    rb = rigid_body_check()
    out.append("| motion | max error (relative) |")
    out.append("|---|---|")
    for m, e in rb["errors"].items():
        out.append(f"| {m} | {e:.1e} |")
    return "\n".join(out)


CONFIGS = (("all", 1.0, "nominal"), ("aileron", 0.0, "ailerons free"), ("elevator", 0.0, "elevator free"),
           ("rudder", 0.0, "rudder free"))


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def rfa_figure(model, mach: float = 0.5, path=None):
    """Tabulated vs Roger-fitted GAF terms (thesis Figs 4.35-4.36): the largest elastic diagonal
    term and the largest off-diagonal term at ``mach``."""
    from scipy.linalg import eigh
    from solver.study import prepare_rfa
    plt = _plt()
    q = model.gaf.at_mach(mach)
    k = model.gaf.k
    rfa = prepare_rfa(model, mach)
    w2, _ = eigh(model.gk_free + sum(e.gk for e in model.elements), model.gm)
    mag = np.abs(q[-4])
    d = np.diag(mag).copy()
    d[:6] = 0
    i = int(np.argmax(d))
    off = mag.copy()
    np.fill_diagonal(off, 0)
    off[:6, :] = 0
    off[:, :6] = 0
    j1, j2 = np.unravel_index(int(np.argmax(off)), off.shape)
    kf = np.linspace(0, k[-1], 300)
    qf = rfa.evaluate(kf)
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5))
    for col, (a, b) in enumerate(((i, i), (j1, j2))):
        for row, (part, lab) in enumerate(((np.real, "Re Q"), (np.imag, "Im Q"))):
            ax = axes[row, col]
            ax.plot(k, part(q[:, a, b]), "o", label="DLM table")
            ax.plot(kf, part(qf[:, a, b]), "-", label=f"Roger, {rfa.n_lags} lags")
            ax.set_xlabel("k = ωc/2V")
            ax.set_ylabel(f"{lab}({a + 1},{b + 1})")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    axes[0, 0].set_title(f"{model.mode_names[i]} (diagonal)", fontsize=9)
    axes[0, 1].set_title(f"{model.mode_names[j1]} ← {model.mode_names[j2]}", fontsize=9)
    fig.suptitle(f"{model.name}, Mach {mach:g}: max fit error {rfa.max_error:.3g} (per k, relative to max |Q|)",
                 fontsize=10)
    fig.tight_layout()
    path = Path(path) if path else DOCS / "img" / f"aero_rfa_{model.name}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def vg_figure(result, title: str, path):
    """V-g and V-f of the elastic branches of a :class:`solver.flutter.MatchedFlutter`."""
    plt = _plt()
    pk = result.pk
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    fl = pk.flutter
    for j in range(pk.damping_g.shape[0]):
        f = pk.frequency_hz[j]
        if f.max() < 2.0 or f.min() > 60.0:
            continue
        lw = 2.2 if fl is not None and j == fl.mode else 0.8
        a1.plot(pk.speeds_m_s, pk.damping_g[j], lw=lw)
        a2.plot(pk.speeds_m_s, f, lw=lw)
    a1.axhline(0, color="k", lw=0.6)
    a1.axvline(result.speed_m_s, color="r", ls="--", lw=0.8, label="matched speed")
    a1.set_ylim(-0.6, 0.3)
    a1.set_ylabel("g")
    a1.legend(fontsize=8)
    a2.set_ylim(0, 60)
    a2.set_ylabel("f [Hz]")
    a2.set_xlabel("V [m/s]")
    a1.set_title(title, fontsize=10)
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def map_figure(maps: dict, path):
    """Flutter maps (thesis Figs 4.39-4.40): one panel per configuration."""
    from .envelope import ENVELOPE
    plt = _plt()
    fig, axes = plt.subplots(1, len(maps), figsize=(4 * len(maps), 4), sharey=True)
    for ax, (lab, d) in zip(np.atleast_1d(axes), maps.items()):
        ax.plot(ENVELOPE[:, 0], ENVELOPE[:, 1], "k-")
        for p in d["points"]:
            ax.plot(p["mach"], p["altitude_ft"], "rx" if p["flutters"] else "go", ms=7 if p["flutters"] else 5)
        ax.set_title(lab, fontsize=10)
        ax.set_xlabel("Mach")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("altitude [ft]")
    fig.suptitle(f"{next(iter(maps.values()))['model']}: x flutters at the matched point, o flutter-free", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def aircraft(variants=("bush", "actuator"), altitude_step_ft: float = 2500.0, vg: bool = True) -> str:
    """Figures and markdown tables of the aircraft GAFs, RFA, V-g and flutter maps."""
    import json
    import time
    import models
    from solver.flutter import envelope_map, matched_flutter, rfa_report

    from .envelope import envelope_points
    pts = envelope_points(altitude_step_ft=altitude_step_ft)
    from .vla_gaf import shipped_path
    from .vla_model import surface_factors
    out = ["| variant | Mach | RFA max error | RFA rms error | used (≤ limit) |", "|---|---|---|---|---|"]
    maps_all = {}
    for v in variants:
        m = models.build(f"vla-{v}")
        for r in rfa_report(m):
            out.append(f"| {v} | {r['mach']:g} | {r['max_error']:.4f} | {r['rms_error']:.4f} | {r['ok']} |")
        rfa_figure(m, 0.5)
        maps = {}
        for surf, fac, lab in CONFIGS:
            t0 = time.perf_counter()
            maps[lab] = envelope_map(m, pts, surface_factors(surf, fac))
            maps[lab]["seconds"] = time.perf_counter() - t0
            if not vg:
                continue
            r = matched_flutter(m, 0.5, 0.0, surface_factors(surf, fac))
            vg_figure(r, f"{m.name}, {lab}, Mach 0.5 sea level (ρ = {r.density_kg_m3:.3f} kg/m³)",
                      DOCS / "img" / f"aero_vg_{v}_{surf}.png")
        map_figure(maps, DOCS / "img" / f"aero_map_{v}.png")
        maps_all[v] = maps
        out.append("")
    (DOCS / "img" / "aero_maps.json").write_text(json.dumps(maps_all, indent=0, default=float))
    out.append("| variant | configuration | points flutter / inside | min margin (V_f/V − 1) | "
               "first flutter mechanism (lowest margin) | time (s) |")
    out.append("|---|---|---|---|---|---|")
    for v, maps in maps_all.items():
        for lab, d in maps.items():
            pts = d["points"]
            nf = sum(p["flutters"] for p in pts)
            ms = [p for p in pts if p["margin"] is not None]
            worst = min(ms, key=lambda p: p["margin"]) if ms else None
            mech = "—" if worst is None else (f"{worst['flutter_frequency_hz']:.1f} Hz, {worst['mode']} at M "
                                              f"{worst['mach']:g} / {worst['altitude_ft']:g} ft")
            mg = "> 1" if worst is None else f"{worst['margin']:+.3f}"
            out.append(f"| {v} | {lab} | {nf} / {len(pts)} | {mg} | {mech} | {d['seconds']:.1f} |")
    for v in variants:
        out.append(f"\nshipped table {shipped_path(v).name}: {shipped_path(v).stat().st_size / 1e6:.2f} MB")
    return "\n".join(out)


def sized(variant: str = "actuator") -> str:
    """Actuator sizing (thesis 4.1.2) and the flutter maps of the sized aircraft; markdown."""
    import json
    import time
    import models
    from models.vla import build_structure
    from .actuator_sizing import FLOOR_ROTATION_HZ, RESOLUTION, size_actuators
    from .envelope import ENVELOPE
    from solver.flutter import envelope_map

    from .vla_model import SURFACE_ELEMENTS, surface_factors
    m = models.build("vla-actuator")
    s = build_structure("actuator")
    t0 = time.perf_counter()
    sz = size_actuators(m, s)
    t_size = time.perf_counter() - t0
    base = {}
    for surf, r in sz.items():
        ratio = (r["chosen"] or r["scan"][-1])["area_ratio"]
        base.update({e: ratio for e in SURFACE_ELEMENTS[surf]})
    def mg(x):
        return "> 1" if x["min_margin"] is None else format(x["min_margin"], "+.3f")
    out = [f"Sizing time {t_size:.0f} s (checked at the {len(ENVELOPE) - 1} envelope corners; bisection to a ratio "
           f"of {RESOLUTION:g}, floor: rotation mode at {FLOOR_ROTATION_HZ:g} Hz).", "",
           "| surface | default area (mm²) | coarse scan: area ratio → min margin | bisection: area (mm²) → min margin | "
           "floor (mm²) | smallest flutter-free (mm²), limited by | chosen, rounded up (mm²) | its min margin | "
           "rotation mode (Hz) | K_act | K_backup main | K_backup cs | K_total (N·m/rad) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for surf, r in sz.items():
        scan = ", ".join(f"{x['area_ratio']:.3g}{' (floor)' if x['step'] == 'floor' else ''}: {mg(x)}"
                         for x in r["scan"])
        bis = ", ".join(f"{x['area_mm2']:.3g}: {mg(x)}" for x in r["bisection"]) or "—"
        ch, sm = r["chosen"], r["smallest_free"]
        cl = r.get("control_loop_nm_per_rad")
        head = f"| {surf} | {r['default_area_mm2']:.3g} | {scan} | {bis} | {r['floor']['area_mm2']:.3g} |"
        if ch is None:
            out.append(f"{head} none in the scan | | | | | | | |")
        else:
            out.append(f"{head} {sm['area_mm2']:.3g}, {r['limited_by']} | {ch['area_mm2']:.3g} | {mg(ch)} | "
                       f"{ch['rotation_hz']:.1f} | {cl['actuator']:.4g} | {cl['backup_main']:.4g} | "
                       f"{cl['backup_cs']:.4g} | {cl['total']:.4g} |")
    maps = {}
    from .envelope import envelope_points
    pts = envelope_points(altitude_step_ft=5000.0)
    for surf, fac, lab in CONFIGS:
        if surf == "all":
            maps["sized, nominal"] = envelope_map(m, pts, surface_factors("rudder", base["rudder"], base))
        else:
            maps[f"sized, {lab}"] = envelope_map(m, pts, surface_factors(surf, 0.0, base))
    map_figure(maps, DOCS / "img" / "aero_map_actuator_sized.png")
    (DOCS / "img" / "aero_sizing.json").write_text(json.dumps({"sizing": sz, "factors": base, "maps": maps},
                                                              indent=0, default=float))
    out += ["", "| configuration (sized actuator aircraft) | points flutter / inside | min margin | mechanism |",
            "|---|---|---|---|"]
    for lab, d in maps.items():
        pts = d["points"]
        ms = [p for p in pts if p["margin"] is not None]
        w = min(ms, key=lambda p: p["margin"]) if ms else None
        out.append(f"| {lab} | {sum(p['flutters'] for p in pts)} / {len(pts)} | "
                   f"{'> 1' if w is None else format(w['margin'], '+.3f')} | "
                   f"{'—' if w is None else format(w['flutter_frequency_hz'], '.1f') + ' Hz, ' + w['mode'] + ' at M ' + format(w['mach'], 'g') + ' / ' + format(w['altitude_ft'], 'g') + ' ft'} |")
    return "\n".join(out)


def gated_fits(names=("vla-bush", "vla-actuator")) -> str:
    """The fit the time domain integrates per GAF Mach (:func:`solver.study.gated_rfa`, the RFA gate's choice) with
    its gate: markdown (``docs/vla_aero.md``); ``python -m models.aero.report --gated-rfa``."""
    import models
    from solver.study import gated_rfa, prepare_rfa

    out = ["| model | Mach | fit integrated | aerodynamic states | max / rms fit error | worst Δspeed / Δfrequency "
           "over the gate's cases (— : neither flutters in its range) | gate | 4 geometric lags (before): states, max error |",
           "|---|---|---|---|---|---|---|---|"]
    for name in names:
        m = models.build_cached(name)
        for mach in np.atleast_1d(m.gaf.mach):
            _, c = gated_rfa(m, float(mach), accept=True)
            old = prepare_rfa(m, float(mach))

            def worst(key):
                v = [getattr(x, key) for x in c.cases if getattr(x, key) is not None]
                return f"{max(v, key=abs):+.2%}" if v else "—"
            fit = f"{c.method}, {c.n_lags} lag roots"
            gate = f"passed ({len(c.cases)} cases)"
            if not c.passed:
                bad = next(x for x in c.cases if not x.passed)
                fit = f"**none: refused** ({len(c.tried) + 1} fits tried; the least bad: {fit})"
                gate = f"FAILED ({bad.name}: {bad.failure.split(';')[0]})"
            out.append(f"| {name} | {float(mach):g} | {fit} | {c.aero_states} | "
                       f"{c.max_error:.3f} / {c.rms_error:.3f} | {worst('d_speed')} / {worst('d_frequency')} | "
                       f"{gate} | {old.n_aero_states}, {old.max_error:.3f} |")
    return "\n".join(out)


def actuator_sets(altitude_step_ft: float = 3000.0, workers: int = 1, which=("default", "sized", "margin"),
                  own_basis: bool = False) -> str:
    """The three rod-area sets of ``vla-actuator`` (default, thesis-way, CS-VLA 629 margin): control-loop stiffnesses,
    nominal flutter margin and the elevator's allowable freeplay; markdown (``docs/vla_aero.md``).

    Each set is the default model with its rods scaled (:func:`models.aero.actuator_sizing.with_rod_areas`, the
    basis of the sizing) or, with ``own_basis``, the aircraft built at those areas (its own fictitious-mass basis
    and GAF table: ≈ 5 min of DLM per new set, then cached).  Allowable freeplay: RMS seat acceleration
    ≤ 0.12 g, one 5 s run at δ0 = 1° with a 2° initial elevator rotation per point (as ``freeplay limits``), at
    Mach 0.7 / 7,500 ft and over the matched grid at the GAF Mach numbers inside the envelope
    (``altitude_step_ft``) plus that point.  The runs integrate each set's gated fit per Mach
    (:func:`solver.study.gated_rfa`; a set whose gate fails at a Mach is listed as refused, with the check).
    """
    import math
    import time

    import models
    from models.vla import DEFAULT_ACTUATOR_AREAS_M2, MARGIN_ACTUATOR_AREAS_M2, SIZED_ACTUATOR_AREAS_M2
    from solver.atmosphere import matched_point_ft
    from solver.limits import FlightPoint, surface_limit
    from solver.rfa_gate import RfaGateError
    from solver.study import gated_rfa
    from solver.timedomain import Disturbance

    from .actuator_sizing import envelope_min_margin, rotation_frequency_hz, with_rod_areas
    from .envelope import ENVELOPE, inside_envelope
    from .vla_gaf import VLA_MACH
    from .vla_model import SURFACE_ELEMENTS

    def fp(mach, h):
        v, rho = matched_point_ft(mach, h)
        return FlightPoint(v, rho, mach, f"M {mach:g}, {h:g} ft", flight_mach=mach, altitude_ft=h)
    grid = [fp(float(mc), float(h)) for mc in VLA_MACH for h in np.arange(0.0, 15000.0 + 1e-6, altitude_step_ft)
            if bool(inside_envelope(mc, h))]
    default_pt = fp(0.7, 7500.0)
    corners = [tuple(p) for p in ENVELOPE[:-1].tolist()]
    m0 = models.build("vla-actuator")
    all_sets = {"default": ("default (`DEFAULT_ACTUATOR_AREAS_M2`)", DEFAULT_ACTUATOR_AREAS_M2),
                "sized": ("thesis-way, smallest flutter-free (`SIZED_ACTUATOR_AREAS_M2`)", SIZED_ACTUATOR_AREAS_M2),
                "margin": ("flutter-free to 1.2 V, CS-VLA 629 (`MARGIN_ACTUATOR_AREAS_M2`)", MARGIN_ACTUATOR_AREAS_M2)}
    sets = dict(all_sets[k] for k in which)
    d0 = math.radians(1.0)
    dist = Disturbance("hinge", 2 * d0)
    out = ["| rod areas | aileron / elevator / rudder (mm²) | K_act (N·m/rad) | K_total, control loop (N·m/rad) | "
           "elevator rotation mode (Hz) | nominal min margin (6 corners) | elevator allowable, M 0.7 / 7,500 ft | "
           f"elevator allowable over {len(grid)} grid points and M 0.7 / 7,500 ft (critical point, LCO Hz) |",
           "|---|---|---|---|---|---|---|---|"]
    tic = time.perf_counter()
    fits = []
    for label, areas in sets.items():
        if own_basis and areas != DEFAULT_ACTUATOR_AREAS_M2:
            m = models.build("vla-actuator", actuator_areas=areas)
            label += ", own basis"
        else:
            m = with_rod_areas(m0, areas)
        el = {e.name: e for e in m.elements}
        surf = ("aileron", "elevator", "rudder")
        first = {s: el[SURFACE_ELEMENTS[s][0]] for s in surf}
        mg, at = envelope_min_margin(m, {}, corners)
        rot = rotation_frequency_hz(m, {}, ["elevator"])
        # the runs integrate the gated fit of each Mach (run_lco's default); a Mach whose gate fails is refused
        refused, used = [], []
        for mach in sorted({p.mach for p in grid + [default_pt]}):
            try:
                chk = gated_rfa(m, mach)[1]
                used.append(f"M {mach:g} {chk.method} {chk.aero_states}")
            except RfaGateError as exc:
                refused.append(str(exc).split(". ")[0])
        fits.append(f"{label}: " + ", ".join(used) + (f" (refused: {len(refused)} Mach)" if refused else ""))
        bad = {float(r.split("Mach ")[1].split(":")[0]) for r in refused}      # "RFA gate failed at Mach 0.7: ..."
        pts = [p for p in grid + [default_pt] if p.mach not in bad]
        a_def = None if default_pt.mach in bad else surface_limit(m, "elevator", [default_pt], d0, dist)
        if workers > 1:
            from concurrent.futures import ProcessPoolExecutor
            with ProcessPoolExecutor(workers) as ex:       # any executor (this report script only)
                a_env = surface_limit(m, "elevator", pts, d0, dist, executor=ex)
        else:
            a_env = surface_limit(m, "elevator", pts, d0, dist)

        def deg(lim):
            if lim is None:
                return f"refused (RFA gate, Mach {default_pt.mach:g})"
            return "no LCO" if lim.allowable_rad is None else f"±{math.degrees(lim.allowable_rad):.3f}°"
        c = a_env.critical
        if bad:
            label += f" (GAF Mach {', '.join(f'{x:g}' for x in sorted(bad))} refused: {len(pts)} points)"
        out.append(f"| {label} | " + " / ".join(f"{areas[s] * 1e6:g}" for s in surf) + " | "
                   + " / ".join(f"{first[s].stiffness:.4g}" for s in surf) + " | "
                   + " / ".join(f"{first[s].total_stiffness:.4g}" for s in surf) + f" | {rot:.1f} | "
                   + ("> 1" if mg is None else f"{mg:+.3f} (M {at[0]:g} / {at[1]:g} ft)") + f" | {deg(a_def)}"
                   + ("" if a_def is None or a_def.critical is None else f" ({a_def.critical.frequency_hz:.1f} Hz)")
                   + f" | {deg(a_env)}"
                   + ("" if c is None else f" ({c.point.label}, {c.frequency_hz:.1f} Hz)") + " |")
    out.append("")
    out.append("Fits integrated (the gated fit per GAF Mach: method, aerodynamic states): " + "; ".join(fits) + ".")
    out.append("")
    out.append(f"({time.perf_counter() - tic:.0f} s; `python -m models.aero.report --sets`)")
    return "\n".join(out)


def main():
    import sys
    if "--sets" in sys.argv:
        # --sets [default,sized,margin] [--workers N]
        i = sys.argv.index("--sets")
        which = sys.argv[i + 1].split(",") if len(sys.argv) > i + 1 and not sys.argv[i + 1].startswith("-") \
            else ("default", "sized", "margin")
        w = int(sys.argv[sys.argv.index("--workers") + 1]) if "--workers" in sys.argv else 1
        print(actuator_sets(workers=w, which=which, own_basis="--own-basis" in sys.argv))
        return
    if "--gated-rfa" in sys.argv:
        print(gated_fits())
        return
    if "--sized" in sys.argv:
        print(sized())
        return
    if "--aircraft" in sys.argv:
        coarse = "--coarse" in sys.argv
        print(aircraft(altitude_step_ft=5000.0 if coarse else 2500.0, vg=not coarse))
        return
    print(panels_figure())
    print(tables())


if __name__ == "__main__":
    main()
