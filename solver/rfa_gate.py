"""The RFA gate: is the state space the time domain integrates the flutter answer p-k gives? (issue 15)

For one Mach number the rational approximation (any
:class:`~solver.rfa.RationalAero`: Roger or minimum-state) is checked against
p-k on the tabulated GAFs (:func:`solver.pk.pk_flutter`) over a speed grid
(default: 60 speeds over ``model.meta["speed_range_m_s"]`` as
:func:`solver.study.flutter_analysis`), for the nominal system and for each
nonlinear element at zero stiffness (the others nominal; the Kholodar
criterion: LCO can exist where the system with the element free flutters):

(and, by default, each element at 0.25 and 0.5 of its stiffness: the
equivalent stiffnesses an LCO passes through, :data:`GATE_ELEMENT_RATIOS`):

* the first flutter onset (speed and frequency) of the state space within
  ``tolerance`` (2 %) of p-k's, or neither flutters in the range;
* no instability of the state space where p-k is stable (a grid speed where
  the state space is unstable, p-k is not and no p-k crossing is within
  ``tolerance``) up to the top of the range;
* no unstable state-space root above the band (damping g = 2 Re λ/|λ| >
  :data:`G_NOISE`) that p-k does not have: p-k's roots there are carried, not
  compared in detail, so an unstable p-k branch above the band within
  :data:`OUT_OF_BAND_TOLERANCE` (10 %) in frequency and speed explains it; the
  time domain integrates every root and would diverge (a flutter-band-weighted
  Roger fit of vla-actuator at Mach 0.7 had a 2 kHz root at +55 1/s that p-k
  does not have).  For a model with an envelope this is checked at the speeds
  the table serves (:func:`served_speed_range`: the matched points of the
  flight Mach numbers nearest to it, ÷ and × :data:`GATE_SPEED_MARGIN`), where
  its time histories are run; below them (e.g. 20-130 m/s on the Mach 0.7
  table, 140-260 Hz roots of every Roger fit) no time history is run.

A p-k onset that no grid speed shows unstable (onset and return to stable
between two grid speeds) is confirmed by p-k on :data:`N_REFINE` speeds over
the neighbouring grid intervals before it counts; one the refinement does not
reproduce is a branch-tracking artefact of the grid and is dropped (listed in
the case's ``pk_unconfirmed_m_s``).

Both analyses count only roots up to ``max_frequency_hz`` (default
``model.meta["cutoff_hz"]``, the band the modal basis is meant for; ∞
otherwise); real roots (divergence, aerodynamic lag roots) always count.
The state-space boundary is the largest real part of the in-band
eigenvalues of the state matrix (:meth:`solver.statespace.StateSpace.matrix`),
bisection-refined as :func:`solver.pk.statespace_flutter` (which has no band).
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .model import ModalModel, check_finite
from .pk import PkResult, pk_flutter  # noqa: F401  (PkResult: the pk_solver's result type)
from .rfa import RationalAero, default_lag_roots, fit_roger
from .statespace import assemble_state_space, check_flight_condition

__all__ = ["GATE_TOLERANCE", "GATE_ELEMENT_RATIOS", "GateCase", "MachCheck", "RfaCheck", "RfaGateError", "PkReference",
           "gate_speeds", "served_speed_range", "gate_cases", "pk_reference", "gate_fit", "fit_description",
           "fit_fingerprint", "model_fingerprint", "OUT_OF_BAND_TOLERANCE"]

GATE_TOLERANCE = 0.02       #: relative tolerance on flutter speed and frequency
#: stiffness ratios of each element checked besides nominal: free (the Kholodar criterion) and two of the
#: equivalent stiffnesses an LCO passes through (on the airfoil a fit that passes at 0 alone, 2 minimum-state
#: states with 10 % fit error, gives an LCO at 7.5 m/s where every better fit decays; bench/rfa_fits.py)
GATE_ELEMENT_RATIOS = (0.0, 0.25, 0.5)
G_NOISE = 1e-8              #: |g| at or below this counts as neutral (solver.pk's rounding level)
N_SPEEDS = 60
FREQUENCY_FLOOR_HZ = 1e-3   #: frequencies below this compare absolutely (a divergence is a 0 Hz root)
N_REFINE = 41               #: speeds of the refined p-k that confirms an onset no grid speed shows unstable
#: relative frequency and speed within which an unstable p-k branch above the band explains an unstable
#: state-space root there (those roots are carried, not compared to GATE_TOLERANCE)
OUT_OF_BAND_TOLERANCE = 0.1


GATE_SPEED_MARGIN = 1.2      #: envelope models: checked up to this × the fastest matched speed a table serves


def gate_speeds(model: ModalModel, n: int = N_SPEEDS, mach: float | None = None) -> np.ndarray:
    """``n`` speeds [m/s] the gate checks at the tabulated Mach ``mach``.

    Default: over ``model.meta["speed_range_m_s"]`` (default 0-100), from 2 % of the top.  A model with
    a Mach/altitude envelope (``meta["envelope"]``, the aircraft) uses the GAFs of Mach ``mach`` at the
    matched points whose flight Mach is nearest to it (ties: the higher table); the gate then checks up
    to :data:`GATE_SPEED_MARGIN` × the fastest of them — the highest flight Mach the table serves at the
    envelope's lowest altitude (the most critical dynamic pressure, at the model's density) — instead
    of the model-wide range, in which the table of a low Mach is asked about speeds it never flies at.
    """
    lo, hi = model.meta.get("speed_range_m_s", [0.0, 100.0])
    env = model.meta.get("envelope")
    if mach is not None and isinstance(env, dict):
        served = _served_machs(model, float(mach), env)
        if served is not None:
            from .atmosphere import ft_to_m, matched_point
            alt_ft = min(float(x[1]) for x in env["boundary"]) if env.get("boundary") else \
                float((env.get("altitude_ft") or [0.0])[0])
            v_top, _ = matched_point(served[1], float(ft_to_m(alt_ft)))
            hi = GATE_SPEED_MARGIN * v_top
    return np.linspace(max(lo, 0.02 * hi), hi, n)


def served_speed_range(model: ModalModel, mach: float) -> tuple[float, float] | None:
    """(lowest / :data:`GATE_SPEED_MARGIN`, highest × :data:`GATE_SPEED_MARGIN`) matched speed [m/s] of the
    envelope points whose nearest tabulated Mach is ``mach``: the speeds at which time histories on this table
    are run (lowest: the lowest served flight Mach at the envelope's top altitude, the smallest speed of sound;
    highest as :func:`gate_speeds`).  ``None`` for a model without an envelope or a table no point uses."""
    env = model.meta.get("envelope")
    if not isinstance(env, dict):
        return None
    served = _served_machs(model, float(mach), env)
    if served is None:
        return None
    from .atmosphere import ft_to_m, matched_point
    alts = [float(x[1]) for x in env["boundary"]] if env.get("boundary") else \
        [float(x) for x in (env.get("altitude_ft") or [0.0])]
    v_lo, _ = matched_point(served[0], float(ft_to_m(max(alts))))
    v_hi, _ = matched_point(served[1], float(ft_to_m(min(alts))))
    return v_lo / GATE_SPEED_MARGIN, v_hi * GATE_SPEED_MARGIN


def _served_machs(model: ModalModel, mach: float, env: dict) -> tuple[float, float] | None:
    """(lowest, highest) flight Mach of the envelope whose nearest tabulated Mach is ``mach`` (None if none)."""
    tab = sorted(float(x) for x in np.atleast_1d(model.gaf.mach))
    if env.get("mach"):
        m_lo, m_hi = (float(x) for x in env["mach"])
    elif env.get("boundary"):
        b = np.asarray(env["boundary"], float)
        m_lo, m_hi = float(b[:, 0].min()), float(b[:, 0].max())
    else:
        return None
    i = int(np.argmin(np.abs(np.asarray(tab) - mach)))
    lower = m_lo if i == 0 else max(m_lo, 0.5 * (tab[i - 1] + tab[i]))            # the midpoint goes up
    upper = m_hi if i == len(tab) - 1 else min(m_hi, 0.5 * (tab[i] + tab[i + 1]) - 1e-9)
    return (lower, upper) if upper >= lower else None


def gate_cases(model: ModalModel, element_ratios=GATE_ELEMENT_RATIOS) -> list[tuple[str, np.ndarray]]:
    """(name, stiffness ratios) of the gate: ``"nominal"``, then for each element and each ratio of
    ``element_ratios`` (default :data:`GATE_ELEMENT_RATIOS`; 0 is ``"<element> free"``, other values
    ``"<element> at 0.25"``) that element at that stiffness ratio, the others nominal."""
    ne = len(model.elements)
    out = [("nominal", np.ones(ne))]
    for i, e in enumerate(model.elements):
        for fs in element_ratios:
            fs = float(fs)
            if not (np.isfinite(fs) and 0 <= fs < 1):
                raise ValueError(f"element_ratios must be in [0, 1), got {fs}")
            r = np.ones(ne)
            r[i] = fs
            out.append((f"{e.name} free" if fs == 0 else f"{e.name} at {fs:g}", r))
    return out


def fit_description(fit: RationalAero) -> dict:
    """``{"method", "n_lags", "aero_states", "lag_roots"}`` of a Roger or minimum-state fit."""
    method = "minimum-state" if type(fit).__name__ == "MinimumStateRFA" else "roger"
    return {"method": method, "n_lags": int(fit.lag_roots.size), "aero_states": int(fit.n_aero_states),
            "lag_roots": [float(b) for b in fit.lag_roots]}


@dataclass
class PkReference:
    """p-k on the tables for one case: first in-band onset and the in-band instability on the grid."""

    speeds_m_s: np.ndarray
    flutter_speed_m_s: float | None
    flutter_frequency_hz: float | None
    unstable: np.ndarray                  #: (nv,) bool, an in-band branch with g > 0 at each grid speed
    crossing_speeds_m_s: np.ndarray       #: every in-band damping crossing (onset or not), unconfirmed ones aside
    unconfirmed_m_s: list = field(default_factory=list)   #: onsets a refined p-k did not reproduce (dropped)
    #: (n_branches, nv) frequency [Hz] of each branch above the band where it has g > 0, NaN elsewhere (carried by
    #: p-k, not compared in detail)
    unstable_out_of_band_hz: np.ndarray | None = None


@dataclass
class GateCase:
    """One case of the gate (nominal, or one element free) at one Mach."""

    name: str
    stiffness_ratios: list
    pk_speed_m_s: float | None
    pk_frequency_hz: float | None
    ss_speed_m_s: float | None
    ss_frequency_hz: float | None
    d_speed: float | None                 #: ss / pk − 1 (None unless both flutter)
    d_frequency: float | None
    spurious_speed_m_s: float | None      #: lowest grid speed where only the state space is unstable
    passed: bool
    failure: str | None = None
    pk_unconfirmed_m_s: list = field(default_factory=list)   #: p-k onsets dropped by the refinement
    #: [speed m/s, frequency Hz] of the first unstable state-space root above the band where p-k is stable there
    out_of_band: list | None = None

    def summary(self) -> dict:
        return dict(self.__dict__)


@dataclass
class MachCheck:
    """The gate of one fit at one Mach: its cases and the verdict."""

    mach: float
    method: str
    n_lags: int
    aero_states: int
    max_error: float
    rms_error: float
    cases: list
    tolerance: float
    density_kg_m3: float
    speed_range_m_s: tuple
    max_frequency_hz: float
    tried: list = field(default_factory=list)     #: candidates tried before this one by a selection
    accepted: bool = False                        #: used although it failed (``accept=True``)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.cases)

    @property
    def failure_message(self) -> str | None:
        """What failed, at which Mach, and what to try; None when passed."""
        bad = [c for c in self.cases if not c.passed]
        if not bad:
            return None
        fit = f"{self.method} fit ({self.n_lags} lags, {self.aero_states} aerodynamic states)"
        what = "; ".join(f"{c.name}: {c.failure}" for c in bad)
        tried = ""
        if self.tried:
            tried = (f" No fit tried passes ({len(self.tried) + 1} fits: Roger with optimised lags and minimum-state); "
                     f"the one with the fewest failed cases is shown.")
        return (f"RFA gate failed at Mach {self.mach:g} with the {fit}, max fit error {self.max_error:.1%}: {what}."
                f"{tried} Try fit='auto' (more lag roots or a minimum-state fit), a GAF table with more reduced "
                f"frequencies near the flutter frequency, or accept the fit explicitly (accept=True, --accept-rfa).")

    @property
    def brief_message(self) -> str | None:
        """One line for a refused run: the Mach, the first failed check, what to try; None when passed."""
        bad = [c for c in self.cases if not c.passed]
        if not bad:
            return None
        more = f" (and {len(bad) - 1} more failed case{'s' if len(bad) > 2 else ''})" if len(bad) > 1 else ""
        tried = f"; {len(self.tried) + 1} fits tried, none passes" if self.tried else ""
        return (f"RFA gate failed at Mach {self.mach:g}: {bad[0].name}: {bad[0].failure}{more} "
                f"[{self.method} fit, {self.aero_states} aerodynamic states, max fit error {self.max_error:.1%}"
                f"{tried}]. The time domain would not reproduce p-k here: try a GAF table with more reduced "
                f"frequencies near the flutter frequency, or run anyway with --accept-rfa (Python: "
                f"accept_rfa=True), the result then carries the failed check; details: freeplay rfa-check "
                f"--mach {self.mach:g} --fit auto")

    def summary(self) -> dict:
        return {"mach": self.mach, "method": self.method, "n_lags": self.n_lags, "aero_states": self.aero_states,
                "max_error": self.max_error, "rms_error": self.rms_error, "passed": self.passed,
                "accepted": self.accepted, "tolerance": self.tolerance, "density_kg_m3": self.density_kg_m3,
                "speed_range_m_s": list(self.speed_range_m_s),
                "max_frequency_hz": None if not np.isfinite(self.max_frequency_hz) else self.max_frequency_hz,
                "cases": [c.summary() for c in self.cases], "failure": self.failure_message,
                "tried": list(self.tried)}


@dataclass
class RfaCheck:
    """The gate over one or more Mach numbers of a model (JSON: :meth:`summary`, the ``rfa_check`` block)."""

    model: str
    machs: list

    @property
    def passed(self) -> bool:
        return all(m.passed for m in self.machs)

    @property
    def failure_message(self) -> str | None:
        msgs = [m.failure_message for m in self.machs if not m.passed]
        return " ".join(msgs) if msgs else None

    @property
    def brief_message(self) -> str | None:
        """:attr:`MachCheck.brief_message` of the first failed Mach (None when passed)."""
        msgs = [m.brief_message for m in self.machs if not m.passed]
        return msgs[0] if msgs else None

    def summary(self) -> dict:
        return {"model": self.model, "passed": self.passed, "failure": self.failure_message,
                "machs": [m.summary() for m in self.machs]}


class RfaGateError(ValueError):
    """Raised when an RFA fails the gate and was not accepted; ``check`` is the :class:`RfaCheck`.

    The message is one line (:attr:`RfaCheck.brief_message`); ``check.failure_message`` has every case."""

    def __init__(self, check: RfaCheck):
        self.check = check
        super().__init__(check.brief_message)


def _band(model: ModalModel, max_frequency_hz) -> float:
    f = model.meta.get("cutoff_hz", np.inf) if max_frequency_hz is None else max_frequency_hz
    f = float(f)
    if not f > 0:
        raise ValueError(f"max_frequency_hz must be > 0 Hz (or inf), got {max_frequency_hz}")
    return f


_PK_CACHE: dict[tuple, PkReference] = {}


def _fingerprint(model: ModalModel) -> str:
    h = hashlib.sha1()
    for a in (model.gaf.k, model.gaf.q, model.gm, model.gc, model.gk_free, np.float64(model.gaf.ref_chord_m)):
        h.update(np.ascontiguousarray(a).tobytes())
    for e in model.elements:
        h.update(e.name.encode())
        h.update(np.ascontiguousarray(e.gk).tobytes())
    return h.hexdigest()


def fit_fingerprint(fit: RationalAero) -> str:
    """Hash of a fit's matrices and roots (what the state space and Q(ik) depend on)."""
    h = hashlib.sha1()
    for a in (*fit.quasi_steady(), *fit.lag_realisation(), np.float64(fit.ref_chord_m), np.float64(fit.mach)):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def model_fingerprint(model: ModalModel) -> str:
    """Hash of what the gate depends on: the GAF table, the structural matrices and the elements."""
    return _fingerprint(model)


