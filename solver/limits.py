"""Allowable freeplay: per surface over flight points, combined, hinge-moment check.

Methodology §10 and thesis chapter 5.  For a surface with freeplay δ0 (the
other surfaces without freeplay) a time-domain run gives the RMS acceleration
a_rms(δ0) of the criterion outputs (pilot seat); the system is homogeneous in
δ0 and the disturbance, so

    δ_allow = δ0 · a_limit / a_rms(δ0)                        (0.12 g by default)

from one run per flight point; the allowable freeplay of the surface is the
smallest over the points (its *critical point*).  :func:`scaling_check`
verifies the homogeneity with a second δ0.

Combined freeplay (all surfaces at once), two definitions:

* ``"fixed-tightest"`` (thesis 5.2.4/5.3.4): the tightest surface stays at
  its own limit and the others' freeplays, scaled together by a factor f, are
  lowered until the criterion holds: the largest f with a(f) ≤ 0.12 g to a
  relative tolerance (1e-3) — the definition of a bisection on f, reached by
  safeguarded false position (:func:`_fixed_search`) in about a third of a
  bisection's runs;
* ``"uniform"``: all surfaces at their own limits scaled by one factor,
  which by homogeneity is 0.12 g / a_rms(all at their limits) — one run.

Also: the LCO hinge moment against a fraction (10 %) of a limit hinge moment
(:func:`hinge_moment_ratio`), the per-mode maximum modal displacement,
velocity and acceleration (:func:`modal_extremes`, thesis Table 5.2), and
an initial-condition trade-off table (:func:`initial_condition_table`,
thesis Table 5.1).  Runs over many points go to any
:class:`concurrent.futures.Executor` (:func:`run_many`; the app and the CLI
pass the Dask executor of :mod:`freeplay_app.core.engine` — this module never
imports dask): one task per flight point for the surfaces alone, one task
per run for the combined search, scheduled run by run
(:func:`combined_limits`).  The runs of a point share its
eigendecompositions (:mod:`solver.timedomain.shared`).  Results are those
of the sequential definition, bit for bit.
"""
from __future__ import annotations

import dataclasses
from concurrent.futures import FIRST_COMPLETED, Executor, Future, as_completed, wait
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .freeplay import freeplay_moment
from .lco import G0
from .model import ModalModel
from .study import ACCELERATION_LIMIT_G, LcoStudy, run_lco
from .timedomain import Disturbance

__all__ = ["FlightPoint", "PointResult", "SurfaceLimit", "CombinedLimit", "surface_limit", "surface_limits",
           "combined_limit", "combined_limits",
           "scaling_check", "hinge_moment_ratio", "hinge_moment_allowable", "hinge_moment_amplitude", "modal_extremes",
           "initial_condition_table", "run_many", "HINGE_MOMENT_FRACTION"]

HINGE_MOMENT_FRACTION = 0.10   #: LCO hinge moment ≤ 10 % of the limit hinge moment (Anderson et al.)


@dataclass(frozen=True)
class FlightPoint:
    """A flight condition: airspeed [m/s], density [kg/m³], GAF Mach number, and a label.

    ``flight_mach`` and ``altitude_ft`` [ft] (optional) record the envelope
    point a matched condition came from (V = M·a(h), ρ = ρ(h)); ``mach`` is
    the tabulated GAF Mach used for the aerodynamics.
    """

    speed_m_s: float
    density_kg_m3: float
    mach: float | None = None
    label: str = ""
    flight_mach: float | None = None
    altitude_ft: float | None = None

    def __post_init__(self):
        # a time-domain flight condition: both > 0 (solver.statespace.check_flight_condition, positive=True)
        for nm in ("speed_m_s", "density_kg_m3"):
            v = getattr(self, nm)
            if v is None or isinstance(v, bool) or not np.isfinite(v) or v <= 0:
                raise ValueError(f"{nm} must be finite and > 0, got {v}")


@dataclass
class PointResult:
    """The run of one surface at one point (summary only: picklable and small)."""

    point: FlightPoint
    freeplay_rad: dict
    status: str
    acceleration_rms_g: float | None
    hinge_amplitude_rad: float
    frequency_hz: float
    allowable_rad: float | None
    hinge_moment_nm: float


