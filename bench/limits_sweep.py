"""Allowable-freeplay runs on the Dask engine: points per second serial / 1 / 2 workers, the whole-envelope table.

``python bench/limits_sweep.py [--model vla-actuator] [--workers 2] [--altitude-step-ft 500]
[--throughput-points 24] [--no-table] [--no-baseline] [--json]``

1. **Throughput** (points per second): the surfaces-alone runs of the table
   (every table surface at a flight point: one task) over
   ``--throughput-points`` grid points spread over the envelope — in this
   process (``serial``), on a LocalCluster of 1 worker and of ``--workers``
   workers (:func:`freeplay_app.core.shared_models.cluster`, the engine of
   ``freeplay limits``), each after a warm-up of one point per GAF Mach
   (kernels, RFA fits).  ``per_point_overhead_ms`` = (1-worker time − serial
   time) / points: what a task costs on the engine beyond its runs.
2. **The whole-envelope table** (``freeplay limits --combined``: every surface
   alone at every grid point, then the combined search) on the
   ``--workers``-worker cluster, already started and warm; the cluster's
   start is reported beside it.
3. **Baseline** (same run): the same table by the previous implementation,
   kept here only — a ``ProcessPoolExecutor`` of ``--workers`` processes per
   phase, one task per run, the combined search phase after phase, each
   fixed-tightest search a plain bisection in one task that reruns its first
   and last configuration.  The surfaces' rows and the uniform row must agree
   exactly (``tables_equal``); the fixed-tightest row (now a safeguarded
   false-position search to the bisection's tolerance definition) must have
   the same critical point and freeplays within the search tolerance of the
   bisection's (``fixed_tightest_within_tol``, ``fixed_tightest_max_rel_diff``;
   ``baseline_longest_search_runs`` against ``table_longest_search_runs``).
4. **Projection** to 64 and 1,024 cores from the measured task cost and
   overhead (the model is in ``docs/sweeps.md``, section "Scaling").

The machine is shared: every figure carries the load average (1 min) read
before and after it.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402


def _load() -> float:
    return float(Path("/proc/loadavg").read_text().split()[0]) if Path("/proc/loadavg").exists() else float("nan")


def _timed(fn):
    la0, t0 = _load(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, [la0, _load()]


def _noop(i):
    return i


def _spread(pts: list, n: int) -> list:
    if n >= len(pts):
        return list(pts)
    return [pts[int(i)] for i in np.linspace(0, len(pts) - 1, n).round().astype(int)]


def _rk() -> dict:
    """The RFA settings of every time-domain job (the gated fit), for the runs made here outside limits_table."""
    from freeplay_app.core.case import rfa_kwargs
    return rfa_kwargs()


def _groups(m):
    from freeplay_app.core.case import surface_elements, table_surfaces
    return {s: surface_elements(m, s, "surfaces", allow_all=False) for s in table_surfaces(m)}


def _alone(m, pts, executor, a):
    from solver.limits import surface_limits
    from solver.timedomain import Disturbance
    d0 = math.radians(a.freeplay_deg)
    return surface_limits(m, _groups(m), pts, freeplay_rad=d0, disturbance=Disturbance("hinge", 2.0 * d0),
                          duration_s=a.duration, executor=executor, **_rk())


def _alone_key(lims) -> list:
    return [(k, [(p.point.label, p.status, p.acceleration_rms_g) for p in v.points]) for k, v in lims.items()]


def _table(m, pts, executor, a):
    from freeplay_app.core.case import table_surfaces
    from freeplay_app.core.jobs import limits_table
    from solver.timedomain import Disturbance
    return limits_table(m, table_surfaces(m), pts, math.radians(a.freeplay_deg),
                        lambda d0: Disturbance("hinge", 2.0 * d0), a.duration, executor, combined=True)


def _key(doc) -> list:
    rows = [(r["surface"], r["allowable_freeplay_deg"], r["label"]) for r in doc["surfaces"]]
    c = doc.get("combined") or {}
    rows += [(k, tuple(sorted(v["freeplay_deg"].items())), v["label"]) for k, v in sorted(c.items())]
    return rows


# ------------------------------------------------------------------ the previous implementation (baseline only)
def _pool_map(fn, tasks, workers):
    out = [None] * len(tasks)
    with ProcessPoolExecutor(max_workers=min(workers, len(tasks))) as ex:     # a new pool per phase, as before
        futs = {ex.submit(fn, t): i for i, t in enumerate(tasks)}
        for f in as_completed(futs):
            out[futs[f]] = f.result()
    return out


def _old_combined_limit(args):
    """The bisection as it was: one configuration after the other, its first and last run made again."""
    from solver.limits import _combined_accel, _freeplays, _group_disturbance
    model, lim, groups, point, disturbance, duration_s, limit_g, tol = args

    def expand(fp):
        return _freeplays(model, {e: v for k, v in fp.items() for e in groups[k]})
    tight = min(lim, key=lim.get)
    el = groups[tight][0]
    disturbance = _group_disturbance(disturbance, el)
    others = [k for k in lim if k != tight]

    def accel(f):
        fp = {tight: lim[tight], **{k: f * lim[k] for k in others}}
        return _combined_accel(model, point, expand(fp), disturbance, duration_s, el, _rk())[0]
    runs = 2
    if accel(1.0) <= limit_g or not others:
        f = 1.0
    elif accel(1e-6) >= limit_g * (1 + tol):
        f = 0.0
    else:
        lo, hi = 1e-6, 1.0
        while hi - lo > tol * hi:
            mid = 0.5 * (lo + hi)
            runs += 1
            if accel(mid) > limit_g:
                hi = mid
            else:
                lo = mid
        f = lo
    fp = {tight: lim[tight], **{k: f * lim[k] for k in others}}
    a, _ = _combined_accel(model, point, expand(fp), disturbance, duration_s, el, _rk())
    return expand(fp), a, runs


def _old_uniform(args):
    from solver.limits import _combined_accel, _freeplays, _group_disturbance
    model, lim, groups, point, disturbance, duration_s, limit_g = args
    tight = min(lim, key=lim.get)
    el = groups[tight][0]
    fp = _freeplays(model, {e: v for k, v in lim.items() for e in groups[k]})
    a, st = _combined_accel(model, point, fp, _group_disturbance(disturbance, el), duration_s, el, _rk())
    return (limit_g / a) if (a and st.metrics.is_lco) else None


def _old_alone(args):
    from solver.limits import _run_point
    return _run_point(args)


def _baseline_table(m, pts, a) -> list:
    """The table's key numbers by the previous process-pool implementation."""
    from solver.limits import _combined_accel, _freeplays, _group_disturbance
    from solver.timedomain import Disturbance
    groups = _groups(m)
    d0 = math.radians(a.freeplay_deg)
    limit_g = 0.12
    tasks = []
    for name, els in groups.items():
        fp = _freeplays(m, {e: d0 for e in els})
        dist = _group_disturbance(Disturbance("hinge", 2.0 * d0), els[0])
        tasks += [(m, els[0], p, fp, dist, a.duration, limit_g, _rk()) for p in pts]
    res = _pool_map(_old_alone, tasks, a.workers)
    rows, lims, crits = [], {}, {}
    for j, name in enumerate(groups):
        mine = res[j * len(pts):(j + 1) * len(pts)]
        ok = [r for r in mine if r.allowable_rad is not None]
        c = min(ok, key=lambda r: r.allowable_rad) if ok else None
        rows.append((name, None if c is None else math.degrees(c.allowable_rad), None if c is None else c.point.label))
        if c is not None:
            lims[name], crits[name] = c.allowable_rad, c.point
    tight = min(lims, key=lims.get)
    dist = Disturbance("hinge", 2.0 * lims[tight])
    scales = _pool_map(_old_uniform, [(m, lims, groups, p, dist, a.duration, limit_g) for p in pts], a.workers)
    ok = [(s, p) for s, p in zip(scales, pts) if s is not None]
    crit = min(ok, key=lambda x: x[0])[1] if ok else pts[0]
    # the uniform result at the critical point: two runs in this process, as before
    el = groups[tight][0]
    d = _group_disturbance(dist, el)
    a1, _ = _combined_accel(m, crit, _freeplays(m, {e: v for k, v in lims.items() for e in groups[k]}), d,
                            a.duration, el, _rk())
    s = 1.0 if a1 == 0 else limit_g / a1
    uni = {k: v * s for k, v in lims.items()}
    _combined_accel(m, crit, _freeplays(m, {e: v for k, v in uni.items() for e in groups[k]}), d, a.duration, el, _rk())
    cands = [crit] + [c for c in crits.values() if c != crit]
    fixed = _pool_map(_old_combined_limit, [(m, lims, groups, c, dist, a.duration, limit_g, 1e-3) for c in cands],
                      a.workers)
    others = [k for k in lims if k != tight]

    def key(x):
        fp, acc, _ = x[1]
        return (round(sum(fp[groups[k][0]] / lims[k] for k in others), 9), -(acc or 0.0))
    best_c, (best_fp, best_a, _) = min(zip(cands, fixed), key=key)
    _baseline_table.longest_search_runs = max(r for _, _, r in fixed)
    _baseline_table.fixed_accel_g = best_a
    rows.append(("fixed-tightest", tuple(sorted((k, math.degrees(best_fp[groups[k][0]])) for k in lims)),
                 best_c.label))
    rows.append(("uniform", tuple(sorted((k, math.degrees(v)) for k, v in uni.items())), crit.label))
    return rows


