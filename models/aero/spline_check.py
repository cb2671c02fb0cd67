"""Spline checks: rigid-body motions reproduced exactly on the boxes.

Heave (T3), pitch (R2), roll (R1) and yaw (R3) of the whole aircraft about
a reference point are imposed on the beam grids (u = t + θ × (p − p0),
rotations θ on every grid); the spline's normal displacements and slopes on
the boxes are compared with the exact rigid-body values (u·N and
(θ × x̂)·N).  Error = max |spline − exact| / max |exact| per motion.
"""
from __future__ import annotations

import numpy as np

from .spline import box_modes
from .vla_panels import vla_aero_grid
from .vla_spline import synthetic_beam_lines, vla_regions

__all__ = ["rigid_modes6", "rigid_body_check"]

MOTIONS = ("heave", "pitch", "roll", "yaw")


def rigid_modes6(xyz: np.ndarray, p0=(2.5, 0.0, 0.0)) -> np.ndarray:
    """(n, 6, 4) grid motions of unit heave [m] and unit pitch, roll, yaw [rad] about ``p0``."""
    r = np.asarray(xyz, float) - np.asarray(p0, float)
    out = np.zeros((r.shape[0], 6, 4))
    out[:, 2, 0] = 1.0
    for j, axis in ((1, 1), (2, 0), (3, 2)):
        th = np.zeros(3)
        th[axis] = 1.0
        out[:, :3, j] = np.cross(th, r)
        out[:, 3 + axis, j] = 1.0
    return out


def rigid_body_check(grid=None, beams=None, p0=(2.5, 0.0, 0.0)) -> dict:
    """Errors of the spline on rigid-body motions (VLA layout, synthetic beams by default)."""
    grid = vla_aero_grid() if grid is None else grid
    beams = synthetic_beam_lines() if beams is None else beams
    n_nodes = max(int(i.max()) for i, _ in beams.values()) + 1
    xyz = np.zeros((n_nodes, 3))
    for idx, pts in beams.values():
        xyz[idx] = pts
    modes6 = rigid_modes6(xyz, p0)
    bm = box_modes(grid, vla_regions(grid, beams), modes6)
    n = grid.normal
    exact = {}
    errs = {}
    for j, name in enumerate(MOTIONS):
        def disp(p):
            return np.einsum("ni,ni->n", n, rigid_modes6(p, p0)[:, :3, j])
        th = rigid_modes6(np.zeros((1, 3)), p0)[0, 3:, j]
        slope = n @ np.cross(th, [1.0, 0.0, 0.0])
        ref = np.column_stack([disp(grid.offset_l), disp(grid.offset_j), slope])
        got = np.column_stack([bm.h_l[:, j], bm.h_j[:, j], bm.dhdx_j[:, j]])
        scale = max(np.abs(ref[:, :2]).max(), 1e-12)
        errs[name] = float(np.abs(got - ref).max() / scale)
        exact[name] = float(scale)
    return {"errors": errs, "max_error": max(errs.values()), "n_boxes": grid.n, "reference_point_m": list(p0)}
