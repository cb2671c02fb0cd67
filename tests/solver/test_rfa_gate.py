"""The minimum-state RFA, the RFA gate (state space against p-k) and the fit that chooses itself (issue 15)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import models
from solver.model import GafTable
from solver.pk import pk_flutter
from solver.rfa import RationalAero, default_lag_roots, fit_roger
from solver.rfa_gate import RfaCheck, RfaGateError, gate_fit
from solver.rfa_minstate import MinimumStateRFA, _evaluate, fit_minimum_state, minimum_state_max_states
from solver.rfa_select import BAND_RATIO, BAND_WEIGHT, candidate_plan, flutter_band_weights, select_fit
from solver.statespace import assemble_state_space
from solver.study import checked_rfa, prepare_rfa, rfa_check

K_TABLE = np.array([0.0, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0, 1.4, 2.0, 3.0])


@pytest.fixture(scope="module")
def airfoil():
    return models.build_cached("airfoil")


def _synthetic_minimum_state(n=5, m=3, seed=5):
    rng = np.random.default_rng(seed)
    gamma = np.array([0.07, 0.3, 1.1])[:m]
    quasi, d, e = rng.normal(size=(3, n, n)), rng.normal(size=(n, m)), rng.normal(size=(m, n))
    return gamma, quasi, d, e, _evaluate(1j * K_TABLE, quasi, d, e, gamma)


def test_minimum_state_recovers_an_exact_minimum_state_table():
    gamma, quasi, d, e, q = _synthetic_minimum_state()
    for exact in (True, False):
        fit = fit_minimum_state(K_TABLE, q, 3, 1.0, lag_roots=gamma, exact_at_zero=exact)
        assert fit.max_error < 1e-10 and fit.n_aero_states == 3
        np.testing.assert_allclose(fit.quasi, quasi, atol=1e-9)
        # D and E are defined up to a scale per lag state: the products are unique
        for lag in range(3):
            np.testing.assert_allclose(np.outer(fit.d[:, lag], fit.e[lag]), np.outer(d[:, lag], e[lag]), atol=1e-9)
        np.testing.assert_allclose(fit.evaluate(np.array([0.7, 5.0])), _evaluate(1j * np.array([0.7, 5.0]),
                                                                                   quasi, d, e, gamma), atol=1e-9)
    # from geometric roots the fit is off; optimising the roots brings it far closer
    geo = fit_minimum_state(K_TABLE, q, 3, 1.0)
    opt = fit_minimum_state(K_TABLE, q, 3, 1.0, optimise_roots=True)
    assert geo.max_error > 1e-2 and opt.max_error < 0.5 * geo.max_error


def test_minimum_state_bad_input():
    _, _, _, _, q = _synthetic_minimum_state()
    with pytest.raises(ValueError, match="n_states must be within 1"):
        fit_minimum_state(K_TABLE, q, minimum_state_max_states(K_TABLE) + 1, 1.0)
    with pytest.raises(ValueError, match="n_states"):
        fit_minimum_state(K_TABLE, q, 0, 1.0)
    with pytest.raises(ValueError, match="lag_roots"):
        fit_minimum_state(K_TABLE, q, 2, 1.0, lag_roots=[0.1, -0.2])
    with pytest.raises(ValueError, match="exact_at_zero"):
        fit_minimum_state(K_TABLE[1:], q[1:], 2, 1.0)
    with pytest.raises(ValueError, match="ref_chord_m"):
        fit_minimum_state(K_TABLE, q, 2, 0.0)


def test_state_space_of_a_minimum_state_fit(airfoil):
    """2n + m states; the same eigenvalues as the Roger form when the table is exactly both; p-k agrees."""
    k, q = airfoil.gaf.k, airfoil.gaf.q[0]
    ms = fit_minimum_state(k, q, 4, airfoil.gaf.ref_chord_m)
    assert isinstance(ms, RationalAero) and isinstance(prepare_rfa(airfoil), RationalAero)
    ss = assemble_state_space(airfoil, ms, 1.225, 20.0)
    assert ss.n_states == 2 * airfoil.n_modes + 4
    # a Roger fit rewritten as a minimum-state one (m = n·N, D = [A3 A4], E = [I; I]) has the same state matrix
    rog = fit_roger(k, q, default_lag_roots(k, 2), airfoil.gaf.ref_chord_m)
    d, e, g = rog.lag_realisation()
    as_ms = MinimumStateRFA(g, rog.coeffs[:3], d, e, rog.ref_chord_m, 0.0, k, rog.max_error, rog.rms_error,
                            rog.element_max_error, exact_at_zero=False)
    np.testing.assert_array_equal(assemble_state_space(airfoil, as_ms, 1.225, 20.0).a_free,
                                  assemble_state_space(airfoil, rog, 1.225, 20.0).a_free)
    # the minimum-state state space against p-k (Theodorsen table): flutter nominal and with the flap free
    chk = gate_fit(airfoil, ms)
    assert chk.passed, chk.failure_message
    assert chk.method == "minimum-state" and chk.aero_states == 4
    for c in chk.cases:
        assert c.pk_speed_m_s is not None and abs(c.d_speed) <= 0.02 and abs(c.d_frequency) <= 0.02


def test_gate_passes_on_the_airfoil_and_reports(airfoil):
    pk = pk_flutter(airfoil, 1.225, np.linspace(0.6, 30, 60), stiffness_ratios=np.ones(1), rfa=prepare_rfa(airfoil))
    chk = gate_fit(airfoil, prepare_rfa(airfoil))
    assert chk.passed and chk.failure_message is None
    assert [c.name for c in chk.cases] == ["nominal", "flap free", "flap at 0.25", "flap at 0.5"]
    assert chk.cases[0].pk_speed_m_s == pytest.approx(pk.flutter.speed_m_s, rel=1e-9)
    s = chk.summary()
    assert s["method"] == "roger" and s["n_lags"] == 4 and s["aero_states"] == 12 and s["passed"]
    assert {"pk_speed_m_s", "ss_speed_m_s", "d_speed", "d_frequency", "passed"} <= set(s["cases"][0])
    with pytest.raises(ValueError, match="tolerance"):
        gate_fit(airfoil, prepare_rfa(airfoil), tolerance=0.0)
    with pytest.raises(ValueError, match="speeds"):
        gate_fit(airfoil, prepare_rfa(airfoil), speeds=[10.0, 5.0])


def _delayed_table(model, a=1.0, tau=5.0, i=1, j=0):
    """The airfoil's table plus a pure delay a·max|Q_ij|·e^(−ikτ) in Q_ij (a wing-to-tail downwash-like lag,
    which a rational function of low order cannot follow)."""
    k = model.gaf.k
    q = model.gaf.q[0].copy()
    q[:, i, j] += a * np.abs(q[:, i, j]).max() * np.exp(-1j * k * tau)
    return dataclasses.replace(model, gaf=GafTable([0.0], k, q[None], model.gaf.ref_chord_m))


def test_gate_catches_a_poor_fit(airfoil):
    """Two geometric lags on a table with a delay: > 50 % fit error and, with the flap free, a state-space
    flutter > 2 % below p-k's with an instability p-k does not have — the gate fails and says so."""
    bad = _delayed_table(airfoil)
    rog = fit_roger(bad.gaf.k, bad.gaf.q[0], default_lag_roots(bad.gaf.k, 2), bad.gaf.ref_chord_m)
    assert rog.max_error > 0.5
    chk = gate_fit(bad, rog)
    assert not chk.passed
    free = chk.cases[1]
    assert free.name == "flap free" and not free.passed
    assert free.ss_speed_m_s < 0.98 * free.pk_speed_m_s                 # unstable too early
    assert free.spurious_speed_m_s is not None and free.spurious_speed_m_s < free.pk_speed_m_s
    msg = chk.failure_message
    assert "Mach 0" in msg and "flap free" in msg and "where p-k is stable" in msg and "fit='auto'" in msg
    err = RfaGateError(RfaCheck("bad", [chk]))
    assert isinstance(err, ValueError) and err.check.summary()["passed"] is False
    # the refusal is one line: the Mach, the first failed case, what to try
    brief = str(err)
    assert brief == chk.brief_message and "\n" not in brief and len(brief) < len(msg)
    assert brief.startswith("RFA gate failed at Mach 0: nominal: ") and "more failed case" in brief
    assert "--accept-rfa" in brief and "max fit error" in brief
    with pytest.raises(RfaGateError, match="Mach 0"):
        checked_rfa(bad, 0.0, fit="roger", n_lags=2)
    r, acc = checked_rfa(bad, 0.0, fit="roger", n_lags=2, accept=True)
    assert acc.accepted and not acc.passed and r.n_lags == 2