def _fixed_compare(base: list, new: list, tol: float) -> dict:
    """The fixed-tightest rows of two tables: same critical point, each freeplay within ``tol`` relative of
    the larger (the search's bracket definition: |f − f_bisection| ≤ tol·hi, the same factor on every other
    surface)."""
    (b,) = [r for r in base if r[0] == "fixed-tightest"]
    (n,) = [r for r in new if r[0] == "fixed-tightest"]
    fb, fn = dict(b[1]), dict(n[1])
    rel = max((abs(fb[k] - fn[k]) / max(abs(fb[k]), abs(fn[k]), 1e-300) for k in fb), default=0.0)
    return {"fixed_tightest_bisection_deg": fb, "fixed_tightest_deg": fn,
            "fixed_tightest_max_rel_diff": rel,
            "fixed_tightest_within_tol": b[2] == n[2] and fb.keys() == fn.keys() and rel <= tol}


# ------------------------------------------------------------------ projection
def projection(t_point_s: float, overhead_s: float, scheduler_s: float, cores: int, table: dict | None) -> dict:
    """Points per second and table time on ``cores`` workers (model of docs/sweeps.md, "Scaling").

    Independent points: each worker does a point every t + o seconds, the one scheduler hands out a task
    every c seconds at most: rate(P) = min(P / (t + o), 1 / c).  The table: its work W (CPU seconds of
    all runs) spreads over P workers, its sequential part S (the longest bisection's runs, which
    speculation shortens by at most log2(P + 1) on a search that keeps one direction, and not at all in
    the worst case) does not: T(P) = S + (W − S) / P + n_tasks · c (Amdahl with the per-task cost).
    """
    rate = min(cores / (t_point_s + overhead_s), 1.0 / scheduler_s if scheduler_s > 0 else math.inf)
    out = {"cores": cores, "points_per_s": rate}
    if table:
        w, s, n = table["work_s"], table["sequential_s"], table["tasks"]
        out["table_s_worst"] = s + (w - s) / cores + n * scheduler_s
        out["table_s_best"] = s / math.log2(cores + 1) + (w - s) / cores + n * scheduler_s
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", default="vla-actuator", choices=["vla-bush", "vla-actuator"])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--altitude-step-ft", type=float, default=500.0)
    p.add_argument("--throughput-points", type=int, default=24)
    p.add_argument("--duration", type=float, default=5.0, help="simulated time per run [s]")
    p.add_argument("--freeplay-deg", type=float, default=1.0)
    p.add_argument("--no-table", action="store_true", help="skip the whole-envelope table (and the baseline)")
    p.add_argument("--no-baseline", action="store_true", help="skip the process-pool baseline table")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    if a.workers < 1:
        p.error(f"--workers must be >= 1, got {a.workers}")
    if a.throughput_points < 1:
        p.error(f"--throughput-points must be >= 1, got {a.throughput_points}")
    import models
    from freeplay_app.core.jobs import envelope_grid_points
    from freeplay_app.core.shared_models import cluster
    from freeplay_app.core.case import rfa_gate
    m = models.build(a.model)
    grid = envelope_grid_points(m, a.altitude_step_ft)
    # the table is refused where the time-domain fit fails its gate (issue 15: vla-actuator Mach 0.7): the bench
    # runs the points of the GAF Machs that pass and names the others
    gate = rfa_gate(m, sorted({q.mach for q in grid}), accept=True)
    refused = [b["mach"] for b in gate["machs"] if not b["passed"]]
    grid = [q for q in grid if q.mach not in refused]
    sub = _spread(grid, a.throughput_points)
    warm = [next(q for q in grid if q.mach == mach) for mach in sorted({q.mach for q in grid})]
    out = {"model": a.model, "workers": a.workers, "refused_gaf_machs": refused,
           "n_grid_points": len(grid), "throughput_points": len(sub),
           "runs_per_point": len(_groups(m)), "duration_s": a.duration, "cpu_count": os.cpu_count()}

    _alone(m, warm, None, a)                                     # kernels and RFA fits in this process
    ser, t_ser, la = _timed(lambda: _alone(m, sub, None, a))
    out.update(serial_time_s=t_ser, serial_points_per_s=len(sub) / t_ser, serial_load=la)

    noop_s = {}

    def on_cluster(n, with_table):
        with cluster(workers=n) as ex:
            _, t_start, la_start = _timed(lambda: ex.n_workers)            # start + warm kernels
            _alone(m, warm, ex, a)                                          # RFA fits on the workers
            res, t, la_run = _timed(lambda: _alone(m, sub, ex, a))
            # the engine's own cost per task: a burst of empty tasks, all in flight at once
            n_noop = 200
            _, t_noop, _ = _timed(lambda: [f.result() for f in [ex.submit(_noop, i) for i in range(n_noop)]])
            noop_s[n] = t_noop / n_noop
            tab = None
            if with_table:
                tab = _timed(lambda: _table(m, grid, ex, a))
        return res, t, la_run, t_start, la_start, tab

    r1, t1, la1, ts1, las1, _ = on_cluster(1, False)
    out.update(dask_1_worker_time_s=t1, dask_1_worker_points_per_s=len(sub) / t1, dask_1_worker_load=la1,
               cluster_1_start_s=ts1, cluster_1_start_load=las1)
    r2, t2, la2, ts2, las2, tab = on_cluster(a.workers, not a.no_table)
    key = f"dask_{a.workers}_workers" if a.workers != 2 else "dask_2_workers"
    out.update({f"{key}_time_s": t2, f"{key}_points_per_s": len(sub) / t2, f"{key}_load": la2,
                f"cluster_{a.workers}_start_s": ts2, f"cluster_{a.workers}_start_load": las2,
                f"speedup_{a.workers}_workers": t_ser / t2,
                "throughput_tables_equal": _alone_key(ser) == _alone_key(r1) == _alone_key(r2)})
    t_point = t_ser / len(sub)
    overhead = max(t1 - t_ser, 0.0) / len(sub)
    out["task_cost_s"] = t_point
    out["per_point_overhead_ms"] = 1e3 * (t1 - t_ser) / len(sub)
    table = None
    if tab is not None:
        doc, t_tab, la_tab = tab
        out.update(table_runs=doc["runs"], table_time_s=t_tab, table_load=la_tab,
                   table_speculative_unused=doc.get("combined_search", {}).get("speculative_unused"))
        if not a.no_baseline:
            base, t_base, la_base = _timed(lambda: _baseline_table(m, grid, a))
            new = _key(doc)
            exact = [r for r in new if r[0] != "fixed-tightest"]
            out.update(baseline_process_pool_time_s=t_base, baseline_load=la_base,
                       table_speedup_vs_process_pool=t_base / t_tab,
                       tables_equal=[r for r in base if r[0] != "fixed-tightest"] == exact,
                       baseline_longest_search_runs=_baseline_table.longest_search_runs,
                       fixed_tightest_bisection_accel_g=_baseline_table.fixed_accel_g,
                       fixed_tightest_accel_g=(doc.get("combined") or {}).get("fixed-tightest", {}).get(
                           "seat_accel_rms_g"),
                       **_fixed_compare(base, new, 1e-3))
            if not out["tables_equal"] or not out["fixed_tightest_within_tol"]:
                out.update(table_rows=new, baseline_rows=base)
    # the scaling model (docs/sweeps.md): c = the engine's time per empty task with 1 worker (all in flight)
    sched = noop_s[1]
    out["engine_s_per_empty_task"] = {f"{k}_workers": v for k, v in noop_s.items()}
    if tab is not None:
        cpu_run = a.workers * t_tab / max(doc["runs"], 1)           # mean worker time per run
        seq_runs = doc.get("combined_search", {}).get("longest_search_runs") or 0
        table = {"work_s": a.workers * t_tab, "sequential_s": seq_runs * cpu_run, "tasks": doc["runs"]}
        out["table_longest_search_runs"] = seq_runs
    out["projection"] = [projection(t_point, overhead, sched, c, table) for c in (a.workers, 64, 1024)]
    if a.json:
        json.dump(out, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(f"{a.model}: {len(sub)} points x {out['runs_per_point']} surfaces, load {la}"
              + (f" (GAF Mach {refused} left out: its fit fails the RFA gate)" if refused else ""))
        print(f"  serial {out['serial_points_per_s']:.2f} points/s; 1 worker {out['dask_1_worker_points_per_s']:.2f}; "
              f"{a.workers} workers {out[key + '_points_per_s']:.2f} (x{out[f'speedup_{a.workers}_workers']:.2f}); "
              f"overhead {out['per_point_overhead_ms']:.0f} ms per point")
        if tab is not None:
            print(f"  whole table: {doc['runs']} runs in {out['table_time_s']:.1f} s on {a.workers} workers "
                  f"(load {out['table_load']})" + (f"; process pool {out['baseline_process_pool_time_s']:.1f} s "
                                                   f"(load {out['baseline_load']}), tables equal: "
                                                   f"{out['tables_equal']}; fixed-tightest within the tolerance "
                                                   f"of the bisection: {out['fixed_tightest_within_tol']} (longest "
                                                   f"search {out['table_longest_search_runs']} runs, bisection "
                                                   f"{out['baseline_longest_search_runs']})"
                                                   if "tables_equal" in out else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
