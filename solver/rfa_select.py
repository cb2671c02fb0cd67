"""A rational approximation that chooses itself: the fit with the fewest aerodynamic states that passes the gate.

Per Mach, the candidates are Roger fits with optimised lag roots
(:func:`solver.rfa.optimise_lag_roots`, weighted ``"per-k"``, roots a ratio 2
apart; n·N states) for N = 2 … 8 and minimum-state fits
(:func:`solver.rfa_minstate.fit_minimum_state`, A0 = Q(0), geometric roots;
m states) for m in :data:`MINSTATE_STATES` up to what the table supports.
They are tried in order of aerodynamic states (Roger first at a tie), each
checked by :func:`solver.rfa_gate.gate_fit` up to its first failed case; the
first that passes is the choice.  When none passes, the one that got furthest
through the cases (then the smallest |Δspeed|, |Δfrequency| where it failed)
is returned with its full check, ``passed`` False and the list of what was
tried.

When no candidate of the plan passes, a second family is tried before giving
up ("roger-flutter-band", fewest lags first): Roger fits whose equations at
k = 0 are weighted 10⁴ (A0 = Q(0) to rounding: the quasi-static stiffness
exact, which keeps a free surface's nearly-zero-frequency mode from a spurious
low-speed divergence) and whose equations at the tabulated k within a factor
:data:`BAND_RATIO` of the p-k flutter reduced frequencies of the gate's cases
(k_f = π f c / V) weighted :data:`BAND_WEIGHT` × the ``"per-k"`` weight, the
lag roots optimised with the same weights.  They are gated the same way; a
model whose plan passes never reaches them.  On vla-actuator Mach 0.7 (every
Roger and minimum-state candidate fails; best: Roger 5, elevator at 0.25
−2.18 % in flutter speed) Roger 5 of this family passes every case
(elevator at 0.25 −1.35 %, max fit error 3.9 %).
"""
from __future__ import annotations

import numpy as np

from .model import ModalModel
from .rfa import RationalAero, fit_roger, optimise_lag_roots
from .rfa_gate import GATE_ELEMENT_RATIOS, GATE_TOLERANCE, MachCheck, gate_fit
from .rfa_minstate import fit_minimum_state, minimum_state_max_states

__all__ = ["ROGER_LAGS", "MINSTATE_STATES", "BAND_RATIO", "BAND_WEIGHT", "candidate_plan", "make_candidate",
           "flutter_band_weights", "select_fit"]

ROGER_LAGS = (2, 3, 4, 5, 6, 7, 8)                                  #: Roger lag counts tried
MINSTATE_STATES = (2, 3, 4, 5, 6, 8, 10, 12, 14, 16, 20, 24)        #: minimum-state m tried (≤ the table's limit)
BAND_RATIO = 1.5        #: the flutter band: tabulated k within [min k_f / 1.5, max k_f · 1.5]
BAND_WEIGHT = 2.0       #: weight of the flutter band's equations relative to the "per-k" weight
_ZERO_WEIGHT = 1e4      #: weight of the k = 0 equations (A0 = Q(0) to ≈ 1e-9 relative)


def candidate_plan(n_modes: int, k, roger_lags=ROGER_LAGS, minstate_states=MINSTATE_STATES) -> list[tuple]:
    """[(aero_states, method, n)] in the order tried: fewest states first, Roger before minimum-state at a tie."""
    m_max = minimum_state_max_states(k)
    n_eq_lags = m_max          # a Roger fit needs N + 3 ≤ the real equations per element, the same bound
    plan = [(n_modes * n, "roger", n) for n in roger_lags if 1 <= n <= n_eq_lags]
    plan += [(m, "minimum-state", m) for m in minstate_states if 1 <= m <= m_max]
    return sorted(plan, key=lambda p: (p[0], p[1] != "roger", p[2]))


