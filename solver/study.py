"""The few high-level calls the app, the CLI and the validation use.

Each takes a :class:`~solver.model.ModalModel` and plain SI numbers, and
returns a result dataclass; nothing here knows about the UI.

* :func:`prepare_rfa` — the Roger fit at a Mach number (cached per model); ``fit="auto"``: the
  gated fit of :func:`checked_rfa`.
* :func:`checked_rfa` — the fit with the fewest aerodynamic states that passes the RFA gate
  (:mod:`solver.rfa_gate`, :mod:`solver.rfa_select`), or a given fit checked; :func:`rfa_check`
  the gate over every tabulated Mach (the ``rfa_check`` JSON block).
* :func:`run_lco` — one time-domain freeplay run with its LCO metrics and
  the allowable freeplay by the pilot-seat (or plunge) acceleration criterion, on the gated fit by
  default (``fit="auto"``; an explicit ``fit="roger"`` or ``rfa=`` is flagged: :func:`ungated_check`).
* :func:`flutter_analysis` — p-k V-g/V-f data and the state-space boundary.
* :func:`flutter_path_analysis` — p-k along a path of (density, speed) points,
  the crossing interpolated as Nastran does (a deck's PKNL/PK flutter cards).
* :func:`describing_function_curve` — describing-function LCO amplitudes.
"""
from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field

import numpy as np

from .describing_function import DfPoint, df_lco
from .lco import G0, LcoMetrics, analyse_lco
from .model import ModalModel
from .pk import FlutterCrossing, PkResult, check_speeds, pk_flutter, statespace_flutter
from .pk_path import PkPathResult, pk_flutter_path
from .rfa import RFA_ERROR_LIMIT, RationalAero, RogerRFA, default_lag_roots, fit_roger, optimise_lag_roots
from .rfa_gate import (GATE_ELEMENT_RATIOS, GATE_TOLERANCE, MachCheck, RfaCheck, RfaGateError, fit_description,
                       gate_fit, model_fingerprint)
from . import rfa_cache
from .rfa_select import select_fit
from .statespace import assemble_state_space, check_flight_condition
from .timedomain import Disturbance, TimeResult, check_time_grid, simulate

__all__ = [
    "ACCELERATION_LIMIT_G", "DEFAULT_N_LAGS", "RFA_FITS", "UNGATED_WARNING", "prepare_rfa", "checked_rfa", "gated_rfa",
    "rfa_check", "rfa_cache_parts", "ungated_check",
    "LcoStudy", "run_lco", "allowable_freeplay",
    "FlutterStudy", "flutter_analysis", "DfCurve", "describing_function_curve", "default_density",
    "flutter_path_analysis", "reduced_frequency_warning",
]

ACCELERATION_LIMIT_G = 0.12   #: RMS pilot-seat acceleration criterion [g] (methodology §10)
DEFAULT_N_LAGS = 4

RFA_FITS = ("roger", "auto")     #: ``fit`` of :func:`prepare_rfa` / :func:`run_lco`: the Roger fit, or the gated choice
#: the warning (and ``rfa_check["failure"]``) of a time-domain run on a fit the gate did not check; ``{why}``
#: says how the fit was chosen, ``{fit}`` describes it
UNGATED_WARNING = ("RFA not checked against p-k ({why}: {fit}): the time domain integrates it without the RFA "
                   "gate, so its flutter boundary may differ from p-k's; the default fit='auto' is gated")

_RFA_CACHE: dict[tuple, RogerRFA] = {}
_CHECK_CACHE: dict[tuple, tuple] = {}


def _model_key(model: ModalModel, mach: float, lags: tuple) -> tuple:
    h = hashlib.sha1()
    h.update(model.gaf.k.tobytes())
    h.update(np.ascontiguousarray(model.gaf.q).tobytes())
    h.update(np.float64(model.gaf.ref_chord_m).tobytes())
    return (h.hexdigest(), float(mach), lags)