def test_an_unstable_root_above_the_band_fails_the_gate(airfoil):
    """p-k is compared in detail in the band only, but the time domain integrates every root: a state-space root
    unstable above the band that p-k does not have there fails the case (as on vla-actuator Mach 0.7, whose
    flutter-band Roger fit had a 2 kHz root at +55 1/s).  Here the band is cut to 3 Hz, so the airfoil's own
    flutter (≈ 6 Hz) is above it: with the real p-k (the same flutter above the band) the case passes; with a
    p-k whose branches above the band are all damped it fails."""
    fit = prepare_rfa(airfoil)
    full = gate_fit(airfoil, fit)
    assert full.passed and all(c.out_of_band is None for c in full.cases)
    same = gate_fit(airfoil, fit, max_frequency_hz=3.0, element_ratios=()).cases[0]
    assert same.pk_speed_m_s is None and same.ss_speed_m_s is None           # nothing unstable in the band
    assert same.passed and same.out_of_band is None

    def damped_above_3_hz(model, density, speeds, **kw):
        r = pk_flutter(model, density, speeds, **kw)
        g = np.where(r.frequency_hz > 3.0, -np.abs(r.damping_g) - 1e-3, r.damping_g)
        return dataclasses.replace(r, damping_g=g)
    nominal = gate_fit(airfoil, fit, max_frequency_hz=3.0, element_ratios=(), pk_solver=damped_above_3_hz).cases[0]
    assert not nominal.passed and nominal.out_of_band is not None
    v, f = nominal.out_of_band
    assert f > 3.0 and v == pytest.approx(full.cases[0].pk_speed_m_s, rel=0.05)   # the flutter, first grid speed
    assert "above the 3 Hz band, which p-k does not have there" in nominal.failure and "diverge" in nominal.failure