@dataclass
class SurfaceLimit:
    """Allowable freeplay of one surface over the points (``None``: no LCO anywhere)."""

    element: str
    allowable_rad: float | None
    critical: PointResult | None
    points: list = field(default_factory=list)

    def within_frequency(self, max_hz: float) -> tuple[float | None, "PointResult | None"]:
        """Allowable freeplay [rad] and critical point over the points whose LCO frequency is ≤ ``max_hz``.

        A model's structure is verified up to a modal cut-off frequency
        (``model.meta["cutoff_hz"]``, 58 Hz for the built-in aircraft): an LCO
        above it involves modes the model does not represent well, so the
        table shows the limit both with and without such points.
        """
        ok = [r for r in self.points if r.allowable_rad is not None and np.isfinite(r.frequency_hz)
              and r.frequency_hz <= max_hz]
        crit = min(ok, key=lambda r: r.allowable_rad) if ok else None
        return (None if crit is None else crit.allowable_rad), crit

    @property
    def warnings(self) -> list[str]:
        """Points the limit cannot speak for: numerically unresolved runs (see :mod:`solver.lco`)."""
        bad = [p for p in self.points if p.status == "unresolved"]
        if not bad:
            return []
        where = ", ".join(f"{p.point.speed_m_s:.4g} m/s" for p in bad[:5]) + (" ..." if len(bad) > 5 else "")
        return [f"{len(bad)} of {len(self.points)} points numerically unresolved ({where}): "
                "the allowable freeplay does not cover them"]

    def summary(self) -> dict:
        c = self.critical
        return {"surface": self.element, "warnings": self.warnings,
                "allowable_freeplay_deg": None if self.allowable_rad is None else float(np.rad2deg(self.allowable_rad)),
                "critical_point": None if c is None else {**c.point.__dict__},
                "seat_accel_rms_g": None if c is None else c.acceleration_rms_g,
                "points": [{**p.point.__dict__, "status": p.status, "acceleration_rms_g": p.acceleration_rms_g,
                            "allowable_freeplay_deg": None if p.allowable_rad is None
                            else float(np.rad2deg(p.allowable_rad))} for p in self.points]}


@dataclass
class CombinedLimit:
    """Freeplays of all surfaces at once that meet the criterion at ``point``."""

    method: str
    freeplay_rad: dict
    acceleration_rms_g: float | None
    point: FlightPoint
    note: str = ""
    runs: int = 0          #: time-domain runs it took

    def summary(self) -> dict:
        return {"method": self.method, "point": dict(self.point.__dict__),
                "freeplay_deg": {k: float(np.rad2deg(v)) for k, v in self.freeplay_rad.items()},
                "seat_accel_rms_g": self.acceleration_rms_g, "note": self.note, "runs": self.runs}


def hinge_moment_amplitude(study: LcoStudy, element: str | None = None) -> float:
    """Max |hinge moment| [N·m] of ``element`` over the converged window (freeplay law, total stiffness)."""
    name = study.element if element is None else element
    e = study.model.element(name)
    r = study.result
    w = r.t >= study.metrics.window_start_s
    d = r.hinge[r.element_names.index(name)][w]
    return float(np.abs(freeplay_moment(d, e.total_stiffness, e.freeplay_rad, e.gap_center_rad)).max(initial=0.0))


def hinge_moment_ratio(study: LcoStudy, limit_hinge_moment_nm: float, element: str | None = None,
                       fraction: float = HINGE_MOMENT_FRACTION) -> float:
    """LCO hinge moment / (fraction · limit hinge moment); ≤ 1 meets the criterion."""
    if not (np.isfinite(limit_hinge_moment_nm) and limit_hinge_moment_nm > 0):
        raise ValueError(f"limit_hinge_moment_nm must be > 0 N·m, got {limit_hinge_moment_nm}")
    return hinge_moment_amplitude(study, element) / (fraction * limit_hinge_moment_nm)


def hinge_moment_allowable(study: LcoStudy, limit_hinge_moment_nm: float, element: str | None = None,
                           fraction: float = HINGE_MOMENT_FRACTION) -> tuple[float, float]:
    """(ratio of :func:`hinge_moment_ratio`, allowable freeplay δ0 / ratio [rad]) of an LCO run: the freeplay
    at which the LCO hinge moment is ``fraction`` of the limit (the response scales with δ0; ``inf`` when
    the run has no hinge moment)."""
    name = study.element if element is None else element
    ratio = hinge_moment_ratio(study, limit_hinge_moment_nm, name, fraction)
    return ratio, (float(study.freeplay_rad[name] / ratio) if ratio > 0 else float("inf"))


def modal_extremes(study: LcoStudy) -> list[dict]:
    """Per mode: max |ξ|, |ξ'|, |ξ''| over the converged window (thesis Table 5.2)."""
    r = study.result
    n = study.model.n_modes
    w = r.t >= study.metrics.window_start_s
    return [{"mode": name, "max_displacement": float(np.abs(r.x[i, w]).max()),
             "max_velocity": float(np.abs(r.x[n + i, w]).max()),
             "max_acceleration": float(np.abs(r.xi_ddot[i, w]).max())}
            for i, name in enumerate(study.model.mode_names)]


