"""Regenerate the shipped AGARD GAF tables: ``python -m models.agard.make_tables``."""
from __future__ import annotations

import time

import numpy as np

from . import DATA_DIR, N_MODES, _table_path, build_structure, gaf_key
from .aero import AGARD_K, AGARD_MACH, agard_gaf_table, agard_grid


def main(n_chord: int = 10):
    DATA_DIR.mkdir(exist_ok=True)
    for variant in ("clamped", "all-movable"):
        tic = time.perf_counter()
        s = build_structure(variant, n_modes=N_MODES[variant])
        q = agard_gaf_table(s, AGARD_MACH, AGARD_K, agard_grid(s.plate.geometry, n_chord=n_chord))
        np.savez_compressed(_table_path(variant), q=q, key=np.array(gaf_key(s, AGARD_MACH, AGARD_K, n_chord)),
                            mach=np.array(AGARD_MACH), k=np.array(AGARD_K))
        print(f"{variant}: {q.shape} in {time.perf_counter() - tic:.1f} s -> {_table_path(variant)}")


if __name__ == "__main__":
    main()
