"""Time a p-k sweep of the VLA (40 modes) over 60 speeds: fast vs baseline.

``python bench/pk_aircraft.py [--model vla-bush] [--mach 0.5] [--altitude-ft 5000]``

* fast: :func:`models.aero.aircraft_pk.pk_sweep` (Newton on every branch,
  all branches as one stack of 40 × 40 complex solves; goal < 0.3 s).
* baseline, same run: :func:`solver.pk.pk_flutter` (a full 80 × 80 eigenvalue
  problem of the quadratic p-k matrix per iteration and per mode).

Both sweep the same 60 speeds at the same density/Mach; the script prints the
times, the speed-up and the largest root difference between the two.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", default="vla-bush", choices=["vla-bush", "vla-actuator"])
    p.add_argument("--mach", type=float, default=0.5)
    p.add_argument("--altitude-ft", type=float, default=5000.0)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--no-baseline", action="store_true")
    a = p.parse_args(argv)
    import models
    from models.aero.aircraft_pk import pk_sweep
    from models.aero.flutter_map import checked_rfa
    from solver.atmosphere import matched_point_ft
    from solver.pk import pk_flutter
    t0 = time.perf_counter()
    m = models.build(a.model)
    print(f"model {a.model}: {m.n_modes} modes, built in {time.perf_counter() - t0:.2f} s")
    v, rho = matched_point_ft(a.mach, a.altitude_ft)
    speeds = np.linspace(0.25 * v, 2.0 * v, 60)
    rfa, _ = checked_rfa(m, a.mach)
    pk_sweep(m, rho, speeds, mach=a.mach, rfa=rfa)          # warm-up (spline set-up, BLAS threads)
    tf = []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        fast = pk_sweep(m, rho, speeds, mach=a.mach, rfa=rfa)
        tf.append(time.perf_counter() - t0)
    print(f"fast p-k (pk_sweep), 60 speeds: {min(tf):.3f} s (best of {a.repeat}; goal < 0.3 s); "
          f"flutter {fast.flutter}")
    if not a.no_baseline:
        t0 = time.perf_counter()
        base = pk_flutter(m, rho, speeds, mach=a.mach, rfa=rfa)
        tb = time.perf_counter() - t0
        diff = np.abs(base.roots - fast.roots).max() / np.abs(base.roots).max()
        print(f"baseline p-k (solver.pk.pk_flutter, full eig per iteration): {tb:.3f} s; "
              f"speed-up {tb / min(tf):.1f}x; max root difference {diff:.2e} (relative to max |p|)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