def prepare_rfa(model: ModalModel, mach: float | None = None, n_lags: int = DEFAULT_N_LAGS,
                lag_roots=None, fit: str = "roger", accept: bool = False) -> RationalAero:
    """Roger fit of the model's GAFs at ``mach`` (default the first tabulated), cached.

    ``lag_roots``: ``None`` or ``"geometric"`` (the default, :func:`~solver.rfa.default_lag_roots`,
    unweighted fit), ``"optimised"`` (:func:`~solver.rfa.optimise_lag_roots`, ``n_lags`` roots at
    least a ratio 2 apart, fitted with ``weights="per-k"``; ≈ 0.1-0.5 s per Mach on the VLA) or
    the roots themselves (unweighted fit).

    The Roger fit (``fit="roger"``, the default here) is *not* checked against p-k: it is the p-k's
    extrapolation above the table and the gate's reference fit.  A time history integrates the gated fit
    (:func:`gated_rfa`, :func:`run_lco`'s default); a state space assembled on this fit by hand is ungated.

    ``fit="auto"``: the fit :func:`checked_rfa` chooses (a Roger or a minimum-state fit;
    ``n_lags``/``lag_roots`` ignored), :class:`~solver.rfa_gate.RfaGateError` when none passes the
    gate unless ``accept``.
    """
    if fit not in RFA_FITS:
        raise ValueError(f"fit must be one of {RFA_FITS}, got {fit!r}")
    if fit == "auto":
        return checked_rfa(model, mach, fit="auto", accept=accept)[0]
    mach = float(model.gaf.mach[0]) if mach is None else float(mach)
    method = "geometric" if lag_roots is None else lag_roots
    if isinstance(method, str):
        if method not in ("geometric", "optimised"):
            raise ValueError(f"lag_roots must be 'geometric', 'optimised' or a sequence of roots, got {method!r}")
        key = _model_key(model, mach, (method, int(n_lags)))
    else:
        roots = np.asarray(method, float)
        key = _model_key(model, mach, tuple(np.round(roots, 14)))
    if key not in _RFA_CACHE:
        if len(_RFA_CACHE) > 64:
            _RFA_CACHE.clear()
        k, q = model.gaf.k, model.gaf.at_mach(mach)
        if method == "optimised":
            fit = fit_roger(k, q, optimise_lag_roots(k, q, n_lags), model.gaf.ref_chord_m, mach, weights="per-k")
        else:
            roots = default_lag_roots(k, n_lags) if method == "geometric" else roots
            fit = fit_roger(k, q, roots, model.gaf.ref_chord_m, mach)
        _RFA_CACHE[key] = fit
    return _RFA_CACHE[key]


def checked_rfa(model: ModalModel, mach: float | None = None, density_kg_m3: float | None = None,
                fit: str = "auto", n_lags: int = DEFAULT_N_LAGS, lag_roots=None, accept: bool = False,
                speeds_m_s=None, tolerance: float = GATE_TOLERANCE,
                max_frequency_hz: float | None = None, pk_solver=None,
                element_ratios=GATE_ELEMENT_RATIOS, max_fit_error="default") -> tuple[RationalAero, MachCheck]:
    """(fit, check) at ``mach``: the RFA and its gate against p-k (:mod:`solver.rfa_gate`), cached.

    Parameters
    ----------
    model : ModalModel
    mach : float, optional  a tabulated Mach (default the first)
    density_kg_m3 : float, optional  density of the gate's p-k [kg/m³] (default the model's)
    fit : "auto" (the candidate with the fewest aerodynamic states that passes,
        :func:`solver.rfa_select.select_fit`) or "roger" (the :func:`prepare_rfa` fit of ``n_lags``,
        ``lag_roots``, checked)
    accept : bool  return a failing fit anyway (its check has ``accepted`` True) instead of raising
    speeds_m_s, tolerance, max_frequency_hz, pk_solver, element_ratios : see :func:`solver.rfa_gate.gate_fit`
    max_fit_error : float, None or "default"  (``fit="auto"``) candidates fitting the table worse are
        not considered (:func:`solver.rfa_select.select_fit`); "default": the max error of today's
        default fit (:func:`prepare_rfa`), i.e. the choice never fits the table worse than it

    Raises
    ------
    RfaGateError
        (a ValueError) when the fit fails the gate and ``accept`` is False; its message names the
        Mach, the failed check and what to try, ``.check`` is the :class:`~solver.rfa_gate.RfaCheck`.

    The cache key is the model's GAF table, structure and elements (not its name), the Mach, the
    density, the speeds, the tolerance and band, and the fit options.  The aircraft (34 modes) costs
    ≈ 30 s of p-k per case and Mach the first time (on a loaded machine).
    """
    if fit not in RFA_FITS:
        raise ValueError(f"fit must be one of {RFA_FITS}, got {fit!r}")
    mach = float(model.gaf.mach[0]) if mach is None else float(mach)
    rho = default_density(model, density_kg_m3)
    speeds = None if speeds_m_s is None else np.asarray(speeds_m_s, float)
    key = _check_key(model, mach, rho, speeds, fit, n_lags, lag_roots, tolerance, max_frequency_hz, pk_solver,
                     element_ratios, max_fit_error)
    if key not in _CHECK_CACHE:
        if len(_CHECK_CACHE) > 64:
            _CHECK_CACHE.clear()
        # the persistent cache (solver.rfa_cache: user cache dir, then the shipped tables); not for an injected p-k
        parts = None if pk_solver is not None else _persistent_parts(key, speeds)
        hit = None if parts is None else rfa_cache.load(rfa_cache.entry_key(parts), model, mach)
        if hit is not None:
            _CHECK_CACHE[key] = (hit[0], hit[1])
        else:
            extra = prepare_rfa(model, mach)          # Q above the table for the gate's p-k: the default fit
            kw = dict(density=rho, speeds=speeds, tolerance=tolerance, max_frequency_hz=max_frequency_hz,
                      extrapolation=extra, pk_solver=pk_solver, element_ratios=element_ratios)
            if fit == "auto":
                limit = extra.max_error * (1 + 1e-9) if max_fit_error == "default" else max_fit_error
                _CHECK_CACHE[key] = select_fit(model, mach, max_fit_error=limit, **kw)
            else:
                r = prepare_rfa(model, mach, n_lags, lag_roots)
                _CHECK_CACHE[key] = (r, gate_fit(model, r, mach, **kw))
            where = rfa_cache.cache_dir()
            if parts is not None and where is not None:
                try:
                    rfa_cache.store(where, rfa_cache.entry_key(parts), parts, model.name, *_CHECK_CACHE[key])
                except OSError:         # a read-only or full cache directory: the result is still returned
                    pass
    r, chk = _CHECK_CACHE[key]
    if not chk.passed:
        if not accept:
            raise RfaGateError(RfaCheck(model=model.name, machs=[chk]))
        chk = MachCheck(**{**chk.__dict__, "accepted": True})
    return r, chk