def _freeplays(model: ModalModel, active: dict) -> dict:
    return {e.name: float(active.get(e.name, 0.0)) for e in model.elements}


def _run_point(args) -> PointResult:
    model, element, point, freeplay, disturbance, duration_s, limit_g, kw = args
    st = run_lco(model, point.speed_m_s, density_kg_m3=point.density_kg_m3, mach=point.mach,
                 freeplay_rad=freeplay, disturbance=disturbance, duration_s=duration_s, element=element,
                 acceleration_limit_g=limit_g, **kw)
    a = st.metrics.acceleration_rms_g
    d0 = freeplay[element]
    allow = None
    if st.metrics.is_lco and a:
        allow = d0 * limit_g / a
    return PointResult(point=point, freeplay_rad=freeplay, status=st.metrics.status, acceleration_rms_g=a,
                       hinge_amplitude_rad=st.metrics.amplitude_rad, frequency_hz=st.metrics.frequency_hz,
                       allowable_rad=allow, hinge_moment_nm=hinge_moment_amplitude(st))


def _run_points(args) -> list:
    """The runs of several surfaces at one flight point (one task: they share the point's state space and,
    where their stiffness configuration agrees, its eigendecompositions, :mod:`solver.timedomain.shared`)."""
    model, point, runs, duration_s, limit_g, kw = args
    return [_run_point((model, element, point, fp, dist, duration_s, limit_g, kw)) for element, fp, dist in runs]


def run_many(fn: Callable, tasks: list, executor: Executor | None = None, progress: Callable | None = None,
             on_result: Callable | None = None, weight: Callable | None = None) -> list:
    """``[fn(t) for t in tasks]``, in this process or on ``executor``.

    Parameters
    ----------
    fn : callable
        A module-level function (picklable) of one task.
    tasks : list
    executor : concurrent.futures.Executor, optional
        Where the tasks run (e.g. the Dask executor of :func:`freeplay_app.core.engine.executor`); default
        in this process, one after the other.  Tasks are submitted in order (the longest first, where the
        caller knows them).
    progress : callable, optional
        ``progress(done, total)``, called in the calling thread as results arrive; ``done`` and ``total``
        count ``weight(task)`` (default 1 per task).
    on_result : callable, optional
        ``on_result(index, result)`` as each result arrives (the calling thread).

    Returns
    -------
    list
        The results in the order of ``tasks``.
    """
    w = [1 if weight is None else int(weight(t)) for t in tasks]
    total, done = sum(w), 0
    out = [None] * len(tasks)
    if executor is None:
        for i, t in enumerate(tasks):
            out[i] = fn(t)
            done += w[i]
            if on_result:
                on_result(i, out[i])
            if progress:
                progress(done, total)
        return out
    futs = {executor.submit(fn, t): i for i, t in enumerate(tasks)}
    try:
        for f in as_completed(futs):
            i = futs[f]
            out[i] = f.result()
            done += w[i]
            if on_result:
                on_result(i, out[i])
            if progress:
                progress(done, total)
    except BaseException:
        for f in futs:
            f.cancel()
        raise
    return out


def surface_limit(model: ModalModel, element: str, points: list[FlightPoint], freeplay_rad: float = np.deg2rad(1.0),
                  disturbance: Disturbance | None = None, duration_s: float = 5.0,
                  limit_g: float = ACCELERATION_LIMIT_G, executor: Executor | None = None, progress=None,
                  **run_kw) -> SurfaceLimit:
    """Allowable freeplay of ``element`` alone (others without freeplay), minimum over ``points``.

    The one-surface case of :func:`surface_limits` (same runs, same result).
    An unknown ``element`` raises ``KeyError`` (:meth:`ModalModel.element`).
    """
    model.element(element)
    return surface_limits(model, {element: (element,)}, points, freeplay_rad, disturbance, duration_s, limit_g,
                          executor, progress, **run_kw)[element]


def _group_disturbance(disturbance: Disturbance | None, element: str) -> Disturbance | None:
    if disturbance is not None and disturbance.kind in ("hinge", "pulse") and disturbance.element is None:
        return dataclasses.replace(disturbance, element=element)
    return disturbance


