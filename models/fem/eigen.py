"""Generalized eigen-solutions K φ = ω² M φ, MAC and mode pairing.

DOFs without mass (zero row and column of M) are condensed out exactly
(their equations are K_sm u_m + K_ss u_s = 0 at every frequency), the rest
is solved densely in shift-inverted form M φ = μ (K + σM) φ, μ = 1/(ω² + σ),
which needs K + σM positive definite but not M (free-free structures,
mechanisms and massless rotations are all fine).

The modes are returned in a canonical form (:func:`canonical_modes`): the
basis of a repeated eigenvalue (the six rigid-body modes of a free-free
structure) and the sign of every mode are fixed by the structure, not by
the rounding of the eigen-solver.  Without it, two builds of the same
structure (BLAS on one or on two threads, another CPU) gave modes of other
signs and another rigid-body basis, and the GAF tables keyed by the modes
were not recognised.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import eigh
from scipy.optimize import linear_sum_assignment

__all__ = ["EigenResult", "solve_modes", "canonical_modes", "mac_matrix", "modal_assurance", "pair_modes", "frequencies_hz",
           "static_solve"]


@dataclass
class EigenResult:
    """Modes of (K, M).

    Attributes
    ----------
    omega2 : (n,) eigenvalues ω² [rad²/s²], ascending.
    phi : (n_q, n) mass-normalised modes (φᵀ M φ = I).
    """

    omega2: np.ndarray
    phi: np.ndarray

    @property
    def frequencies_hz(self) -> np.ndarray:
        return frequencies_hz(self.omega2)


def frequencies_hz(omega2) -> np.ndarray:
    """f = sign(ω²)·√|ω²| / 2π [Hz] (near-zero rigid-body values may be slightly negative)."""
    w2 = np.asarray(omega2, float)
    return np.sign(w2) * np.sqrt(np.abs(w2)) / (2 * np.pi)


def solve_modes(K, M, n_modes: int, shift_hz: float = 1.0) -> EigenResult:
    """Lowest ``n_modes`` modes of K φ = ω² M φ.

    Parameters
    ----------
    K, M : sparse or dense (n, n)
        Symmetric stiffness [N/m…] and mass [kg…]; K + σM must be positive definite.
    n_modes : int
    shift_hz : float
        σ = (2π·shift_hz)² [rad²/s²].
    """
    K = sp.csr_matrix(K)
    M = sp.csr_matrix(M)
    n = K.shape[0]
    mdiag = np.abs(M).sum(axis=1).A.ravel()
    massive = np.flatnonzero(mdiag > 0)
    massless = np.flatnonzero(mdiag == 0)
    if n_modes > massive.size:
        raise ValueError(f"n_modes={n_modes} exceeds the {massive.size} DOFs that carry mass")
    Kmm = K[massive][:, massive].toarray()
    Mmm = M[massive][:, massive].toarray()
    if massless.size:
        Kss = K[massless][:, massless].tocsc()
        Ksm = K[massless][:, massive].toarray()
        try:
            lu = spla.splu(Kss)
        except RuntimeError as exc:
            raise ValueError("massless DOFs form a mechanism (singular stiffness); add stiffness or mass") from exc
        X = lu.solve(Ksm)                     # u_s = −X u_m
        Kc = Kmm - Ksm.T @ X
    else:
        Kc = Kmm
    Kc = 0.5 * (Kc + Kc.T)
    sigma = (2 * np.pi * shift_hz) ** 2
    nm = Kmm.shape[0]
    mu, v = eigh(Mmm, Kc + sigma * Mmm, subset_by_index=[nm - n_modes, nm - 1])
    order = np.argsort(-mu)
    mu, v = mu[order], v[:, order]
    omega2 = 1.0 / mu - sigma
    phi = np.zeros((n, n_modes))
    phi[massive] = v
    if massless.size:
        phi[massless] = -X @ v
    # mass normalisation (eigh(B-orthonormal) normalises w.r.t. K + σM)
    gm = np.einsum("ij,ij->j", phi, M @ phi)
    phi /= np.sqrt(gm)
    return EigenResult(omega2, canonical_modes(omega2, phi, M))


#: eigenvalues closer than this fraction of the largest |ω²| (plus 1e-8 relative) are one repeated value.
#: The rounding of a dense eigen-solve is ~ 1e-16 · max|ω²| (rigid-body ω² of the VLA: |ω²| ≤ 4e-7 rad²/s²
#: with max ω² ≈ 8e5); 1e-9 · max|ω²| (8e-4 rad²/s²) keeps them one cluster but leaves out the
#: fictitious-mass basis's soft modes just above them (0.027 Hz, ω² = 0.029, with the sized control loops).
#: 1e-7 merged those into the rigid-body "eigenspace" and gave the rigid-body modes stiffness (2e-3 … 3e-2
#: N·m instead of 1e-8), so :func:`solver.model.rigid_body_modes` no longer found them.
REPEATED_TOL = 1e-9
_PROBE_SEED = 20261214


def canonical_modes(omega2, phi, M) -> np.ndarray:
    """Mass-normalised modes with a basis fixed by the structure (M-orthonormal columns in, same span out).

    * A repeated eigenvalue (|ω²_i − ω²_j| ≤ ``REPEATED_TOL``·max|ω²| + 1e-8·|ω²|,
      e.g. the rigid-body modes) has any orthonormal basis of its
      eigenspace; the canonical one is the M-orthogonal projection of fixed
      probe vectors onto the eigenspace, M-orthonormalised in order — the
      projector P = Φ_c Φ_cᵀ M does not depend on the basis it is built from.
    * Every mode's sign makes pᵀ M φ > 0 for a fixed probe vector p.

    The probes are pseudo-random vectors of a fixed seed, so (almost surely)
    no mode is orthogonal to them.

    Parameters
    ----------
    omega2 : (n,) eigenvalues [rad²/s²], ascending
    phi : (n_q, n) M-orthonormal modes
    M : (n_q, n_q) mass matrix (sparse or dense)

    Returns
    -------
    ndarray (n_q, n)
    """
    w2 = np.asarray(omega2, float)
    phi = np.array(phi, float)
    nq, n = phi.shape
    if n == 0:
        return phi
    probes = np.random.default_rng(_PROBE_SEED).standard_normal((nq, n + 1))
    mp = M @ probes
    scale = REPEATED_TOL * float(np.max(np.abs(w2)))
    start = 0
    while start < n:
        end = start + 1
        while end < n and abs(w2[end] - w2[end - 1]) <= scale + 1e-8 * abs(w2[end]):
            end += 1
        if end - start > 1:
            pc = phi[:, start:end]
            q = pc @ (pc.T @ mp[:, :end - start])          # projections of the probes onto the eigenspace
            # M-orthonormalise in order (Cholesky of the Gram matrix = Gram–Schmidt)
            g = q.T @ (M @ q)
            c = np.linalg.cholesky(0.5 * (g + g.T))
            phi[:, start:end] = np.linalg.solve(c, q.T).T
        start = end
    signs = np.sign(mp[:, -1] @ phi)
    phi *= np.where(signs == 0, 1.0, signs)
    return phi


def static_solve(K, f) -> np.ndarray:
    """Solve K u = f on the DOFs that have stiffness (the others stay 0)."""
    K = sp.csr_matrix(K)
    f = np.asarray(f, float)
    act = np.flatnonzero(np.abs(K).sum(axis=1).A.ravel() > 0)
    u = np.zeros_like(f)
    u[act] = spla.spsolve(K[act][:, act].tocsc(), f[act])
    return u


def mac_matrix(phi_a, phi_b, weight=None) -> np.ndarray:
    """MAC_ij = (φa_iᵀ W φb_j)² / ((φa_iᵀ W φa_i)(φb_jᵀ W φb_j)); W = I by default."""
    a = np.asarray(phi_a, float)
    b = np.asarray(phi_b, float)
    Wb = b if weight is None else weight @ b
    Wa = a if weight is None else weight @ a
    num = (a.T @ Wb) ** 2
    den = np.outer(np.einsum("ij,ij->j", a, Wa), np.einsum("ij,ij->j", b, Wb))
    return num / np.where(den > 0, den, 1.0)


def modal_assurance(phi_a, phi_b, weight=None) -> np.ndarray:
    """MAC of corresponding columns (diagonal of :func:`mac_matrix`)."""
    return np.diag(mac_matrix(phi_a, phi_b, weight))


def pair_modes(phi_ref, phi_test, weight=None) -> tuple[np.ndarray, np.ndarray]:
    """Pair each reference mode with a distinct test mode maximising total MAC.

    Returns ``(index_into_test, mac)`` for every reference column.
    """
    m = mac_matrix(phi_ref, phi_test, weight)
    r, c = linear_sum_assignment(-m)
    idx = np.empty(m.shape[0], int)
    idx[r] = c
    return idx, m[np.arange(m.shape[0]), idx]
