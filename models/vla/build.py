"""Build the modal part of the VLA model: :func:`build_structure` and :func:`to_modal_model`.

Steps (see ``docs/vla_model.md``): identify the control-loop stiffnesses on
the actuator variant (thesis 4.1.2), build the requested variant (bush
stiffness = the identified total stiffness; flaps locked with
``flap_lock_factor`` × the aileron total), add the fictitious masses, keep
``n_modes`` modes of (M + M_f, K), generalize without M_f, split the
stiffness into the free structure and the nonlinear elements, make the
output rows, and verify the basis against direct solutions of four
stiffness variants.  The result is cached on disk (``$FREEPLAY_CACHE`` or
``~/.cache/freeplay``), keyed by every parameter and :data:`CODE_VERSION`.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from models.fem import solve_modes
from solver.files import atomic_file
from solver.model import GafTable, ModalModel, NonlinearElement, OutputRow

from .control_loop import identify_backups
from .geometry import (ACTUATED_SURFACES, CONTROL_SURFACES, CUTOFF_HZ, DEFAULT_ACTUATOR_AREAS_M2, SEAT_GRID,
                       ControlPlanform, Planform, VlaParameters)
from .modes import VARIANTS, add_fictitious_masses, describe_modes, element_matrices, fm_check, reduced_modes
from .structure import VlaFe, build_fe

__all__ = ["CODE_VERSION", "VlaStructure", "build_structure", "to_modal_model", "cache_dir", "build_fe_variant",
           "control_loop_tables"]

#: Bumped whenever the model or its numerics change (part of the cache key).
CODE_VERSION = "vla-2"   # 2: canonical modes (models.fem.canonical_modes)


@dataclass
class VlaStructure:
    """The structural modal model of the VLA (see ``models.vla`` for the interface)."""

    variant: str
    n_modes: int
    areas: dict
    grid_ids: np.ndarray
    grid_xyz: np.ndarray
    phi: np.ndarray
    frequencies_fm_hz: np.ndarray
    gm: np.ndarray
    gk_free: np.ndarray
    elements: list
    outputs: list
    mode_names: list
    mode_descriptions: list
    nominal_modes: list
    beam_lines: dict
    planforms: dict
    control_loop: dict
    loop_tables: dict
    fm_checks: dict
    hinge_axes: dict
    meta: dict = field(default_factory=dict)

    @property
    def grids(self) -> dict:
        """Grid id → xyz [m]."""
        return {int(g): self.grid_xyz[i] for i, g in enumerate(self.grid_ids)}

    @property
    def grid_dofs(self) -> np.ndarray:
        """(n_grids, 6) indices of each grid's DOFs in the rows of :attr:`phi`."""
        return 6 * np.arange(len(self.grid_ids))[:, None] + np.arange(6)[None, :]

    def grid_index(self, grid_ids) -> np.ndarray:
        pos = {int(g): i for i, g in enumerate(self.grid_ids)}
        try:
            return np.array([pos[int(g)] for g in np.atleast_1d(grid_ids)], int)
        except KeyError as exc:
            raise ValueError(f"unknown grid {exc.args[0]}") from None

    def grid_modes(self, grid_ids) -> np.ndarray:
        """(n_grids, 6, n_modes) displacements [m, rad per modal unit] of ``grid_ids``."""
        idx = self.grid_index(grid_ids)
        return self.phi[self.grid_dofs[idx]]

    @property
    def gk_nominal(self) -> np.ndarray:
        return self.gk_free + sum((e.gk for e in self.elements), np.zeros_like(self.gk_free))

    def element(self, name: str) -> NonlinearElement:
        for e in self.elements:
            if e.name == name:
                return e
        raise KeyError(name)

    def output(self, name: str) -> OutputRow:
        for o in self.outputs:
            if o.name == name:
                return o
        raise KeyError(name)

    def summary(self) -> dict:
        """JSON-ready modal summary (``freeplay model --json``)."""
        return {
            "variant": self.variant, "n_modes": self.n_modes, "actuator_areas_m2": self.areas,
            "cutoff_hz": self.meta.get("cutoff_hz", CUTOFF_HZ), "modes": self.nominal_modes,
            "control_loop_stiffness_nm_per_rad": self.control_loop,
            "fictitious_mass_check": {k: {"max_frequency_error_pct": v["max_error_pct"],
                                          "min_mac": v["min_mac_elastic"]} for k, v in self.fm_checks.items()},
            "mass_kg": self.meta.get("mass_kg"), "build_time_s": self.meta.get("build_time_s"),
        }


