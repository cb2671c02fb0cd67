"""Doublet-lattice box model of the representative VLA (thesis Figs 4.33-4.34 analogue).

Surfaces (geometry from :class:`models.vla.geometry.VlaParameters`, the
structure developer's planforms, right halves mirrored explicitly):

* wing, both halves, with flap and aileron boxes (hinge lines on box edges);
* a **bridge** of boxes across the fuselage between the wing roots, at the
  wing-root chord and height (thesis Fig. 4.34: avoids the strong root vortex
  of a wing that stops at the fuselage side);
* horizontal tail, both halves, with elevator boxes;
* vertical tail with rudder boxes (N points −y).

Box size (thesis eq. 4.23): Δx < 0.08·V_min/f_max with V_min the lowest
envelope speed (:data:`models.aero.envelope.V_MIN_M_S`) and f_max the highest
elastic frequency kept (:data:`models.vla.geometry.CUTOFF_HZ`); boxes are
near-square (width ≈ box chord, aspect ratio < 3), ≥ 4 boxes per chord.
"""
from __future__ import annotations

import numpy as np

from .panels import AeroGrid, ControlSurface, LiftingSurface, concat_grids, max_box_chord, panel_surface

__all__ = ["vla_surfaces", "vla_aero_grid", "box_rule"]


def box_rule(params=None) -> dict:
    """The numbers of thesis eq. 4.23 for the VLA: V_min, f_max, Δx_max."""
    from models.vla.geometry import CUTOFF_HZ
    from .envelope import V_MIN_M_S
    return {"v_min_m_s": V_MIN_M_S, "f_max_hz": CUTOFF_HZ, "dx_max_m": max_box_chord(V_MIN_M_S, CUTOFF_HZ)}


def _surface(pf, mirror: bool) -> LiftingSurface:
    cs = tuple(ControlSurface(c.name.replace("_right", ""), c.hinge_fraction, c.eta_start, c.eta_end)
               for c in pf.controls)
    return LiftingSurface(pf.name.replace("_right", ""), tuple(pf.root_le_m), pf.root_chord_m, pf.tip_chord_m,
                          pf.span_m, pf.sweep_le_deg, pf.dihedral_deg, cs, mirror)


def vla_surfaces(params=None) -> dict:
    """LiftingSurface of each VLA surface (right halves with ``mirror``; the bridge; the fin)."""
    from models.vla.geometry import VlaParameters
    p = VlaParameters() if params is None else params
    wing = p.wing_planform
    ctr = []
    for name, spec in p.controls.items():
        if spec.parent == "wing":
            ctr.append(ControlSurface(name, spec.hinge_fraction, spec.eta_start, spec.eta_end))
    wing_s = LiftingSurface("wing", tuple(wing.root_le_m), wing.root_chord_m, wing.tip_chord_m, wing.span_m,
                            wing.sweep_le_deg, wing.dihedral_deg, tuple(ctr), True)
    x0, y0, z0 = wing.root_le_m
    bridge = LiftingSurface("bridge", (x0, -y0, z0), wing.root_chord_m, wing.root_chord_m, 2 * y0, 0.0, 0.0, (),
                            False)
    ht = p.htail_planform
    el = p.controls["elevator"]
    ht_s = LiftingSurface("htail", tuple(ht.root_le_m), ht.root_chord_m, ht.tip_chord_m, ht.span_m,
                          ht.sweep_le_deg, ht.dihedral_deg,
                          (ControlSurface("elevator", el.hinge_fraction, el.eta_start, el.eta_end),), True)
    vt = p.vtail_planform
    ru = p.controls["rudder"]
    vt_s = LiftingSurface("vtail", tuple(vt.root_le_m), vt.root_chord_m, vt.tip_chord_m, vt.span_m,
                          vt.sweep_le_deg, vt.dihedral_deg,
                          (ControlSurface("rudder", ru.hinge_fraction, ru.eta_start, ru.eta_end),), False)
    return {"wing": wing_s, "bridge": bridge, "htail": ht_s, "vtail": vt_s}


def vla_aero_grid(params=None, dx_max_m: float | None = None, n_chord_min: int = 4) -> AeroGrid:
    """All boxes of the VLA (wing right/left, bridge, htail right/left, fin)."""
    dx = box_rule(params)["dx_max_m"] if dx_max_m is None else dx_max_m
    s = vla_surfaces(params)
    grids = [panel_surface(s["wing"], n_chord=n_chord_min, dx_max_m=dx),
             panel_surface(s["bridge"], n_chord=n_chord_min, dx_max_m=dx),
             panel_surface(s["htail"], n_chord=n_chord_min, dx_max_m=dx),
             panel_surface(s["vtail"], n_chord=n_chord_min, dx_max_m=dx)]
    # the elevator is one surface over both halves
    g = concat_grids(grids)
    g.control = np.array(["elevator" if str(c).startswith("elevator") else c for c in g.control], dtype=object)
    return g
