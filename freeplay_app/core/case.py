"""The case of a study: which model, which surface with how much freeplay, where in the envelope, how.

A :class:`Case` is what a person asks for, in interface units (degrees,
feet, m/s), whichever front end they use: the CLI turns its flags into one,
the app its widgets, a script writes one.  :func:`resolve` checks it against
the input rules (:mod:`freeplay_app.core.rules`) and the model, and returns a
:class:`ResolvedCase` in SI units that the jobs (:mod:`freeplay_app.core.jobs`)
hand to the solver.  Every domain rule between "what was asked" and "what the
solver runs" lives here once:

* the model reference — a registry name or a model file — and its element
  kind (:func:`load`; families from :mod:`models`);
* control surfaces and their elements (:func:`surface_groups`), the surface →
  per-element freeplay map, the element whose hinge the metrics describe;
* the flight condition: airspeed, or Mach and altitude inside an envelope;
* the default initial disturbance (:func:`default_disturbance`);
* the rest of the freeplay law: gap offset and preload moment.
"""
from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Mapping

import numpy as np

import models as _models
from solver.model import ModalModel
from solver.timedomain import FORMULATIONS, INTEGRATORS, Disturbance

from . import envelope as env
from .rules import MAX_SAMPLES, check

__all__ = ["Case", "ResolvedCase", "resolve", "with_tolerances", "load", "registry_name", "is_model_file",
           "surface_groups",
           "table_surfaces", "surface_elements", "is_aircraft", "default_disturbance", "element_kinds",
           "SURFACE_ALL", "DISTURBANCES", "DEFAULT_MODAL_DISTURBANCE", "DEFAULT_HINGE_DISTURBANCE_DEG",
           "NoElementError", "disturbance_of", "check_run_settings", "check_output_path", "require_element",
           "flight", "family_members", "family_key", "with_freeplay_law",
           "TIME_DOMAIN_FIT", "rfa_kwargs", "rfa_gate", "rfa_block"]

SURFACE_ALL = "all"                      #: surface choice that gives freeplay to every element
DISTURBANCES = ("plunge", "modal", "hinge", "pulse")
DEFAULT_MODAL_DISTURBANCE = 0.01         #: plunge / modal displacement [m or modal unit] (the airfoil's 1 cm)
DEFAULT_HINGE_DISTURBANCE_DEG = 5.73     #: initial hinge rotation / pulse [deg] (0.1 rad)


class NoElementError(ValueError):
    """The model has no nonlinear element: only the flutter analysis applies."""


# ---------------------------------------------------------------- models
_FILE_CACHE: dict = {}
_FILE_LOCK = threading.Lock()


def is_model_file(ref: str) -> bool:
    """True if ``ref`` names a model file (``.npz``) rather than a registry model."""
    return ref not in _models.MODELS and str(ref).lower().endswith(".npz")


def family_members(name: str, registry=None) -> dict:
    """{element kind: registry name} of ``name``'s family (``{}`` if it has no siblings).

    The registry (default :mod:`models`; the app passes its session registry) answers from its
    ``FAMILIES`` table: nobody parses model names.
    """
    reg = registry or _models
    for members in (getattr(reg, "FAMILIES", None) or {}).values():
        if name in members.values():
            return dict(members)
    return {}


def family_key(name: str, registry=None) -> str | None:
    """The key of ``name``'s family in the registry's ``FAMILIES`` (``None`` if it has no siblings)."""
    reg = registry or _models
    for key, members in (getattr(reg, "FAMILIES", None) or {}).items():
        if name in members.values():
            return key
    return None


def registry_name(ref: str, kind: str | None = None, registry=None) -> str:
    """The registry model of ``ref``'s family with elements of ``kind`` (``ref`` itself if ``kind`` is None
    or ``ref`` has no family)."""
    members = family_members(ref, registry)
    if kind is None or not members:
        return ref
    if kind not in members:
        raise ValueError(f"element kind must be one of {sorted(members)} for model {ref!r}, got {kind!r}")
    return members[kind]


