"""Exact propagation of a piecewise-affine system with switching at |δ| = δ0.

Inside one region (see :mod:`.regions`) the system x' = A x + f is linear with
constant forcing.  With the eigen-decomposition A = V Λ V⁻¹ and z = V⁻¹x,
g = V⁻¹f, every modal coordinate has the closed form

    z_j(τ) = e^{λ_j τ} c_j − g_j/λ_j,    c_j = z_j(0) + g_j/λ_j,

(z_j(0) + g_j τ on modes with λ_j = 0), so the state on the output grid, and
the hinge rotation δ(τ) at any instant, are evaluated directly, without a
time step.  Switching times are found by root finding on the closed-form
δ(τ) − edge (bracketed between grid samples, started from the cubic Hermite
interpolant of the samples; near-tangent grazes between samples are caught
by locating the extremum of δ exactly).  This is the exact counterpart of
ode45 with zero-crossing detection, and it is also the fastest way to
integrate these systems.

This module prepares the tables — one eigen-decomposition per distinct state
matrix (the regions above and below an element's band share A and differ
only in f), the modal rows of δ and δ' of the elements with freeplay, the
band limits tightened to the divergence bound — and
:func:`.exact_loop.advance` walks the output grid with them in compiled
code.  The full states on the grid are evaluated afterwards, one real matrix
product per region (of at most ``CHUNK`` rows: larger or complex BLAS
products go multi-threaded, which on a loaded machine costs milliseconds).
If A is (nearly) defective (1-norm condition number of the eigenvectors above
``MAX_CONDITION``) the propagator refuses with ``NotDiagonalizableError`` and
the caller falls back to the general integrator.

A region whose growth rate overflows one sample step (Re λ·dt beyond
``log(max float)``, e.g. an airfoil at 10⁶ m/s), or a δ or ξ that stops
being finite, ends the run as *numerically unresolved*
(:attr:`ExactRun.unresolved` holds the reason and the instant): such a run
is never reported as decaying.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..freeplay import freeplay_band
from ..statespace import StateSpace
from . import exact_loop
from . import shared
from .regions import check_concentrated, region_system

__all__ = ["propagate_exact", "diagonalize", "NotDiagonalizableError", "ExactRun", "MAX_CONDITION"]

MAX_CONDITION = 1e9
CHUNK = 256              # longest block of rows of the state products after the loop
ZERO_EIG = 1e-9          # |λ| [1/s] treated as exactly 0 (e.g. lag states at V = 0)


class NotDiagonalizableError(RuntimeError):
    """The region's state matrix is too close to defective for modal propagation."""


class _Overflow(ArithmeticError):
    """A region's e^{λ·dt} is not representable (the reason is the message)."""


