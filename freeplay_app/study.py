"""The study component: one freeplay LCO study as a ``param.Parameterized``.

:class:`Study` holds the inputs of a study (model, control surface, freeplay,
envelope point, element, formulation, disturbance, duration) as parameters,
validates them, and keeps four results up to date by calling the solver:

``lco``
    :class:`solver.study.LcoStudy` of the current inputs (:func:`solver.study.run_lco`).
``flutter_nominal``, ``flutter_free``
    :class:`solver.study.FlutterStudy` at nominal and at zero hinge stiffness
    (:func:`solver.study.flutter_analysis`).
``df_curve``
    :class:`solver.study.DfCurve` (:func:`solver.study.describing_function_curve`).
``sweep``
    :class:`SweepPoint` list: the time-domain LCO amplitude at a few speeds.

Each result is recomputed only when the inputs it depends on change, exactly
once per change.  With ``dispatch=None`` (a notebook, a test) the work runs
inline when a parameter is set; the served app passes ``dispatch=pn.state.execute``
and the work runs on a thread pool, newest inputs first, superseding stale
work, so the page never freezes.  This module does not import Panel.

Units: SI inside; the parameters a person sets are in degrees (angles) and
feet (altitude) and say so in their labels.
"""
from __future__ import annotations

import asyncio
import collections
import contextlib
import logging
import math
import os
import sys
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np
import param

import models as _models
from solver.study import (DfCurve, FlutterStudy, LcoStudy, describing_function_curve,
                          flutter_analysis, run_lco)
from solver.rfa_gate import RfaGateError
from solver.timedomain import DISTURBANCE_KINDS, FORMULATIONS, Disturbance

from .core import case as core_case
from .core import work
from .core import envelope as env
from .core.case import SURFACE_ALL, Case, is_aircraft, surface_groups
from .cards import result_card
from .core.jobs import (MatchedFlutterStudy, aircraft_sweep_machs, hinge_stiffness_factors, scale_df_curve,
                        sweep_speeds)
from .core.rules import bounds as rule_bounds

__all__ = ["NO_SURFACE", "ELEMENT_KINDS", "INPUT_PARAMETERS", "APP_DEFAULT", "AIRCRAFT_FREEPLAY_DEG",
           "AIRCRAFT_SIMULATION", "ModelInfo", "StudyInputs", "SweepPoint", "Study", "model_info", "clear_caches",
           "load_model"]

log = logging.getLogger(__name__)

NO_SURFACE = "(none)"               #: surface choice of a model without nonlinear elements
ELEMENT_KINDS = ("bush", "actuator")
KIND_LABELS = {"bush": "bush (hinge spring)", "actuator": "actuator (rod + back-up)"}
#: parameters that are inputs of the study (all of them are synced to the URL)
INPUT_PARAMETERS = ("model", "element_kind", "surface", "freeplay_deg", "freeplay_by_surface_deg", "speed_m_s",
                    "mach", "altitude_ft", "gap_offset_deg", "preload_nm", "hinge_moment_limit_nm", "gaf_mach",
                    "formulation", "disturbance_kind", "disturbance_mode", "disturbance_modal", "disturbance_deg",
                    "pulse_s", "duration_s", "sweep_points")
JOBS = ("lco", "flutter", "df", "sweep")
#: The app's default study (``freeplay_app/app.py`` opens with it): the elevator of the aircraft with
#: bushes at its critical envelope point.  How the point was chosen is in docs/app.md ("The default
#: study"): the envelope point of the smallest allowable elevator freeplay of ``freeplay limits
#: --model vla-bush --surfaces elevator`` (it lies where the zero-stiffness elevator flutter map
#: has its largest negative margin).
APP_DEFAULT = {"model": "vla-bush", "surface": "elevator", "freeplay_deg": 0.5, "mach": 0.7, "altitude_ft": 7500.0,
               "disturbance_deg": 1.0}
#: simulation settings of an aircraft model (a run of 3 s; a Mach sweep of 8 points)
AIRCRAFT_SIMULATION = {"duration_s": 3.0, "sweep_points": 8}
#: the simulation parameters a model switch resets (to the class defaults, then the model's own)
_SIMULATION_PARAMETERS = ("disturbance_kind", "disturbance_modal", "disturbance_deg", "pulse_s", "duration_s",
                          "sweep_points")
#: freeplay [deg] given to the elements of an aircraft model built without freeplay
AIRCRAFT_FREEPLAY_DEG = 0.5
#: how the page names each case field in messages (the widgets' labels)
_FLAGS = {"freeplay_deg": "Freeplay ±δ0 (deg)", "speed_m_s": "Airspeed V (m/s)", "mach": "Mach",
          "altitude_ft": "Altitude (ft)", "duration_s": "Simulated duration (s)", "surface": "Control surface",
          "formulation": "Formulation", "density_kg_m3": "density"}
#: print the time of every job to stderr (set FREEPLAY_APP_TIMING=1)
_TIMING_LOG = os.environ.get("FREEPLAY_APP_TIMING", "") not in ("", "0")

async def _in_background(fn: Callable, name: str):
    """Run ``fn()`` on the study lane of the one background worker (:mod:`freeplay_app.core.work`)."""
    task = work.worker("study").submit(lambda _task: fn(), name=name)
    return await asyncio.wrap_future(task.future)


# ---------------------------------------------------------------- models
@dataclass(frozen=True)
class ModelInfo:
    """What the UI needs to know about a model (read from ``models`` and ``model.meta``).

    Attributes
    ----------
    name : str
        Registry name.
    description : str
    element_names : tuple of str
    element_kind : str
        Kind of the elements of the built model (``"bush"`` or ``"actuator"``).
    kinds_available : tuple of str
        Element kinds the registry can build for this model.
    kind_note : str
        Why a kind is unavailable (empty if both are).
    concentrated : bool
        Every element is a concentrated bush (the offset-moment formulation applies).
    mode_names : tuple of str
    envelope : bool
        Mach/altitude envelope (else airspeed).
    speed_range_m_s : (float, float)
    freeplay_deg : dict
        Default freeplay of each element [deg].
    acceleration_label : str
        What the acceleration criterion measures, e.g. "plunge acceleration".
    aircraft : bool
        An aircraft model (``meta["kind"] == "aircraft"`` with an envelope): matched-point
        flutter of the selected surface, Mach sweep, flutter map.
    surface_groups : dict
        Control surface → element names (:func:`surface_groups`).
    """

    name: str
    description: str
    element_names: tuple
    element_kind: str
    kinds_available: tuple
    kind_note: str
    concentrated: bool
    mode_names: tuple
    envelope: bool
    speed_range_m_s: tuple
    freeplay_deg: dict = field(hash=False, compare=False, default_factory=dict)
    acceleration_label: str = "acceleration"
    aircraft: bool = False
    surface_groups: dict = field(hash=False, compare=False, default_factory=dict)


