"""Validation rows of the AGARD 445.6 wing (registered into :mod:`freeplay_app.validation`)."""
from __future__ import annotations

import numpy as np
from scipy.linalg import eigh

import models
from models.agard import (EXPERIMENT, REFERENCE_CLAMPED_HZ, THESIS_CONDITIONS, THESIS_FREE_HZ, THESIS_NOMINAL_HZ,
                          build_structure, fictitious_mass_check)
from models.agard.plate import build_ritz_plate
from solver.statespace import assemble_state_space
from solver.study import flutter_analysis, gated_rfa
from solver.timedomain import Disturbance, simulate

from .validation_registry import ValidationRow, row

__all__ = ["agard_flutter_point", "frustum_volume_m3", "SLUG_FT3", "FT", "B_S", "OMEGA_ALPHA", "MASS_FROM_MU_KG",
           "ZONA6_FSI", "ZONA6_SOURCE", "UPDATED_GATED_MACH"]


def frustum_volume_m3(root_chord_m: float = 0.5587, tip_chord_m: float = 0.3682, semispan_m: float = 0.762) -> float:
    """Volume [m³] of the conical frustum of the mass-ratio definition (root and tip chords as diameters)."""
    r1, r2 = root_chord_m / 2, tip_chord_m / 2
    return float(np.pi * semispan_m / 3 * (r1 * r1 + r1 * r2 + r2 * r2))

YATES = "Yates, AGARD 445.6 standard aeroelastic configuration, AGARD-R-765 (1987)"
SLUG_FT3 = 515.3788          # kg/m³ per slug/ft³
FT = 0.3048                  # m per ft
B_S = 0.9165 * FT            # root semichord of the FSI [m]
OMEGA_ALPHA = 239.3          # first torsion [rad/s] of the FSI definition: the experiment's (38.09 Hz), not ours
#: Wing mass implied by the published mass ratios, μ = m / (ρ V_frustum) [kg] (facts §2; the measured panel mass)
MASS_FROM_MU_KG = 1.866
#: Flutter speed index of the linear panel method ZONA6 (facts §2), Mach → FSI; no value at Mach 0.499 and 0.954
ZONA6_FSI = {0.678: 0.4259, 0.901: 0.3689}
#: the citation of the ZONA6 reference (the project's reference facts §2)
ZONA6_SOURCE = ("ZONA6 (ZAERO Applications Manual, ZONA Technology), FSI 0.4259 at Mach 0.678 and 0.3689 at 0.901, "
                "with the FE modes (ZAERO's AGARD example, 20 x 11 boxes)")
#: Mach numbers where the updated structure's rows are gated (5 % of the experiment); the transonic ones inform
UPDATED_GATED_MACH = (0.499, 0.678)


