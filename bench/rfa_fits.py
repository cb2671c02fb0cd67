"""RFA fits per Mach: today's default (4 geometric Roger lags) against the gated choice (issue 15).

``python bench/rfa_fits.py [--models airfoil vla-bush ...] [--machs 0.5 0.9] [--duration 3] [--no-run] [--json]``

For each model and tabulated Mach:

* the default fit (:func:`solver.study.prepare_rfa`) and the fit that chooses
  itself (:func:`solver.rfa_select.select_fit`, by default among the candidates
  that fit the table no worse than the default fit, as ``checked_rfa``;
  ``--max-fit-error none`` for no such limit): method, lags, aerodynamic
  states, max / RMS fit error, the gate (:func:`solver.rfa_gate.gate_fit`:
  per case, nominal and each element free, p-k and state-space flutter speed
  and frequency, Δspeed, Δfrequency, passed), the candidates tried, and the
  wall time of the selection;
* the cost of a ``--duration`` s time-domain run (:func:`solver.study.run_lco`,
  default integrator) with each fit, at 1.1 × the lowest element-free p-k
  flutter speed (the element with it, its default freeplay; 0.8 × the top of
  the speed range when no element flutters free; initial rotation 0.1 rad of
  that element), the default fit first (the baseline, same run), and the
  ratio; plus the LCO amplitude / frequency of both (the results change with
  the fit).  ``--fits-from FILE`` (the ``--json`` output of an earlier run)
  skips the gates and selections and times the runs on the fits it names
  (rebuilt: :func:`solver.rfa_select.make_candidate` is deterministic).

p-k: ``solver.pk.pk_flutter`` (the batched p-k; it reproduces
``solver.pk.pk_flutter``'s roots, ≈ 10 × faster on the aircraft), or
``--pk solver`` for ``solver.pk.pk_flutter``.  The load average is printed
beside every timing (2 shared cores: timings are "on a loaded machine").
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

MODELS = ["airfoil", "vla-bush", "vla-actuator", "agard", "agard-clamped"]


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def _case_rows(chk) -> list[dict]:
    return [{k: c.summary()[k] for k in ("name", "pk_speed_m_s", "pk_frequency_hz", "ss_speed_m_s",
                                         "ss_frequency_hz", "d_speed", "d_frequency", "spurious_speed_m_s",
                                         "passed")} for c in chk.cases]


def _fmt_case(c) -> str:
    def f(x, spec):
        return "-" if x is None else format(x, spec)
    return (f"{c['name']:>18s}: p-k {f(c['pk_speed_m_s'], '.1f')} m/s {f(c['pk_frequency_hz'], '.2f')} Hz | "
            f"ss {f(c['ss_speed_m_s'], '.1f')} m/s {f(c['ss_frequency_hz'], '.2f')} Hz | "
            f"dV {f(c['d_speed'], '+.2%')} df {f(c['d_frequency'], '+.2%')} "
            f"{'' if c['spurious_speed_m_s'] is None else 'spurious at %.1f m/s ' % c['spurious_speed_m_s']}"
            f"{'ok' if c['passed'] else 'FAIL'}")


def _fit_row(chk, seconds) -> dict:
    return {"method": chk.method, "n_lags": chk.n_lags, "aero_states": chk.aero_states,
            "max_error": chk.max_error, "rms_error": chk.rms_error, "passed": chk.passed,
            "cases": _case_rows(chk), "failure": chk.failure_message, "seconds": seconds, "load": _load(),
            "tried": [{k: t[k] for k in ("method", "n_lags", "aero_states", "max_error", "failed_case")}
                      for t in chk.tried]}


def _run_point(model, chk):
    """(element, speed) of the time-domain run from the gate's element-free p-k flutter speeds."""
    free = [(c.pk_speed_m_s, c.name[:-5]) for c in chk.cases[1:]
            if c.pk_speed_m_s is not None and c.name.endswith(" free")]
    if free:
        v, el = min(free)
        return el, min(1.1 * v, model.meta.get("speed_range_m_s", [0, 1.2 * v])[1])
    return model.elements[0].name, 0.8 * model.meta.get("speed_range_m_s", [0.0, 100.0])[1]