#: (id(registry), name) of the models already built in this process (their build_cached is instant)
_BUILT: set = set()


def load_model(name: str, kind: str | None = None, registry=None):
    """The model ``name`` (a registry name of ``registry``) with elements of ``kind``
    (:func:`freeplay_app.core.case.load`: the family's model of that kind); built once per process,
    shared between sessions and treated as immutable."""
    return core_case.load(name, kind, registry or _models)


def model_info(model, name: str | None = None) -> ModelInfo:
    """Describe a built model for the UI (see :class:`ModelInfo`)."""
    kinds_built = sorted({e.kind for e in model.elements})
    declared = model.meta.get("element_kinds")
    available = tuple(k for k in ELEMENT_KINDS if k in (declared or kinds_built))
    missing = [k for k in ELEMENT_KINDS if k not in available]
    label = name or model.name
    note = ""
    if missing:
        has = " and ".join(KIND_LABELS[k] for k in available) or "no nonlinear"
        note = f"{' and '.join(missing)}: not available, {label} has only {has} elements"
    acc = model.meta.get("acceleration_outputs") or model.meta.get("acceleration_output") or []
    acc = [acc] if isinstance(acc, str) else list(acc)
    if acc:
        labels = []
        for a in acc:
            try:
                o = model.output(a)
                labels.append(o.label or o.name)
            except KeyError:
                labels.append(a)
        acc_label = ", ".join(labels)
    else:
        acc_label = "no acceleration output"
    return ModelInfo(
        name=label, description=model.description, element_names=tuple(e.name for e in model.elements),
        element_kind=kinds_built[0] if kinds_built else "bush", kinds_available=available, kind_note=note,
        concentrated=all(e.is_concentrated for e in model.elements), mode_names=tuple(model.mode_names),
        envelope=env.has_envelope(model), speed_range_m_s=env.speed_range(model),
        freeplay_deg={e.name: float(np.rad2deg(e.freeplay_rad)) or (AIRCRAFT_FREEPLAY_DEG if is_aircraft(model) else 0.0)
                      for e in model.elements},
        acceleration_label=acc_label, aircraft=is_aircraft(model), surface_groups=surface_groups(model),
    )


# ---------------------------------------------------------------- inputs
@dataclass(frozen=True)
class StudyInputs:
    """A validated, hashable snapshot of a study's inputs (SI units).

    ``freeplay_rad`` is a tuple of (element, δ0 [rad]) for every element;
    ``element`` is the element the metrics describe.  ``mach`` is the
    tabulated GAF Mach, ``flight_mach`` the Mach of the envelope point
    (aircraft); ``aircraft`` marks matched-point studies.
    """

    model: str
    element_kind: str
    surface: str
    element: str | None
    freeplay_rad: tuple
    speed_m_s: float
    density_kg_m3: float
    mach: float | None
    altitude_ft: float | None
    formulation: str
    disturbance: Disturbance
    duration_s: float
    sweep_points: int
    flight_mach: float | None = None
    aircraft: bool = False
    gap_offset_rad: float = 0.0
    preload_nm: float = 0.0
    hinge_moment_limit_nm: float | None = None

    def key(self, job: str):
        """The part of the inputs that result ``job`` depends on."""
        if job == "lco":
            return replace(self, sweep_points=0)
        if job == "flutter":
            if self.aircraft:       # matched point, zero stiffness on the selected surface
                return (self.model, self.element_kind, self.surface, self.flight_mach, self.altitude_ft)
            return (self.model, self.element_kind, self.density_kg_m3, self.mach)
        if job == "df":
            if self.aircraft:       # matched points across the envelope's Mach range at the current altitude
                return (self.model, self.element_kind, self.element, self.altitude_ft)
            return (self.model, self.element_kind, self.element, self.density_kg_m3, self.mach)
        if job == "sweep":
            if self.aircraft:       # a Mach sweep at the current altitude
                return replace(self, speed_m_s=-1.0, mach=None, flight_mach=None)
            return replace(self, speed_m_s=-1.0, altitude_ft=None)
        raise KeyError(job)

    @property
    def element_freeplay_rad(self) -> float:
        return dict(self.freeplay_rad).get(self.element, 0.0)

    @property
    def has_element(self) -> bool:
        """False for a model without nonlinear elements (only the flutter analysis applies)."""
        return self.element is not None


@dataclass(frozen=True)
class SweepPoint:
    """One time-domain run of the speed sweep (the summary the DF plot needs).

    Attributes
    ----------
    speed_m_s : float
    status : str  ("decays", "lco-periodic", "lco-nonperiodic", "diverges")
    amplitude_rad : float  max |δ| over the converged window [rad]
    frequency_hz : float
    acceleration_rms_g : float or None
    """

    speed_m_s: float
    status: str
    amplitude_rad: float
    frequency_hz: float
    acceleration_rms_g: float | None

    @property
    def is_lco(self) -> bool:
        return self.status.startswith("lco")


# ---------------------------------------------------------------- jobs (pure, thread-safe)
def _lco_job(model, inp: StudyInputs) -> LcoStudy:
    model = core_case.with_freeplay_law(model, dict(inp.freeplay_rad), inp.gap_offset_rad, inp.preload_nm)
    return run_lco(model, inp.speed_m_s, density_kg_m3=inp.density_kg_m3, mach=inp.mach,
                   freeplay_rad=dict(inp.freeplay_rad), disturbance=inp.disturbance, duration_s=inp.duration_s,
                   formulation=inp.formulation, element=inp.element, **core_case.rfa_kwargs())


_FLUTTER_CACHE: dict = {}
_DF_CACHE: dict = {}
_SWEEP_CACHE: dict = {}
#: the last few runs of the page (the server's warm-up run serves the first session; going back to a value is free)
_RUN_CACHE: dict = {}
_GRID_CACHE: dict = {}
_CACHE_LOCK = threading.Lock()
_CACHE_MAX = {"flutter": 32, "df": 32, "sweep": 4000, "run": 4, "grid": 64}


#: (cache, key) → Event of the computations in progress: a second caller waits for the first one's
#: result instead of computing it again (the server's warm-up and the first session start together)
_INFLIGHT: dict = {}