def agard_flutter_point(mach: float, model: str = "agard-clamped") -> dict:
    """Clamped-wing p-k flutter at the experiment's density for ``mach``, as FSI and ω_f/ω_α.

    ``model``: ``"agard-clamped"`` (the plate of the published constants) or ``"agard-clamped-updated"``
    (E1 and G12 updated to Yates's first bending and torsion, :mod:`models.agard.updating`).

    FSI = V_f / (b_s ω_α √μ) with the experiment's b_s, ω_α and μ (facts §2),
    so the FSI ratio to the experiment is the flutter-speed ratio at the same
    density and Mach (the row's value); speeds in m/s, densities in kg/m³,
    frequencies in Hz.  Diagnostics (``docs/agard.md``): ``fsi_own_torsion``
    normalises with the model's own first torsion instead of the measured
    239.3 rad/s, ``fsi_own_torsion_and_mass`` also with the model's own mass
    ratio (plate mass / (ρ V_frustum)); the latter does not depend on the
    absolute stiffness and mass levels of the model, only on its shapes,
    frequency ratios and aerodynamics.
    """
    rho_s, v_ft, mu, fsi, fr = EXPERIMENT[mach]
    if model not in ("agard-clamped", "agard-clamped-updated"):
        raise ValueError(f"model must be 'agard-clamped' or 'agard-clamped-updated', got {model!r}")
    m = models.build(model)
    st = flutter_analysis(m, np.linspace(100.0, 450.0, 71), density_kg_m3=rho_s * SLUG_FT3, mach=mach)
    f = st.flutter
    # the model's own first torsion [rad/s] and own mass ratio (its plate mass, not the measured wing's)
    w_own = float(np.sqrt(eigh(m.gk_free, m.gm, eigvals_only=True)[1]))
    mu_own = m.meta["mass_kg"] / (rho_s * SLUG_FT3 * frustum_volume_m3())
    return {"mach": mach, "density_kg_m3": rho_s * SLUG_FT3, "flutter_speed_m_s": f.speed_m_s,
            "flutter_frequency_hz": f.frequency_hz, "fsi": f.speed_m_s / (B_S * OMEGA_ALPHA * np.sqrt(mu)),
            "frequency_ratio": 2 * np.pi * f.frequency_hz / OMEGA_ALPHA, "experiment_fsi": fsi,
            "experiment_frequency_ratio": fr, "experiment_speed_m_s": v_ft * FT,
            "model_torsion_hz": w_own / (2 * np.pi), "model_mass_ratio": mu_own,
            "fsi_own_torsion": float(f.speed_m_s / (B_S * w_own * np.sqrt(mu))),
            "fsi_own_torsion_and_mass": float(f.speed_m_s / (B_S * w_own * np.sqrt(mu_own))),
            "frequency_ratio_own_torsion": 2 * np.pi * f.frequency_hz / w_own,
            "statespace_flutter_speed_m_s": st.summary()["statespace_flutter_speed_m_s"],
            **_zona6(mach, f.speed_m_s / (B_S * OMEGA_ALPHA * np.sqrt(mu)))}


def _zona6(mach: float, fsi: float) -> dict:
    """The ZONA6 reference beside the experiment: its FSI and our difference from it [%] (None where it has none)."""
    z = ZONA6_FSI.get(mach)
    return {"zona6_fsi": z, "difference_from_zona6_percent": None if z is None else float(100 * (fsi / z - 1)),
            "zona6_source": ZONA6_SOURCE if z is not None else None}


@row("agard-modes")
def _agard_modes():
    p = build_ritz_plate()
    f = np.sqrt(eigh(p.stiffness, p.mass, eigvals_only=True)[:4]) / (2 * np.pi)
    pk = build_ritz_plate(theory="kirchhoff")
    fk = np.sqrt(eigh(pk.stiffness, pk.mass, eigvals_only=True)[:4]) / (2 * np.pi)
    ref = np.array(REFERENCE_CLAMPED_HZ)
    err = np.abs(f - ref) / ref
    return [ValidationRow("agard-modes", float(err.max()), 0.0, "max relative error of the first four clamped modes",
                          0.05, YATES + " (FE modes as used by ZAERO)", tolerance_kind="absolute",
                          details={"ours_hz": f.round(3).tolist(), "reference_hz": ref.tolist(),
                                   "errors_percent": (100 * (f - ref) / ref).round(2).tolist(),
                                   "plate_theory": p.theory, "kirchhoff_hz": fk.round(3).tolist(),
                                   "plate_mass_kg": p.total_mass_kg(), "mass_implied_by_mu_kg": MASS_FROM_MU_KG})]


@row("agard-fsi-0.499", "agard-fsi-0.678", "agard-fsi-0.901", "agard-fsi-0.954")
def _agard_fsi():
    rows = []
    for mach in (0.499, 0.678, 0.901, 0.954):
        d = agard_flutter_point(mach)
        note = "" if mach < 0.9 else " (transonic: a linear panel method is expected to miss the dip)"
        rows.append(ValidationRow(f"agard-fsi-{mach:g}", d["fsi"], d["experiment_fsi"], "flutter speed index", 0.05,
                                  YATES + ", experiment in air" + note + _zona6_note(d), details=d))
    return rows


