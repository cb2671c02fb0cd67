"""Speed and accuracy of the exact piecewise-affine propagator vs an ode45-like baseline.

Baseline: scipy ``solve_ivp`` RK45 with event detection at the freeplay edges,
rtol 1e-8, atol 1e-10 (the stand-in for the thesis's ode45 with zero-crossing
detection), run through the same front end (``integrator="rk"``).
Reference for accuracy: DOP853 at rtol 1e-13, atol 1e-15, over the first 0.5 s.
Speed: wall time of the whole ``simulate`` call (best of repeats, as timeit does,
both measured in this run, so the ratio is meaningful on a noisy machine).
Equal accuracy (issue 6's definition of the aircraft floor): the aircraft row also
times RK45 at the loosest tolerance in 1e-8 … 1e-10 whose error over the first
0.5 s is at or below ours (``equal_accuracy_*``; if none is, the tightest is timed
and the speed-up is a lower bound); rtol 1e-8 is far less accurate than the exact
propagator there.  ``--no-equal-accuracy`` skips it (a 3 s run at rtol 1e-10 takes ≈ 80 s).

Cases: the 3-DOF airfoil at 6.453 and 17.447 m/s (5 s simulated, 1 cm plunge), and
the aircraft (``vla-bush``, elevator freeplay ±0.4°, M 0.5 at 13 075 ft, 3 s
simulated, initial elevator rotation of twice the freeplay, as the CLI's default).

    python bench/solver_speed.py [--json] [--repeats N] [--no-aircraft] [--no-equal-accuracy]
"""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

import models
from solver.statespace import assemble_state_space
from solver.study import gated_rfa
from solver.timedomain import Disturbance, simulate

CASES = (6.453, 17.447)
DISTURBANCE = Disturbance("modal", 0.01, mode=0)
AIRCRAFT = dict(model="vla-bush", element="elevator", freeplay_deg=0.4, mach=0.5, flight_point="M 0.5, 13075 ft",
                duration_s=3.0)
BASELINE = dict(integrator="rk", rk_method="RK45", rtol=1e-8, atol=1e-10)
REFERENCE = dict(integrator="rk", rtol=1e-13, atol=1e-15)
#: RK45 tolerances tried for the equal-accuracy baseline of the aircraft row (atol = rtol / 100)
EQUAL_ACCURACY_RTOLS = (1e-8, 1e-9, 1e-10)   # 1e-11: 450 s for one 3 s run, still not equal


def _time(fn, repeats):
    out = []
    for _ in range(repeats):
        tic = time.perf_counter()
        fn()
        out.append(time.perf_counter() - tic)
    return float(np.min(out))


def _case(name, ss, disturbance, duration_s, repeats, baseline_repeats, element=0, equal_accuracy=False) -> dict:
    """One row: accuracy over the first 0.5 s against the reference, speed over ``duration_s``.

    With ``equal_accuracy`` the row also times RK45 at the loosest tolerance of
    :data:`EQUAL_ACCURACY_RTOLS` whose error is at or below ours (``equal_accuracy_*``
    fields; ``equal_accuracy_reached`` False: none was, the tightest is timed and
    its speed-up is a lower bound).
    """
    ref = simulate(ss, disturbance, duration_s=0.5, **REFERENCE)
    scale = np.abs(ref.hinge[element]).max()

    def error(**kw):
        run = simulate(ss, disturbance, duration_s=0.5, **kw)
        return float(np.abs(run.hinge[element] - ref.hinge[element]).max() / scale)
    err = error(integrator="exact")
    base_err = error(**BASELINE)
    simulate(ss, disturbance, duration_s=duration_s, integrator="exact")       # warm up (imports, caches)
    t_ours = _time(lambda: simulate(ss, disturbance, duration_s=duration_s, integrator="exact"), repeats)
    t_base = _time(lambda: simulate(ss, disturbance, duration_s=duration_s, **BASELINE), baseline_repeats)
    row = {"name": name, "time_s": t_ours, "baseline_time_s": t_base, "speedup": t_base / t_ours,
           "error": err, "baseline_error": base_err}
    if equal_accuracy:
        for rtol in EQUAL_ACCURACY_RTOLS:
            kw = dict(BASELINE, rtol=rtol, atol=rtol * 1e-2)
            e = base_err if rtol == BASELINE["rtol"] else error(**kw)
            if e <= err:
                break
        # one run: at these tolerances RK45 takes tens of seconds (its noise is small relative to it)
        t_eq = t_base if rtol == BASELINE["rtol"] else _time(
            lambda: simulate(ss, disturbance, duration_s=duration_s, **kw), 1)
        row.update(equal_accuracy_rtol=rtol, equal_accuracy_error=e, equal_accuracy_reached=e <= err,
                   equal_accuracy_time_s=t_eq, equal_accuracy_speedup=t_eq / t_ours)
    return row