def _check_key(model, mach, rho, speeds, fit, n_lags, lag_roots, tolerance, max_frequency_hz, pk_solver,
               element_ratios, max_fit_error) -> tuple:
    roots_key = lag_roots if lag_roots is None or isinstance(lag_roots, str) else tuple(np.round(lag_roots, 14))
    return (model_fingerprint(model), float(mach), float(rho), None if speeds is None else speeds.tobytes(),
            float(tolerance), max_frequency_hz, fit, int(n_lags) if fit == "roger" else None,
            roots_key if fit == "roger" else None,
            None if pk_solver is None else f"{pk_solver.__module__}.{pk_solver.__qualname__}",
            tuple(float(x) for x in element_ratios), max_fit_error if fit == "auto" else None)


def rfa_cache_parts(model: ModalModel, mach: float, density_kg_m3: float | None = None) -> dict:
    """The :mod:`solver.rfa_cache` key parts of :func:`gated_rfa` at ``mach`` (the shipped table's entries)."""
    rho = default_density(model, None if "density_kg_m3" in model.meta else density_kg_m3)
    key = _check_key(model, mach, rho, None, "auto", DEFAULT_N_LAGS, None, GATE_TOLERANCE, None, None,
                     GATE_ELEMENT_RATIOS, "default")
    return _persistent_parts(key, None)


def _persistent_parts(key: tuple, speeds) -> dict:
    """The JSON-ready key parts of :func:`checked_rfa`'s in-process key for :mod:`solver.rfa_cache`."""
    (fp, mach, rho, _, tol, fmax, fit, n_lags, roots, _, ratios, max_err) = key
    return {"model": fp, "mach": mach, "density_kg_m3": rho, "tolerance": tol,
            "speeds": None if speeds is None else hashlib.sha1(np.ascontiguousarray(speeds).tobytes()).hexdigest(),
            "max_frequency_hz": None if fmax is None else float(fmax), "fit": fit, "n_lags": n_lags,
            "lag_roots": None if roots is None else (roots if isinstance(roots, str) else [float(x) for x in roots]),
            "element_ratios": list(ratios), "max_fit_error": max_err}


def rfa_check(model: ModalModel, machs=None, density_kg_m3: float | None = None, fit: str = "auto",
              **kw) -> RfaCheck:
    """The gate at each of ``machs`` (default every tabulated Mach) without raising: the ``rfa_check`` block.

    Keyword arguments as :func:`checked_rfa` (``accept`` is always True here; ``passed`` tells).
    """
    machs = model.gaf.mach if machs is None else np.atleast_1d(machs)
    out = [checked_rfa(model, float(m), density_kg_m3, fit=fit, accept=True, **kw)[1] for m in machs]
    return RfaCheck(model=model.name, machs=out)


def gated_rfa(model: ModalModel, mach: float | None, density_kg_m3: float | None = None,
              accept: bool = False) -> tuple[RationalAero, MachCheck]:
    """(fit, check) the time domain integrates at ``mach``: :func:`checked_rfa` with ``fit="auto"``, one gate
    per Mach at the model's density when it has one (the gate's speed range is the model's), else at
    ``density_kg_m3`` (the run's).  :class:`~solver.rfa_gate.RfaGateError` when it fails unless ``accept``."""
    return checked_rfa(model, mach, None if "density_kg_m3" in model.meta else density_kg_m3, fit="auto",
                       accept=accept)