def _time_run(model, speed, mach, element, rfa, duration, density=None, freeplay_rad=None):
    from solver.study import run_lco
    from solver.timedomain import Disturbance
    fp = None if freeplay_rad is None else {element: freeplay_rad}
    t0, c0 = time.perf_counter(), time.process_time()
    st = run_lco(model, speed, density, mach=mach, element=element, duration_s=duration, rfa=rfa,
                 disturbance=Disturbance("hinge", 0.1, element), freeplay_rad=fp)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    m = st.metrics
    return {"wall_s": wall, "cpu_s": cpu, "n_states": 2 * model.n_modes + rfa.n_aero_states, "status": m.status,
            "diverged_at_s": m.diverged_at_s, "integrator": st.result.integrator,
            "amplitude_deg": float(np.rad2deg(m.amplitude_rad)), "frequency_hz": m.frequency_hz,
            "load": _load()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=MODELS)
    p.add_argument("--machs", nargs="+", type=float, default=None, help="default: every tabulated Mach")
    p.add_argument("--duration", type=float, default=3.0, help="time-domain run length [s]")
    p.add_argument("--no-run", action="store_true", help="skip the time-domain runs")
    p.add_argument("--pk", choices=["batched", "solver"], default="batched")
    p.add_argument("--json", action="store_true", help="print the results as JSON at the end")
    p.add_argument("--fits-from", default=None, help="JSON of an earlier run: time the runs only")
    p.add_argument("--at", nargs="+", default=None, metavar="MACH,ALT_FT",
                   help="with --fits-from: elevator runs at these matched points (freeplay --freeplay-deg) "
                        "instead of the runs of the file")
    p.add_argument("--freeplay-deg", type=float, default=0.4)
    p.add_argument("--max-fit-error", default="default",
                   help="'default' (not worse than the default fit: checked_rfa's default), 'none', or a fraction")
    a = p.parse_args(argv)
    import models
    from solver.rfa_gate import gate_fit
    from solver.rfa_select import select_fit
    from solver.study import prepare_rfa
    from solver.timedomain.warmup import compile_kernels
    print(f"numba kernels: {compile_kernels()} s (compile or cache load, not timed below)", flush=True)
    pk_solver = None
    if a.pk == "batched":
        from solver.pk import pk_flutter as pk_solver
    out = []
    if a.fits_from:
        return _runs_only(a)
    for name in a.models:
        model = models.build_cached(name)
        machs = model.gaf.mach if a.machs is None else [m for m in a.machs if np.any(np.isclose(model.gaf.mach, m))]
        print(f"== {name}: {model.n_modes} modes, elements {[e.name for e in model.elements]}, "
              f"speeds {model.meta.get('speed_range_m_s')} m/s, band <= {model.meta.get('cutoff_hz', 'inf')} Hz",
              flush=True)
        for mach in map(float, machs):
            row = {"model": name, "mach": mach}
            t0 = time.perf_counter()
            base = prepare_rfa(model, mach)
            chk0 = gate_fit(model, base, mach, pk_solver=pk_solver)
            row["default"] = _fit_row(chk0, time.perf_counter() - t0)
            t0 = time.perf_counter()
            limit = {"default": base.max_error * (1 + 1e-9), "none": None}.get(a.max_fit_error)
            limit = float(a.max_fit_error) if a.max_fit_error not in ("default", "none") else limit
            fit, chk = select_fit(model, mach, extrapolation=base, pk_solver=pk_solver, max_fit_error=limit)
            row["auto"] = _fit_row(chk, time.perf_counter() - t0)
            for lab in ("default", "auto"):
                r = row[lab]
                print(f"Mach {mach:g} {lab:7s}: {r['method']} {r['n_lags']} lags, {r['aero_states']} aero states, "
                      f"fit error {r['max_error']:.3f} / {r['rms_error']:.3f}, gate "
                      f"{'PASSED' if r['passed'] else 'FAILED'} ({r['seconds']:.1f} s, {r['load']})"
                      + (f", tried {len(r['tried'])} before" if lab == "auto" else ""), flush=True)
                for c in r["cases"]:
                    print("    " + _fmt_case(c), flush=True)
            if not a.no_run and model.elements:
                el, v = _run_point(model, chk)
                row["run"] = {"element": el, "speed_m_s": v, "duration_s": a.duration,
                              "default": _time_run(model, v, mach, el, base, a.duration),
                              "auto": _time_run(model, v, mach, el, fit, a.duration)}
                r0, r1 = row["run"]["default"], row["run"]["auto"]
                row["run"]["ratio_wall"] = r1["wall_s"] / r0["wall_s"]
                row["run"]["ratio_cpu"] = r1["cpu_s"] / r0["cpu_s"] if r0["cpu_s"] > 0 else None
                print(f"    run {a.duration:g} s, {el} at {v:.1f} m/s: default {r0['n_states']} states "
                      f"{r0['wall_s']:.2f} s wall / {r0['cpu_s']:.2f} s CPU ({r0['status']}, "
                      f"{r0['amplitude_deg']:.3g} deg, {r0['frequency_hz']}) | auto {r1['n_states']} states "
                      f"{r1['wall_s']:.2f} s / {r1['cpu_s']:.2f} s ({r1['status']}, {r1['amplitude_deg']:.3g} deg, "
                      f"{r1['frequency_hz']}) | ratio auto/default {row['run']['ratio_wall']:.2f} wall, "
                      f"{row['run']['ratio_cpu'] or float('nan'):.2f} CPU ({_load()})", flush=True)
            out.append(row)
    if a.json:
        print(json.dumps(out, indent=1, default=float))
    return 0


