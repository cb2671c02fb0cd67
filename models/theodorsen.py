"""Incompressible Theodorsen aerodynamics of a typical section with a trailing-edge flap.

T. Theodorsen, "General theory of aerodynamic instability and the mechanism of
flutter", NACA Report 496 (1935).  Coordinates (Theodorsen's): plunge h
positive *down* [m], pitch α positive nose up [rad] about the elastic axis at
x = a·b, flap β positive trailing edge down [rad] relative to the airfoil,
hinge at x = c·b; b is the semi-chord [m].  Generalized forces: P the
downward force per span [N/m], M_α the moment about the elastic axis and M_β
the hinge moment per span [N].

The forces are written as

    F/q = −2 [M_nc s̄² + b B_nc s̄ + b² K_nc] ξ + C(s̄) (X + Y s̄) ξ,   q = ½ρV²

with s̄ = s b / V (so on s = iω, s̄ = ik with k = ωb/V = ωc/(2V), the
Nastran/ZAERO reduced frequency on the chord c = 2b) and C Theodorsen's
function.  :func:`theodorsen_gaf` evaluates it with the exact C(k) (Hankel
functions); :func:`jones_roger_coefficients` gives the *exact* Roger form of
the same forces with R.T. Jones's two-lag approximation of C, the state-space
form of Edwards, Ashley & Breakwell (AIAA J. 17, 1979) that Conner et al.
used.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import hankel2

__all__ = [
    "t_functions",
    "theodorsen_function",
    "SectionAeroMatrices",
    "section_aero_matrices",
    "theodorsen_gaf",
    "JONES_COEFFS",
    "JONES_ROOTS",
    "jones_roger_coefficients",
]

#: R.T. Jones's approximation of the Wagner function: φ(s) = 1 − Σ A_n e^(−β_n s)
JONES_COEFFS = (0.165, 0.335)
JONES_ROOTS = (0.0455, 0.3)


def t_functions(c: float, a: float) -> dict[int, float]:
    """Theodorsen's T1 … T14 for hinge at c·b and elastic axis at a·b (NACA 496)."""
    if not -1.0 < c < 1.0:
        raise ValueError(f"hinge position c must be in (-1, 1) semichords, got {c}")
    s = np.sqrt(1.0 - c * c)
    ac = np.arccos(c)
    t = {}
    t[1] = -s * (2.0 + c * c) / 3.0 + c * ac
    t[2] = c * (1.0 - c * c) - s * (1.0 + c * c) * ac + c * ac * ac
    t[3] = -(1.0 / 8.0 + c * c) * ac * ac + 0.25 * c * s * ac * (7.0 + 2.0 * c * c) - (1.0 / 8.0) * (1.0 - c * c) * (5.0 * c * c + 4.0)
    t[4] = -ac + c * s
    t[5] = -(1.0 - c * c) - ac * ac + 2.0 * c * s * ac
    t[6] = t[2]
    t[7] = -(1.0 / 8.0 + c * c) * ac + (1.0 / 8.0) * c * s * (7.0 + 2.0 * c * c)
    t[8] = -s * (2.0 * c * c + 1.0) / 3.0 + c * ac
    t[9] = 0.5 * (s**3 / 3.0 + a * t[4])
    t[10] = s + ac
    t[11] = ac * (1.0 - 2.0 * c) + s * (2.0 - c)
    t[12] = s * (2.0 + c) - ac * (2.0 * c + 1.0)
    t[13] = 0.5 * (-t[7] - (c - a) * t[1])
    t[14] = 1.0 / 16.0 + 0.5 * a * c
    return t