def ungated_check(rfa: RationalAero, why: str) -> dict:
    """The ``rfa_check`` of a run on a fit the gate did not check (``run_lco(fit="roger")`` or ``rfa=``).

    The keys of :meth:`solver.rfa_gate.MachCheck.summary` (so consumers of a gated block read it too) with
    ``"gated": False``, ``"passed": False`` (no gate was run), ``"accepted": True`` (the caller chose the
    fit), the gate's settings ``None``, no ``cases`` and ``"failure"`` = :data:`UNGATED_WARNING`.
    """
    d = fit_description(rfa)
    fit = f"{d['method']}, {d['n_lags']} lags, {d['aero_states']} aerodynamic states, max fit error {rfa.max_error:.1%}"
    return {"gated": False, "mach": float(rfa.mach), "method": d["method"], "n_lags": d["n_lags"],
            "aero_states": d["aero_states"], "max_error": float(rfa.max_error), "rms_error": float(rfa.rms_error),
            "passed": False, "accepted": True, "tolerance": None, "density_kg_m3": None, "speed_range_m_s": None,
            "max_frequency_hz": None, "cases": [], "failure": UNGATED_WARNING.format(why=why, fit=fit), "tried": []}


def default_density(model: ModalModel, density_kg_m3: float | None) -> float:
    if density_kg_m3 is not None:
        return float(density_kg_m3)
    if "density_kg_m3" in model.meta:
        return float(model.meta["density_kg_m3"])
    raise ValueError("density_kg_m3 is required for this model (no default density in its meta)")


def allowable_freeplay(freeplay_rad: float, acceleration_rms_g: float | None,
                       limit_g: float = ACCELERATION_LIMIT_G) -> float | None:
    """δ_allow = δ0 · limit / a_rms (methodology §10; the response is homogeneous in δ0).

    ``None`` where it is undefined (no acceleration, or δ0 = 0); ``inf`` when
    the run decays (zero acceleration in the converged window).
    """
    if acceleration_rms_g is None or freeplay_rad <= 0:
        return None
    if acceleration_rms_g == 0:
        return float("inf")
    return float(freeplay_rad * limit_g / acceleration_rms_g)


def reduced_frequency_warning(model: ModalModel, frequency_hz: float, speed_m_s: float,
                              what: str = "LCO") -> str | None:
    """A warning if k = ω c / (2V) of ``frequency_hz`` at ``speed_m_s`` lies outside the GAF table's k range.

    Outside the table the aerodynamics are the Roger fit's extrapolation, not
    the model's: the result is not vouched for.  ``None`` when inside (or the
    frequency is not a positive number).  Not knowable before a run (the
    LCO's frequency is not: with freeplay it can fall anywhere below the
    nominal structural frequencies), hence a check of the result.
    """
    if not (np.isfinite(frequency_hz) and frequency_hz > 0 and speed_m_s > 0):
        return None
    k = 2.0 * np.pi * frequency_hz * model.gaf.ref_chord_m / (2.0 * speed_m_s)
    k_lo, k_hi = float(model.gaf.k[0]), float(model.gaf.k[-1])
    if k > k_hi:
        return (f"{what} reduced frequency k = {k:.3g} ({frequency_hz:.4g} Hz at {speed_m_s:.4g} m/s) is above "
                f"the GAF table's k_max {k_hi:g}: the RFA is extrapolated")
    if k < k_lo:
        return (f"{what} reduced frequency k = {k:.3g} ({frequency_hz:.4g} Hz at {speed_m_s:.4g} m/s) is below "
                f"the GAF table's k_min {k_lo:g}: the RFA is extrapolated")
    return None


@dataclass
class LcoStudy:
    """One time-domain run with its description.

    ``metrics`` describe the hinge rotation of ``element`` (and the RMS of the
    acceleration outputs); ``allowable_freeplay_rad`` follows from
    :func:`allowable_freeplay` when the run is an LCO.
    """

    model: ModalModel
    speed_m_s: float
    density_kg_m3: float
    mach: float
    element: str
    freeplay_rad: dict
    disturbance: Disturbance
    result: TimeResult
    metrics: LcoMetrics
    acceleration_outputs: list
    acceleration_limit_g: float
    allowable_freeplay_rad: float | None
    run_time_s: float
    warnings: list = field(default_factory=list)
    #: the gate of the fit used, JSON-ready (``"gated"`` False: an ungated fit, :func:`ungated_check`)
    rfa_check: dict | None = None

    def acceleration(self) -> np.ndarray:
        """(n_components, nt) acceleration time histories [m/s²]."""
        return np.array([self.result.output(n) for n in self.acceleration_outputs]).reshape(
            len(self.acceleration_outputs), -1)

    def summary(self) -> dict:
        """JSON-ready summary (SI units plus degrees and g, labelled)."""
        m = self.metrics
        return {
            "model": self.model.name, "element": self.element, "speed_m_s": self.speed_m_s,
            "density_kg_m3": self.density_kg_m3, "mach": self.mach,
            "freeplay_deg": {k: float(np.rad2deg(v)) for k, v in self.freeplay_rad.items()},
            "disturbance": dict(self.disturbance.__dict__),
            "formulation": self.result.formulation, "integrator": self.result.integrator,
            "status": m.status, "reason": m.reason, "converged": m.converged,
            "window_s": [m.window_start_s, m.window_end_s],
            "hinge_amplitude_deg": float(np.rad2deg(m.amplitude_rad)),
            "hinge_rms_deg": float(np.rad2deg(m.rms_rad)),
            "frequency_hz": m.frequency_hz, "period_multiplicity": m.period_multiplicity,
            "acceleration_outputs": self.acceleration_outputs,
            "acceleration_rms_m_s2": m.acceleration_rms_m_s2, "acceleration_rms_g": m.acceleration_rms_g,
            "acceleration_limit_g": self.acceleration_limit_g,
            "allowable_freeplay_deg": (None if self.allowable_freeplay_rad is None
                                       else float(np.rad2deg(self.allowable_freeplay_rad))),
            "diverged_at_s": m.diverged_at_s, "n_switches": len(self.result.switch_times),
            "run_time_s": self.run_time_s, "note": self.result.note, "warnings": list(self.warnings),
            **({} if self.rfa_check is None else {"rfa_check": self.rfa_check}),
        }