def surface_limits(model: ModalModel, groups: dict, points: list[FlightPoint],
                   freeplay_rad: float = np.deg2rad(1.0), disturbance: Disturbance | None = None,
                   duration_s: float = 5.0, limit_g: float = ACCELERATION_LIMIT_G, executor: Executor | None = None,
                   progress=None, on_point: Callable | None = None, **run_kw) -> dict:
    """Allowable freeplay of several surfaces, each alone; one task per flight point (all its surfaces).

    Parameters
    ----------
    model : ModalModel
    groups : dict
        Surface name → tuple of element names that get the freeplay together
        (e.g. ``{"aileron": ("aileron_left", "aileron_right"), "elevator": ("elevator",)}``);
        the hinge metrics describe the first element of each group, every
        other element has no freeplay.
    points : list of FlightPoint
        Flight points; each surface's limit is the minimum over them.
    freeplay_rad : float
        δ0 of the limit runs [rad], > 0 (the result scales with it).
    disturbance : Disturbance, optional
        A ``hinge``/``pulse`` disturbance without an element acts on the first
        element of each group.
    duration_s : float
        Simulated time per run [s].
    limit_g : float
        RMS acceleration criterion [g].
    executor : concurrent.futures.Executor, optional
        Where the tasks run (:func:`run_many`; default in this process);
        ``progress(done, total)`` counts the runs of all groups together.
    on_point : callable, optional
        ``on_point(surface, PointResult)`` as each run arrives (in the calling thread).

    Returns
    -------
    dict
        Surface name → :class:`SurfaceLimit` (``element`` holds the surface name).
    """
    if not groups:
        raise ValueError("groups must name at least one surface")
    for name, els in groups.items():
        if not els:
            raise ValueError(f"groups[{name!r}] must list at least one element")
        names = [x.name for x in model.elements]
        for e in els:
            if e not in names:
                raise ValueError(f"groups[{name!r}]: {e!r} is not an element of {model.name}; available: {names}")
    if not points:
        raise ValueError("points must contain at least one FlightPoint")
    if not (np.isfinite(freeplay_rad) and freeplay_rad > 0):
        raise ValueError(f"freeplay_rad must be > 0 rad for a limit run, got {freeplay_rad}")
    runs = [(els[0], _freeplays(model, {e: freeplay_rad for e in els}), _group_disturbance(disturbance, els[0]))
            for els in groups.values()]
    names = list(groups)
    tasks = [(model, p, runs, duration_s, limit_g, run_kw) for p in points]

    def arrived(i, res):
        if on_point:
            for name, r in zip(names, res):
                on_point(name, r)
    res = run_many(_run_points, tasks, executor, progress, on_result=arrived, weight=lambda t: len(t[2]))
    out = {}
    for j, name in enumerate(names):
        mine = [r[j] for r in res]
        lim = [r for r in mine if r.allowable_rad is not None]
        crit = min(lim, key=lambda r: r.allowable_rad) if lim else None
        out[name] = SurfaceLimit(element=name, allowable_rad=None if crit is None else crit.allowable_rad,
                                 critical=crit, points=mine)
    return out


def scaling_check(model: ModalModel, element: str, point: FlightPoint, freeplay_rad: float,
                  factor: float = 2.0, disturbance: Disturbance | None = None, duration_s: float = 5.0,
                  **run_kw) -> dict:
    """Run δ0 and factor·δ0 (disturbance scaled too) and report the amplitude and acceleration ratios."""
    d = disturbance or Disturbance()
    out = []
    for f in (1.0, factor):
        st = run_lco(model, point.speed_m_s, density_kg_m3=point.density_kg_m3, mach=point.mach,
                     freeplay_rad=_freeplays(model, {element: f * freeplay_rad}), disturbance=d.scaled(f),
                     duration_s=duration_s, element=element, **run_kw)
        out.append(st.metrics)
    a0, a1 = out[0].acceleration_rms_g, out[1].acceleration_rms_g
    return {"factor": factor, "amplitude_ratio": out[1].amplitude_rad / out[0].amplitude_rad,
            "acceleration_ratio": None if not a0 else a1 / a0, "status": [out[0].status, out[1].status]}


def _combined_accel(model, point, freeplay, disturbance, duration_s, element, run_kw):
    st = run_lco(model, point.speed_m_s, density_kg_m3=point.density_kg_m3, mach=point.mach, freeplay_rad=freeplay,
                 disturbance=disturbance, duration_s=duration_s, element=element, **run_kw)
    return st.metrics.acceleration_rms_g or 0.0, st