def cache_dir() -> Path:
    """``$FREEPLAY_CACHE`` or ``~/.cache/freeplay``."""
    env = os.environ.get("FREEPLAY_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "freeplay"


def _areas(actuator_areas) -> dict:
    a = dict(DEFAULT_ACTUATOR_AREAS_M2)
    if actuator_areas is not None:
        unknown = set(actuator_areas) - set(a)
        if unknown:
            raise ValueError(f"actuator_areas: unknown surfaces {sorted(unknown)}; use {sorted(a)}")
        a.update({k: float(v) for k, v in actuator_areas.items()})
    for k, v in a.items():
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"actuator_areas[{k!r}] must be > 0 m^2, got {v}")
    return a


def control_loop_tables(params: VlaParameters, areas: dict) -> dict:
    """Identification (original and ×10 runs) for every actuated surface at ``areas``."""
    vf = build_fe(params, "actuator", areas)
    return {s: identify_backups(vf, s) for s in ACTUATED_SURFACES}


def build_fe_variant(params: VlaParameters, variant: str, areas: dict, loops: dict | None = None) -> VlaFe:
    """The FE model of ``variant`` with bush stiffnesses and flap locks from the identification."""
    loops = loops or control_loop_tables(params, areas)
    lock = {f"flap_{s}": params.flap_lock_factor * loops[f"aileron_{s}"].total for s in ("left", "right")}
    bush = {s: loops[s].total for s in ACTUATED_SURFACES}
    return build_fe(params, variant, areas, bush_stiffness=bush if variant == "bush" else None, flap_lock=lock)


def _row(vf: VlaFe, surface: str) -> np.ndarray:
    fe, c = vf.fe, vf.controls[surface]
    r = np.zeros(fe.n_dof)
    r[fe.dofs(c.act_cs)[3:]] += c.axis
    r[fe.dofs(c.act_main)[3:]] -= c.axis
    return r