def element_kinds(ref: str, model: ModalModel | None = None, registry=None) -> tuple:
    """The element kinds a case on ``ref`` may ask for: its family's, else the model's own."""
    members = family_members(ref, registry)
    if members:
        return tuple(members)
    kinds = sorted({e.kind for e in (model or load(ref, registry=registry)).elements})
    return tuple(kinds) or ("bush",)


def load(ref: str, kind: str | None = None, registry=None) -> ModalModel:
    """The model of a case: a registry name (built once per process) or a model file (read once per version).

    Parameters
    ----------
    ref : str
        A name of the registry's ``MODELS`` or the path of a ``.npz`` written by ``freeplay import``.
    kind : {"bush", "actuator"}, optional
        Element kind: the family's model of that kind, or a check that the model has only that kind.
    registry : module-like, optional
        ``MODELS``, ``build_cached(name)`` and optionally ``FAMILIES``; default :mod:`models`.

    Raises
    ------
    ValueError
        Unknown name, unreadable file, or a kind the model does not have.
    """
    reg = registry or _models
    if ref in reg.MODELS:
        model = reg.build_cached(registry_name(ref, kind, reg))
    elif not is_model_file(ref):
        raise ValueError(f"model must be one of {sorted(reg.MODELS)} or a model .npz file "
                         f"(freeplay import --out), got {ref!r}")
    else:
        model = _load_file(ref)
    if kind is not None and any(e.kind != kind for e in model.elements):
        raise ValueError(f"element kind must be one of {list(element_kinds(ref, model, reg))} for model {ref}, "
                         f"got {kind!r}")
    return model


def _load_file(ref: str) -> ModalModel:
    path = Path(ref)
    try:
        st = path.stat()
    except OSError:
        raise ValueError(f"model: no such model file {ref!r}") from None
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    with _FILE_LOCK:
        model = _FILE_CACHE.get(key)
    if model is None:
        from solver.model import load_model
        try:
            model = load_model(path)
        except Exception as exc:         # any malformed file: one message, never a traceback
            msg = str(exc)
            if "not a readable model file" in msg:
                raise ValueError(f"model {ref}: {msg}") from None
            raise ValueError(f"model {ref}: not a readable model file ({type(exc).__name__}: {msg})") from None
        with _FILE_LOCK:
            if len(_FILE_CACHE) > 16:
                _FILE_CACHE.clear()
            _FILE_CACHE[key] = model
    return model


def is_aircraft(model: ModalModel) -> bool:
    """True for an aircraft model: ``meta["kind"] == "aircraft"`` and a Mach/altitude envelope."""
    return model.meta.get("kind") == "aircraft" and env.has_envelope(model)


def surface_groups(model: ModalModel) -> dict:
    """Control surface → element names of ``model`` ("all" aside).

    The model's own groups (``meta["surface_groups"]``, e.g. the aircraft's
    ``aileron`` = both ailerons, symmetric and antisymmetric motion free)
    whose elements it has, then every element as a surface of its own.
    """
    names = [e.name for e in model.elements]
    out = {}
    for k, v in (model.meta.get("surface_groups") or {}).items():
        if len(v) > 1 and set(v) <= set(names):
            out[str(k)] = tuple(v)
    for n in names:
        out.setdefault(n, (n,))
    return out


def table_surfaces(model: ModalModel) -> list[str]:
    """The surfaces of the allowable-freeplay table: those not part of a larger surface
    (the aircraft: aileron, elevator, rudder; the airfoil: flap)."""
    g = surface_groups(model)
    return [k for k, v in g.items() if not any(set(v) < set(w) for w in g.values())]


def surface_elements(model: ModalModel, name: str, flag: str = "surface", allow_all: bool = True) -> tuple:
    """Element names of surface ``name`` (``ValueError`` naming ``flag`` and the choices if unknown)."""
    g = surface_groups(model)
    if allow_all and name == SURFACE_ALL:
        return tuple(e.name for e in model.elements)
    if name not in g:
        raise ValueError(f"{flag}: {name!r} is not a surface of {model.name}; available: "
                         f"{list(g) + ([SURFACE_ALL] if allow_all and len(model.elements) > 1 else [])}")
    return g[name]