def _cached(cache: dict, limit: int, key, model, fn):
    slot = (id(cache), key)
    while True:
        with _CACHE_LOCK:
            hit = cache.get(key)
            if hit is not None and hit[0] is model:
                return hit[1]
            busy = _INFLIGHT.get(slot)
            if busy is None:
                busy = _INFLIGHT[slot] = threading.Event()
                break
        busy.wait()          # then look again (if that computation failed, this caller computes)
    try:
        value = fn()
        with _CACHE_LOCK:
            if len(cache) >= limit:
                cache.clear()
            cache[key] = (model, value)
    finally:
        with _CACHE_LOCK:
            _INFLIGHT.pop(slot, None)
        busy.set()
    return value


def clear_caches() -> None:
    """Forget the process-wide result caches (runs, flutter, describing function, sweep, sweep grids)."""
    with _CACHE_LOCK:
        for c in (_RUN_CACHE, _FLUTTER_CACHE, _DF_CACHE, _SWEEP_CACHE, _GRID_CACHE):
            c.clear()


def _run_job(model, inp: StudyInputs) -> LcoStudy:
    """The page's time-domain run (:func:`_lco_job`), kept for the last few inputs of the process."""
    return _cached(_RUN_CACHE, _CACHE_MAX["run"], (id(model), inp.key("lco")), model, lambda: _lco_job(model, inp))


def _flutter_job(model, inp: StudyInputs) -> tuple[FlutterStudy, FlutterStudy]:
    def fn():
        nominal = flutter_analysis(model, density_kg_m3=inp.density_kg_m3, mach=inp.mach)
        free = flutter_analysis(model, density_kg_m3=inp.density_kg_m3, mach=inp.mach, hinge_stiffness_factor=0.0)
        return nominal, free
    return _cached(_FLUTTER_CACHE, _CACHE_MAX["flutter"], (id(model),) + inp.key("flutter"), model, fn)


def _aircraft_flutter_job(model, inp: StudyInputs) -> tuple[FlutterStudy, FlutterStudy]:
    """Matched-point p-k at nominal stiffness and with the selected surface free (zero stiffness)."""
    def fn():
        from solver.flutter import matched_flutter
        alt_m = float(inp.altitude_ft) * env.FT_TO_M
        out = []
        for surface, factors in ((None, 1.0), (inp.surface, hinge_stiffness_factors(model, inp.surface, 0.0))):
            mf = matched_flutter(model, float(inp.flight_mach), alt_m, factors)
            out.append(MatchedFlutterStudy(pk=mf.pk, statespace=[], stiffness_ratios=np.array(list(mf.factors.values())),
                                           density_kg_m3=mf.density_kg_m3, mach=mf.gaf_mach, matched=mf,
                                           surface=surface))
        return tuple(out)
    return _cached(_FLUTTER_CACHE, _CACHE_MAX["flutter"], (id(model),) + inp.key("flutter"), model, fn)


#: matched points of the aircraft's describing-function curve (one eigendecomposition each)
AIRCRAFT_DF_POINTS = 20


def _df_job(model, inp: StudyInputs, points=None) -> DfCurve:
    """Reference describing-function curve at δ0 = 1 rad (scaled with :func:`scale_df_curve`);
    ``points``: the aircraft's matched points (speed, density, GAF Mach)."""
    def fn():
        if points is not None:
            return describing_function_curve(model, freeplay_rad=1.0, element=inp.element, points=points)
        return describing_function_curve(model, density_kg_m3=inp.density_kg_m3, freeplay_rad=1.0,
                                         element=inp.element, mach=inp.mach)
    return _cached(_DF_CACHE, _CACHE_MAX["df"], (id(model),) + inp.key("df"), model, fn)


def _sweep_job(model, inp: StudyInputs, speed_m_s: float, gaf_mach: float | None = None) -> SweepPoint:
    """One sweep run at ``speed_m_s`` (aircraft: a matched point, with its GAF Mach ``gaf_mach``)."""
    def fn():
        point = replace(inp, speed_m_s=float(speed_m_s))
        if gaf_mach is not None:
            point = replace(point, mach=float(gaf_mach))
        s = _lco_job(model, point)
        m = s.metrics
        return SweepPoint(float(speed_m_s), m.status, float(m.amplitude_rad), float(m.frequency_hz),
                          m.acceleration_rms_g)
    return _cached(_SWEEP_CACHE, _CACHE_MAX["sweep"], (id(model), inp.key("sweep"), float(speed_m_s), gaf_mach),
                   model, fn)


def _capture(fn: Callable) -> Callable:
    def run():
        try:
            return True, fn()
        except Exception as exc:  # reported in the page as a message, never as a traceback
            return False, exc
    return run


def _message(job: str, exc: BaseException) -> str:
    what = {"lco": "time-domain run", "flutter": "flutter analysis", "df": "describing function",
            "sweep": "speed sweep"}.get(job, job)
    if isinstance(exc, (ValueError, KeyError)):
        text = exc.args[0] if exc.args else str(exc)
        return f"{what}: {text}"
    log.exception("%s failed", what, exc_info=exc)
    return f"{what} failed ({type(exc).__name__}: {exc})"


