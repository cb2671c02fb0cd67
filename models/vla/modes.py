"""Mode descriptions, the fictitious-mass basis and its verification.

Fictitious masses (methodology §6, thesis 4.1.5): a large axial mass at both
ends of every actuator rod (actuator variant) or a large rotary inertia about
the hinge line at the control-surface side of every bush (bush variant), all
surfaces at once.  The modes Φ_f of (M + M_f, K_nominal) are kept; with
GM = Φ_fᵀ M Φ_f and GK = Φ_fᵀ K_desired Φ_f the reduced eigenproblem gives
the modes of any stiffness variant (Φ_b = Φ_f x_b, eq. 4.21), which are
checked against direct solutions (thesis Tables 4.9-4.16).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.linalg import eigh

from models.fem import solve_modes
from models.fem.eigen import frequencies_hz, modal_assurance, pair_modes

from .geometry import ACTUATED_SURFACES, CUTOFF_HZ
from .structure import VlaFe

__all__ = ["add_fictitious_masses", "describe_modes", "symmetry", "reduced_modes", "StiffnessVariant",
           "fm_check", "VARIANTS", "element_matrices"]

RIGID_HZ = 1.0
#: Stiffness variants of the check (thesis Tables 4.9-4.16): surfaces made free.
VARIANTS = {
    "nominal": (),
    "elevator-free": ("elevator",),
    "rudder-free": ("rudder",),
    "ailerons-free": ("aileron_left", "aileron_right"),
}

_PAIRED = ("wing", "aileron", "flap", "HT", "elevator")


def add_fictitious_masses(vf: VlaFe) -> None:
    """Add the fictitious masses of the variant (group ``"fm"``)."""
    p, fe = vf.params, vf.fe
    for s in ACTUATED_SURFACES:
        c = vf.controls[s]
        if vf.variant == "actuator":
            for g in (c.horn_tip, c.hard_point):
                fe.add_fictitious_mass("fm", g, p.fm_actuator_kg, c.rod_axis, rotational=False)
        else:
            fe.add_fictitious_mass("fm", c.act_cs, p.fm_bush_kgm2, c.axis, rotational=True)


def element_matrices(vf: VlaFe, T) -> dict:
    """Surface → reduced stiffness Tᵀ K_elem T of its nonlinear element."""
    out = {}
    for s in ACTUATED_SURFACES:
        K = vf.fe.global_matrix("K", only=set(vf.element_groups(s)))
        out[s] = (T.T @ K @ T).tocsr()
    return out


def _label(vf: VlaFe, group: str, part: str) -> str:
    base = group.split("_")[0]
    if group.endswith(("_rod", "_horn", "_bracket", "_bush", "_lock")):
        return f"{base} rotation"
    if base in ("aileron", "flap", "elevator", "rudder"):
        if part == "torsion":
            return f"{base} rotation"
        # a hinged surface bends with its main surface
        return {"aileron": "wing", "flap": "wing", "elevator": "HT", "rudder": "VT"}[base] + \
            (" bending" if part == "bend_y" else " in-plane bending")
    names = {"wing": "wing", "htail": "HT", "vtail": "VT"}
    if base in names:
        nm = names[base]
        return {"bend_y": f"{nm} bending", "bend_z": f"{nm} in-plane bending", "torsion": f"{nm} torsion",
                "axial": f"{nm} in-plane bending"}[part]
    if base == "fuselage":
        return {"bend_y": "fuselage lateral bending", "bend_z": "fuselage vertical bending",
                "torsion": "fuselage torsion", "axial": "fuselage axial"}[part]
    return base


def symmetry(vf: VlaFe, u_full: np.ndarray, M_full) -> np.ndarray:
    """Mass-weighted symmetry coefficient per mode: +1 symmetric, −1 antisymmetric about the xz-plane."""
    fe = vf.fe
    S = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    perm = np.arange(fe.n_dof)
    sign = np.zeros(fe.n_dof)
    for g, gm in vf.mirror.items():
        perm[fe.dofs(g)] = fe.dofs(gm)
        sign[fe.dofs(g)] = S
    um = sign[:, None] * u_full[perm]
    num = np.einsum("ij,ij->j", u_full, M_full @ um)
    den = np.einsum("ij,ij->j", u_full, M_full @ u_full)
    return num / np.where(den > 0, den, 1.0)


def describe_modes(vf: VlaFe, u_full: np.ndarray, freqs_hz, M_full, share: float = 0.2) -> list[str]:
    """Automatic description of each mode from its strain-energy distribution."""
    fe = vf.fe
    sym = symmetry(vf, u_full, M_full)
    energies = []
    for el in fe.elements:
        if el.matrix != "K":
            continue
        d = fe.element_dofs(el)
        ue = u_full[d]
        for part, K in el.parts.items():
            energies.append((_label(vf, el.group, part), 0.5 * np.einsum("ij,ik,kj->j", ue, K, ue)))
    labels = sorted({lab for lab, _ in energies})
    E = np.zeros((len(labels), u_full.shape[1]))
    for lab, e in energies:
        E[labels.index(lab)] += e
    out = []
    for j, f in enumerate(freqs_hz):
        if abs(f) < RIGID_HZ:
            tot = E[:, j].sum()
            out.append("rigid body" if tot < 1e-6 * max(E.sum(axis=0).max(), 1e-300)
                       else "rigid body / free surface")
            continue
        frac = E[:, j] / E[:, j].sum()
        idx = [i for i in np.argsort(-frac) if frac[i] >= share][:3] or [int(np.argmax(frac))]
        words = []
        for i in idx:
            w = labels[i]
            if w.split()[0] in _PAIRED:
                w = ("symmetric " if sym[j] > 0.5 else "antisymmetric " if sym[j] < -0.5 else "") + w
            words.append(w)
        out.append(" + ".join(words))
    return out


def reduced_modes(gm: np.ndarray, gk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigen-solution of (GK, GM) (thesis eq. 4.20): ω² ascending and x_b (GM-normalised)."""
    w2, x = eigh(0.5 * (gk + gk.T), 0.5 * (gm + gm.T))
    return w2, x