def make_candidate(model: ModalModel, mach: float, method: str, n: int, flutter_k=None) -> RationalAero:
    """The fit of one plan entry, or of the "roger-flutter-band" family with ``flutter_k`` (module docstring)."""
    k, q, c = model.gaf.k, model.gaf.at_mach(mach), model.gaf.ref_chord_m
    if method == "roger":
        return fit_roger(k, q, optimise_lag_roots(k, q, n), c, mach, weights="per-k")
    if method == "minimum-state":
        return fit_minimum_state(k, q, n, c, mach, exact_at_zero=bool(k[0] == 0))
    if method == "roger-flutter-band":
        if flutter_k is None:
            raise ValueError("method 'roger-flutter-band' needs flutter_k (the p-k flutter reduced frequencies)")
        w = flutter_band_weights(k, q, flutter_k)
        return fit_roger(k, q, optimise_lag_roots(k, q, n, weights=w), c, mach, weights=w)
    raise ValueError(f"method must be 'roger', 'minimum-state' or 'roger-flutter-band', got {method!r}")


def flutter_band_weights(k, q, flutter_k) -> np.ndarray:
    """Equation weights (nk,) of the "roger-flutter-band" fit: ``"per-k"`` (1 / max_ij |Q_ij(k)|), × 10⁴ at
    k = 0, × :data:`BAND_WEIGHT` at the tabulated k within a factor :data:`BAND_RATIO` of ``flutter_k``
    (reduced frequencies ωc/2V > 0 of p-k's flutter points)."""
    k = np.asarray(k, float)
    kf = np.asarray(flutter_k, float)
    if kf.size == 0 or not np.all(np.isfinite(kf) & (kf > 0)):
        raise ValueError(f"flutter_k must be one or more reduced frequencies > 0, got {kf.tolist()}")
    s = np.abs(np.asarray(q)).max(axis=(1, 2))
    w = 1.0 / np.where(s > 0, s, 1.0)
    w[k == 0] *= _ZERO_WEIGHT
    w[(k >= kf.min() / BAND_RATIO) & (k <= kf.max() * BAND_RATIO)] *= BAND_WEIGHT
    return w


def _flutter_k(model: ModalModel, chk: MachCheck) -> list[float]:
    """p-k's flutter reduced frequencies k = π f c / V of the cases of a full check (none where nothing flutters)."""
    c = model.gaf.ref_chord_m
    return sorted(float(np.pi * cs.pk_frequency_hz * c / cs.pk_speed_m_s) for cs in chk.cases
                  if cs.pk_speed_m_s is not None and cs.pk_frequency_hz is not None and cs.pk_speed_m_s > 0
                  and cs.pk_frequency_hz > 0)


def _badness(chk: MachCheck) -> tuple:
    """Ranking of a failed check stopped at its first failure: fewer cases passed before it, then the larger
    |Δspeed|, |Δfrequency| of the failed case (∞ when one side does not flutter), then more states, is worse."""
    bad = chk.cases[-1]
    worst = max([abs(x) for x in (bad.d_speed, bad.d_frequency) if x is not None] or [np.inf])
    if bad.spurious_speed_m_s is not None:
        worst = np.inf
    return (-(len(chk.cases) - 1), worst, chk.aero_states)


