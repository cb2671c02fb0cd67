"""Doublet-lattice box layout of lifting surfaces from planform data.

Body axes (SI, metres): x aft (along the free stream), y right, z up.

A :class:`LiftingSurface` is a trapezoid given by its root leading edge, root
and tip chords, span (measured along the surface, i.e. in its own plane),
leading-edge sweep and dihedral, with optional trailing-edge control surfaces
(:class:`ControlSurface`: hinge line at a chord fraction, over a fraction of
the span).  :func:`panel_surface` divides it into boxes following the DLM
modelling rules of the thesis (section 4.2, after the MSC Aeroelastic
Analysis User's Guide):

1. spanwise box edges are stream-wise (parallel to x), and the spanwise
   divisions of coplanar surfaces line up (use the same ``y`` stations);
2. box chord Δx < 0.08·V_min/f_max (thesis eq. 4.23; :func:`max_box_chord`);
3. box aspect ratio near 1 and below 3 (:func:`check_layout`);
4. at least 4 boxes per chord, hinge lines on box boundaries.

Corner order follows PanelAero: 1 = leading edge at the smaller spanwise
coordinate, 2 = trailing edge there, 3 = trailing edge at the larger
coordinate, 4 = leading edge there.  Boxes are always defined "left to
right" (corner 1 at the smaller y), so that the normal N = (2 − 1) × (4 − 1)
points +z on horizontal surfaces; a mirrored (left) half is built explicitly
in that order, not by flipping the right half.  For a vertical surface the
spanwise direction is +z and N points −y.

The derived points are PanelAero's: ``offset_l`` (1/4 chord, doublet line and
force point), ``offset_k`` (1/2 chord), ``offset_j`` (3/4 chord, downwash
control point), ``offset_P1``/``offset_P3`` (1/4-chord line ends), ``l`` the
x-length of the mean chord, ``A`` the area.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["ControlSurface", "LiftingSurface", "AeroGrid", "panel_surface", "max_box_chord", "check_layout",
           "concat_grids"]


@dataclass(frozen=True)
class ControlSurface:
    """A trailing-edge control surface of a lifting surface.

    Parameters
    ----------
    name : str
        E.g. ``"aileron"``.
    hinge_fraction : float
        Chord fraction of the hinge line from the leading edge, in (0, 1).
    eta_start, eta_end : float
        Spanwise extent as fractions of the surface span (0 = root), 0 ≤ start < end ≤ 1.
    """

    name: str
    hinge_fraction: float
    eta_start: float = 0.0
    eta_end: float = 1.0

    def __post_init__(self):
        if not 0.0 < self.hinge_fraction < 1.0:
            raise ValueError(f"control surface {self.name!r}: hinge_fraction must be in (0, 1), got {self.hinge_fraction}")
        if not 0.0 <= self.eta_start < self.eta_end <= 1.0:
            raise ValueError(f"control surface {self.name!r}: need 0 <= eta_start < eta_end <= 1, "
                             f"got {self.eta_start}, {self.eta_end}")


@dataclass(frozen=True)
class LiftingSurface:
    """Trapezoidal lifting surface (one half if ``mirror``).

    Parameters
    ----------
    name : str
    root_le_m : tuple of 3 float
        Leading edge of the root chord [m], body axes.
    root_chord_m, tip_chord_m : float
        Chords [m] (stream-wise).
    span_m : float
        Length of the surface in its own plane from root to tip [m]
        (for dihedral Γ: Δy = span·cos Γ, Δz = span·sin Γ).
    sweep_le_deg : float
        Leading-edge sweep [deg] (tip leading edge aft of the root's by
        span·cos Γ·tan Λ).
    dihedral_deg : float
        Dihedral [deg]; 90 gives a vertical surface pointing +z.
    control_surfaces : tuple of ControlSurface
    mirror : bool
        Also build the image in the xz-plane (left half), explicitly.
    """

    name: str
    root_le_m: tuple
    root_chord_m: float
    tip_chord_m: float
    span_m: float
    sweep_le_deg: float = 0.0
    dihedral_deg: float = 0.0
    control_surfaces: tuple = ()
    mirror: bool = False

    def __post_init__(self):
        for nm in ("root_chord_m", "tip_chord_m", "span_m"):
            v = getattr(self, nm)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"surface {self.name!r}: {nm} must be > 0, got {v}")

    def chord_at(self, eta):
        """Chord [m] at span fraction ``eta`` (linear taper)."""
        eta = np.asarray(eta, float)
        return self.root_chord_m + (self.tip_chord_m - self.root_chord_m) * eta

    def le_at(self, eta):
        """Leading-edge point(s) [m] at span fraction ``eta``, shape (..., 3)."""
        eta = np.asarray(eta, float)[..., None]
        g = np.radians(self.dihedral_deg)
        s = self.span_m
        d = np.array([s * np.cos(g) * np.tan(np.radians(self.sweep_le_deg)), s * np.cos(g), s * np.sin(g)])
        if abs(self.dihedral_deg - 90.0) < 1e-12:
            d = np.array([s * np.tan(np.radians(self.sweep_le_deg)), 0.0, s])
        return np.asarray(self.root_le_m, float) + eta * d


@dataclass
class AeroGrid:
    """Boxes of one or more lifting surfaces.

    Attributes
    ----------
    corners : (n, 4, 3) float
        Corner points 1-4 (PanelAero order, see module doc) [m].
    surface : (n,) str
        Name of the lifting surface of each box (``"wing"``, ``"wing_left"`` …).
    control : (n,) str
        Control-surface name of each box ("" for the main surface).
    strip : (n,) int
        Spanwise strip index within its surface half.
    chord_index : (n,) int
        Chordwise index (0 at the leading edge).
    """

    corners: np.ndarray
    surface: np.ndarray
    control: np.ndarray
    strip: np.ndarray
    chord_index: np.ndarray
    hinge_lines: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.corners.shape[0])

    def _c(self, i):
        return self.corners[:, i - 1, :]

    @property
    def offset_P1(self):
        return self._c(1) + 0.25 * (self._c(2) - self._c(1))

    @property
    def offset_P3(self):
        return self._c(4) + 0.25 * (self._c(3) - self._c(4))

    def _chord_point(self, frac):
        le = 0.5 * (self._c(1) + self._c(4))
        te = 0.5 * (self._c(2) + self._c(3))
        return le + frac * (te - le)

    @property
    def offset_l(self):
        """1/4-chord point at mid-span [m] (doublet line, force point)."""
        return 0.5 * (self.offset_P1 + self.offset_P3)

    @property
    def offset_k(self):
        return self._chord_point(0.5)

    @property
    def offset_j(self):
        """3/4-chord point at mid-span [m] (downwash control point)."""
        return self._chord_point(0.75)

    @property
    def normal(self):
        """Unit normals N = (2 − 1) × (4 − 1), (n, 3)."""
        v = np.cross(self._c(2) - self._c(1), self._c(4) - self._c(1))
        return v / np.linalg.norm(v, axis=1)[:, None]

    @property
    def area(self):
        """Box areas [m²] (half the cross product of the diagonals)."""
        return 0.5 * np.linalg.norm(np.cross(self._c(3) - self._c(1), self._c(2) - self._c(4)), axis=1)

    @property
    def chord(self):
        """x-length of the mean chord [m] (PanelAero's ``l``)."""
        return 0.5 * (self._c(2) + self._c(3))[:, 0] - 0.5 * (self._c(1) + self._c(4))[:, 0]

    @property
    def width(self):
        """Box span (distance of the 1/4-chord line ends) [m]."""
        return np.linalg.norm(self.offset_P3 - self.offset_P1, axis=1)

    def to_panelaero(self) -> dict:
        """The ``aerogrid`` dict PanelAero's ``VLM``/``DLM`` functions take (fresh arrays)."""
        return {"offset_j": self.offset_j.copy(), "offset_k": self.offset_k.copy(), "offset_l": self.offset_l.copy(),
                "offset_P1": self.offset_P1.copy(), "offset_P3": self.offset_P3.copy(), "N": self.normal.copy(),
                "A": self.area.copy(), "l": self.chord.copy(), "n": self.n}

    def select(self, mask) -> "AeroGrid":
        mask = np.asarray(mask)
        return AeroGrid(self.corners[mask], self.surface[mask], self.control[mask], self.strip[mask],
                        self.chord_index[mask], dict(self.hinge_lines))


def concat_grids(grids) -> AeroGrid:
    """One :class:`AeroGrid` from several (box order kept)."""
    grids = list(grids)
    hl = {}
    for g in grids:
        hl.update(g.hinge_lines)
    return AeroGrid(np.concatenate([g.corners for g in grids]), np.concatenate([g.surface for g in grids]),
                    np.concatenate([g.control for g in grids]), np.concatenate([g.strip for g in grids]),
                    np.concatenate([g.chord_index for g in grids]), hl)


def max_box_chord(v_min_m_s: float, f_max_hz: float) -> float:
    """Largest box chord Δx [m] of thesis eq. 4.23: Δx < 0.08·V_min/f_max."""
    if not (v_min_m_s > 0 and f_max_hz > 0):
        raise ValueError(f"v_min_m_s and f_max_hz must be > 0, got {v_min_m_s}, {f_max_hz}")
    return 0.08 * v_min_m_s / f_max_hz


def _chord_fractions(surface: LiftingSurface, n_chord: int, dx_max: float | None) -> np.ndarray:
    """Chordwise division fractions with every hinge line on a boundary."""
    hinges = sorted({cs.hinge_fraction for cs in surface.control_surfaces})
    edges = [0.0] + hinges + [1.0]
    cmax = max(surface.root_chord_m, surface.tip_chord_m)
    # boxes per segment: proportional to length, ≥ 1 per segment, ≥ n_chord in total, ≤ dx_max
    total = max(n_chord, int(np.ceil(cmax / dx_max)) if dx_max else n_chord)
    fr = [0.0]
    for a, b in zip(edges[:-1], edges[1:]):
        nseg = max(1, int(np.ceil((b - a) * total - 1e-9)))
        if dx_max:
            nseg = max(nseg, int(np.ceil((b - a) * cmax / dx_max - 1e-9)))
        fr.extend(np.linspace(a, b, nseg + 1)[1:].tolist())
    return np.array(fr)


def _span_stations(surface: LiftingSurface, box_chord_m: float, max_aspect: float, span_stations):
    """Span fractions of the strip edges: control-surface ends included, width ≈ box chord."""
    if span_stations is not None:
        eta = np.unique(np.concatenate([np.asarray(span_stations, float), [0.0, 1.0]]))
        for cs in surface.control_surfaces:
            for e in (cs.eta_start, cs.eta_end):
                if np.min(np.abs(eta - e)) > 1e-9:
                    raise ValueError(f"span_stations must contain the ends of control surface {cs.name!r} ({e})")
        return eta
    breaks = sorted({0.0, 1.0} | {cs.eta_start for cs in surface.control_surfaces}
                    | {cs.eta_end for cs in surface.control_surfaces})
    target = box_chord_m * min(1.0, max_aspect)
    eta = [0.0]
    for a, b in zip(breaks[:-1], breaks[1:]):
        n = max(1, int(np.ceil((b - a) * surface.span_m / target - 1e-9)))
        eta.extend(np.linspace(a, b, n + 1)[1:].tolist())
    return np.array(eta)


def panel_surface(surface: LiftingSurface, n_chord: int = 4, dx_max_m: float | None = None,
                  max_aspect: float = 1.0, span_stations=None) -> AeroGrid:
    """Divide ``surface`` into DLM boxes.

    Parameters
    ----------
    surface : LiftingSurface
    n_chord : int
        Minimum number of boxes along the chord (≥ 4 per the DLM rules).
    dx_max_m : float, optional
        Largest box chord [m] (e.g. :func:`max_box_chord`); more chordwise boxes
        are used if needed.
    max_aspect : float
        Target box width / box chord (≤ 1 gives near-square boxes).
    span_stations : array, optional
        Explicit span fractions of the strip edges (use the same stations on
        coplanar surfaces); must contain the control-surface ends.

    Returns
    -------
    AeroGrid
        The right (or single) half first, then the explicit mirror image.
    """
    if n_chord < 4:
        raise ValueError(f"n_chord must be >= 4 (DLM rule: at least 4 boxes per chord), got {n_chord}")
    fr = _chord_fractions(surface, n_chord, dx_max_m)
    box_chord = max(surface.root_chord_m, surface.tip_chord_m) * np.max(np.diff(fr))
    eta = _span_stations(surface, box_chord, max_aspect, span_stations)
    le = surface.le_at(eta)                           # (ns+1, 3)
    ch = surface.chord_at(eta)                        # (ns+1,)
    # points[i_span, i_chord] = le + frac*chord along x (stream-wise chords)
    pts = le[:, None, :] + (fr[None, :, None] * ch[:, None, None]) * np.array([1.0, 0.0, 0.0])
    ns, nc = eta.size - 1, fr.size - 1
    corners, strip, cidx, ctrl = [], [], [], []
    for i in range(ns):
        emid = 0.5 * (eta[i] + eta[i + 1])
        for j in range(nc):
            corners.append([pts[i, j], pts[i, j + 1], pts[i + 1, j + 1], pts[i + 1, j]])
            strip.append(i)
            cidx.append(j)
            fmid = 0.5 * (fr[j] + fr[j + 1])
            name = ""
            for cs in surface.control_surfaces:
                if cs.eta_start <= emid <= cs.eta_end and fmid > cs.hinge_fraction:
                    name = cs.name
            ctrl.append(name)
    corners = np.array(corners)
    hinge = {}
    for cs in surface.control_surfaces:
        a = surface.le_at(cs.eta_start) + np.array([cs.hinge_fraction * surface.chord_at(cs.eta_start), 0, 0])
        b = surface.le_at(cs.eta_end) + np.array([cs.hinge_fraction * surface.chord_at(cs.eta_end), 0, 0])
        hinge[cs.name] = (a, b)
    grid = AeroGrid(corners, np.array([surface.name] * len(strip), dtype=object), np.array(ctrl, dtype=object),
                    np.array(strip), np.array(cidx), hinge)
    if not surface.mirror:
        return grid
    # explicit image: y → −y, box order left-to-right (corner 1 at the smaller y)
    img = corners.copy()
    img[:, :, 1] *= -1.0
    img = img[:, [3, 2, 1, 0], :]
    left_hinges = {f"{k}_left": (a * [1, -1, 1], b * [1, -1, 1]) for k, (a, b) in hinge.items()}
    right_hinges = {f"{k}_right": v for k, v in hinge.items()}
    ctrl_r = np.array([f"{c}_right" if c else "" for c in ctrl], dtype=object)
    ctrl_l = np.array([f"{c}_left" if c else "" for c in ctrl], dtype=object)
    right = AeroGrid(corners, np.array([f"{surface.name}_right"] * len(strip), dtype=object), ctrl_r,
                     np.array(strip), np.array(cidx), right_hinges)
    left = AeroGrid(img, np.array([f"{surface.name}_left"] * len(strip), dtype=object), ctrl_l,
                    np.array(strip), np.array(cidx), left_hinges)
    return concat_grids([right, left])


def check_layout(grid: AeroGrid, dx_max_m: float | None = None, max_aspect: float = 3.0) -> dict:
    """Check the DLM modelling rules on a box layout.

    Returns a dict with ``max_box_chord_m``, ``max_aspect_ratio``,
    ``min_boxes_per_chord``, ``normals_ok`` (horizontal boxes have N_z > 0)
    and ``ok`` (all rules met).
    """
    ar = grid.width / grid.chord
    per_chord = {}
    for s, st in zip(grid.surface, grid.strip):
        per_chord[(s, st)] = per_chord.get((s, st), 0) + 1
    n = grid.normal
    horizontal = np.abs(n[:, 2]) > 0.5
    out = {"max_box_chord_m": float(grid.chord.max()), "max_aspect_ratio": float(ar.max()),
           "min_boxes_per_chord": int(min(per_chord.values())), "normals_ok": bool(np.all(n[horizontal, 2] > 0)),
           "n_boxes": grid.n}
    out["ok"] = bool(out["max_aspect_ratio"] < max_aspect and out["min_boxes_per_chord"] >= 4 and out["normals_ok"]
                     and (dx_max_m is None or out["max_box_chord_m"] < dx_max_m))
    return out