def _zona6_note(d: dict) -> str:
    z = d["zona6_fsi"]
    return "" if z is None else (f"; {ZONA6_SOURCE}: ours {d['difference_from_zona6_percent']:+.1f} % from "
                                 f"its {z:g}")


@row("agard-fsi-updated-0.499", "agard-fsi-updated-0.678", "agard-fsi-updated-0.901", "agard-fsi-updated-0.954")
def _agard_fsi_updated():
    """The structure updated to Yates's first bending and torsion frequencies (E1, G12 scaled; not to flutter).

    Gated at Mach 0.499 and 0.678 (5 % of the experiment); the transonic rows are informative.
    """
    from models.agard.updating import update_material
    upd = update_material()
    rows = []
    for mach in (0.499, 0.678, 0.901, 0.954):
        d = agard_flutter_point(mach, "agard-clamped-updated")
        d.update({"updated_e1_pa": upd["material"].e1, "updated_g12_pa": upd["material"].g12,
                  "scale_e1": upd["scale"][0], "scale_g12": upd["scale"][1],
                  "updated_modes_hz": [round(float(x), 3) for x in upd["frequencies_hz"]],
                  "gated": mach in UPDATED_GATED_MACH})
        note = "" if mach in UPDATED_GATED_MACH else " (informative: transonic, a linear panel method misses the dip)"
        rows.append(ValidationRow(f"agard-fsi-updated-{mach:g}", d["fsi"], d["experiment_fsi"], "flutter speed index",
                                  0.05, YATES + ", experiment in air; structure updated to the FE frequencies" + note
                                  + _zona6_note(d), details=d))
    return rows


@row("agard-fm")
def _agard_fm():
    s = build_structure("all-movable", n_modes=10)
    chk = fictitious_mass_check(s)
    worst = max(max(chk[c]["error_percent"][1:]) for c in chk)
    min_mac = min(min(chk[c]["mac"]) for c in chk)
    return [ValidationRow("agard-fm", worst, 0.0, "max frequency error [%] of the fictitious-mass basis", 1.0,
                          "thesis Table 3.3 (fictitious-mass vs direct solutions; criterion < 1 %, MAC ≈ 1)",
                          tolerance_kind="absolute",
                          details={"min_mac": min_mac, "check": chk, "thesis_nominal_hz": THESIS_NOMINAL_HZ,
                                   "thesis_free_hz": THESIS_FREE_HZ, "pivot_x_m": s.plate.pivot_x_m})]


@row("agard-method-identity")
def _agard_identity():
    m = models.build("agard")
    c = THESIS_CONDITIONS[0]
    rfa, chk = gated_rfa(m, c["mach"], c["density_kg_m3"])          # the fit the time domain integrates
    ss = assemble_state_space(m, rfa, c["density_kg_m3"], c["speed_m_s"])
    d = Disturbance("hinge", np.deg2rad(4.0))
    es = simulate(ss, d, duration_s=1.0, formulation="equivalent-stiffness", integrator="rk", rtol=1e-12, atol=1e-14)
    om = simulate(ss, d, duration_s=1.0, formulation="offset-moment", integrator="exact")
    err = float(np.abs(es.hinge[0] - om.hinge[0]).max() / np.abs(om.hinge[0]).max())
    return [ValidationRow("agard-method-identity", err, 0.0, "max abs(Δθ) / max abs(θ) over 1 s", 1e-6,
                          "methodology §5 (same freeplay law, two formulations)", tolerance_kind="absolute",
                          details={"condition": c, "switches": [len(es.switch_times), len(om.switch_times)],
                                   "rfa": f"{chk.method}, {chk.aero_states} aerodynamic states (gated)"})]
