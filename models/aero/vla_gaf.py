"""GAF tables of the VLA: structure (models.vla) → spline → DLM, shipped and cached.

Q(ik) = Φᵀ Gᵀ (A Δc_p of the downwash) G Φ for the ``n_modes`` fictitious-mass
modes of a :class:`models.vla.VlaStructure` (methodology §1, thesis 4.27).

* Mach list :data:`VLA_MACH` = 0.1, 0.3, 0.5, 0.7, 0.9: the envelope
  (:mod:`models.aero.envelope`) spans Mach 0.3-0.9, so the table brackets it
  in steps of 0.2 (the compressibility factor β = √(1−M²) changes by
  < 5 % between Mach 0.1 and 0.3 and by 30 % between 0.7 and 0.9, hence the
  end point 0.9 is needed); 0.1 is the low-speed point used by the
  ``vla-*`` models' default analyses.  Matched points are evaluated at the
  *nearest tabulated* Mach (GAFs are not interpolated across Mach).
* Reduced frequencies :data:`models.aero.gaf.DEFAULT_K` (0-3, Nastran
  k = ωc/(2V)) on the reference chord c = the wing root chord
  (``structure.planforms["wing_right"].root_chord_m``, 1.35 m: the thesis's
  c of k = ωc/2V is the wing's mean aerodynamic chord, equal to the root chord
  for our untapered wing).
* The AIC of each (Mach, k) is computed once and projected on the modes of
  every requested structure (:func:`vla_gaf_tables`), so both variants cost
  one DLM pass.
* The default tables are shipped in ``models/aero/data/vla_gaf_<variant>.npz``
  with a fingerprint of what they depend on (:func:`vla_gaf_fingerprint`:
  box grid, box modes = structure + spline) stored inside; a shipped table is
  used only if its fingerprint is within :data:`FINGERPRINT_TOL` of the
  structure's and its Mach and k are the ones asked for.  (An exact hash of
  the modes, used before, changed with the rounding of the eigen-solver — BLAS
  on one or two threads — and on a fresh machine the shipped tables were not
  recognised; the modes are now canonical, :func:`models.fem.canonical_modes`,
  and compared with a tolerance.)  Otherwise the table comes from the on-disk
  cache (:func:`models.aero.gaf.cache_dir`, file named by the SHA-256 key of
  the rounded modes, verified by the fingerprint) or is computed (≈ 4 min for
  the full table on one core, 10-20 min on this loaded machine) and cached.

Regenerate the shipped tables with ``python -m models.aero.vla_gaf``.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from solver.files import atomic_file
from solver.model import GafTable

from .dlm import qjj, downwash_matrix
from .gaf import DEFAULT_K, _check, cache_dir, gaf_key
from .spline import box_modes
from .vla_panels import vla_aero_grid
from .vla_spline import vla_regions

__all__ = ["VLA_MACH", "VLA_K", "DATA_DIR", "FINGERPRINT_TOL", "structure_beams", "vla_box_modes", "vla_gaf_key",
           "vla_gaf_fingerprint", "vla_gaf_tables",
           "vla_gaf_table", "shipped_path", "write_shipped", "reference_chord"]

#: Mach numbers of the VLA tables (bracket the envelope 0.3-0.9, plus 0.1)
VLA_MACH = (0.1, 0.3, 0.5, 0.7, 0.9)
#: reduced frequencies ωc/(2V), c = wing root chord
VLA_K = tuple(DEFAULT_K)
#: package data with the shipped default tables
DATA_DIR = Path(__file__).resolve().parent / "data"


def structure_beams(structure, grid) -> dict:
    """name → (row index into ``grid_modes(all ids)``, xyz) for the regions the box model needs.

    Raises
    ------
    KeyError
        If ``structure.beam_lines`` lacks a line needed by a spline region.
    """
    needed = {str(c) for c in grid.control if c} | {str(s) for s in grid.surface if s != "bridge"} | {"fuselage"}
    missing = sorted(needed - set(structure.beam_lines))
    if missing:
        raise KeyError(f"VlaStructure.beam_lines lacks {missing} (needed by the spline regions)")
    ids = np.asarray(structure.grid_ids)
    pos = {int(g): i for i, g in enumerate(ids)}
    out = {}
    for name in needed:
        rows = np.array([pos[int(g)] for g in structure.beam_lines[name]])
        out[name] = (rows, np.asarray(structure.grid_xyz)[rows])
    return out


def reference_chord(structure) -> float:
    """Reference chord c of k = ωc/(2V) [m]: the wing root chord."""
    return float(structure.planforms["wing_right"].root_chord_m)


def vla_box_modes(structure, grid=None):
    """:class:`models.aero.spline.BoxModes` of the structure's modes on the VLA boxes."""
    grid = vla_aero_grid() if grid is None else grid
    beams = structure_beams(structure, grid)
    modes6 = structure.grid_modes(list(structure.grid_ids))
    return box_modes(grid, vla_regions(grid, beams), np.asarray(modes6, float))


