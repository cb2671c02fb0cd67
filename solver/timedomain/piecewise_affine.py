"""Exact propagation of a piecewise-affine system with switching at |δ| = δ0.

Inside one region (see :mod:`.regions`) the system x' = A x + f is linear with
constant forcing.  With the eigen-decomposition A = V Λ V⁻¹ and z = V⁻¹x,
g = V⁻¹f, every modal coordinate has the closed form

    z_j(τ) = e^{λ_j τ} z_j(0) + τ φ1(λ_j τ) g_j,     φ1(x) = (eˣ − 1)/x,

so the state on the output grid, and the hinge rotation δ(τ) at any instant,
are evaluated directly, without a time step.  Switching times are found by
root finding on the closed-form δ(τ) − edge (bracketed between grid samples;
near-tangent grazes between samples are caught by locating the extremum of
δ exactly).  This is the exact counterpart of ode45 with zero-crossing
detection, and it is also the fastest way to integrate these systems.

The decomposition of each region is computed once and cached.  If A is
(nearly) defective (eigenvector condition number above ``MAX_CONDITION``)
the propagator refuses with ``NotDiagonalizableError`` and the caller falls
back to the general integrator.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from ..freeplay import freeplay_band
from ..statespace import StateSpace
from .regions import check_concentrated, region_system

__all__ = ["propagate_exact", "NotDiagonalizableError", "ExactRun", "MAX_CONDITION"]

MAX_CONDITION = 1e9
CHUNK = 256
ZERO_EIG = 1e-9          # |λ| [1/s] treated as exactly 0 (e.g. lag states at V = 0)
MAX_ZERO_LENGTH = 10     # consecutive zero-length switches before a forced step


class NotDiagonalizableError(RuntimeError):
    """The region's state matrix is too close to defective for modal propagation."""


@dataclass
class _Region:
    """Eigen-decomposition of one region's A and the tables the propagator reuses."""

    lam: np.ndarray        # (N,) eigenvalues [1/s]
    vec: np.ndarray        # (N, N) eigenvectors
    vinv: np.ndarray
    g: np.ndarray          # V⁻¹ f
    zero: np.ndarray       # eigenvalues treated as exactly 0
    any_zero: bool
    g_over_lam: np.ndarray  # g/λ (0 on zero modes)
    h: np.ndarray          # (n_el, N) hinge rows in modal coordinates
    h2: np.ndarray         # (2·na, N) [h; h·λ] of the active elements: δ and δ' coefficients
    d0: np.ndarray         # (2·na,) constant parts of [δ; δ'] from the forcing
    powers: np.ndarray     # (CHUNK, N) e^{λ j dt}


def _decompose(a, f, hinge_rows, active, dt) -> _Region:
    lam, vec = np.linalg.eig(a)
    cond = np.linalg.cond(vec)
    if not np.isfinite(cond) or cond > MAX_CONDITION:
        raise NotDiagonalizableError(f"eigenvector condition number {cond:.3g} > {MAX_CONDITION:g}")
    vinv = np.linalg.inv(vec)
    g = vinv @ f
    zero = np.abs(lam) <= ZERO_EIG
    gl = np.where(zero, 0.0, g / np.where(zero, 1.0, lam))
    h = hinge_rows @ vec
    ha = h[active]
    h2 = np.concatenate([ha, ha * lam])
    d0 = np.concatenate([-(ha @ gl).real, (ha[:, zero] @ g[zero]).real])
    return _Region(lam=lam, vec=vec, vinv=vinv, g=g, zero=zero, any_zero=bool(zero.any()), g_over_lam=gl,
                   h=h, h2=h2, d0=d0, powers=np.exp(np.multiply.outer(np.arange(CHUNK) * dt, lam)))