@dataclass
class StiffnessVariant:
    """Direct vs fictitious-mass modes of one stiffness variant.

    ``mac`` is mass-weighted, (φdᵀMφb)²/((φdᵀMφd)(φbᵀMφb)), which does not
    depend on the units of the DOFs; ``mac_unweighted`` is the plain MAC on
    every grid DOF (translations in m and rotations in rad mixed, massless
    grids included).  Rigid-body and free-surface modes (|f| < 1 Hz) are
    compared as a subspace: ``rigid_subspace_mac`` is the smallest squared
    cosine of the principal angles between the direct and the reduced
    zero-frequency subspaces (mass inner product).
    """

    name: str
    direct_hz: np.ndarray
    fm_hz: np.ndarray
    mac: np.ndarray
    mac_unweighted: np.ndarray
    rigid: np.ndarray          # bool: rigid-body / free-surface modes (no frequency error)
    descriptions: list
    rigid_subspace_mac: float = 1.0

    @property
    def error_pct(self) -> np.ndarray:
        """(direct − FM)/direct ·100 [%] (the thesis's sign), NaN for rigid modes."""
        with np.errstate(invalid="ignore", divide="ignore"):
            e = (self.direct_hz - self.fm_hz) / self.direct_hz * 100
        return np.where(self.rigid, np.nan, e)

    @property
    def max_error_pct(self) -> float:
        e = self.error_pct[~self.rigid]
        return float(np.max(np.abs(e))) if e.size else 0.0

    @property
    def min_mac(self) -> float:
        m = self.mac[~self.rigid]
        return float(np.min(m)) if m.size else 1.0

    def as_dict(self) -> dict:
        nan = lambda a: [None if not np.isfinite(v) else float(v) for v in a]
        return {"name": self.name, "direct_hz": self.direct_hz.tolist(), "fm_hz": self.fm_hz.tolist(),
                "error_pct": nan(self.error_pct), "mac": nan(self.mac),
                "mac_unweighted": nan(self.mac_unweighted), "rigid": self.rigid.tolist(),
                "descriptions": self.descriptions, "max_error_pct": self.max_error_pct,
                "min_mac_elastic": self.min_mac,
                "min_mac_unweighted_elastic": float(np.min(self.mac_unweighted[~self.rigid])),
                "rigid_subspace_mac": self.rigid_subspace_mac}


def _subspace_mac(a: np.ndarray, b: np.ndarray, M) -> float:
    """Smallest cos² of the principal angles between span(a) ⊂ span(b)-candidates (M inner product)."""
    if a.shape[1] == 0:
        return 1.0
    if b.shape[1] < a.shape[1]:
        return 0.0
    def orth(x):
        g = x.T @ (M @ x)
        w, v = np.linalg.eigh(0.5 * (g + g.T))
        return x @ (v / np.sqrt(np.maximum(w, 1e-300)))
    qa, qb = orth(a), orth(b)
    s = np.linalg.svd(qa.T @ (M @ qb), compute_uv=False)
    return float(np.min(s[: a.shape[1]]) ** 2)


def fm_check(vf: VlaFe, asm, K_free, K_elem: dict, phi_f: np.ndarray, variant: str, free: tuple,
             M_full=None, cutoff_hz: float = CUTOFF_HZ, describe: bool = True,
             n_direct: int = 40) -> StiffnessVariant:
    """Compare the fictitious-mass reduced modes of ``variant`` with direct modes.

    ``phi_f`` (n_q, n) the fictitious-mass basis; ``free`` surfaces with zero
    element stiffness.  Every elastic direct mode up to ``cutoff_hz`` is
    paired with a distinct reduced mode by maximum MAC (see
    :class:`StiffnessVariant` for the MAC definitions).
    """
    K = K_free + sum((K_elem[s] for s in ACTUATED_SURFACES if s not in free), sp.csr_matrix(K_free.shape))
    direct = solve_modes(K, asm.M, n_direct)
    fd = direct.frequencies_hz
    keep = fd <= cutoff_hz
    gm = phi_f.T @ (asm.M @ phi_f)
    gk = phi_f.T @ (K @ phi_f)
    w2, xb = reduced_modes(gm, gk)
    phi_b = phi_f @ xb
    fb = frequencies_hz(w2)
    rigid = np.abs(fd[keep]) < RIGID_HZ
    ref = direct.phi[:, keep]
    el = ~rigid
    fm_hz = np.full(ref.shape[1], np.nan)
    mac = np.full(ref.shape[1], np.nan)
    macu = np.full(ref.shape[1], np.nan)
    idx, m = pair_modes(ref[:, el], phi_b, asm.M)
    fm_hz[el], mac[el] = fb[idx], m
    macu[el] = modal_assurance(asm.T @ ref[:, el], asm.T @ phi_b[:, idx])
    n_rigid = int(rigid.sum())
    zero_b = np.argsort(np.abs(fb))[:n_rigid]
    fm_hz[rigid] = fb[np.sort(zero_b)]
    rs = _subspace_mac(ref[:, rigid], phi_b[:, zero_b], asm.M)
    mac[rigid] = rs
    macu[rigid] = rs
    desc = []
    if describe and M_full is not None:
        desc = describe_modes(vf, asm.T @ ref, fd[keep], M_full)
    return StiffnessVariant(variant, fd[keep], fm_hz, mac, macu, rigid, desc, rs)