def require_element(model: ModalModel, what: str = "this analysis") -> None:
    """``NoElementError`` if ``model`` has no nonlinear element."""
    if not model.elements:
        raise NoElementError(f"{model.name} has no nonlinear element (no hinge with freeplay): {what} needs one; "
                             f"only the flutter analysis applies (freeplay flutter)")


# ---------------------------------------------------------------- disturbance
def default_disturbance(model: ModalModel, element: str | None, freeplay_rad: float | None,
                        reference_rad: float | None = None) -> dict:
    """The default initial disturbance as case fields ``{"disturbance", "disturbance_amplitude", ...}``.

    The model's own (``meta["default_disturbance"]``, e.g. AGARD's 4° root
    rotation); else for an aircraft a hinge rotation of the studied surface of
    2 × its freeplay; else the 1 cm plunge of the airfoil (mode 0).  A model's
    own disturbance and the plunge are defined at the model's own freeplay
    ``reference_rad`` (default ``element``'s in ``model``) and scale with
    ``freeplay_rad / reference_rad``, so that every result of a default case
    scales with δ0 (the system is homogeneous in δ0 and the disturbance); at
    the model's own freeplay they are the values above.
    """
    if reference_rad is None and element is not None:
        reference_rad = model.element(element).freeplay_rad
    scale = (freeplay_rad / reference_rad) if (freeplay_rad and reference_rad) else 1.0
    dd = model.meta.get("default_disturbance") or {}
    if dd.get("kind") in ("hinge", "pulse"):
        return {"disturbance": dd["kind"], "disturbance_amplitude": float(dd["deg"]) * scale}
    if dd.get("kind") == "modal" and dd.get("mode") in model.mode_names:
        return {"disturbance": "modal", "disturbance_amplitude": float(dd["amplitude"]) * scale,
                "disturbance_mode": dd["mode"]}
    if is_aircraft(model) and element is not None and freeplay_rad:
        return {"disturbance": "hinge", "disturbance_amplitude": 2.0 * math.degrees(freeplay_rad)}
    return {"disturbance": "plunge", "disturbance_amplitude": DEFAULT_MODAL_DISTURBANCE * scale}


def disturbance_of(case: "Case", model: ModalModel, element: str | None, d0: float | None,
                   flags: Mapping | None = None, reference_rad: float | None = None) -> Disturbance:
    """The initial disturbance of ``case`` (its default: :func:`default_disturbance`), checked."""
    f = dict(flags or {})
    aflag = f.get("disturbance_amplitude", "disturbance amplitude")
    mflag = f.get("disturbance_mode", "disturbance mode")
    kind, amp, mode = case.disturbance, case.disturbance_amplitude, case.disturbance_mode
    if kind is None:
        dd = default_disturbance(model, element, d0, reference_rad)
        kind = dd["disturbance"]
        mode = dd.get("disturbance_mode", mode)
        if amp is None:
            amp = dd["disturbance_amplitude"]
    if kind not in DISTURBANCES:
        raise ValueError(f"disturbance must be one of {list(DISTURBANCES)}, got {kind!r}")
    if kind in ("plunge", "modal"):
        amp = DEFAULT_MODAL_DISTURBANCE if amp is None else check("disturbance_m", amp, aflag)
        if kind == "plunge":
            mode = 0
        if isinstance(mode, str) and mode not in model.mode_names:
            raise ValueError(f"{mflag} must be one of {list(model.mode_names)}, got {mode!r}")
        if not isinstance(mode, str):
            if mode != int(mode) or not 0 <= int(mode) < len(model.mode_names):
                raise ValueError(f"{mflag} must be a mode index 0-{len(model.mode_names) - 1}, got {mode}")
            mode = int(mode)
        return Disturbance("modal", float(amp), mode=mode)
    if element is None:
        raise NoElementError(f"{model.name} has no nonlinear element: a {kind} disturbance needs a hinge")
    amp = DEFAULT_HINGE_DISTURBANCE_DEG if amp is None else check("disturbance_deg", amp, aflag)
    if kind == "hinge":
        return Disturbance("hinge", math.radians(amp), element=element)
    return Disturbance("pulse", math.radians(amp), element=element,
                       duration_s=check("pulse_s", case.pulse_s, f.get("pulse_s", "pulse length")))