def _rounded(a, digits: int = 7):
    """Columns scaled by their largest |value| and rounded: rounding-level differences between two builds
    of the same structure (BLAS threads) do not change the key; a sign flip or any real change does."""
    a = np.asarray(a, float)
    s = np.abs(a).max(axis=0, keepdims=True)
    return np.round(a / np.where(s > 0, s, 1.0), digits) + 0.0, np.round(s, 12)


def vla_gaf_key(grid, bm, mach, k, ref_chord_m) -> str:
    """Key of a table: hash of grid, box modes (structure + spline, rounded to 7 digits of each mode's
    largest value), Mach, k, chord, code version."""
    parts = [x for a in (bm.h_l, bm.h_j, bm.dhdx_j) for x in _rounded(a)]
    return gaf_key(np.round(grid.corners, 9), *parts, mach, k, ref_chord_m=float(ref_chord_m))


def shipped_path(variant: str) -> Path:
    """Path of the shipped default table of ``variant``."""
    return DATA_DIR / f"vla_gaf_{variant}.npz"


#: largest difference of two fingerprints (:func:`vla_gaf_fingerprint`) of the same structure: builds on
#: other BLAS thread counts or CPUs differ by ~2e-7 (the rigid-body eigenspace), a real change by far more
FINGERPRINT_TOL = 1e-5
_FP_SEED = 445


def vla_gaf_fingerprint(grid, bm) -> np.ndarray:
    """What a GAF table depends on, as a small array compared with a tolerance.

    For each of the box-mode arrays (h, h at the 3/4-chord points, dh/dx) the
    columns scaled by their largest |value|, projected on 8 fixed
    pseudo-random vectors, and the column scales (relative); plus the box
    corners.  A table is reused when its stored fingerprint is within
    :data:`FINGERPRINT_TOL` of the structure's (exact hashes of the modes
    changed with the rounding of the eigen-solver).
    """
    parts = []
    for a in (bm.h_l, bm.h_j, bm.dhdx_j):
        a = np.asarray(a, float)
        sc = np.abs(a).max(axis=0)
        sc = np.where(sc > 0, sc, 1.0)
        g = np.random.default_rng(_FP_SEED).standard_normal((8, a.shape[0])) / np.sqrt(a.shape[0])
        parts += [(g @ (a / sc)).ravel(), np.log(sc)]
    parts.append(np.asarray(grid.corners, float).ravel())
    return np.concatenate(parts)


def _load(path: Path, key: str, fingerprint: np.ndarray | None = None, mach=None, k=None):
    """The table in ``path`` if it is the one asked for (fingerprint within tolerance when both have one,
    else the same key), else None."""
    if not path.is_file():
        return None
    with np.load(path, allow_pickle=False) as d:
        if "fingerprint" in d and fingerprint is not None:
            fp = d["fingerprint"]
            if fp.shape != fingerprint.shape or np.max(np.abs(fp - fingerprint)) > FINGERPRINT_TOL:
                return None
            if mach is not None and (d["mach"].shape != np.shape(mach) or not np.allclose(d["mach"], mach)):
                return None
            if k is not None and (d["k"].shape != np.shape(k) or not np.allclose(d["k"], k)):
                return None
        elif "key" in d and str(d["key"]) != key:
            return None
        return GafTable(mach=d["mach"], k=d["k"], q=d["q"], ref_chord_m=float(d["ref_chord_m"]))


def _save(path: Path, table: GafTable, key: str, compressed: bool = False, fingerprint=None) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    extra = {} if fingerprint is None else {"fingerprint": np.asarray(fingerprint, float)}
    with atomic_file(path) as fh:
        (np.savez_compressed if compressed else np.savez)(fh, mach=table.mach, k=table.k, q=table.q,
                                                          ref_chord_m=table.ref_chord_m, key=np.array(key), **extra)