def pk_reference(model: ModalModel, mach: float, density: float, speeds, ratios,
                 max_frequency_hz: float | None = None, extrapolation: RationalAero | None = None,
                 pk_solver=None) -> PkReference:
    """p-k (:func:`solver.pk.pk_flutter`) on the tables at ``mach`` for one case, in-band; cached.

    ``extrapolation``: the fit supplying Q above the last tabulated k (default the Roger fit of 4
    geometric lags, :func:`solver.study.prepare_rfa`'s default), the same for every fit checked.
    ``pk_solver``: a function with :func:`solver.pk.pk_flutter`'s signature returning a
    :class:`solver.pk.PkResult` (default :func:`solver.pk.pk_flutter`, the batched p-k).
    """
    speeds = np.asarray(speeds, float)
    ratios = np.asarray(ratios, float)
    fmax = _band(model, max_frequency_hz)
    key = (_fingerprint(model), float(mach), float(density), speeds.tobytes(), ratios.tobytes(), fmax,
           None if extrapolation is None else fit_fingerprint(extrapolation),
           None if pk_solver is None else f"{pk_solver.__module__}.{pk_solver.__qualname__}")
    if key in _PK_CACHE:
        return _PK_CACHE[key]
    if extrapolation is None:
        k = model.gaf.k
        extrapolation = fit_roger(k, model.gaf.at_mach(mach), default_lag_roots(k, 4), model.gaf.ref_chord_m, mach)
    pk = (pk_flutter if pk_solver is None else pk_solver)(model, density, speeds, mach=mach, stiffness_ratios=ratios,
                                                          rfa=extrapolation)
    band = pk.frequency_hz <= fmax
    unstable = np.any((pk.damping_g > G_NOISE) & band, axis=0)
    cr = [c for c in pk.crossings if c.frequency_hz <= fmax]
    # an onset whose instability no grid speed shows (it returns to stable before the next grid speed) is
    # checked by p-k on a refined grid over the neighbouring grid intervals: a branch-tracking artefact of the
    # grid (on vla-bush Mach 0.9 an onset/return pair 0.9 m/s apart that 120 speeds over 300-367 m/s do not
    # find) is dropped, a real narrow instability is kept with the refined crossing
    solver = pk_flutter if pk_solver is None else pk_solver
    ons, dropped = [], []
    for c in (c for c in cr if c.onset):
        i = int(np.clip(np.searchsorted(speeds, c.speed_m_s), 1, speeds.size - 1))
        if unstable[i - 1] or unstable[i]:          # the grid sees it (p-k refines the crossing itself)
            ons.append(c)
            continue
        fine = np.linspace(speeds[max(i - 2, 0)], speeds[min(i + 1, speeds.size - 1)], N_REFINE)
        pf = solver(model, density, fine, mach=mach, stiffness_ratios=ratios, rfa=extrapolation)
        fb = pf.frequency_hz <= fmax
        if np.any((pf.damping_g > G_NOISE) & fb):
            ons.extend([x for x in pf.crossings if x.onset and x.frequency_hz <= fmax] or [c])
        else:
            dropped.append(float(c.speed_m_s))
    ons.sort(key=lambda x: x.speed_m_s)
    cr = [c for c in cr if not any(abs(c.speed_m_s - v) <= 1e-12 * max(v, 1.0) for v in dropped)]
    # a crossing whose onset was dropped: its return to stable is dropped with it (the next crossing above)
    for v in dropped:
        later = [c for c in cr if not c.onset and c.speed_m_s > v]
        if later:
            cr.remove(min(later, key=lambda x: x.speed_m_s))
    vf, ff = (ons[0].speed_m_s, ons[0].frequency_hz) if ons else (None, None)
    if unstable[0]:
        j = int(np.argmax(np.where(band[:, 0], pk.damping_g[:, 0], -np.inf)))
        vf, ff = float(speeds[0]), float(pk.frequency_hz[j, 0])
    ref = PkReference(speeds_m_s=speeds, flutter_speed_m_s=vf, flutter_frequency_hz=ff, unstable=unstable,
                      crossing_speeds_m_s=np.array([c.speed_m_s for c in cr]), unconfirmed_m_s=dropped,
                      unstable_out_of_band_hz=np.where((pk.damping_g > G_NOISE) & ~band, pk.frequency_hz, np.nan))
    if len(_PK_CACHE) > 512:
        _PK_CACHE.clear()
    _PK_CACHE[key] = ref
    return ref