class _Segment:
    """Closed-form solution from one switching instant.

    z(τ) = c e^{λτ} − g/λ with c = z(0) + g/λ on regular modes, and
    z(τ) = z(0) + g τ on zero modes.  ``table`` gives [δ; δ'] of the active
    elements as Re(e^{λτ} · table) + d0 (+ d1 τ on zero modes).
    """

    __slots__ = ("reg", "coef", "z0", "table", "d0", "d1", "_pairs")

    def __init__(self, reg: _Region, x: np.ndarray):
        self.reg = reg
        self.z0 = z0 = reg.vinv @ x
        self.coef = z0 + reg.g_over_lam
        self.d0 = reg.d0
        self.d1 = None
        if reg.any_zero:
            self.coef[reg.zero] = 0.0
            na = reg.h2.shape[0] // 2
            hz = reg.h2[:na][:, reg.zero]
            self.d0 = reg.d0 + np.concatenate([(hz @ z0[reg.zero]).real, np.zeros(na)])
            self.d1 = np.concatenate([(hz @ reg.g[reg.zero]).real, np.zeros(na)])
        self.table = (self.coef * reg.h2).T            # (N, 2·na)
        self._pairs = {}

    def modal(self, tau: np.ndarray) -> np.ndarray:
        r = self.reg
        z = np.exp(np.multiply.outer(tau, r.lam)) * self.coef - r.g_over_lam
        if r.any_zero:
            z[..., r.zero] = self.z0[r.zero] + np.multiply.outer(tau, r.g[r.zero])
        return z

    def pair(self, j: int, tau: float) -> tuple[float, float]:
        """(δ, δ') of active element number ``j`` at τ (one exponential)."""
        p = self._pairs.get(j)
        if p is None:
            na = self.table.shape[1] // 2
            p = self._pairs[j] = (self.table[:, [j, na + j]], float(self.d0[j]), float(self.d0[na + j]),
                                  0.0 if self.d1 is None else float(self.d1[j]))
        v = np.exp(self.reg.lam * tau) @ p[0]
        return v[0].real + p[1] + p[3] * tau, v[1].real + p[2]

    def hinge(self, j: int, tau: float) -> float:
        return self.pair(j, tau)[0]

    def hinge_rate(self, j: int, tau: float) -> float:
        return self.pair(j, tau)[1]

    def samples(self, tau: np.ndarray) -> np.ndarray:
        """[δ; δ'] of the active elements at the grid instants ``tau`` (uniform step), (m, 2·na)."""
        e = np.exp(self.reg.lam * tau[0]) * self.reg.powers[:tau.size]
        dd = (e @ self.table).real + self.d0
        if self.d1 is not None:
            dd += np.multiply.outer(tau, self.d1)
        return e, dd

    def states_from(self, e: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """States (m, N) at ``tau`` given e = exp(outer(tau, λ)) already computed."""
        r = self.reg
        z = e * self.coef - r.g_over_lam
        if r.any_zero:
            z[:, r.zero] = self.z0[r.zero] + np.multiply.outer(tau, r.g[r.zero])
        return (z @ r.vec.T).real

    def state_at(self, tau: float) -> np.ndarray:
        """The state (N,) at one instant."""
        r = self.reg
        z = np.exp(r.lam * tau) * self.coef - r.g_over_lam
        if r.any_zero:
            z[r.zero] = self.z0[r.zero] + tau * r.g[r.zero]
        return (r.vec @ z).real


def _root(fdf, ta: float, tb: float, fa: float, fb: float, t0: float | None = None) -> float:
    """Root in [ta, tb] (fa·fb < 0) of f, with ``fdf(t) = (f, f')``: Newton, bisection as a guard."""
    t = ta - fa * (tb - ta) / (fb - fa) if t0 is None or not (ta < t0 < tb) else t0
    for _ in range(100):
        ft, d = fdf(t)
        if ft == 0.0:
            return t
        if (ft < 0) == (fa < 0):
            ta, fa = t, ft
        else:
            tb, fb = t, ft
        tn = t - ft / d if d != 0 else 0.5 * (ta + tb)
        if not (ta < tn < tb):
            tn = 0.5 * (ta + tb)
        # Newton converges quadratically: a step below 1e-6 of the bracket (≤ 1 ns for a 1 ms
        # sample step) leaves an error below ~1e-16 s, so the step just taken is the answer.
        if abs(tn - t) <= max(4e-16 * abs(t), 1e-6 * (tb - ta)) or tb - ta <= 4e-16 * max(abs(tb), 1e-300):
            return tn
        t = tn
    return t


def _allowed_side(r: int, edge: float, band) -> float:
    """+1 if the current region lies above ``edge``, −1 if below."""
    if r == 0:
        return -1.0 if edge == band[1] else 1.0
    return 1.0 if r > 0 else -1.0


def _hermite_guess(ta, tb, fa, da, fb, db) -> float:
    """Root in (ta, tb) of the cubic Hermite interpolant of f (fa·fb < 0)."""
    h = tb - ta
    t = -fa / (fb - fa)                         # linear guess on [0, 1]
    for _ in range(4):
        t2 = t * t
        t3 = t2 * t
        p = (2 * t3 - 3 * t2 + 1) * fa + (t3 - 2 * t2 + t) * h * da + (3 * t2 - 2 * t3) * fb + (t3 - t2) * h * db
        dp = (6 * t2 - 6 * t) * fa + (3 * t2 - 4 * t + 1) * h * da + (6 * t - 6 * t2) * fb + (3 * t2 - 2 * t) * h * db
        if dp == 0:
            break
        step = p / dp
        t = min(max(t - step, 0.0), 1.0)
        if abs(step) < 1e-9:
            break
    return ta + t * h


def _first_crossing(seg: _Segment, j: int, edge: float, side: float, ta: float, tb: float,
                    ends: tuple | None = None) -> float:
    """First τ in [ta, tb] where active element ``j``'s δ leaves the allowed side of ``edge``.

    δ(tb) is on the far side.  If δ(ta) sits on the edge (a segment that has
    just switched there) the bracket starts at the extremum of δ between ta
    and tb, so that the switch just made is not found again.  ``ends`` =
    (δ(ta), δ'(ta), δ(tb), δ'(tb)) when already known (output samples); the
    root is then started from the cubic Hermite interpolant.
    """
    if ends is None:
        (fa, da), (fb, db) = seg.pair(j, ta), seg.pair(j, tb)
    else:
        fa, da, fb, db = ends
    fa, fb = fa - edge, fb - edge
    tol = 1e-12 * max(abs(edge), 1e-3)
    if side * fa <= tol:
        if side * da <= 0 or da * db >= 0:
            return ta                                  # leaves at once (a touch)
        te = brentq(lambda s: seg.hinge_rate(j, s), ta, tb, xtol=1e-15)
        fe = seg.hinge(j, te) - edge
        if side * fe <= tol:
            return ta
        ta, fa, da = te, fe, 0.0
    if fa * fb >= 0:
        return tb if abs(fb) < abs(fa) else ta

    def fdf(s):
        d, v = seg.pair(j, s)
        return d - edge, v
    return _root(fdf, ta, tb, fa, fb, _hermite_guess(ta, tb, fa, da, fb, db))


@dataclass
class ExactRun:
    """Raw result of :func:`propagate_exact` on the output grid ``t``."""

    t: np.ndarray
    x: np.ndarray                 # (N, nt)
    switch_times: list = field(default_factory=list)
    diverged_at: float | None = None
    forced_steps: int = 0
    stopped: str = ""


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
    state_bound : float   max |x| beyond which the run is declared diverged
    max_switches : int    hard cap on the number of switches (never hangs)
    """
    check_concentrated(ss, "the exact piecewise-affine propagator")
    els = ss.model.elements
    ne = len(els)
    hinge_rows = ss.hinge_rows()
    rate_rows = np.array([ss.state_row(e.hinge_row, 1) for e in els]).reshape(ne, ss.n_states)
    bands = np.array([freeplay_band(e.freeplay_rad, e.gap_center_rad) for e in els]).reshape(ne, 2)
    # an element without freeplay is linear: its region is fixed (+1, edge 0) and never switches
    linear = bands[:, 1] <= bands[:, 0]
    active = [i for i in range(ne) if not linear[i]]
    na = len(active)
    rows2 = np.concatenate([hinge_rows[active], rate_rows[active]])     # [δ; δ'] of the active elements
    lo_a = [float(bands[i, 0]) for i in active]
    hi_a = [float(bands[i, 1]) for i in active]
    bound_a = hinge_bound[active]
    hb_min = float(bound_a.min()) if na else np.inf
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    cache: dict[tuple, _Region] = {}

    def region_of(key):
        if key not in cache:
            a, f = region_system(ss, key, formulation)
            cache[key] = _decompose(a, f, hinge_rows, active, dt)
        return cache[key]

    nt = t.size
    x_out = np.empty((ss.n_states, nt))
    x_out[:, 0] = x0
    d0 = hinge_rows @ x0
    region = tuple(1 if lin else int(1 if d > hi else (-1 if d < lo else 0))
                   for lin, d, (lo, hi) in zip(linear, d0, bands))
    run = ExactRun(t=t, x=x_out)
    if np.any(np.abs(d0) > hinge_bound) or np.max(np.abs(x0)) > state_bound:
        run.diverged_at = float(t[0])
        run.t, run.x = t[:1], x_out[:, :1]
        return run

    t_s = float(t[0])
    seg = _Segment(region_of(region), np.asarray(x0, dtype=float))
    prev = (rows2 @ x0).tolist()          # [δ...; δ'...] at the last sample (or segment start)
    k = 1
    zero_len = 0
    chunk = 16
    k_seg = 0
    seen: dict[tuple, int] = {}
    while k < nt:
        k_end = min(k + chunk, nt)
        tau = t[k:k_end] - t_s
        m = tau.size
        tau_prev = max(float(t[k - 1]) - t_s, 0.0)
        e, dd = seg.samples(tau)                           # e^{λτ} (m, N) and [δ; δ'] (m, 2·na)
        first = m
        cands = []                                         # (interval, j, edge, tau_a, tau_b, ends)
        for j in range(na):
            lo, hi = lo_a[j], hi_a[j]
            r = region[active[j]]
            dl = dd[:, j]
            viol = ((dl > hi) | (dl < lo)) if r == 0 else ((dl < hi) if r > 0 else (dl > lo))
            j_v = int(viol.argmax()) if viol.any() else m
            if j_v < m:
                edge = (hi if dl[j_v] > hi else lo) if r == 0 else (hi if r > 0 else lo)
                if j_v > 0:
                    ends = (float(dl[j_v - 1]), float(dd[j_v - 1, na + j]), float(dl[j_v]), float(dd[j_v, na + j]))
                    ta = float(tau[j_v - 1])
                else:
                    ends = (prev[j], prev[na + j], float(dl[0]), float(dd[0, na + j]))
                    ta = tau_prev
                cands.append((j_v, j, edge, ta, float(tau[j_v]), ends))
            # grazes: an extremum of δ between two samples that reaches beyond an edge
            if j_v == 0:
                continue
            v_full = np.empty(j_v + 1)
            v_full[0] = prev[na + j]
            v_full[1:] = dd[:j_v, na + j]
            ext = v_full[:-1] * v_full[1:] < 0             # interval jj: sample jj-1 (or prev) to jj
            if r > 0:
                ext &= v_full[:-1] < 0                      # only a minimum can leave the upper region
            elif r < 0:
                ext &= v_full[:-1] > 0                      # only a maximum can leave the lower region
            if not ext.any():
                continue
            d_full = np.empty(j_v + 1)
            d_full[0] = prev[j]
            d_full[1:] = dl[:j_v]
            edge_v = np.where(v_full[:-1] > 0, hi if r == 0 else lo, lo if r == 0 else hi)
            margin = dt * np.maximum(np.abs(v_full[:-1]), np.abs(v_full[1:]))
            near = np.minimum(np.abs(edge_v - d_full[:-1]), np.abs(edge_v - d_full[1:])) <= margin
            for jj in np.flatnonzero(ext & near):
                jj = int(jj)
                is_max = v_full[jj] > 0
                edge = float(edge_v[jj])
                ta = tau_prev if jj == 0 else float(tau[jj - 1])
                tb = float(tau[jj])
                te = brentq(lambda s: seg.hinge_rate(j, s), ta, tb, xtol=1e-15)
                de = seg.hinge(j, te)
                if (is_max and de > edge) or (not is_max and de < edge):
                    cands.append((jj, j, edge, ta, te, None))
                    break
        if cands:
            first = min(c[0] for c in cands)
        # store samples before the crossing interval (or the whole chunk)
        if first > 0:
            xs = seg.states_from(e[:first], tau[:first])
            if np.abs(dd[:first, :na]).max(initial=0.0) > hb_min or np.abs(xs).max() > state_bound:
                bad = (np.abs(dd[:first, :na]) > bound_a).any(axis=1) | (np.abs(xs).max(axis=1) > state_bound)
                jb = int(np.argmax(bad))
                if bad[jb]:
                    x_out[:, k:k + jb + 1] = xs[:jb + 1].T
                    run.diverged_at = float(t[k + jb])
                    run.t, run.x = t[:k + jb + 1], x_out[:, :k + jb + 1]
                    return run
            x_out[:, k:k + first] = xs.T
            prev = dd[first - 1].tolist()
        if not cands:
            k = k_end
            chunk = min(2 * chunk, CHUNK)
            continue
        best = None
        for jj, j, edge, ta, tb, ends in cands:
            if jj != first:
                continue
            i = active[j]
            ts = _first_crossing(seg, j, edge, _allowed_side(region[i], edge, bands[i]), ta, tb, ends)
            if best is None or ts < best[0]:
                best = (ts, i, edge)
        ts, i, edge = best
        zero_len = zero_len + 1 if ts <= 1e-12 else 0
        if zero_len > MAX_ZERO_LENGTH:
            # tangent chattering at the edge: take a tiny forced step in the current region
            ts = max(ts, 1e-9 * dt)
            run.forced_steps += 1
            zero_len = 0
        x_s = seg.state_at(ts)
        t_s += ts
        run.switch_times.append(t_s)
        if len(run.switch_times) > max_switches:
            run.stopped = f"stopped after {max_switches} switches (chattering?) at t = {t_s:.6g} s"
            run.t, run.x = t[:k + first], x_out[:, :k + first]
            return run
        r = list(region)
        r[i] = (1 if edge == bands[i][1] else -1) if r[i] == 0 else 0
        seen[region] = k + first - k_seg
        region = tuple(r)
        seg = _Segment(region_of(region), x_s)
        prev = (rows2 @ x_s).tolist()
        k = k + first
        # guess this segment's length from the last one in the same region
        chunk = max(8, min(CHUNK, int(1.25 * seen.get(region, 12)) + 4))
        k_seg = k
    return run
