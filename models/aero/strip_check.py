"""The DLM chain checked against Theodorsen: a very high aspect-ratio wing, root strip only.

ZAERO's way of modelling the 3-DOF typical section: a rectangular wing of
100 m span and chord 0.254 m (b = 0.127 m) with a trailing-edge flap from
75 % chord (hinge c = 0.5), at Mach ≈ 0 (0 here).  The whole span moves in
the section's three modes (Theodorsen's coordinates, body axes x aft, z up):

* plunge h positive **down**:      z = −h
* pitch α nose up about x_ea:      z = −(x − x_ea) α,  x_ea = (1 + a) b
* flap β trailing edge down:       z = −(x − x_h) β  for x > x_h, x_h = (1 + c) b

and the generalized forces are taken on the mid-span strip only (the force
mode shapes h_l are zero elsewhere), divided by the strip's width: forces
per unit span, to be compared with :func:`models.theodorsen.theodorsen_gaf`.
Both halves are modelled explicitly (the mid-span strip is split at y = 0
into two boxes); strip widths grow geometrically outboard.
"""
from __future__ import annotations

import numpy as np

from ..theodorsen import theodorsen_gaf
from .dlm import modal_gaf
from .panels import ControlSurface, LiftingSurface, panel_surface

__all__ = ["strip_wing", "section_modes", "dlm_strip_gaf", "theodorsen_strip_check"]

SEMICHORD = 0.127
A_EA = -0.5
C_HINGE = 0.5


def strip_wing(n_chord: int = 16, centre_width_m: float = 0.06, growth: float = 1.35, span_m: float = 100.0):
    """Box layout of the 100 m wing (right half then explicit left half)."""
    half = 0.5 * span_m
    y = [0.0, 0.5 * centre_width_m]
    w = centre_width_m
    while y[-1] < half:
        w *= growth
        y.append(min(half, y[-1] + w))
    surf = LiftingSurface("strip_wing", (0.0, 0.0, 0.0), 2 * SEMICHORD, 2 * SEMICHORD, half,
                          control_surfaces=(ControlSurface("flap", 0.5 * (1 + C_HINGE)),), mirror=True)
    return panel_surface(surf, n_chord=n_chord, span_stations=np.array(y) / half)


def section_modes(points: np.ndarray, is_flap: np.ndarray):
    """(z, ∂z/∂x) of the h, α, β modes at ``points`` (n, 3): two (n, 3) arrays."""
    x = points[:, 0]
    x_ea = (1 + A_EA) * SEMICHORD
    x_h = (1 + C_HINGE) * SEMICHORD
    flap = np.asarray(is_flap, bool)
    z = np.stack([-np.ones_like(x), -(x - x_ea), np.where(flap, -(x - x_h), 0.0)], axis=1)
    dz = np.stack([np.zeros_like(x), -np.ones_like(x), np.where(flap, -1.0, 0.0)], axis=1)
    return z, dz


def dlm_strip_gaf(k, mach: float = 0.0, **layout) -> np.ndarray:
    """DLM GAFs per unit span on the mid-span strip, (nk, 3, 3), Theodorsen's coordinates."""
    g = strip_wing(**layout)
    flap = g.control != ""
    z_l, _ = section_modes(g.offset_l, flap)
    z_j, dz_j = section_modes(g.offset_j, flap)
    mid = g.strip == 0
    width = g.width[mid & (g.chord_index == 0)].sum()
    q = modal_gaf(g, z_l * mid[:, None], z_j, dz_j, [mach], k, 2 * SEMICHORD)[0]
    return q / width


def theodorsen_strip_check(k, **layout) -> dict:
    """DLM vs Theodorsen per k: ``error`` = max_ij |Q_DLM − Q_Th| / max_ij |Q_Th| (and per-element errors)."""
    k = np.atleast_1d(np.asarray(k, float))
    q = dlm_strip_gaf(k, **layout)
    th = theodorsen_gaf(k, SEMICHORD, A_EA, C_HINGE)
    scale = np.abs(th).max(axis=(1, 2))
    err = np.abs(q - th).max(axis=(1, 2)) / scale
    col = np.abs(q - th).max(axis=1) / scale[:, None]          # per mode column (h, α, β)
    return {"k": k, "dlm": q, "theodorsen": th, "error": err, "column_error": col}
