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
    lam: np.ndarray
    vec: np.ndarray
    vinv: np.ndarray
    g: np.ndarray
    zero: np.ndarray
    g_over_lam: np.ndarray
    h: np.ndarray          # (ne, N) hinge rows in modal coordinates
    hv: np.ndarray         # (ne, N) hinge-rate rows in modal coordinates
    powers: np.ndarray | None = None   # (CHUNK, N) e^{λ j dt}, set by the propagator


def _decompose(a: np.ndarray, f: np.ndarray, hinge_rows: np.ndarray, rate_rows: np.ndarray) -> _Region:
    lam, vec = np.linalg.eig(a)
    cond = np.linalg.cond(vec)
    if not np.isfinite(cond) or cond > MAX_CONDITION:
        raise NotDiagonalizableError(f"eigenvector condition number {cond:.3g} > {MAX_CONDITION:g}")
    vinv = np.linalg.inv(vec)
    g = vinv @ f
    zero = np.abs(lam) <= ZERO_EIG
    gl = np.where(zero, 0.0, g / np.where(zero, 1.0, lam))
    return _Region(lam=lam, vec=vec, vinv=vinv, g=g, zero=zero, g_over_lam=gl,
                   h=hinge_rows @ vec, hv=rate_rows @ vec)


@dataclass
class _Segment:
    """Closed-form solution from one switching instant: z(τ) = c e^{λτ} − g/λ (+ z0 + g τ on zero modes)."""

    reg: _Region
    coef: np.ndarray
    z0: np.ndarray
    _scalar: dict = field(default_factory=dict)

    def modal(self, tau: np.ndarray) -> np.ndarray:
        r = self.reg
        e = np.exp(np.multiply.outer(tau, r.lam))
        z = e * self.coef - r.g_over_lam
        if r.zero.any():
            z[..., r.zero] = self.z0[r.zero] + np.multiply.outer(tau, r.g[r.zero])
        return z

    def _coefficients(self, i: int):
        """δ_i(τ) = Re Σ a e^{λτ} + d0 + d1 τ, δ_i'(τ) = Re Σ aλ e^{λτ} + d1."""
        if i not in self._scalar:
            r = self.reg
            h = r.h[i]
            a = self.coef * h
            d0 = float((-(r.g_over_lam * h).sum() + (self.z0 * h)[r.zero].sum()).real)
            d1 = float((r.g * h)[r.zero].sum().real)
            self._scalar[i] = (a, a * r.lam, d0, d1)
        return self._scalar[i]

    def hinge(self, i: int, tau: float) -> float:
        a, _, d0, d1 = self._coefficients(i)
        return float((np.exp(self.reg.lam * tau) @ a).real) + d0 + d1 * tau

    def hinge_pair(self, i: int, tau: float) -> tuple[float, float]:
        """(δ_i(τ), δ_i'(τ)) with one exponential."""
        a, al, d0, d1 = self._coefficients(i)
        e = np.exp(self.reg.lam * tau)
        return float((e @ a).real) + d0 + d1 * tau, float((e @ al).real) + d1

    def hinge_rate(self, i: int, tau: float) -> float:
        _, al, _, d1 = self._coefficients(i)
        return float((np.exp(self.reg.lam * tau) @ al).real) + d1

    def state(self, tau: np.ndarray) -> np.ndarray:
        return (self.modal(tau) @ self.reg.vec.T).real

    def states_from(self, e: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """States (m, N) at ``tau`` given e = exp(outer(tau, λ)) already computed."""
        r = self.reg
        z = e * self.coef - r.g_over_lam
        if r.zero.any():
            z[:, r.zero] = self.z0[r.zero] + np.multiply.outer(tau, r.g[r.zero])
        return (z @ r.vec.T).real

    def hinge_table(self, elements: list[int]):
        """(A (N, 2·ne), d0 (2·ne,), d1 (2·ne,)) with [δ..., δ'...] = Re(e^{λτ} A) + d0 + d1 τ."""
        r = self.reg
        h = r.h[elements]                                  # (ne, N)
        a = self.coef * h
        d0 = -(r.g_over_lam * h).sum(axis=1).real
        d1 = np.zeros(len(elements))
        if r.zero.any():
            d0 = d0 + (self.z0 * h)[:, r.zero].sum(axis=1).real
            d1 = (r.g * h)[:, r.zero].sum(axis=1).real
        return (np.concatenate([a, a * r.lam]).T, np.concatenate([d0, d1]),
                np.concatenate([d1, np.zeros(len(elements))]))

    def state_at(self, tau: float) -> np.ndarray:
        """The state (N,) at one instant."""
        r = self.reg
        z = np.exp(r.lam * tau) * self.coef - r.g_over_lam
        if r.zero.any():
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
        if abs(tn - t) <= 4e-16 * max(abs(t), 1e-300) or tb - ta <= 4e-16 * max(abs(tb), 1e-300):
            return tn
        t = tn
    return t


def _segment(reg: _Region, x: np.ndarray) -> _Segment:
    z0 = reg.vinv @ x
    coef = np.where(reg.zero, 0.0, z0 + reg.g_over_lam)
    return _Segment(reg=reg, coef=coef, z0=z0)


def _allowed_side(r: int, edge: float, band) -> float:
    """+1 if the current region lies above ``edge``, −1 if below."""
    if r == 0:
        return -1.0 if edge == band[1] else 1.0
    return 1.0 if r > 0 else -1.0


def _hermite_guess(ta, tb, fa, da, fb, db) -> float:
    """Root in (ta, tb) of the cubic Hermite interpolant of f (fa·fb < 0)."""
    h = tb - ta
    t = -fa / (fb - fa)                         # linear guess on [0, 1]
    for _ in range(6):
        t2, t3 = t * t, t * t * t
        p = (2 * t3 - 3 * t2 + 1) * fa + (t3 - 2 * t2 + t) * h * da + (-2 * t3 + 3 * t2) * fb + (t3 - t2) * h * db
        dp = (6 * t2 - 6 * t) * fa + (3 * t2 - 4 * t + 1) * h * da + (-6 * t2 + 6 * t) * fb + (3 * t2 - 2 * t) * h * db
        if dp == 0:
            break
        t = min(max(t - p / dp, 0.0), 1.0)
    return ta + t * h


def _first_crossing(seg: _Segment, i: int, edge: float, side: float, ta: float, tb: float,
                    ends: tuple | None = None) -> float:
    """First τ in [ta, tb] where δ_i leaves the allowed side of ``edge``.

    δ(tb) is on the far side.  If δ(ta) sits on the edge (a segment that has
    just switched there) the bracket starts at the extremum of δ between ta
    and tb, so that the switch just made is not found again.  ``ends`` =
    (δ(ta), δ'(ta), δ(tb), δ'(tb)) when already known (output samples); the
    root is then started from the cubic Hermite interpolant.
    """
    if ends is None:
        (fa, da), (fb, db) = seg.hinge_pair(i, ta), seg.hinge_pair(i, tb)
    else:
        fa, da, fb, db = ends
    fa, fb = fa - edge, fb - edge
    tol = 1e-12 * max(abs(edge), 1e-3)
    if side * fa <= tol:
        if side * da <= 0 or da * db >= 0:
            return ta                                  # leaves at once (a touch)
        te = brentq(lambda s: seg.hinge_rate(i, s), ta, tb, xtol=1e-15)
        fe = seg.hinge(i, te) - edge
        if side * fe <= tol:
            return ta
        ta, fa, da = te, fe, 0.0
    if fa * fb >= 0:
        return tb if abs(fb) < abs(fa) else ta

    def fdf(s):
        d, v = seg.hinge_pair(i, s)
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
    cache: dict[tuple, _Region] = {}

    dt = float(t[1] - t[0]) if t.size > 1 else 0.0

    def region_of(key):
        if key not in cache:
            a, f = region_system(ss, key, formulation)
            reg = _decompose(a, f, hinge_rows, rate_rows)
            reg.powers = np.exp(np.multiply.outer(np.arange(CHUNK) * dt, reg.lam))
            cache[key] = reg
        return cache[key]

    nt = t.size
    x_out = np.empty((ss.n_states, nt))
    x_out[:, 0] = x0
    d0 = hinge_rows @ x0
    # an element without freeplay is linear: its region is fixed (+1, edge 0) and never switches
    linear = bands[:, 1] <= bands[:, 0]
    region = tuple(1 if lin else int(1 if d > hi else (-1 if d < lo else 0))
                   for lin, d, (lo, hi) in zip(linear, d0, bands))
    active = [i for i in range(ne) if not linear[i]]
    run = ExactRun(t=t, x=x_out)
    if np.any(np.abs(d0) > hinge_bound) or np.max(np.abs(x0)) > state_bound:
        run.diverged_at = float(t[0])
        run.t, run.x = t[:1], x_out[:, :1]
        return run

    t_s = float(t[0])
    seg = _segment(region_of(region), np.asarray(x0, dtype=float))
    hv_seg = seg.hinge_table(active)
    prev = np.concatenate([hinge_rows[active] @ x0, rate_rows[active] @ x0])   # δ, δ' at the last sample
    na = len(active)
    hb_min = float(hinge_bound[active].min()) if na else np.inf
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
        # e^{λτ} on the uniform grid: e^{λτ_0} · e^{λ j dt} (a table per region)
        e = np.exp(seg.reg.lam * tau[0]) * seg.reg.powers[:m]       # (m, N), reused for the states
        dd = (e @ hv_seg[0]).real + hv_seg[1]                          # (m, 2·na): δ..., δ'...
        if hv_seg[2].any():
            dd += np.multiply.outer(tau, hv_seg[2])
        # intervals j = 0..m-1 run from tau_full[j] to tau_full[j+1] = tau[j]
        tau_full = np.empty(m + 1)
        tau_full[0] = tau_prev
        tau_full[1:] = tau
        cands = []                                # (interval, element, edge, tau_a, tau_b)
        for ia, i in enumerate(active):
            lo, hi = bands[i]
            r = region[i]
            dl = dd[:, ia]
            if r == 0:
                viol = (dl > hi) | (dl < lo)
            elif r > 0:
                viol = dl < hi
            else:
                viol = dl > lo
            j_v = int(viol.argmax()) if viol.any() else m
            if j_v < m:
                edge = (hi if dl[j_v] > hi else lo) if r == 0 else (hi if r > 0 else lo)
                if j_v > 0:
                    ends = (dl[j_v - 1], dd[j_v - 1, na + ia], dl[j_v], dd[j_v, na + ia])
                else:
                    ends = (prev[ia], prev[na + ia], dl[0], dd[0, na + ia])
                cands.append((j_v, i, edge, tau_full[j_v], tau_full[j_v + 1], ends))
            # grazes: an extremum of δ between two samples that reaches beyond an edge
            dv_full = np.empty(m + 1)
            dv_full[0] = prev[na + ia]
            dv_full[1:] = dd[:, na + ia]
            ext = np.flatnonzero(dv_full[:-1] * dv_full[1:] < 0)
            if ext.size == 0:
                continue
            dl_full = np.empty(m + 1)
            dl_full[0] = prev[ia]
            dl_full[1:] = dl
            for j in ext:
                if j >= j_v:
                    break
                is_max = dv_full[j] > 0
                if is_max and r <= 0:
                    edge = hi if r == 0 else lo       # a maximum can leave upwards
                elif not is_max and r >= 0:
                    edge = lo if r == 0 else hi       # a minimum can leave downwards
                else:
                    continue
                margin = (tau_full[j + 1] - tau_full[j]) * max(abs(dv_full[j]), abs(dv_full[j + 1]))
                if min(abs(edge - dl_full[j]), abs(edge - dl_full[j + 1])) > margin:
                    continue
                te = brentq(lambda s: seg.hinge_rate(i, s), tau_full[j], tau_full[j + 1], xtol=1e-15)
                de = seg.hinge(i, te)
                if (is_max and de > edge) or (not is_max and de < edge):
                    cands.append((int(j), i, edge, tau_full[j], te, None))
                    break
        first = min((c[0] for c in cands), default=m)
        # store samples before the crossing interval (or the whole chunk)
        if first > 0:
            xs = seg.states_from(e[:first], tau[:first])
            if np.abs(dd[:first, :na]).max(initial=0.0) > hb_min or np.abs(xs).max() > state_bound:
                bad = (np.abs(dd[:first, :na]) > hinge_bound[active]).any(axis=1) | (np.abs(xs).max(axis=1) > state_bound)
            else:
                bad = None
            if bad is not None and bad.any():
                jb = int(np.argmax(bad))
                x_out[:, k:k + jb + 1] = xs[:jb + 1].T
                run.diverged_at = float(t[k + jb])
                run.t, run.x = t[:k + jb + 1], x_out[:, :k + jb + 1]
                return run
            x_out[:, k:k + first] = xs.T
            prev = dd[first - 1]
        if not cands:
            k = k_end
            chunk = min(2 * chunk, CHUNK)
            continue
        best = None
        for j, i, edge, ta, tb, ends in cands:
            if j != first:
                continue
            ts = _first_crossing(seg, i, edge, _allowed_side(region[i], edge, bands[i]), ta, tb, ends)
            if best is None or ts < best[0]:
                best = (ts, i, edge)
        ts, i, edge = best
        zero_len = zero_len + 1 if ts <= 1e-12 else 0
        if zero_len > MAX_ZERO_LENGTH:
            # tangent chattering at the edge: take a tiny forced step in the current region
            ts = max(ts, 1e-9 * (t[1] - t[0]))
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
        if r[i] == 0:
            r[i] = 1 if edge == bands[i][1] else -1
        else:
            r[i] = 0
        seen[region] = k + first - k_seg
        region = tuple(r)
        seg = _segment(region_of(region), x_s)
        hv_seg = seg.hinge_table(active)
        prev = np.concatenate([hinge_rows[active] @ x_s, rate_rows[active] @ x_s])
        k = k + first
        # guess this segment's length from the last one in the same region
        chunk = max(8, min(CHUNK, int(1.25 * seen.get(region, 12)) + 4))
        k_seg = k
    return run