def combined_limit(model: ModalModel, limits: dict, point: FlightPoint, method: str = "fixed-tightest",
                   disturbance: Disturbance | None = None, duration_s: float = 5.0,
                   limit_g: float = ACCELERATION_LIMIT_G, tol: float = 1e-3, groups: dict | None = None,
                   **run_kw) -> CombinedLimit:
    """Freeplay of all surfaces at once meeting the criterion at ``point``.

    ``limits``: {element: allowable freeplay alone [rad]} (surfaces without an
    LCO may be left out: they get no freeplay).  With ``groups`` (surface name
    → element names, as in :func:`surface_limits`) the keys of ``limits`` are
    surface names and each surface's elements share its freeplay (the
    tightest *surface* stays at its limit).  A ``hinge``/``pulse``
    disturbance without an element acts on the tightest surface's first
    element.  See the module docstring for the two methods.  A configuration
    is run once (the search's last bracket, which is the result, is not
    run again): ``runs`` counts the runs made.
    """
    if method not in ("fixed-tightest", "uniform"):
        raise ValueError(f"method must be 'fixed-tightest' or 'uniform', got {method!r}")
    lim, groups = _checked_limits(model, limits, groups)
    search = _Search(model, lim, groups, disturbance, duration_s, limit_g, tol, run_kw)
    first = search.evaluate(point, search.fixed(1.0))
    if method == "uniform":
        a = first[0]
        s = 1.0 if a == 0 else limit_g / a
        fp = {k: v * s for k, v in lim.items()}
        a2 = search.evaluate(point, fp)[0]
        return CombinedLimit("uniform", search.expand(fp), a2, point,
                             note=f"all surfaces at {s:.4g} x their own limits", runs=2)
    memo = {1.0: first}
    while True:
        done, path = _replay(memo, limit_g, tol, bool(search.others), 1)
        if done is not None:
            return search.result(point, done, len(memo))
        memo[path[0]] = search.evaluate(point, search.fixed(path[0]))


def _checked_limits(model, limits, groups):
    lim = {k: float(v) for k, v in limits.items() if v is not None and np.isfinite(v) and v > 0}
    if not lim:
        raise ValueError("limits must give a positive allowable freeplay for at least one surface")
    groups = {k: (k,) for k in lim} if groups is None else {k: tuple(groups[k]) for k in lim}
    for els in groups.values():
        for e in els:
            model.element(e)
    return lim, groups


_FLOOR = 1e-6       #: smallest factor on the other surfaces of the fixed-tightest search
#: resolution of the fixed-tightest factor: once a run at a factor ≤ this exceeds the criterion, the search
#: stops and reports the bracket's lower end (conservative) — the others' freeplay is then below 0.1 % of
#: their own limits, which no rigging can tell from none; resolving it further cost the whole-envelope table
#: ~13 of its longest chain's 16 runs, each 3–6 × a normal run (the others chatter through tiny gaps)
_RESOLUTION = 1e-3


def _fixed_search(limit_g: float, tol: float, has_others: bool):
    """The fixed-tightest search as a generator: yields ``(f, guess)`` — a factor f on the other surfaces'
    limits and a guess of its outcome (for speculation only, :func:`_replay`) — and receives the RMS
    acceleration [g] with them at f (the tightest at its limit); returns (f, note, acceleration).

    The answer is defined as by a bisection: the largest f found with a(f) ≤ limit in a final bracket
    [lo, hi] with a(hi) > limit and hi − lo ≤ tol·hi (lo = the floor :data:`_FLOOR` counts as meeting the
    criterion when a(floor) < limit·(1 + tol)), or, once hi ≤ :data:`_RESOLUTION`, the lower end lo of
    that bracket (the others need less than 0.1 % of their own limits; lo is on the safe side).  The bracket is shrunk by safeguarded false position
    (:func:`_next_factor`): false-position steps on g(f) = a(f) − limit with the Anderson–Björck
    modification, a bisection step (geometric while hi/lo > 2) whenever the last two steps together did
    not halve the bracket, every trial kept ≥ tol·hi/4 inside it — a bounded number of runs, on
    monotone criteria within tol·hi of a bisection's answer and on average in ~40 % of its runs
    (``tests/solver/test_limits_cache.py``).
    """
    a1 = yield 1.0, 2 * limit_g + 1
    if a1 <= limit_g or not has_others:
        f, note = 1.0, "the surfaces at their own limits together still meet the criterion"
    else:
        a0 = yield _FLOOR, 0.0
        if a0 >= limit_g * (1 + tol):
            f = 0.0
            note = ("the tightest surface at its limit alone exceeds the criterion when combined; "
                    "others need no freeplay")
        else:
            lo, hi = _FLOOR, 1.0
            g_lo, g_hi = min(a0 - limit_g, 0.0), a1 - limit_g      # g_lo ≤ 0 < g_hi
            last, n, widths = 0, 0, [hi - lo]
            while hi - lo > tol * hi and hi > _RESOLUTION:
                # a bisection step when the last two steps did not halve the bracket together
                bisect = len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]
                mid = _next_factor(lo, hi, g_lo, g_hi, tol, bisect, (hi if last > 0 else lo) if last else None)
                a = yield mid, (limit_g + g_hi if last > 0 else limit_g + g_lo)
                n += 1
                g = a - limit_g
                # Anderson–Björck: when the same end moves twice in a row, the kept end's value is scaled
                # by 1 − g_new/g_old (by ½ if that is not positive), which pulls the next trial across
                if g > 0:
                    if last > 0:
                        k = 1.0 - g / g_hi
                        g_lo *= k if k > 0 else 0.5
                    hi, g_hi = mid, g
                    last = 1
                else:
                    if last < 0:
                        k = 1.0 - g / g_lo if g_lo < 0 else 0.0
                        g_hi *= k if k > 0 else 0.5
                    lo, g_lo = mid, g
                    last = -1
                widths.append(hi - lo)
            f = lo
            if hi - lo > tol * hi:
                note = (f"others need less than {hi:.3g} x their own limits (below the search's resolution "
                        f"{_RESOLUTION:g}): lowered to {f:.4g} x, on the safe side ({n} steps)")
            else:
                note = (f"others lowered to {f:.4g} x their own limits (safeguarded false position, "
                        f"tolerance {tol:g}, {n} steps)")
    a = yield f, None
    return f, note, a