def select_fit(model: ModalModel, mach: float, density: float | None = None, speeds=None,
               tolerance: float = GATE_TOLERANCE, max_frequency_hz: float | None = None,
               extrapolation: RationalAero | None = None, roger_lags=ROGER_LAGS,
               minstate_states=MINSTATE_STATES, max_aero_states: int | None = None,
               pk_solver=None, element_ratios=GATE_ELEMENT_RATIOS,
               max_fit_error: float | None = None) -> tuple[RationalAero, MachCheck]:
    """(fit, check) at ``mach``: the first candidate of :func:`candidate_plan` that passes the gate.

    ``max_aero_states`` caps the candidates (default none).  ``max_fit_error`` (default none): a
    candidate whose max fit error is above it is not gated (listed in ``tried`` with
    ``failed_case`` "fit error"); when the gate has little to compare (nothing flutters in the
    range) it keeps the choice from trading fit accuracy for states.  Other parameters as
    :func:`solver.rfa_gate.gate_fit`.  The check's ``tried`` lists the candidates
    that failed before (method, n_lags, aero_states, max fit error, first failure).
    """
    mach = float(mach)
    if not np.any(np.isclose(model.gaf.mach, mach, rtol=0, atol=1e-12)):
        raise ValueError(f"mach must be one of the tabulated {list(map(float, model.gaf.mach))}, got {mach}")
    plan = candidate_plan(model.n_modes, model.gaf.k, roger_lags, minstate_states)
    if max_aero_states is not None:
        plan = [p for p in plan if p[0] <= max_aero_states]
    if not plan:
        raise ValueError("no RFA candidate: widen roger_lags / minstate_states or max_aero_states")
    kw = dict(mach=mach, density=density, speeds=speeds, tolerance=tolerance, max_frequency_hz=max_frequency_hz,
              extrapolation=extrapolation, pk_solver=pk_solver, element_ratios=element_ratios)
    tried = []
    best = None
    if max_fit_error is not None and not max_fit_error > 0:
        raise ValueError(f"max_fit_error must be > 0 (a fraction), got {max_fit_error}")
    for _, method, n in plan:
        fit = make_candidate(model, mach, method, n)
        if max_fit_error is not None and fit.max_error > max_fit_error:
            tried.append({"method": method, "n_lags": n, "aero_states": fit.n_aero_states,
                          "max_error": fit.max_error, "rms_error": fit.rms_error, "failed_case": "fit error",
                          "failure": f"max fit error {fit.max_error:.1%} > {max_fit_error:.1%}"})
            continue
        chk = gate_fit(model, fit, stop_at_first_failure=True, **kw)
        if chk.passed:
            chk.tried = tried
            return fit, chk
        bad = next(c for c in chk.cases if not c.passed)
        tried.append({"method": chk.method, "n_lags": chk.n_lags, "aero_states": chk.aero_states,
                      "max_error": chk.max_error, "rms_error": chk.rms_error, "failed_case": bad.name,
                      "failure": bad.failure})
        if best is None or _badness(chk) < _badness(best[1]):
            best = (fit, chk)
    if best is None:
        raise ValueError(f"no RFA candidate at Mach {mach:g} fits the table within max_fit_error = "
                         f"{max_fit_error:.1%}; raise it or allow more states")
    fit = best[0]
    chk = gate_fit(model, fit, **kw)            # every case of the best failed candidate, for the report
    best_key = (chk.method, chk.n_lags)
    # the second family: A0 = Q(0) and the p-k flutter band weighted (module docstring)
    kf = _flutter_k(model, chk)
    if kf:
        for n in [n for n in roger_lags if 1 <= n <= minimum_state_max_states(model.gaf.k)]:
            if max_aero_states is not None and model.n_modes * n > max_aero_states:
                continue
            bfit = make_candidate(model, mach, "roger-flutter-band", n, flutter_k=kf)
            if max_fit_error is not None and bfit.max_error > max_fit_error:
                tried.append({"method": "roger-flutter-band", "n_lags": n, "aero_states": bfit.n_aero_states,
                              "max_error": bfit.max_error, "rms_error": bfit.rms_error,
                              "failed_case": "fit error",
                              "failure": f"max fit error {bfit.max_error:.1%} > {max_fit_error:.1%}"})
                continue
            bchk = gate_fit(model, bfit, stop_at_first_failure=True, **kw)
            bchk.method = "roger-flutter-band"
            if bchk.passed:
                bchk.tried = tried
                return bfit, bchk
            bad = next(c for c in bchk.cases if not c.passed)
            tried.append({"method": bchk.method, "n_lags": bchk.n_lags, "aero_states": bchk.aero_states,
                          "max_error": bchk.max_error, "rms_error": bchk.rms_error, "failed_case": bad.name,
                          "failure": bad.failure})
    chk.tried = [t for t in tried if not (t["method"] == best_key[0] and t["n_lags"] == best_key[1])]
    return fit, chk
