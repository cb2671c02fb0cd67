"""Finite-element model container: grids, grouped elements, constraints, assembly.

Every element belongs to a *group* (a component name such as ``"wing_right"``
or ``"aileron_right"``); :meth:`FeModel.assemble` can scale or drop groups, so
that "control-surface moduli ×10" or "the aileron rod removed" are one call.

Multipoint constraints express a dependent DOF as a linear combination of
other DOFs, ``u_d = Σ c_j u_j`` (chains are resolved).  They come from rigid
links (:meth:`FeModel.add_rbe2`) and hinges (:meth:`FeModel.add_hinge`).
The assembled matrices act on the independent DOFs q: ``u = T q``,
``K_q = Tᵀ K T``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .elements import (beam_mass, beam_stiffness_parts, conm2_mass, rod_stiffness, rotational_spring,
                       skew, spring6_stiffness)

__all__ = ["FeModel", "Element", "Assembly"]


@dataclass
class Element:
    """One element: global matrix blocks on the DOFs of its grids."""

    kind: str                 # "beam", "rod", "spring", "conm2", "fmass", "beam_mass"
    group: str
    grids: tuple
    parts: dict               # name -> (n, n) global matrix (stiffness parts or mass)
    matrix: str = "K"         # "K" or "M"
    props: dict = field(default_factory=dict)


@dataclass
class Assembly:
    """Assembled matrices on the independent DOFs.

    Attributes
    ----------
    K, M : scipy.sparse.csr_matrix, shape (n_q, n_q)
    T : scipy.sparse.csr_matrix, shape (n_dof, n_q)
        Full displacements u = T q.
    """

    K: sp.csr_matrix
    M: sp.csr_matrix
    T: sp.csr_matrix


class FeModel:
    """A 3-D finite-element model with 6 DOFs per grid (SI units)."""

    def __init__(self):
        self.grid_ids: list[int] = []
        self.xyz: list[np.ndarray] = []
        self._index: dict[int, int] = {}
        self.grid_group: dict[int, str] = {}
        self.elements: list[Element] = []
        self.mpc: dict[int, list[tuple[int, float]]] = {}
        self.spc: set[int] = set()

    # ------------------------------------------------------------------ grids
    def add_grid(self, gid: int, xyz, group: str = "") -> int:
        """Add grid ``gid`` at ``xyz`` [m]; returns its id."""
        gid = int(gid)
        if gid in self._index:
            raise ValueError(f"grid {gid} already exists")
        x = np.asarray(xyz, float)
        if x.shape != (3,) or not np.all(np.isfinite(x)):
            raise ValueError(f"grid {gid}: coordinates must be 3 finite numbers, got {xyz}")
        self._index[gid] = len(self.grid_ids)
        self.grid_ids.append(gid)
        self.xyz.append(x)
        self.grid_group[gid] = group
        return gid

    def index(self, gid: int) -> int:
        try:
            return self._index[int(gid)]
        except KeyError:
            raise ValueError(f"unknown grid {gid}") from None

    def x(self, gid: int) -> np.ndarray:
        return self.xyz[self.index(gid)]

    def dofs(self, gid: int) -> np.ndarray:
        """Global DOF indices of grid ``gid`` (6)."""
        i = self.index(gid)
        return np.arange(6 * i, 6 * i + 6)

    @property
    def n_dof(self) -> int:
        return 6 * len(self.grid_ids)

    # --------------------------------------------------------------- elements
    def add_beam(self, group: str, ga: int, gb: int, E: float, G: float, A: float, Iy: float, Iz: float,
                 J: float, orientation=None, rho: float = 0.0, Ip: float | None = None) -> Element:
        """Euler-Bernoulli beam (see :func:`.elements.beam_stiffness_parts`);
        ``rho > 0`` adds its consistent mass (``Ip`` defaults to Iy + Iz)."""
        parts = beam_stiffness_parts(self.x(ga), self.x(gb), E, G, A, Iy, Iz, J, orientation)
        el = Element("beam", group, (ga, gb), parts, "K", dict(E=E, G=G, A=A, Iy=Iy, Iz=Iz, J=J))
        self.elements.append(el)
        if rho > 0:
            mm = beam_mass(self.x(ga), self.x(gb), rho, A, Iy + Iz if Ip is None else Ip, orientation)
            self.elements.append(Element("beam_mass", group, (ga, gb), {"mass": mm}, "M"))
        return el

    def add_rod(self, group: str, ga: int, gb: int, E: float, A: float) -> Element:
        """Axial rod (CROD); ``props['k_axial']`` = EA/L [N/m], ``props['length']`` [m]."""
        K, k = rod_stiffness(self.x(ga), self.x(gb), E, A)
        L = float(np.linalg.norm(self.x(gb) - self.x(ga)))
        el = Element("rod", group, (ga, gb), {"axial": K}, "K",
                     dict(E=E, A=A, k_axial=k, length=L, axis=(self.x(gb) - self.x(ga)) / L))
        self.elements.append(el)
        return el

    def add_spring(self, group: str, ga: int, gb: int, k_local, frame=None) -> Element:
        """6-DOF spring (CBUSH) between two grids, stiffness along ``frame`` rows."""
        el = Element("spring", group, (ga, gb), {"spring": spring6_stiffness(k_local, frame)}, "K",
                     dict(k_local=list(map(float, k_local))))
        self.elements.append(el)
        return el

    def add_rotational_spring(self, group: str, ga: int, gb: int, axis, k: float) -> Element:
        """Rotational spring k [N·m/rad] about ``axis`` between two grids."""
        e = np.asarray(axis, float) / np.linalg.norm(axis)
        el = Element("spring", group, (ga, gb), {"rotation": rotational_spring(e, k)}, "K", dict(k=k, axis=e))
        self.elements.append(el)
        return el

    def add_mass(self, group: str, gid: int, m: float, offset=(0.0, 0.0, 0.0), inertia=None) -> Element:
        """Concentrated mass (CONM2) ``m`` [kg] with CG offset [m] and inertia about the CG [kg·m²]."""
        el = Element("conm2", group, (gid,), {"mass": conm2_mass(m, offset, inertia)}, "M",
                     dict(m=float(m), cg=(self.x(gid) + np.asarray(offset, float)).tolist()))
        self.elements.append(el)
        return el

    def add_fictitious_mass(self, group: str, gid: int, value: float, axis, rotational: bool) -> Element:
        """Fictitious mass ``value`` [kg] along ``axis`` (translation) or
        rotary inertia [kg·m²] about ``axis`` (``rotational``)."""
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"fictitious mass must be > 0, got {value}")
        e = np.asarray(axis, float) / np.linalg.norm(axis)
        M = np.zeros((6, 6))
        s = slice(3, 6) if rotational else slice(0, 3)
        M[s, s] = value * np.outer(e, e)
        el = Element("fmass", group, (gid,), {"mass": M}, "M", dict(value=value, axis=e, rotational=rotational))
        self.elements.append(el)
        return el

    # ------------------------------------------------------------ constraints
    def _add_dep(self, d: int, terms: list[tuple[int, float]]):
        if d in self.mpc:
            raise ValueError(f"DOF {d} (grid {self.grid_ids[d // 6]}, component {d % 6 + 1}) is already dependent")
        self.mpc[d] = [(int(j), float(c)) for j, c in terms if c != 0.0]

    def add_rbe2(self, master: int, slaves) -> None:
        """Rigid links: each slave grid moves rigidly with ``master`` (all 6 DOFs)."""
        xm = self.x(master)
        dm = self.dofs(master)
        for s in np.atleast_1d(slaves):
            ds = self.dofs(int(s))
            S = skew(self.x(int(s)) - xm)         # u_s = u_m + θ_m × r = u_m − S θ_m
            for i in range(3):
                terms = [(dm[i], 1.0)] + [(dm[3 + j], -S[i, j]) for j in range(3)]
                self._add_dep(ds[i], terms)
            for i in range(3):
                self._add_dep(ds[3 + i], [(dm[3 + i], 1.0)])

    def add_hinge(self, main: int, cs: int, axis) -> None:
        """Hinge: grid ``cs`` follows grid ``main`` in every DOF except the
        rotation about ``axis``.  The grids must coincide.

        Raises
        ------
        ValueError
            If ``axis`` has zero length (a hinge line of zero length) or the
            grids do not coincide.
        """
        e = np.asarray(axis, float)
        n = np.linalg.norm(e)
        if not np.isfinite(n) or n <= 1e-12:
            raise ValueError(f"hinge axis (hinge line) must have non-zero length, got {axis}")
        e = e / n
        if np.linalg.norm(self.x(main) - self.x(cs)) > 1e-9:
            raise ValueError(f"hinge grids {main} and {cs} must coincide")
        dm, dc = self.dofs(main), self.dofs(cs)
        for i in range(3):
            self._add_dep(dc[i], [(dm[i], 1.0)])
        k = int(np.argmax(np.abs(e)))
        for i in range(3):
            if i == k:
                continue
            r = e[i] / e[k]          # θc_i − θm_i = r (θc_k − θm_k)
            self._add_dep(dc[3 + i], [(dm[3 + i], 1.0), (dc[3 + k], r), (dm[3 + k], -r)])

    def fix(self, gid: int, components=range(6)) -> None:
        """Single-point constraints: the listed components (0-5) of ``gid`` are zero."""
        d = self.dofs(gid)
        for c in components:
            self.spc.add(int(d[c]))

    # ---------------------------------------------------------------- assembly
    def transformation(self, extra_fixed=()) -> sp.csr_matrix:
        """T (n_dof × n_q) with u = T q, q the independent, unconstrained DOFs."""
        n = self.n_dof
        fixed = set(self.spc) | {int(d) for d in extra_fixed}
        resolved: dict[int, dict[int, float]] = {}

        def resolve(d, stack=()):
            if d in resolved:
                return resolved[d]
            if d in stack:
                raise ValueError(f"circular multipoint constraint at DOF {d}")
            out: dict[int, float] = {}
            for j, c in self.mpc[d]:
                if j in self.mpc:
                    for jj, cc in resolve(j, stack + (d,)).items():
                        out[jj] = out.get(jj, 0.0) + c * cc
                elif j not in fixed:
                    out[j] = out.get(j, 0.0) + c
            resolved[d] = out
            return out

        indep = [d for d in range(n) if d not in self.mpc and d not in fixed]
        col = {d: i for i, d in enumerate(indep)}
        rows, cols, vals = [], [], []
        for d in indep:
            rows.append(d), cols.append(col[d]), vals.append(1.0)
        for d in self.mpc:
            for j, c in resolve(d).items():
                rows.append(d), cols.append(col[j]), vals.append(c)
        return sp.csr_matrix((vals, (rows, cols)), shape=(n, len(indep)))

    def element_dofs(self, el: Element) -> np.ndarray:
        return np.concatenate([self.dofs(g) for g in el.grids])

    def global_matrix(self, which: str = "K", scale: dict | None = None, exclude=(), only=None,
                      kinds=None) -> sp.csr_matrix:
        """Assemble the full (n_dof × n_dof) stiffness ``"K"`` or mass ``"M"``.

        ``scale`` : group → factor; ``exclude`` : groups left out;
        ``only`` : if given, the groups included; ``kinds`` : element kinds included.
        """
        scale = scale or {}
        rows, cols, vals = [], [], []
        for el in self.elements:
            if el.matrix != which or el.group in exclude or (only is not None and el.group not in only):
                continue
            if kinds is not None and el.kind not in kinds:
                continue
            f = scale.get(el.group, 1.0)
            d = self.element_dofs(el)
            mat = sum(el.parts.values())
            r, c = np.meshgrid(d, d, indexing="ij")
            rows.append(r.ravel()), cols.append(c.ravel()), vals.append(f * mat.ravel())
        n = self.n_dof
        if not rows:
            return sp.csr_matrix((n, n))
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))

    def assemble(self, scale: dict | None = None, exclude=(), only=None, mass_exclude=(),
                 extra_fixed=()) -> Assembly:
        """Stiffness and mass on the independent DOFs (see :class:`Assembly`)."""
        T = self.transformation(extra_fixed)
        K = self.global_matrix("K", scale, exclude, only)
        M = self.global_matrix("M", None, tuple(exclude) + tuple(mass_exclude), only)
        return Assembly((T.T @ K @ T).tocsr(), (T.T @ M @ T).tocsr(), T)

    def rigid_body_modes(self, ref=(0.0, 0.0, 0.0)) -> np.ndarray:
        """(n_dof, 6) rigid-body displacement fields about ``ref`` (unit translations, unit rotations)."""
        R = np.zeros((self.n_dof, 6))
        for i, x in enumerate(self.xyz):
            r = x - np.asarray(ref, float)
            R[6 * i:6 * i + 3, 0:3] = np.eye(3)
            R[6 * i:6 * i + 3, 3:6] = -skew(r)
            R[6 * i + 3:6 * i + 6, 3:6] = np.eye(3)
        return R