def _next_factor(lo: float, hi: float, g_lo: float, g_hi: float, tol: float, bisect: bool,
                 last: float | None) -> float:
    """The next trial factor of :func:`_fixed_search` in the bracket (lo, hi) with g(lo) ≤ 0 < g(hi).

    A bisection step (the geometric mean while hi/lo > 2, else the midpoint) when ``bisect``; otherwise
    the false-position root lo − g_lo·(hi − lo)/(g_hi − g_lo), moved to tol·hi/2 from ``last`` (the end
    just evaluated) when it falls closer to it than that, so that a converged estimate closes the
    bracket with one more run.  Every trial stays at least tol·hi/4 inside the bracket.
    """
    step = 0.5 * tol * hi
    if bisect:
        x = (lo * hi) ** 0.5 if hi > 2.0 * lo else 0.5 * (lo + hi)
    else:
        x = lo - g_lo * (hi - lo) / (g_hi - g_lo) if g_hi > g_lo else 0.5 * (lo + hi)
        if last is not None and abs(x - last) < step:
            x = last - step if last == hi else last + step
    eps = 0.5 * step
    return min(max(x, lo + eps), hi - eps)


def _replay(memo: dict, limit_g: float, tol: float, has_others: bool, depth: int) -> tuple:
    """Replay :func:`_fixed_search` on the runs made so far (``memo``: factor → (a, status, is_lco)).

    Returns ``((f, note, a), [])`` when the search is complete, else ``(None, path)``: the next ``depth``
    factors it would run, the first certainly needed, the others *speculative* — on the search's own
    guess of each outcome not known yet (that its last decision repeats), so that a search that keeps
    lowering the others runs ahead on as many workers as are free.  Evaluating speculative factors never
    changes the result: the decisions are made on the runs of the factors the search asks for.
    """
    gen = _fixed_search(limit_g, tol, has_others)
    path = []
    f, guess = next(gen)
    try:
        while True:
            if f in memo:
                a = memo[f][0]
            else:
                path.append(f)
                if len(path) >= depth or guess is None:
                    return None, path
                a = guess
            f, guess = gen.send(a)
    except StopIteration as stop:
        return (None, path) if path else (stop.value, [])


class _Search:
    """The configurations of the combined search (surfaces → freeplay [rad]) and their runs."""

    def __init__(self, model, lim, groups, disturbance, duration_s, limit_g, tol, run_kw):
        self.model, self.lim, self.groups, self.limit_g, self.tol = model, lim, groups, limit_g, tol
        self.tight = min(lim, key=lim.get)
        self.others = [k for k in lim if k != self.tight]
        self.element = groups[self.tight][0]
        self.disturbance = _group_disturbance(disturbance, self.element)
        self.duration_s, self.run_kw = duration_s, run_kw

    def fixed(self, f: float) -> dict:
        """The tightest surface at its limit, the others at f × theirs."""
        return {self.tight: self.lim[self.tight], **{k: f * self.lim[k] for k in self.others}}

    def expand(self, fp: dict) -> dict:
        return _freeplays(self.model, {e: v for k, v in fp.items() for e in self.groups[k]})

    def task(self, point, fp):
        return (self.model, point, self.expand(fp), self.disturbance, self.duration_s, self.element, self.run_kw)

    def evaluate(self, point, fp) -> tuple:
        return _combined_run(self.task(point, fp))

    def result(self, point, done, runs) -> CombinedLimit:
        f, note, a = done
        return CombinedLimit("fixed-tightest", self.expand(self.fixed(f)), a, point, note=note, runs=runs)


