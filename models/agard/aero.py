"""Doublet-lattice GAFs of the AGARD 445.6 wing (reusing :mod:`models.aero`).

The wind-tunnel model is a semispan wing on a wall, so the aerodynamics are
those of the full span with symmetric motion: the boxes are laid out on both
halves explicitly (PanelAero's ``xz_symmetry`` is not used, see
``models/aero/dlm.py``), the downwash of the left half is the mirror of the
right half's, and the generalized forces are those on the right half (the
structure is one half). The Ritz model gives the modal deflection and its
stream-wise slope at the box points directly (no spline is needed).
"""
from __future__ import annotations

import numpy as np

from models.aero.dlm import modal_gaf
from models.aero.panels import LiftingSurface, panel_surface

from .plate import AgardGeometry

__all__ = ["AGARD_MACH", "AGARD_K", "agard_grid", "agard_gaf_table"]

#: Mach numbers of the experiment (facts §2)
AGARD_MACH = (0.499, 0.678, 0.901, 0.954)
#: Reduced frequencies ωc/(2V) on the root chord; flutter sits near k ≈ 0.1-0.2
AGARD_K = (0.0, 0.02, 0.05, 0.08, 0.11, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.65, 0.8, 1.0, 1.3, 1.6)


def agard_grid(geometry: AgardGeometry | None = None, n_chord: int = 10, max_aspect: float = 1.0):
    """Full-span box layout of the wing (right half first, then its explicit mirror)."""
    g = geometry or AgardGeometry()
    surf = LiftingSurface("agard", (0.0, 0.0, 0.0), g.root_chord_m, g.tip_chord_m, g.semispan_m,
                          sweep_le_deg=float(np.degrees(np.arctan(g.tan_le))), mirror=True)
    return panel_surface(surf, n_chord=n_chord, max_aspect=max_aspect)


def agard_gaf_table(structure, mach=AGARD_MACH, k=AGARD_K, grid=None, progress=None) -> np.ndarray:
    """Q (n_mach, n_k, n, n) on the root chord for the modes of ``structure`` (see module doc)."""
    grid = agard_grid(structure.plate.geometry) if grid is None else grid
    right = np.array([str(s).endswith("_right") for s in grid.surface])
    lpt, jpt = grid.offset_l, grid.offset_j
    h_l, _, _ = structure.shapes(lpt[:, 0], np.abs(lpt[:, 1]))
    h_j, dh_j, _ = structure.shapes(jpt[:, 0], np.abs(jpt[:, 1]))
    h_l = h_l * right[:, None]              # forces on the right (structural) half only
    return modal_gaf(grid, h_l, h_j, dh_j, mach, k, structure.plate.geometry.root_chord_m, progress=progress)