def test_auto_fit_chooses_the_fewest_states_that_pass(airfoil):
    bad = _delayed_table(airfoil)
    fit, chk = select_fit(bad, 0.0)
    plan = candidate_plan(bad.n_modes, bad.gaf.k)
    assert [p[0] for p in plan] == sorted(p[0] for p in plan)
    if chk.passed and chk.method == "roger-flutter-band":
        # the second family is tried only after every candidate of the plan failed
        assert [(t["method"], t["n_lags"]) for t in chk.tried[:len(plan)]] == [(p[1], p[2]) for p in plan]
    elif chk.passed:
        # every candidate before the chosen one (fewer or as many states) was tried and failed
        nt = len(chk.tried)
        assert [(t["method"], t["n_lags"]) for t in chk.tried] == [(p[1], p[2]) for p in plan[:nt]]
        assert plan[nt] == (chk.aero_states, chk.method, chk.n_lags) and fit.n_aero_states == chk.aero_states
    else:
        assert chk.failure_message.startswith("RFA gate failed at Mach 0")
        assert "No fit tried passes" in chk.failure_message
    # on the airfoil itself the choice passes, is cached, and prepare_rfa(fit="auto") returns it
    f1, c1 = checked_rfa(airfoil, 0.0)
    assert c1.passed and checked_rfa(airfoil, 0.0)[0] is f1 and prepare_rfa(airfoil, 0.0, fit="auto") is f1
    assert f1.n_aero_states <= prepare_rfa(airfoil).n_aero_states
    assert f1.max_error <= prepare_rfa(airfoil).max_error * (1 + 1e-9)      # never a worse fit than today's
    assert all(t["max_error"] > prepare_rfa(airfoil).max_error for t in c1.tried if t["failed_case"] == "fit error")
    block = rfa_check(airfoil).summary()
    assert block["passed"] and block["machs"][0]["aero_states"] == f1.n_aero_states
    with pytest.raises(ValueError, match="fit must be one of"):
        prepare_rfa(airfoil, 0.0, fit="best")
    # the Kholodar cases alone (each element free) accept a 2-state minimum-state fit with a 10 % fit error
    # whose flutter boundary at 0.25 / 0.5 flap stiffness is off; the default gate checks those too
    weak, wchk = select_fit(airfoil, 0.0, element_ratios=(0.0,))
    assert wchk.passed and weak.n_aero_states < f1.n_aero_states and weak.max_error > 0.05
    strict = gate_fit(airfoil, weak)
    assert not strict.passed and all(c.passed for c in strict.cases if c.name in ("nominal", "flap free"))