# ---------------------------------------------------------------- the case
@dataclass(frozen=True)
class Case:
    """One study as asked for (interface units).

    Attributes
    ----------
    model : str
        Registry name (:data:`models.MODELS`) or model file (``.npz``).
    element_kind : {"bush", "actuator"}, optional
        Element kind of the model's family (default: the named model's own).
    surface : str, optional
        Control surface with freeplay, or ``"all"``; default the model's only
        element (required for models with surface groups).
    freeplay_deg : float or mapping, optional
        Half gap δ0 [deg] of ``surface``; with ``surface="all"`` one angle for
        every element or ``{surface or element: deg}`` (the others get none).
        Default: the model's own.
    speed_m_s, density_kg_m3 : float, optional
        Airspeed [m/s] and density [kg/m³] (airspeed cases; density default the model's).
    mach : float, optional
        Flight Mach (with ``altitude_ft``: the matched point) or, alone, the GAF table's Mach.
    altitude_ft : float, optional
        Altitude [ft] of the matched point (envelope models).
    disturbance : {"plunge", "modal", "hinge", "pulse"}, optional
        Initial disturbance (default :func:`default_disturbance`).
    disturbance_amplitude : float, optional
        m (plunge) / modal unit (modal) / deg (hinge, pulse).
    disturbance_mode : int or str
        Mode of a modal disturbance.
    pulse_s : float
        Pulse length [s].
    formulation, integrator : str
        See :func:`solver.timedomain.simulate`.
    duration_s, dt_s : float
        Simulated time and output step [s].
    gap_offset_deg : float
        Centre of the free band [deg] (asymmetric freeplay), |offset| ≤ δ0.
    preload_nm : float
        Constant hinge moment on the surface [N·m].
    hinge_moment_limit_nm : float, optional
        Limit hinge moment [N·m]: the allowable freeplay by the 10 % criterion
        is given beside the 0.12 g one.
    accept_rfa : bool
        Run even if the RFA fails its check against p-k (the result carries the failed check).
    hinge_stiffness_factor : float
        Every element's stiffness × this factor (> 0; an actuator's rod and back-ups together): a
        stiffness tolerance case (:func:`with_tolerances`).
    structural_damping : float
        Modal damping ratio added to every structural mode (fraction of critical, 0 … 0.2; 0.03 = 3 %).
    """

    model: str = _models.DEFAULT_MODEL
    element_kind: str | None = None
    surface: str | None = None
    freeplay_deg: float | Mapping | None = None
    speed_m_s: float | None = None
    density_kg_m3: float | None = None
    mach: float | None = None
    altitude_ft: float | None = None
    disturbance: str | None = None
    disturbance_amplitude: float | None = None
    disturbance_mode: int | str = 0
    pulse_s: float = 0.1
    formulation: str = "equivalent-stiffness"
    integrator: str = "auto"
    duration_s: float = 5.0
    dt_s: float = 1e-3
    gap_offset_deg: float = 0.0
    preload_nm: float = 0.0
    hinge_moment_limit_nm: float | None = None
    accept_rfa: bool = False
    hinge_stiffness_factor: float = 1.0
    structural_damping: float = 0.0

    def replace(self, **changes) -> "Case":
        """A copy with ``changes``."""
        return replace(self, **changes)


@dataclass(frozen=True)
class ResolvedCase:
    """A checked case in SI units, with its model.

    ``freeplay_rad`` has every element; ``element`` is the element the
    metrics describe (``None`` for a model without nonlinear elements);
    ``point`` holds the matched point's ``{"mach", "altitude_ft"}`` (empty
    for an airspeed case).
    """

    case: Case
    model: ModalModel
    surface: str | None
    element: str | None
    freeplay_rad: dict
    speed_m_s: float
    density_kg_m3: float
    gaf_mach: float | None
    point: dict = field(default_factory=dict)
    disturbance: Disturbance | None = None

    @property
    def element_freeplay_rad(self) -> float:
        return self.freeplay_rad.get(self.element, 0.0)

    def run_kwargs(self) -> dict:
        """Keyword arguments of :func:`solver.study.run_lco` (besides the model and the speed)."""
        c = self.case
        return dict(density_kg_m3=self.density_kg_m3, mach=self.gaf_mach, freeplay_rad=dict(self.freeplay_rad),
                    disturbance=self.disturbance, duration_s=c.duration_s, dt_s=c.dt_s, formulation=c.formulation,
                    integrator=c.integrator, element=self.element, **rfa_kwargs(c.accept_rfa))