def _combined_run(args) -> tuple:
    """(RMS acceleration [g] or 0, status, is_lco) of one combined configuration at one point (one task)."""
    model, point, freeplay, disturbance, duration_s, element, run_kw = args
    a, st = _combined_accel(model, point, freeplay, disturbance, duration_s, element, run_kw)
    return a, st.metrics.status, st.metrics.is_lco


class _Inline(Executor):
    """Runs each task at submission, in the calling thread (the serial path of :func:`combined_limits`)."""

    def submit(self, fn, /, *args, **kwargs):
        fut = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            fut.set_exception(exc)
        return fut


def combined_limits(model: ModalModel, limits: dict, points: list[FlightPoint], groups: dict | None = None,
                    candidates: list[FlightPoint] | None = None, disturbance: Disturbance | None = None,
                    duration_s: float = 5.0, limit_g: float = ACCELERATION_LIMIT_G,
                    executor: Executor | None = None, progress=None, tol: float = 1e-3, slots: int = 2,
                    **run_kw) -> dict:
    """Combined limits over flight points, with the critical point of each method.

    * ``"uniform"``: one run per point with every surface at its own limit;
      by homogeneity the point's factor is 0.12 g / a_rms; the critical point
      has the smallest factor, where :func:`combined_limit` gives the result.
    * ``"fixed-tightest"``: :func:`combined_limit` (the search of :func:`_fixed_search`) at each
      candidate point (default: the uniform critical point and ``candidates``,
      e.g. the surfaces' own critical points); the critical point is the one
      where the other surfaces must be lowered most (ties: the larger
      acceleration).

    Scheduling (the results are those of the sequential definition, run by
    run): every run is one task, at most ``slots`` in flight on ``executor``,
    chosen in this order — the next run of a search (the searches at
    ``candidates`` start at once: their first run is the uniform run at that
    point), the uniform runs, then *speculative* search runs on free slots
    (:func:`_replay`).  No configuration is run twice.

    Parameters
    ----------
    model : ModalModel
    limits : dict
        Surface (or element) → allowable freeplay alone [rad]; ``None`` entries
        (no LCO) are left out.
    points : list of FlightPoint
        Points of the uniform search.
    groups : dict, optional
        Surface name → element names (see :func:`combined_limit`).
    candidates : list of FlightPoint, optional
        Extra points of the fixed-tightest search.
    disturbance, duration_s, limit_g, executor, progress, run_kw
        As in :func:`surface_limits` (``progress`` counts the uniform runs and the searches).
    tol : float
        Relative tolerance of the fixed-tightest search (:func:`combined_limit`).
    slots : int
        Runs kept in flight on ``executor`` (its workers; 1 without an executor).

    Returns
    -------
    dict
        ``{"uniform": CombinedLimit, "fixed-tightest": CombinedLimit,
        "uniform_points": [{"point", "acceleration_rms_g", "status", "scale"}], "runs": int,
        "speculative_unused": int}`` (``runs``: every time-domain run made, speculative ones included;
        ``speculative_unused``: those the searches did not need; ``longest_search_runs``: the runs of the
        longest search, the table's sequential part).
    """
    lim, groups = _checked_limits(model, limits, groups)
    if not points:
        raise ValueError("points must contain at least one FlightPoint")
    search = _Search(model, lim, groups, disturbance, duration_s, limit_g, tol, run_kw)
    has_others = bool(search.others)
    slots = 1 if executor is None else max(1, int(slots))
    ex = _Inline() if executor is None else executor
    memo: dict = {}                        # point -> {factor: (a, status, is_lco)}
    chains: list = []                      # points of the fixed-tightest searches (in order)
    for c in candidates or []:
        if c not in chains:
            chains.append(c)
    results: dict = {}                     # point -> (f, note, a) of a finished search
    todo = [p for p in points if p not in chains]
    flying: dict = {}                      # future -> (point, factor or "scaled")
    state = {"crit": None, "scaled": None, "runs": 0}
    total = len(points) + len(chains) + 2

    def busy(p, f):
        return any(v == (p, f) for v in flying.values())

    def report():
        if progress:
            n = sum(1.0 in memo.get(p, {}) for p in points) + len(results) + (state["scaled"] is not None)
            progress(min(n, total), total)

    def next_task():
        # 1. the next run each unfinished search needs
        for c in chains:
            if c in results:
                continue
            done, path = _replay(memo.setdefault(c, {}), limit_g, tol, has_others, 1)
            if done is not None:
                results[c] = done
                continue
            if not busy(c, path[0]):
                return c, path[0]
        # 2. the uniform factor at the critical point
        if state["crit"] is not None and state["scaled"] is None and not busy(state["crit"], "scaled"):
            return state["crit"], "scaled"
        # 3. the uniform runs
        while todo:
            p = todo.pop(0)
            if 1.0 not in memo.get(p, {}) and not busy(p, 1.0):
                return p, 1.0
        # 4. speculative runs of the searches, on free slots
        for depth in range(2, 2 + slots):
            for c in chains:
                if c in results:
                    continue
                for f in _replay(memo[c], limit_g, tol, has_others, depth)[1]:
                    if f not in memo[c] and not busy(c, f):
                        return c, f
        return None

    def submit(p, f):
        fp = search.fixed(f) if f != "scaled" else {k: v * state["s"] for k, v in lim.items()}
        flying[ex.submit(_combined_run, search.task(p, fp))] = (p, f)

    try:
        while True:
            while len(flying) < slots:
                t = next_task()
                if t is None:
                    break
                submit(*t)
            if not flying:
                if state["crit"] is None:
                    raise RuntimeError("combined_limits: uniform runs missing")   # not reachable
                break
            fin, _ = wait(list(flying), return_when=FIRST_COMPLETED)
            for fut in fin:
                p, f = flying.pop(fut)
                out = fut.result()
                state["runs"] += 1
                if f == "scaled":
                    state["scaled"] = out
                else:
                    memo.setdefault(p, {})[f] = out
            if state["crit"] is None and all(1.0 in memo.get(p, {}) for p in points):
                rows = [_uniform_row(p, memo[p][1.0], limit_g) for p in points]
                scaled = [r for r in rows if r["scale"] is not None]
                crit = state["crit"] = min(scaled, key=lambda r: r["scale"])["point"] if scaled else points[0]
                a = memo[crit][1.0][0]
                state["s"] = 1.0 if a == 0 else limit_g / a
                if crit not in chains:
                    chains.append(crit)
            report()
            if state["crit"] is not None and state["scaled"] is not None and all(c in results for c in chains):
                break
    finally:
        for fut in flying:
            fut.cancel()
    crit = state["crit"]
    s = state["s"]
    fp = {k: v * s for k, v in lim.items()}
    uni = CombinedLimit("uniform", search.expand(fp), state["scaled"][0], crit,
                        note=f"all surfaces at {s:.4g} x their own limits", runs=2)
    used = {c: _used(memo[c], limit_g, tol, has_others) for c in chains}
    fixed = [search.result(c, results[c], len(used[c])) for c in [crit] + [
        c for c in (candidates or []) if c != crit]]

    def key(c):
        f = sum(c.freeplay_rad[groups[k][0]] / lim[k] for k in search.others)
        return (round(f, 9), -(c.acceleration_rms_g or 0.0))
    unused = sum(len(memo[c]) - len(used[c]) for c in chains)
    if progress:
        progress(total, total)
    return {"uniform": uni, "fixed-tightest": min(fixed, key=key),
            "uniform_points": [_uniform_row(p, memo[p][1.0], limit_g) for p in points],
            "runs": state["runs"], "speculative_unused": unused,
            "longest_search_runs": max(len(u) for u in used.values())}


