"""Checks of the VLA model: the analogues of thesis Tables 4.3, 4.8 and the FM trade-off.

* :func:`backup_validation` — back-up stiffnesses identified at two actuator
  areas must agree (thesis Table 4.3: 500 mm² and 5 mm²).
* :func:`rod_formula_check` — the FE rotational stiffness of the actuator
  alone (back-ups made rigid) against (EA/L)·r² (thesis eq. 4.5).
* :func:`bush_vs_actuator` — direct modes of the two variants: frequencies,
  % difference and MAC (thesis Table 4.8).
* :func:`fm_tradeoff` — maximum frequency error and minimum MAC with 20, 30,
  40 … kept fictitious-mass modes (thesis 4.1.5 text).
"""
from __future__ import annotations

import numpy as np

from models.fem import solve_modes
from models.fem.eigen import modal_assurance, pair_modes

from .build import _areas, build_fe_variant, control_loop_tables
from .control_loop import loop_case
from .geometry import ACTUATED_SURFACES, CUTOFF_HZ, VlaParameters
from .modes import RIGID_HZ, VARIANTS, add_fictitious_masses, describe_modes, element_matrices, fm_check

__all__ = ["backup_validation", "rod_formula_check", "bush_vs_actuator", "fm_tradeoff"]


def backup_validation(params: VlaParameters | None = None, areas=None, factor: float = 100.0) -> dict:
    """Identify the back-ups at ``areas`` and at ``factor`` × ``areas``.

    Returns per surface both identifications and the relative differences of
    the two back-up stiffnesses, plus the planted values (horn and bracket
    3EI/r) for comparison.
    """
    params = params or VlaParameters()
    a1 = _areas(areas)
    a2 = {k: v * factor for k, v in a1.items()}
    t1, t2 = control_loop_tables(params, a1), control_loop_tables(params, a2)
    out = {}
    for s in ACTUATED_SURFACES:
        spec = params.controls[s.split("_")[0]]
        x, y = t1[s], t2[s]
        out[s] = {
            "area_m2": [x.area_m2, y.area_m2],
            "runs": [x.as_dict(), y.as_dict()],
            "backup_cs": [x.backup_cs, y.backup_cs], "backup_main": [x.backup_main, y.backup_main],
            "total": [x.total, y.total],
            "rel_diff_cs": abs(x.backup_cs - y.backup_cs) / abs(x.backup_cs),
            "rel_diff_main": abs(x.backup_main - y.backup_main) / abs(x.backup_main),
            "planted_cs": spec.backup_cs, "planted_main": spec.backup_main,
            "rel_err_planted_cs": abs(x.backup_cs - spec.backup_cs) / spec.backup_cs,
            "rel_err_planted_main": abs(x.backup_main - spec.backup_main) / spec.backup_main,
        }
    return out


def rod_formula_check(params: VlaParameters | None = None, areas=None, rigid: float = 1e6) -> dict:
    """FE control-loop stiffness with the back-up structure ×``rigid`` vs (EA/L)·r²."""
    params = params or VlaParameters()
    from .structure import build_fe
    vf = build_fe(params, "actuator", _areas(areas))
    out = {}
    for s in ACTUATED_SURFACES:
        c = vf.controls[s]
        main = [c.main] if s != "elevator" else ["htail_right", "htail_left"]
        scale = {g: rigid for g in main + [f"{s}_bracket"]}
        case = loop_case(vf, s, cs_scale=rigid, extra_scale=scale, label="back-ups rigid")
        out[s] = {"fe": case.control_loop_stiffness, "formula": c.rod_stiffness,
                  "rel_diff": abs(case.control_loop_stiffness - c.rod_stiffness) / c.rod_stiffness}
    return out


def bush_vs_actuator(params: VlaParameters | None = None, areas=None, cutoff_hz: float = CUTOFF_HZ) -> dict:
    """Direct modes of the bush and actuator variants, paired by (mass-weighted) MAC."""
    params = params or VlaParameters()
    a = _areas(areas)
    loops = control_loop_tables(params, a)
    res = {}
    for v in ("actuator", "bush"):
        vf = build_fe_variant(params, v, a, loops)
        asm = vf.fe.assemble()
        r = solve_modes(asm.K, asm.M, 40)
        res[v] = (vf, asm, r)
    vf_a, asm_a, ra = res["actuator"]
    _, asm_b, rb = res["bush"]
    M_full = vf_a.fe.global_matrix("M")
    fa = ra.frequencies_hz
    keep = (fa <= cutoff_hz) & (np.abs(fa) >= RIGID_HZ)
    ua = asm_a.T @ ra.phi[:, keep]
    ub = asm_b.T @ rb.phi
    idx, mac = pair_modes(ua, ub, M_full)
    macu = modal_assurance(ua, ub[:, idx])
    fb = rb.frequencies_hz[idx]
    desc = describe_modes(vf_a, ua, fa[keep], M_full)
    return {"actuator_hz": fa[keep].tolist(), "bush_hz": fb.tolist(),
            "difference_pct": ((fa[keep] - fb) / fa[keep] * 100).tolist(), "mac": mac.tolist(),
            "mac_unweighted": macu.tolist(), "descriptions": desc, "min_mac": float(mac.min()),
            "max_difference_pct": float(np.max(np.abs((fa[keep] - fb) / fa[keep] * 100)))}


def fm_tradeoff(variant: str = "actuator", counts=(20, 30, 40), params: VlaParameters | None = None,
                areas=None) -> list[dict]:
    """Max |frequency error| and min MAC over the four stiffness variants per kept-mode count."""
    params = params or VlaParameters()
    a = _areas(areas)
    vf = build_fe_variant(params, variant, a)
    add_fictitious_masses(vf)
    asm_f = vf.fe.assemble()
    asm = vf.fe.assemble(mass_exclude=("fm",))
    K_elem = element_matrices(vf, asm.T)
    K_free = asm.K - sum(K_elem.values())
    out = []
    for n in counts:
        phi = solve_modes(asm.K, asm_f.M, int(n)).phi
        checks = [fm_check(vf, asm, K_free, K_elem, phi, name, free, describe=False)
                  for name, free in VARIANTS.items()]
        err = [np.nan_to_num(c.error_pct, nan=0.0) for c in checks]
        out.append({"n_modes": int(n), "max_error_pct": float(max(np.max(np.abs(e)) for e in err)),
                    "min_mac": float(min(c.min_mac for c in checks)),
                    "per_variant": {c.name: {"max_error_pct": c.max_error_pct, "min_mac": c.min_mac}
                                    for c in checks}})
    return out
