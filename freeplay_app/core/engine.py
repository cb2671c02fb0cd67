"""The sweep engine: the points of a :class:`~freeplay_app.core.sweep.SweepDefinition` on dask.distributed.

:func:`run_sweep` runs a definition's points, a few per task, on a
``LocalCluster`` sized to the machine (processes, one thread each, no
dashboard), on an existing scheduler (``scheduler="tcp://host:8786"``) or on a
``dask.distributed.Client`` passed in; ``serial=True`` runs them in this
process (the reference the tests compare the cluster with).  Rows go to a
results folder (:mod:`freeplay_app.core.results`) as they arrive, so a
stopped sweep resumes: points on disk are not recomputed.

* The model reaches each worker once: it is scattered (broadcast) before the
  first task and every task refers to that copy; the driver's fingerprint
  (:func:`solver.rfa_gate.model_fingerprint`) is in the results manifest.
* The numba kernels warm on every worker before the first task
  (:func:`solver.timedomain.warmup.compile_kernels`, also in a task on a
  worker that joined later, e.g. one restarted after a crash).
* A task lost with a dying worker is rescheduled by dask (``retries``); a
  point that fails deterministically (bad input for this model, a solver
  error) becomes a row with ``status="failed"`` and its message, and the
  sweep goes on.  Tasks lost beyond the retries leave their points off disk
  (counted in :attr:`SweepRun.lost`): running the sweep again computes them.

:func:`executor` gives the same cluster as a :class:`concurrent.futures.Executor`
for other work (``freeplay_app.core.work.Worker`` accepts it).  The solver
never imports dask: this module is the only one that does.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

from .case import SURFACE_ALL, Case, load, resolve, rfa_kwargs, surface_elements
from .rules import check
from .sweep import CASE_FIELDS, SweepDefinition, case_of, points

__all__ = ["SweepRun", "WORKER_CONFIG", "run_sweep", "executor", "compute_point", "run_batch", "RETRIES", "auto_batch_size",
           "local_cluster"]

#: times dask reruns a task whose worker died (or that raised outside the per-point guard)
RETRIES = 3
#: flush rows to a part file at least this often [s] (and at the end)
FLUSH_S = 5.0
#: flush once this many rows wait
FLUSH_ROWS = 64


@dataclass
class SweepRun:
    """What a :func:`run_sweep` call did.

    Attributes
    ----------
    rows : list of dict
        Every row of the sweep (on disk before and computed now), ordered by ``point_index``.
    computed : int
        Points computed by this call (``status`` ok or failed).
    skipped : int
        Points already in the results folder (not recomputed).
    failed : int
        Points of this call recorded with ``status="failed"``.
    lost : int
        Points whose task was lost beyond the retries (not on disk: a rerun computes them).
    folder : Path or None
        The results folder (``None``: rows in memory only).
    total : int
        Points of the definition.
    time_s : float
        Wall time of the call [s].
    """

    rows: list
    computed: int
    skipped: int
    failed: int
    folder: Path | None
    total: int = 0
    lost: int = 0
    time_s: float = 0.0
    workers: int = 1
    batch_size: int = 1
    errors: list = field(default_factory=list)

    def summary(self) -> dict:
        """JSON-ready counts (no rows)."""
        return {"folder": None if self.folder is None else str(self.folder), "total": self.total,
                "computed": self.computed, "skipped": self.skipped, "failed": self.failed, "lost": self.lost,
                "time_s": self.time_s, "workers": self.workers, "batch_size": self.batch_size,
                "errors": self.errors[:10]}


# ---------------------------------------------------------------- the model on a worker
class _PinnedRegistry:
    """A registry of one model (what :func:`freeplay_app.core.case.resolve` loads a point's model from):
    the copy the driver scattered, whatever the model reference."""

    def __init__(self, ref: str, kind: str | None, model):
        import models as _models
        from .case import registry_name
        self.FAMILIES = getattr(_models, "FAMILIES", {})
        self._model = model
        names = {ref}
        if ref in _models.MODELS:
            names.add(registry_name(ref, kind, _models))
        self.MODELS = {n: None for n in names}

    def build_cached(self, name):
        return self._model


_WARM = {"done": False}


def _ensure_warm() -> None:
    """Compile (or load from numba's cache) the integrators' kernels once per process."""
    if not _WARM["done"]:
        from solver.timedomain.warmup import compile_kernels
        compile_kernels()
        _WARM["done"] = True


def _warm_worker() -> dict:
    t0 = time.perf_counter()
    _ensure_warm()
    return {"pid": os.getpid(), "warm_s": time.perf_counter() - t0}


# ---------------------------------------------------------------- one point
_FLAGS = {k: k for k in CASE_FIELDS}


def _surface_elements(rc) -> tuple:
    if rc.surface is None:
        return (rc.element,)
    if rc.surface == SURFACE_ALL:
        return tuple(e.name for e in rc.model.elements)
    return tuple(surface_elements(rc.model, rc.surface, "surface", allow_all=False))


def _lco(rc) -> dict:
    from solver.study import run_lco
    from .jobs import lco_summary
    st = run_lco(rc.model, rc.speed_m_s, **rc.run_kwargs())
    d = lco_summary(st, rc)
    allow = d.get("allowable_freeplay_deg")
    if isinstance(allow, Mapping):
        allow = allow.get(rc.element)
    return {"lco_status": d["status"], "hinge_amplitude_deg": d["hinge_amplitude_deg"],
            "hinge_rms_deg": d["hinge_rms_deg"], "frequency_hz": d["frequency_hz"],
            "period_multiplicity": d["period_multiplicity"], "acceleration_rms_g": d["acceleration_rms_g"],
            "seat_accel_rms_g": d.get("seat_accel_rms_g"), "lco_allowable_freeplay_deg": allow,
            "allowable_freeplay_hinge_moment_deg": d.get("allowable_freeplay_hinge_moment_deg"),
            "diverged_at_s": d["diverged_at_s"], "lco_warnings": "; ".join(d["warnings"]) or None}


def _df(rc) -> dict:
    from solver.study import describing_function_curve
    curve = describing_function_curve(rc.model, points=[(rc.speed_m_s, rc.density_kg_m3, rc.gaf_mach)],
                                      freeplay_rad=rc.element_freeplay_rad, element=rc.element)
    stable = [p for p in curve.points if p.stable]
    best = max(stable, key=lambda p: p.amplitude_rad) if stable else None
    return {"df_amplitude_deg": None if best is None else math.degrees(best.amplitude_rad),
            "df_frequency_hz": None if best is None else best.frequency_hz,
            "df_stiffness_ratio": None if best is None else best.stiffness_ratio,
            "df_branches": len(curve.points)}


def _flutter(rc) -> dict:
    """Flutter with the surface's hinges at zero stiffness: the matched point's (envelope models) or p-k
    over the model's speed range at the point's density (airspeed models); margin = V_f / V − 1."""
    factors = {e: 0.0 for e in _surface_elements(rc)}
    if rc.point:
        from solver.atmosphere import ft_to_m
        from solver.flutter import matched_flutter
        r = matched_flutter(rc.model, rc.point["mach"], float(ft_to_m(rc.point["altitude_ft"])), factors)
        mech = r.mechanism()
        return {"flutters": r.flutters, "flutter_speed_m_s": r.flutter_speed_m_s, "flutter_margin": r.margin,
                "flutter_frequency_hz": None if mech is None else mech["frequency_hz"],
                "flutter_mode": None if mech is None else mech["mode"]}
    from solver.study import flutter_analysis
    st = flutter_analysis(rc.model, density_kg_m3=rc.density_kg_m3, mach=rc.gaf_mach, hinge_stiffness_factor=factors)
    f = st.flutter
    vf = None if f is None else f.speed_m_s
    return {"flutters": bool(vf is not None and rc.speed_m_s >= vf), "flutter_speed_m_s": vf,
            "flutter_margin": None if vf is None else vf / rc.speed_m_s - 1.0,
            "flutter_frequency_hz": None if f is None else f.frequency_hz,
            "flutter_mode": None if f is None else st.pk.mode_labels[f.mode]}


def _allowable(rc) -> dict:
    """Allowable freeplay of the surface alone at the point (:func:`solver.limits.surface_limits`, 0.12 g)."""
    from solver.limits import FlightPoint, surface_limits
    if rc.surface == SURFACE_ALL:
        raise ValueError("surface: the allowable analysis takes one surface (the surface alone), not all")
    els = _surface_elements(rc)
    c = rc.case
    label = (f"M {rc.point['mach']:g}, {rc.point['altitude_ft']:g} ft" if rc.point else f"{rc.speed_m_s:g} m/s")
    fp = FlightPoint(rc.speed_m_s, rc.density_kg_m3, rc.gaf_mach, label,
                     flight_mach=rc.point.get("mach"), altitude_ft=rc.point.get("altitude_ft"))
    name = rc.surface or rc.element
    lim = surface_limits(rc.model, {name: els}, [fp], freeplay_rad=rc.element_freeplay_rad,
                         disturbance=rc.disturbance, duration_s=c.duration_s, dt_s=c.dt_s,
                         formulation=c.formulation, integrator=c.integrator, **rfa_kwargs(c.accept_rfa))[name]
    from .jobs import allowable_outputs
    return allowable_outputs(lim.points[0])


_ANALYSIS = {"lco": _lco, "df": _df, "flutter_margin": _flutter, "allowable": _allowable}


def compute_point(point: Mapping, analyses, registry=None) -> dict:
    """The outputs of ``analyses`` at one point (case-field dict): ValueError for bad input.

    ``registry`` is where the point's model comes from (default :mod:`models` / the model file).
    """
    case: Case = case_of(point)
    need = any(a != "flutter_margin" for a in analyses)
    if not need and case.surface not in (None, SURFACE_ALL) and case.freeplay_deg is None:
        # the flutter margin does not depend on the freeplay, which resolve asks for with a surface
        case = case.replace(freeplay_deg=1.0)
    rc = resolve(case, _FLAGS, need_element=need, registry=registry)
    out = {"element": rc.element, "point_speed_m_s": rc.speed_m_s, "point_density_kg_m3": rc.density_kg_m3,
           "gaf_mach": rc.gaf_mach}
    for a in analyses:
        out.update(_ANALYSIS[a](rc))
    return out


def _encode(v):
    return json.dumps(dict(v), sort_keys=True) if isinstance(v, Mapping) else v


def _error_text(exc: BaseException) -> str:
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return msg if isinstance(exc, ValueError) and msg else f"{type(exc).__name__}: {msg}"


def run_batch(batch: list, analyses, outputs, model_ref: str, element_kind: str | None, model) -> list[dict]:
    """Rows of a batch of points (each ``{"point_index", "point_id", case fields}``) on ``model``.

    A point that raises becomes a ``status="failed"`` row with the message; the batch goes on.
    """
    _ensure_warm()
    reg = _PinnedRegistry(model_ref, element_kind, model) if model is not None else None
    rows = []
    for p in batch:
        row = {k: _encode(v) for k, v in p.items()}
        try:
            res = compute_point(p, analyses, reg)
            row.update({o: res.get(o) for o in outputs})
            row["status"], row["error"] = "ok", None
        except Exception as exc:                  # a deterministic failure of this point: recorded, not fatal
            row.update({o: None for o in outputs})
            row["status"], row["error"] = "failed", _error_text(exc)
        rows.append(row)
    return rows


def auto_batch_size(n_points: int, n_workers: int) -> int:
    """Points per task: about 8 tasks per worker, 1-8 points each (a 50-200 ms run per point against a few
    ms of scheduling per task)."""
    if n_points <= 0:
        return 1
    return int(min(8, max(1, math.ceil(n_points / (8 * max(1, n_workers))))))


# ---------------------------------------------------------------- the cluster
#: worker settings for long GIL-holding tasks (the compiled kernels hold the GIL for a whole run): no
#: statistical profiler (a 10 ms sampling thread), no GIL-contention monitor, a slow event-loop tick and
#: system monitor.  On this loaded 2-core machine they cut a 3-run task's worker CPU time by ~25 %
#: (0.51-0.77 s → 0.38-0.64 s against 0.26-0.31 s in the calling process, load average 15-16).
#: Dask's default MALLOC_TRIM_THRESHOLD_ is left out of the workers' environment: setting it switches off
#: glibc's dynamic mmap threshold, so that every array above 128 kB of a run (the 204-state histories are
#: 8-16 MB) is mapped and page-faulted afresh.
WORKER_CONFIG = {"distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1,
                                                         "OPENBLAS_NUM_THREADS": 1},
                 "distributed.worker.profile.enabled": False,
                 "distributed.admin.system-monitor.gil.enabled": False,
                 "distributed.admin.system-monitor.interval": "2s",
                 "distributed.admin.tick.interval": "500ms"}


def local_cluster(workers: int | None = None):
    """A ``distributed.LocalCluster`` of ``workers`` processes (default: CPU count), one thread each, no dashboard
    (its health endpoint on a random port), scheduler on a random port."""
    import logging

    import dask
    from distributed import LocalCluster
    n = (os.cpu_count() or 1) if workers is None else check("workers", workers, "workers", integer=True)
    with dask.config.set(WORKER_CONFIG):             # the workers take it at spawn
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                            scheduler_port=0, scheduler_kwargs={"dashboard_address": ":0"},
                            silence_logs=logging.ERROR)


@contextlib.contextmanager
def _client(scheduler: str | None = None, workers: int | None = None, client=None):
    """A dask.distributed Client: ``client`` itself, one connected to ``scheduler``, or a new LocalCluster."""
    if client is not None:
        yield client
        return
    from distributed import Client
    if scheduler is not None:
        if not isinstance(scheduler, str) or "://" not in scheduler:
            raise ValueError(f"scheduler must be an address like tcp://host:8786, got {scheduler!r}")
        try:
            c = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"scheduler {scheduler}: cannot connect ({exc})") from None
        try:
            yield c
        finally:
            c.close()
        return
    cluster = local_cluster(workers)
    c = Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()


@contextlib.contextmanager
def executor(scheduler: str | None = None, workers: int | None = None, client=None):
    """A :class:`concurrent.futures.Executor` on dask.distributed.

    Parameters
    ----------
    scheduler : str, optional
        ``tcp://host:port`` of a running scheduler.
    workers : int, optional
        Worker processes of the LocalCluster started otherwise (default: CPU count; one thread each).
    client : distributed.Client, optional
        Use this client (not closed on exit).

    Yields
    ------
    concurrent.futures.Executor
        Tasks run with ``retries`` = :data:`RETRIES` and are never cached by key (``pure=False``).
    """
    with _client(scheduler, workers, client) as c:
        ex = c.get_executor(retries=RETRIES, pure=False)
        try:
            yield ex
        finally:
            ex.shutdown(wait=False)


# ---------------------------------------------------------------- the sweep
def _models_of(defn: SweepDefinition):
    from solver.rfa_gate import model_fingerprint
    m = load(defn.model, defn.element_kind)
    return m, {defn.element_kind or "model": model_fingerprint(m)}


class _Sink:
    """Rows as they arrive: to the results folder (flushed every few seconds / rows), to ``on_rows``."""

    def __init__(self, folder, on_rows):
        self.folder, self.on_rows = folder, on_rows
        self.buffer, self.rows, self.last = [], [], time.monotonic()

    def add(self, rows):
        self.rows.extend(rows)
        self.buffer.extend(rows)
        if self.on_rows is not None:
            self.on_rows(rows)
        if len(self.buffer) >= FLUSH_ROWS or time.monotonic() - self.last > FLUSH_S:
            self.flush()

    def flush(self):
        if self.folder is not None and self.buffer:
            self.folder.write(self.buffer)
        self.buffer, self.last = [], time.monotonic()


def run_sweep(defn: SweepDefinition, results_dir, *, scheduler: str | None = None, client=None,
              workers: int | None = None, progress: Callable | None = None, on_rows: Callable | None = None,
              serial: bool = False) -> SweepRun:
    """Run the points of ``defn`` not yet in ``results_dir``; return every row.

    Parameters
    ----------
    defn : SweepDefinition
    results_dir : path or None
        The results folder (created; resumed if it holds this definition's rows; a foreign or corrupt
        folder raises :class:`~freeplay_app.core.results.ResultsError`).  ``None``: rows in memory only.
    scheduler : str, optional
        ``tcp://host:port`` of a dask scheduler (default: a LocalCluster of ``workers`` processes).
    client : distributed.Client, optional
        Run on this client.
    workers : int, optional
        Worker processes of the LocalCluster (default: CPU count).
    progress : callable, optional
        ``progress(done, total)`` over all points of the definition (those on disk count as done).
    on_rows : callable, optional
        ``on_rows(rows)`` with each batch of new rows as it arrives (the app fills its map in).
    serial : bool
        Run in this process, no dask (the reference of the tests).

    Returns
    -------
    SweepRun
    """
    from .results import open_results, read_rows
    tic = time.perf_counter()
    pts = points(defn)
    model, fps = _models_of(defn)
    folder = open_results(results_dir, defn, pts, fps) if results_dir is not None else None
    done = set() if folder is None else folder.done_ids
    todo = [{"point_index": i, **p} for i, p in enumerate(pts) if p["point_id"] not in done]
    skipped = len(pts) - len(todo)
    outputs = defn.kept_outputs
    sink = _Sink(folder, on_rows)
    state = {"done": skipped, "failed": 0, "lost": 0, "errors": []}
    if progress is not None:
        progress(skipped, len(pts))

    def take(rows):
        sink.add(rows)
        state["done"] += len(rows)
        state["failed"] += sum(r["status"] == "failed" for r in rows)
        if progress is not None:
            progress(state["done"], len(pts))

    n_workers, batch = 1, 1
    try:
        if serial or not todo:
            batch = defn.batch_size or auto_batch_size(len(todo), 1)
            for i in range(0, len(todo), batch):
                take(run_batch(todo[i:i + batch], defn.analyses, outputs, defn.model, defn.element_kind, model))
        else:
            from distributed import as_completed
            with _client(scheduler, workers, client) as c:
                n_workers = max(1, len(c.scheduler_info().get("workers", {})))
                batch = defn.batch_size or auto_batch_size(len(todo), n_workers)
                c.run(_warm_worker)                          # kernels warm on every worker before the first task
                mfut = c.scatter(model, broadcast=True, hash=False)   # the model reaches each worker once
                futs = {}
                for i in range(0, len(todo), batch):
                    b = todo[i:i + batch]
                    f = c.submit(run_batch, b, defn.analyses, outputs, defn.model, defn.element_kind, mfut,
                                 retries=RETRIES, pure=False)
                    futs[f] = b
                for f in as_completed(list(futs)):
                    try:
                        rows = f.result()
                    except Exception as exc:                 # lost beyond the retries: left for a rerun
                        state["lost"] += len(futs[f])
                        state["errors"].append(_error_text(exc))
                        continue
                    take(rows)
                    futs.pop(f, None)
    finally:
        sink.flush()
    if folder is not None:
        folder.compact()               # the run ended: its part files merged into one (results.py)
        rows = read_rows(folder.folder)
    else:
        rows = sorted(sink.rows, key=lambda r: r["point_index"])
    return SweepRun(rows=rows, computed=len(sink.rows), skipped=skipped, failed=state["failed"],
                    folder=None if folder is None else folder.folder, total=len(pts), lost=state["lost"],
                    time_s=time.perf_counter() - tic, workers=n_workers, batch_size=batch, errors=state["errors"])