# ---------------------------------------------------------------- the RFA of the time domain
#: the fit every time-domain run of a case integrates: the gated choice (solver.study.checked_rfa)
TIME_DOMAIN_FIT = "auto"


def rfa_kwargs(accept_rfa: bool = False) -> dict:
    """The RFA settings of :func:`solver.study.run_lco` of every time-domain job: the gated fit, refused when
    it fails the gate at the run's Mach unless ``accept_rfa`` (a case's ``accept_rfa``; then the result
    carries the failed check)."""
    return {"fit": TIME_DOMAIN_FIT, "accept_rfa": bool(accept_rfa)}


def rfa_gate(model: ModalModel, machs, accept: bool = False, density_kg_m3: float | None = None) -> dict:
    """The gate of the time-domain fit at each GAF Mach of ``machs`` (``None``: the model's first), before any
    run: ``{"passed", "machs": [per-Mach block]}`` (the ``rfa_check`` block of a command's JSON).

    ``density_kg_m3``: the runs' density, used by the gate only for a model without its own
    (:func:`solver.study.gated_rfa`).  Raises :class:`solver.rfa_gate.RfaGateError` (a ValueError, one line
    naming the Mach, the failed check and what to try) at the first Mach that fails, unless ``accept``.
    """
    from solver.study import gated_rfa
    tab = [float(x) for x in np.atleast_1d(model.gaf.mach)]
    todo = []
    for m in (machs if machs is not None else [None]):
        m = tab[0] if m is None else float(m)
        if m not in todo:
            todo.append(m)
    blocks = []
    for m in sorted(todo):
        _, chk = gated_rfa(model, m, density_kg_m3, accept=accept)
        blocks.append(rfa_block(chk.summary()))
    return {"passed": all(b["passed"] for b in blocks), "accepted": any(b["accepted"] for b in blocks),
            "machs": blocks}


def rfa_block(mach_summary: dict) -> dict:
    """The ``rfa_check`` entry of one Mach from :meth:`solver.rfa_gate.MachCheck.summary`: method,
    lags/states, max and RMS fit error, the worst Δspeed and Δfrequency over the gate's cases, passed
    (``accepted``: used although it failed), the failed check and the cases in full; ``gated`` False for a
    fit the gate did not check (:func:`solver.study.ungated_check`, a Python-API run with ``fit="roger"``)."""
    cases = mach_summary["cases"]

    def worst(key):
        vals = [c[key] for c in cases if c.get(key) is not None]
        return max(vals, key=abs) if vals else None
    bad = [c for c in cases if not c["passed"]]
    return {"mach": mach_summary["mach"], "method": mach_summary["method"], "n_lags": mach_summary["n_lags"],
            "aero_states": mach_summary["aero_states"], "max_fit_error": mach_summary["max_error"],
            "rms_fit_error": mach_summary["rms_error"], "d_speed": worst("d_speed"),
            "d_frequency": worst("d_frequency"), "passed": mach_summary["passed"],
            "accepted": mach_summary["accepted"],
            "failed_check": None if not bad else f"{bad[0]['name']}: {bad[0]['failure']}",
            "failure": mach_summary["failure"], "tolerance": mach_summary["tolerance"],
            "speed_range_m_s": mach_summary["speed_range_m_s"], "cases": cases,
            "gated": mach_summary.get("gated", True)}


