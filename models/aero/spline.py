"""Thin-plate (infinite-plate) spline from beam grids to doublet-lattice boxes.

Per region (a lifting-surface half, a control surface, the bridge) the
displacement **normal to the region's plane**, h(x, s), is interpolated
with scipy's ``RBFInterpolator(kernel="thin_plate_spline", degree=1)`` —
the Harder–Desmarais infinite-plate spline (r² ln r with a linear
polynomial; Nastran's SPLINE1 spans the same functions).  (x, s) are
in-plane coordinates: x stream-wise, s = N × x̂ spanwise.

Beam grids carry rotations, the spline does not: each beam node gets rigid
arms fore and aft (at ±½ and ±1 × ``arm_m`` along x; choose ``arm_m`` so that
they reach the leading and trailing edges, else the trailing-edge boxes are
extrapolated and twist slopes there lose ~30 %) whose normal displacement is
(u + θ × r)·N, so that beam twist and bending slope are carried (the beam
line alone would also be collinear, which a 2-D spline cannot take).
Control-surface boxes use the control surface's own beam (on the hinge
line), so the hinge kink is kept.

Rigid-body motions are linear in (x, s) on a plane and the linear polynomial
reproduces them exactly (:func:`models.aero.spline_check.rigid_body_check`).

For each box the spline gives h at the 1/4-chord (force) point, h at the
3/4-chord (downwash) point and ∂h/∂x there (central difference of the
spline, step ``1e-4`` of the box chord), i.e. the inputs of
:func:`models.aero.dlm.modal_gaf`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import RBFInterpolator

from .panels import AeroGrid

__all__ = ["SplineRegion", "BoxModes", "spline_region", "box_modes"]


@dataclass
class SplineRegion:
    """Boxes ``box_mask`` of a grid take their motion from beam ``node_xyz`` (n, 3)."""

    name: str
    box_mask: np.ndarray
    node_xyz: np.ndarray
    node_index: np.ndarray          # rows into the (n_grids, 6, n_modes) structural mode array
    arm_m: float
    normal: np.ndarray              # unit normal of the region's plane
    lateral_arms: bool = False      # also arms along s (for a bridge on a fuselage beam)


@dataclass
class BoxModes:
    """Spline output: (n_boxes, n_modes) arrays for :func:`models.aero.dlm.modal_gaf`."""

    h_l: np.ndarray
    h_j: np.ndarray
    dhdx_j: np.ndarray


def spline_region(name, box_mask, node_xyz, node_index, arm_m, normal, lateral_arms=False) -> SplineRegion:
    n = np.asarray(normal, float)
    return SplineRegion(name, np.asarray(box_mask, bool), np.asarray(node_xyz, float), np.asarray(node_index),
                        float(arm_m), n / np.linalg.norm(n), lateral_arms)


def _frame(normal):
    x = np.array([1.0, 0.0, 0.0])
    x = x - normal * (normal @ x)
    x /= np.linalg.norm(x)
    s = np.cross(normal, x)
    return x, s


def _source(region: SplineRegion, modes6: np.ndarray):
    """Spline source points (in-plane 2-D) and their normal displacements (n_pts, n_modes)."""
    nrm = region.normal
    xh, sh = _frame(nrm)
    u = modes6[region.node_index, :3, :]          # (nn, 3, nm)
    th = modes6[region.node_index, 3:, :]
    arms = [np.zeros(3)] + [f * region.arm_m * xh for f in (-1.0, -0.5, 0.5, 1.0)]
    if region.lateral_arms:
        arms += [f * region.arm_m * sh for f in (-1.0, -0.5, 0.5, 1.0)]
    pts, vals = [], []
    for r in arms:
        p = region.node_xyz + r
        disp = u + np.cross(th, r[None, :, None], axisa=1, axisb=1, axisc=1)
        pts.append(np.column_stack([p @ xh, p @ sh]))
        vals.append(np.einsum("i,nim->nm", nrm, disp))
    pts, vals = np.vstack(pts), np.vstack(vals)
    # coincident points (an arm landing on a neighbour's arm) make the spline singular: merge them (mean)
    tol = 1e-9 * max(np.ptp(pts, axis=0).max(), 1.0)
    key = np.round(pts / tol).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    merged = np.zeros((first.size, vals.shape[1]))
    np.add.at(merged, inv, vals)
    merged /= np.bincount(inv, minlength=first.size)[:, None]
    return pts[first], merged, xh, sh


def box_modes(grid: AeroGrid, regions, modes6: np.ndarray) -> BoxModes:
    """Normal modal displacements and slopes on every box.

    Parameters
    ----------
    grid : AeroGrid
    regions : list of SplineRegion
        Every box must belong to exactly one region.
    modes6 : (n_grids, 6, n_modes)
        Grid displacements T1 T2 T3 R1 R2 R3 (body axes) of the modes [m, rad].

    Returns
    -------
    BoxModes
        h along each box's own normal N (sign: a region normal opposite to
        the box normal flips the value).
    """
    nm = modes6.shape[2]
    owner = np.zeros(grid.n, int)
    for r in regions:
        owner += r.box_mask.astype(int)
    if np.any(owner != 1):
        bad = np.where(owner != 1)[0][:5]
        raise ValueError(f"every box must belong to exactly one spline region; boxes {bad.tolist()} do not")
    h_l = np.zeros((grid.n, nm))
    h_j = np.zeros((grid.n, nm))
    d_j = np.zeros((grid.n, nm))
    pl, pj, bn, ch = grid.offset_l, grid.offset_j, grid.normal, grid.chord
    for r in regions:
        src, vals, xh, sh = _source(r, modes6)
        scale = np.ptp(src, axis=0).max()
        rbf = RBFInterpolator(src / scale, vals, kernel="thin_plate_spline", degree=1)
        m = r.box_mask
        sign = np.sign(bn[m] @ r.normal)[:, None]
        to2d = lambda p: np.column_stack([p @ xh, p @ sh]) / scale
        h_l[m] = sign * rbf(to2d(pl[m]))
        h_j[m] = sign * rbf(to2d(pj[m]))
        eps = 1e-4 * ch[m][:, None]
        dx = np.array([1.0, 0.0, 0.0])
        d_j[m] = sign * (rbf(to2d(pj[m] + eps * dx)) - rbf(to2d(pj[m] - eps * dx))) / (2 * eps)
    return BoxModes(h_l, h_j, d_j)
