"""Speed and accuracy of the exponential integrator on actuator models vs an ode45-like baseline.

Baseline: scipy ``solve_ivp`` RK45 with event detection at the freeplay edges,
rtol 1e-8, atol 1e-10 (``integrator="rk"``), measured in the same run.
Reference for accuracy: DOP853 at rtol 1e-12, atol 1e-14 (for the bush
airfoil: the exact piecewise-affine propagator).  Error: max |δ − δ_ref| /
max |δ_ref| of the studied surface's hinge rotation, over the first 0.5 s
(``error_0p5s``) and over the whole run (``error``).
Speed: wall time of the whole ``simulate`` call (best of ``--repeats`` for
ours, one run for the baseline, which takes tens of seconds), and the CPU
time of the process (``cpu_time_s``: on a shared machine the wall time
includes waiting for a core); the first call's time (numba cache load, or
compilation when the cache is cold) is reported separately.

Cases: ``vla-actuator`` elevator freeplay ±0.4° at M 0.5, 13 075 ft (the other
hinges linear), the same with ±0.4° on every surface at once, 3 s simulated,
initial elevator rotation twice the freeplay; the 3-DOF bush airfoil at
6.453 and 17.447 m/s, 5 s, 1 cm plunge.

    python bench/actuator_speed.py [--json] [--repeats N] [--no-aircraft] [--no-airfoil]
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

AIRCRAFT = dict(model="vla-actuator", element="elevator", freeplay_deg=0.4, mach=0.5,
                flight_point="M 0.5, 13075 ft", duration_s=3.0)
AIRFOIL_SPEEDS = (6.453, 17.447)
BASELINE = dict(integrator="rk", rk_method="RK45", rtol=1e-8, atol=1e-10)
REFERENCE = dict(integrator="rk", rk_method="DOP853", rtol=1e-12, atol=1e-14)
OURS = dict(integrator="exponential")


def _time(fn, repeats):
    """Best wall time and best CPU time (process) [s] over ``repeats`` calls."""
    wall, cpu = [], []
    for _ in range(repeats):
        tic, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - tic)
        cpu.append(time.process_time() - c0)
    return float(np.min(wall)), float(np.min(cpu))


def _errors(run, ref, i, n_short):
    a, b = run.hinge[i], ref.hinge[i]
    k = min(a.size, b.size)
    s_all = np.abs(b[:k]).max()
    s_short = np.abs(b[:min(k, n_short)]).max()
    e_all = float(np.abs(a[:k] - b[:k]).max() / s_all)
    e_short = float(np.abs(a[:n_short] - b[:n_short]).max() / s_short)
    return e_all, e_short


def _case(name, ss, dist, duration_s, ref_kw, repeats, element=0, dt_s=1e-3) -> dict:
    n_short = int(round(0.5 / dt_s)) + 1
    tic = time.perf_counter()
    ours = simulate(ss, dist, duration_s=duration_s, dt_s=dt_s, **OURS)
    first = time.perf_counter() - tic
    t_ours, cpu_ours = _time(lambda: simulate(ss, dist, duration_s=duration_s, dt_s=dt_s, **OURS), repeats)
    tic, c0 = time.perf_counter(), time.process_time()
    base = simulate(ss, dist, duration_s=duration_s, dt_s=dt_s, **BASELINE)
    t_base, cpu_base = time.perf_counter() - tic, time.process_time() - c0
    ref = simulate(ss, dist, duration_s=duration_s, dt_s=dt_s, **ref_kw)
    err, err_s = _errors(ours, ref, element, n_short)
    berr, berr_s = _errors(base, ref, element, n_short)
    return {"name": name, "time_s": t_ours, "baseline_time_s": t_base, "speedup": t_base / t_ours,
            "error": err, "baseline_error": berr, "error_0p5s": err_s, "baseline_error_0p5s": berr_s,
            "cpu_time_s": cpu_ours, "baseline_cpu_time_s": cpu_base, "first_call_s": first,
            "switches": len(ours.switch_times), "reference_switches": len(ref.switch_times),
            "integrator": ours.integrator, "note": ours.note}


def aircraft_state_space(all_surfaces: bool = False):
    c = AIRCRAFT
    m = models.build(c["model"])
    fp = math.radians(c["freeplay_deg"])
    m = m.with_elements([e.with_freeplay(fp if (all_surfaces or e.name == c["element"]) else 0.0)
                         for e in m.elements])
    point = next(p for p in m.meta["flight_points"] if p["label"] == c["flight_point"])
    # the fit the time domain integrates (the gated choice, as every run_lco)
    ss = assemble_state_space(m, gated_rfa(m, c["mach"], point["density_kg_m3"])[0], point["density_kg_m3"],
                              point["speed_m_s"])
    dist = Disturbance("hinge", 2.0 * fp, element=c["element"])
    return ss, dist, [e.name for e in m.elements].index(c["element"])


def run(repeats: int = 5, aircraft: bool = True, airfoil: bool = True) -> dict:
    cases = []
    if aircraft:
        for all_s in (False, True):
            ss, dist, i = aircraft_state_space(all_s)
            name = f"{AIRCRAFT['model']}-{'all' if all_s else AIRCRAFT['element']}-M{AIRCRAFT['mach']:g}"
            cases.append(_case(name, ss, dist, AIRCRAFT["duration_s"], REFERENCE, repeats, element=i))
    if airfoil:
        m = models.build("airfoil")
        rfa = gated_rfa(m, None)[0]
        for v in AIRFOIL_SPEEDS:
            cases.append(_case(f"airfoil-{v:g}", assemble_state_space(m, rfa, 1.225, v),
                               Disturbance("modal", 0.01, mode=0), 5.0, dict(integrator="exact"), repeats))
    return {"cases": cases, "dt_s": 1e-3,
            "baseline": "solve_ivp RK45 + events, rtol 1e-8, atol 1e-10",
            "reference": "solve_ivp DOP853 + events, rtol 1e-12, atol 1e-14 (airfoil: exact propagator)"}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--no-aircraft", action="store_true")
    p.add_argument("--no-airfoil", action="store_true")
    a = p.parse_args()
    res = run(a.repeats, aircraft=not a.no_aircraft, airfoil=not a.no_airfoil)
    if a.json:
        print(json.dumps(res, indent=1))
        return
    print(f"{'case':26s} {'ours [ms]':>10s} {'cpu [ms]':>9s} {'base [ms]':>10s} {'speedup':>8s} {'err 0.5s':>9s} "
          f"{'base':>9s} {'err all':>9s} {'base':>9s} {'1st [s]':>8s}")
    for c in res["cases"]:
        print(f"{c['name']:26s} {c['time_s'] * 1e3:10.1f} {c['cpu_time_s'] * 1e3:9.1f} "
              f"{c['baseline_time_s'] * 1e3:10.0f} {c['speedup']:8.0f} "
              f"{c['error_0p5s']:9.2e} {c['baseline_error_0p5s']:9.2e} {c['error']:9.2e} {c['baseline_error']:9.2e} "
              f"{c['first_call_s']:8.2f}")


if __name__ == "__main__":
    main()