def flight(model: ModalModel, case: Case, flags: Mapping | None = None,
           atmosphere=None) -> tuple[float, float, float | None, dict]:
    """(speed [m/s], density [kg/m³], GAF Mach, matched point) of ``case`` on ``model``."""
    f = {"speed_m_s": "speed", "density_kg_m3": "density", "mach": "Mach", "altitude_ft": "altitude",
         **(flags or {})}
    if case.altitude_ft is not None:
        if not env.has_envelope(model):
            raise ValueError(f"{f['altitude_ft']} needs a model with a flight envelope (Mach/altitude), "
                             f"got {model.name!r}")
        if case.mach is None:
            raise ValueError(f"{f['mach']} is required with {f['altitude_ft']} (matched point V = M a(h), "
                             f"rho = rho(h))")
        if case.speed_m_s is not None or case.density_kg_m3 is not None:
            raise ValueError(f"{f['speed_m_s']} and {f['density_kg_m3']} cannot be combined with "
                             f"{f['altitude_ft']} (the matched point fixes them)")
        mach = check("mach", case.mach, f["mach"])
        alt = check("altitude_ft", case.altitude_ft, f["altitude_ft"])
        try:
            fc = env.flight_condition(model, mach=mach, altitude_ft=alt, atmosphere=atmosphere)
        except ValueError as exc:
            raise ValueError(f"{f['mach']}/{f['altitude_ft']}: {exc}") from None
        return fc.speed_m_s, fc.density_kg_m3, fc.mach, {"mach": mach, "altitude_ft": alt}
    if case.speed_m_s is None:
        raise ValueError(f"{f['speed_m_s']} [m/s] is required" + (
            f" (or {f['mach']} and {f['altitude_ft']} for the matched point)" if env.has_envelope(model) else ""))
    speed = check("speed_m_s", case.speed_m_s, f["speed_m_s"])
    lo, hi = env.speed_range(model)
    if not lo <= speed <= hi:
        raise ValueError(f"{f['speed_m_s']} {speed:g} m/s is outside the speed range of {model.name}: "
                         f"{lo:g}-{hi:g} m/s (meta speed_range_m_s)")
    rho = case.density_kg_m3
    if rho is None:
        rho = model.meta.get("density_kg_m3")
        if rho is None:
            raise ValueError(f"{f['density_kg_m3']} [kg/m^3] is required for {model.name}")
    rho = check("density_kg_m3", rho, f["density_kg_m3"])
    mach = case.mach if case.mach is not None else model.meta.get("default_mach")
    if mach is not None:
        mach = check("mach", mach, f["mach"])
        tab = env.gaf_machs(model)
        near = tab[int(np.argmin(np.abs(np.asarray(tab) - mach)))]
        if case.mach is not None and abs(near - mach) > 1e-6 and not env.has_envelope(model):
            raise ValueError(f"{f['mach']} {mach:g} is not a tabulated GAF Mach of {model.name}; available: {tab}")
        mach = float(near)
    return float(speed), float(rho), mach, {}


def _freeplay(model: ModalModel, case: Case, flags: Mapping) -> tuple[dict | None, str | None, str | None]:
    """({element: δ0 [rad]} or None for the model's own, metrics element, surface label)."""
    fflag, sflag = flags.get("freeplay_deg", "freeplay"), flags.get("surface", "surface")
    given = case.freeplay_deg
    names = [e.name for e in model.elements]
    if case.surface == SURFACE_ALL:
        if isinstance(given, Mapping):
            # the surfaces named get their freeplay (> 0), those left out none
            if not given:
                raise ValueError(f"{fflag}: name at least one surface with its freeplay (NAME=DEG)")
            fp, first = {n: 0.0 for n in names}, None
            for name, deg in given.items():
                v = check("freeplay_deg", deg, f"{fflag} ({name})")
                for e in surface_elements(model, name, fflag, allow_all=False):
                    fp[e] = math.radians(v)
                    first = first or e
            return fp, first, SURFACE_ALL
        if given is None:
            raise ValueError(f"{sflag} all needs {fflag} NAME=DEG[,NAME=DEG...] (surfaces without a value get no "
                             f"freeplay) or one angle for every surface")
        d0 = math.radians(check("freeplay_deg", given, fflag))
        return {n: d0 for n in names}, names[0], SURFACE_ALL
    if isinstance(given, Mapping):
        raise ValueError(f"{fflag} NAME=DEG pairs need {sflag} all; with {sflag} NAME give one angle")
    if case.surface is None:
        if model.meta.get("surface_groups"):
            raise ValueError(f"{sflag} is required for {model.name}: one of {list(surface_groups(model))} or all")
        if given is None:
            return None, names[0], None             # the model's own freeplay
        return {names[0]: math.radians(check("freeplay_deg", given, fflag))}, names[0], names[0]
    els = surface_elements(model, case.surface, sflag)
    if given is None:
        raise ValueError(f"{fflag} is required with {sflag} {case.surface}")
    d0 = math.radians(check("freeplay_deg", given, fflag))
    return {n: (d0 if n in els else 0.0) for n in names}, els[0], case.surface