def vla_gaf_tables(structures: dict, mach=VLA_MACH, k=VLA_K, cache: bool = True, shipped: bool = True,
                   progress=None) -> dict:
    """GAF tables of several structures on the VLA boxes, one DLM pass for all.

    Parameters
    ----------
    structures : dict
        label → :class:`models.vla.VlaStructure`.
    mach : sequence of float
        Mach numbers in [0, 0.99].
    k : sequence of float
        Nastran reduced frequencies (≥ 0, increasing) on :func:`reference_chord`.
    cache : bool
        Read/write the on-disk cache.
    shipped : bool
        Use the shipped table of ``structure.variant`` when its key matches.
    progress : callable, optional
        ``progress(i, n, seconds)`` after each AIC.

    Returns
    -------
    dict
        label → :class:`solver.model.GafTable`, (n_mach, n_k, n_modes, n_modes).
    """
    mach, k = _check(mach, k)
    grid = vla_aero_grid()
    out, todo = {}, {}
    for label, s in structures.items():
        bm = vla_box_modes(s, grid)
        c = reference_chord(s)
        key = vla_gaf_key(grid, bm, mach, k, c)
        fp = vla_gaf_fingerprint(grid, bm)
        table = _load(shipped_path(s.variant), key, fp, mach, k) if shipped else None
        if table is not None and not np.isclose(table.ref_chord_m, c):
            table = None
        if table is None and cache:
            table = _load(cache_dir() / f"{key}.npz", key, fp, mach, k)
        if table is not None:
            out[label] = table
        else:
            todo[label] = (bm, c, key, fp)
    if not todo:
        return out
    chords = {v[1] for v in todo.values()}
    if len(chords) != 1:
        raise ValueError(f"structures have different reference chords {sorted(chords)}; compute them separately")
    c = chords.pop()
    q = {lab: np.zeros((mach.size, k.size, v[0].h_l.shape[1], v[0].h_l.shape[1]), complex) for lab, v in todo.items()}
    weighted = {lab: v[0].h_l.T * grid.area[None, :] for lab, v in todo.items()}
    t0, n, i = time.perf_counter(), mach.size * k.size, 0
    for im, m in enumerate(mach):
        for ik, kk in enumerate(k):
            aic = qjj(grid, m, kk, c)
            for lab, (bm, *_) in todo.items():
                q[lab][im, ik] = weighted[lab] @ (aic @ downwash_matrix(bm.h_j, bm.dhdx_j, kk, c))
            i += 1
            if progress is not None:
                progress(i, n, time.perf_counter() - t0)
    for lab, (bm, _, key, fp) in todo.items():
        table = GafTable(mach=mach, k=k, q=q[lab], ref_chord_m=c)
        if cache:
            try:
                _save(cache_dir() / f"{key}.npz", table, key, fingerprint=fp)
            except OSError:
                pass
        out[lab] = table
    return out


def vla_gaf_table(structure, mach=VLA_MACH, k=VLA_K, cache: bool = True, shipped: bool = True) -> GafTable:
    """:class:`solver.model.GafTable` of the structure's ``n_modes`` basis (see :func:`vla_gaf_tables`)."""
    return vla_gaf_tables({"s": structure}, mach, k, cache=cache, shipped=shipped)["s"]


def write_shipped(variants=("bush", "actuator"), mach=VLA_MACH, k=VLA_K, verbose: bool = True) -> dict:
    """Compute (or take from the cache) the default tables and write them to :data:`DATA_DIR`.

    Returns ``{variant: {"path", "bytes", "seconds", "key"}}``.
    """
    from models.vla import build_structure
    structures = {v: build_structure(variant=v) for v in variants}
    t0 = time.perf_counter()

    def prog(i, n, t):
        if verbose:
            print(f"AIC {i}/{n} {t:.0f} s", flush=True)

    tables = vla_gaf_tables(structures, mach, k, cache=True, shipped=False, progress=prog)
    seconds = time.perf_counter() - t0
    grid = vla_aero_grid()
    info = {}
    for v, s in structures.items():
        bm = vla_box_modes(s, grid)
        key = vla_gaf_key(grid, bm, tables[v].mach, tables[v].k, reference_chord(s))
        _save(shipped_path(v), tables[v], key, compressed=True, fingerprint=vla_gaf_fingerprint(grid, bm))
        info[v] = {"path": str(shipped_path(v)), "bytes": shipped_path(v).stat().st_size, "seconds": seconds,
                   "key": key}
    return info


if __name__ == "__main__":   # pragma: no cover
    import json
    print(json.dumps(write_shipped(), indent=1))
