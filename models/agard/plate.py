"""Rayleigh–Ritz model of the AGARD 445.6 weakened model 3 wing (Yates, AGARD-R-765, 1987).

A plate of varying thickness (NACA 65A004 section, 4 % of the local chord) on
the swept trapezoid, orthotropic with the 1-axis along the quarter-chord sweep
(facts §2).  Default theory: Reissner–Mindlin (first-order shear deformation,
shear factor 5/6, rotary inertia), because the wing is a solid laminated-wood
plate whose transverse shear moduli are of the order of its in-plane shear
modulus, not infinite; the transverse moduli are not published, so the
material is taken transversely isotropic about the grain (1-) axis: G13 = G12,
G23 = E2 / (2 (1 + ν12)).  ``theory="kirchhoff"`` gives the classical plate
(rigid in transverse shear), kept for comparison (``docs/agard.md``).

Why Rayleigh–Ritz and not a finite-element plate: the planform is a single trapezoid, the section thickness varies
smoothly, and a polynomial basis in sheared coordinates gives the first four
modes to well under 1 % with ~100 unknowns, and the mode shapes (and their
slopes, for the doublet-lattice downwash) analytically at any point.

Coordinates (SI): x aft (streamwise), y spanwise (root at y = 0), z up;
w(x, y) is the upward displacement.  Basis: products f_i(y) g_j(u) with
u = x − y tan Λ_LE (shear along the leading edge), g_j(u) = P_j(2u/c_r − 1),
P Legendre.  Kirchhoff: w = Σ a_ij f_i g_j, f_i(y) = (y/s)² P_i(2y/s − 1)
(clamped: w = ∂w/∂y = 0 at the root).  Mindlin: w and the section rotations
β_x, β_y (in-plane displacements z β_x, z β_y; transverse shear strains
γ = ∇w + β) each expanded in f_i(y) = (y/s) P_i(2y/s − 1) g_j(u) (clamped:
w = β = 0 at the root).

All-movable variant (thesis 3.2.2): one more generalized coordinate, the
rigid pitch θ of the root about a spanwise pivot line x = x_p (nose-up
positive, w = −θ (x − x_p), β_x = θ), restrained by a pitch spring; the plate
is clamped to the rigid root.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre as L

__all__ = ["AgardGeometry", "AgardMaterial", "NACA65A010_ORDINATES", "thickness_ratio", "RitzPlate",
           "build_ritz_plate"]

#: NACA 65A010 half-thickness ordinates, (x/c %, y/c %) — Abbott & von Doenhoff, Theory of Wing
#: Sections (1959), appendix; the 65A004 ordinates are 0.4 times these.  Checked (issue 7) against the
#: 65A010 recomputed by the NASA TM-4741 (Ladson et al. 1996) program as tabulated by PDAS ("Appendix I -
#: Profiles"): equal within 0.011 % chord at 0.5-1.25 % chord (where TM-4741 says the program departs
#: from the published 6A-series ordinates) and 0.007 % elsewhere, apart from the published finite
#: trailing edge (0.021 %, closed in the program); the modes move by < 0.02 % with those ordinates.
NACA65A010_ORDINATES = np.array([
    [0.0, 0.0], [0.5, 0.765], [0.75, 0.928], [1.25, 1.183], [2.5, 1.623], [5.0, 2.182], [7.5, 2.650],
    [10.0, 3.040], [15.0, 3.658], [20.0, 4.127], [25.0, 4.483], [30.0, 4.742], [35.0, 4.912], [40.0, 4.995],
    [45.0, 4.983], [50.0, 4.863], [55.0, 4.632], [60.0, 4.304], [65.0, 3.899], [70.0, 3.432], [75.0, 2.912],
    [80.0, 2.352], [85.0, 1.771], [90.0, 1.188], [95.0, 0.604], [100.0, 0.021]])


def thickness_ratio(xi, thickness=0.04):
    """Full thickness / chord of the NACA 65A00t section at chord fraction ξ ∈ [0, 1]."""
    xi = np.clip(np.asarray(xi, float), 0.0, 1.0)
    x, y = NACA65A010_ORDINATES[:, 0] / 100, NACA65A010_ORDINATES[:, 1] / 100
    # interpolate in √x near the leading edge (the section is round-nosed: y ~ √x)
    half = np.interp(np.sqrt(xi), np.sqrt(x), y)
    return 2.0 * half * (thickness / 0.10)


@dataclass(frozen=True)
class AgardGeometry:
    """Planform [m, deg] (facts §2)."""

    root_chord_m: float = 0.5587
    tip_chord_m: float = 0.3682
    semispan_m: float = 0.762
    quarter_chord_sweep_deg: float = 45.0
    thickness: float = 0.04
    #: "naca65a" (the wing), "naca65a-fe10" (the same section as a 10-element chordwise FE mesh sees it:
    #: thickness constant over each 10 % chord band, the mean of its two station ordinates; a sensitivity
    #: option, docs/agard.md) or "uniform" (a flat plate, for tests)
    section: str = "naca65a"

    def __post_init__(self):
        for name in ("root_chord_m", "tip_chord_m", "semispan_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0 m, got {v}")
        if not (0 < self.thickness < 0.3):
            raise ValueError(f"thickness must be a thickness/chord ratio in (0, 0.3), got {self.thickness}")
        if self.section not in ("naca65a", "naca65a-fe10", "uniform"):
            raise ValueError(f"section must be 'naca65a', 'naca65a-fe10' or 'uniform', got {self.section!r}")
        if not (-80 < self.quarter_chord_sweep_deg < 80):
            raise ValueError(f"quarter_chord_sweep_deg must be in (-80, 80), got {self.quarter_chord_sweep_deg}")

    @property
    def tan_le(self) -> float:
        """tan of the leading-edge sweep."""
        return (np.tan(np.deg2rad(self.quarter_chord_sweep_deg))
                + (self.root_chord_m - self.tip_chord_m) / (4 * self.semispan_m))

    def chord(self, y):
        return self.root_chord_m - (self.root_chord_m - self.tip_chord_m) * np.asarray(y, float) / self.semispan_m

    def x_le(self, y):
        return np.asarray(y, float) * self.tan_le


@dataclass(frozen=True)
class AgardMaterial:
    """Orthotropic properties (facts §2; the thesis's Table 3.1) [Pa, kg/m³].

    ``g13``, ``g23``: transverse shear moduli [Pa] (1 = grain, along the
    quarter-chord sweep; 2 = in-plane normal to it; 3 = thickness), used by
    the Mindlin theory only.  Not published: ``None`` takes the material as
    transversely isotropic about the 1-axis, G13 = G12 and
    G23 = E2 / (2 (1 + ν12)) (ν23 taken equal to ν12).
    """

    e1: float = 3.151e9
    e2: float = 0.4162e9
    g12: float = 0.4392e9
    nu12: float = 0.31
    density: float = 381.98
    g13: float | None = None
    g23: float | None = None

    def __post_init__(self):
        for name in ("e1", "e2", "g12", "density"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {v}")
        for name in ("g13", "g23"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0 Pa or None, got {v}")
        if not (0 <= self.nu12 < np.sqrt(self.e1 / self.e2)):
            raise ValueError(f"nu12 must be in [0, sqrt(e1/e2)), got {self.nu12}")

    def transverse_shear(self, theta_rad: float) -> np.ndarray:
        """Transverse shear stiffness [[G_xz, G_xz,yz], [., G_yz]] [Pa] with the 1-axis at θ from x (2×2)."""
        g13 = self.g12 if self.g13 is None else self.g13
        g23 = self.e2 / (2 * (1 + self.nu12)) if self.g23 is None else self.g23
        c, s = np.cos(theta_rad), np.sin(theta_rad)
        return np.array([[g13 * c * c + g23 * s * s, (g13 - g23) * c * s],
                         [(g13 - g23) * c * s, g13 * s * s + g23 * c * c]])

    def qbar(self, theta_rad: float) -> np.ndarray:
        """Reduced stiffness [κx, κy, 2κxy] of a ply at angle θ from x to the 1-axis (3×3)."""
        nu21 = self.nu12 * self.e2 / self.e1
        d = 1 - self.nu12 * nu21
        q11, q22, q12, q66 = self.e1 / d, self.e2 / d, self.nu12 * self.e2 / d, self.g12
        c, s = np.cos(theta_rad), np.sin(theta_rad)
        qb11 = q11 * c**4 + 2 * (q12 + 2 * q66) * s * s * c * c + q22 * s**4
        qb22 = q11 * s**4 + 2 * (q12 + 2 * q66) * s * s * c * c + q22 * c**4
        qb12 = (q11 + q22 - 4 * q66) * s * s * c * c + q12 * (s**4 + c**4)
        qb66 = (q11 + q22 - 2 * q12 - 2 * q66) * s * s * c * c + q66 * (s**4 + c**4)
        qb16 = (q11 - q12 - 2 * q66) * s * c**3 + (q12 - q22 + 2 * q66) * s**3 * c
        qb26 = (q11 - q12 - 2 * q66) * s**3 * c + (q12 - q22 + 2 * q66) * s * c**3
        return np.array([[qb11, qb12, qb16], [qb12, qb22, qb26], [qb16, qb26, qb66]])


@dataclass
class RitzPlate:
    """Mass and stiffness of the Ritz model, and its basis evaluator.

    ``mass``, ``stiffness`` (SI): (nb, nb) in the Ritz coordinates
    (Kirchhoff: the w coefficients; Mindlin: the w, β_x, β_y coefficients in
    that order); with ``all_movable`` the last coordinate is the root pitch
    θ [rad] (the pitch spring is *not* in ``stiffness``: it is the nonlinear
    element).
    """

    geometry: AgardGeometry
    material: AgardMaterial
    ny: int
    nx: int
    all_movable: bool
    pivot_x_m: float
    mass: np.ndarray
    stiffness: np.ndarray
    theory: str = "mindlin"

    @property
    def n_basis(self) -> int:
        return self.mass.shape[0]

    @property
    def pitch_index(self) -> int | None:
        return self.n_basis - 1 if self.all_movable else None

    def basis(self, x, y, derivs: bool = False):
        """Basis values at points (x, y) [m]: w (np, nb) and, with ``derivs``, the slopes ∂w/∂x and ∂w/∂y."""
        x, y = np.asarray(x, float).ravel(), np.asarray(y, float).ravel()
        if self.theory == "mindlin":
            b = _basis_mindlin(self.geometry, self.ny, self.nx, x, y, self.all_movable, self.pivot_x_m)
            return {k: b[k] for k in (("w", "wx", "wy") if derivs else ("w",))}
        return _basis(self.geometry, self.ny, self.nx, x, y, self.all_movable, self.pivot_x_m, second=False,
                      first=derivs)

    def total_mass_kg(self) -> float:
        """Mass of the plate [kg] (from the basis: the rigid heave is not in the basis, so integrate directly)."""
        g = self.geometry
        pts = _quadrature(g, 40, 40)
        return float(np.sum(pts["w"] * self.material.density * pts["t"]))


def _legendre_derivs(z, n):
    """P_j(z), P_j'(z), P_j''(z) for j < n at points z (np, n each)."""
    eye = np.eye(n)
    p = np.stack([L.legval(z, eye[j]) for j in range(n)], axis=1)
    dp = np.stack([L.legval(z, L.legder(eye[j], 1)) for j in range(n)], axis=1)
    ddp = np.stack([L.legval(z, L.legder(eye[j], 2)) for j in range(n)], axis=1)
    return p, dp, ddp


def _basis(g: AgardGeometry, ny, nx, x, y, all_movable, pivot_x, second=True, first=True):
    s, cr, T = g.semispan_m, g.root_chord_m, g.tan_le
    u = x - y * T
    zy = 2 * y / s - 1
    zu = 2 * u / cr - 1
    py, dpy, ddpy = _legendre_derivs(zy, ny)
    pu, dpu, ddpu = _legendre_derivs(zu, nx)
    eta = (y / s)[:, None]
    # f = η² P(z), z = 2y/s − 1
    f = eta**2 * py
    fy = (2 * eta / s) * py + eta**2 * dpy * (2 / s)
    fyy = (2 / s**2) * py + 2 * (2 * eta / s) * dpy * (2 / s) + eta**2 * ddpy * (2 / s) ** 2
    gq, gu, guu = pu, dpu * (2 / cr), ddpu * (2 / cr) ** 2
    prod = lambda a, b: (a[:, :, None] * b[:, None, :]).reshape(a.shape[0], -1)
    out = {"w": prod(f, gq)}
    if first:
        out["wx"] = prod(f, gu)
        out["wy"] = prod(fy, gq) - T * prod(f, gu)
    if second:
        out["wxx"] = prod(f, guu)
        out["wyy"] = prod(fyy, gq) - 2 * T * prod(fy, gu) + T * T * prod(f, guu)
        out["wxy"] = prod(fy, gu) - T * prod(f, guu)
    if all_movable:
        npt = x.size
        extra = {"w": -(x - pivot_x), "wx": -np.ones(npt), "wy": np.zeros(npt),
                 "wxx": np.zeros(npt), "wyy": np.zeros(npt), "wxy": np.zeros(npt)}
        out = {k: np.concatenate([v, extra[k][:, None]], axis=1) for k, v in out.items()}
    return out


def _basis_mindlin(g: AgardGeometry, ny, nx, x, y, all_movable, pivot_x):
    """Mindlin basis: rows of w, ∂w/∂x, ∂w/∂y, β_x, β_y and their derivatives over [a_w, a_βx, a_βy (, θ)]."""
    s, cr, T = g.semispan_m, g.root_chord_m, g.tan_le
    u = x - y * T
    py, dpy, _ = _legendre_derivs(2 * y / s - 1, ny)
    pu, dpu, _ = _legendre_derivs(2 * u / cr - 1, nx)
    eta = (y / s)[:, None]
    f, fy = eta * py, py / s + eta * dpy * (2 / s)         # f = η P(z): zero at the root
    gq, gu = pu, dpu * (2 / cr)
    prod = lambda a, b: (a[:, :, None] * b[:, None, :]).reshape(a.shape[0], -1)
    n_ = prod(f, gq)
    n_x = prod(f, gu)
    n_y = prod(fy, gq) - T * n_x
    z = np.zeros_like(n_)
    out = {"w": np.hstack([n_, z, z]), "wx": np.hstack([n_x, z, z]), "wy": np.hstack([n_y, z, z]),
           "bx": np.hstack([z, n_, z]), "by": np.hstack([z, z, n_]),
           "bx_x": np.hstack([z, n_x, z]), "by_y": np.hstack([z, z, n_y]),
           "twist": np.hstack([z, n_y, n_x])}                 # β_x,y + β_y,x
    if all_movable:
        npt = x.size
        one, zero = np.ones(npt), np.zeros(npt)
        extra = {"w": -(x - pivot_x), "wx": -one, "wy": zero, "bx": one, "by": zero, "bx_x": zero, "by_y": zero,
                 "twist": zero}
        out = {k: np.concatenate([v, extra[k][:, None]], axis=1) for k, v in out.items()}
    return out


def _quadrature(g: AgardGeometry, nq_span, nq_chord):
    """Gauss points on the trapezoid: x, y, weights (incl. Jacobian) [m²], thickness t [m]."""
    ge, we = L.leggauss(nq_span)
    gx, wx = L.leggauss(nq_chord)
    eta = 0.5 * (ge + 1)
    # chordwise points clustered toward the leading edge (round nose: t ~ √ξ): ξ = ζ²
    zeta = 0.5 * (gx + 1)
    xi = zeta**2
    wxi = 0.5 * wx * 2 * zeta
    y = g.semispan_m * eta[:, None] * np.ones_like(xi)[None, :]
    c = g.chord(y)
    x = g.x_le(y) + xi[None, :] * c
    w = (0.5 * we)[:, None] * wxi[None, :] * g.semispan_m * c
    if g.section == "uniform":
        t = np.full_like(c, g.thickness * g.root_chord_m)
    elif g.section == "naca65a-fe10":
        i = np.clip(np.floor(xi * 10).astype(int), 0, 9)
        band = 0.5 * (thickness_ratio(i / 10, g.thickness) + thickness_ratio((i + 1) / 10, g.thickness))
        t = band[None, :] * c
    else:
        t = thickness_ratio(xi, g.thickness)[None, :] * c
    return {"x": x.ravel(), "y": y.ravel(), "w": w.ravel(), "t": t.ravel()}


def build_ritz_plate(ny: int = 10, nx: int = 9, all_movable: bool = False, pivot_x_m: float | None = None,
                     geometry: AgardGeometry | None = None, material: AgardMaterial | None = None,
                     nq: int = 32, theory: str = "mindlin", material_axis: str = "quarter-chord") -> RitzPlate:
    """Assemble the Ritz mass and stiffness matrices.

    Parameters
    ----------
    ny, nx : int
        Spanwise and chordwise polynomial counts (≥ 2).
    all_movable : bool
        Add the root pitch coordinate (see module docstring).
    pivot_x_m : float
        Pivot line x [m] (default: half the root chord).
    geometry, material : AgardGeometry, AgardMaterial
        Planform/section and material (defaults: facts §2).
    nq : int
        Gauss points per direction.
    theory : {"mindlin", "kirchhoff"}
        Plate theory (module docstring).
    material_axis : {"quarter-chord", "mid-chord", "chord-lines"}
        Direction of the 1-axis: the quarter-chord line (facts §2, the default), the mid-chord line, or
        the local line of constant chord fraction (the spanwise edges of a swept FE mesh; sensitivity
        options, ``docs/agard.md``).

    Returns
    -------
    RitzPlate
        Mass and stiffness matrices (SI) in the Ritz coordinates.
    """
    g = geometry or AgardGeometry()
    mat = material or AgardMaterial()
    if ny < 2 or nx < 2:
        raise ValueError(f"ny and nx must be >= 2, got {ny}, {nx}")
    if theory not in ("mindlin", "kirchhoff"):
        raise ValueError(f"theory must be 'mindlin' or 'kirchhoff', got {theory!r}")
    if pivot_x_m is None:
        pivot_x_m = 0.5 * g.root_chord_m
    if not np.isfinite(pivot_x_m):
        raise ValueError(f"pivot_x_m must be finite, got {pivot_x_m}")
    q = _quadrature(g, nq, nq)
    # angle of the 1-axis from x (aft) toward y (span) [rad], per quadrature point
    span_slope = (g.root_chord_m - g.tip_chord_m) / g.semispan_m
    if material_axis == "quarter-chord":
        theta = np.full(q["x"].size, np.deg2rad(90.0 - g.quarter_chord_sweep_deg))
    elif material_axis == "mid-chord":
        theta = np.full(q["x"].size, np.pi / 2 - np.arctan(g.tan_le - 0.5 * span_slope))
    elif material_axis == "chord-lines":
        xi = (q["x"] - g.x_le(q["y"])) / g.chord(q["y"])
        theta = np.pi / 2 - np.arctan(g.tan_le - xi * span_slope)
    else:
        raise ValueError(f"material_axis must be 'quarter-chord', 'mid-chord' or 'chord-lines', got {material_axis!r}")
    qbs = np.array([mat.qbar(a) for a in np.unique(theta)])
    qb = qbs[np.searchsorted(np.unique(theta), theta)]        # (np, 3, 3)
    dwt = q["w"] * q["t"] ** 3 / 12.0
    rho_t = q["w"] * mat.density * q["t"]
    if theory == "kirchhoff":
        b = _basis(g, ny, nx, q["x"], q["y"], all_movable, pivot_x_m)
        kap = [b["wxx"], b["wyy"], 2 * b["wxy"]]
        m = b["w"].T @ (rho_t[:, None] * b["w"])
    else:
        b = _basis_mindlin(g, ny, nx, q["x"], q["y"], all_movable, pivot_x_m)
        kap = [b["bx_x"], b["by_y"], b["twist"]]
        gam = [b["wx"] + b["bx"], b["wy"] + b["by"]]
        gsu = np.array([mat.transverse_shear(a) for a in np.unique(theta)])
        gs = (5.0 / 6.0) * gsu[np.searchsorted(np.unique(theta), theta)]   # shear correction factor 5/6
        rot = q["w"] * mat.density * q["t"] ** 3 / 12.0          # rotary inertia
        m = b["w"].T @ (rho_t[:, None] * b["w"]) + b["bx"].T @ (rot[:, None] * b["bx"]) \
            + b["by"].T @ (rot[:, None] * b["by"])
    k = np.zeros((b["w"].shape[1],) * 2)
    for i in range(3):
        for j in range(3):
            if np.any(qb[:, i, j] != 0):
                k += kap[i].T @ ((dwt * qb[:, i, j])[:, None] * kap[j])
    if theory == "mindlin":
        for i in range(2):
            for j in range(2):
                if np.any(gs[:, i, j] != 0):
                    k += gam[i].T @ ((q["w"] * q["t"] * gs[:, i, j])[:, None] * gam[j])
    return RitzPlate(geometry=g, material=mat, ny=ny, nx=nx, all_movable=all_movable, pivot_x_m=float(pivot_x_m),
                     mass=0.5 * (m + m.T), stiffness=0.5 * (k + k.T), theory=theory)