def diagonalize(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """A = V Λ V⁻¹ of a real square matrix, one mode of each complex-conjugate pair kept.

    A real state is ``x = Re(vw @ z)`` with ``z = vinv @ x``: ``lam`` and the
    columns of ``vw`` / rows of ``vinv`` are the real eigenvalues and the
    eigenvalues with Im λ > 0; ``vw`` carries the weight 2 of a pair (its
    conjugate is the dropped mode).  The inverse is taken of the *real*
    eigenvector basis [v (real λ), Re v, Im v (pairs)], a real N × N matrix
    (a quarter of the work of the complex inverse): with x = Re v·a + Im v·b
    on a pair, z = (a − i b)/2.  Every modal loop over the kept modes is half
    as long as over all of them.

    Returns
    -------
    lam : (M,) complex  kept eigenvalues [1/s] (M = real modes + pairs)
    vw : (N, M) complex  weighted eigenvectors
    vinv : (M, N) complex  the kept rows of V⁻¹
    cond : float  1-norm condition number of the real eigenvector basis

    Raises
    ------
    NotDiagonalizableError
        Eigenvalues not in conjugate pairs, the basis singular, or its
        condition number not finite or above :data:`MAX_CONDITION`.
    """
    lam, vec = np.linalg.eig(a)
    lam, vec = lam.astype(complex), vec.astype(complex)   # eig returns real arrays for real spectra
    up, real = lam.imag > 0.0, lam.imag == 0.0
    if np.count_nonzero(up) != np.count_nonzero(lam.imag < 0.0):
        raise NotDiagonalizableError("eigenvalues not in conjugate pairs")
    keep = real | up
    lam_k, v_k, pair = lam[keep], vec[:, keep], up[keep]
    # real basis: one column per real mode, two (Re v, Im v) per pair
    width = np.where(pair, 2, 1)
    col = np.cumsum(width) - width                                     # first column of each kept mode
    basis = np.empty(a.shape, float)
    basis[:, col] = v_k.real
    basis[:, col[pair] + 1] = v_k[:, pair].imag
    try:
        rinv = np.linalg.inv(basis)
    except np.linalg.LinAlgError as exc:
        raise NotDiagonalizableError(f"singular eigenvector matrix ({exc})") from None
    cond = float(np.linalg.norm(basis, 1) * np.linalg.norm(rinv, 1))
    if not np.isfinite(cond) or cond > MAX_CONDITION:
        raise NotDiagonalizableError(f"eigenvector condition number {cond:.3g} > {MAX_CONDITION:g}")
    vinv = rinv[col].astype(complex)
    vinv[pair] = 0.5 * (rinv[col[pair]] - 1j * rinv[col[pair] + 1])
    vw = v_k * np.where(pair, 2.0, 1.0)
    return lam_k, vw, vinv, cond


class _Decomposition:
    """A = V Λ V⁻¹ of one state matrix, shared by the regions that have it (:func:`diagonalize`).

    Attributes
    ----------
    a : (N, N) float  the matrix (kept to check that a region really shares it)
    lam : (M,) complex  kept eigenvalues [1/s], exactly 0 on the zero modes
    vec, vinv : (N, M), (M, N) complex  weighted kept eigenvectors (x = Re(vec @ z)) and kept rows of V⁻¹
    zero : (M,) bool  the zero modes
    re_vt : (2M, N) float  [Re Vᵀ; −Im Vᵀ] interleaved: w.view(float) @ re_vt = Re(w @ Vᵀ)
    """

    def __init__(self, a: np.ndarray):
        lam, vec, vinv, _ = diagonalize(a)
        self.zero = np.abs(lam) <= ZERO_EIG
        self.a, self.lam, self.vec, self.vinv = a, np.where(self.zero, 0.0, lam), vec, vinv
        self.re_vt = np.empty((2 * lam.size, a.shape[0]))
        self.re_vt[0::2], self.re_vt[1::2] = vec.T.real, -vec.T.imag


class _Tables:
    """The stacked per-region tables :func:`.exact_loop.advance` reads (grown on demand).

    The modal axis ("n") is ``width`` long, the most kept modes of any slot
    (:func:`diagonalize`); a slot with fewer is padded with zeros (modes that
    stay zero).
    """

    FIELDS = (("lam", complex, "n"), ("estep", complex, "n"), ("h", complex, "2a,n"), ("d0", float, "2a"),
              ("d1", float, "2a"), ("vinv_re", float, "n,s"), ("vinv_im", float, "n,s"), ("gl", complex, "n"),
              ("v_re", float, "s,n"), ("v_im", float, "s,n"),
              ("xp", float, "s"), ("xg", float, "s"), ("lower", float, "a"), ("upper", float, "a"),
              ("lower_b", float, "a"), ("upper_b", float, "a"), ("side", np.int64, "a"))

    def __init__(self, ns: int, na: int, capacity: int):
        self.ns, self.na, self.count, self.width = ns, na, 0, 0
        self.decs: list[_Decomposition] = []          # per slot
        self.xg_any: list[bool] = []
        self.xp_rows: list[np.ndarray] = []
        self.xg_rows: list[np.ndarray] = []
        self.arrays = {name: np.zeros((capacity,) + self._shape(spec), dtype) for name, dtype, spec in self.FIELDS}

    def _shape(self, spec):
        dims = {"n": self.width, "s": self.ns, "a": self.na, "2a": 2 * self.na}
        return tuple(dims[p] for p in spec.split(","))

    def add(self, dec: _Decomposition, f: np.ndarray, ha: np.ndarray, sides, lo, hi, bound, dt) -> int:
        """Store one region (decomposition ``dec``, forcing ``f``) and return its slot."""
        cap = next(iter(self.arrays.values())).shape[0]
        if self.count == cap:
            self.arrays = {k: np.concatenate([v, np.zeros_like(v)]) for k, v in self.arrays.items()}
        i = self.count
        lam, vec, zero = dec.lam, dec.vec, dec.zero
        m = lam.size
        if m > self.width:
            self._widen(m)
        g = dec.vinv @ f
        gl = np.where(zero, 0.0, g / np.where(zero, 1.0, lam))
        ha = ha @ vec                                             # modal rows of δ (na, N)
        hzg = (ha[:, zero] @ g[zero]).real
        arr = self.arrays
        with np.errstate(over="ignore", invalid="ignore"):
            estep = np.exp(lam * dt)
        if not np.all(np.isfinite(estep)):
            rate = float(np.max(lam.real))
            raise _Overflow(f"growth rate Re(lambda) = {rate:.4g} 1/s overflows exp(lambda dt) over one "
                            f"output step dt = {dt:.4g} s")
        arr["lam"][i, :m], arr["estep"][i, :m] = lam, estep
        arr["h"][i, :, :m] = np.concatenate([ha, ha * lam])
        arr["d0"][i] = np.concatenate([-(ha @ gl).real, hzg])
        arr["d1"][i] = np.concatenate([hzg, np.zeros(self.na)]) if zero.any() else 0.0
        arr["vinv_re"][i, :m], arr["vinv_im"][i, :m], arr["gl"][i, :m] = dec.vinv.real, dec.vinv.imag, gl
        arr["v_re"][i, :, :m], arr["v_im"][i, :, :m] = vec.real, vec.imag
        xp = (vec @ gl).real
        xg = (vec[:, zero] @ g[zero]).real if zero.any() else np.zeros(self.ns)
        arr["xp"][i], arr["xg"][i] = xp, xg
        arr["lower"][i] = [lo[j] if s == 0 else (hi[j] if s > 0 else -np.inf) for j, s in enumerate(sides)]
        arr["upper"][i] = [hi[j] if s == 0 else (np.inf if s > 0 else lo[j]) for j, s in enumerate(sides)]
        arr["lower_b"][i] = np.maximum(arr["lower"][i], -np.asarray(bound))
        arr["upper_b"][i] = np.minimum(arr["upper"][i], np.asarray(bound))
        arr["side"][i] = sides
        self.decs.append(dec)
        self.xp_rows.append(xp)
        self.xg_rows.append(xg if zero.any() else None)
        self.count += 1
        return i

    def _widen(self, m: int) -> None:
        """Pad the modal axis of every table to ``m`` (zeros: modes that stay zero)."""
        old, self.width = self.arrays, m
        self.arrays = {}
        for name, dtype, spec in self.FIELDS:
            new = np.zeros((old[name].shape[0],) + self._shape(spec), dtype)
            new[tuple(slice(0, d) for d in old[name].shape)] = old[name]
            self.arrays[name] = new


@dataclass
class ExactRun:
    """Raw result of :func:`propagate_exact` on the output grid ``t``."""

    t: np.ndarray
    x: np.ndarray                 # (N, nt)
    switch_times: list = field(default_factory=list)
    diverged_at: float | None = None
    forced_steps: int = 0
    stopped: str = ""
    unresolved: str = ""          # why the run is numerically unresolved from its last sample on ("" if it is not)


def _fill_states(x_rows: np.ndarray, t: np.ndarray, tables: _Tables, w: np.ndarray, rid: np.ndarray,
                 tseg: np.ndarray, k_stop: int) -> None:
    """The states on the grid samples 1 … k_stop − 1 from the stored modal factors.

    ``w[k]`` = e^{λτ}·c of sample k as [Re, Im] pairs, ``rid[k]`` its region
    slot, ``tseg[k]`` its segment start [s]; ``x_rows`` is (nt, N).  Blocks of
    ``CHUNK`` samples, one real product per region present in the block
    (larger or complex BLAS products go multi-threaded where BLAS is allowed
    threads, which on a loaded machine costs milliseconds).
    """
    for b in range(1, k_stop, CHUNK):
        e = min(b + CHUNK, k_stop)
        r = rid[b:e]
        slots = np.unique(r)
        for slot in slots:
            if slots.size == 1:
                sel, z, tt = slice(b, e), w[b:e], t[b:e] - tseg[b:e]
            else:
                sel = np.flatnonzero(r == slot) + b
                z, tt = w[sel], t[sel] - tseg[sel]
            re_vt = tables.decs[slot].re_vt
            xs = z[:, :re_vt.shape[0]] @ re_vt
            xs -= tables.xp_rows[slot]
            xg = tables.xg_rows[slot]
            if xg is not None:
                xs += np.multiply.outer(tt, xg)
            x_rows[sel] = xs


def propagate_exact(ss: StateSpace, x0: np.ndarray, t: np.ndarray, formulation: str,
                    hinge_bound: np.ndarray, state_bound: float, max_switches: int) -> ExactRun:
    """Propagate from ``x0`` at ``t[0]`` over the uniform grid ``t`` exactly.

    Parameters
    ----------
    ss : StateSpace
    x0 : ndarray (N,)
    t : ndarray (nt,)   output instants [s], uniform step
    formulation : {"equivalent-stiffness", "offset-moment"}
    hinge_bound : ndarray (n_el,)   |δ_e| [rad] beyond which the run is
        declared diverged and stopped
    state_bound : float   max |ξ| (modal displacements) beyond which the run is
        declared diverged, as in :func:`.general.integrate_rk`
    max_switches : int    hard cap on the number of switches (never hangs)

    Returns
    -------
    ExactRun
        States on the grid up to the end, the divergence sample or the
        switch cap, and the switching instants [s].
    """
    check_concentrated(ss, "the exact piecewise-affine propagator")
    els = ss.model.elements
    ne = len(els)
    ns = ss.n_states
    hinge_rows = ss.hinge_rows()
    rate_rows = np.array([ss.state_row(e.hinge_row, 1) for e in els]).reshape(ne, ns)
    bands = np.array([freeplay_band(e.freeplay_rad, e.gap_center_rad) for e in els]).reshape(ne, 2)
    # an element without freeplay is linear: its region is fixed (+1, edge 0) and never switches
    linear = bands[:, 1] <= bands[:, 0]
    active = [i for i in range(ne) if not linear[i]]
    na = len(active)
    rows2 = np.ascontiguousarray(np.concatenate([hinge_rows[active], rate_rows[active]]).reshape(2 * na, ns))
    lo_a = [float(bands[i, 0]) for i in active]
    hi_a = [float(bands[i, 1]) for i in active]
    bound_a = np.asarray(hinge_bound, float)[active]
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    ha = hinge_rows[active]
    tables = _Tables(ns, na, min(3 ** na, 4))
    decs: dict[tuple, _Decomposition] = {}        # engaged pattern → decomposition
    slot_of = np.full(3 ** na, -1, dtype=np.int64)

    def add_region(region) -> int:
        a, f = region_system(ss, region, formulation)
        engaged = tuple(r != 0 for r in region)
        dec = decs.get(engaged)
        if dec is None or not np.array_equal(dec.a, a):
            # the runs of a flight point with the same engaged elements share it (.shared)
            dec = decs[engaged] = shared.lookup("exact", (a,), lambda: _Decomposition(a))
        sides = [region[i] for i in active]
        slot = tables.add(dec, f, ha, sides, lo_a, hi_a, bound_a, dt)
        slot_of[_code(sides)] = slot
        return slot

    nt = t.size
    x_rows = np.empty((nt, ns))          # states by sample (rows: cache-friendly writes)
    x_rows[0] = x0
    x_out = x_rows.T
    d0 = hinge_rows @ x0
    region = tuple(1 if lin else int(1 if d > hi else (-1 if d < lo else 0))
                   for lin, d, (lo, hi) in zip(linear, d0, bands))
    run = ExactRun(t=t, x=x_out)
    n = ss.n_modes
    if np.any(np.abs(d0) > hinge_bound) or np.max(np.abs(x0[:n])) > state_bound:
        run.diverged_at = float(t[0])
        run.t, run.x = t[:1], x_out[:, :1]
        return run

    try:
        slot = add_region(region)
    except _Overflow as exc:
        run.unresolved = f"numerically unresolved at t = {float(t[0]):.6g} s: {exc}"
        run.t, run.x = t[:1], x_out[:, :1]
        return run
    ist = np.array([0, 1, slot, _code([region[i] for i in active]), 0, 0, 0, nt], dtype=np.int64)
    fst = np.array([float(t[0])])
    x_s = np.array(x0, dtype=float)
    w = np.empty((nt, 2 * tables.width))
    rid = np.zeros(nt, dtype=np.int64)
    tseg = np.zeros(nt)
    sw = np.empty(max_switches + 1)
    band_hi = np.asarray(hi_a, float)
    # the edge scale of the touch tolerance: the band's own, at most 1e-3 rad (homogeneity in δ0)
    tol_floor = np.minimum(np.maximum(np.abs(lo_a), np.abs(hi_a)), 1e-3) if na else np.zeros(0)
    unresolved = ""
    while True:
        arr = tables.arrays
        exact_loop.advance(t, dt, ist, fst, x_s, arr["lam"], arr["estep"], arr["h"], arr["d0"], arr["d1"],
                           arr["vinv_re"], arr["vinv_im"], arr["gl"], arr["v_re"], arr["v_im"], arr["xp"], arr["xg"], arr["lower"], arr["upper"],
                           arr["lower_b"], arr["upper_b"], slot_of, arr["side"], rows2, band_hi, tol_floor, bound_a, n,
                           float(state_bound), int(max_switches), w, rid, tseg, sw)
        if ist[0] != exact_loop.NEED_REGION:
            break
        code = int(ist[3])
        sides = [(code // 3 ** j) % 3 - 1 for j in range(na)]
        r = [1] * ne
        for j, i in enumerate(active):
            r[i] = sides[j]
        try:
            ist[2] = add_region(tuple(r))
        except _Overflow as exc:
            unresolved = f"numerically unresolved at t = {float(fst[0]):.6g} s: {exc}"
            ist[7] = ist[1]                          # the samples before the switch are valid
            break
        if w.shape[1] < 2 * tables.width:            # a region with more kept modes: widen the record
            w = np.concatenate([w, np.zeros((nt, 2 * tables.width - w.shape[1]))], axis=1)
    status, k_stop = int(ist[0]), int(ist[7])
    n_sw = int(ist[4])
    run.forced_steps = int(ist[6])
    switch_times = sw[:min(n_sw, sw.size)].tolist()
    k_hinge = int(ist[1]) if status == exact_loop.HINGE_BOUND else None
    if status == exact_loop.MAX_SWITCHES_HIT:
        run.stopped = f"stopped after {max_switches} switches (chattering?) at t = {float(fst[0]):.6g} s"
    if status == exact_loop.NONFINITE:
        unresolved = (f"numerically unresolved at t = {float(t[k_stop]):.6g} s: the state stopped being finite "
                      "(an exponential overflowed)")
    run.unresolved = unresolved

    _fill_states(x_rows, t, tables, w, rid, tseg, k_stop)
    # the first sample beyond a bound ends the run (the hinges were checked in the loop)
    k_bad = k_hinge
    xs = x_out[:n, :k_stop]
    if xs.max() > state_bound or -xs.min() > state_bound:
        k_state = int(np.argmax(np.abs(xs).max(axis=0) > state_bound))
        k_bad = k_state if k_bad is None else min(k_bad, k_state)
    elif status == exact_loop.STATE_BOUND:
        k_bad = k_stop - 1                 # the loop's check saw the bound; rounding hid it here
    if k_bad is not None:
        run.diverged_at = float(t[k_bad])
        run.stopped = ""
        run.unresolved = ""                # the bound was crossed first: a divergence, resolved
        switch_times = [s for s in switch_times if s <= run.diverged_at]
        k_stop = k_bad + 1
    run.switch_times = switch_times
    if k_stop < nt:
        run.t, run.x = t[:k_stop], x_out[:, :k_stop]
    return run


def _code(sides) -> int:
    """Index of a region (sides −1/0/+1 of the active elements) in base 3."""
    return int(sum((s + 1) * 3 ** j for j, s in enumerate(sides)))
