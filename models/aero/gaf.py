"""GAF tables of a structure on a box model, cached on disk.

:func:`generalized_gafs` = spline (:func:`models.aero.spline.box_modes`) +
DLM (:func:`models.aero.dlm.modal_gaf`) over a Mach × k table, returned as a
:class:`solver.model.GafTable`.  Results are cached as ``.npz`` under
``$FREEPLAY_CACHE`` or ``~/.cache/freeplay`` (never inside the repository),
keyed by a SHA-256 of every input array and :data:`CODE_VERSION`.

Bad input: Mach outside [0, 0.95] and negative or non-finite k raise
``ValueError`` naming the parameter.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from solver.files import atomic_file
from solver.model import GafTable

from .dlm import MACH_LIMIT, modal_gaf
from .panels import AeroGrid
from .spline import box_modes

__all__ = ["CODE_VERSION", "DEFAULT_MACH", "DEFAULT_K", "cache_dir", "gaf_key", "generalized_gafs"]

#: bump when the chain changes (invalidates cached tables)
CODE_VERSION = "aero-1"
#: Mach numbers of the VLA tables (cover the envelope 0.3-0.9 and low speed)
DEFAULT_MACH = (0.1, 0.3, 0.5, 0.7, 0.9)
#: reduced frequencies ωc/(2V) (thesis: up to 3), denser at low k where the lag lives
DEFAULT_K = (0.0, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0, 1.4, 2.0, 3.0)


def cache_dir() -> Path:
    """``$FREEPLAY_CACHE`` or ``~/.cache/freeplay`` (created)."""
    d = Path(os.environ.get("FREEPLAY_CACHE") or Path.home() / ".cache" / "freeplay") / "gaf"
    d.mkdir(parents=True, exist_ok=True)
    return d


def gaf_key(*arrays, **scalars) -> str:
    h = hashlib.sha256(CODE_VERSION.encode())
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a, dtype=float) if np.asarray(a).dtype != object else
                                 np.array([str(x) for x in np.asarray(a).ravel()]).astype("U"))
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    for k in sorted(scalars):
        h.update(f"{k}={scalars[k]!r}".encode())
    return h.hexdigest()[:24]


def _check(mach, k):
    mach = np.atleast_1d(np.asarray(mach, float))
    k = np.atleast_1d(np.asarray(k, float))
    if mach.size == 0 or not np.all(np.isfinite(mach)) or np.any(mach < 0) or np.any(mach > MACH_LIMIT):
        raise ValueError(f"mach must be in [0, {MACH_LIMIT}], got {mach.tolist()}")
    if k.size == 0 or not np.all(np.isfinite(k)) or np.any(k < 0) or np.any(np.diff(k) <= 0):
        raise ValueError(f"k must be finite, >= 0 and strictly increasing, got {k.tolist()}")
    return mach, k


def generalized_gafs(grid: AeroGrid, regions, modes6: np.ndarray, ref_chord_m: float, mach=DEFAULT_MACH,
                     k=DEFAULT_K, cache: bool = True) -> GafTable:
    """GAF table of the modes ``modes6`` (n_grids, 6, n_modes) on ``grid``."""
    mach, k = _check(mach, k)
    bm = box_modes(grid, regions, np.asarray(modes6, float))
    key = gaf_key(grid.corners, bm.h_l, bm.h_j, bm.dhdx_j, mach, k, ref_chord_m=float(ref_chord_m))
    path = cache_dir() / f"{key}.npz" if cache else None
    if path is not None and path.is_file():
        with np.load(path, allow_pickle=False) as d:
            return GafTable(mach=d["mach"], k=d["k"], q=d["q"], ref_chord_m=float(d["ref_chord_m"]))
    q = modal_gaf(grid, bm.h_l, bm.h_j, bm.dhdx_j, mach, k, ref_chord_m)
    table = GafTable(mach=mach, k=k, q=q, ref_chord_m=float(ref_chord_m))
    if path is not None:
        with atomic_file(path) as fh:
            np.savez(fh, mach=mach, k=k, q=q, ref_chord_m=float(ref_chord_m))
    return table
