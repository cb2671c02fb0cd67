"""The motion of a time-domain run as geometry: the airfoil section and the aircraft's stick model.

UI-free (no panel/holoviews/bokeh): the app's motion view
(:mod:`freeplay_app.animation_view`), the GIF export
(:mod:`freeplay_app.animation_export`) and ``freeplay lco --animation`` draw
what this module computes.

Every frame is one *sample* of the run (no interpolation), and its geometry
comes from the same states as the time histories: the model's output rows
applied to ξ(t) for the airfoil (plunge, pitch, flap — exactly
``TimeResult.output``), the structure's mode shapes applied to ξ(t) for the
aircraft.

* :class:`AirfoilMotion` — the typical section drawn to scale from the
  model's ``meta`` (semichord b, elastic axis a, hinge c; x aft from
  mid-chord, z up, [m]): a NACA 00xx outline split at the hinge, plunge h
  (down +), pitch α (nose up +) about the elastic axis, flap β (trailing
  edge down +) about the hinge; the freeplay band (gap centre ± δ0, in the
  airfoil's frame) drawn as a wedge at the hinge; the flap is drawn
  ``flap_free`` while its hinge rotation is inside the band and
  ``flap_contact`` outside.
* :class:`AircraftMotion` — the VLA stick model (beam lines, the lifting
  surfaces' outlines from their planforms, the control surfaces from their
  hinge lines to the trailing edge) deformed by u = s · Φ ξ(t), s the
  deflection scale factor (chosen so that the peak deflection over the
  frames is :data:`AUTO_DEFLECTION_FRACTION` of the span, on a 1-2-5
  ladder; the user can set it).  Points off a beam line move with the
  nearest beam grid rigidly (u + θ × r).  The surfaces in freeplay are
  drawn ``freeplay`` (``freeplay_contact`` while outside their band).  Three
  orthographic views: top (y right, nose up), side (x aft, z up) and rear
  (y right, z up).  The model's basis is mapped back to the structure's
  (:func:`solver.model.mean_axis_basis` when the rigid-body modes were
  omitted) and *checked*: the structure's hinge and seat output rows in the
  mapped basis must equal the model's, otherwise the motion is refused.

A frame is ``{view: {role: [array (n, 2), ...]}}`` in metres; :data:`ROLES`
says how each role is drawn (the view and the export share it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .rules import check

__all__ = ["ROLES", "MAX_FRAMES", "FRAME_INTERVAL_S", "AUTO_DEFLECTION_FRACTION", "FramePlan", "frame_plan",
           "AirfoilMotion", "AircraftMotion", "motion_of", "nice_scale", "section_outline", "place_section",
           "StickModel", "stick_model", "aircraft_mode_shapes"]

#: the most frames of one animation (the plan's stride grows beyond it)
MAX_FRAMES = 2000
#: wall-clock time between two frames that the plan aims at [s] (25 frames per second)
FRAME_INTERVAL_S = 0.04
#: the automatic deflection scale puts the peak deflection at this fraction of the span
AUTO_DEFLECTION_FRACTION = 0.05

#: how each role is drawn: kind ("polygon" filled, "line"), colour, fill alpha, line width [px], dash
ROLES = {
    "reference": ("line", "#9a9a9a", 0.0, 1.0, "dashed"),
    "undeformed": ("line", "#c8c8c8", 0.0, 1.0, "solid"),
    "gap": ("polygon", "#ffbf00", 0.35, 1.0, "solid"),
    "main": ("polygon", "#6f8fb3", 0.85, 1.5, "solid"),
    "surface": ("polygon", "#6f8fb3", 0.55, 1.0, "solid"),
    "control": ("polygon", "#9fb7d0", 0.70, 1.0, "solid"),
    "flap_free": ("polygon", "#2ca02c", 0.85, 1.5, "solid"),
    "flap_contact": ("polygon", "#d62728", 0.85, 1.5, "solid"),
    "freeplay": ("polygon", "#2ca02c", 0.90, 2.0, "solid"),
    "freeplay_contact": ("polygon", "#d62728", 0.90, 2.0, "solid"),
    "structure": ("line", "#1f4e79", 0.0, 2.0, "solid"),
    "axis": ("line", "#000000", 0.0, 1.5, "solid"),
}


# ---------------------------------------------------------------- frames
@dataclass(frozen=True)
class FramePlan:
    """Which samples of a run are shown, and how fast.

    Attributes
    ----------
    indices : (n_frames,) int — sample indices of the run (uniform stride)
    stride : int — samples between two frames
    interval_ms : float — wall-clock time between two frames [ms] at ``slow_motion``
    slow_motion : float — wall-clock seconds per simulated second
    start_s, end_s : float — the animated span of the run [s]
    note : str — what the plan had to give up ("" if nothing)
    """

    indices: np.ndarray
    stride: int
    interval_ms: float
    slow_motion: float
    start_s: float
    end_s: float
    note: str = ""

    @property
    def n_frames(self) -> int:
        return int(self.indices.size)


def frame_plan(t: np.ndarray, start_s: float | None = None, end_s: float | None = None,
               slow_motion: float = 10.0, interval_s: float = FRAME_INTERVAL_S,
               max_frames: int = MAX_FRAMES) -> FramePlan:
    """The frames of the samples ``t`` [s] in ``[start_s, end_s]`` at ``slow_motion``.

    The stride is the number of samples that pass in ``interval_s`` of wall-clock time
    (at least 1), grown if needed so that there are at most ``max_frames`` frames; the
    interval between frames is then ``stride · dt · slow_motion``, so the playback speed is
    exactly the slow-motion factor.

    Raises
    ------
    ValueError
        ``slow_motion`` outside its rule, an empty span, or fewer than two samples.
    """
    slow_motion = check("slow_motion", slow_motion)
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise ValueError(f"motion: the run has {t.size} samples; at least 2 are needed")
    lo = t[0] if start_s is None else max(float(start_s), t[0])
    hi = t[-1] if end_s is None else min(float(end_s), t[-1])
    first, last = int(np.searchsorted(t, lo - 1e-12)), int(np.searchsorted(t, hi + 1e-12)) - 1
    if last <= first:
        raise ValueError(f"motion: no samples between {lo:g} s and {hi:g} s")
    dt = float(t[1] - t[0])
    stride = max(1, int(round(interval_s / (slow_motion * dt))))
    note = ""
    n = (last - first) // stride + 1
    if n > max_frames:
        stride = int(math.ceil((last - first) / (max_frames - 1)))
        note = (f"{n:,} frames would exceed the limit of {max_frames:,}: one sample in {stride} is shown "
                "(the playback speed is kept)")
    idx = np.arange(first, last + 1, stride)
    return FramePlan(indices=idx, stride=stride, interval_ms=1e3 * stride * dt * slow_motion,
                     slow_motion=slow_motion, start_s=float(t[idx[0]]), end_s=float(t[idx[-1]]), note=note)


def _window(lco, window: str) -> tuple[float | None, float | None]:
    if window == "whole run":
        return None, None
    if window != "converged":
        raise ValueError(f"window must be 'converged' or 'whole run', got {window!r}")
    m = lco.metrics
    if m.is_lco and m.converged and math.isfinite(m.window_start_s) and math.isfinite(m.window_end_s) \
            and m.window_end_s > m.window_start_s:
        return m.window_start_s, m.window_end_s
    return None, None


def nice_scale(x: float) -> float:
    """The largest of 1, 2, 5 × 10^k not above ``x`` (> 0)."""
    if not (math.isfinite(x) and x > 0):
        return 1.0
    e = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0 ** e <= x * (1 + 1e-12):
            return m * 10.0 ** e
    return 10.0 ** e


class _Motion:
    """What both motions share: the run, the frame plan, the time histories and the extents."""

    kind = ""
    #: view name → (title, horizontal axis label, vertical axis label)
    views: dict = {}
    #: rows of views for a composed picture (the GIF)
    layout: list = []

    def __init__(self, lco, window: str, slow_motion: float):
        self.lco = lco
        self.result = lco.result
        self.model = lco.result.state_space.model
        self.t = self.result.t
        n = self.result.state_space.n_modes
        self.xi = self.result.x[:n]
        self.window = window
        self.set_slow_motion(slow_motion, window)

    def set_slow_motion(self, slow_motion: float, window: str | None = None) -> None:
        """Re-plan the frames for a new slow-motion factor (and window)."""
        self.window = window or self.window
        lo, hi = _window(self.lco, self.window)
        self.plan = frame_plan(self.t, lo, hi, slow_motion)

    @property
    def n_frames(self) -> int:
        return self.plan.n_frames

    def sample(self, k: int) -> int:
        """The sample index of frame ``k``."""
        if not 0 <= int(k) < self.n_frames:
            raise ValueError(f"frame must be in 0..{self.n_frames - 1}, got {k}")
        return int(self.plan.indices[int(k)])

    def frame(self, k: int) -> dict:
        return self.geometry(self.sample(k))

    def geometry(self, i: int) -> dict:  # pragma: no cover - overridden
        raise NotImplementedError

    def extents(self, n_probe: int = 200) -> dict:
        """``{view: (xmin, xmax, ymin, ymax)}`` [m] over (a subsample of) the frames, with a margin."""
        ks = np.unique(np.linspace(0, self.n_frames - 1, min(n_probe, self.n_frames)).astype(int))
        ext = {}
        for k in ks:
            for view, roles in self.frame(int(k)).items():
                for arrs in roles.values():
                    for a in arrs:
                        if len(a) == 0:
                            continue
                        lo, hi = a.min(axis=0), a.max(axis=0)
                        e = ext.get(view)
                        ext[view] = (np.minimum(e[0], lo), np.maximum(e[1], hi)) if e else (lo, hi)
        out = {}
        for view, (lo, hi) in ext.items():
            pad = 0.06 * max(float(np.max(hi - lo)), 1e-9)
            out[view] = (float(lo[0] - pad), float(hi[0] + pad), float(lo[1] - pad), float(hi[1] + pad))
        return out

    def histories(self) -> dict:
        """``{element: (δ(t) [rad], δ0 [rad], gap centre [rad])}`` of the elements drawn in freeplay."""
        out = {}
        for name in self.freeplay_elements:
            e = self.model.element(name)
            out[name] = (self.result.hinge_of(name), float(e.freeplay_rad), float(e.gap_center_rad))
        return out

    @property
    def freeplay_elements(self) -> list:
        """Elements with freeplay in this run (the studied one if none has any)."""
        names = [n for n, v in (self.lco.freeplay_rad or {}).items() if v > 0 and n in self.result.element_names]
        return names or [self.lco.element]

    def inside_gap(self, name: str, i: int) -> bool:
        """True while element ``name``'s hinge rotation at sample ``i`` is inside its band."""
        e = self.model.element(name)
        return bool(abs(self.result.hinge_of(name)[i] - e.gap_center_rad) < e.freeplay_rad)

    def caption(self, k: int) -> str:
        """One line for frame ``k``: time, slow motion (and the deflection scale)."""
        i = self.sample(k)
        return f"t = {self.t[i]:.4f} s   slow motion ×{self.plan.slow_motion:g}"


