"""Control-loop (total rotational) stiffness identification, thesis section 4.1.2.

For one actuated surface: clamp the main surface at its root, apply a hinge
moment to the control surface (a force across the chord at its trailing-edge
grid at the actuator rib), read the rotation of the main surface and of the
control surface from the displacement differences of two grids each
(thesis eq. 4.6), subtract the main-surface rotation and take
K = M / θ (eq. 4.7).  Repeat with the control-surface moduli ×10 and solve the
series formula (eqs 4.1, 4.8, 4.9) for the two back-up stiffnesses.  A second
actuator area must give the same back-ups (thesis Table 4.3).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from models.fem.eigen import static_solve

from .structure import VlaFe

__all__ = ["LoopCase", "LoopIdentification", "loop_case", "identify_backups", "surface_groups"]


@dataclass
class LoopCase:
    """One static run (a row of thesis Table 4.2)."""

    label: str
    actuator_stiffness: float      # (EA/L) r² [N·m/rad]
    moment_nm: float               # applied hinge moment [N·m]
    rotation_main_deg: float
    rotation_cs_deg: float
    rotation_real_deg: float
    control_loop_stiffness: float  # M / θ_real [N·m/rad]


@dataclass
class LoopIdentification:
    """Back-up stiffnesses of one surface from the original and ×10 runs."""

    surface: str
    area_m2: float
    original: LoopCase
    stiff_cs: LoopCase
    backup_cs: float
    backup_main: float
    total: float

    def as_dict(self) -> dict:
        return asdict(self)


def surface_groups(vf: VlaFe, surface: str) -> tuple[list[str], list[str], int]:
    """(main groups, control-surface groups, fuselage grid to clamp)."""
    c = vf.controls[surface]
    if surface == "elevator":
        main = ["htail_right", "htail_left"]
        fix = vf.root_fix["htail"]
    else:
        main = [c.main]
        fix = vf.root_fix[c.main]
    return main + [f"{surface}_bracket"], [surface, f"{surface}_horn"], fix


def _rotation(fe, u, ga, gb, axis) -> float:
    """Rotation [rad] about ``axis`` from the displacements of two grids (eq. 4.6)."""
    xa, xb = fe.x(ga), fe.x(gb)
    t = np.cross(axis, xb - xa)                  # displacement of b per unit rotation about a
    ua, ub = u[fe.dofs(ga)[:3]], u[fe.dofs(gb)[:3]]
    return float((ub - ua) @ t / (t @ t))


def loop_case(vf: VlaFe, surface: str, cs_scale: float = 1.0, extra_scale: dict | None = None,
              force_n: float = 1.0, label: str = "original") -> LoopCase:
    """One static control-loop run of ``surface`` (actuator variant model)."""
    if vf.variant != "actuator":
        raise ValueError("the control-loop identification runs on the actuator variant")
    fe = vf.fe
    c = vf.controls[surface]
    main, cs, fix = surface_groups(vf, surface)
    groups = main + cs + [f"{surface}_rod"]
    scale = {g: cs_scale for g in cs}
    scale.update(extra_scale or {})
    asm = fe.assemble(scale=scale, only=set(groups), extra_fixed=fe.dofs(fix))
    # force across the chord at the trailing-edge grid (perpendicular to the hinge line)
    g_te = c.meas_cs[1]
    f = np.zeros(fe.n_dof)
    f[fe.dofs(g_te)[:3]] = -force_n * c.normal     # trailing edge "down" (along −normal)
    arm = fe.x(g_te) - fe.x(c.act_cs)
    moment = float(np.cross(arm, -force_n * c.normal) @ c.axis)
    q = static_solve(asm.K, asm.T.T @ f)
    u = asm.T @ q
    th_main = _rotation(fe, u, *c.meas_main, c.axis)
    th_cs = _rotation(fe, u, *c.meas_cs, c.axis)
    real = th_cs - th_main
    return LoopCase(label, c.rod_stiffness, moment, np.degrees(th_main), np.degrees(th_cs), np.degrees(real),
                    moment / real)


def identify_backups(vf: VlaFe, surface: str, factor: float = 10.0) -> LoopIdentification:
    """Thesis eqs 4.8-4.9: back-up stiffnesses from the original and ×``factor`` runs."""
    a = loop_case(vf, surface, 1.0, label="original")
    b = loop_case(vf, surface, factor, label=f"{factor:g}x control surface")
    ka = a.actuator_stiffness
    d = 1.0 / a.control_loop_stiffness - 1.0 / b.control_loop_stiffness   # (1 − 1/f)/K_cs
    k_cs = (1.0 - 1.0 / factor) / d
    inv_main = 1.0 / a.control_loop_stiffness - 1.0 / ka - 1.0 / k_cs
    k_main = 1.0 / inv_main
    return LoopIdentification(surface, vf.controls[surface].rod_area_m2, a, b, k_cs, k_main,
                              a.control_loop_stiffness)