def _growth(model, fit, density, v, ratios, fmax, out_of_band: bool = False):
    """Largest real part [1/s] of the in-band eigenvalues of the state matrix and its frequency [Hz]; with
    ``out_of_band`` also the frequencies [Hz] of the roots above the band whose damping g = 2 Re/|λ| exceeds
    :data:`G_NOISE` (an array, empty when every out-of-band root is stable)."""
    lam = np.linalg.eigvals(assemble_state_space(model, fit, density, v).matrix(ratios))
    inband = np.abs(lam.imag) / (2 * np.pi) <= fmax
    lin = lam[inband]
    i = int(np.argmax(lin.real))
    res = (float(lin[i].real), float(abs(lin[i].imag) / (2 * np.pi)))
    if not out_of_band:
        return res
    lo = lam[~inband]
    lo = lo[(2 * lo.real > G_NOISE * np.abs(lo)) & (lo.imag >= 0)]
    return res, np.abs(lo.imag) / (2 * np.pi)


def _statespace_scan(model, fit, density, speeds, ratios, fmax):
    """(unstable (nv,) bool, first onset (speed, frequency) or None, per grid speed the frequencies [Hz] of the
    unstable roots above the band) of the state space: the time domain integrates every root, the band only
    limits what is compared in detail with p-k."""
    both = [_growth(model, fit, density, v, ratios, fmax, out_of_band=True) for v in speeds]
    gr = np.array([b[0] for b in both])
    oob = [b[1] for b in both]
    unstable = gr[:, 0] > 0
    return (*_first_onset(model, fit, density, speeds, ratios, fmax, gr, unstable), oob)