def _compute(params: VlaParameters, variant: str, n_modes: int, areas: dict) -> VlaStructure:
    t0 = time.perf_counter()
    loops = control_loop_tables(params, areas)
    vf = build_fe_variant(params, variant, areas, loops)
    add_fictitious_masses(vf)
    fe = vf.fe
    asm_f = fe.assemble()
    asm = fe.assemble(mass_exclude=("fm",))
    T = asm.T
    K = asm.K
    K_elem = element_matrices(vf, T)
    K_free = K - sum(K_elem.values())
    fm = solve_modes(K, asm_f.M, n_modes)
    Phi = fm.phi
    gm = Phi.T @ (asm.M @ Phi)
    gk_free = Phi.T @ (K_free @ Phi)
    phi_full = T @ Phi
    elements, outputs = [], []
    for s in ACTUATED_SURFACES:
        row = _row(vf, s) @ phi_full
        gk = Phi.T @ (K_elem[s] @ Phi)
        c = vf.controls[s]
        if variant == "bush":
            elements.append(NonlinearElement(s, "bush", vf.bush_stiffness[s], 0.0, gk, row))
        else:
            lp = loops[s]
            elements.append(NonlinearElement(s, "actuator", c.rod_stiffness, 0.0, gk, row,
                                             backup_main=lp.backup_main, backup_cs=lp.backup_cs))
    for s in CONTROL_SURFACES:
        outputs.append(OutputRow(f"hinge_{s}", _row(vf, s) @ phi_full, 0, "rad",
                                 f"{s.replace('_', ' ')} hinge rotation (relative to the main surface)"))
    seat = fe.dofs(SEAT_GRID)
    for i, ax in enumerate("xyz"):
        outputs.append(OutputRow(f"seat_d{ax}", phi_full[seat[i]], 0, "m", f"pilot-seat displacement {ax}"))
    for i, ax in enumerate("xyz"):
        outputs.append(OutputRow(f"seat_a{ax}", phi_full[seat[i]], 2, "m/s^2", f"pilot-seat acceleration {ax}"))
    M_full = fe.global_matrix("M", exclude=("fm",))
    basis_desc = describe_modes(vf, phi_full, fm.frequencies_hz, M_full)
    gk_nom = gk_free + sum(e.gk for e in elements)
    w2, xb = reduced_modes(gm, gk_nom)
    f_nom = np.sign(w2) * np.sqrt(np.abs(w2)) / (2 * np.pi)
    keep = f_nom <= CUTOFF_HZ
    desc = describe_modes(vf, phi_full @ xb[:, keep], f_nom[keep], M_full)
    nominal = [{"frequency_hz": float(max(f, 0.0)) if abs(f) < 1e-3 else float(f), "description": d}
               for f, d in zip(f_nom[keep], desc)]
    checks = {}
    for name, free in VARIANTS.items():
        checks[name] = fm_check(vf, asm, K_free, K_elem, Phi, name, free, M_full).as_dict()
    mass = float(sum(e.props.get("m", 0.0) for e in fe.elements if e.kind == "conm2"))
    cg = sum(e.props["m"] * np.asarray(e.props["cg"]) for e in fe.elements if e.kind == "conm2") / mass
    control = {s: {"actuator": loops[s].original.actuator_stiffness, "backup_main": loops[s].backup_main,
                   "backup_cs": loops[s].backup_cs, "total": loops[s].total} for s in ACTUATED_SURFACES}
    meta = {
        "code_version": CODE_VERSION, "variant": variant, "cutoff_hz": CUTOFF_HZ, "mass_kg": mass,
        "cg_m": cg.tolist(), "parameters": params.as_dict(), "actuator_areas_m2": areas,
        "seat_grid": SEAT_GRID, "flap_lock_nm_per_rad": {s: params.flap_lock_factor * loops[f"aileron_{s[5:]}"].total
                                                           for s in ("flap_left", "flap_right")},
        "fictitious_masses": {"actuator_axial_kg": params.fm_actuator_kg, "bush_rotary_kgm2": params.fm_bush_kgm2},
        "hinge_rotation_sign": "right-hand rotation about the hinge axis (root → tip; elevator left → right; "
                               "rudder bottom → top): trailing edge down for ailerons, flaps, elevator; "
                               "trailing edge to +y for the rudder",
        "sources": "models/vla/geometry.py docstring; thesis 4.1 (Tables 4.2-4.16) for the method and the "
                   "aileron actuator",
        "n_dof": fe.n_dof, "n_independent_dof": int(K.shape[0]),
    }
    meta["build_time_s"] = time.perf_counter() - t0
    return VlaStructure(
        variant=variant, n_modes=n_modes, areas=areas, grid_ids=np.array(fe.grid_ids), grid_xyz=np.array(fe.xyz),
        phi=phi_full, frequencies_fm_hz=fm.frequencies_hz, gm=gm, gk_free=gk_free, elements=elements,
        outputs=outputs, mode_names=[f"fm{i + 1}" for i in range(n_modes)], mode_descriptions=basis_desc,
        nominal_modes=nominal, beam_lines={k: [int(g) for g in v] for k, v in vf.beam_lines.items()},
        planforms=_planforms(vf), control_loop=control,
        loop_tables={s: loops[s].as_dict() for s in ACTUATED_SURFACES}, fm_checks=checks,
        hinge_axes={s: vf.controls[s].axis.tolist() for s in CONTROL_SURFACES}, meta=meta)