# ---------------------------------------------------------------- the component
class Study(param.Parameterized):
    """A freeplay LCO study whose results follow its parameters.

    Parameters
    ----------
    registry : module-like, optional
        Provides ``MODELS``, ``DEFAULT_MODEL``, ``build_cached(name)`` and
        ``build(name, element_kind=...)``; default the :mod:`models` package.
    dispatch : callable, optional
        ``dispatch(function)`` schedules a coroutine function (background
        work) or a plain function (an update of the inputs) on the event loop;
        the app passes ``pn.state.execute``.  ``None``: compute inline.
    defer : bool
        With ``dispatch``: compute the fast results (run, flutter, describing
        function) inline now and leave the sweep for :meth:`resume`.
    atmosphere : callable, optional
        ``atmosphere(altitude_m) -> (rho, a)`` for envelope models.
    batch : callable, optional
        ``batch()`` returns a context manager around the publication of new
        results (the app passes ``pn.io.hold``, so that the page receives
        one batch of changes per result).
    **params
        Initial parameter values.

    Examples
    --------
    >>> s = Study()
    >>> s.speed_m_s = 10.3
    >>> s.lco.metrics.status
    'lco-nonperiodic'
    """

    # ---- inputs
    model = param.Selector(default=_models.DEFAULT_MODEL, objects=list(_models.MODELS), label="Model")
    element_kind = param.Selector(default="bush", objects=list(ELEMENT_KINDS), label="Nonlinear element",
                                  doc="Bush: concentrated hinge spring; actuator: rod in series with back-up structure.")
    surface = param.Selector(default="flap", objects=["flap"], label="Control surface",
                             doc="The surface with freeplay (the others stay linear); 'all': every surface.")
    # the widget takes 0 to 30 deg; the rule (>= 1e-6 deg) answers a 0 with its message, not the widget
    freeplay_deg = param.Number(2.12, bounds=(0.0, rule_bounds("freeplay_deg")[1]), softbounds=(0.0, 10.0), step=0.01,
                                label="Freeplay ±δ0 (deg)",
                                doc="Half gap of the selected surface's freeplay [deg].")
    gap_offset_deg = param.Number(0.0, bounds=rule_bounds("gap_offset_deg"), softbounds=(-5.0, 5.0), step=0.01,
                                  label="Gap offset (deg)",
                                  doc="Centre of the free band [deg] (asymmetric freeplay); |offset| <= freeplay.")
    preload_nm = param.Number(0.0, bounds=rule_bounds("preload_nm"), softbounds=(-50.0, 50.0), step=0.1,
                              label="Preload hinge moment (N m)",
                              doc="Constant hinge moment on the surface with freeplay [N m].")
    hinge_moment_limit_nm = param.Number(None, allow_None=True, bounds=(0.0, rule_bounds("hinge_moment_limit_nm")[1]),
                                         step=1.0, label="Limit hinge moment (N m)",
                                         doc="Optional: the allowable freeplay by the 10 % limit-hinge-moment "
                                             "criterion is shown beside the 0.12 g one.")
    freeplay_by_surface_deg = param.Dict(default={}, label="Freeplay per surface (deg)",
                                         doc="Half gap of each surface [deg], used when the surface is 'all'.")
    speed_m_s = param.Number(17.447, bounds=(0.0, 30.0), step=0.01, label="Airspeed V (m/s)")
    mach = param.Number(0.0, bounds=(0.0, 5.0), step=0.01, label="Mach",
                        doc="Flight Mach number (models with a Mach/altitude envelope only).")
    altitude_ft = param.Number(0.0, bounds=(-2000.0, 80000.0), step=100.0, label="Altitude (ft)",
                               doc="Pressure altitude [ft] (models with a Mach/altitude envelope only).")
    gaf_mach = param.Selector(default=0.0, objects=[0.0], label="GAF Mach (table)",
                              doc="Mach number of the aerodynamic table (airspeed models tabulated at several).")
    formulation = param.Selector(default="equivalent-stiffness", objects=list(FORMULATIONS), label="Formulation")
    disturbance_kind = param.Selector(default="modal", objects=list(DISTURBANCE_KINDS), label="Initial disturbance",
                                      doc="modal: initial modal displacement; hinge: initial hinge rotation; "
                                          "pulse: one sine cycle of hinge moment.")
    disturbance_mode = param.Selector(default="plunge", objects=["plunge", "pitch", "flap"], label="Disturbed mode")
    disturbance_modal = param.Number(0.01, bounds=rule_bounds("disturbance_m"), step=0.001,
                                     label="Modal displacement (modal unit; airfoil plunge: m)")
    disturbance_deg = param.Number(5.0, bounds=rule_bounds("disturbance_deg"), step=0.1,
                                   label="Hinge rotation / pulse (deg)")
    pulse_s = param.Number(0.1, bounds=rule_bounds("pulse_s"), step=0.01, label="Pulse length (s)")
    duration_s = param.Number(5.0, bounds=rule_bounds("duration_s"), softbounds=(0.5, 30.0), step=0.5,
                              label="Simulated duration (s)")
    sweep_points = param.Integer(15, bounds=tuple(int(b) for b in rule_bounds("sweep_points")),
                                 label="Sweep speeds (time domain)")
    run_sweep = param.Boolean(True, label="Run the time-domain speed sweep")

    # ---- results (set by the study)
    info = param.ClassSelector(class_=ModelInfo, default=None, precedence=-1)
    lco = param.ClassSelector(class_=LcoStudy, default=None, precedence=-1)
    flutter_nominal = param.ClassSelector(class_=FlutterStudy, default=None, precedence=-1)
    flutter_free = param.ClassSelector(class_=FlutterStudy, default=None, precedence=-1)
    df_curve = param.ClassSelector(class_=DfCurve, default=None, precedence=-1)
    sweep = param.List(default=[], precedence=-1)
    sweep_done = param.Integer(0, precedence=-1)
    sweep_total = param.Integer(0, precedence=-1)
    error = param.String("", precedence=-1, doc="Why the last change could not be computed (empty if fine).")
    note = param.String("", precedence=-1, doc="What does not apply to this model (e.g. no nonlinear element).")
    busy = param.List(default=[], precedence=-1, doc="Jobs running for longer than loading_delay_s.")
    debounce_s = param.Number(0.0, bounds=(0, 2), precedence=-1)
    loading_delay_s = param.Number(0.15, bounds=(0, 5), precedence=-1)
    sweep_publish_s = param.Number(0.3, bounds=(0, 10), precedence=-1,
                                   doc="Publish new sweep points at most this often [s] (progress: every point).")

    def __init__(self, registry=None, dispatch: Callable | None = None, defer: bool = False,
                 atmosphere: Callable | None = None, batch: Callable | None = None, **params):
        self._registry = registry or _models
        reg_models = list(self._registry.MODELS)
        model_name = params.pop("model", getattr(self._registry, "DEFAULT_MODEL", reg_models[0]))
        super().__init__()
        self.param.model.objects = reg_models
        self.param.model.default = model_name
        self._dispatch = dispatch
        self._atmosphere = atmosphere
        self._batch = batch or contextlib.nullcontext
        self._adapting = False
        self._sync_build = False
        self._worker_active = False
        self._wake = None                # (loop, asyncio.Event) while the worker waits on a sweep run
        self._deferred = bool(dispatch is not None and defer)
        self._target: StudyInputs | None = None
        self._done: dict = {j: None for j in JOBS}
        self._df_ref: DfCurve | None = None
        self._sweep_key = None
        self._sweep_speeds: np.ndarray = np.zeros(0)
        self._sweep_gaf_machs: list = []
        self._sweep_points: list = []
        self._sweep_published = 0.0
        self._busy: set = set()
        self._closed = False
        #: number of (re)computations of each result (for tests and benchmarks)
        self.recomputations = {j: 0 for j in JOBS}
        #: (job, compute [s], publish [s]) of the last jobs
        self.timings: collections.deque = collections.deque(maxlen=200)
        self._adapting = True
        try:
            self.model = model_name
            self._adapt_to_model(kind=params.pop("element_kind", None))
            if "surface" in params:
                self.surface = params.pop("surface")
                self._adapt_surface()
            self.param.update(**params)
            if "freeplay_deg" in params and self.surface in self.freeplay_by_surface_deg:
                self.freeplay_by_surface_deg = {**self.freeplay_by_surface_deg, self.surface: float(self.freeplay_deg)}
        finally:
            self._adapting = False
        self.param.watch(self._inputs_changed, list(INPUT_PARAMETERS) + ["run_sweep"])
        self.refresh()

    # ------------------------------------------------------------ model-dependent parameters
    @property
    def model_object(self):
        """The built :class:`solver.model.ModalModel` of the current model and element kind."""
        return load_model(self.model, self.element_kind, self._registry)

    def _kind_siblings(self) -> dict:
        """{kind: registry name} of the model's family (the registry answers; ``{}`` without siblings)."""
        sib = core_case.family_members(self.model, self._registry)
        return sib if len(sib) > 1 else {}

    def _adapt_to_model(self, kind: str | None = None, reset: bool = True) -> None:
        """Fit every model-dependent parameter (choices, bounds, defaults) to the model."""
        base = self._registry.build_cached(self.model)
        _BUILT.add((id(self._registry), self.model))
        info0 = model_info(base, self.model)
        siblings = self._kind_siblings()
        if siblings:
            info0 = replace(info0, kinds_available=tuple(siblings), kind_note="")
            kind = info0.element_kind
        if kind not in info0.kinds_available:
            kind = info0.element_kind
        model = load_model(self.model, kind, self._registry)
        info = model_info(model, self.model)
        info = replace(info, kinds_available=info0.kinds_available, kind_note=info0.kind_note)
        was = self._adapting
        self._adapting = True
        try:
            self.param.element_kind.constant = False
            self.element_kind = kind
            self.param.element_kind.constant = len(info.kinds_available) < 2
            surfaces = (list(info.surface_groups) + ([SURFACE_ALL] if len(info.element_names) > 1 else [])
                        or [NO_SURFACE])
            self.param.surface.constant = False
            self.param.surface.objects = surfaces
            if self.surface not in surfaces or reset:
                # aircraft: the elevator (the thesis's most critical surface) first
                first = "elevator" if (info.aircraft and "elevator" in surfaces) else surfaces[0]
                self.surface = first
            self.param.surface.constant = len(surfaces) < 2
            if reset:
                self.freeplay_by_surface_deg = dict(info.freeplay_deg)
            self.param.disturbance_mode.objects = list(info.mode_names)
            if self.disturbance_mode not in info.mode_names:
                self.disturbance_mode = info.mode_names[0]
            dd = model.meta.get("default_disturbance")
            if reset:
                # a new model starts from the simulation defaults, then its own (below)
                self.param.update(**{p: self.param[p].default for p in _SIMULATION_PARAMETERS})
                if info.aircraft:
                    self.param.update(**AIRCRAFT_SIMULATION)
            if reset and not dd and info.aircraft:
                # the aircraft: a hinge rotation of the studied surface of 2 x its freeplay (as the CLI)
                d0 = info.freeplay_deg.get(info.element_names[0], AIRCRAFT_FREEPLAY_DEG) if info.element_names else 0.5
                dd = {"kind": "hinge", "deg": 2.0 * d0}
            if reset and dd:
                # the model's own default disturbance (e.g. AGARD: the thesis's 4° initial root rotation)
                if dd.get("kind") in ("hinge", "pulse"):
                    self.param.update(disturbance_kind=dd["kind"], disturbance_deg=float(dd["deg"]))
                elif dd.get("kind") == "modal" and dd.get("mode") in info.mode_names:
                    self.param.update(disturbance_kind="modal", disturbance_mode=dd["mode"],
                                      disturbance_modal=float(dd["amplitude"]))
            self.param.formulation.constant = False
            if not info.concentrated:
                self.formulation = "equivalent-stiffness"
            self.param.formulation.constant = not info.concentrated
            if info.envelope:
                (m_lo, m_hi), (a_lo, a_hi) = env.envelope_ranges(model)
                if reset or not (m_lo <= self.mach <= m_hi and a_lo <= self.altitude_ft <= a_hi):
                    self.param.mach.bounds = (min(m_lo, self.mach), max(m_hi, self.mach))
                    self.param.altitude_ft.bounds = (min(a_lo, self.altitude_ft), max(a_hi, self.altitude_ft))
                    self.param.update(**env.default_point(model))
                self.param.mach.bounds = (m_lo, m_hi)
                self.param.altitude_ft.bounds = (a_lo, a_hi)
            else:
                machs = env.gaf_machs(model)
                self.param.gaf_mach.constant = False
                self.param.gaf_mach.objects = machs
                if reset or self.gaf_mach not in machs:
                    self.gaf_mach = env.default_gaf_mach(model)
                self.param.gaf_mach.constant = len(machs) < 2
                lo, hi = info.speed_range_m_s
                self.param.speed_m_s.bounds = (min(lo, self.speed_m_s), max(hi, self.speed_m_s))
                self.param.speed_m_s.step = 10 ** math.floor(math.log10(max(hi - lo, 1e-9))) / 100
                if reset or not lo <= self.speed_m_s <= hi:
                    self.speed_m_s = env.default_point(model)["speed_m_s"]
                self.param.speed_m_s.bounds = (lo, hi)
            if reset:
                # results of another model are not shown as if they were this one's
                self._clear_results()
            self.info = info
            self._adapt_surface()
        finally:
            self._adapting = was

    def _clear_results(self) -> None:
        self._done = {j: None for j in JOBS}
        self._df_ref = None
        self._sweep_key = None
        self._sweep_points = []
        self.param.update(lco=None, flutter_nominal=None, flutter_free=None, df_curve=None, sweep=[],
                          sweep_done=0, sweep_total=0)

    def _adapt_surface(self) -> None:
        """Show the selected surface's freeplay in ``freeplay_deg``."""
        if self.surface in self.freeplay_by_surface_deg:
            was = self._adapting
            self._adapting = True
            try:
                self.freeplay_deg = float(np.clip(self.freeplay_by_surface_deg[self.surface],
                                                  *self.param.freeplay_deg.bounds))
            finally:
                self._adapting = was

    def _inputs_changed(self, *events) -> None:
        if self._adapting or self._closed:
            return
        names = {e.name for e in events}
        old = {e.name: e.old for e in events}
        if "model" in names:
            others = {e.name: e.new for e in events if e.name != "model"}
            if not others:
                self._switch_model(old["model"], kind=None, reset=True)
                return
            # a batch (e.g. from the URL): the new model's defaults first, then the other values
            self._sync_build = True
            try:
                self._switch_model(old["model"], kind=None, reset=True)
            finally:
                self._sync_build = False
            if self.model != old["model"]:
                self.apply(**others)
            return
        if "element_kind" in names:
            sibling = self._kind_siblings().get(self.element_kind)
            if sibling is not None and sibling != self.model:
                # the kind is another registry model (e.g. vla-bush / vla-actuator): switch to it
                previous = self.model
                self._adapting = True
                try:
                    self.model = sibling
                finally:
                    self._adapting = False
                self._switch_model(previous, kind=self.element_kind, reset=False)
                return
        try:
            if "element_kind" in names:
                self._adapt_to_model(kind=self.element_kind, reset=False)
            elif "surface" in names:
                self._adapt_surface()
            if "freeplay_deg" in names and self.surface in self.freeplay_by_surface_deg:
                d = dict(self.freeplay_by_surface_deg)
                d[self.surface] = float(self.freeplay_deg)
                self._adapting = True
                try:
                    self.freeplay_by_surface_deg = d
                finally:
                    self._adapting = False
        except (ValueError, KeyError) as exc:
            self.error = _message("model", exc)
            return
        self.refresh()

    def _switch_model(self, previous: str, kind: str | None, reset: bool) -> None:
        """Adapt to a newly selected model; a model not built yet is built in the background first."""
        name = self.model
        if self._dispatch is not None and not self._sync_build and (id(self._registry), name) not in _BUILT:
            async def build():
                loop = asyncio.get_running_loop()
                timer = loop.call_later(self.loading_delay_s, self._set_busy, "model", True)
                try:
                    ok, _ = await _in_background(_capture(lambda: self._registry.build_cached(name)), f"build {name}")
                finally:
                    timer.cancel()
                    self._set_busy("model", False)
                if self.model != name or self._closed:    # another model was picked meanwhile, or closed
                    return
                if ok:
                    _BUILT.add((id(self._registry), name))
                # adapt in an ordinary (document-locked) callback: the widgets' new ranges and values
                # must reach the page in order, not combined (a number box clamps to a stale range)
                self._dispatch(lambda: self._model_changed(previous, kind, reset))
            self._dispatch(build)
            return
        self._model_changed(previous, kind, reset)

    def _model_changed(self, previous: str, kind: str | None, reset: bool) -> None:
        if self._closed:             # the session ended while the model was being built
            return
        try:
            self._adapt_to_model(kind=kind, reset=reset)
        except Exception as exc:   # a model that cannot be built: back to the previous one
            failed = self.model
            log.exception("building model %r failed", failed)
            self._adapting = True
            try:
                self.model = previous
                self._adapt_to_model(kind=self.element_kind, reset=False)
            finally:
                self._adapting = False
            self.error = f"model {failed} could not be built ({type(exc).__name__}: {exc}) — showing {previous}"
            return
        self.refresh()

    def apply(self, **values) -> bool:
        """Set inputs from untrusted values (e.g. a URL), reporting bad ones in :attr:`error`.

        ``model`` and ``element_kind`` are applied first; every value that
        cannot be applied is named in the message and the last good result
        stays.  Returns True if every value was applied and the study is valid.
        """
        problems = []
        order = sorted(values, key=lambda k: (k not in ("model", "element_kind", "surface"), k))
        self._sync_build = True      # the values after the model need the new model's ranges
        try:
            self._apply_values(order, values, problems)
        finally:
            self._sync_build = False
        if problems:
            self.error = "; ".join(problems) + " — showing the last good result"
            return False
        return not self.error

    def _apply_values(self, order, values, problems) -> None:
        for name in order:
            if name not in INPUT_PARAMETERS and name != "run_sweep":
                problems.append(f"unknown setting {name!r}")
                continue
            v = values[name]
            p = self.param[name]
            if getattr(p, "allow_None", False) and (v is None or (isinstance(v, str) and v.strip().lower() in
                                                                  ("", "null", "none"))):
                setattr(self, name, None)         # an optional setting left empty (e.g. the URL's 'null')
                continue
            if isinstance(p, param.Number) and isinstance(v, str):
                try:
                    v = float(v)
                except ValueError:
                    problems.append(f"{p.label} must be a number, got {v!r}")
                    continue
            if isinstance(p, param.Number) and v is not None and not (isinstance(v, (int, float)) and math.isfinite(v)):
                problems.append(f"{p.label} must be a finite number, got {v}")
                continue
            try:
                setattr(self, name, v)
            except (ValueError, TypeError) as exc:
                lo, hi = getattr(p, "bounds", None) or (None, None)
                rng = f" (allowed {lo:g} to {hi:g})" if isinstance(p, param.Number) and lo is not None else ""
                problems.append(f"{p.label}: {v!r} rejected{rng}" if rng else f"{p.label}: {exc}")

    # ------------------------------------------------------------ inputs → StudyInputs
    def case(self) -> Case:
        """The parameters as a :class:`freeplay_app.core.Case` (interface units, not yet checked)."""
        info = self.info
        names = list(info.element_names)
        if not names:
            surface, fp = None, None
        elif self.surface == SURFACE_ALL:
            surface = SURFACE_ALL
            fp = {n: self.freeplay_by_surface_deg.get(n, info.freeplay_deg.get(n, 0.0)) for n in names}
            fp = {n: v for n, v in fp.items() if v != 0}        # the elements left out have no freeplay
        else:
            surface, fp = self.surface, self.freeplay_deg
        kind = self.disturbance_kind
        if not names or kind == "modal":
            dist = dict(disturbance="modal", disturbance_amplitude=self.disturbance_modal,
                        disturbance_mode=self.disturbance_mode)
        else:
            dist = dict(disturbance=kind, disturbance_amplitude=self.disturbance_deg)
        where = (dict(mach=self.mach, altitude_ft=self.altitude_ft) if info.envelope
                 else dict(speed_m_s=self.speed_m_s, mach=self.gaf_mach))
        return Case(model=self.model, surface=surface, freeplay_deg=fp, formulation=self.formulation,
                    duration_s=self.duration_s, pulse_s=self.pulse_s, gap_offset_deg=self.gap_offset_deg,
                    preload_nm=self.preload_nm, hinge_moment_limit_nm=self.hinge_moment_limit_nm or None,
                    **where, **dist)

    def inputs(self) -> StudyInputs:
        """Validate the parameters (the study layer's rules) and return them as :class:`StudyInputs` (SI).

        Raises
        ------
        ValueError
            Naming the parameter, its unit and the allowed range.
        """
        info = self.info
        rc = core_case.resolve(self.case(), flags=_FLAGS, need_element=False, registry=self._registry,
                               atmosphere=self._atmosphere)
        return StudyInputs(
            model=self.model, element_kind=self.element_kind, surface=self.surface, element=rc.element,
            freeplay_rad=tuple(rc.freeplay_rad.items()),
            speed_m_s=rc.speed_m_s, density_kg_m3=rc.density_kg_m3, mach=rc.gaf_mach,
            altitude_ft=rc.point.get("altitude_ft"), formulation=self.formulation,
            disturbance=rc.disturbance if rc.disturbance is not None else Disturbance(
                "modal", float(self.disturbance_modal), mode=self.disturbance_mode),
            duration_s=float(self.duration_s), sweep_points=int(self.sweep_points),
            flight_mach=float(self.mach) if info.envelope else None, aircraft=bool(info.aircraft),
            gap_offset_rad=math.radians(self.gap_offset_deg), preload_nm=float(self.preload_nm),
            hinge_moment_limit_nm=self.hinge_moment_limit_nm or None,
        )

    # ------------------------------------------------------------ scheduling
    def refresh(self) -> None:
        """Validate the inputs and bring every result up to date (inline or in the background)."""
        if self._closed:
            return
        try:
            self._target = self.inputs()
        except (ValueError, KeyError) as exc:
            self.error = (exc.args[0] if exc.args else str(exc)) + " — showing the last good result"
            return
        with self._batch():
            self.error = ""
            self.note = ("" if self._target.has_element else
                         f"{self.model} has no nonlinear element: only the flutter analysis applies")
            self._sync_sweep_state()
            self._publish_df()
        wake = self._wake
        if wake is not None:             # the worker may be waiting on a sweep run these inputs made stale
            wake[0].call_soon_threadsafe(wake[1].set)
        if self._dispatch is None:
            self._run_inline()
        elif self._deferred:
            # the aircraft's matched-point flutter (~2 s) waits for the page like the sweep
            self._run_inline(jobs=("lco",) if self._target.aircraft else ("lco", "flutter", "df"))
        else:
            self._kick()

    def resume(self) -> None:
        """Start the background work left by ``defer=True`` (the app calls it on page load)."""
        if self._closed:
            return
        self._deferred = False
        if self._target is not None:
            self._kick()

    def _kick(self) -> None:
        if not self._worker_active and self._next_step() is not None:
            self._dispatch(self._worker)

    def _next_step(self, jobs=JOBS):
        """(job, key, callable) of the most urgent out-of-date result, or None."""
        inp = self._target
        if inp is None:
            return None
        try:
            model = self.model_object
        except (ValueError, KeyError):
            return None
        for job in ("lco", "flutter", "df"):
            if job != "flutter" and not inp.has_element:
                continue
            if job in jobs and self._done[job] != inp.key(job):
                if job == "df" and inp.aircraft:
                    # the aircraft: one eigendecomposition per matched point (solver.describing_function)
                    pts = self._df_points(model, inp)
                    return job, inp.key(job), (lambda: _df_job(model, inp, pts))
                fn = {"lco": _run_job, "flutter": _aircraft_flutter_job if inp.aircraft else _flutter_job,
                      "df": _df_job}[job]
                return job, inp.key(job), (lambda fn=fn: fn(model, inp))
        if "sweep" not in jobs or not self.run_sweep:
            return None
        skey = inp.key("sweep")
        if self._sweep_key != skey:
            return None
        i = len(self._sweep_points)
        if i >= len(self._sweep_speeds):
            return None
        v = float(self._sweep_speeds[i])
        gm = self._sweep_gaf_machs[i] if self._sweep_gaf_machs else None
        return "sweep", (skey, i), (lambda: _sweep_job(model, inp, v, gm))

    def _df_points(self, model, inp: StudyInputs) -> list:
        """(speed, density, GAF Mach) of the aircraft's DF curve: matched points across Mach at the altitude."""
        return self._matched_grid(model, inp.altitude_ft, AIRCRAFT_DF_POINTS, with_density=True)

    def _matched_grid(self, model, altitude_ft: float, n: int, with_density: bool = False):
        """Matched points across the envelope's Mach range at ``altitude_ft``: (speeds [m/s], GAF Machs), or
        [(speed, density [kg/m³], GAF Mach)] with ``with_density``; cached per model, altitude and ``n``
        (a freeplay change starts a new sweep on the same grid)."""
        key = (id(model), id(self._atmosphere), float(altitude_ft), int(n))
        def fn():
            fcs = [env.flight_condition(model, mach=m, altitude_ft=altitude_ft, atmosphere=self._atmosphere)
                   for m in aircraft_sweep_machs(model, altitude_ft, n)]
            return tuple((fc.speed_m_s, fc.density_kg_m3, fc.mach) for fc in fcs)
        pts = _cached(_GRID_CACHE, _CACHE_MAX["grid"], key, model, fn)
        if with_density:
            return [tuple(p) for p in pts]
        return [p[0] for p in pts], [p[2] for p in pts]

    def _sync_sweep_state(self) -> None:
        """Start a new sweep (empty, progress 0) when the inputs it depends on changed."""
        inp = self._target
        if inp is None or not self.run_sweep or not inp.has_element:
            return
        skey = inp.key("sweep")
        if self._sweep_key != skey:
            self._sweep_key = skey
            self._sweep_gaf_machs = []
            if inp.aircraft:
                # the aircraft: matched points across the envelope's Mach range at the current altitude
                speeds, machs = self._matched_grid(self.model_object, inp.altitude_ft, inp.sweep_points)
                self._sweep_speeds = np.array(speeds)
                self._sweep_gaf_machs = list(machs)
            else:
                self._sweep_speeds = sweep_speeds(self.info.speed_range_m_s, inp.sweep_points)
            self._sweep_points = []
            self._sweep_published = time.monotonic()
            self.recomputations["sweep"] += 1
            self.param.update(sweep=[], sweep_done=0, sweep_total=len(self._sweep_speeds))

    def _current_key(self, job: str, key) -> bool:
        if self._target is None or self._closed:
            return False
        if job == "sweep":
            return key[0] == self._target.key("sweep") == self._sweep_key and key[1] == len(self._sweep_points)
        return key == self._target.key(job)

    def _finish(self, job: str, key, ok: bool, value) -> None:
        """Apply a job's result if its inputs are still current (else drop it: superseded)."""
        if not self._current_key(job, key):
            return
        try:
            with self._batch():
                self._apply(job, key, ok, value)
        except Exception as exc:   # a failing view must not stop the study; the page shows a message
            log.exception("publishing the %s result failed", job)
            if job == "sweep":
                if len(self._sweep_points) == key[1]:
                    self._sweep_points.append(SweepPoint(float(self._sweep_speeds[key[1]]), "error", float("nan"),
                                                         float("nan"), None))
            else:
                self._done[job] = key
            self.error = f"could not show the {job} result ({type(exc).__name__}: {exc})"

    def _apply(self, job: str, key, ok: bool, value) -> None:
        if job == "sweep":
            if not ok:
                value = SweepPoint(float(self._sweep_speeds[key[1]]), "error", float("nan"), float("nan"), None)
            self._sweep_points.append(value)
            n = len(self._sweep_points)
            now = time.monotonic()
            if n == len(self._sweep_speeds) or now - self._sweep_published >= self.sweep_publish_s:
                self._sweep_published = now
                self.param.update(sweep=list(self._sweep_points), sweep_done=n)
            else:
                self.sweep_done = n
            return
        self._done[job] = key
        self.recomputations[job] += 1
        if not ok:
            if job == "lco" and isinstance(value, RfaGateError):
                # the time domain would integrate an RFA that fails its check against p-k here: no result is
                # shown as sound (not even the last one, at other inputs); the message says why
                self.lco = None
                self.error = _message(job, value)
                return
            self.error = _message(job, value) + " — showing the last good result"
            return
        if job == "lco":
            self.lco = value
        elif job == "flutter":
            self.param.update(flutter_nominal=value[0], flutter_free=value[1])
        elif job == "df":
            self._df_ref = value
            self._publish_df(force=True)

    def _publish_df(self, force: bool = False) -> None:
        """Publish the describing-function curve scaled to the current freeplay."""
        ref, inp = self._df_ref, self._target
        if ref is None or inp is None or ref.element != inp.element:
            return
        if self._done["df"] != inp.key("df"):
            return
        d0 = inp.element_freeplay_rad
        cur = self.df_curve
        if force or cur is None or cur.freeplay_rad != d0 or cur.element != ref.element:
            self.df_curve = scale_df_curve(ref, d0)

    def _run_inline(self, jobs=JOBS) -> None:
        while (step := self._next_step(jobs)) is not None:
            job, key, fn = step
            t0 = time.perf_counter()
            ok, value = _capture(fn)()
            t1 = time.perf_counter()
            self._finish(job, key, ok, value)
            self._record(job, t1 - t0, time.perf_counter() - t1)

    def _record(self, job: str, compute_s: float, publish_s: float) -> None:
        """Keep the last timings (``self.timings``: (job, compute [s], publish [s]))."""
        self.timings.append((job, compute_s, publish_s))
        if _TIMING_LOG:
            print(f"freeplay_app timing: {job} computed in {compute_s:.3f} s, published in {publish_s:.3f} s",
                  file=sys.stderr, flush=True)

    def _set_busy(self, job: str, on: bool) -> None:
        if self._closed:
            return
        if on:
            self._busy.add(job)
        else:
            self._busy.discard(job)
        if sorted(self._busy) != self.busy:
            self.busy = sorted(self._busy)

    async def _worker(self) -> None:
        """Background loop: run the most urgent out-of-date job until none is left."""
        if self._worker_active:
            return
        self._worker_active = True
        loop = asyncio.get_running_loop()
        try:
            if self.debounce_s:
                await asyncio.sleep(self.debounce_s)
            while not self._deferred and (step := self._next_step()) is not None:
                job, key, fn = step
                timer = loop.call_later(self.loading_delay_s, self._set_busy, job, True)
                t0 = time.perf_counter()
                try:
                    run = asyncio.ensure_future(_in_background(_capture(fn), job))
                    if job == "sweep" and not await self._until_done_or_stale(loop, run, key):
                        continue         # left to finish into the cache: the new inputs' job starts now
                    ok, value = await run
                finally:
                    timer.cancel()
                    self._set_busy(job, False)
                t1 = time.perf_counter()
                self._finish(job, key, ok, value)
                self._record(job, t1 - t0, time.perf_counter() - t1)
        finally:
            self._worker_active = False
            self._busy.clear()
            if self.busy and not self._closed:
                self.busy = []

    async def _until_done_or_stale(self, loop, run, key) -> bool:
        """Wait for the sweep run ``run``; False as soon as new inputs make it stale (:meth:`refresh` wakes
        this up): the worker does not wait for it (one run of the study lane's two threads, ~0.1 s on a
        quiet machine, 1 s loaded) before the new inputs' run starts.  Its result still goes to the cache."""
        while not run.done():
            event = asyncio.Event()
            self._wake = (loop, event)
            waiter = asyncio.ensure_future(event.wait())
            try:
                await asyncio.wait({run, waiter}, return_when=asyncio.FIRST_COMPLETED)
            finally:
                waiter.cancel()
                self._wake = None
            if not run.done() and not self._current_key("sweep", key):
                return False
        return True

    def close(self) -> None:
        """End the study for good (the app calls it when its browser session is destroyed).

        No further work starts, work still running finishes into nothing (its
        result is dropped, never published to a document that is gone), a
        model build in flight is not adapted to, and the study lets go of its
        results and of its dispatcher (which holds the session's document).
        Idempotent.
        """
        self._closed = True
        self._deferred = True            # the background loop stops before its next step
        self._target = None
        self._dispatch = None
        self._df_ref = None
        self._sweep_points = []
        # nothing reacts to this study any more (the page's views, the URL); then the results go, silently
        self.param.watchers.clear()
        self.param.update(lco=None, flutter_nominal=None, flutter_free=None, df_curve=None, sweep=[], busy=[])
        if self._registry is not _models:    # a session's registry: its id may be reused by another
            _BUILT.difference_update([k for k in list(_BUILT) if k[0] == id(self._registry)])

    @property
    def closed(self) -> bool:
        """True once :meth:`close` was called."""
        return self._closed

    # ------------------------------------------------------------ presentation helpers
    @property
    def pending(self) -> bool:
        """True while some result is out of date."""
        return self._worker_active or (self._target is not None and self._next_step() is not None)

    def card(self) -> dict:
        """The results card as display strings (see :func:`result_card`)."""
        return result_card(self.lco, self.flutter_nominal, self.flutter_free,
                           hinge_moment_limit_nm=self.hinge_moment_limit_nm or None, df_curve=self.df_curve)