def check_run_settings(case: Case, flags: Mapping | None = None) -> None:
    """The rules of a run's settings: formulation, integrator, duration, output step, sample count."""
    flags = dict(flags or {})
    if case.formulation not in FORMULATIONS:
        raise ValueError(f"{flags.get('formulation', 'formulation')} must be one of {list(FORMULATIONS)}, "
                         f"got {case.formulation!r}")
    if case.integrator not in INTEGRATORS:
        raise ValueError(f"{flags.get('integrator', 'integrator')} must be one of {list(INTEGRATORS)}, "
                         f"got {case.integrator!r}")
    duration = check("duration_s", case.duration_s, flags.get("duration_s", "duration"))
    dt = check("dt_s", case.dt_s, flags.get("dt_s", "dt"))
    if dt > duration:
        raise ValueError(f"{flags.get('dt_s', 'dt')} {dt:g} s must not exceed the duration {duration:g} s")
    n = duration / dt
    if n > MAX_SAMPLES:
        raise ValueError(f"{flags.get('duration_s', 'duration')}/{flags.get('dt_s', 'dt')} = {n:,.0f} samples exceed "
                         f"the limit of {MAX_SAMPLES:,} per run (solver.timedomain.MAX_SAMPLES): shorten the "
                         f"run or use a larger output step")
    if case.hinge_moment_limit_nm is not None:
        check("hinge_moment_limit_nm", case.hinge_moment_limit_nm,
              flags.get("hinge_moment_limit_nm", "hinge-moment limit"))


def resolve(case: Case, flags: Mapping | None = None, need_element: bool = True, registry=None,
            atmosphere=None) -> ResolvedCase:
    """Check ``case`` against the input rules and its model; return it in SI with its model.

    Parameters
    ----------
    case : Case
    flags : mapping, optional
        How the front end names each case field in messages (e.g. ``{"freeplay_deg": "--freeplay-deg"}``).
    need_element : bool
        Refuse (``NoElementError``) a model without nonlinear elements.
    registry : module-like, optional
        Where registry names are built (default :mod:`models`).
    atmosphere : callable, optional
        ``(mach, altitude_ft) -> (speed_m_s, density_kg_m3)`` (default the solver's US 1976 atmosphere).

    Raises
    ------
    ValueError
        Naming the parameter and the allowed range.
    """
    flags = dict(flags or {})
    model = load(case.model, case.element_kind, registry)
    if need_element:
        require_element(model, flags.get("_what", "a time-domain run"))
    check_run_settings(case, flags)
    model = with_tolerances(model, case.hinge_stiffness_factor, case.structural_damping, flags)
    speed, rho, gaf_mach, point = flight(model, case, flags, atmosphere)
    if not model.elements:
        return ResolvedCase(case, model, None, None, {}, speed, rho, gaf_mach, point, None)
    fp, element, surface = _freeplay(model, case, flags)
    offset = check("gap_offset_deg", case.gap_offset_deg, flags.get("gap_offset_deg", "gap offset"))
    preload = check("preload_nm", case.preload_nm, flags.get("preload_nm", "preload"))
    if fp is not None and case.formulation == "offset-moment" and not all(e.is_concentrated for e in model.elements):
        raise ValueError(f"{flags.get('formulation', 'formulation')} offset-moment needs concentrated (bush) "
                         f"elements; {model.name} has actuators: use equivalent-stiffness")
    reference = model.element(element).freeplay_rad       # the model's own δ0: its default disturbance's
    if offset or preload:
        own = fp if fp is not None else {e.name: e.freeplay_rad for e in model.elements}
        model = with_freeplay_law(model, own, math.radians(offset), preload,
                                  flags.get("gap_offset_deg", "gap offset"))
    d0 = (fp or {}).get(element) if fp is not None else model.element(element).freeplay_rad
    dist = disturbance_of(case, model, element, d0, flags, reference)
    if fp is None:
        fp_all = {e.name: e.freeplay_rad for e in model.elements}
    else:
        fp_all = fp
    return ResolvedCase(case, model, surface, element, fp_all, speed, rho, gaf_mach, point, dist)


