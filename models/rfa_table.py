"""The shipped table of RFA gate results: the time-domain fit of every registry model at every Mach it is used at.

``python -m models.rfa_table [--models vla-bush ...] [--check]``

For each model of :data:`TABLE_MODELS` (the registry models with a nonlinear
element, i.e. those with a time domain) and each tabulated GAF Mach, the fit
the time domain integrates (:func:`solver.study.gated_rfa`: the gated choice,
at the model's density) and its gate are written to
:data:`models.RFA_TABLE_DIR` (one ``.npz`` per Mach, :mod:`solver.rfa_cache`'s
format, keyed by the model's GAF/structure fingerprint, the gate's settings
and the code version), so that a fresh clone does not pay 11-110 s of p-k per
aircraft Mach on its first run.  Entries of other keys (an older code or
table) are removed.  Whatever the user cache holds is reused (hits are
rewritten here); a cold run of the whole table costs ≈ 15-30 min on a loaded
2-core machine.  ``--check`` only reports which entries are missing or stale
(exit 1 if any).

A stale or missing entry is never wrong, only slow: the gate is then computed
(and kept in the user cache).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

__all__ = ["TABLE_MODELS", "expected_entries", "regenerate", "main"]

#: registry models whose time-domain fits are shipped
TABLE_MODELS = ("airfoil", "airfoil-conner", "agard", "vla-bush", "vla-actuator")


def expected_entries(names=TABLE_MODELS) -> list[tuple[str, float, str]]:
    """(model, Mach, entry file name) of the table for the current models and code."""
    import models
    from solver import rfa_cache
    from solver.study import rfa_cache_parts
    out = []
    for name in names:
        m = models.build_cached(name)
        for mach in np.atleast_1d(m.gaf.mach):
            key = rfa_cache.entry_key(rfa_cache_parts(m, float(mach)))
            out.append((name, float(mach), rfa_cache.entry_name(m.name, float(mach), key)))
    return out


def regenerate(names=TABLE_MODELS, log=print) -> list[str]:
    """Write the entries of ``names`` into :data:`models.RFA_TABLE_DIR`; returns the file names written."""
    import models
    from solver import rfa_cache
    from solver.study import gated_rfa, rfa_cache_parts
    d = models.RFA_TABLE_DIR
    d.mkdir(parents=True, exist_ok=True)
    written = []
    for name in names:
        m = models.build_cached(name)
        for mach in np.atleast_1d(m.gaf.mach):
            mach = float(mach)
            t = time.perf_counter()
            fit, chk = gated_rfa(m, mach, accept=True)
            parts = rfa_cache_parts(m, mach)
            key = rfa_cache.entry_key(parts)
            path = rfa_cache.store(d, key, parts, m.name, fit, _as_gate(chk))
            written.append(path.name)
            log(f"{name} Mach {mach:g}: {chk.method}, {chk.aero_states} aerodynamic states, fit error "
                f"{chk.max_error:.1%}, gate {'passed' if chk.passed else 'FAILED'} ({time.perf_counter() - t:.1f} s, "
                f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())}) -> {path.name}")
    if tuple(names) == TABLE_MODELS:
        for p in d.glob("*.npz"):
            if p.name not in written:
                p.unlink()
                log(f"removed stale {p.name}")
    return written


def _as_gate(chk):
    """The check as stored: ``accepted`` is a property of a run, not of the gate."""
    from dataclasses import replace
    return replace(chk, accepted=False)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m models.rfa_table", description=__doc__.split("\n\n")[0])
    p.add_argument("--models", nargs="+", default=list(TABLE_MODELS), choices=list(TABLE_MODELS))
    p.add_argument("--check", action="store_true", help="only report missing or stale entries (exit 1 if any)")
    a = p.parse_args(argv)
    if a.check:
        import models
        have = {p.name for p in models.RFA_TABLE_DIR.glob("*.npz")}
        missing = [(n, m, f) for n, m, f in expected_entries(a.models) if f not in have]
        for n, m, f in missing:
            print(f"missing or stale: {n} Mach {m:g} ({f})")
        print(f"{len(missing)} of {len(expected_entries(a.models))} entries missing or stale")
        return 1 if missing else 0
    regenerate(tuple(a.models))
    return 0


if __name__ == "__main__":
    sys.exit(main())