def run_lco(model: ModalModel, speed_m_s: float, density_kg_m3: float | None = None, mach: float | None = None,
            freeplay_rad: dict | float | None = None, disturbance: Disturbance | None = None,
            duration_s: float = 5.0, dt_s: float = 1e-3, formulation: str = "equivalent-stiffness",
            integrator: str = "auto", element: str | None = None, acceleration_outputs: list | None = None,
            acceleration_limit_g: float = ACCELERATION_LIMIT_G, n_lags: int = DEFAULT_N_LAGS,
            lag_roots=None, fit: str = "auto", accept_rfa: bool = False,
            rfa: RationalAero | None = None) -> LcoStudy:
    """Run one freeplay time history and describe it.

    Parameters
    ----------
    model : ModalModel
    speed_m_s : float  airspeed [m/s], > 0
    density_kg_m3 : float, optional  > 0 (default ``model.meta["density_kg_m3"]``)
    mach : float, optional  GAF Mach number (default the first tabulated)
    freeplay_rad : float or {element: float}, optional  δ0 [rad] (default: the model's)
    disturbance : Disturbance, optional  (default 0.1 rad initial hinge rotation)
    duration_s, dt_s, formulation, integrator : see :func:`solver.timedomain.simulate`
    element : str, optional  the element whose hinge the metrics describe (default the first)
    acceleration_outputs : list of output names whose resultant RMS is the criterion
        (default ``model.meta["acceleration_output(s)"]``)
    fit : "auto" (the default) or "roger"
        "auto": the gated fit (:func:`gated_rfa`: the fit with the fewest aerodynamic states whose state
        space reproduces p-k, :mod:`solver.rfa_gate`); the study's ``rfa_check`` is its gate (``"gated"``
        True); :class:`~solver.rfa_gate.RfaGateError` when no fit passes at ``mach`` unless ``accept_rfa``
        (then ``accepted`` True and a warning).  "roger": the Roger fit of ``n_lags``/``lag_roots``
        (:func:`prepare_rfa`) *without the gate* (experts, tests of the integrator): the result is
        flagged, see :data:`UNGATED_WARNING`.
    n_lags, lag_roots : the Roger fit of ``fit="roger"`` only (refused with ``fit="auto"``, which chooses its own)
    accept_rfa : bool  run on a fit that failed the gate (``fit="auto"``) instead of raising
    rfa : RationalAero, optional  use this fit of the model's table at ``mach`` (overrides ``fit``,
        ``n_lags``, ``lag_roots``); not gated here, so the result is flagged as for ``fit="roger"``

    The ``rfa_check`` of the study (JSON-ready, :meth:`LcoStudy.summary`): for the gated fit
    :meth:`solver.rfa_gate.MachCheck.summary` plus ``"gated": True``; for an ungated fit (``fit="roger"``
    or ``rfa=``) the same keys with ``"gated": False``, ``"passed": False`` (no gate was run),
    ``"accepted": True`` (the caller chose the fit), no ``cases`` and ``"failure"`` saying why
    (:func:`ungated_check`); ``warnings`` then holds the same sentence.

    Validity: V > 0 and ρ > 0 are refused otherwise (before any work, as is
    a time grid beyond :func:`solver.timedomain.check_time_grid`'s limits);
    an LCO or divergence whose reduced frequency lies outside the GAF
    table's k range gets a ``warnings`` entry
    (:func:`reduced_frequency_warning`); a numerically unresolved run has
    status ``"unresolved"`` with the reason.
    """
    tic = time.perf_counter()
    rho = default_density(model, density_kg_m3)
    check_flight_condition(rho, speed_m_s, positive=True)
    check_time_grid(duration_s, dt_s)
    if freeplay_rad is not None:
        if isinstance(freeplay_rad, dict):
            for k, v in freeplay_rad.items():
                if v is None or not np.isfinite(v) or v < 0:
                    raise ValueError(f"freeplay_rad[{k!r}] must be finite and >= 0 rad, got {v}")
        elif not np.isfinite(freeplay_rad) or freeplay_rad < 0:
            raise ValueError(f"freeplay_rad must be finite and >= 0 rad, got {freeplay_rad}")
        model = model.with_freeplay(freeplay_rad)
    if not model.elements:
        raise ValueError("run_lco needs a model with at least one nonlinear element")
    el = model.elements[0] if element is None else model.element(element)
    if acceleration_outputs is None:
        acc = model.meta.get("acceleration_outputs") or model.meta.get("acceleration_output")
        acceleration_outputs = [acc] if isinstance(acc, str) else list(acc or [])
    for name in acceleration_outputs:
        model.output(name)
    mach = float(model.gaf.mach[0]) if mach is None else float(mach)
    if fit not in RFA_FITS:
        raise ValueError(f"fit must be one of {RFA_FITS}, got {fit!r}")
    if rfa is None and fit == "auto" and (lag_roots is not None or n_lags != DEFAULT_N_LAGS):
        raise ValueError("n_lags and lag_roots set the Roger fit of fit='roger' (ungated); fit='auto' (the "
                         "default, gated) chooses its own fit: pass fit='roger' with them")
    warnings = []
    if rfa is not None:
        if abs(float(rfa.mach) - mach) > 1e-12:
            raise ValueError(f"rfa is a fit at Mach {rfa.mach:g}, the run is at Mach {mach:g}")
        gate = ungated_check(rfa, "rfa= given")
        warnings.append(gate["failure"])
    elif fit == "auto":
        rfa, chk = gated_rfa(model, mach, rho, accept=accept_rfa)
        gate = {**chk.summary(), "gated": True}
        if not chk.passed:
            warnings.append(f"accepted although it failed the RFA gate: {chk.failure_message}")
    else:
        rfa = prepare_rfa(model, mach, n_lags, lag_roots, fit=fit)
        gate = ungated_check(rfa, "fit='roger' given")
        warnings.append(gate["failure"])
    if not gate["gated"] and isinstance(rfa, RogerRFA) and rfa.max_error > RFA_ERROR_LIMIT:
        warnings.append(f"Roger RFA at Mach {mach:g} fits the GAF table to {rfa.max_error:.1%} "
                        f"(limit {RFA_ERROR_LIMIT:.0%}): the time domain uses it anyway")
    ss = assemble_state_space(model, rfa, rho, speed_m_s)
    res = simulate(ss, disturbance, duration_s=duration_s, dt_s=dt_s, formulation=formulation,
                   integrator=integrator)
    acc = (np.array([res.output(n) for n in acceleration_outputs]) if acceleration_outputs else None)
    i = res.element_names.index(el.name)
    met = analyse_lco(res.t, res.hinge[i], el.freeplay_rad, el.gap_center_rad, acc, res.diverged_at,
                      unresolved=res.unresolved)
    if met.status != "unresolved" and met.status != "decays":
        w = reduced_frequency_warning(model, met.frequency_hz, speed_m_s,
                                      "LCO" if met.is_lco else "response")
        if w:
            warnings.append(w)
    allow = allowable_freeplay(el.freeplay_rad, met.acceleration_rms_g, acceleration_limit_g) if met.is_lco else None
    if met.status == "decays" and el.freeplay_rad > 0:
        allow = float("inf")
    if not model.meta.get("acceleration_criterion", True):
        allow = None      # e.g. a wind-tunnel wing: no pilot seat, the 0.12 g criterion does not apply
    return LcoStudy(model=model, speed_m_s=float(speed_m_s), density_kg_m3=rho, mach=mach, element=el.name,
                    freeplay_rad={e.name: e.freeplay_rad for e in model.elements},
                    disturbance=disturbance or Disturbance(), result=res, metrics=met,
                    acceleration_outputs=list(acceleration_outputs), acceleration_limit_g=acceleration_limit_g,
                    allowable_freeplay_rad=allow, run_time_s=time.perf_counter() - tic, warnings=warnings,
                    rfa_check=gate)


