"""The modal model container that every model builds and every solver consumes.

A :class:`ModalModel` holds, in modal coordinates ξ (SI units throughout):

* the generalized mass ``gm`` [kg·(modal unit)²], damping ``gc`` and the
  stiffness ``gk_free`` of the structure *without* its nonlinear elements;
* the nonlinear elements (:class:`NonlinearElement`): control-surface hinges
  with freeplay, each with its generalized stiffness contribution
  Φᵀ K_elem Φ and the row that gives its hinge rotation δ = row · ξ [rad];
* the generalized aerodynamic forces (:class:`GafTable`) Q[Mach][k] on a
  reference chord, with the Nastran/ZAERO reduced frequency k = ωc/(2V);
* named output rows (:class:`OutputRow`), e.g. hinge rotations and
  accelerations: y = row · ξ, or its first or second time derivative.

The nominal generalized stiffness is ``gk_free + Σ_e element.gk``.

File format (``.npz``, no pickle): :func:`save_model` writes every array under
a documented key and a UTF-8 JSON header under ``"header"`` that carries the
scalar fields and the names::

    header.json : {"format": "freeplay-modal-model", "version": 1,
                   "name", "description", "mode_names", "mach", "ref_chord_m",
                   "elements": [{"name", "kind", "stiffness", "freeplay_rad",
                                 "gap_center_rad", "preload_nm",
                                 "backup_main", "backup_cs"}],
                   "outputs": [{"name", "derivative", "unit", "label"}],
                   "meta": {...}}
    gm, gc, gk_free          (n, n) float
    gaf_k                    (nk,)  float
    gaf_q                    (nm, nk, n, n) complex
    element_<i>_gk           (n, n) float
    element_<i>_row          (n,)   float
    output_<i>_row           (n,)   float
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

__all__ = [
    "NonlinearElement",
    "GafTable",
    "OutputRow",
    "ModalModel",
    "rigid_body_modes",
    "omit_rigid_body_modes",
    "mean_axis_basis",
    "save_model",
    "load_model",
    "check_finite",
    "check_real",
]

FORMAT_NAME = "freeplay-modal-model"
FORMAT_VERSION = 1


def check_finite(name: str, value) -> np.ndarray:
    """Return ``value`` as an array, raising ``ValueError`` naming it if not finite."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "biufc":
        raise ValueError(f"{name} must be numeric, got {arr.dtype}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


def check_real(name: str, value, ndim: int | None = None) -> np.ndarray:
    """``value`` as a float array, raising ``ValueError`` naming it if it is not numeric, finite and real.

    A complex value is accepted only with every imaginary part exactly 0 (it
    is never silently dropped); ``ndim`` (optional) the required number of
    dimensions (0: a scalar).
    """
    arr = check_finite(name, value)
    if arr.dtype.kind == "c":
        if np.any(arr.imag != 0):
            raise ValueError(f"{name} must be real, got complex values (largest |imaginary part| "
                             f"{float(np.abs(arr.imag).max()):.3g})")
        arr = arr.real
    if ndim is not None and arr.ndim != ndim:
        what = "a number" if ndim == 0 else f"a {ndim}-D array"
        raise ValueError(f"{name} must be {what}, got shape {arr.shape}")
    return arr.astype(float)


def _check_mass(gm: np.ndarray) -> None:
    """Raise ``ValueError`` naming ``gm`` unless it is symmetric positive definite (to 1e-8 of its largest entry)."""
    scale = float(np.abs(gm).max()) if gm.size else 0.0
    if not scale > 0:
        raise ValueError("gm (generalized mass) must be symmetric positive definite, got a zero matrix")
    asym = float(np.abs(gm - gm.T).max())
    if asym > 1e-8 * scale:
        raise ValueError(f"gm (generalized mass) must be symmetric, got |gm - gm^T| up to {asym:.3g} "
                         f"(largest entry {scale:.3g})")
    try:
        np.linalg.cholesky(0.5 * (gm + gm.T))
    except np.linalg.LinAlgError:
        w = np.linalg.eigvalsh(0.5 * (gm + gm.T))
        raise ValueError(f"gm (generalized mass) must be positive definite, got smallest eigenvalue {w[0]:.4g} "
                         f"(largest {w[-1]:.4g})") from None


@dataclass
class NonlinearElement:
    """A control-surface hinge whose stiffness has freeplay.

    Parameters
    ----------
    name : str
        Identifier, e.g. ``"flap"`` or ``"elevator"``.
    kind : {"bush", "actuator"}
        ``"bush"``: a concentrated rotational spring about the hinge line;
        ``gk`` is its generalized stiffness and ``stiffness`` its value
        [N·m/rad].  ``"actuator"``: an axial rod in series with back-up
        structure; ``stiffness`` is the rod's rotational stiffness
        (EA/L)·r² [N·m/rad] and ``gk`` the rod's generalized stiffness; the
        back-ups are already inside the structure's ``gk_free``.
    stiffness : float
        Nominal rotational stiffness [N·m/rad], > 0.
    freeplay_rad : float
        Half gap δ0 [rad], ≥ 0 (0 is the linear system).
    gk : ndarray, shape (n, n)
        Generalized stiffness contribution Φᵀ K_elem Φ at nominal stiffness.
    hinge_row : ndarray, shape (n,)
        Hinge rotation δ = hinge_row · ξ [rad per modal unit].
    gap_center_rad : float
        Centre of the gap [rad] (asymmetric freeplay); the free band is
        ``[center − δ0, center + δ0]``.  Default 0.
    preload_nm : float
        Constant hinge moment [N·m] applied to the surface (preload), acting
        along ``hinge_row``.  Default 0.
    backup_main, backup_cs : float
        Actuator only: main-surface and control-surface back-up rotational
        stiffnesses [N·m/rad] (``inf`` means rigid).
    """

    name: str
    kind: str
    stiffness: float
    freeplay_rad: float
    gk: np.ndarray
    hinge_row: np.ndarray
    gap_center_rad: float = 0.0
    preload_nm: float = 0.0
    backup_main: float = float("inf")
    backup_cs: float = float("inf")

    def __post_init__(self):
        if self.kind not in ("bush", "actuator"):
            raise ValueError(f"element {self.name!r}: kind must be 'bush' or 'actuator', got {self.kind!r}")
        if not isinstance(self.name, str):
            raise ValueError(f"element name must be a string, got {self.name!r}")
        self.gk = check_real(f"element {self.name!r} gk", self.gk, 2)
        self.hinge_row = check_real(f"element {self.name!r} hinge_row", self.hinge_row, 1)
        n = self.hinge_row.shape[0]
        if self.gk.shape != (n, n):
            raise ValueError(f"element {self.name!r}: gk must be ({n}, {n}), got {self.gk.shape}")
        for nm in ("stiffness", "freeplay_rad", "gap_center_rad", "preload_nm"):
            setattr(self, nm, float(check_real(f"element {self.name!r} {nm}", getattr(self, nm), 0)))
        if not self.stiffness > 0:
            raise ValueError(f"element {self.name!r}: stiffness must be > 0 N·m/rad, got {self.stiffness}")
        if self.freeplay_rad < 0:
            raise ValueError(f"element {self.name!r}: freeplay_rad must be >= 0, got {self.freeplay_rad}")
        if abs(self.gap_center_rad) > self.freeplay_rad:
            raise ValueError(
                f"element {self.name!r}: |gap_center_rad| must be <= freeplay_rad ({self.freeplay_rad}) so that "
                f"the gap contains the neutral position, got {self.gap_center_rad}; model a larger offset as a preload")
        for nm in ("backup_main", "backup_cs"):
            v = getattr(self, nm)
            arr = np.asarray(v)
            if arr.ndim != 0 or arr.dtype.kind not in "biuf" or np.isnan(arr) or not arr > 0:
                raise ValueError(f"element {self.name!r}: {nm} must be a real number > 0 N·m/rad (inf allowed), "
                                 f"got {v!r}")
            setattr(self, nm, float(arr))

    @property
    def total_stiffness(self) -> float:
        """Total rotational (control-loop) stiffness [N·m/rad]: the series sum
        of the element and, for an actuator, the two back-up stiffnesses."""
        if self.kind == "bush":
            return float(self.stiffness)
        from .freeplay import series_stiffness
        return series_stiffness(self.stiffness, self.backup_main, self.backup_cs)

    @property
    def is_concentrated(self) -> bool:
        """True if ``gk == stiffness · row rowᵀ`` (a spring acting on δ only).

        Required by the exact piecewise-affine propagator and by the
        offset-moment formulation."""
        if self.kind != "bush":
            return False
        ref = self.stiffness * np.outer(self.hinge_row, self.hinge_row)
        scale = max(np.abs(ref).max(), np.abs(self.gk).max(), 1e-300)
        return bool(np.abs(self.gk - ref).max() <= 1e-9 * scale)

    def with_freeplay(self, freeplay_rad: float | None = None, **changes) -> "NonlinearElement":
        """Copy with a new freeplay (and any other field) changed."""
        kw = dict(self.__dict__)
        if freeplay_rad is not None:
            kw["freeplay_rad"] = freeplay_rad
        kw.update(changes)
        return NonlinearElement(**kw)


@dataclass
class GafTable:
    """Generalized aerodynamic forces Q(ik) tabulated per Mach number.

    Parameters
    ----------
    mach : ndarray, shape (nm,)
    k : ndarray, shape (nk,)
        Reduced frequencies k = ω c / (2 V), c = ``ref_chord_m``, sorted, ≥ 0.
    q : ndarray, shape (nm, nk, n, n), complex
        Generalized force per unit dynamic pressure: F = ½ρV² Q ξ [N per modal
        unit of the force's mode, per Pa].
    ref_chord_m : float
        Reference chord c [m] of the reduced frequency.
    """

    mach: np.ndarray
    k: np.ndarray
    q: np.ndarray
    ref_chord_m: float

    def __post_init__(self):
        self.mach = np.atleast_1d(check_real("gaf mach", self.mach))
        self.k = np.atleast_1d(check_real("gaf k", self.k))
        self.q = np.array(check_finite("gaf q", self.q), dtype=complex)
        if self.mach.ndim != 1 or self.k.ndim != 1:
            raise ValueError(f"gaf mach and k must be 1-D, got shapes {self.mach.shape} and {self.k.shape}")
        self.ref_chord_m = float(check_real("gaf ref_chord_m", self.ref_chord_m, 0))
        if self.k.size == 0:
            raise ValueError("gaf k: the reduced-frequency table is empty (need at least one k >= 0)")
        if np.any(self.k < 0) or np.any(np.diff(self.k) <= 0):
            raise ValueError("gaf k: reduced frequencies must be >= 0 and strictly increasing")
        if self.q.ndim != 4 or self.q.shape[:2] != (self.mach.size, self.k.size) or self.q.shape[2] != self.q.shape[3]:
            raise ValueError(f"gaf q: shape must be (n_mach={self.mach.size}, n_k={self.k.size}, n, n), got {self.q.shape}")
        if not self.ref_chord_m > 0:
            raise ValueError(f"gaf ref_chord_m must be > 0 m, got {self.ref_chord_m}")

    def at_mach(self, mach: float) -> np.ndarray:
        """The (nk, n, n) table at the tabulated Mach nearest ``mach`` (no
        interpolation across Mach: GAFs are not linear in Mach)."""
        i = int(np.argmin(np.abs(self.mach - mach)))
        if abs(self.mach[i] - mach) > 1e-6 + 1e-3 * abs(mach):
            raise ValueError(f"mach {mach} is not tabulated; available: {self.mach.tolist()}")
        return self.q[i]


@dataclass
class OutputRow:
    """A named linear output of the modal coordinates.

    ``derivative`` 0: y = row·ξ, 1: y = row·ξ', 2: y = row·ξ''. ``unit`` is
    the SI unit of y, e.g. ``"rad"``, ``"m/s^2"``.
    """

    name: str
    row: np.ndarray
    derivative: int = 0
    unit: str = ""
    label: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str):
            raise ValueError(f"output name must be a string, got {self.name!r}")
        self.row = check_real(f"output {self.name!r} row", self.row, 1)
        if isinstance(self.derivative, bool) or self.derivative not in (0, 1, 2):
            raise ValueError(f"output {self.name!r}: derivative must be 0, 1 or 2")