def _first_onset(model, fit, density, speeds, ratios, fmax, gr, unstable):
    if unstable[0]:
        return unstable, (float(speeds[0]), float(gr[0, 1]))
    for i in range(speeds.size - 1):
        if not unstable[i] and unstable[i + 1]:
            def fun(vv):
                return _growth(model, fit, density, vv, ratios, fmax)[0]
            try:
                vc = brentq(fun, speeds[i], speeds[i + 1], xtol=1e-9 * speeds[i + 1])
            except ValueError:
                vc = speeds[i + 1]
            # the frequency just above the onset (at vc itself the root may tie with a neutral one)
            return unstable, (float(vc), _growth(model, fit, density, min(vc * (1 + 1e-7), speeds[i + 1]),
                                                 ratios, fmax)[1])
    return unstable, None


def _judge(name, ratios, ref: PkReference, ss_unstable, ss_onset, speeds, tol, oob=None, fmax=np.inf,
           oob_range=None) -> GateCase:
    vs, fs = ss_onset if ss_onset is not None else (None, None)
    vp, fp = ref.flutter_speed_m_s, ref.flutter_frequency_hz
    dv = df = None
    failures = []
    if vp is not None and vs is not None:
        # frequency relative to p-k's, floored at FREQUENCY_FLOOR_HZ: a static divergence (both real roots,
        # "0 Hz") agrees, it is not -100 % apart
        dv, df = vs / vp - 1.0, (fs - fp) / max(fp, FREQUENCY_FLOOR_HZ)
        if abs(dv) > tol:
            failures.append(f"state-space flutter speed {vs:.4g} m/s is {dv:+.1%} from p-k's {vp:.4g} m/s "
                            f"(limit ±{tol:.0%})")
        if abs(df) > tol:
            failures.append(f"state-space flutter frequency {fs:.4g} Hz is {df:+.1%} from p-k's {fp:.4g} Hz "
                            f"(limit ±{tol:.0%})")
    elif vp is not None:
        failures.append(f"p-k flutters at {vp:.4g} m/s ({fp:.4g} Hz), the state space is stable up to "
                        f"{speeds[-1]:.4g} m/s")
    # an instability of the state space that p-k does not have (within tol of a p-k crossing it is the same one)
    spurious = None
    for i in np.flatnonzero(ss_unstable & ~ref.unstable):
        v = speeds[i]
        near = ref.crossing_speeds_m_s
        if near.size and np.min(np.abs(near - v) / near) <= tol:
            continue
        if vp is not None and abs(v / vp - 1.0) <= tol:
            continue
        spurious = float(v)
        break
    if spurious is not None:
        at = f" (first state-space onset {vs:.4g} m/s, {fs:.4g} Hz)" if vs is not None and vs <= spurious else ""
        failures.append(f"the state space is unstable at {spurious:.4g} m/s{at} where p-k is stable "
                        f"(spurious instability below the top of the range, {speeds[-1]:.4g} m/s)")
    # an unstable root above the band that p-k does not have: p-k's roots there are carried, not compared in
    # detail, so an out-of-band instability of p-k within OUT_OF_BAND_TOLERANCE in frequency and speed explains it;
    # one p-k does not have makes every time history diverge
    first_oob = None
    pk_hz = ref.unstable_out_of_band_hz
    for i, freqs in enumerate(oob or []):
        if oob_range is not None and not oob_range[0] <= speeds[i] <= oob_range[1]:
            continue
        for f in freqs:
            win = np.abs(speeds / speeds[i] - 1.0) <= OUT_OF_BAND_TOLERANCE
            cand = pk_hz[:, win] if pk_hz is not None else np.empty(0)
            if not np.any(np.abs(cand[np.isfinite(cand)] - f) <= OUT_OF_BAND_TOLERANCE * f):
                first_oob = [float(speeds[i]), float(f)]
                break
        if first_oob is not None:
            break
    if first_oob is not None:
        failures.append(f"the state space has an unstable root at {first_oob[1]:.4g} Hz at {first_oob[0]:.4g} m/s, "
                        f"above the {fmax:.4g} Hz band, which p-k does not have there (the time domain integrates "
                        f"every root: it would diverge)")
    return GateCase(name=name, stiffness_ratios=[float(r) for r in ratios], pk_speed_m_s=vp, pk_frequency_hz=fp,
                    ss_speed_m_s=vs, ss_frequency_hz=fs, d_speed=dv, d_frequency=df, spurious_speed_m_s=spurious,
                    passed=not failures, failure="; ".join(failures) or None,
                    pk_unconfirmed_m_s=list(ref.unconfirmed_m_s),
                    out_of_band=first_oob)


