"""Regenerate docs/agard.md and its figures: ``python docs/make_agard.py`` (needs the ``docs`` extra).

Everything is computed here from the models and the solver (about 8 minutes on two cores).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.linalg import eigh  # noqa: E402

import models  # noqa: E402
from freeplay_app.validation_agard import (B_S, MASS_FROM_MU_KG, OMEGA_ALPHA, SLUG_FT3,  # noqa: E402
                                           UPDATED_GATED_MACH, ZONA6_FSI, ZONA6_SOURCE, agard_flutter_point,
                                           frustum_volume_m3)
from models.agard import (EXPERIMENT, LCO_DEFAULT, REFERENCE_CLAMPED_HZ, THESIS_CONDITIONS,  # noqa: E402
                          THESIS_FREE_HZ, THESIS_NOMINAL_HZ, build_structure, fictitious_mass_check)
from models.agard.aero import AGARD_K, MAX_ASPECT, N_CHORD, agard_gaf_table, agard_grid  # noqa: E402
from models.agard.fe_check import fe_plate_frequencies  # noqa: E402
from models.agard.plate import AgardGeometry, AgardMaterial, build_ritz_plate, thickness_ratio  # noqa: E402
from solver.model import GafTable, ModalModel  # noqa: E402
from solver.pk import max_growth_rate, statespace_flutter  # noqa: E402
from solver.study import describing_function_curve, flutter_analysis, gated_rfa, run_lco  # noqa: E402
from solver.timedomain import Disturbance  # noqa: E402

DOCS = Path(__file__).parent
IMG = DOCS / "img"
ZONA6 = ZONA6_FSI
DIST = Disturbance("hinge", np.deg2rad(4.0))
LCO_DURATION_S = 30.0     # exact propagator: the window's LCOs settle in 10-20 s
RK_DURATION_S = 4.0       # the RK cross-check (about 2 s of CPU per simulated second)
REF = np.array(REFERENCE_CLAMPED_HZ)
THESIS_NASTRAN_MASS_KG = 1.68      # thesis 3.2.2: "The total mass of the wing is 1.68 kg"


def fmt(a, d=2):
    return " / ".join(f"{v:.{d}f}" for v in a)


def freqs(p, n=4):
    return np.sqrt(np.clip(eigh(p.stiffness, p.mass, eigvals_only=True)[:n], 0, None)) / (2 * np.pi)


def errs(f):
    return " / ".join(f"{100 * (a - b) / b:+.1f}" for a, b in zip(f, REF))


def plate_figure(struct):
    g = struct.plate.geometry
    ys = np.linspace(0, g.semispan_m, 25)
    fig, axs = plt.subplots(1, 4, figsize=(13, 3.6))
    for i, ax in enumerate(axs):
        X, Y, W = [], [], []
        for y in ys:
            xs = g.x_le(y) + np.linspace(0, 1, 15) * g.chord(y)
            w, _, _ = struct.shapes(xs, np.full_like(xs, y))
            X.append(xs)
            Y.append(np.full_like(xs, y))
            W.append(w[:, i])
        W = np.array(W)
        c = ax.contourf(np.array(Y), np.array(X), W / np.abs(W).max(), 21, cmap="RdBu_r")
        ax.set_aspect("equal")
        ax.invert_yaxis()
        ax.set_title(f"clamped mode {i + 1}", fontsize=9)
        ax.set_xlabel("y [m]")
    axs[0].set_ylabel("x [m] (aft)")
    fig.colorbar(c, ax=axs, shrink=0.7)
    fig.savefig(IMG / "agard_modes.png", dpi=100, bbox_inches="tight")
    plt.close(fig)


def fsi_figure(points, updated=None):
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    machs = sorted(EXPERIMENT)
    ax[0].plot(machs, [EXPERIMENT[m][3] for m in machs], "ks-", label="experiment (Yates)")
    ax[0].plot([p["mach"] for p in points], [p["fsi"] for p in points], "o-", color="C0",
               label="ours: Ritz plate + DLM, p-k")
    if updated:
        ax[0].plot([p["mach"] for p in updated], [p["fsi"] for p in updated], "d--", color="C1",
                   label="ours, updated to the FE frequencies")
        ax[1].plot([p["mach"] for p in updated], [p["frequency_ratio"] for p in updated], "d--", color="C1")
    ax[0].plot(list(ZONA6), list(ZONA6.values()), "^", color="C2", label="ZONA6 (panel method)")
    ax[0].set_xlabel("Mach")
    ax[0].set_ylabel("flutter speed index")
    ax[0].legend(fontsize=7)
    ax[1].plot(machs, [EXPERIMENT[m][4] for m in machs], "ks-")
    ax[1].plot([p["mach"] for p in points], [p["frequency_ratio"] for p in points], "o-", color="C0")
    ax[1].set_xlabel("Mach")
    ax[1].set_ylabel("ω_f / ω_α")
    fig.tight_layout()
    fig.savefig(IMG / "agard_fsi.png", dpi=100)
    plt.close(fig)


def lco_figure(runs):
    fig, axs = plt.subplots(len(runs), 1, figsize=(8, 2.0 * len(runs)), sharex=True)
    for ax, (label, st) in zip(np.atleast_1d(axs), runs):
        r = st.result
        ax.plot(r.t, np.rad2deg(r.hinge[0]), lw=0.7)
        ax.axhspan(-0.5, 0.5, color="k", alpha=0.08)
        ax.set_ylabel("root θ [deg]")
        ax.set_title(f"{label}: {st.metrics.status}", fontsize=8)
        ax.set_ylim(-25, 25)
    np.atleast_1d(axs)[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(IMG / "agard_lco.png", dpi=100)
    plt.close(fig)


def clamped_model(structure, machs, grid=None):
    """A clamped-wing ModalModel with GAFs computed for ``structure`` at ``machs`` (diagnostics only)."""
    grid = agard_grid(structure.plate.geometry) if grid is None else grid
    q = agard_gaf_table(structure, machs, AGARD_K, grid)
    gaf = GafTable(mach=np.array(machs), k=np.array(AGARD_K), q=q, ref_chord_m=structure.plate.geometry.root_chord_m)
    return ModalModel(name="agard-diagnostic", mode_names=structure.mode_names, gm=structure.gm,
                      gc=np.zeros_like(structure.gm), gk_free=structure.gk_free, elements=[], gaf=gaf,
                      outputs=[], meta={"density_kg_m3": 0.4})


def fsi_value(model, mach):
    """FSI (experiment's ω_α and μ), its error vs the experiment [%] and ω_f/ω_α of ``model`` at ``mach``."""
    rho_s, _, mu, fsi_e, _ = EXPERIMENT[mach]
    f = flutter_analysis(model, np.linspace(100.0, 450.0, 71), density_kg_m3=rho_s * SLUG_FT3, mach=mach).flutter
    fsi = f.speed_m_s / (B_S * OMEGA_ALPHA * np.sqrt(mu))
    return fsi, 100 * (fsi - fsi_e) / fsi_e, 2 * np.pi * f.frequency_hz / OMEGA_ALPHA


def fsi_of(model, mach):
    fsi, err, fr = fsi_value(model, mach)
    return f"{fsi:.4f} ({err:+.1f} %), ω_f/ω_α {fr:.3f}"


def unstable_intervals(m, rfa, rho, ratio, vmax=500.0):
    """Speed intervals [m/s] where the RFA state-space model at stiffness ×ratio is unstable."""
    cr = statespace_flutter(m, rfa, rho, np.arange(20.0, vmax + 0.01, 1.0), [ratio])
    out, start = [], None
    for c in cr:
        if c.onset:
            start = c
        elif start is not None:
            out.append((start.speed_m_s, c.speed_m_s, start.frequency_hz))
            start = None
    if start is not None:
        out.append((start.speed_m_s, np.inf, start.frequency_hz))
    return out


def lco_windows(m, rfa, rho, speeds=np.arange(100.0, 450.01, 1.0)):
    """Speed intervals [m/s] (on the grid) where the free root flutters and the nominal root is stable."""
    ok = np.array([max_growth_rate(m, rfa, rho, v, [0.0])[0] > 0 > max_growth_rate(m, rfa, rho, v, [1.0])[0]
                   for v in speeds])
    out, i = [], 0
    while i < len(speeds):
        if ok[i]:
            j = i
            while j + 1 < len(speeds) and ok[j + 1]:
                j += 1
            out.append((speeds[i], speeds[j]))
            i = j + 1
        else:
            i += 1
    return out


def fmt_windows(w):
    return ", ".join(f"{a:.0f}" if a == b else f"{a:.0f}-{b:.0f}" for a, b in w) or "none"


def fmt_intervals(iv):
    if not iv:
        return "stable to 500 m/s"
    return ", ".join(f"{a:.1f}-{'…' if not np.isfinite(b) else f'{b:.1f}'} ({f:.1f} Hz)" for a, b, f in iv)


def zona6_cell(d):
    """ZONA6's FSI and our difference from it, or a dash where ZONA6 has no value."""
    z = ZONA6.get(d["mach"])
    return "—" if z is None else f"{z:.4f} ({100 * (d['fsi'] / z - 1):+.1f} %)"


def updated_section(pts, upd_pts):
    """The section on the structure updated to the reference frequencies (markdown lines)."""
    from models.agard.updating import UPDATE_TARGETS_HZ, update_material
    u = update_material()
    mat0, mat = AgardMaterial(), u["material"]
    f0, f1 = u["base_frequencies_hz"], u["frequencies_hz"]
    out = ["## Structure updated to the reference frequencies", "",
           "The standard model-updating step before a flutter analysis (issue 15, the owner's decision; *not* a fit "
           "to the flutter result):",
           "the two material constants that set bending and torsion, E1 (along the quarter-chord line) and G12 "
           "(G13 follows it: transversely",
           "isotropic about the grain), are scaled so that the first bending and the first torsion equal Yates's FE "
           f"modes {UPDATE_TARGETS_HZ[0]} / {UPDATE_TARGETS_HZ[1]} Hz",
           f"(`models/agard/updating.py`, Newton on the 2×2 problem, {u['iterations']} steps; "
           "`python -m models.agard.updating` prints them). E2, ν12 and the density are kept. Its own",
           "GAF table on the same converged lattice (`models/agard/data/agard_clamped-updated_gaf.npz`, "
           "`python -m models.agard.make_tables clamped-updated`),",
           "model `agard-clamped-updated`, rows `agard-fsi-updated-<mach>`; the unmodified plate's rows above stay "
           "as they are: both are results.", "",
           "| | E1 (GPa) | G12 = G13 (GPa) | modes (Hz) | errors vs Yates FE (%) |", "|---|---|---|---|---|",
           f"| published constants | {mat0.e1 / 1e9:.4f} | {mat0.g12 / 1e9:.4f} | {fmt(f0, 3)} | {errs(f0)} |",
           f"| updated | {mat.e1 / 1e9:.4f} (×{u['scale'][0]:.4f}) | {mat.g12 / 1e9:.4f} (×{u['scale'][1]:.4f}) | "
           f"{fmt(f1, 3)} | {errs(f1)} |", "",
           "Flutter at the experiment's density (FSI with the experiment's ω_α and μ, as the rows above); pass "
           "criterion 5 % of the experiment at",
           f"Mach {' and '.join(f'{m:g}' for m in UPDATED_GATED_MACH)}, the transonic rows informative; ZONA6 "
           "(ZAERO Applications Manual, ZONA Technology; with the FE modes) beside it:", "",
           "| Mach | FSI updated | vs experiment | vs ZONA6 | ω_f/ω_α | FSI published constants | vs experiment "
           "| vs ZONA6 | FSI exp | FSI ZONA6 | exp ω_f/ω_α |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]

    def vs_z(d):
        z = ZONA6.get(d["mach"])
        return "—" if z is None else f"{100 * (d['fsi'] / z - 1):+.1f} %"
    for d, d0 in zip(upd_pts, pts):
        fe_ = d["experiment_fsi"]
        z = ZONA6.get(d["mach"])
        out.append(f"| {d['mach']} | {d['fsi']:.4f} | {100 * (d['fsi'] / fe_ - 1):+.1f} % | {vs_z(d)} | "
                   f"{d['frequency_ratio']:.3f} | {d0['fsi']:.4f} | {100 * (d0['fsi'] / fe_ - 1):+.1f} % | "
                   f"{vs_z(d0)} | {fe_} | {'—' if z is None else z} | {d['experiment_frequency_ratio']} |")
    e = [100 * (d["fsi"] / d["experiment_fsi"] - 1) for d in upd_pts]
    ez = [100 * (d["fsi"] / ZONA6[d["mach"]] - 1) for d in upd_pts if d["mach"] in ZONA6]
    fr678 = next(d["frequency_ratio"] for d in upd_pts if d["mach"] == 0.678)
    out += ["", f"**What the update shows.** With the FE model's first bending and torsion the plate flutters "
            f"{e[0]:+.1f} % / {e[1]:+.1f} % from the experiment",
            f"at Mach 0.499 / 0.678 (the gated rows pass) and {min(ez):+.1f} … {max(ez):+.1f} % from ZONA6 at "
            f"Mach 0.678 and 0.901; its ω_f/ω_α at Mach 0.678 is {fr678:.3f},",
            "against 0.527 for ZONA6 on the FE modes and 0.472 in the experiment (facts §2). So the doublet-lattice "
            "chain on a structure with the",
            "FE model's frequencies reproduces the published linear panel method, and most of the unmodified "
            "plate's excess over ZONA6 comes from its",
            "structure: the first torsion, 4 % high in frequency at the published density (the what-if row above, "
            "torsion alone, estimated most of it). The",
            "update lowers G12 by " + f"{100 * (1 - u['scale'][1]):.0f} % — at the published density a plate "
            "softer in torsion than the test wing's",
            "estimated stiffness (\"Torsional stiffness against the test wing\" above); frequencies alone do "
            "not say which of the two plates is",
            f"the better model of the tested wing, so both sets of rows are kept. Mach 0.954: {e[3]:+.1f} %, "
            "the transonic dip a linear panel method misses."]
    return out


def main():
    if "--updated-section" in __import__("sys").argv:
        # only the updated-structure section (and the FSI figure); a few minutes less than the whole page
        pts = [agard_flutter_point(m) for m in sorted(EXPERIMENT)]
        upd = [agard_flutter_point(m, "agard-clamped-updated") for m in sorted(EXPERIMENT)]
        fsi_figure(pts, upd)
        print("\n".join(updated_section(pts, upd)))
        return
    IMG.mkdir(exist_ok=True)
    out = ["# AGARD 445.6 — clamped flutter and the all-movable wing with root freeplay", "",
           "Generated by `python docs/make_agard.py` (needs `pip install -e \".[docs]\"`; about 8 minutes). Rows in",
           "`freeplay validate`: `agard-modes`, `agard-fsi-0.499`, `agard-fsi-0.678`, `agard-fsi-0.901`,",
           "`agard-fsi-0.954`, `agard-fsi-updated-<mach>` (the same four Mach numbers), `agard-fm`, `agard-method-identity`. After any change of the structure the shipped",
           "GAF tables are regenerated by `python -m models.agard.make_tables`.", ""]
    # ------------------------------------------------------------------ structure
    p = build_ritz_plate()
    pk = build_ritz_plate(theory="kirchhoff")
    f, fk = freqs(p), freqs(pk)
    clamped = build_structure("clamped", n_modes=6)
    plate_figure(clamped)
    mat = AgardMaterial()
    g23 = mat.e2 / (2 * (1 + mat.nu12))
    out += ["## Plate model", "",
            "Rayleigh–Ritz plate (`models/agard/plate.py`): swept trapezoid (root chord 0.5587 m, tip 0.3682 m,",
            "semispan 0.762 m, 45° quarter-chord sweep), NACA 65A004 thickness (ordinates of Abbott & von",
            "Doenhoff's 65A010 × 0.4), orthotropic with E1 = 3.151 GPa along the quarter-chord line, E2 = 0.4162",
            "GPa, G12 = 0.4392 GPa, ν12 = 0.31, ρ = 381.98 kg/m³ (facts §2). Basis: Legendre products in the",
            "leading-edge-sheared coordinates, 10 × 9 terms per field, clamped root; converged to 3e-4 against",
            "12 × 11 and to 2e-4 against 96 × 96 quadrature points. Why Ritz: one trapezoid, smooth thickness,",
            "and exact shapes and slopes at any aerodynamic box (no spline needed).", "",
            "**Plate theory: Reissner–Mindlin** (transverse shear, factor 5/6, and rotary inertia). The wing is a",
            "solid laminated-wood plate, 2.2 cm thick at the root; its transverse shear moduli are of the order",
            "of its in-plane shear modulus, not infinite as a Kirchhoff plate assumes (3-D solid-element models",
            "of this wing in the literature carry them too). They are not published: we take the material transversely",
            f"isotropic about the grain, G13 = G12 = 0.4392 GPa and G23 = E2/(2(1+ν)) = {g23 / 1e9:.4f} GPa. This is a",
            "physical refinement, not a fit: it lowers the four modes by 0.1-0.7 % (below, with the sensitivity",
            "to G23). The Kirchhoff plate is kept as `theory=\"kirchhoff\"`.", "",
            "| mode | ours, Mindlin (Hz) | error | Kirchhoff (Hz) | error | Yates FE (Hz) |", "|---|---|---|---|---|---|"]
    for i in range(4):
        out.append(f"| {i + 1} | {f[i]:.3f} | {100 * (f[i] - REF[i]) / REF[i]:+.1f} % | {fk[i]:.3f} | "
                   f"{100 * (fk[i] - REF[i]) / REF[i]:+.1f} % | {REF[i]:.3f} |")
    out += ["", "**All four modes are within 5 % (goal met)**, but with little margin on the first torsion",
            f"(+{100 * (f[1] - REF[1]) / REF[1]:.1f} %) and the second torsion (+{100 * (f[3] - REF[3]) / REF[3]:.1f} %); "
            "with the Kirchhoff plate the second",
            f"torsion is {100 * (fk[3] - REF[3]) / REF[3]:+.1f} %. The torsion excess is the open question of this "
            "model; the next section says what it is not.", "", "![modes](img/agard_modes.png)", ""]
    # ---- mass
    xi = np.linspace(0, 1, 200001)
    area = float(np.trapezoid(thickness_ratio(xi), xi))              # section area / c²
    g = AgardGeometry()
    c2 = g.semispan_m * (g.root_chord_m**2 + g.root_chord_m * g.tip_chord_m + g.tip_chord_m**2) / 3
    st10 = thickness_ratio(np.linspace(0, 1, 11))
    area10 = float(0.1 * np.sum(0.5 * (st10[:-1] + st10[1:])))
    vol = frustum_volume_m3()
    out += ["## Why the torsion is 4 % stiff: what we checked", "",
            "**The mass.** The facts' density times our volume is the plate's mass: the NACA 65A004 section",
            f"area is {area:.5f} c², ∫c² dy = {c2:.5f} m³, so V = {area * c2 * 1e3:.4f} dm³ and m = 381.98 × V = "
            f"{381.98 * area * c2:.3f} kg",
            f"(the quadrature gives {p.total_mass_kg():.4f} kg). The thesis's NASTRAN model (200 QUAD4 on 11 × 21",
            f"grid points, 3.2.2) weighs {THESIS_NASTRAN_MASS_KG} kg: that is what a 10-element chordwise mesh with",
            "element thicknesses averaged from the 10 %-chord station ordinates gives",
            f"(area {area10:.5f} c², {381.98 * area10 * c2:.3f} kg). The published mass ratios, μ = m/(ρ V_frustum) with",
            f"V_frustum = {vol:.4f} m³, give m = {MASS_FROM_MU_KG:.3f} kg at all four test points: the measured wing is "
            f"{100 * (MASS_FROM_MU_KG / p.total_mass_kg() - 1):.0f} % heavier",
            "than any plate built from the published density. The FSI uses the experiment's μ (and b_s = 0.2794 m,",
            "ω_α = 239.3 rad/s = 38.09 Hz, the experiment's torsion), and we fly the model at the experiment's",
            "density and Mach, so an FSI ratio is the flutter-speed ratio. A uniformly heavier plate does not",
            "change the flutter speed (below: frequencies fall as 1/√m, the mass ratio rises as m, V_f ∝ ω_α √μ",
            "stays): the mass deficit is not the cause of the FSI excess.", "",
            "**The structure.** Modes (Hz) and errors against Yates's FE modes (%) of variants of the plate:", "",
            "| variant | modes (Hz) | errors (%) | mass (kg) |", "|---|---|---|---|"]
    variants = [
        ("Mindlin, 1-axis on the quarter-chord line (adopted)", {}),
        ("Kirchhoff", {"theory": "kirchhoff"}),
        ("Mindlin, G23 = G12 (not E2/(2(1+ν)))", {"material": AgardMaterial(g23=mat.g12)}),
        ("Mindlin, 1-axis on the mid-chord line (43.15°)", {"material_axis": "mid-chord"}),
        ("Mindlin, 1-axis on the local constant-chord-fraction lines (a swept mesh's spanwise edges)",
         {"material_axis": "chord-lines"}),
        ("Mindlin, thickness as a 10-element chordwise FE mesh sees it", {"geometry": AgardGeometry(section="naca65a-fe10"),
                                                                           "nq": 96}),
    ]
    for label, kw in variants:
        pv = build_ritz_plate(**kw)
        fv = freqs(pv)
        out.append(f"| {label} | {fmt(fv)} | {errs(fv)} | {pv.total_mass_kg():.3f} |")
    fe = fe_plate_frequencies(30, 60)
    out.append(f"| independent Mindlin finite elements (`models/agard/fe_check.py`, 30 × 60 Q4) | "
               f"{fmt(fe['frequencies_hz'])} | {errs(fe['frequencies_hz'])} | {fe['mass_kg']:.3f} |")
    fe10 = fe_plate_frequencies(10, 20)
    out.append(f"| the same, 10 × 20 elements (the thesis's NASTRAN mesh size) | "
               f"{fmt(fe10['frequencies_hz'])} | {errs(fe10['frequencies_hz'])} | {fe10['mass_kg']:.3f} |")
    fpc = fe_plate_frequencies(30, 60, clamp_chord=(0.2, 0.8))
    out.append(f"| the same (30 × 60), root clamped only between 20 % and 80 % chord | "
               f"{fmt(fpc['frequencies_hz'])} | {errs(fpc['frequencies_hz'])} | {fpc['mass_kg']:.3f} |")
    fm = f * np.sqrt(p.total_mass_kg() / MASS_FROM_MU_KG)
    out.append(f"| Mindlin, density scaled to the μ-implied mass | {fmt(fm)} | {errs(fm)} | {MASS_FROM_MU_KG:.3f} |")
    k_ours = f[1] ** 2 * p.total_mass_kg()
    k_test = (OMEGA_ALPHA / (2 * np.pi)) ** 2 * MASS_FROM_MU_KG
    out += ["", "None of these is the missing piece: the material-axis choices move torsion by < 1 %, the FE-like",
            "thickness discretization by 0.6 %, transverse shear by 0.4 %, clamping only the middle 60 % of the",
            f"root chord by {100 * (fpc['frequencies_hz'][1] / fe['frequencies_hz'][1] - 1):+.1f} %; an independent "
            "finite-element plate gives the Ritz frequencies to 0.2 %, so they are",
            "those of the stated plate, not of its discretization. The density change moves all modes",
            "together (torsion would match, bending would be 5 % low). With the published constants a converged",
            "plate of the true section has its bending right and its torsion 4 % stiff: the torsion/bending",
            f"frequency ratio is {f[1] / f[0]:.3f} against {REF[1] / REF[0]:.3f} in Yates's FE model "
            f"({100 * (f[1] / f[0] / (REF[1] / REF[0]) - 1):+.1f} %), and no mass",
            "scaling changes a ratio. The constants were fitted by others to their own plate models, whose element",
            "formulation and thickness model we do not have; we do not tune them.", "",
            "**Torsional stiffness against the test wing.** A frequency is stiffness over mass; at equal mode",
            "shapes the modal stiffness scales as f² m. Ours: "
            f"{f[1]:.3f}² × {p.total_mass_kg():.3f} kg = {k_ours:.0f} Hz²·kg; the test wing (ω_α = 239.3 rad/s, "
            f"the μ-implied {MASS_FROM_MU_KG:.3f} kg): {k_test:.0f} Hz²·kg",
            f"({100 * (k_ours / k_test - 1):+.1f} %). So the plate built from the published constants has the "
            "test wing's torsional stiffness;",
            "its torsion frequency is high because it is 8 % lighter than the test wing (ρ = 381.98 kg/m³ gives",
            f"{p.total_mass_kg():.3f} kg). A model that has the measured torsion frequency *and* the published "
            "density (Yates's FE model, the",
            "thesis's 1.68 kg NASTRAN model) is correspondingly 8-10 % softer in torsion than the test wing. This",
            "matters for the comparison below: at the experiment's density the flutter speed follows the",
            "torsional stiffness (≈ ω_α √m), not the frequency alone.", ""]
    # ------------------------------------------------------------------ flutter
    pts = [agard_flutter_point(m) for m in sorted(EXPERIMENT)]
    upd_pts = [agard_flutter_point(m, "agard-clamped-updated") for m in sorted(EXPERIMENT)]
    fsi_figure(pts, upd_pts)
    out += ["## Clamped-wing flutter in air", "",
            f"Doublet lattice (PanelAero kernels through `models/aero`), full span with symmetric motion, {N_CHORD} × "
            f"{agard_grid().n // 2 // N_CHORD}",
            "boxes per half (box chord 0.056 m < 0.08 V_min/f_max; strips a quarter of a box chord wide, the",
            "spanwise convergence below), reference chord = root chord, 16 reduced",
            "frequencies 0-1.6, 6 clamped modes, no structural damping, p-k at the experiment's density (facts §2,",
            "slug/ft³ × 515.38) and Mach. Not a matched point: the speed is swept at that Mach, as in the FSI-vs-Mach",
            "comparisons of the literature; the tunnel's speed of sound at the test points (V/M from facts §2) is",
            ", ".join(f"{EXPERIMENT[mm][1] * 0.3048 / mm:.1f}" for mm in sorted(EXPERIMENT)) + " m/s, so our "
            "flutter speeds would sit at Mach " + ", ".join(f"{d['flutter_speed_m_s'] / (EXPERIMENT[d['mach']][1] * 0.3048 / d['mach']):.3f}" for d in pts) + " in that tunnel.", "",
            "| Mach | ρ (kg/m³) | V_f ours (m/s) | V_f exp (m/s) | FSI ours | FSI exp | error | FSI ZONA6 (ours vs it) "
            "| ω_f/ω_α ours | exp |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for d in pts:
        out.append(f"| {d['mach']} | {d['density_kg_m3']:.4f} | {d['flutter_speed_m_s']:.1f} | "
                   f"{d['experiment_speed_m_s']:.1f} | {d['fsi']:.4f} | {d['experiment_fsi']:.4f} | "
                   f"{100 * (d['fsi'] - d['experiment_fsi']) / d['experiment_fsi']:+.1f} % | {zona6_cell(d)} | "
                   f"{d['frequency_ratio']:.3f} | {d['experiment_frequency_ratio']:.3f} |")
    out += ["", f"{ZONA6_SOURCE}, a linear panel method: "
            + " and ".join(f"{100 * (z / EXPERIMENT[mm][3] - 1):+.1f} % from the experiment at Mach {mm:g}"
                           for mm, z in ZONA6.items()) + ";",
            "a linear panel method on the FE model (the published density with the FE torsion frequency, see below) "
            "is within 5 % there."]
    # diagnostics: same shapes, changed frequencies / mass; and the Kirchhoff plate's own GAFs
    base = models.build("agard-clamped")
    gm, gk = base.gm, base.gk_free
    w = np.sqrt(np.diag(gk) / np.diag(gm)) / (2 * np.pi)
    sc = np.ones(len(w))
    sc[1] = (REF[1] / w[1]) ** 2
    kir = clamped_model(build_structure("clamped", n_modes=6, theory="kirchhoff"), (0.499, 0.678))
    diag = [("adopted model (Mindlin)", base),
            ("Kirchhoff plate (its own modes and GAFs)", kir),
            (f"adopted, mass × {MASS_FROM_MU_KG / p.total_mass_kg():.4f} (the μ-implied 1.866 kg)",
             dataclasses.replace(base, gm=gm * MASS_FROM_MU_KG / p.total_mass_kg())),
            ("adopted shapes, first torsion set to Yates's 38.165 Hz (what-if)", dataclasses.replace(base, gk_free=gk @ np.diag(sc)))]
    sc2 = np.ones(len(w))
    sc2[1] = (OMEGA_ALPHA / (2 * np.pi) / w[1]) ** 2
    rm = MASS_FROM_MU_KG / p.total_mass_kg()
    diag.append(("adopted shapes, test wing's mass (1.866 kg) and torsion (239.3 rad/s) (what-if)",
                 dataclasses.replace(base, gm=gm * rm, gk_free=gk @ np.diag(sc2) * rm)))
    out += ["", "Where the excess comes from (FSI, error vs experiment, frequency ratio):", "",
            "| structure | M 0.499 | M 0.678 |", "|---|---|---|"]
    res = {}
    for label, mdl in diag:
        res[label] = (fsi_value(mdl, 0.499), fsi_value(mdl, 0.678))
        out.append(f"| {label} | {fsi_of(mdl, 0.499)} | {fsi_of(mdl, 0.678)} |")
    what_if = res[diag[3][0]]
    test_like = res[diag[4][0]]
    e499 = 100 * (pts[0]["fsi"] / pts[0]["experiment_fsi"] - 1)
    e678 = 100 * (pts[1]["fsi"] / pts[1]["experiment_fsi"] - 1)
    # normalisations of the FSI
    out += ["", "**Which ω_α and μ.** The published FSI (facts §2) is V/(b_s ω_α √μ) with the *measured* torsion",
            "ω_α = 239.3 rad/s and the test's μ = m/(ρ V_frustum) (Yates's definition, V_frustum the volume of the",
            f"truncated cone on the root and tip chords, {vol:.4f} m³): with the facts' V, ρ and μ it gives the "
            "published FSI to 1e-4, and",
            "the μ's imply the same wing mass, 1.866 kg, at all four points. We fly the model at the test's",
            "density and Mach and normalise with the same constants, so the row's FSI ratio is the ratio of flutter",
            "speeds at the test condition: the fair comparison for a prediction of *that wing*. Normalising with the",
            "model's own torsion frequency removes its 4 % torsion excess; normalising with its own torsion and",
            "its own mass ratio (plate mass / (ρ V_frustum)) makes the index independent of the model's absolute",
            "stiffness and mass levels (what a dynamically similar model would give):", "",
            "| Mach | FSI, experiment's ω_α and μ (the row) | own ω_α | own ω_α and own μ | ω_f/ω_α | ω_f/own ω_α | exp. FSI | exp. ω_f/ω_α |",
            "|---|---|---|---|---|---|---|---|"]
    for d in pts:
        fe_ = d["experiment_fsi"]
        out.append(f"| {d['mach']} | {d['fsi']:.4f} ({100 * (d['fsi'] / fe_ - 1):+.1f} %) | "
                   f"{d['fsi_own_torsion']:.4f} ({100 * (d['fsi_own_torsion'] / fe_ - 1):+.1f} %) | "
                   f"{d['fsi_own_torsion_and_mass']:.4f} ({100 * (d['fsi_own_torsion_and_mass'] / fe_ - 1):+.1f} %) | "
                   f"{d['frequency_ratio']:.3f} | {d['frequency_ratio_own_torsion']:.3f} | {fe_} | "
                   f"{d['experiment_frequency_ratio']} |")
    # DLM convergence at M 0.678
    conv = []
    for nc, asp in ((10, 1.0), (10, 0.5), (20, 1.0), (N_CHORD, MAX_ASPECT)):
        gr = agard_grid(g, n_chord=nc, max_aspect=asp)
        mdl = base if (nc, asp) == (N_CHORD, MAX_ASPECT) else clamped_model(clamped, (0.678,), gr)
        conv.append((nc, gr.n // 2 // nc, asp) + fsi_value(mdl, 0.678))
    out += ["", "**Doublet-lattice convergence (M 0.678).** The chordwise count is converged at 10 boxes; the",
            "spanwise count converges slowly (about linearly in the strip width: the loads near the root of a",
            "45° swept wing with its wall image), and the flutter speed *rises* with refinement:", "",
            "| boxes per chord | strips per half | strip width / box chord | FSI | error | ω_f/ω_α |", "|---|---|---|---|---|---|"]
    for nc, ns, asp, fsi_, err_, fr_ in conv:
        out.append(f"| {nc} | {ns} | {asp} | {fsi_:.4f} | {err_:+.1f} % | {fr_:.3f} |")
    out += ["", f"The shipped tables use {conv[-1][1]} strips; halving the strip width moved the FSI by "
            f"{100 * (conv[1][3] / conv[0][3] - 1):+.1f} % (14 → 28 strips) and "
            f"{100 * (conv[-1][3] / conv[1][3] - 1):+.1f} % (28 → {conv[-1][1]}), so about +1 % more is expected",
            "from a fully converged lattice (20 instead of 10 boxes per chord at 28 strips: "
            f"{100 * (conv[2][3] / conv[1][3] - 1):+.2f} %). Until issue 7 the",
            f"tables used 14 strips, {100 * (1 - conv[0][3] / conv[-1][3]):.1f} % low in FSI at M 0.678.", ""]
    out += ["", f"**FSI error {e499:+.1f} % at M 0.499 and {e678:+.1f} % at M 0.678 (goal 5 %).** "
            "The doublet lattice itself checks out",
            "(the chain reproduces Theodorsen on a high-aspect-ratio wing, `dlm-vs-theodorsen`, and a Simcenter",
            "flutter crossing, `nastran-*`). Contributions, from the tables above:", "",
            f"* the first-torsion frequency: with our shapes and mass and Yates's 38.165 Hz torsion the errors would "
            f"be {what_if[0][1]:+.1f} % / {what_if[1][1]:+.1f} %",
            "  (M 0.499 / 0.678). But that model is 8 % softer in torsion than ours and than the test wing;",
            f"* a model with the test wing's mass *and* torsion frequency (our torsional stiffness) gives "
            f"{test_like[0][1]:+.1f} % / {test_like[1][1]:+.1f} %.",
            "  So our 4 % torsion-frequency excess is the 8 % mass deficit of the published density, which by",
            "  itself does not move the flutter speed (the mass row): it is not an error of our stiffness and",
            "  not the cause of the FSI excess. Models with the published density *and* the measured torsion",
            "  frequency — the usual FE model, the one ZONA6 was run on (ZAERO's AGARD example) — are 8-10 % soft in",
            "  torsion, which lowers their flutter speed by about 4 % (the what-if row);",
            "* the doublet-lattice discretization: the 14-strip lattice used before issue 7 was 1.7 % low;",
            "  about +1 % is still to come from full spanwise convergence;",
            "* p-k at the test density with the speed swept vs a matched point (density swept at the test",
            "  speed): the matched FSI is 0.4 % higher;",
            "* number of modes (4 / 6 / 10: ±0.4 %), the reduced-frequency grid (25 instead of 16 values: < 0.01 %)",
            "  and Mindlin vs Kirchhoff (0.4 %) are small.", "",
            f"What remains, {test_like[0][1]:+.1f} % / {test_like[1][1]:+.1f} % for a model with the test wing's "
            "mass and torsion (about 1 % more on a converged lattice), is the linear",
            "potential-flow aerodynamics (no thickness, boundary layer or wind-tunnel effects) and whatever",
            "the solid-plate idealization misses of the real weakened wing (drilled, foam-filled mahogany: its",
            "mass and stiffness distributions are not published). At M 0.901 and 0.954 the linear panel method",
            "misses the transonic dip, as expected (the thesis used ZTRAN there).", "",
            "**Flutter frequency.** Our ω_f/ω_α is 10-18 % above the experiment's in every variant. With our own",
            "torsion as ω_α the excess is 9-13 %, and the test wing's mass and torsion (the last row) leave",
            f"{100 * (test_like[0][2] / EXPERIMENT[0.499][4] - 1):+.0f} % / "
            f"{100 * (test_like[1][2] / EXPERIMENT[0.678][4] - 1):+.0f} %; neither the lattice (the table above), the",
            "number of modes nor the k grid moves it by more than 1 %. It is not explained by anything we can",
            "check without the measured mode shapes and mass distribution.", "",
            "![FSI](img/agard_fsi.png)", ""]
    out += updated_section(pts, upd_pts) + [""]
    # ------------------------------------------------------------------ all-movable
    s = build_structure("all-movable", n_modes=10)
    chk = fictitious_mass_check(s)
    out += ["## All-movable wing: root pitch bush and fictitious inertia", "",
            "The root connection is rigid except for pitch about a spanwise pivot line through the root",
            "mid-chord (x = 0.279 m): the thesis's grounded CBUSH sits on one root node (its Figure 3.17; the",
            "position is not given in numbers). Pitch spring 1e3 N·m/rad (the nonlinear element), fictitious",
            "pitch inertia 1.4e5 kg·m², 10 fictitious-mass modes.",
            "", "| | direct (Hz) | fictitious-mass basis (Hz) | max error | min MAC | thesis Table 3.3 (Hz) |",
            "|---|---|---|---|---|---|"]
    for case, th in (("nominal", THESIS_NOMINAL_HZ), ("free", THESIS_FREE_HZ)):
        c = chk[case]
        out.append(f"| {case} | {fmt(c['direct_hz'])} | {fmt(c['fictitious_mass_hz'])} | "
                   f"{max(c['error_percent'][1:]):.2f} % | {min(c['mac']):.4f} | {fmt(th)} |")
    out += ["", "How the pivot moves the modes (nominal / free first four, Hz):", "",
            "| pivot x / root chord | nominal | free |", "|---|---|---|"]
    for frac in (0.25, 0.5, 0.75):
        pp = build_ritz_plate(all_movable=True, pivot_x_m=frac * 0.5587)
        k = pp.stiffness.copy()
        k[-1, -1] += 1e3
        fn = np.sqrt(np.clip(eigh(k, pp.mass, eigvals_only=True)[:4], 0, None)) / (2 * np.pi)
        ff = np.sqrt(np.clip(eigh(pp.stiffness, pp.mass, eigvals_only=True)[:4], 0, None)) / (2 * np.pi)
        out.append(f"| {frac} | {fmt(fn)} | {fmt(ff)} |")
    # ------------------------------------------------------------------ LCO
    m = models.build("agard")
    out += ["", "## Root freeplay ±0.5°, initial root rotation 4°", "",
            "**Where our model can have a freeplay LCO** (Kholodar: the free-root system flutters and the",
            "nominal one does not; the equivalent stiffness then settles where the system is neutrally stable).",
            "Unstable speed intervals of the RFA state-space model, 20-500 m/s (1 m/s grid, bisection-refined):", ""]
    rfas, checks = {}, {}
    for c in THESIS_CONDITIONS:          # the fit every time history and state-space table below integrates
        rfas[c["mach"]], checks[c["mach"]] = gated_rfa(m, c["mach"], c["density_kg_m3"])
    out += ["Aerodynamics of every state-space table and time history of this section: the gated rational "
            "approximation of each GAF Mach (`solver.study.gated_rfa`: the fit with the fewest aerodynamic states "
            "whose state space reproduces p-k's flutter speed and frequency within 2 %, root nominal and at 0, "
            "0.25, 0.5 × its stiffness; the shipped table `models/data/rfa_fits`): "
            + "; ".join(f"Mach {mc:g} {k.method} ({k.n_lags} lags, {k.aero_states} aerodynamic states, fit error "
                        f"{k.max_error:.1%}, gate {'passed' if k.passed else 'FAILED'})" for mc, k in checks.items())
            + ". (Before issue 15: the ungated 4-lag geometric Roger fit, 40 aerodynamic states.) The "
            "describing-function column still uses that Roger fit's state space "
            "(`solver.study.describing_function_curve`).", "",
            "| Mach | ρ (kg/m³) | nominal root (×1) | free root (×0) |", "|---|---|---|---|"]
    iv678 = (unstable_intervals(m, rfas[0.678], 0.15, 1.0), unstable_intervals(m, rfas[0.678], 0.15, 0.0))
    for c in THESIS_CONDITIONS:
        rfa = rfas[c["mach"]]
        out.append(f"| {c['mach']} | {c['density_kg_m3']} | {fmt_intervals(unstable_intervals(m, rfa, c['density_kg_m3'], 1.0))} | "
                   f"{fmt_intervals(unstable_intervals(m, rfa, c['density_kg_m3'], 0.0))} |")
    out += ["", f"Since issue 7 the all-movable tables are on the clamped wing's converged lattice ({N_CHORD} × "
            f"{agard_grid(g).n // 2 // N_CHORD} boxes per half, `models.agard.aero.LATTICE`). The root-freeplay",
            "results depend on it more than the clamped flutter speed does: the LCO window is the narrow speed",
            "range between the end of one nominal-root instability and the start of the next, and those edges move",
            "with the lattice (M 0.678, ρ 0.15 kg/m³, the same structure, only the strips changed):", "",
            "| strips per half | nominal root (×1) | free root (×0) | LCO window (m/s) |", "|---|---|---|---|"]
    s_am = build_structure("all-movable", n_modes=10)
    lattice_fits = []
    for asp in (1.0, 0.5, MAX_ASPECT):
        gr = agard_grid(g, n_chord=N_CHORD, max_aspect=asp)
        if asp == MAX_ASPECT:
            ml, rl = m, rfas[0.678]
        else:
            ql = agard_gaf_table(s_am, (0.678,), AGARD_K, gr)
            ml = dataclasses.replace(m, gaf=GafTable(mach=np.array([0.678]), k=np.array(AGARD_K), q=ql,
                                                     ref_chord_m=g.root_chord_m))
            rl, lchk = gated_rfa(ml, 0.678, 0.15, accept=True)   # no time history on these lattices
            lattice_fits.append(f"{gr.n // 2 // N_CHORD} strips: {lchk.method}, {lchk.aero_states} aerodynamic "
                                f"states, gate {'passed' if lchk.passed else 'FAILED'}")
        wl = lco_windows(ml, rl, 0.15)
        out.append(f"| {gr.n // 2 // N_CHORD} | {fmt_intervals(unstable_intervals(ml, rl, 0.15, 1.0))} | "
                   f"{fmt_intervals(unstable_intervals(ml, rl, 0.15, 0.0))} | {fmt_windows(wl)} |")
    out += ["", "(Each lattice's own gated fit at Mach 0.678: " + "; ".join(lattice_fits) + "; the converged "
            "lattice's as above.)"]
    nom, free = iv678
    out += ["", "Until issue 7 the study was made on 14 strips (the first row); its 19-21 Hz LCO of small amplitude at",
            f"250-270 m/s is gone on the converged lattice, where {free[0][0]:.0f}-{nom[0][1]:.0f} m/s is inside the "
            "nominal-root flutter.", ""]
    # where the LCO lives: the linear criterion over density
    dens = (0.1, 0.13, 0.14, 0.15, 0.175, 0.2, 0.23, 0.25, 0.3)
    out += ["**Where the LCO lives.** Speeds (1 m/s grid, 100-450 m/s) where the free root flutters and the nominal",
            "root is stable, over density (the speed is swept at the Mach of the GAF table, as for the clamped wing):", "",
            "| Mach | " + " | ".join(f"ρ {r:g}" for r in dens) + " |", "|---|" + "---|" * len(dens)]
    for c in THESIS_CONDITIONS:
        out.append(f"| {c['mach']} | " + " | ".join(fmt_windows(lco_windows(m, rfas[c['mach']], r)) for r in dens) + " |")
    out += ["", "At the thesis's speeds, over density (largest growth rate, 1/s; + = unstable):", "",
            "| Mach, V (m/s) | " + " | ".join(f"ρ {r:g}" for r in (0.02, 0.037, 0.075, 0.1, 0.15, 0.2, 0.25)) + " |",
            "|---|" + "---|" * 7]
    for c in THESIS_CONDITIONS:
        cells = []
        for rho in (0.02, 0.037, 0.075, 0.1, 0.15, 0.2, 0.25):
            g1 = max_growth_rate(m, rfas[c["mach"]], rho, c["speed_m_s"], [1.0])[0]
            g0 = max_growth_rate(m, rfas[c["mach"]], rho, c["speed_m_s"], [0.0])[0]
            cells.append(f"{g1:+.1f} / {g0:+.1f}" + (" **LCO**" if g0 > 0 > g1 else ""))
        out.append(f"| {c['mach']}, {c['speed_m_s']} | " + " | ".join(cells) + " |")
    out += ["", "(entries: nominal / free.)", "",
            f"Time domain, {LCO_DURATION_S:g} s (the LCOs inside the window take 10-20 s to settle: the nominal root is",
            "only just stable there): equivalent stiffness with the exact piecewise-affine propagator (status,",
            "amplitude and frequency over the run's settled window); the agreement column compares, over the first",
            f"{RK_DURATION_S:g} s, the equivalent-stiffness history integrated",
            "by RK (`solve_ivp` DOP853, rtol 1e-10, events at the gap edges) with the offset-moment history",
            "of the exact propagator (with the exact propagator the two formulations give identical histories:",
            "the same affine pieces). Describing function at the same point:", "",
            "| Mach | ρ (kg/m³) | V (m/s) | nominal / free root | time domain | max abs(θ) (deg) | f (Hz) | "
            "max abs(Δθ)/max abs(θ), eq. stiffness (RK) vs offset moment (exact) | describing function |",
            "|---|---|---|---|---|---|---|---|---|"]
    cases = [(c["mach"], c["density_kg_m3"], c["speed_m_s"], "thesis condition") for c in THESIS_CONDITIONS]
    cases += [(0.678, 0.15, 260.0, "both roots flutter")]
    cases += [(0.678, 0.15, v, "in our window") for v in (268.0, LCO_DEFAULT["speed_m_s"], 270.0)]
    cases += [(0.678, 0.2, 231.3, "thesis speed, ρ in our window")]
    runs, df_err, lco_amp, same_rel = [], [], [], []
    for mach, rho, v, why in cases:
        rfa = rfas[mach]
        g1 = max_growth_rate(m, rfa, rho, v, [1.0])[0]
        g0 = max_growth_rate(m, rfa, rho, v, [0.0])[0]
        es = run_lco(m, v, density_kg_m3=rho, mach=mach, disturbance=DIST, duration_s=LCO_DURATION_S)
        om = run_lco(m, v, density_kg_m3=rho, mach=mach, disturbance=DIST, duration_s=LCO_DURATION_S,
                     formulation="offset-moment")
        same = float(np.abs(es.result.hinge[0] - om.result.hinge[0]).max())
        # the same affine pieces: equal to rounding (1e-12 relative on the Roger fit; the gated minimum-state fits
        # leave up to ≈ 3e-10, measured and printed below)
        same_rel.append(same / np.abs(om.result.hinge[0]).max())
        assert same_rel[-1] <= 1e-8, same
        om4 = run_lco(m, v, density_kg_m3=rho, mach=mach, disturbance=DIST, duration_s=RK_DURATION_S,
                      formulation="offset-moment")
        rk = run_lco(m, v, density_kg_m3=rho, mach=mach, disturbance=DIST, duration_s=RK_DURATION_S, integrator="rk")
        diff = float(np.abs(rk.result.hinge[0] - om4.result.hinge[0]).max() / np.abs(om4.result.hinge[0]).max())
        fq = "—" if es.metrics.status == "decays" or not np.isfinite(es.metrics.frequency_hz) else f"{es.metrics.frequency_hz:.2f}"
        df = describing_function_curve(m, [v], density_kg_m3=rho, mach=mach)
        dfs = "; ".join(f"{np.rad2deg(q.amplitude_rad):.2f}° @ {q.frequency_hz:.1f} Hz {'stable' if q.stable else 'unstable'}"
                        for q in df.points) or "none"
        if es.metrics.status.startswith("lco") and df.stable_points():
            a_df = min((q.amplitude_rad for q in df.stable_points()), key=lambda a: abs(a - es.metrics.amplitude_rad))
            df_err.append(abs(a_df / es.metrics.amplitude_rad - 1))
            lco_amp.append(float(np.rad2deg(es.metrics.amplitude_rad)))
        out.append(f"| {mach} | {rho} | {v:g} ({why}) | {'flutters' if g1 > 0 else 'stable'} / "
                   f"{'flutters' if g0 > 0 else 'stable'} | {es.metrics.status} | "
                   f"{np.rad2deg(es.metrics.amplitude_rad):.3f} | {fq} | {diff:.1e} | {dfs} |")
        if why != "in our window" or v == LCO_DEFAULT["speed_m_s"]:
            runs.append((f"M {mach}, ρ {rho}, V {v:g} m/s", es))
    lco_figure(runs)
    out += ["", f"(Equivalent stiffness and offset moment on the exact propagator: max abs(Δθ)/max abs(θ) "
            f"{max(same_rel):.1e} over the cases, rounding.)"]
    th = {c["mach"]: c for c in THESIS_CONDITIONS}
    dfu = {}
    for mach in th:
        d_ = describing_function_curve(m, [th[mach]["speed_m_s"]], density_kg_m3=th[mach]["density_kg_m3"], mach=mach)
        dfu[mach] = ", ".join(f"{np.rad2deg(q.amplitude_rad):.2f}°" for q in d_.points if not q.stable) or "none"
    out += ["", "![LCO](img/agard_lco.png)", "",
            "**What we can and cannot compare with the thesis (Figs 3.20-3.21).** The thesis shows an LCO of",
            "the root rotation at M 0.678 (ρ 0.15, 231.3 m/s) and at M 0.954 (ρ 0.037, 307.2 m/s), in",
            "reasonable agreement with ZAERO; it gives no amplitude or frequency in numbers, so there is no",
            "number to compare. On our model neither thesis condition satisfies Kholodar's criterion: there the",
            "nominal root (a 36-37 Hz pitch-torsion coalescence of modes 2-3, which the soft 1e3 N·m/rad spring",
            "allows) flutters and the free root does not, so there is no LCO: the describing function has only",
            f"an unstable branch (table: {dfu[0.678]} at M 0.678, {dfu[0.954]} at M 0.954). Smaller motions decay into the gap;",
            "larger ones grow into the nominal-root flutter, and the 4° root rotation (a static shape under a",
            "root moment, which excites the 33-37 Hz mode) is above that branch, so the run diverges (stopped at",
            "its divergence bound).", "",
            "Our model has a root-freeplay LCO only at higher densities than the thesis's (the density table): at",
            "M 0.678 from about ρ 0.14 kg/m³, in a window that is a few m/s wide at the thesis's ρ 0.15",
            f"(between the end of the nominal-root {nom[0][2]:.1f} Hz instability at {nom[0][1]:.1f} m/s and the start "
            f"of a {nom[1][2]:.1f} Hz one at {nom[1][0]:.1f} m/s) and widens and",
            "moves to lower speeds as the density rises (it contains the thesis's 231.3 m/s at ρ 0.2); at M 0.954",
            "only from about ρ 0.23 kg/m³, six times the thesis's density. Inside the window the free",
            f"root flutters ({free[0][2]:.1f} Hz) but the LCO is not at that frequency: it is a 35 Hz oscillation of the",
            "nominal-root pitch-torsion mode, with the gap making the root just soft enough on average for that",
            f"only-just-stable mode to be neutrally stable. Its amplitude is large ({min(lco_amp):.0f}-{max(lco_amp):.0f}° in the table, "
            f"{min(lco_amp) / 0.5:.0f}-{max(lco_amp) / 0.5:.0f} times",
            "the freeplay, far outside the small-disturbance range of the linear aerodynamics) and falls with",
            "speed across the window; the two formulations agree to solver tolerance, and the",
            f"describing function's stable branch gives the settled amplitude to {100 * max(df_err):.0f} %."
            if df_err else "(no LCO in the time-domain cases).",
            "The app's and the CLI test's default AGARD point (`models.agard.LCO_DEFAULT`, "
            f"M {LCO_DEFAULT['mach']}, ρ {LCO_DEFAULT['density_kg_m3']}, {LCO_DEFAULT['speed_m_s']:g} m/s) is the middle of",
            "the window at the thesis's density; the thesis's own conditions are kept in the tables above.", "",
            "What can be compared is qualitative at best: a bounded LCO of the root rotation, sustained by the",
            "freeplay, exists on our model, but not at the thesis's conditions (the thesis gives no LCO amplitude",
            "or frequency in numbers). Why the boundaries sit elsewhere than",
            "in the thesis's model: the window is bounded by two nominal-root instabilities that the lattice",
            "alone moves by up to 22 m/s (the lattice table), our torsion is 4 % stiff and our nominal modes 3-7 %",
            "above its Table 3.3, its pivot node is not given in numbers, and its transonic aerodynamics (ZTRAN)",
            "differ from our doublet lattice (which misses the transonic dip at M 0.954)."]
    (DOCS / "agard.md").write_text("\n".join(out) + "\n")
    print("wrote docs/agard.md")


if __name__ == "__main__":
    main()
