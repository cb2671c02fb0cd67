"""Exponential collocation integration of the equivalent-stiffness system.

In equivalent-stiffness form (methodology §3-§4) the state x = [ξ, ξ', lags]
obeys

    x' = A_lin x + f − Σ_j r_j(δ_j) B_f GK_j ξ,      δ_j = c_jᵀ x,

with A_lin the state matrix with the linear elements (no freeplay) folded in,
f = B_f·(preload), r_j the scalar stiffness ratio of element j
(:func:`solver.freeplay.scalar_ratio_function`: 0 inside the gap, continuous
at the edges, (δ − edge)/δ for a bush, the series-spring law for an
actuator) and GK_j = Σ_k a_jk σ_jk b_jkᵀ its generalized stiffness, factored
by SVD (rank 1 for a bush and for an actuator rod).  Against a *reference*
system with a frozen ratio ρ_j per element,

    A_ref = A_lin − Σ_j ρ_j B_f GK_j,
    x' = A_ref x + f + Σ_jk (B_f a_jk σ_jk) u_jk,   u_jk = (ρ_j − r_j(δ_j)) · b_jkᵀ ξ,

the nonlinearity is a handful of *scalar* inputs u.  With A_ref = V Λ V⁻¹ and
z = V⁻¹ x (one of each conjugate pair kept), a step of length h interpolates
u(t_n + θh) by the polynomial through its values at S+1 Gauss–Lobatto nodes
c_0 = 0 … c_S = 1 and integrates the variation-of-constants formula exactly,
∫_0^{θh} e^{λ(θh−σ)} (σ/h)^d dσ = h θ^{d+1} d! φ_{d+1}(λθh) (φ-functions by
Taylor series for |λθh| < 2, recursion otherwise); the node values solve the
collocation equations U_l = u(y(c_l)) by Newton on S × (active inputs)
unknowns.  The linear part, lag states included, is exact whatever its
stiffness; the input is treated to classical order 2S (S = 5 by default),
and a step costs O(N·S·(rows + inputs)), not O(N²).

The reference is chosen per region: ρ_j = 0 inside the gap (u ≡ 0 there, the
step is exact) and ρ_j = ``outside_ratio`` outside — by default 1 for a bush
(u is then the constant K·edge: exact, so the bush case reproduces the
piecewise-affine propagator) and 0 for an actuator (one decomposition per
run; ρ = 0 gave the smallest error of 0, 0.5 and 1).  Regions with the same ρ
share one eigen-decomposition; changing the reference maps z through x.

Steps are aligned with the output grid (each interval split into equal steps
of at most ``max_step``).  The law has a kink at the freeplay edges: after
each step δ is interpolated through the node values (sampled, which also
catches grazes), and when an element leaves its region the crossing is
located on the true solution — a collocation step of length τ from the step's
start, then Newton nudges onto the edge (short steps with the input linear
in time) until |δ − edge| ≤ 1e-13 of the band — the step is cut there and the
region switched, as :func:`.general.integrate_rk` does with terminal events.
When every element is inside its gap (u ≡ 0: the motion is the exact linear
one) and the reference is stable, a bound on the closed form — each readout
stays within Σ|r_i c_i| of its final value — shows at a sample that no edge
can be reached any more; the remaining samples are then the closed form
itself (``settled_at``), with no steps: a decaying run (no LCO) costs the
time to settle, not the whole duration.
Divergence bounds, the switch cap and the returned record
(:class:`.general.RkRun`) are those of :func:`.general.integrate_rk`.

The step loop is compiled with numba (``cache=True``); the set-up
(decompositions, tables) is numpy.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..freeplay import backup_compliance, element_stiffness_ratio, freeplay_band, series_stiffness
from ..freeplay import ratio_and_slope as _ratio      # the one freeplay/actuator law (numba)
from ..statespace import StateSpace
from .general import RkRun
from .piecewise_affine import MAX_CONDITION, NotDiagonalizableError, diagonalize
from .regions import check_concentrated, preload_force
from . import shared

__all__ = ["EdgeSearchError", "integrate_exponential", "ExponentialRun", "NotDiagonalizableError", "MAX_CONDITION",
           "DEFAULT_MAX_STEP", "DEFAULT_NODES", "phi_functions", "lobatto_nodes"]


class EdgeSearchError(RuntimeError):
    """The crossing of a freeplay edge could not be located on the solution (the caller falls back to RK)."""


#: Default longest step [s] (4 steps per 1 ms output sample).  Hinge-rotation error over 1 s against
#: DOP853 at rtol 1e-12 on the VLA actuator model (elevator, rudder, left aileron, all surfaces; M 0.3 /
#: 15,000 ft, M 0.5 / 0 ft, M 0.9 / 5,000 ft): ≤ 6.6e-10 of the amplitude, below RK45 at rtol 1e-8 on every
#: case (1.6e-10 … 4.5e-6); 2e-4 s gave ≤ 4.1e-10 for 25 % more steps, 1/3000 s up to 1.3e-8 (above RK45 on
#: the aileron).  The error falls about as h⁹.
DEFAULT_MAX_STEP = 2.5e-4
#: Default number of Gauss–Lobatto collocation nodes (order 2·nodes − 2).
DEFAULT_NODES = 7
LADDER = 16              # step lengths h, h/2, … h/2^15 tabulated per reference (arbitrary cuts = sums of them)
CHUNK = 256               # samples per real matrix product when the states are rebuilt

# status codes of the compiled loop
_DONE, _CROSSING, _DIVERGED, _SEARCH_FAILED, _MAX_SWITCHES, _DIVERGED_AT_SWITCH = 0, 1, 2, 3, 4, 5


@dataclass
class ExponentialRun(RkRun):
    """:class:`.general.RkRun` plus the exponential integrator's counters.

    Attributes (besides those of RkRun)
    ----------
    n_steps : int       exponential steps taken (crossing searches included)
    newton_failures : int  steps whose collocation Newton iteration did not converge in 12 iterations
    edge_residual : float  largest |δ − edge| at a switch, relative to the gap width
    n_references : int  eigen-decompositions made
    setup_s : float     wall time [s] of the decompositions and tables
    settled_at : float or None  instant [s] from which every element stays inside its gap for good (the
        rest of the run is the closed-form linear motion, no steps); None if that never happened
    """

    n_steps: int = 0
    newton_failures: int = 0
    edge_residual: float = 0.0
    n_references: int = 0
    setup_s: float = 0.0
    settled_at: float | None = None


# ---------------------------------------------------------------------------------------------------------
# compiled kernels

_KMAX = 8                                                   # highest φ_k the tables use (nodes ≤ 8)
_INV_FACT = np.array([1.0 / math.factorial(k) for k in range(60)])


@njit(cache=True)
def phi_functions(z, kmax, out):
    """e^z and φ_1 … φ_kmax of a complex argument, stable for small |z|.

    φ_0 = e^z, φ_{k+1}(z) = (φ_k(z) − 1/k!)/z (φ_1 = (e^z − 1)/z, …).  For
    |z| < 2 the Taylor series φ_kmax = Σ z^m/(m+kmax)! (40 terms, remainder
    < 1e-25) and the stable downward recursion φ_k = 1/k! + z φ_{k+1}; the
    upward recursion otherwise.  Writes out[0] = e^z, out[k] = φ_k(z).
    """
    az = abs(z)
    if az < 2.0:
        # terms for a remainder below 1e-18 relative: |z|^M / M! small
        nterm = 8 if az < 0.02 else (12 if az < 0.15 else (17 if az < 0.6 else 26))
        acc = 0j
        for mm in range(nterm - 1, -1, -1):
            acc = acc * z + _INV_FACT[mm + kmax]
        out[kmax] = acc
        for k in range(kmax - 1, -1, -1):
            out[k] = _INV_FACT[k] + z * out[k + 1]
        return
    out[0] = np.exp(z)
    for k in range(kmax):
        out[k + 1] = (out[k] - _INV_FACT[k]) / z


@njit(cache=True)
def _tables(lam, h, g, w, r, c, lmat, act, arow):
    """Step tables of the exponential Lobatto collocation method for one step length ``h`` [s].

    lam (Nh,) eigenvalues [1/s], g (Nh,) modal constant force, w (Nh, p) modal
    input directions, r (q, Nh) weighted modal readout rows (y = Re(r z)),
    c (S+1,) nodes on [0, 1] with c[0] = 0 and c[S] = 1, lmat (S+1, S+1) the
    inverse Vandermonde matrix (monomial coefficients of the Lagrange basis),
    act the inputs and arow the readout rows to tabulate (the others are 0).

    With the input u(t_n + θh) = Σ_i ℓ_i(θ) U_i the variation-of-constants
    integral is exact: ∫_0^{θh} e^{λ(θh−σ)} (σ/h)^d dσ = h θ^{d+1} d! φ_{d+1}(λθh).
    Returns (e_end, fg_end, re, yg, mm, wk):
    z(t_n + h) = e_end z + fg_end + Σ_i wk[i] U_i,
    y(t_n + c_l h) = Re(re[l−1] z) + yg[l−1] + Σ_i mm[l−1, i] U_i.
    """
    nh = lam.size
    p = w.shape[1]
    q = r.shape[0]
    ns = c.size - 1
    ph = np.empty(_KMAX + 1, np.complex128)
    kk_ = np.empty((ns, ns + 1, nh), np.complex128)         # K_{l,i}(λ)
    ee = np.empty((ns, nh), np.complex128)
    fgl = np.empty((ns, nh), np.complex128)
    gd = np.empty(ns + 1, np.complex128)
    for l in range(ns):
        th = c[l + 1]
        for i in range(nh):
            phi_functions(lam[i] * (th * h), ns + 1, ph)
            ee[l, i] = ph[0]
            fgl[l, i] = th * h * ph[1] * g[i]
            thp = th
            for d in range(ns + 1):
                gd[d] = h * thp * ph[d + 1] / _INV_FACT[d]          # h θ^{d+1} d! φ_{d+1}
                thp *= th
            for j in range(ns + 1):
                s = 0j
                for d in range(ns + 1):
                    s += gd[d] * lmat[d, j]
                kk_[l, j, i] = s
    re = np.zeros((ns, q, nh), np.complex128)
    yg = np.zeros((ns, q))
    mm = np.zeros((ns, ns + 1, q, p))
    for l in range(ns):
        for aa in range(arow.size):
            a = arow[aa]
            for i in range(nh):
                ri = r[a, i]
                re[l, a, i] = ri * ee[l, i]
                yg[l, a] += (ri * fgl[l, i]).real
                for kk in range(act.size):
                    k = act[kk]
                    rw = ri * w[i, k]
                    for j in range(ns + 1):
                        mm[l, j, a, k] += (rw * kk_[l, j, i]).real
    wk = np.zeros((ns + 1, nh, p), np.complex128)
    for j in range(ns + 1):
        for i in range(nh):
            for kk in range(act.size):
                k = act[kk]
                wk[j, i, k] = kk_[ns - 1, j, i] * w[i, k]
    e_end = ee[ns - 1].copy()
    fg_end = fgl[ns - 1].copy()
    return e_end, fg_end, re, yg, mm, wk


@njit(cache=True)
def _inputs(y, u, m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act):
    """u_k = (ρ_j − r_j(δ_j)) · s_k for every input k of element j (y = [δ (m), s (p)])."""
    for k in range(inp_el.size):
        j = inp_el[k]
        rr, _ = _ratio(y[j], lo[j], hi[j], kind[j], k_tot[j], inv_b[j], k_act[j])
        u[k] = (rho[j] - rr) * y[m + k]


@njit(cache=True)
def _readout(r, z, y):
    q, nh = r.shape
    for a in range(q):
        s = 0.0
        for i in range(nh):
            s += r[a, i].real * z[i].real - r[a, i].imag * z[i].imag
        y[a] = s


@njit(cache=True)
def _solve_inplace(a, b):
    """Solve a x = b by Gaussian elimination with partial pivoting; x overwrites b, a is destroyed."""
    n = b.size
    for col in range(n):
        piv = col
        big = abs(a[col, col])
        for i in range(col + 1, n):
            if abs(a[i, col]) > big:
                big = abs(a[i, col])
                piv = i
        if piv != col:
            for j in range(n):
                a[col, j], a[piv, j] = a[piv, j], a[col, j]
            b[col], b[piv] = b[piv], b[col]
        d = a[col, col]
        if d == 0.0:
            continue
        for i in range(col + 1, n):
            f = a[i, col] / d
            if f != 0.0:
                for j in range(col, n):
                    a[i, j] -= f * a[col, j]
                b[i] -= f * b[col]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i] if a[i, i] != 0.0 else 0.0


@njit(cache=True)
def _step(z, y, un, tab, r, m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act, uguess, z_out, y_out, u_out,
          ynod, unod, act, arow):
    """One collocation step from (z, y = Re(r z), un = u(y)) to z_out, y_out, u_out.

    The node inputs U_1 … U_S solve U_l = u(y(c_l)) (Newton, from ``uguess``);
    ynod (S+1, q) and unod (S+1, p) receive the readouts and inputs at the nodes.
    Only the inputs ``act`` can be non-zero (the others belong to elements inside
    their gap with ρ = 0, where u ≡ 0) and only the readout rows ``arow`` are
    evaluated (the δ rows and the active inputs' rows); the other rows of
    y_out/ynod are left as they were.  Returns the number of Newton iterations
    (−1 if it did not converge).
    """
    e_end, fg_end, re, yg, mm, wk = tab
    ns, q, nh = re.shape
    p = un.size
    na = act.size
    nq = arow.size
    nu = ns * na
    y0 = np.empty((ns, q))
    for l in range(ns):
        for aa in range(nq):
            a = arow[aa]
            s = yg[l, a]
            for i in range(nh):
                s += re[l, a, i].real * z[i].real - re[l, a, i].imag * z[i].imag
            for kk in range(na):
                k = act[kk]
                s += mm[l, 0, a, k] * un[k]
            y0[l, a] = s
    uu = uguess                              # (ns, p), updated in place (active columns)
    jac = np.empty((nu, nu))
    res = np.empty(nu)
    dd = np.zeros((na, q))
    yl = np.zeros(q)
    its = -1
    for it in range(12):
        rmax = 0.0
        umax = 0.0
        for l in range(ns):
            for aa in range(nq):
                a = arow[aa]
                s = y0[l, a]
                for j in range(1, ns + 1):
                    for kk in range(na):
                        s += mm[l, j, a, act[kk]] * uu[j - 1, act[kk]]
                yl[a] = s
                ynod[l + 1, a] = s
            # inputs and their derivatives at node l
            for kk in range(na):
                k = act[kk]
                jj = inp_el[k]
                rr, dr = _ratio(yl[jj], lo[jj], hi[jj], kind[jj], k_tot[jj], inv_b[jj], k_act[jj])
                uk = (rho[jj] - rr) * yl[m + k]
                unod[l + 1, k] = uk
                dd[kk, jj] = -dr * yl[m + k]
                dd[kk, m + k] = rho[jj] - rr
                rv = uu[l, k] - uk
                res[l * na + kk] = rv
                rmax = max(rmax, abs(rv))
                umax = max(umax, abs(uk))
            for kk in range(na):
                for j in range(1, ns + 1):
                    for kk2 in range(na):
                        k2 = act[kk2]
                        s = 0.0
                        for aa in range(nq):
                            a = arow[aa]
                            s += dd[kk, a] * mm[l, j, a, k2]
                        jac[l * na + kk, (j - 1) * na + kk2] = (1.0 if (l == j - 1 and kk == kk2) else 0.0) - s
            for kk in range(na):
                dd[kk, inp_el[act[kk]]] = 0.0
                dd[kk, m + act[kk]] = 0.0
        if rmax <= 1e-14 * umax or rmax == 0.0:
            its = it
            break
        _solve_inplace(jac, res)
        dmax = 0.0
        for l in range(ns):
            for kk in range(na):
                uu[l, act[kk]] -= res[l * na + kk]
                dmax = max(dmax, abs(res[l * na + kk]))
        if dmax <= 1e-15 * umax:
            its = it + 1
            break
    for k in range(p):
        unod[0, k] = un[k]
    for a in range(q):
        ynod[0, a] = y[a]
    for i in range(nh):
        s = e_end[i] * z[i] + fg_end[i]
        for kk in range(na):
            k = act[kk]
            s += wk[0, i, k] * un[k]
            for j in range(1, ns + 1):
                s += wk[j, i, k] * uu[j - 1, k]
        z_out[i] = s
    for aa in range(nq):
        a = arow[aa]
        s = 0.0
        for i in range(nh):
            s += r[a, i].real * z_out[i].real - r[a, i].imag * z_out[i].imag
        y_out[a] = s
    for k in range(p):
        u_out[k] = 0.0
    for kk in range(na):
        k = act[kk]
        jj = inp_el[k]
        rr, _ = _ratio(y_out[jj], lo[jj], hi[jj], kind[jj], k_tot[jj], inv_b[jj], k_act[jj])
        u_out[k] = (rho[jj] - rr) * y_out[m + k]
    return its


@njit(cache=True)
def _active(reg, rho, inp_el, m, act, arow):
    """Active inputs (element outside its gap or ρ ≠ 0) and the readout rows to evaluate; returns (na, nq)."""
    na = 0
    for k in range(inp_el.size):
        j = inp_el[k]
        if reg[j] != 0 or rho[j] != 0.0:
            act[na] = k
            na += 1
    for j in range(m):
        arow[j] = j
    for kk in range(na):
        arow[m + kk] = m + act[kk]
    return na, m + na


@njit(cache=True)
def _nudge(z, y, u, dt, lam, g, w, r, m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act, z_out, y_out, u_out):
    """Short step dt [s] (|dt| tiny, either sign) with the input linear in time.

    z(dt) = e^{Λdt} z + dt φ1(Λdt)(g + W u) + dt² φ2(Λdt) W u', u' = (∂u/∂y) y';
    the error is O(dt³ u''), far below round-off for the nudges of a crossing search.
    """
    nh = lam.size
    q = r.shape[0]
    p = u.size
    ph = np.empty(3, np.complex128)
    zd = np.empty(nh, np.complex128)
    for i in range(nh):
        s = lam[i] * z[i] + g[i]
        for k in range(p):
            s += w[i, k] * u[k]
        zd[i] = s
    yd = np.empty(q)
    _readout(r, zd, yd)
    ud = np.empty(p)
    for k in range(p):
        jj = inp_el[k]
        rr, dr = _ratio(y[jj], lo[jj], hi[jj], kind[jj], k_tot[jj], inv_b[jj], k_act[jj])
        ud[k] = -dr * y[m + k] * yd[jj] + (rho[jj] - rr) * yd[m + k]
    for i in range(nh):
        phi_functions(lam[i] * dt, 2, ph)
        f0 = g[i]
        f1 = 0j
        for k in range(p):
            f0 += w[i, k] * u[k]
            f1 += w[i, k] * ud[k]
        z_out[i] = ph[0] * z[i] + dt * ph[1] * f0 + dt * dt * ph[2] * f1
    _readout(r, z_out, y_out)
    _inputs(y_out, u_out, m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act)


@njit(cache=True)
def _rate(j, z, u, rd, ydg, md):
    """δ_j' = Re(r_j Λ z) + Re(r_j g) + Σ_k Re(r_j w_k) u_k."""
    s = ydg[j]
    for i in range(z.size):
        s += rd[j, i].real * z[i].real - rd[j, i].imag * z[i].imag
    for k in range(u.size):
        s += md[j, k] * u[k]
    return s


@njit(cache=True)
def _leaves(d, reg, lo, hi, tol):
    """Edge the element leaves its region through (1 = hi, −1 = lo), or 0."""
    if reg == 0:
        if d > hi + tol:
            return 1
        if d < lo - tol:
            return -1
        return 0
    if reg > 0:
        return 1 if d < hi - tol else 0
    return -1 if d > lo + tol else 0


@njit(cache=True)
def _interp(c, bw, vals, th):
    """Barycentric Lagrange interpolation through (c_i, vals_i) at θ."""
    num = 0.0
    den = 0.0
    for i in range(c.size):
        dth = th - c[i]
        if dth == 0.0:
            return vals[i]
        f = bw[i] / dth
        num += f * vals[i]
        den += f
    return num / den


@njit(cache=True)
def _interp_weights(c, bw, th, f_out):
    """The barycentric factors of :func:`_interp` at a fixed θ: f_out[i] = bw_i/(θ − c_i); returns
    (Σ f_i summed in order, the node index θ falls on or −1) — :func:`_interp_at` then gives
    ``_interp(c, bw, vals, th)`` bit for bit without its divisions."""
    den = 0.0
    for i in range(c.size):
        dth = th - c[i]
        if dth == 0.0:
            return 1.0, i
        f = bw[i] / dth
        f_out[i] = f
        den += f
    return den, -1


@njit(cache=True)
def _interp_at(f, den, hit, vals):
    """:func:`_interp` through ``vals`` at the θ of the factors ``f``, ``den``, ``hit`` (:func:`_interp_weights`)."""
    if hit >= 0:
        return vals[hit]
    num = 0.0
    for i in range(f.size):
        num += f[i] * vals[i]
    return num / den


@njit(cache=True)
def _copy_state(z, y, u, z2, y2, u2):
    for i in range(z.size):
        z2[i] = z[i]
    for a in range(y.size):
        y2[a] = y[a]
    for k in range(u.size):
        u2[k] = u[k]


@njit(cache=True)
def _walk(z, y, u, length, lad, hlad, lam, g, w, r, m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act, act, arow,
          ug, ynod, unod, z_out, y_out, u_out, zs, ys, us):
    """Advance by ``length`` [s] (< hlad[0] · 2) in ladder steps h_0/2^j without crossing checks.

    The binary digits of ``length`` in units of the shortest ladder step pick
    the steps; the rest (< the shortest step) is a :func:`_nudge`.  Returns the
    number of steps taken.
    """
    e_l, fg_l, re_l, yg_l, mm_l, wk_l = lad
    _copy_state(z, y, u, zs, ys, us)
    rem = length
    nsteps = 0
    for j in range(hlad.size):
        hj = hlad[j]
        while rem >= hj * (1.0 - 1e-12):
            for l in range(ug.shape[0]):
                for kk in range(u.size):
                    ug[l, kk] = us[kk]
            _step(zs, ys, us, (e_l[j], fg_l[j], re_l[j], yg_l[j], mm_l[j], wk_l[j]), r, m, inp_el, rho, lo, hi,
                  kind, k_tot, inv_b, k_act, ug, z_out, y_out, u_out, ynod, unod, act, arow)
            _copy_state(z_out, y_out, u_out, zs, ys, us)
            rem -= hj
            nsteps += 1
    if rem > 0.0:
        _nudge(zs, ys, us, rem, lam, g, w, r, m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act, z_out, y_out, u_out)
    else:
        _copy_state(zs, ys, us, z_out, y_out, u_out)
    return nsteps


@njit(cache=True)
def _xi_beyond(vxi, z, nh, state_bound):
    """True if a modal displacement ξ_a = Re(vxi_a · z) is beyond ``state_bound`` (or not finite)."""
    bad = False
    for a in range(vxi.shape[0]):
        s = 0.0
        for i in range(nh):
            s += vxi[a, i].real * z[i].real - vxi[a, i].imag * z[i].imag
        if abs(s) > state_bound or not np.isfinite(s):
            bad = True
    return bad


@njit(cache=True)
def _settled_constants(lam, g, r, rh, vbound, m):
    """The per-reference parts of :func:`_settled`: (stable, g/λ, final δ of the m rows, Σ|rh||g/λ| per
    element, Σ vbound |g/λ|); ``stable`` False (some Re λ ≥ 0): the motion can never be shown to settle."""
    nh = lam.size
    ginf = np.zeros(nh, np.complex128)
    d_inf = np.zeros(m)
    hg = np.zeros(rh.shape[0])
    vg = 0.0
    for i in range(nh):
        if not lam[i].real < 0.0:
            return False, ginf, d_inf, hg, vg
        ginf[i] = g[i] / lam[i]
    for j in range(m):
        for i in range(nh):
            d_inf[j] -= (r[j, i] * ginf[i]).real
    for e in range(rh.shape[0]):
        for i in range(nh):
            hg[e] += abs(rh[e, i]) * abs(ginf[i])
    for i in range(nh):
        vg += vbound[i] * abs(ginf[i])
    return True, ginf, d_inf, hg, vg


@njit(cache=True)
def _settled(z, ginf, d_inf, hg, vg, r, rh, vbound, m, lo, hi, tol, hinge_bound, state_bound, cfac):
    """True if the free motion from z (every element inside its gap, u ≡ 0) stays there for good.

    With every Re λ < 0 (:func:`_settled_constants`) the modal coordinates are
    z_i(τ) = e^{λ_i τ} c_i − g_i/λ_i (c_i = z_i + g_i/λ_i, returned in ``cfac``),
    so each readout lies within Σ_i |r_ai c_i| of its final value for all τ ≥ 0:
    if that band is inside every element's gap (by ``tol``) and the hinge and
    state bounds hold on it, no event can happen any more and the rest of the
    run is the closed form.
    """
    nh = ginf.size
    for i in range(nh):
        cfac[i] = z[i] + ginf[i]
    for j in range(m):
        band = 0.0
        for i in range(nh):
            band += abs(r[j, i] * cfac[i])
        if not (d_inf[j] + band < hi[j] - tol[j] and d_inf[j] - band > lo[j] + tol[j]):
            return False
    for e in range(rh.shape[0]):
        bnd = hg[e]
        for i in range(nh):
            bnd += abs(rh[e, i]) * abs(cfac[i])
        if not bnd <= hinge_bound[e]:
            return False
    bnd = vg
    for i in range(nh):
        bnd += vbound[i] * abs(cfac[i])
    return bnd <= state_bound


@njit(cache=True)
def _fill_settled(t, k, lam, ginf, cfac, z_out, rid_out, rid):
    """Samples k+1 … of the settled free motion z(τ) = e^{λτ} c − g/λ, τ from t[k] (recurrence per sample,
    re-anchored by a direct exponential every 64 samples)."""
    nh = lam.size
    w = cfac.copy()
    est = np.empty(nh, np.complex128)
    dt_prev = -1.0
    for kk in range(k + 1, t.size):
        dt = t[kk] - t[kk - 1]
        if (kk - k) % 64 == 0:
            tau = t[kk] - t[k]
            for i in range(nh):
                w[i] = np.exp(lam[i] * tau) * cfac[i]
        else:
            if dt != dt_prev:
                for i in range(nh):
                    est[i] = np.exp(lam[i] * dt)
                dt_prev = dt
            for i in range(nh):
                w[i] *= est[i]
        for i in range(nh):
            z_out[kk, i] = w[i] - ginf[i]
        rid_out[kk] = rid


@njit(cache=True)
def advance(t, n_sub, ist, fst, z, lam, g, w, r, rd, ydg, md, lad, hlad, c, bw, rh, vbound, vxi,
            m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act, reg, tol, hinge_bound, state_bound,
            z_out, rid_out, rid, same_ref, sw, max_switches):
    """Step over the output grid ``t`` until the end, a crossing or a divergence.

    ``lad`` are the stacked step tables of the lengths ``hlad`` = h, h/2, h/4, …
    (h the standard step): a step that must end at an arbitrary instant (after
    a crossing, at a crossing) is a sum of ladder steps plus a nudge.
    ist (int64): [status, k (last stored sample), i (sub-step reached in
    interval k), element crossed, edge crossed (±1), n_steps, n_newton_fail,
    n_switches, 1 + the sample where the motion settled in the gaps (0: it did not)]; fst (float): [t_current, max edge residual].  Crossings of
    elements whose region does not change the reference (``same_ref``) are
    handled here (switch instants into ``sw``); for the others the loop
    returns with status 1 and z the state at the crossing instant.
    """
    e_l, fg_l, re_l, yg_l, mm_l, wk_l = lad
    nh = lam.size
    q = r.shape[0]
    p = inp_el.size
    ne = rh.shape[0]
    nt = t.size
    ns = c.size - 1
    nl = hlad.size
    h_std = hlad[0]
    k = ist[1]
    isub = ist[2]
    tc = fst[0]
    y = np.empty(q)
    u = np.empty(p)
    y1 = np.empty(q)
    u1 = np.empty(p)
    z1 = np.empty(nh, np.complex128)
    yt = np.empty(q)
    ut = np.empty(p)
    zt = np.empty(nh, np.complex128)
    zs = np.empty(nh, np.complex128)
    ys = np.empty(q)
    us = np.empty(p)
    ynod = np.empty((ns + 1, q))
    unod = np.empty((ns + 1, p))
    ynod_t = np.empty((ns + 1, q))
    unod_t = np.empty((ns + 1, p))
    ug = np.empty((ns, p))
    ug_t = np.empty((ns, p))
    dn = np.empty(ns + 1)
    cfac = np.empty(nh, np.complex128)
    stable, ginf, d_inf, hg, vg = _settled_constants(lam, g, r, rh, vbound, m)
    n_s = 12
    # the fixed interpolation points of the crossing scan (θ = 1/n_s … (n_s − 1)/n_s) and of the
    # predictor (θ = 1 + c_l): their barycentric factors once per call, not per step
    scan_f = np.zeros((n_s - 1, ns + 1))
    scan_den = np.empty(n_s - 1)
    scan_hit = np.empty(n_s - 1, np.int64)
    for cc in range(1, n_s):
        scan_den[cc - 1], scan_hit[cc - 1] = _interp_weights(c, bw, cc / n_s, scan_f[cc - 1])
    pred_f = np.zeros((ns, ns + 1))
    pred_den = np.empty(ns)
    pred_hit = np.empty(ns, np.int64)
    for l in range(ns):
        pred_den[l], pred_hit[l] = _interp_weights(c, bw, 1.0 + c[l + 1], pred_f[l])
    act_buf = np.empty(p, np.int64)
    arow_buf = np.empty(q, np.int64)
    na, nq = _active(reg, rho, inp_el, m, act_buf, arow_buf)
    act = act_buf[:na].copy()
    arow = arow_buf[:nq].copy()
    _readout(r, z, y)
    _inputs(y, u, m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act)
    n_steps = ist[5]
    have_prev = False
    while k < nt - 1:
        nsub = n_sub[k]
        dt = t[k + 1] - t[k]
        t_next = t[k] + (isub + 1) * (dt / nsub) if isub + 1 < nsub else t[k + 1]
        rem = t_next - tc
        if rem > 1e-12 * h_std:
            # the step: the standard one, else the longest ladder step that fits, else a nudge
            jl = -1
            if abs(rem - h_std) <= 1e-9 * h_std:
                jl = 0
            else:
                for j in range(nl):
                    if hlad[j] <= rem * (1.0 + 1e-12):
                        jl = j
                        break
            if jl < 0:
                _nudge(z, y, u, rem, lam, g, w, r, m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act, z1, y1, u1)
                _copy_state(z1, y1, u1, z, y, u)
                tc = t_next
                have_prev = False
            else:
                hs = hlad[jl] if jl > 0 or abs(rem - h_std) > 1e-9 * h_std else rem
                tab = (e_l[jl], fg_l[jl], re_l[jl], yg_l[jl], mm_l[jl], wk_l[jl])
                std = jl == 0
                # predictor: the previous step's input polynomial extrapolated (same step length), else constant
                for l in range(ns):
                    for kk2 in range(p):
                        ug[l, kk2] = u[kk2]
                if have_prev and std:
                    for kk2 in range(p):
                        for i in range(ns + 1):
                            dn[i] = unod[i, kk2]
                        for l in range(ns):
                            ug[l, kk2] = _interp_at(pred_f[l], pred_den[l], pred_hit[l], dn)
                its = _step(z, y, u, tab, r, m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act, ug, z1, y1, u1,
                            ynod, unod, act, arow)
                if its < 0:
                    ist[6] += 1
                n_steps += 1
                have_prev = std
                # ---- did an element leave its region within the step?
                first = -1.0
                prev_c = 0.0
                jc = -1
                ec = 0
                for j in range(m):
                    for i in range(ns + 1):
                        dn[i] = ynod[i, j]
                    prev = 0.0
                    for cc in range(1, n_s + 1):
                        th = cc / n_s
                        d = y1[j] if cc == n_s else _interp_at(scan_f[cc - 1], scan_den[cc - 1],
                                                               scan_hit[cc - 1], dn)
                        e = _leaves(d, reg[j], lo[j], hi[j], tol[j])
                        if e != 0:
                            if first < 0.0 or th < first:
                                first = th
                                jc = j
                                ec = e
                                prev_c = prev
                            break
                        prev = th
                crossed = False
                if jc >= 0:
                    edge = hi[jc] if ec > 0 else lo[jc]
                    for i in range(ns + 1):
                        dn[i] = ynod[i, jc]
                    # root of the interpolant in the bracket
                    bl, bh = prev_c, first
                    for it in range(60):
                        mid = 0.5 * (bl + bh)
                        dm = _interp(c, bw, dn, mid)
                        inside = (dm - edge) * ec < 0.0 if reg[jc] == 0 else (dm - edge) * ec > 0.0
                        if inside:
                            bl = mid
                        else:
                            bh = mid
                    tau = 0.5 * (bl + bh) * hs
                    # Newton on the true δ(τ) − edge: ladder walks of length τ from the step's start,
                    # nudges once the correction is below 1e-3 of the step
                    end_leaves = _leaves(y1[jc], reg[jc], lo[jc], hi[jc], tol[jc]) != 0
                    scale = max(abs(edge), hi[jc] - lo[jc], 1e-300)
                    full = True
                    done = False
                    for it in range(12):
                        if full:
                            n_steps += _walk(z, y, u, tau, lad, hlad, lam, g, w, r, m, inp_el, rho, lo, hi, kind,
                                             k_tot, inv_b, k_act, act, arow, ug_t, ynod_t, unod_t, zt, yt, ut,
                                             zs, ys, us)
                        res = yt[jc] - edge
                        if abs(res) <= 1e-13 * scale:
                            done = True
                            break
                        sl = _rate(jc, zt, ut, rd, ydg, md)
                        if sl == 0.0:
                            break
                        dtn = -res / sl
                        if abs(dtn) <= 1e-3 * hs and 0.0 < tau + dtn:
                            _nudge(zt, yt, ut, dtn, lam, g, w, r, m, inp_el, rho, lo, hi, kind, k_tot, inv_b,
                                   k_act, zs, ys, us)
                            _copy_state(zs, ys, us, zt, yt, ut)
                            tau += dtn
                            full = False
                        else:
                            tau = min(max(tau + dtn, 1e-6 * hs), hs)
                            full = True
                    if not done and end_leaves and abs(yt[jc] - edge) > 1e-6 * scale:
                        # Newton did not settle (seen at t = 0 with every surface in freeplay): bisection on
                        # the true solution, the step's start inside the region and its end outside
                        bl, bh = 0.0, hs
                        for it in range(80):
                            mid = 0.5 * (bl + bh)
                            n_steps += _walk(z, y, u, mid, lad, hlad, lam, g, w, r, m, inp_el, rho, lo, hi, kind,
                                             k_tot, inv_b, k_act, act, arow, ug_t, ynod_t, unod_t, zt, yt, ut,
                                             zs, ys, us)
                            dm = yt[jc]
                            tau = mid
                            if abs(dm - edge) <= 1e-13 * scale:
                                break
                            if bh - bl <= 1e-15 * hs:
                                # the bracket has collapsed: the crossing time is located to rounding (the
                                # element sat at its edge at the step's start); switch there
                                done = True
                                break
                            inside = (dm - edge) * ec < 0.0 if reg[jc] == 0 else (dm - edge) * ec > 0.0
                            if inside:
                                bl = mid
                            else:
                                bh = mid
                    ok = done or (end_leaves and abs(yt[jc] - edge) <= 1e-6 * scale)
                    if ok:
                        fst[1] = max(fst[1], abs(yt[jc] - edge) / max(hi[jc] - lo[jc], 1e-300))
                        crossed = True
                    elif end_leaves:
                        ist[0] = 3                     # crossing search failed
                        ist[5] = n_steps
                        return
                    # else: a graze of the interpolant the true solution does not make: keep the step
                if crossed:
                    tsw = tc + tau
                    if not same_ref[jc]:
                        for i in range(nh):
                            z[i] = zt[i]
                        fst[0] = tsw
                        ist[0] = 1
                        ist[1] = k
                        ist[2] = isub
                        ist[3] = jc
                        ist[4] = ec
                        ist[5] = n_steps
                        return
                    # switch here: same reference, only the region (and the law's branch) changes
                    nsw = ist[7]
                    if nsw < sw.size:
                        sw[nsw] = tsw
                    ist[7] = nsw + 1
                    reg[jc] = ec if reg[jc] == 0 else 0
                    _copy_state(zt, yt, ut, z, y, u)
                    na, nq = _active(reg, rho, inp_el, m, act_buf, arow_buf)
                    act = act_buf[:na].copy()
                    arow = arow_buf[:nq].copy()
                    _readout(r, z, y)
                    _inputs(y, u, m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act)
                    tc = tsw
                    have_prev = False
                    if nsw + 1 > max_switches:
                        ist[0] = 4
                        ist[1] = k
                        ist[5] = n_steps
                        fst[0] = tsw
                        return
                    if _xi_beyond(vxi, z, nh, state_bound):
                        ist[0] = 5
                        ist[1] = k
                        ist[5] = n_steps
                        fst[0] = tsw
                        return
                    continue
                _copy_state(z1, y1, u1, z, y, u)
                tc = tc + hs if t_next - (tc + hs) > 1e-12 * h_std else t_next
        else:
            tc = t_next
        if tc < t_next:
            continue
        isub += 1
        if isub >= nsub:
            isub = 0
            k += 1
            tc = t[k]
            for i in range(nh):
                z_out[k, i] = z[i]
            rid_out[k] = rid
            # divergence checks on the sample (hinges, then a bound on max |ξ|)
            bad = False
            for e in range(ne):
                s = 0.0
                for i in range(nh):
                    s += rh[e, i].real * z[i].real - rh[e, i].imag * z[i].imag
                if abs(s) > hinge_bound[e] or not np.isfinite(s):
                    bad = True
            if not bad:
                bnd = 0.0
                for i in range(nh):
                    bnd += vbound[i] * abs(z[i])
                if bnd > state_bound or not np.isfinite(bnd):
                    bad = _xi_beyond(vxi, z, nh, state_bound)
            if bad:
                ist[0] = 2
                ist[1] = k
                ist[2] = 0
                ist[5] = n_steps
                fst[0] = tc
                return
            # every element inside its gap (u ≡ 0, the motion is the exact linear one): once it can
            # never leave, the remaining samples are the closed form (no more steps)
            if stable and na == 0 and k < nt - 1 and _settled(z, ginf, d_inf, hg, vg, r, rh, vbound, m, lo, hi,
                                                              tol, hinge_bound, state_bound, cfac):
                _fill_settled(t, k, lam, ginf, cfac, z_out, rid_out, rid)
                ist[8] = k + 1                   # settled at sample k (0: not settled)
                k = nt - 1
                tc = t[k]
                break
    ist[0] = 0
    ist[1] = k
    ist[2] = 0
    ist[5] = n_steps
    fst[0] = tc


# ---------------------------------------------------------------------------------------------------------
# set-up (numpy)


def lobatto_nodes(count: int):
    """Gauss–Lobatto nodes on [0, 1], the inverse Vandermonde matrix and barycentric weights.

    ``count`` nodes (3 … 8) including both ends: the interior ones are the roots
    of P'_{count−1}.  Collocation on them has classical order 2·count − 2.
    """
    if not 3 <= count <= _KMAX:
        raise ValueError(f"nodes must be in 3..{_KMAX}, got {count}")
    s = count - 1
    inner = np.polynomial.legendre.Legendre.basis(s).deriv().roots().real
    c = np.concatenate([[0.0], np.sort(0.5 * (inner + 1.0)), [1.0]])
    lmat = np.linalg.inv(np.vander(c, increasing=True))
    bw = np.array([1.0 / np.prod([c[i] - c[j] for j in range(c.size) if j != i]) for i in range(c.size)])
    return np.ascontiguousarray(c), np.ascontiguousarray(lmat), np.ascontiguousarray(bw)


class _Reference:
    """Eigen-decomposition and tables of one reference matrix A_ref (one per distinct ρ vector)."""

    def __init__(self, a, rows_nl, rows_s, rows_all, b_dir, f, n, h_std, c, lmat):
        # one of each conjugate pair: x = Re(vw z), z = vinv x (weight 2 on pairs in vw)
        lam, vw, vinv, cond = diagonalize(a)
        self.cond = float(cond)
        self.lam = np.ascontiguousarray(lam)
        self.vw = vw
        self.vinv = np.ascontiguousarray(vinv)
        # x = Re(vw z) = [Re vw, −Im vw] [Re z; Im z]; the real modes have Im z = 0 (dropped)
        self.cplx = np.flatnonzero(self.lam.imag != 0.0)
        # x rows from z rows: x = Re z @ re_rows + Im z[cplx] @ im_rows
        self.re_rows = np.ascontiguousarray(self.vw.real.T)
        self.im_rows = np.ascontiguousarray(-self.vw.imag[:, self.cplx].T)
        self.g = np.ascontiguousarray(self.vinv @ f)
        self.w = np.ascontiguousarray((self.vinv @ b_dir).reshape(self.lam.size, b_dir.shape[1]))
        rr = np.vstack([rows_nl, rows_s]).reshape(-1, a.shape[0])
        self.r = np.ascontiguousarray(rr @ self.vw)
        m = rows_nl.shape[0]
        self.rd = np.ascontiguousarray(self.r[:m] * self.lam)
        self.ydg = np.ascontiguousarray((self.r[:m] @ self.g).real)
        self.md = np.ascontiguousarray((self.r[:m] @ self.w).real.reshape(m, self.w.shape[1]))
        self.rh = np.ascontiguousarray(rows_all @ self.vw)
        self.vxi = np.ascontiguousarray(self.vw[:n])
        self.vbound = np.ascontiguousarray(np.abs(self.vxi).max(axis=0) * (1 + 1e-12))
        act, arow = np.arange(self.w.shape[1]), np.arange(self.r.shape[0])
        self.hlad = h_std / 2.0 ** np.arange(LADDER)
        tabs = [_tables(self.lam, float(hj), self.g, self.w, self.r, c, lmat, act, arow) for hj in self.hlad]
        self.lad = tuple(np.ascontiguousarray(np.stack([tb[i] for tb in tabs])) for i in range(6))

    def to_modal(self, x):
        return self.vinv @ x

    def to_state(self, z):
        return (self.vw @ z).real


def integrate_exponential(ss: StateSpace, x0: np.ndarray, t: np.ndarray, formulation: str,
                          hinge_bound: np.ndarray, state_bound: float, max_switches: int,
                          max_step: float = DEFAULT_MAX_STEP, outside_ratio: float | None = None,
                          nodes: int = DEFAULT_NODES,
                          **_ignored) -> ExponentialRun:
    """Integrate over the output grid ``t`` with an exponential Runge–Kutta method.

    Parameters
    ----------
    ss : StateSpace
    x0 : ndarray (N,)
        Initial state [ξ, ξ', lag states] at ``t[0]``.
    t : ndarray (nt,)
        Output instants [s], increasing.
    formulation : {"equivalent-stiffness", "offset-moment"}
        For concentrated (bush) elements both give the same piecewise-linear
        restoring force, which is what is integrated; "offset-moment" is
        accepted only for bush elements.
    hinge_bound : ndarray (n_el,)
        |δ_e| [rad] beyond which the run is declared diverged and stopped.
    state_bound : float
        Max |ξ| [modal units] beyond which the run is declared diverged.
    max_switches : int
        Cap on the number of edge crossings.
    max_step : float
        Longest step [s]; every output interval is split into equal steps no
        longer than this.
    outside_ratio : float, optional
        Frozen stiffness ratio ρ of the reference system outside the gap
        (inside it is 0).  Default: 1 for a bush (exact), 0 for an actuator.
    nodes : int
        Gauss–Lobatto nodes per step (3 … 8), order 2·nodes − 2.
    **_ignored
        ``method``, ``rtol``, ``atol``, ``force`` … of :func:`.general.integrate_rk`
        are accepted and ignored, except ``force``, which must be None.

    Returns
    -------
    ExponentialRun
        States on the grid up to the end, the divergence sample or the switch
        cap, and the switching instants [s].

    Raises
    ------
    NotDiagonalizableError
        If a reference matrix is (nearly) defective; the caller falls back to RK.
    """
    if _ignored.get("force") is not None:
        raise ValueError("integrate_exponential does not take a time-varying force; use integrate_rk")
    if formulation == "offset-moment":
        check_concentrated(ss, "the offset-moment formulation")
    elif formulation != "equivalent-stiffness":
        raise ValueError(f"unknown formulation {formulation!r}")
    if not (np.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be > 0 s, got {max_step}")
    tic = time.perf_counter()
    els = ss.model.elements
    ne = len(els)
    n = ss.n_modes
    ns = ss.n_states
    t = np.asarray(t, float)
    x0 = np.asarray(x0, float)
    rows = ss.hinge_rows()
    bands = np.array([freeplay_band(e.freeplay_rad, e.gap_center_rad) for e in els]).reshape(ne, 2)
    b_f = ss.b_force
    lin = [i for i in range(ne) if bands[i][1] <= bands[i][0]]
    nonlin = [i for i in range(ne) if i not in lin]
    m = len(nonlin)
    a_lin = ss.a_free.copy()
    for i in lin:
        a_lin[:, :n] -= b_f @ (els[i].gk * float(element_stiffness_ratio(els[i], 1.0)))
    f = b_f @ preload_force(ss)

    # low-rank factors GK_j = Σ_k a_k σ_k b_kᵀ → input directions B_f a_k σ_k, readouts b_kᵀ ξ
    dirs, srows, inp_el = [], [], []
    for j, i in enumerate(nonlin):
        uu, sv, vt = np.linalg.svd(els[i].gk)
        keep = sv > 1e-12 * max(sv[0], 1e-300)
        for kk in np.flatnonzero(keep):
            dirs.append(b_f @ (uu[:, kk] * sv[kk]))
            row = np.zeros(ns)
            row[:n] = vt[kk]
            srows.append(row)
            inp_el.append(j)
    p = len(inp_el)
    b_dir = np.array(dirs).T.reshape(ns, p)
    rows_s = np.array(srows).reshape(p, ns)
    rows_nl = rows[nonlin].reshape(m, ns)
    gk_nl = [els[i].gk for i in nonlin]

    kind = np.array([0 if els[i].kind == "bush" else 1 for i in nonlin], dtype=np.int64)
    lo = np.array([bands[i][0] for i in nonlin], float)
    hi = np.array([bands[i][1] for i in nonlin], float)
    k_act = np.array([float(els[i].stiffness) for i in nonlin], float)
    k_tot = np.array([series_stiffness(els[i].stiffness, els[i].backup_main, els[i].backup_cs) for i in nonlin])
    inv_b = np.array([backup_compliance(els[i].backup_main, els[i].backup_cs) for i in nonlin])
    if outside_ratio is None:
        rho_out = np.array([1.0 if k == 0 else 0.0 for k in kind])
    else:
        rho_out = np.full(m, float(outside_ratio))
    c, lmat, bw = lobatto_nodes(nodes)
    tol = 1e-11 * np.maximum(hi - lo, 1e-300)
    inp_el = np.array(inp_el, dtype=np.int64)

    # sub-steps per output interval
    nt = t.size
    dts = np.diff(t)
    if np.any(dts <= 0):
        raise ValueError("t must be increasing")
    n_sub = np.maximum(1, np.ceil(dts / max_step - 1e-9)).astype(np.int64)
    h_all = dts / n_sub if nt > 1 else np.array([max_step])
    h_std = float(np.median(h_all)) if nt > 1 else max_step

    refs: list[_Reference] = []
    ref_of: dict[tuple, int] = {}

    def reference(region) -> int:
        rho = tuple(0.0 if region[j] == 0 else float(rho_out[j]) for j in range(m))
        if rho not in ref_of:
            a = a_lin.copy()
            for j in range(m):
                if rho[j]:
                    a[:, :n] -= rho[j] * (b_f @ gk_nl[j])
            # the runs of a flight point with the same stiffness configuration share it (.shared)
            parts = (a, rows_nl, rows_s, rows, b_dir, f, int(n), float(h_std), c, lmat)
            refs.append(shared.lookup("exponential", parts, lambda: _Reference(*parts)))
            ref_of[rho] = len(refs) - 1
        return ref_of[rho]

    x_rows = np.empty((nt, ns))                  # states by sample; run.x is its transpose (a view)
    x_rows[0] = x0
    run = ExponentialRun(t=t, x=x_rows.T)
    d0 = rows @ x0
    if np.any(np.abs(d0) > hinge_bound) or np.max(np.abs(x0[:n]), initial=0.0) > state_bound:
        run.diverged_at = float(t[0])
        run.t, run.x = t[:1], run.x[:, :1]
        return run
    reg = np.array([int(1 if d0[i] > hi[j] else (-1 if d0[i] < lo[j] else 0)) for j, i in enumerate(nonlin)],
                   dtype=np.int64)
    rid = reference(reg)
    ref = refs[rid]
    z = np.ascontiguousarray(ref.to_modal(x0))
    z_out = np.empty((nt, ns), complex)          # by sample (rows: sequential writes in the loop)
    z_out[0, :ref.lam.size] = z
    rid_out = np.zeros(nt, dtype=np.int64)
    ist = np.zeros(9, dtype=np.int64)
    fst = np.array([float(t[0]), 0.0])
    hb = np.asarray(hinge_bound, float).reshape(ne)
    same_ref = np.ascontiguousarray(rho_out == 0.0)
    sw = np.empty(max(int(max_switches), 0) + 1)
    run.setup_s = time.perf_counter() - tic
    k_end = nt - 1
    while True:
        rho = np.array([0.0 if reg[j] == 0 else rho_out[j] for j in range(m)])
        advance(t, n_sub, ist, fst, z, ref.lam, ref.g, ref.w, ref.r, ref.rd, ref.ydg, ref.md, ref.lad, ref.hlad,
                c, bw, ref.rh, ref.vbound, ref.vxi, m, inp_el, rho, lo, hi, kind, k_tot, inv_b, k_act, reg,
                tol, hb, float(state_bound), z_out, rid_out, rid, same_ref, sw, int(max_switches))
        status = int(ist[0])
        k_end = int(ist[1])
        if status == _DIVERGED:
            run.diverged_at = float(t[k_end])
            break
        if status == _DONE:
            break
        if status == _SEARCH_FAILED:
            raise EdgeSearchError(f"edge crossing not located near t = {float(fst[0]):.6g} s")
        t_s = float(fst[0])
        if status == _MAX_SWITCHES:
            run.stopped = f"stopped after {max_switches} switches (chattering?) at t = {t_s:.6g} s"
            break
        if status == _DIVERGED_AT_SWITCH:
            run.diverged_at = t_s
            break
        # crossing that changes the reference: switch the element's region and map z through x
        nsw = int(ist[7])
        if nsw < sw.size:
            sw[nsw] = t_s
        ist[7] = nsw + 1
        if nsw + 1 > max_switches:
            run.stopped = f"stopped after {max_switches} switches (chattering?) at t = {t_s:.6g} s"
            break
        j, e = int(ist[3]), int(ist[4])
        reg[j] = e if reg[j] == 0 else 0
        x_s = ref.to_state(z)
        if np.abs(x_s[:n]).max() > state_bound:
            run.diverged_at = t_s
            break
        new = reference(reg)
        if new != rid:
            rid, ref = new, refs[new]
            z = np.ascontiguousarray(ref.to_modal(x_s))
        ist[0] = 0
    run.switch_times = sw[:min(int(ist[7]), sw.size)].tolist()
    run.edge_residual = float(fst[1])
    run.n_steps = int(ist[5])
    run.settled_at = float(t[int(ist[8]) - 1]) if ist[8] > 0 else None
    run.newton_failures = int(ist[6])
    run.n_references = len(refs)
    # states on the grid: blocks of CHUNK samples, one pair of real products per reference in a block
    kk = k_end + 1
    for b in range(1, kk, CHUNK):
        e = min(b + CHUNK, kk)
        ids = np.unique(rid_out[b:e])
        for r_id in ids:
            rf = refs[r_id]
            sel = slice(b, e) if ids.size == 1 else np.flatnonzero(rid_out[b:e] == r_id) + b
            zz = z_out[sel, :rf.lam.size]
            x_rows[sel] = zz.real @ rf.re_rows + zz.imag[:, rf.cplx] @ rf.im_rows
    if kk < nt:
        run.t, run.x = t[:kk], run.x[:, :kk]
    if run.diverged_at is None and run.x.shape[1] > 1:
        xs = np.abs(run.x[:n]).max(axis=0)
        if xs.max() > state_bound:
            kb = int(np.argmax(xs > state_bound))
            run.diverged_at = float(t[kb])
            run.t, run.x = t[:kb + 1], run.x[:, :kb + 1]
    run.n_rhs = (nodes - 1) * run.n_steps
    return run