@dataclass
class ModalModel:
    """A structural modal model with aerodynamics and nonlinear hinges.

    See the module docstring for the meaning of every field.  ``meta`` is a
    JSON-serialisable dict for model-specific facts (envelope, sources, …).
    """

    name: str
    mode_names: list[str]
    gm: np.ndarray
    gc: np.ndarray
    gk_free: np.ndarray
    elements: list[NonlinearElement]
    gaf: GafTable
    outputs: list[OutputRow] = field(default_factory=list)
    description: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        if (not isinstance(self.mode_names, (list, tuple)) or not self.mode_names
                or not all(isinstance(x, str) for x in self.mode_names)):
            raise ValueError(f"mode_names must be a non-empty list of strings, got {self.mode_names!r}")
        self.mode_names = list(self.mode_names)
        n = len(self.mode_names)
        for nm in ("gm", "gc", "gk_free"):
            arr = check_real(nm, getattr(self, nm))
            if arr.shape != (n, n):
                raise ValueError(f"{nm} must be ({n}, {n}) for {n} modes, got {arr.shape}")
            setattr(self, nm, arr)
        _check_mass(self.gm)
        if not isinstance(self.gaf, GafTable):
            raise ValueError(f"gaf must be a GafTable, got {type(self.gaf).__name__}")
        if not isinstance(self.meta, dict):
            raise ValueError(f"meta must be a dict, got {type(self.meta).__name__}")
        if not all(isinstance(e, NonlinearElement) for e in self.elements):
            raise ValueError("elements must be NonlinearElement objects")
        if not all(isinstance(o, OutputRow) for o in self.outputs):
            raise ValueError("outputs must be OutputRow objects")
        if self.gaf.q.shape[2] != n:
            raise ValueError(f"gaf q has {self.gaf.q.shape[2]} modes, model has {n}")
        for e in self.elements:
            if e.hinge_row.shape != (n,):
                raise ValueError(f"element {e.name!r}: hinge_row must have {n} entries")
        names = [e.name for e in self.elements]
        if len(set(names)) != len(names):
            raise ValueError(f"element names must be unique, got {names}")
        for o in self.outputs:
            if o.row.shape != (n,):
                raise ValueError(f"output {o.name!r}: row must have {n} entries")

    @property
    def n_modes(self) -> int:
        return len(self.mode_names)

    @property
    def gk_nominal(self) -> np.ndarray:
        """Generalized stiffness with every element at nominal stiffness."""
        return self.gk_free + sum((e.gk for e in self.elements), np.zeros_like(self.gk_free))

    def stiffness_ratios(self, hinge_stiffness_factor: float | dict = 1.0) -> np.ndarray:
        """Each element's stiffness × nominal, from one factor for every element or
        ``{element name: factor}`` (the others 1); ``ValueError`` for an unknown element or a factor
        that is negative or not finite."""
        if isinstance(hinge_stiffness_factor, dict):
            unknown = set(hinge_stiffness_factor) - {e.name for e in self.elements}
            if unknown:
                raise ValueError(f"hinge_stiffness_factor: unknown elements {sorted(unknown)}; "
                                 f"available: {[e.name for e in self.elements]}")
            r = np.array([float(hinge_stiffness_factor.get(e.name, 1.0)) for e in self.elements])
        else:
            r = np.full(len(self.elements), float(hinge_stiffness_factor))
        if not np.all(np.isfinite(r)) or np.any(r < 0):
            raise ValueError(f"hinge_stiffness_factor must be finite and >= 0, got {hinge_stiffness_factor}")
        return r

    def gk_with_ratios(self, ratios) -> np.ndarray:
        """GK' = GK_free + Σ FS_e · GK_e (methodology §4), ``ratios`` per element."""
        ratios = np.broadcast_to(np.asarray(ratios, dtype=float), (len(self.elements),))
        out = self.gk_free.copy()
        for fs, e in zip(ratios, self.elements):
            out += fs * e.gk
        return out

    def element(self, name: str) -> NonlinearElement:
        for e in self.elements:
            if e.name == name:
                return e
        raise KeyError(f"no element {name!r}; available: {[e.name for e in self.elements]}")

    def output(self, name: str) -> OutputRow:
        for o in self.outputs:
            if o.name == name:
                return o
        raise KeyError(f"no output {name!r}; available: {[o.name for o in self.outputs]}")

    def with_elements(self, elements: list[NonlinearElement]) -> "ModalModel":
        """Copy with the element list replaced (e.g. new freeplay)."""
        kw = dict(self.__dict__)
        kw["elements"] = list(elements)
        return ModalModel(**kw)

    def in_basis(self, t: np.ndarray, mode_names: list[str], description: str | None = None,
                 meta: dict | None = None) -> "ModalModel":
        """The same model in new coordinates η with ξ = T η (a Ritz reduction when T has fewer columns).

        Every matrix becomes Tᵀ·X·T, every GAF Tᵀ·Q·T, every hinge and output
        row row·T; stiffness values, freeplay and back-ups are unchanged.

        Parameters
        ----------
        t : ndarray, shape (n_modes, m)
            Basis, full column rank.
        mode_names : list of str, length m
        """
        t = np.asarray(check_finite("t", t), dtype=float)
        if t.ndim != 2 or t.shape[0] != self.n_modes:
            raise ValueError(f"t must have shape ({self.n_modes}, m), got {t.shape}")
        if len(mode_names) != t.shape[1]:
            raise ValueError(f"mode_names must have {t.shape[1]} entries, got {len(mode_names)}")
        if np.linalg.matrix_rank(t) < t.shape[1]:
            raise ValueError("t must have full column rank")
        els = [replace(e, gk=t.T @ e.gk @ t, hinge_row=e.hinge_row @ t) for e in self.elements]
        outs = [replace(o, row=o.row @ t) for o in self.outputs]
        g = self.gaf
        gaf = GafTable(mach=g.mach, k=g.k, q=np.einsum("ai,mkab,bj->mkij", t, g.q, t, optimize=True),
                       ref_chord_m=g.ref_chord_m)
        return ModalModel(name=self.name, mode_names=list(mode_names), gm=t.T @ self.gm @ t,
                          gc=t.T @ self.gc @ t, gk_free=t.T @ self.gk_free @ t, elements=els, gaf=gaf,
                          outputs=outs, description=self.description if description is None else description,
                          meta=dict(self.meta) if meta is None else meta)

    def with_freeplay(self, freeplay_rad: dict[str, float] | float) -> "ModalModel":
        """Copy with new freeplay δ0 [rad]: one value for all, or per element name."""
        if isinstance(freeplay_rad, dict):
            unknown = set(freeplay_rad) - {e.name for e in self.elements}
            if unknown:
                raise ValueError(f"freeplay given for unknown elements {sorted(unknown)}")
            els = [e.with_freeplay(freeplay_rad.get(e.name, e.freeplay_rad)) for e in self.elements]
        else:
            els = [e.with_freeplay(float(freeplay_rad)) for e in self.elements]
        return self.with_elements(els)