def gate_fit(model: ModalModel, fit: RationalAero, mach: float | None = None, density: float | None = None,
             speeds=None, tolerance: float = GATE_TOLERANCE, max_frequency_hz: float | None = None,
             extrapolation: RationalAero | None = None, stop_at_first_failure: bool = False,
             pk_solver=None, element_ratios=GATE_ELEMENT_RATIOS) -> MachCheck:
    """Check one fit at one Mach against p-k (module docstring); returns the :class:`MachCheck`.

    Parameters
    ----------
    model : ModalModel
    fit : RationalAero  the fit of ``model.gaf`` at ``mach`` (Roger or minimum-state)
    mach : float, optional  (default ``fit.mach``)
    density : float, optional  [kg/m³] (default ``model.meta["density_kg_m3"]``)
    speeds : array, optional  increasing speeds > 0 [m/s] (default :func:`gate_speeds`)
    tolerance : float  relative tolerance on flutter speed and frequency, in (0, 1)
    max_frequency_hz : float, optional  band of the roots that count (default ``model.meta["cutoff_hz"]`` or ∞)
    extrapolation : RationalAero, optional  Q above the table for p-k (see :func:`pk_reference`)
    pk_solver : callable, optional  the p-k (see :func:`pk_reference`; default :func:`solver.pk.pk_flutter`)
    element_ratios : stiffness ratios of each element checked besides nominal (default
        :data:`GATE_ELEMENT_RATIOS` = (0, 0.25, 0.5): each element free, the Kholodar criterion, and
        the flutter boundary at two equivalent stiffnesses an LCO passes through; (0,) is the
        Kholodar criterion alone; :func:`gate_cases`)
    stop_at_first_failure : bool  skip the remaining cases once one fails (a selection's shortcut)
    """
    mach = float(fit.mach if mach is None else mach)
    if density is None:
        if "density_kg_m3" not in model.meta:
            raise ValueError("density is required for this model (no density_kg_m3 in its meta)")
        density = float(model.meta["density_kg_m3"])
    check_flight_condition(density, 0.0)
    speeds = gate_speeds(model, mach=mach) if speeds is None else np.asarray(check_finite("speeds", speeds), float)
    if speeds.size < 2 or np.any(speeds <= 0) or np.any(np.diff(speeds) <= 0):
        raise ValueError("speeds must be at least two increasing airspeeds > 0 m/s")
    if not 0 < tolerance < 1:
        raise ValueError(f"tolerance must be in (0, 1), got {tolerance}")
    fmax = _band(model, max_frequency_hz)
    served = served_speed_range(model, mach)       # out-of-band roots: judged where time histories are run
    cases = []
    for name, ratios in gate_cases(model, element_ratios):
        ref = pk_reference(model, mach, density, speeds, ratios, fmax, extrapolation, pk_solver)
        unstable, onset, oob = _statespace_scan(model, fit, density, speeds, ratios, fmax)
        cases.append(_judge(name, ratios, ref, unstable, onset, speeds, tolerance, oob, fmax, served))
        if stop_at_first_failure and not cases[-1].passed:
            break
    desc = fit_description(fit)
    return MachCheck(mach=mach, method=desc["method"], n_lags=desc["n_lags"], aero_states=desc["aero_states"],
                     max_error=float(fit.max_error), rms_error=float(fit.rms_error), cases=cases,
                     tolerance=float(tolerance), density_kg_m3=float(density),
                     speed_range_m_s=(float(speeds[0]), float(speeds[-1])), max_frequency_hz=fmax)