@pytest.mark.slow
def test_gate_on_the_aircraft_mach_05():
    """vla-bush at Mach 0.5 (sea level, the speeds this table serves: up to 1.2 x Mach 0.6 at sea level,
    roots <= 58 Hz): today's default fit (4 geometric lags) fails the gate; the auto fit passes with fewer
    aerodynamic states (3 Roger lags, 102 states instead of 136; `freeplay rfa-check --model vla-bush --mach 0.5
    --fit auto`)."""
    from solver.rfa_gate import gate_speeds
    bush = models.build_cached("vla-bush")
    assert gate_speeds(bush, mach=0.5)[-1] == pytest.approx(1.2 * 0.6 * 340.294, rel=1e-3)
    with pytest.raises(RfaGateError, match="Mach 0.5") as err:
        checked_rfa(bush, 0.5, fit="roger")
    failed = [c for c in err.value.check.machs[0].cases if not c.passed]
    assert failed and all(abs(c.d_speed) > 0.02 or abs(c.d_frequency) > 0.02 or c.spurious_speed_m_s is not None
                          or c.out_of_band is not None for c in failed if c.d_speed is not None)
    fit, chk = checked_rfa(bush, 0.5)
    assert chk.passed, chk.failure_message
    assert len(chk.cases) == 1 + 4 * 3 and chk.aero_states < prepare_rfa(bush, 0.5).n_aero_states


def test_run_lco_on_the_gated_fit(airfoil):
    """run_lco integrates the gated fit by default and carries its passed check (``gated`` True)."""
    from solver.study import run_lco
    auto = run_lco(airfoil, 9.0, duration_s=0.5)
    fit, chk = checked_rfa(airfoil, 0.0)
    s = auto.summary()
    assert s["rfa_check"]["gated"] is True and s["rfa_check"]["passed"] and not s["rfa_check"]["accepted"]
    assert s["rfa_check"]["aero_states"] == fit.n_aero_states and s["rfa_check"]["method"] == chk.method
    assert len(s["rfa_check"]["cases"]) == len(chk.cases) and not any("RFA" in w for w in s["warnings"])
    assert auto.result.x.shape[0] == 2 * airfoil.n_modes + fit.n_aero_states
    np.testing.assert_array_equal(run_lco(airfoil, 9.0, duration_s=0.5, fit="auto").result.x, auto.result.x)
    with pytest.raises(ValueError, match="Mach"):
        run_lco(airfoil, 9.0, duration_s=0.1, rfa=dataclasses.replace(fit, mach=0.5))
    with pytest.raises(ValueError, match="element_ratios"):
        gate_fit(airfoil, fit, element_ratios=(1.0,))
    # n_lags / lag_roots belong to the ungated Roger fit: with the default fit they are refused, not ignored
    for kw in ({"n_lags": 6}, {"lag_roots": "optimised"}):
        with pytest.raises(ValueError, match="fit='roger'"):
            run_lco(airfoil, 9.0, duration_s=0.1, **kw)
    with pytest.raises(ValueError, match="fit must be one of"):
        run_lco(airfoil, 9.0, duration_s=0.1, fit="best")


def test_an_ungated_fit_is_flagged(airfoil):
    """An explicit fit="roger" or rfa= runs (experts, tests of the integrator) but says it was not checked:
    a warning and ``rfa_check`` with ``gated`` False, ``passed`` False, ``accepted`` True and no cases; the
    CLI's rfa block (freeplay_app.core.case.rfa_block) reads it."""
    from freeplay_app.core.case import rfa_block
    from solver.study import run_lco
    fit, _ = checked_rfa(airfoil, 0.0)
    rog = run_lco(airfoil, 9.0, duration_s=0.5, fit="roger")
    given = run_lco(airfoil, 9.0, duration_s=0.5, rfa=fit)
    auto = run_lco(airfoil, 9.0, duration_s=0.5)
    np.testing.assert_array_equal(given.result.x, auto.result.x)          # the same fit integrates the same
    assert rog.result.x.shape[0] == 2 * airfoil.n_modes + prepare_rfa(airfoil).n_aero_states
    for st, why in ((rog, "fit='roger' given"), (given, "rfa= given")):
        c = st.summary()["rfa_check"]
        assert c["gated"] is False and c["passed"] is False and c["accepted"] is True and c["cases"] == []
        assert c["failure"].startswith(f"RFA not checked against p-k ({why}: ") and c["mach"] == 0.0
        assert c["failure"] in st.warnings
        b = rfa_block(c)
        assert b["gated"] is False and not b["passed"] and b["failed_check"] is None and b["d_speed"] is None
    assert rog.rfa_check["method"] == "roger" and rog.rfa_check["aero_states"] == 12
    assert rfa_block(auto.rfa_check)["gated"] is True


