"""GAF tables of the VLA: structure (models.vla) → spline → DLM, cached.

:func:`vla_gaf_table` needs ``VlaStructure.beam_lines`` for every spline
region of :mod:`models.aero.vla_spline` (main surfaces, ``fuselage`` and the
control-surface hinge lines ``aileron_<side>``, ``flap_<side>``,
``elevator``, ``rudder``); it raises ``KeyError`` naming the missing lines.
Reference chord: the wing root chord (the thesis's c in k = ωc/2V).
"""
from __future__ import annotations

import numpy as np

from .gaf import DEFAULT_K, DEFAULT_MACH, generalized_gafs
from .vla_panels import vla_aero_grid
from .vla_spline import vla_regions

__all__ = ["structure_beams", "vla_gaf_table"]


def structure_beams(structure, grid) -> dict:
    """name → (row index into ``grid_modes(all ids)``, xyz) for the regions the box model needs."""
    needed = {str(c) for c in grid.control if c} | {str(s) for s in grid.surface if s != "bridge"} | {"fuselage"}
    missing = sorted(needed - set(structure.beam_lines))
    if missing:
        raise KeyError(f"VlaStructure.beam_lines lacks {missing} (needed by the spline regions)")
    ids = np.asarray(structure.grid_ids)
    pos = {int(g): i for i, g in enumerate(ids)}
    out = {}
    for name in needed:
        rows = np.array([pos[int(g)] for g in structure.beam_lines[name]])
        out[name] = (rows, np.asarray(structure.grid_xyz)[rows])
    return out


def vla_gaf_table(structure, mach=DEFAULT_MACH, k=DEFAULT_K, cache: bool = True):
    """:class:`solver.model.GafTable` of the structure's ``n_modes`` basis."""
    grid = vla_aero_grid()
    beams = structure_beams(structure, grid)
    modes6 = structure.grid_modes(list(structure.grid_ids))
    regions = vla_regions(grid, beams)
    ref_c = float(structure.planforms["wing_right"].root_chord_m)
    return generalized_gafs(grid, regions, modes6, ref_c, mach=mach, k=k, cache=cache)
