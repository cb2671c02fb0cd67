"""Element matrices in global coordinates (SI units).

DOF order of a grid: T1 T2 T3 (translations [m]) then R1 R2 R3 (small
rotations [rad]) in the global frame.  Two-grid elements use
``[grid a (6), grid b (6)]``.
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "frame_from_axis", "beam_stiffness_parts", "beam_mass", "rod_stiffness", "spring6_stiffness",
    "rotational_spring", "conm2_mass", "skew",
]


def _positive(name: str, value: float, allow_zero: bool = False) -> float:
    v = float(value)
    if not np.isfinite(v) or (v < 0 if allow_zero else v <= 0):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else '> 0'} and finite, got {value}")
    return v


def skew(d) -> np.ndarray:
    """Cross-product matrix: ``skew(d) @ w == np.cross(d, w)``."""
    d = np.asarray(d, float)
    return np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])


def frame_from_axis(axis, orientation=None) -> np.ndarray:
    """Orthonormal frame (rows = local x, y, z in global axes).

    Local x is along ``axis``; local y lies in the plane of ``axis`` and
    ``orientation`` (default: global z, or global y if ``axis`` is nearly
    along z), perpendicular to x.

    Raises
    ------
    ValueError
        If ``axis`` has zero length or is parallel to ``orientation``.
    """
    x = np.asarray(axis, float)
    n = np.linalg.norm(x)
    if not np.isfinite(n) or n <= 1e-12:
        raise ValueError(f"axis must have non-zero length, got {axis}")
    x = x / n
    if orientation is None:
        orientation = (0.0, 0.0, 1.0) if abs(x[2]) < 0.9 else (0.0, 1.0, 0.0)
    v = np.asarray(orientation, float)
    y = v - (v @ x) * x
    ny = np.linalg.norm(y)
    if ny <= 1e-9 * max(np.linalg.norm(v), 1e-300):
        raise ValueError(f"orientation {orientation} is parallel to the axis {axis}")
    y = y / ny
    z = np.cross(x, y)
    return np.vstack([x, y, z])


def _transform(frame: np.ndarray, n_blocks: int) -> np.ndarray:
    t = np.zeros((3 * n_blocks, 3 * n_blocks))
    for i in range(n_blocks):
        t[3 * i:3 * i + 3, 3 * i:3 * i + 3] = frame
    return t


def beam_stiffness_parts(xa, xb, E: float, G: float, A: float, Iy: float, Iz: float, J: float,
                         orientation=None) -> dict[str, np.ndarray]:
    """12×12 Euler-Bernoulli beam stiffness [N/m, N, N·m] split into parts.

    Parameters
    ----------
    xa, xb : array_like, shape (3,)
        End grids [m].
    E, G : float
        Young's and shear moduli [Pa].
    A : float
        Area [m²].
    Iy, Iz : float
        Second moments of area [m⁴] about the local y and z axes (Iz resists
        bending in the local xy plane, Iy in the xz plane).
    J : float
        Torsion constant [m⁴].
    orientation : array_like, optional
        A vector in the local xy plane (see :func:`frame_from_axis`).

    Returns
    -------
    dict
        ``"axial", "torsion", "bend_y", "bend_z"`` → (12, 12) global matrices;
        their sum is the element stiffness.
    """
    for nm, v in (("E", E), ("G", G), ("A", A), ("Iy", Iy), ("Iz", Iz), ("J", J)):
        _positive(f"beam {nm}", v)
    xa, xb = np.asarray(xa, float), np.asarray(xb, float)
    L = float(np.linalg.norm(xb - xa))
    if L <= 1e-9:
        raise ValueError(f"beam length must be > 0, got end points {xa.tolist()} and {xb.tolist()}")
    frame = frame_from_axis(xb - xa, orientation)
    T = _transform(frame, 4)
    parts = {k: np.zeros((12, 12)) for k in ("axial", "torsion", "bend_y", "bend_z")}
    ka = E * A / L
    parts["axial"][np.ix_([0, 6], [0, 6])] = ka * np.array([[1, -1], [-1, 1]])
    kt = G * J / L
    parts["torsion"][np.ix_([3, 9], [3, 9])] = kt * np.array([[1, -1], [-1, 1]])
    # bending in the local xy plane (v, θz), stiffness EIz
    a = E * Iz / L ** 3
    kz = a * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                       [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
    parts["bend_z"][np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] = kz
    # bending in the local xz plane (w, θy), stiffness EIy; θy = −dw/dx
    b = E * Iy / L ** 3
    ky = b * np.array([[12, -6 * L, -12, -6 * L], [-6 * L, 4 * L * L, 6 * L, 2 * L * L],
                       [-12, 6 * L, 12, 6 * L], [-6 * L, 2 * L * L, 6 * L, 4 * L * L]])
    parts["bend_y"][np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] = ky
    return {k: T.T @ v @ T for k, v in parts.items()}


def beam_mass(xa, xb, rho: float, A: float, Ip: float, orientation=None) -> np.ndarray:
    """12×12 consistent mass matrix of a uniform beam [kg, kg·m, kg·m²].

    ``rho`` density [kg/m³], ``A`` area [m²], ``Ip`` polar second moment of
    area [m⁴] (torsional inertia ρ·Ip per length); rotary inertia of the
    bending rotations is neglected (Euler-Bernoulli).
    """
    _positive("beam rho", rho, allow_zero=True)
    xa, xb = np.asarray(xa, float), np.asarray(xb, float)
    L = float(np.linalg.norm(xb - xa))
    if L <= 1e-9:
        raise ValueError("beam length must be > 0")
    frame = frame_from_axis(xb - xa, orientation)
    m = rho * A * L
    me = np.zeros((12, 12))
    me[np.ix_([0, 6], [0, 6])] = m / 6 * np.array([[2, 1], [1, 2]])
    me[np.ix_([3, 9], [3, 9])] = rho * Ip * L / 6 * np.array([[2, 1], [1, 2]])
    c = m / 420
    mz = c * np.array([[156, 22 * L, 54, -13 * L], [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                       [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])
    me[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] = mz
    my = c * np.array([[156, -22 * L, 54, 13 * L], [-22 * L, 4 * L * L, -13 * L, -3 * L * L],
                       [54, -13 * L, 156, 22 * L], [13 * L, -3 * L * L, 22 * L, 4 * L * L]])
    me[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] = my
    T = _transform(frame, 4)
    return T.T @ me @ T


def rod_stiffness(xa, xb, E: float, A: float) -> tuple[np.ndarray, float]:
    """12×12 stiffness of an axial rod (CROD) and its axial stiffness EA/L [N/m].

    Only the translations of the two grids are coupled.
    """
    _positive("rod E", E)
    _positive("rod area", A)
    d = np.asarray(xb, float) - np.asarray(xa, float)
    L = float(np.linalg.norm(d))
    if L <= 1e-9:
        raise ValueError("rod length must be > 0")
    a = d / L
    k = E * A / L
    aa = k * np.outer(a, a)
    K = np.zeros((12, 12))
    K[0:3, 0:3] = aa
    K[6:9, 6:9] = aa
    K[0:3, 6:9] = -aa
    K[6:9, 0:3] = -aa
    return K, k


def spring6_stiffness(k_local, frame=None) -> np.ndarray:
    """12×12 stiffness of a 6-DOF spring between two (coincident) grids.

    ``k_local`` : 6 values [N/m ×3, N·m/rad ×3] along the rows of ``frame``
    (default: global axes).  Offsets between the grids are ignored (CBUSH
    with coincident grids).
    """
    k = np.asarray(k_local, float)
    if k.shape != (6,) or np.any(~np.isfinite(k)) or np.any(k < 0):
        raise ValueError(f"spring stiffness must be 6 finite values >= 0, got {k_local}")
    R = np.eye(3) if frame is None else np.asarray(frame, float)
    S = np.zeros((6, 6))
    S[:3, :3] = R.T @ np.diag(k[:3]) @ R
    S[3:, 3:] = R.T @ np.diag(k[3:]) @ R
    return np.block([[S, -S], [-S, S]])


def rotational_spring(axis, k: float) -> np.ndarray:
    """12×12 stiffness k·e eᵀ on the rotation difference about ``axis`` [N·m/rad]."""
    _positive("rotational spring stiffness", k, allow_zero=True)
    e = np.asarray(axis, float)
    n = np.linalg.norm(e)
    if n <= 1e-12:
        raise ValueError("rotational spring axis must have non-zero length")
    e = e / n
    K = np.zeros((12, 12))
    ee = k * np.outer(e, e)
    K[3:6, 3:6] = ee
    K[9:12, 9:12] = ee
    K[3:6, 9:12] = -ee
    K[9:12, 3:6] = -ee
    return K


def conm2_mass(m: float, offset=(0.0, 0.0, 0.0), inertia=None) -> np.ndarray:
    """6×6 mass matrix at a grid of a mass ``m`` [kg] whose centre of gravity is
    at ``grid + offset`` [m], with inertia tensor ``inertia`` [kg·m²] (3×3, or
    3 principal values along the global axes) about that centre of gravity."""
    _positive("mass", m, allow_zero=True)
    I = np.zeros((3, 3)) if inertia is None else np.asarray(inertia, float)
    if I.shape == (3,):
        I = np.diag(I)
    if I.shape != (3, 3) or np.any(~np.isfinite(I)) or np.any(np.linalg.eigvalsh(0.5 * (I + I.T)) < -1e-12):
        raise ValueError(f"inertia must be a positive semi-definite 3x3 tensor [kg m^2], got {inertia}")
    S = skew(offset)
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * S
    M[3:, :3] = m * S
    M[3:, 3:] = I - m * S @ S
    return M