# ---------------------------------------------------------------- airfoil
def section_outline(semichord_m: float, hinge_c: float, thickness: float = 0.12,
                    n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """NACA 00xx outline split at the hinge, in the section's frame (x aft from mid-chord, z up) [m].

    Returns ``(main, flap)``: closed polygons (n_i, 2) of the part ahead of the hinge line
    x = c·b and of the flap behind it.
    """
    b = float(semichord_m)
    xf_h = (1.0 + hinge_c) / 2.0
    beta = np.linspace(0.0, np.pi, n)
    xf = np.unique(np.concatenate([(1 - np.cos(beta)) / 2, [xf_h]]))
    yt = 5 * thickness * (0.2969 * np.sqrt(xf) - 0.1260 * xf - 0.3516 * xf ** 2 + 0.2843 * xf ** 3
                          - 0.1036 * xf ** 4)
    x = -b + 2 * b * xf
    z = 2 * b * yt
    front, back = xf <= xf_h, xf >= xf_h
    main = np.vstack([np.column_stack([x[front], z[front]]), np.column_stack([x[front][::-1], -z[front][::-1]])])
    flap = np.vstack([np.column_stack([x[back], z[back]]), np.column_stack([x[back][::-1], -z[back][::-1]])])
    return main, flap


def _rotate(p: np.ndarray, pivot: np.ndarray, angle: float) -> np.ndarray:
    """Rotate points ``p`` (n, 2) about ``pivot`` by ``angle`` [rad] *clockwise* in (x aft, z up):
    nose up for a pitch angle, trailing edge down for a flap angle."""
    c, s = math.cos(angle), math.sin(angle)
    d = p - pivot
    return pivot + np.column_stack([d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c])


def place_section(points: np.ndarray, plunge_m: float, pitch_rad: float, elastic_axis_x_m: float) -> np.ndarray:
    """Section-frame points after pitch α about the elastic axis and plunge h (down +)."""
    out = _rotate(points, np.array([elastic_axis_x_m, 0.0]), pitch_rad)
    out[:, 1] -= plunge_m
    return out


class AirfoilMotion(_Motion):
    """The typical section's motion (see the module docstring)."""

    kind = "airfoil"
    views = {"section": ("Section (to scale; x aft from mid-chord, z up)", "x (m)", "z (m)")}
    layout = [["section"]]

    def __init__(self, lco, window: str = "converged", slow_motion: float = 10.0, thickness: float = 0.12):
        super().__init__(lco, window, slow_motion)
        meta = self.model.meta
        missing = [k for k in ("semichord_m", "elastic_axis_a", "hinge_c") if k not in meta]
        if missing:
            raise ValueError(f"motion: model {self.model.name!r} has no section geometry ({', '.join(missing)} "
                             "missing from its meta)")
        names = {o.name for o in self.model.outputs}
        lacking = [n for n in ("plunge", "pitch", "flap") if n not in names]
        if lacking:
            raise ValueError(f"motion: model {self.model.name!r} has no {', '.join(lacking)} output row(s) to "
                             "draw the section from")
        self.b, self.a, self.c = (float(meta[k]) for k in ("semichord_m", "elastic_axis_a", "hinge_c"))
        self.x_ea, self.x_hinge = self.a * self.b, self.c * self.b
        self.main, self.flap = section_outline(self.b, self.c, thickness)
        r = self.result
        self.plunge, self.pitch, self.flap_angle = (r.output(n) for n in ("plunge", "pitch", "flap"))
        self.element = self.freeplay_elements[0]

    def geometry(self, i: int) -> dict:
        """The section at sample ``i``."""
        h, al, be = float(self.plunge[i]), float(self.pitch[i]), float(self.flap_angle[i])
        hinge = np.array([self.x_hinge, 0.0])
        e = self.model.element(self.element)
        d0, ctr = float(e.freeplay_rad), float(e.gap_center_rad)
        reach = 1.25 * (self.b - self.x_hinge)
        ang = np.linspace(ctr - d0, ctr + d0, 16)
        wedge = np.vstack([hinge, hinge + reach * np.column_stack([np.cos(ang), -np.sin(ang)])])
        flap = _rotate(self.flap, hinge, be)
        place = lambda p: place_section(p, h, al, self.x_ea)  # noqa: E731
        free = self.inside_gap(self.element, i)
        ea = np.array([self.x_ea, 0.0])
        w = 0.04 * self.b
        return {"section": {
            "reference": [np.array([[-self.b, 0.0], [self.b, 0.0]])],
            "gap": [place(wedge)],
            "main": [place(self.main)],
            "flap_free": [place(flap)] if free else [],
            "flap_contact": [] if free else [place(flap)],
            "axis": [place(ea + np.array([[-w, 0.0], [w, 0.0]])), place(ea + np.array([[0.0, -w], [0.0, w]]))],
        }}

    def trailing_edge(self, i: int) -> np.ndarray:
        """The flap trailing edge (x, z) [m] at sample ``i`` (the last point of the drawn flap's upper side)."""
        g = self.geometry(i)["section"]
        flap = (g["flap_free"] or g["flap_contact"])[0]
        return flap[np.argmax(self.flap[:, 0])]


# ---------------------------------------------------------------- aircraft
@dataclass(frozen=True)
class StickModel:
    """The drawable stick model of an aircraft.

    Attributes
    ----------
    points : (n_points, 3) undeformed positions [m] (body axes: x aft, y right, z up)
    shapes : (n_points, 3, n_modes) displacement of each point per unit ξ [m]
    parts : list of (name, role, point indices, closed) — a beam line (``structure``), a
        lifting-surface outline (``surface``), a control surface from its hinge line to its
        trailing edge (``control``)
    span_m : float — the y extent of the undeformed points
    """

    points: np.ndarray
    shapes: np.ndarray
    parts: list
    span_m: float


def _skew(r: np.ndarray) -> np.ndarray:
    """(n, 3, 3) cross-product matrices [r]× (so that [r]× θ = r × θ)."""
    z = np.zeros(len(r))
    return np.stack([np.stack([z, -r[:, 2], r[:, 1]], -1), np.stack([r[:, 2], z, -r[:, 0]], -1),
                     np.stack([-r[:, 1], r[:, 0], z], -1)], 1)


def _eta(pf, p: np.ndarray) -> float:
    """Span fraction of point ``p`` on planform ``pf`` (along the span vector's dominant y/z component)."""
    sv = pf.span_vector()
    j = 1 if abs(sv[1]) >= abs(sv[2]) else 2
    return float((p[j] - pf.root_le_m[j]) / sv[j])


def stick_model(structure, basis: np.ndarray | None = None) -> StickModel:
    """The stick model of a :class:`models.vla.VlaStructure`, with mode shapes in ``basis``.

    Parameters
    ----------
    structure : VlaStructure
    basis : (structure.n_modes, m), optional
        ξ_structure = basis · ξ (default the identity).
    """
    s = structure
    grids = s.grids
    used = sorted({int(g) for line in s.beam_lines.values() for g in line})
    gm = s.grid_modes(used)                        # (n_g, 6, n_modes)
    if basis is not None:
        gm = gm @ basis
    gpos = {g: i for i, g in enumerate(used)}
    pts, anchor, parts = [], [], []

    def add(xyz, g):
        pts.append(np.asarray(xyz, float))
        anchor.append(gpos[int(g)])
        return len(pts) - 1

    for name, line in s.beam_lines.items():
        parts.append((name, "structure", [add(grids[g], g) for g in line], False))
    controls = {c.name: (pf, c) for pf in s.planforms.values() for c in pf.controls}
    for pname, pf in s.planforms.items():
        line = s.beam_lines.get(pname)
        if not line:
            continue
        le, te = [], []
        for g in line:
            p = grids[g]
            eta = _eta(pf, p)
            x_le = pf.point(eta, 0.0)[0]
            inside = [c for c in pf.controls if c.eta_start - 1e-9 <= eta <= c.eta_end + 1e-9]
            xi_te = min(c.hinge_fraction for c in inside) if inside else 1.0
            le.append(add((x_le, p[1], p[2]), g))
            te.append(add((pf.point(eta, xi_te)[0], p[1], p[2]), g))
        parts.append((pname, "surface", le + te[::-1], True))
    for cname, line in s.beam_lines.items():
        if cname not in controls:
            continue
        hinge, te = [], []
        for g in line:
            p = grids[g]
            # the half of the planform that carries this grid (the elevator spans both tail halves)
            pf = next((q for q, c in ((q, c) for q in s.planforms.values() for c in q.controls if c.name == cname)
                       if -1e-9 <= _eta(q, p) <= 1 + 1e-9), controls[cname][0])
            eta = _eta(pf, p)
            hinge.append(add(p, g))
            te.append(add((pf.point(eta, 1.0)[0], p[1], p[2]), g))
        parts.append((cname, "control", hinge + te[::-1], True))
    points = np.array(pts)
    a = np.array(anchor)
    offsets = points - np.array([grids[used[i]] for i in a])
    # u(P) = u_g + θ_g × r = u_g − [r]× θ_g
    shapes = gm[a, :3, :] - _skew(offsets) @ gm[a, 3:, :]
    span = float(np.ptp(points[:, 1]))
    return StickModel(points=points, shapes=shapes, parts=parts, span_m=span)


def aircraft_mode_shapes(model):
    """``(structure, basis)`` of a VLA :class:`~solver.model.ModalModel`: its structure and the map
    ξ_structure = basis · ξ_model, checked against the model's output rows.

    Raises
    ------
    ValueError
        A model without a stick model (only the registry's VLA models carry one), or one whose
        output rows (hinge rotations, seat displacements) do not match the structure's in the
        mapped basis (the motion would not be the run's).
    """
    meta = model.meta
    if meta.get("kind") != "aircraft" or meta.get("variant") not in ("bush", "actuator"):
        raise ValueError(f"motion: model {model.name!r} has no stick model to draw (the airfoil and the VLA "
                         "aircraft models have one)")
    from models.vla import build_structure
    from solver.model import mean_axis_basis
    omitted = (meta.get("rigid_body_modes") or {}).get("omitted") or []
    n_struct = model.n_modes + len(omitted)
    s = build_structure(variant=meta["variant"], n_modes=n_struct, actuator_areas=meta.get("actuator_areas_m2"))
    if omitted:
        rigid = np.array([s.mode_names.index(n) for n in omitted], int)
        basis, elastic = mean_axis_basis(s.gm, rigid)
        if [s.mode_names[i] for i in elastic] != list(model.mode_names):
            raise ValueError(f"motion: the modes of model {model.name!r} are not those of its structure")
    else:
        basis = np.eye(s.n_modes)
    worst = 0.0
    for o in model.outputs:
        try:
            so = s.output(o.name)
        except KeyError:
            continue
        ref = max(float(np.abs(o.row).max()), 1e-300)
        worst = max(worst, float(np.abs(so.row @ basis - o.row).max()) / ref)
    if not np.isfinite(worst) or worst > 1e-6:
        raise ValueError(f"motion: the mode shapes of model {model.name!r} do not match its structure "
                         f"(output rows differ by {worst:.2g} relative); the motion cannot be drawn")
    return s, basis


#: the aircraft's views: name → (title, horizontal axis, vertical axis) and the projection of (x, y, z)
_AIRCRAFT_VIEWS = {
    "top": (("Top view (nose up)", "y (m, right +)", "x (m, aft −)"), lambda p: np.column_stack([p[:, 1], -p[:, 0]])),
    "side": (("Side view (from the left)", "x (m, aft +)", "z (m, up +)"), lambda p: p[:, [0, 2]]),
    "rear": (("Rear view (from behind)", "y (m, right +)", "z (m, up +)"), lambda p: p[:, [1, 2]]),
}


class AircraftMotion(_Motion):
    """The stick model's motion (see the module docstring)."""

    kind = "aircraft"
    views = {k: v[0] for k, v in _AIRCRAFT_VIEWS.items()}
    layout = [["top", "side"], ["rear"]]

    def __init__(self, lco, window: str = "converged", slow_motion: float = 10.0, scale: float | None = None,
                 stick: StickModel | None = None):
        super().__init__(lco, window, slow_motion)
        if stick is None:
            structure, basis = aircraft_mode_shapes(self.model)
            stick = stick_model(structure, basis)
        if stick.shapes.shape[2] != self.xi.shape[0]:
            raise ValueError(f"motion: the stick model has {stick.shapes.shape[2]} modes, the run "
                             f"{self.xi.shape[0]}")
        self.stick = stick
        self._flat = stick.shapes.reshape(-1, stick.shapes.shape[2])
        self.auto_scale = self._auto_scale()
        self.scale = self.auto_scale if scale is None else check("deflection_scale", scale)

    def set_slow_motion(self, slow_motion: float, window: str | None = None) -> None:
        super().set_slow_motion(slow_motion, window)
        if hasattr(self, "stick"):
            self.auto_scale = self._auto_scale()

    def _auto_scale(self) -> float:
        u = self._flat @ self.xi[:, self.plan.indices]          # (3 n_points, n_frames)
        peak = float(np.sqrt((u.reshape(-1, 3, u.shape[1]) ** 2).sum(axis=1)).max()) if u.size else 0.0
        return nice_scale(AUTO_DEFLECTION_FRACTION * self.stick.span_m / peak) if peak > 0 else 1.0

    def set_scale(self, scale: float | None) -> None:
        """The deflection scale factor (``None``: the automatic one)."""
        self.scale = self.auto_scale if scale is None else check("deflection_scale", scale)

    def displacement(self, i: int) -> np.ndarray:
        """(n_points, 3) true (unscaled) displacement Φ ξ(t_i) of the stick model's points [m]."""
        return (self._flat @ self.xi[:, i]).reshape(-1, 3)

    def geometry(self, i: int) -> dict:
        """The stick model at sample ``i``, deflections × :attr:`scale`."""
        p0 = self.stick.points
        p = p0 + self.scale * self.displacement(i)
        hot = {n: self.inside_gap(n, i) for n in self.freeplay_elements}
        out = {}
        for view, (_, proj) in _AIRCRAFT_VIEWS.items():
            q, q0 = proj(p), proj(p0)
            roles = {r: [] for r in ("undeformed", "surface", "control", "freeplay", "freeplay_contact",
                                     "structure")}
            for name, role, idx, closed in self.stick.parts:
                if role != "structure":
                    roles["undeformed"].append(q0[idx + [idx[0]]] if closed else q0[idx])
                if role == "control" and name in hot:
                    role = "freeplay" if hot[name] else "freeplay_contact"
                roles[role].append(q[idx])
            out[view] = roles
        return out

    def extents(self, n_probe: int = 200) -> dict:
        """``{view: (xmin, xmax, ymin, ymax)}`` [m] over (a subsample of) the frames, with a margin."""
        ks = np.unique(np.linspace(0, self.n_frames - 1, min(n_probe, self.n_frames)).astype(int))
        u = (self._flat @ self.xi[:, self.plan.indices[ks]]).reshape(-1, 3, ks.size)
        p = np.concatenate([self.stick.points[:, :, None],
                            self.stick.points[:, :, None] + self.scale * u], axis=2)   # (n, 3, 1 + n_f)
        p = p.transpose(0, 2, 1).reshape(-1, 3)
        out = {}
        for view, (_, proj) in _AIRCRAFT_VIEWS.items():
            q = proj(p)
            lo, hi = q.min(axis=0), q.max(axis=0)
            pad = 0.06 * max(float(np.max(hi - lo)), 1e-9)
            out[view] = (float(lo[0] - pad), float(hi[0] + pad), float(lo[1] - pad), float(hi[1] + pad))
        return out

    def caption(self, k: int) -> str:
        return super().caption(k) + f"   deflection ×{self.scale:g}"


def motion_of(lco, window: str = "converged", slow_motion: float = 10.0, scale: float | None = None):
    """The motion of run ``lco`` (a :class:`solver.study.LcoStudy`): the airfoil's or the aircraft's.

    Raises
    ------
    ValueError
        A model with neither a section nor a stick model, a run without samples, or an
        input outside its rule (naming it).
    """
    meta = lco.result.state_space.model.meta
    if meta.get("kind") == "airfoil":
        return AirfoilMotion(lco, window, slow_motion)
    return AircraftMotion(lco, window, slow_motion, scale)