def _planforms(vf: VlaFe) -> dict:
    p = vf.params
    out = {}
    for name, pf in vf.planforms.items():
        side = name.split("_")[-1]
        ctr = []
        for cs, spec in p.controls.items():
            if spec.parent != name.split("_")[0]:
                continue
            nm = cs if cs == "elevator" or cs == "rudder" else f"{cs}_{side}"
            ctr.append(ControlPlanform(nm, spec.hinge_fraction, spec.eta_start, spec.eta_end))
        out[name] = replace(pf, controls=tuple(ctr))
    return out


# ---------------------------------------------------------------------- cache
def _source_digest() -> str:
    """Hash of the source of models/vla and models/fem: any code change invalidates the cache
    (CODE_VERSION alone was forgotten once, and a stale cache lost the control-surface beam lines)."""
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for f in sorted(list(here.glob("*.py")) + list((here.parent / "fem").glob("*.py"))):
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _key(params: VlaParameters, variant: str, n_modes: int, areas: dict) -> str:
    doc = json.dumps({"p": params.as_dict(), "v": variant, "n": n_modes, "a": areas, "code": CODE_VERSION,
                      "src": _source_digest()}, sort_keys=True, default=float)
    return hashlib.sha256(doc.encode()).hexdigest()[:20]


def _save(s: VlaStructure, path: Path) -> None:
    header = {
        "variant": s.variant, "n_modes": s.n_modes, "areas": s.areas, "mode_names": s.mode_names,
        "mode_descriptions": s.mode_descriptions, "nominal_modes": s.nominal_modes, "beam_lines": s.beam_lines,
        "planforms": {k: {**{f: getattr(v, f) for f in ("name", "root_le_m", "root_chord_m", "tip_chord_m",
                                                         "span_m", "sweep_le_deg", "dihedral_deg")},
                          "controls": [c.__dict__ for c in v.controls]} for k, v in s.planforms.items()},
        "control_loop": s.control_loop, "loop_tables": s.loop_tables, "fm_checks": s.fm_checks,
        "hinge_axes": s.hinge_axes, "meta": s.meta,
        "elements": [{"name": e.name, "kind": e.kind, "stiffness": e.stiffness,
                      "backup_main": None if np.isinf(e.backup_main) else e.backup_main,
                      "backup_cs": None if np.isinf(e.backup_cs) else e.backup_cs} for e in s.elements],
        "outputs": [{"name": o.name, "derivative": o.derivative, "unit": o.unit, "label": o.label}
                    for o in s.outputs],
    }
    arrays = {"header": np.array(json.dumps(header, default=float)), "grid_ids": s.grid_ids,
              "grid_xyz": s.grid_xyz, "phi": s.phi, "frequencies_fm_hz": s.frequencies_fm_hz, "gm": s.gm,
              "gk_free": s.gk_free}
    for i, e in enumerate(s.elements):
        arrays[f"element_{i}_gk"], arrays[f"element_{i}_row"] = e.gk, e.hinge_row
    for i, o in enumerate(s.outputs):
        arrays[f"output_{i}_row"] = o.row
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(path) as fh:
        np.savez(fh, **arrays)


def _load(path: Path) -> VlaStructure:
    with np.load(path, allow_pickle=False) as d:
        h = json.loads(str(d["header"]))
        inf = lambda v: float("inf") if v is None else v
        elements = [NonlinearElement(e["name"], e["kind"], e["stiffness"], 0.0, d[f"element_{i}_gk"],
                                     d[f"element_{i}_row"], backup_main=inf(e["backup_main"]),
                                     backup_cs=inf(e["backup_cs"])) for i, e in enumerate(h["elements"])]
        outputs = [OutputRow(o["name"], d[f"output_{i}_row"], o["derivative"], o["unit"], o["label"])
                   for i, o in enumerate(h["outputs"])]
        pfs = {k: Planform(v["name"], tuple(v["root_le_m"]), v["root_chord_m"], v["tip_chord_m"], v["span_m"],
                           v["sweep_le_deg"], v["dihedral_deg"], tuple(ControlPlanform(**c) for c in v["controls"]))
               for k, v in h["planforms"].items()}
        return VlaStructure(
            variant=h["variant"], n_modes=h["n_modes"], areas=h["areas"], grid_ids=d["grid_ids"],
            grid_xyz=d["grid_xyz"], phi=d["phi"], frequencies_fm_hz=d["frequencies_fm_hz"], gm=d["gm"],
            gk_free=d["gk_free"], elements=elements, outputs=outputs, mode_names=h["mode_names"],
            mode_descriptions=h["mode_descriptions"], nominal_modes=h["nominal_modes"], beam_lines=h["beam_lines"],
            planforms=pfs, control_loop=h["control_loop"], loop_tables=h["loop_tables"], fm_checks=h["fm_checks"],
            hinge_axes=h["hinge_axes"], meta=h["meta"])