def test_a_poor_fit_is_refused_by_default(airfoil):
    """The delayed table of the CLI's gate tests (no fit of the selection passes): run_lco refuses it by
    default with the gate's one line, runs it with accept_rfa=True carrying the failed check."""
    from solver.study import run_lco
    bad = _delayed_table(airfoil, tau=20.0)
    with pytest.raises(RfaGateError, match="^RFA gate failed at Mach 0: ") as err:
        run_lco(bad, 8.0, duration_s=0.2)
    assert "--accept-rfa" in str(err.value) and not err.value.check.passed
    st = run_lco(bad, 8.0, duration_s=0.2, accept_rfa=True)
    c = st.summary()["rfa_check"]
    assert c["gated"] is True and c["passed"] is False and c["accepted"] is True and c["cases"]
    assert any(w.startswith("accepted although it failed the RFA gate: RFA gate failed at Mach 0") for w in st.warnings)


def test_pk_grid_artefacts_are_dropped(airfoil):
    """The p-k reference of the gate: an onset/return pair between two grid speeds that a refined p-k does not
    reproduce (a branch-tracking artefact, as on vla-bush Mach 0.9 'elevator at 0.5': onset 337.2, return
    338.1 m/s on the 60-speed grid, none on 120 speeds over 300-367 m/s) is dropped, not compared."""
    from solver.pk import FlutterCrossing
    from solver.rfa_gate import pk_reference
    fit = prepare_rfa(airfoil)
    coarse = np.linspace(2.0, 30.0, 8)
    ones = np.ones(1)
    ref = pk_reference(airfoil, 0.0, 1.225, coarse, ones, extrapolation=fit)
    assert ref.flutter_speed_m_s is not None and not ref.unconfirmed_m_s

    def blip(model, density, speeds, **kw):
        r = pk_flutter(model, density, speeds, **kw)
        if speeds.size == coarse.size:           # the grid run only: a pair 0.1 m/s apart inside a stable step
            v = 0.5 * (coarse[1] + coarse[2])
            r = dataclasses.replace(r, crossings=sorted(r.crossings + [FlutterCrossing(0, v, 3.0, True),
                                                                        FlutterCrossing(0, v + 0.1, 3.0, False)],
                                                        key=lambda c: c.speed_m_s))
        return r
    art = pk_reference(airfoil, 0.0, 1.225, coarse, ones, extrapolation=fit, pk_solver=blip)
    assert art.unconfirmed_m_s == [pytest.approx(0.5 * (coarse[1] + coarse[2]))]
    assert art.flutter_speed_m_s == pytest.approx(ref.flutter_speed_m_s)
    assert art.crossing_speeds_m_s.size == ref.crossing_speeds_m_s.size
    chk = gate_fit(airfoil, fit, speeds=coarse, element_ratios=(), pk_solver=blip)
    assert chk.cases[0].pk_unconfirmed_m_s and chk.cases[0].pk_speed_m_s == pytest.approx(ref.flutter_speed_m_s)


def test_flutter_band_weights():
    """A0 = Q(0) (k = 0 weighted 1e4) and the tabulated k within BAND_RATIO of the flutter k weighted BAND_WEIGHT."""
    k = np.array([0.0, 0.1, 0.5, 0.8, 1.0, 1.4, 2.0, 3.0])
    q = np.ones((k.size, 2, 2), complex) * (1 + k)[:, None, None]
    w = flutter_band_weights(k, q, [1.08, 1.38])
    base = 1.0 / (1 + k)
    inband = (k >= 1.08 / BAND_RATIO) & (k <= 1.38 * BAND_RATIO)
    assert inband.tolist() == [False, False, False, True, True, True, True, False]
    np.testing.assert_allclose(w, base * np.where(k == 0, 1e4, 1.0) * np.where(inband, BAND_WEIGHT, 1.0))
    fit = fit_roger(k, q, [0.3, 0.9], 1.0, weights=w)
    np.testing.assert_allclose(fit.coeffs[0], q[0].real, rtol=1e-6)         # A0 = Q(0)
    for bad in ([], [0.0], [np.nan]):
        with pytest.raises(ValueError, match="flutter_k"):
            flutter_band_weights(k, q, bad)


def test_flutter_band_family_only_after_the_plan_fails(airfoil):
    """When no candidate of the plan passes, the "roger-flutter-band" fits are tried (fewest lags first) and
    listed; when one of the plan passes, they are not."""
    bad = _delayed_table(airfoil)
    fit, chk = select_fit(bad, 0.0, roger_lags=(2,), minstate_states=(2,))
    names = [(t["method"], t["n_lags"]) for t in chk.tried]
    assert ("roger-flutter-band", 2) in names or (chk.passed and chk.method == "roger-flutter-band")
    assert names[:1] == [("minimum-state", 2)]
    fit, chk = select_fit(bad, 0.0, roger_lags=(2, 3), minstate_states=(2, 3))
    assert chk.passed and chk.method != "roger-flutter-band"
    assert all(t["method"] != "roger-flutter-band" for t in chk.tried)