def _used(memo: dict, limit_g: float, tol: float, has_others: bool) -> set:
    """The factors a finished search asked for (its runs, speculative ones it did not need left out)."""
    asked = set()
    gen = _fixed_search(limit_g, tol, has_others)
    f, _ = next(gen)
    try:
        while True:
            asked.add(f)
            f, _ = gen.send(memo[f][0])
    except StopIteration:
        return asked


def _uniform_row(point, first, limit_g) -> dict:
    a, status, is_lco = first
    return {"point": point, "acceleration_rms_g": a, "status": status,
            "scale": (limit_g / a) if (a and is_lco) else None}


def initial_condition_table(model: ModalModel, point: FlightPoint, disturbances: list[Disturbance],
                            freeplay_rad: dict | float | None = None, duration_s: float = 5.0,
                            element: str | None = None, **run_kw) -> list[dict]:
    """LCO metrics for several initial disturbances at one point (thesis Table 5.1)."""
    rows = []
    for d in disturbances:
        st = run_lco(model, point.speed_m_s, density_kg_m3=point.density_kg_m3, mach=point.mach,
                     freeplay_rad=freeplay_rad, disturbance=d, duration_s=duration_s, element=element, **run_kw)
        m = st.metrics
        rows.append({"disturbance": dict(d.__dict__), "status": m.status,
                     "hinge_amplitude_deg": float(np.rad2deg(m.amplitude_rad)), "frequency_hz": m.frequency_hz,
                     "acceleration_rms_g": m.acceleration_rms_g, "time_to_converge_s": m.window_start_s})
    return rows