def rigid_body_modes(model: ModalModel, rel_tol: float = 1e-9) -> np.ndarray:
    """Indices of the basis modes that are rigid-body modes (no stiffness at all).

    A mode i is rigid when its column of the nominal generalized stiffness
    vanishes: max_j |GK_ji| ≤ ``rel_tol`` · max |GK| (fictitious-mass bases
    keep the rigid-body modes as basis vectors of their own).
    """
    k = model.gk_nominal
    scale = np.abs(k).max()
    if scale == 0:
        return np.arange(model.n_modes)
    return np.flatnonzero(np.abs(k).max(axis=0) <= rel_tol * scale)


def mean_axis_basis(gm: np.ndarray, rigid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The basis of :func:`omit_rigid_body_modes`: ξ = T η with the elastic modes made mass-orthogonal
    to the rigid-body modes ``rigid`` (indices of the basis modes, :func:`rigid_body_modes`).

    Returns ``(T, elastic)``: T (n_modes, n_elastic) and the indices of the elastic modes.  Front ends
    that draw the physical motion of a model without its rigid-body modes map η back with the
    structure's mode shapes Φ·T.
    """
    n = gm.shape[0]
    rigid = np.asarray(rigid, dtype=int)
    elastic = np.setdiff1d(np.arange(n), rigid)
    m = 0.5 * (gm + gm.T)
    r = np.eye(n)[:, rigid]
    mrr = r.T @ m @ r
    t = np.eye(n)[:, elastic] - r @ np.linalg.solve(mrr, r.T @ m[:, elastic])
    return t, elastic


def omit_rigid_body_modes(model: ModalModel, rel_tol: float = 1e-9) -> ModalModel:
    """The model without its rigid-body motion (free-free aircraft, mean axes).

    Each elastic basis mode φ_e is replaced by its part mass-orthogonal to
    the rigid-body modes R: φ_e − R (RᵀMR)⁻¹ RᵀM φ_e.  The motion then has no
    rigid-body component in the mean-axis sense (zero linear and angular
    momentum of the elastic motion), the elastic modes keep their names and
    the stiffness is unchanged (rigid-body modes carry none).  This is how the
    thesis's aircraft analysis omits "the 6 rigid-body modes" (thesis eq.
    4.40): the flight-mechanics roots are outside the freeplay problem (no
    gravity, trim or thrust in the model), and a Roger fit of the rigid-body
    GAF terms gives them spurious unstable real roots in the time domain.

    Parameters
    ----------
    model : ModalModel
    rel_tol : float
        See :func:`rigid_body_modes`.

    Returns
    -------
    ModalModel
        Same name, ``n_modes − n_rigid`` modes; ``meta["rigid_body_modes"]``
        records what was removed.  The model itself when it has none.
    """
    rigid = rigid_body_modes(model, rel_tol)
    if rigid.size == 0:
        return model
    if rigid.size == model.n_modes:
        raise ValueError("omit_rigid_body_modes: every mode is a rigid-body mode")
    t, elastic = mean_axis_basis(model.gm, rigid)
    meta = {**model.meta, "rigid_body_modes": {
        "omitted": [model.mode_names[i] for i in rigid],
        "method": "elastic modes made mass-orthogonal to the rigid-body modes (mean axes)"}}
    desc = model.description + f"; {rigid.size} rigid-body modes omitted (mean axes)"
    return model.in_basis(t, [model.mode_names[i] for i in elastic], description=desc, meta=meta)


def save_model(model: ModalModel, path: str | Path) -> Path:
    """Write ``model`` to ``path`` (``.npz`` with a JSON header; see module doc)."""
    path = Path(path)
    header = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "name": model.name,
        "description": model.description,
        "mode_names": list(model.mode_names),
        "mach": model.gaf.mach.tolist(),
        "ref_chord_m": float(model.gaf.ref_chord_m),
        "elements": [
            {
                "name": e.name, "kind": e.kind, "stiffness": float(e.stiffness),
                "freeplay_rad": float(e.freeplay_rad), "gap_center_rad": float(e.gap_center_rad),
                "preload_nm": float(e.preload_nm),
                "backup_main": None if np.isinf(e.backup_main) else float(e.backup_main),
                "backup_cs": None if np.isinf(e.backup_cs) else float(e.backup_cs),
            }
            for e in model.elements
        ],
        "outputs": [
            {"name": o.name, "derivative": o.derivative, "unit": o.unit, "label": o.label}
            for o in model.outputs
        ],
        "meta": model.meta,
    }
    arrays = {
        "header": np.array(json.dumps(header)),
        "gm": model.gm, "gc": model.gc, "gk_free": model.gk_free,
        "gaf_k": model.gaf.k, "gaf_q": model.gaf.q,
    }
    for i, e in enumerate(model.elements):
        arrays[f"element_{i}_gk"] = e.gk
        arrays[f"element_{i}_row"] = e.hinge_row
    for i, o in enumerate(model.outputs):
        arrays[f"output_{i}_row"] = o.row
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def load_model(path: str | Path) -> ModalModel:
    """Read a model written by :func:`save_model` (no pickle is ever loaded).

    Raises
    ------
    ValueError
        ``"not a readable model file (<path>): <reason>"`` for every file that
        is not one: missing or unreadable, not an ``.npz``, truncated, empty,
        a header that is not a JSON object of the documented fields, missing
        or mis-shaped arrays, or values the model refuses (e.g. a generalized
        mass that is not symmetric positive definite).
    """
    try:
        return _load_model(Path(path))
    except MemoryError:
        raise
    except Exception as exc:                 # one error, whatever the malformation (issue 16)
        reason = str(exc) or type(exc).__name__
        if isinstance(exc, KeyError):
            reason = f"missing entry {exc}"
        raise ValueError(f"not a readable model file ({path}): {reason}") from None


def _field(obj: dict, key: str, where: str):
    """``obj[key]`` with a readable error if ``obj`` is not a JSON object or has no ``key``."""
    if not isinstance(obj, dict):
        raise ValueError(f"{where} must be a JSON object, got {type(obj).__name__}")
    if key not in obj:
        raise ValueError(f"{where} has no {key!r}")
    return obj[key]


def _list_field(obj: dict, key: str, where: str) -> list:
    v = _field(obj, key, where)
    if not isinstance(v, list):
        raise ValueError(f"{where} {key!r} must be a JSON list, got {type(v).__name__}")
    return v


def _array(data, key: str) -> np.ndarray:
    if key not in data.files:
        raise ValueError(f"array {key!r} is missing")
    return data[key]


def _load_model(path: Path) -> ModalModel:
    data = np.load(path, allow_pickle=False)
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ValueError("not an .npz archive (a single .npy array)")
    with data:
        raw = _array(data, "header")
        if raw.dtype.kind not in "US" or raw.ndim != 0:
            raise ValueError(f"header must be a JSON text, got a {raw.dtype} array of shape {raw.shape}")
        header = json.loads(str(raw))
        if not isinstance(header, dict):
            raise ValueError(f"header must be a JSON object, got {type(header).__name__}")
        if header.get("format") != FORMAT_NAME:
            raise ValueError(f"not a {FORMAT_NAME} file")
        if header.get("version") != FORMAT_VERSION:
            raise ValueError(f"unsupported version {header.get('version')}")
        elements = []
        for i, e in enumerate(_list_field(header, "elements", "header")):
            where = f"header elements[{i}]"
            bm, bc = _field(e, "backup_main", where), _field(e, "backup_cs", where)
            elements.append(NonlinearElement(
                name=_field(e, "name", where), kind=_field(e, "kind", where), stiffness=_field(e, "stiffness", where),
                freeplay_rad=_field(e, "freeplay_rad", where),
                gk=_array(data, f"element_{i}_gk"), hinge_row=_array(data, f"element_{i}_row"),
                gap_center_rad=_field(e, "gap_center_rad", where), preload_nm=_field(e, "preload_nm", where),
                backup_main=float("inf") if bm is None else bm,
                backup_cs=float("inf") if bc is None else bc,
            ))
        outputs = []
        for i, o in enumerate(_list_field(header, "outputs", "header")):
            where = f"header outputs[{i}]"
            outputs.append(OutputRow(name=_field(o, "name", where), row=_array(data, f"output_{i}_row"),
                                     derivative=_field(o, "derivative", where), unit=str(_field(o, "unit", where)),
                                     label=str(_field(o, "label", where))))
        gaf = GafTable(mach=np.array(_list_field(header, "mach", "header")), k=_array(data, "gaf_k"),
                       q=_array(data, "gaf_q"), ref_chord_m=_field(header, "ref_chord_m", "header"))
        meta = _field(header, "meta", "header")
        if not isinstance(meta, dict):
            raise ValueError(f"header 'meta' must be a JSON object, got {type(meta).__name__}")
        description = _field(header, "description", "header")
        name = _field(header, "name", "header")
        if not isinstance(name, str) or not isinstance(description, str):
            raise ValueError("header 'name' and 'description' must be strings")
        return ModalModel(
            name=name, mode_names=_list_field(header, "mode_names", "header"), gm=_array(data, "gm"),
            gc=_array(data, "gc"), gk_free=_array(data, "gk_free"), elements=elements, gaf=gaf, outputs=outputs,
            description=description, meta=meta,
        )
