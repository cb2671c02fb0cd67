"""Speed and accuracy of the exact piecewise-affine propagator vs an ode45-like baseline.

Baseline: scipy ``solve_ivp`` RK45 with event detection at the freeplay edges,
rtol 1e-8, atol 1e-10 (the stand-in for the thesis's ode45 with zero-crossing
detection), run through the same front end (``integrator="rk"``).
Reference for accuracy: DOP853 at rtol 1e-13, atol 1e-15, over the first 0.5 s.
Speed: wall time of the integration of 5 s simulated (best of repeats, as timeit does,
both measured in this run, so the ratio is meaningful on a noisy machine).

    python bench/solver_speed.py [--json] [--repeats N]
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

import models
from solver.statespace import assemble_state_space
from solver.study import prepare_rfa
from solver.timedomain import Disturbance, simulate

CASES = (6.453, 17.447)
DISTURBANCE = Disturbance("modal", 0.01, mode=0)


def _time(fn, repeats):
    out = []
    for _ in range(repeats):
        tic = time.perf_counter()
        fn()
        out.append(time.perf_counter() - tic)
    return float(np.min(out))


def run(repeats: int = 7, baseline_repeats: int = 2) -> dict:
    m = models.build("airfoil")
    rfa = prepare_rfa(m)
    cases = []
    for v in CASES:
        ss = assemble_state_space(m, rfa, 1.225, v)
        ref = simulate(ss, DISTURBANCE, duration_s=0.5, integrator="rk", rtol=1e-13, atol=1e-15)
        ours_short = simulate(ss, DISTURBANCE, duration_s=0.5, integrator="exact")
        base_short = simulate(ss, DISTURBANCE, duration_s=0.5, integrator="rk", rk_method="RK45", rtol=1e-8,
                              atol=1e-10)
        scale = np.abs(ref.hinge[0]).max()
        err = float(np.abs(ours_short.hinge[0] - ref.hinge[0]).max() / scale)
        base_err = float(np.abs(base_short.hinge[0] - ref.hinge[0]).max() / scale)
        simulate(ss, DISTURBANCE, duration_s=5.0, integrator="exact")       # warm the region cache path
        t_ours = _time(lambda: simulate(ss, DISTURBANCE, duration_s=5.0, integrator="exact"), repeats)
        t_base = _time(lambda: simulate(ss, DISTURBANCE, duration_s=5.0, integrator="rk", rk_method="RK45",
                                        rtol=1e-8, atol=1e-10), baseline_repeats)
        cases.append({"name": f"airfoil-{v:g}", "time_s": t_ours, "baseline_time_s": t_base,
                      "speedup": t_base / t_ours, "error": err, "baseline_error": base_err})
    return {"cases": cases, "simulated_s": 5.0, "dt_s": 1e-3,
            "baseline": "solve_ivp RK45 + events, rtol 1e-8, atol 1e-10",
            "reference": "solve_ivp DOP853 + events, rtol 1e-13, atol 1e-15, first 0.5 s"}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--repeats", type=int, default=7)
    a = p.parse_args()
    res = run(a.repeats)
    if a.json:
        print(json.dumps(res, indent=1))
        return
    print(f"{'case':16s} {'ours [ms]':>10s} {'baseline [ms]':>14s} {'speedup':>8s} {'error':>10s} {'baseline err':>12s}")
    for c in res["cases"]:
        print(f"{c['name']:16s} {c['time_s'] * 1e3:10.2f} {c['baseline_time_s'] * 1e3:14.1f} {c['speedup']:8.1f} "
              f"{c['error']:10.2e} {c['baseline_error']:12.2e}")


if __name__ == "__main__":
    main()