@dataclass
class FlutterStudy:
    """p-k result plus the state-space (RFA) boundary at the same stiffness."""

    pk: PkResult
    statespace: list
    stiffness_ratios: np.ndarray
    density_kg_m3: float
    mach: float

    @property
    def flutter(self) -> FlutterCrossing | None:
        return self.pk.flutter

    def summary(self) -> dict:
        f = self.flutter
        ss_on = [c for c in self.statespace if c.onset]
        return {
            "flutter_speed_m_s": None if f is None else f.speed_m_s,
            "flutter_frequency_hz": None if f is None else f.frequency_hz,
            "statespace_flutter_speed_m_s": ss_on[0].speed_m_s if ss_on else None,
            "statespace_flutter_frequency_hz": ss_on[0].frequency_hz if ss_on else None,
            "crossings": [c.__dict__ for c in self.pk.crossings],
            "stiffness_ratios": self.stiffness_ratios.tolist(), "density_kg_m3": self.density_kg_m3,
            "mach": self.mach, "vg_table": self.pk.table(),
        }


def flutter_analysis(model: ModalModel, speeds_m_s=None, density_kg_m3: float | None = None,
                     mach: float | None = None, hinge_stiffness_factor: float | dict = 1.0,
                     n_lags: int = DEFAULT_N_LAGS) -> FlutterStudy:
    """p-k flutter (V-g, V-f) with every hinge at ``hinge_stiffness_factor`` × nominal.

    ``speeds_m_s`` defaults to 60 speeds over ``model.meta["speed_range_m_s"]``.
    """
    rho = default_density(model, density_kg_m3)
    check_flight_condition(rho, 0.0)
    if speeds_m_s is None:
        lo, hi = model.meta.get("speed_range_m_s", [0.0, 100.0])
        speeds_m_s = np.linspace(max(lo, 0.02 * hi), hi, 60)
    speeds_m_s = check_speeds(speeds_m_s)
    ratios = model.stiffness_ratios(hinge_stiffness_factor)
    mach = float(model.gaf.mach[0]) if mach is None else float(mach)
    rfa = prepare_rfa(model, mach, n_lags)
    pk = pk_flutter(model, rho, speeds_m_s, mach=mach, stiffness_ratios=ratios, rfa=rfa)
    ss = statespace_flutter(model, rfa, rho, speeds_m_s, ratios)
    return FlutterStudy(pk=pk, statespace=ss, stiffness_ratios=ratios, density_kg_m3=rho, mach=mach)