def build_structure(variant: str = "actuator", n_modes: int = 40, actuator_areas: dict | None = None,
                    cache: bool = True, params: VlaParameters | None = None) -> VlaStructure:
    """Build (or load from the disk cache) the VLA structural modal model.

    Parameters
    ----------
    variant : {"actuator", "bush"}
    n_modes : int
        Fictitious-mass modes kept (the thesis keeps 40).
    actuator_areas : dict, optional
        ``"aileron"/"elevator"/"rudder"`` → rod area [m²]; missing keys take
        :data:`~models.vla.geometry.DEFAULT_ACTUATOR_AREAS_M2`.
    cache : bool
        Read/write the on-disk cache (a failure to write is ignored).
    params : VlaParameters, optional
        Every other number of the model (defaults: :class:`VlaParameters`).

    Raises
    ------
    ValueError
        For an unknown variant, a non-positive area or ``n_modes``, or any
        non-physical parameter (the message names it).
    """
    if variant not in ("actuator", "bush"):
        raise ValueError(f"variant must be 'actuator' or 'bush', got {variant!r}")
    if not (isinstance(n_modes, (int, np.integer)) and 7 <= n_modes <= 200):
        raise ValueError(f"n_modes must be an integer in [7, 200], got {n_modes!r}")
    params = params or VlaParameters()
    params.validate()
    areas = _areas(actuator_areas)
    path = cache_dir() / f"vla-{variant}-{n_modes}-{_key(params, variant, int(n_modes), areas)}.npz"
    if cache and path.exists():
        try:
            return _load(path)
        except Exception:          # a corrupt or stale file: rebuild
            pass
    s = _compute(params, variant, int(n_modes), areas)
    if cache:
        try:
            _save(s, path)
        except OSError:
            pass
    return s


def to_modal_model(structure: VlaStructure, gaf: GafTable, name: str | None = None,
                   freeplay_rad: dict | float = 0.0, meta: dict | None = None) -> ModalModel:
    """The :class:`solver.model.ModalModel` of ``structure`` with aerodynamics ``gaf``.

    ``gaf`` must be over the same ``structure.n_modes`` basis (the
    aerodynamics issue builds it from ``structure.grid_modes``).  No
    structural damping (GC = 0, as in the thesis).
    """
    if gaf.q.shape[2] != structure.n_modes:
        raise ValueError(f"gaf has {gaf.q.shape[2]} modes, the structure {structure.n_modes}")
    m = ModalModel(
        name=name or f"vla-{structure.variant}", mode_names=list(structure.mode_names), gm=structure.gm,
        gc=np.zeros_like(structure.gm), gk_free=structure.gk_free, elements=list(structure.elements), gaf=gaf,
        outputs=list(structure.outputs),
        description=f"Representative VLA stick model, {structure.variant}-implemented control surfaces, "
                    f"{structure.n_modes} fictitious-mass modes",
        meta={**{k: structure.meta[k] for k in ("mass_kg", "cutoff_hz", "seat_grid", "actuator_areas_m2")},
              "acceleration_outputs": ["seat_ax", "seat_ay", "seat_az"], **(meta or {})})
    return m.with_freeplay(freeplay_rad)