def with_tolerances(model: ModalModel, hinge_stiffness_factor: float = 1.0, structural_damping: float = 0.0,
                    flags: Mapping | None = None) -> ModalModel:
    """``model`` with a stiffness and a damping tolerance case applied (the model itself when both are nominal).

    Parameters
    ----------
    hinge_stiffness_factor : float
        Every element's stiffness and generalized stiffness × this factor (> 0); an actuator's rod and
        both back-up stiffnesses together, so that its series law (and every stiffness ratio) is
        unchanged and the element is ``factor`` × as stiff — what ``hinge_stiffness_factor`` means for
        the flutter analysis (GK_e × factor).
    structural_damping : float
        Damping ratio ζ added to every mode of the structure with its elements at nominal stiffness:
        C += M Φ diag(2 ζ ω_i) Φᵀ M, with K Φ = M Φ Ω² and Φᵀ M Φ = I (rigid modes get none).
    """
    f = dict(flags or {})
    k = check("hinge_stiffness_factor", hinge_stiffness_factor, f.get("hinge_stiffness_factor",
                                                                       "hinge stiffness factor"))
    zeta = check("structural_damping", structural_damping, f.get("structural_damping", "structural damping"))
    if k <= 0:
        raise ValueError(f"{f.get('hinge_stiffness_factor', 'hinge stiffness factor')} must be > 0 for a "
                         f"time-domain run (0 removes the hinge: use the flutter analysis), got {k:g}")
    if k != 1.0 and model.elements:
        model = model.with_elements([e.with_freeplay(None, stiffness=k * e.stiffness, gk=k * e.gk,
                                                     backup_main=k * e.backup_main, backup_cs=k * e.backup_cs)
                                     for e in model.elements])
    if zeta:
        import dataclasses

        import numpy as np
        from scipy.linalg import eigh
        lam, phi = eigh(model.gk_nominal, model.gm)
        omega = np.sqrt(np.clip(lam, 0.0, None))
        mp = model.gm @ phi
        model = dataclasses.replace(model, gc=model.gc + (mp * (2.0 * zeta * omega)) @ mp.T)
    return model


def with_freeplay_law(model: ModalModel, freeplay_rad: Mapping, gap_offset_rad: float = 0.0,
                      preload_nm: float = 0.0, flag: str = "gap offset") -> ModalModel:
    """``model`` whose elements with freeplay (``freeplay_rad[name] > 0``) get the gap offset [rad]
    (centre of the free band, |offset| ≤ δ0) and the preload hinge moment [N·m]; the rest of the freeplay law."""
    if not gap_offset_rad and not preload_nm:
        return model
    changed = []
    for e in model.elements:
        d0 = float(freeplay_rad.get(e.name, 0.0))
        if d0 > 0:
            if abs(gap_offset_rad) > d0 * (1 + 1e-12):
                raise ValueError(f"{flag} {math.degrees(gap_offset_rad):g} deg must not exceed the freeplay "
                                 f"±{math.degrees(d0):g} deg of {e.name} (the gap contains the neutral position; "
                                 f"model a larger offset as a preload)")
            e = e.with_freeplay(d0, gap_center_rad=gap_offset_rad, preload_nm=preload_nm)
        changed.append(e)
    return replace(model, elements=changed)


def check_output_path(path: str | os.PathLike, flag: str) -> Path:
    """Refuse an output file whose folder does not exist or is not writable (before any work)."""
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise ValueError(f"{flag}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise ValueError(f"{flag}: folder {str(folder)!r} is not writable")
    if p.is_dir():
        raise ValueError(f"{flag}: {str(p)!r} is a folder, not a file")
    return p