def _runs_only(a) -> int:
    """Time the runs of ``--fits-from``'s rows (model, Mach, chosen fit, run point) again."""
    import models
    from solver.rfa_select import make_candidate
    from solver.study import prepare_rfa
    text = Path(a.fits_from).read_text()
    rows = json.loads(text[text.index("\n[") + 1:] if not text.startswith("[") else text)
    from solver.atmosphere import matched_point_ft
    out = []
    jobs = []
    for row in rows:
        if row["model"] not in a.models or (a.machs and row["mach"] not in a.machs):
            continue
        if a.at:
            for spec in a.at:
                m_s, alt = (float(x) for x in spec.split(","))
                if abs(m_s - row["mach"]) < 1e-9:
                    v, rho = matched_point_ft(m_s, alt)
                    jobs.append((row, "elevator", v, rho, np.deg2rad(a.freeplay_deg), alt))
        elif "run" in row:
            jobs.append((row, row["run"]["element"], row["run"]["speed_m_s"], None, None, None))
    for row, el, v, rho, fp, alt in jobs:
        model = models.build_cached(row["model"])
        mach, ch = row["mach"], row["auto"]
        # the "roger-flutter-band" family is weighted on p-k's flutter reduced frequencies (k = π f c / V)
        kf = [np.pi * c["pk_frequency_hz"] * model.gaf.ref_chord_m / c["pk_speed_m_s"] for c in ch["cases"]
              if c["pk_speed_m_s"] and c["pk_frequency_hz"]] if ch["method"] == "roger-flutter-band" else None
        fit = make_candidate(model, mach, ch["method"], ch["n_lags"], flutter_k=kf)
        r = {"model": row["model"], "mach": mach, "altitude_ft": alt, "element": el, "speed_m_s": v,
             "duration_s": a.duration,
             "default": _time_run(model, v, mach, el, prepare_rfa(model, mach), a.duration, rho, fp),
             "auto": _time_run(model, v, mach, el, fit, a.duration, rho, fp)}
        r0, r1 = r["default"], r["auto"]
        r["ratio_wall"], r["ratio_cpu"] = r1["wall_s"] / r0["wall_s"], r1["cpu_s"] / max(r0["cpu_s"], 1e-9)
        print(f"{row['model']} Mach {mach:g}, {a.duration:g} s, {el} at {v:.1f} m/s: default {r0['n_states']} states "
              f"{r0['wall_s']:.2f} s wall / {r0['cpu_s']:.2f} s CPU ({r0['status']}, {r0['amplitude_deg']:.3g} deg, "
              f"{r0['frequency_hz']}) | auto ({ch['method']} {ch['n_lags']}) {r1['n_states']} states "
              f"{r1['wall_s']:.2f} s / {r1['cpu_s']:.2f} s ({r1['status']}, {r1['amplitude_deg']:.3g} deg, "
              f"{r1['frequency_hz']}) | ratio {r['ratio_wall']:.2f} wall, {r['ratio_cpu']:.2f} CPU ({_load()})",
              flush=True)
        out.append(r)
    if a.json:
        print(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