def flutter_path_analysis(model: ModalModel, densities_kg_m3, speeds_m_s, mach: float | None = None,
                          hinge_stiffness_factor: float | dict = 1.0, n_lags: int = DEFAULT_N_LAGS,
                          max_step_m_s: float | None = None) -> PkPathResult:
    """p-k flutter along a path of flight points (ρ_i, V_i) at one GAF Mach, every hinge at the factor × nominal.

    The roots and the crossing as :func:`solver.pk_path.pk_flutter_path` (Nastran's PKNL: g interpolated
    linearly between the two path points that bracket g = 0, and density, speed, dynamic pressure and
    frequency with it); Q above the tabulated k from the Roger fit, as in :func:`flutter_analysis`.

    Parameters
    ----------
    densities_kg_m3 : float or (n,) array  [kg/m³] (a scalar: a constant-density path)
    speeds_m_s : (n,) array  [m/s], the path's order
    mach : float, optional  tabulated GAF Mach (default the first)
    hinge_stiffness_factor : float or {element: factor}
    """
    ratios = model.stiffness_ratios(hinge_stiffness_factor)
    mach = float(model.gaf.mach[0]) if mach is None else float(mach)
    rfa = prepare_rfa(model, mach, n_lags)
    return pk_flutter_path(model, densities_kg_m3, speeds_m_s, mach=mach, stiffness_ratios=ratios, rfa=rfa,
                           max_step_m_s=max_step_m_s)


@dataclass
class DfCurve:
    """Describing-function LCO amplitudes over flight conditions for one element.

    ``density_kg_m3`` [kg/m³] is the density of every point, or ``None``
    when the points have different densities (matched flight points: each
    :class:`~solver.describing_function.DfPoint` carries its own density and
    GAF Mach).
    """

    element: str
    freeplay_rad: float
    density_kg_m3: float | None
    points: list = field(default_factory=list)

    def stable_points(self) -> list[DfPoint]:
        return [p for p in self.points if p.stable]

    def summary(self) -> dict:
        return {
            "element": self.element, "freeplay_deg": float(np.rad2deg(self.freeplay_rad)),
            "density_kg_m3": self.density_kg_m3,
            "points": [{"speed_m_s": p.speed_m_s, "density_kg_m3": p.density_kg_m3, "gaf_mach": p.gaf_mach,
                        "stiffness_ratio": p.stiffness_ratio, "element_ratio": p.element_ratio,
                        "amplitude_deg": float(np.rad2deg(p.amplitude_rad)), "frequency_hz": p.frequency_hz,
                        "stable": p.stable} for p in self.points],
        }