def theodorsen_function(k) -> np.ndarray:
    """C(k) = H1⁽²⁾(k) / (H1⁽²⁾(k) + i H0⁽²⁾(k)); C(0) = 1."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    out = np.ones(k.shape, dtype=complex)
    pos = k > 0
    h1 = hankel2(1, k[pos])
    h0 = hankel2(0, k[pos])
    out[pos] = h1 / (h1 + 1j * h0)
    return out


@dataclass(frozen=True)
class SectionAeroMatrices:
    """Matrices of F/q = −2[M_nc s̄² + b B_nc s̄ + b² K_nc]ξ + C(s̄)(X + Y s̄)ξ."""

    m_nc: np.ndarray
    b_nc: np.ndarray
    k_nc: np.ndarray
    x_circ: np.ndarray
    y_circ: np.ndarray
    semichord_m: float


def section_aero_matrices(semichord_m: float, a: float, c: float) -> SectionAeroMatrices:
    """Theodorsen's forces on (h, α, β) as matrices (see module docstring)."""
    b = float(semichord_m)
    if not b > 0:
        raise ValueError(f"semichord_m must be > 0, got {b}")
    t = t_functions(c, a)
    pi = np.pi
    m_nc = np.array([
        [pi, -pi * b * a, -t[1] * b],
        [-a * pi * b, pi * b * b * (1.0 / 8.0 + a * a), -(t[7] + (c - a) * t[1]) * b * b],
        [-t[1] * b, 2.0 * t[13] * b * b, -t[3] * b * b / pi],
    ])
    b_nc = np.array([
        [0.0, pi, -t[4]],
        [0.0, pi * (0.5 - a) * b, (t[1] - t[8] - (c - a) * t[4] + 0.5 * t[11]) * b],
        [0.0, (-2.0 * t[9] - t[1] + t[4] * (a - 0.5)) * b, -t[4] * t[11] * b / (2.0 * pi)],
    ])
    k_nc = np.array([
        [0.0, 0.0, 0.0],
        [0.0, 0.0, t[4] + t[10]],
        [0.0, 0.0, (t[5] - t[4] * t[10]) / pi],
    ])
    # Circulatory: F_c = ρ V b C R (S1 ḣ-rates + V S2 ξ)
    r = np.array([-2.0 * pi, 2.0 * pi * b * (a + 0.5), -b * t[12]])
    s1 = np.array([1.0, b * (0.5 - a), b * t[11] / (2.0 * pi)])
    s2 = np.array([0.0, 1.0, t[10] / pi])
    x_circ = 2.0 * np.outer(r, b * s2)
    y_circ = 2.0 * np.outer(r, s1)
    return SectionAeroMatrices(m_nc=m_nc, b_nc=b_nc, k_nc=k_nc, x_circ=x_circ, y_circ=y_circ, semichord_m=b)


def theodorsen_gaf(k, semichord_m: float, a: float, c: float) -> np.ndarray:
    """GAF table Q(ik), shape (nk, 3, 3), with the exact Theodorsen function."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    if k.size == 0:
        raise ValueError("k: the reduced-frequency table is empty")
    if np.any(k < 0) or not np.all(np.isfinite(k)):
        raise ValueError("k: reduced frequencies must be finite and >= 0")
    m = section_aero_matrices(semichord_m, a, c)
    b = m.semichord_m
    s = 1j * k[:, None, None]
    ck = theodorsen_function(k)[:, None, None]
    return -2.0 * (m.m_nc * s * s + b * m.b_nc * s + b * b * m.k_nc) + ck * (m.x_circ + m.y_circ * s)


def jones_roger_coefficients(semichord_m: float, a: float, c: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact Roger coefficients of the Theodorsen forces with Jones's C(s̄).

    C(s̄) = 1 − Σ A_n s̄/(s̄ + β_n) turns C (X + Y s̄) into
    X + (1 − ΣA_n) Y s̄ − Σ A_n (X − β_n Y) s̄/(s̄ + β_n).

    Returns
    -------
    lag_roots : ndarray (2,)
    coeffs : ndarray (5, 3, 3)   A0, A1, A2, A3, A4 on s̄ = s b / V
    """
    m = section_aero_matrices(semichord_m, a, c)
    b = m.semichord_m
    an = np.asarray(JONES_COEFFS)
    bn = np.asarray(JONES_ROOTS)
    a0 = -2.0 * b * b * m.k_nc + m.x_circ
    a1 = -2.0 * b * m.b_nc + (1.0 - an.sum()) * m.y_circ
    a2 = -2.0 * m.m_nc
    lags = [-an[i] * (m.x_circ - bn[i] * m.y_circ) for i in range(2)]
    return bn.copy(), np.array([a0, a1, a2] + lags)