def _aircraft_case(repeats, baseline_repeats, equal_accuracy=True) -> dict:
    c = AIRCRAFT
    m = models.build(c["model"])
    fp = math.radians(c["freeplay_deg"])
    # freeplay on the studied surface only; the other hinges stay linear (nominal stiffness)
    m = m.with_elements([e.with_freeplay(fp if e.name == c["element"] else 0.0) for e in m.elements])
    point = next(p for p in m.meta["flight_points"] if p["label"] == c["flight_point"])
    # the fit the time domain integrates (the gated choice, as every run_lco)
    ss = assemble_state_space(m, gated_rfa(m, c["mach"], point["density_kg_m3"])[0], point["density_kg_m3"],
                              point["speed_m_s"])
    dist = Disturbance("hinge", 2.0 * fp, element=c["element"])
    i = [e.name for e in m.elements].index(c["element"])
    return _case(f"{c['model']}-{c['element']}-M{c['mach']:g}", ss, dist, c["duration_s"], repeats,
                 baseline_repeats, element=i, equal_accuracy=equal_accuracy)


def run(repeats: int = 7, baseline_repeats: int = 2, aircraft: bool = True, equal_accuracy: bool = True) -> dict:
    m = models.build("airfoil")
    rfa = gated_rfa(m, None)[0]
    cases = [_case(f"airfoil-{v:g}", assemble_state_space(m, rfa, 1.225, v), DISTURBANCE, 5.0, repeats,
                   baseline_repeats) for v in CASES]
    if aircraft:
        # best of ``repeats`` runs of ours (≈ 60 ms each) against the best of two baseline runs (≈ 4 s each)
        cases.append(_aircraft_case(repeats, 2, equal_accuracy))
    return {"cases": cases, "simulated_s": 5.0, "aircraft_simulated_s": AIRCRAFT["duration_s"], "dt_s": 1e-3,
            "baseline": "solve_ivp RK45 + events, rtol 1e-8, atol 1e-10",
            "reference": "solve_ivp DOP853 + events, rtol 1e-13, atol 1e-15, first 0.5 s"}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--no-aircraft", action="store_true", help="only the airfoil cases")
    p.add_argument("--no-equal-accuracy", action="store_true", help="skip the equal-accuracy RK45 run (≈ 80 s)")
    a = p.parse_args()
    res = run(a.repeats, aircraft=not a.no_aircraft, equal_accuracy=not a.no_equal_accuracy)
    if a.json:
        print(json.dumps(res, indent=1))
        return
    print(f"{'case':22s} {'ours [ms]':>10s} {'baseline [ms]':>14s} {'speedup':>8s} {'error':>10s} {'baseline err':>12s}")
    for c in res["cases"]:
        print(f"{c['name']:22s} {c['time_s'] * 1e3:10.2f} {c['baseline_time_s'] * 1e3:14.1f} {c['speedup']:8.1f} "
              f"{c['error']:10.2e} {c['baseline_error']:12.2e}")
        if "equal_accuracy_rtol" in c:
            print(f"{'  RK45 at rtol %.0e' % c['equal_accuracy_rtol']:22s} {'':10s} "
                  f"{c['equal_accuracy_time_s'] * 1e3:14.1f} {c['equal_accuracy_speedup']:8.1f} {'':10s} "
                  f"{c['equal_accuracy_error']:12.2e}" + ("" if c["equal_accuracy_reached"] else "  (not reached)"))


if __name__ == "__main__":
    main()