def _df_points_arg(points, mach: float | None) -> list[tuple[float, float, float | None]]:
    """``points`` of :func:`describing_function_curve` as checked (speed, density, GAF Mach) triples."""
    out = []
    for i, p in enumerate(points):
        p = tuple(p)
        if len(p) not in (2, 3):
            raise ValueError(f"points[{i}] must be (speed_m_s, density_kg_m3) or (speed_m_s, density_kg_m3, "
                             f"gaf_mach), got {p!r}")
        try:
            v, rho = float(p[0]), float(p[1])
            m = mach if len(p) == 2 or p[2] is None else float(p[2])
        except (TypeError, ValueError):
            raise ValueError(f"points[{i}] must hold numbers (speed [m/s], density [kg/m^3], Mach), "
                             f"got {p!r}") from None
        try:
            check_flight_condition(rho, v)
        except ValueError as exc:
            raise ValueError(f"points[{i}]: {exc}") from None
        out.append((v, rho, m))
    if not out:
        raise ValueError("points must hold at least one (speed_m_s, density_kg_m3) flight point")
    return out


def describing_function_curve(model: ModalModel, speeds_m_s=None, density_kg_m3: float | None = None,
                              freeplay_rad: float | None = None, element: str | None = None,
                              mach: float | None = None, n_lags: int = DEFAULT_N_LAGS,
                              points=None) -> DfCurve:
    """Describing-function LCO amplitudes, all branches (methodology §9).

    Parameters
    ----------
    model : ModalModel
    speeds_m_s : array_like, optional
        Airspeeds [m/s] at one density (default 80 speeds over
        ``model.meta["speed_range_m_s"]``).
    density_kg_m3 : float, optional
        Density of ``speeds_m_s`` (default ``model.meta["density_kg_m3"]``).
    freeplay_rad : float, optional
        δ0 [rad] of the amplitudes (default the element's); the critical
        stiffness ratios do not depend on it.
    element : str, optional
        The studied element (default the first); the others stay at nominal
        stiffness.
    mach : float, optional
        GAF Mach (default the first tabulated).
    points : sequence of (speed_m_s, density_kg_m3) or (speed_m_s, density_kg_m3, gaf_mach), optional
        Flight points instead of ``speeds_m_s`` at one density, e.g. matched
        points V = M a(h), ρ = ρ(h) of an aircraft; a third entry is that
        point's GAF Mach (default ``mach``).  Not together with
        ``speeds_m_s`` or ``density_kg_m3``.

    Returns
    -------
    DfCurve
        Points in the order of the speeds (or ``points``), ascending in the
        stiffness ratio at each.  Cost: one eigendecomposition per point plus
        one Roger fit per GAF Mach (cached).
    """
    if not model.elements:
        raise ValueError("the describing function needs a model with a nonlinear element")
    names = [e.name for e in model.elements]
    if element is not None and element not in names:
        raise ValueError(f"element {element!r} is not a nonlinear element of this model; available: {names}")
    idx = 0 if element is None else names.index(element)
    d0 = model.elements[idx].freeplay_rad if freeplay_rad is None else float(freeplay_rad)
    if not (np.isfinite(d0) and d0 > 0):
        raise ValueError(f"freeplay (half gap) must be > 0, got {d0:g} rad ({np.rad2deg(d0):g} deg)"
                         + (f": element {names[idx]!r} of this model has none; give one" if freeplay_rad is None
                            else ""))
    mach = float(model.gaf.mach[0]) if mach is None else float(mach)
    if points is not None:
        if speeds_m_s is not None or density_kg_m3 is not None:
            raise ValueError("give either points=[(speed_m_s, density_kg_m3), ...] or speeds_m_s with "
                             "density_kg_m3, not both")
        cond = _df_points_arg(points, mach)
    else:
        rho = default_density(model, density_kg_m3)
        check_flight_condition(rho, 0.0)
        if speeds_m_s is None:
            lo, hi = model.meta.get("speed_range_m_s", [0.0, 100.0])
            speeds_m_s = np.linspace(max(lo, 0.02 * hi), hi, 80)
        speeds_m_s = check_speeds(speeds_m_s, sweep=False)
        cond = [(float(v), rho, mach) for v in np.atleast_1d(np.asarray(speeds_m_s, float))]
        for v, _, _ in cond:
            check_flight_condition(rho, v)
    by_mach: dict[float, list[int]] = {}
    for i, (_, _, m) in enumerate(cond):
        by_mach.setdefault(m, []).append(i)
    per_point: list[list[DfPoint]] = [[] for _ in cond]
    for m, ii in by_mach.items():
        rfa = prepare_rfa(model, m, n_lags)
        pts = df_lco(model, rfa, [cond[i][1] for i in ii], [cond[i][0] for i in ii], idx, d0)
        slot = {(cond[i][0], cond[i][1]): i for i in ii}
        for p in pts:
            per_point[slot[(p.speed_m_s, p.density_kg_m3)]].append(p)
    rhos = {c[1] for c in cond}
    return DfCurve(element=names[idx], freeplay_rad=d0, density_kg_m3=rhos.pop() if len(rhos) == 1 else None,
                   points=[p for pp in per_point for p in pp])
