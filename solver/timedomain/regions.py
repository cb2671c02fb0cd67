"""Affine sub-systems x' = A_r x + f_r of a model with concentrated (bush) hinges.

A region r assigns each element −1 (below its free band), 0 (inside) or +1
(above).  Two formulations build the same systems by different routes, which
is why the project cross-checks them:

``"equivalent-stiffness"`` (methodology §4)
    FS(δ)·GK_e ξ with FS = T(δ)/(Kδ).  Outside the band, for a concentrated
    element GK_e = K r rᵀ, FS·GK_e ξ = K r (δ − edge): the stiffness K r rᵀ
    plus the force K·edge·r.  Inside, FS = 0.
``"offset-moment"`` (methodology §5, ZAERO NLFLT)
    Nominal GK_e with the constant offset moment GK_e ξ_edge outside the band,
    where ξ_edge is the minimum-norm modal displacement with δ = edge (the
    generalized form of ±Φᵀ K_hinge δ0); GK_e removed inside.

A constant preload moment M_p on the hinge adds M_p·r to the force in every
region.
"""
from __future__ import annotations

import numpy as np

from ..freeplay import freeplay_band
from ..statespace import StateSpace

__all__ = ["FORMULATIONS", "region_system", "element_forces", "check_concentrated"]

FORMULATIONS = ("equivalent-stiffness", "offset-moment")


def check_concentrated(ss: StateSpace, what: str) -> None:
    """Raise ``ValueError`` unless every element is a concentrated bush."""
    bad = [e.name for e in ss.model.elements if not e.is_concentrated]
    if bad:
        raise ValueError(
            f"{what} needs concentrated (bush) elements with gk = K·row·rowᵀ; not satisfied by {bad}. "
            "Use formulation='equivalent-stiffness' with integrator='rk' for actuators.")


def preload_force(ss: StateSpace) -> np.ndarray:
    """Generalized force [N per modal unit] of the constant preload moments."""
    f = np.zeros(ss.n_modes)
    for e in ss.model.elements:
        if e.preload_nm:
            f += e.preload_nm * e.hinge_row
    return f


def region_system(ss: StateSpace, region: tuple[int, ...], formulation: str) -> tuple[np.ndarray, np.ndarray]:
    """State matrix and constant forcing (A_r, f_r) of one region."""
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}")
    els = ss.model.elements
    if len(region) != len(els):
        raise ValueError(f"region needs one entry per element ({len(els)}), got {region}")
    a = ss.a_free.copy()
    gforce = preload_force(ss)
    for r, e in zip(region, els):
        if r == 0:
            continue
        lo, hi = freeplay_band(e.freeplay_rad, e.gap_center_rad)
        edge = hi if r > 0 else lo
        if formulation == "equivalent-stiffness":
            a += ss.element_stiffness_matrix(e.stiffness * np.outer(e.hinge_row, e.hinge_row))
            gforce = gforce + e.stiffness * edge * e.hinge_row
        else:
            a += ss.element_stiffness_matrix(e.gk)
            xi_edge = e.hinge_row * (edge / float(e.hinge_row @ e.hinge_row))
            gforce = gforce + e.gk @ xi_edge
    return a, ss.b_force @ gforce


def element_forces(ss: StateSpace, xi: np.ndarray, hinge: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Restoring generalized force Σ FS_e GK_e ξ and the ratios FS_e.

    ``xi`` (n, nt) modal displacements, ``hinge`` (n_el, nt) rotations.
    Returns (force (n, nt), ratios (n_el, nt)); general (bush and actuator).
    """
    from ..freeplay import element_stiffness_ratio

    force = np.zeros_like(xi)
    ratios = np.zeros_like(hinge)
    for i, e in enumerate(ss.model.elements):
        fs = element_stiffness_ratio(e, hinge[i])
        ratios[i] = fs
        force += (e.gk @ xi) * fs
    return force, ratios
