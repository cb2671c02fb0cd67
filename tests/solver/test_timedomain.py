import numpy as np
import pytest
from scipy.linalg import expm

import models
from solver.statespace import assemble_state_space
from solver.study import prepare_rfa
from solver.timedomain import Disturbance, simulate

from .helpers import AFFINE_CASE, affine_crossing_case, check_affine_crossing, oscillator


def _ss(model, speed=0.0, rho=0.0, n_lags=1):
    return assemble_state_space(model, prepare_rfa(model, n_lags=n_lags), rho, speed)


@pytest.fixture(scope="module")
def airfoil_ss():
    def make(speed):
        m = models.build("airfoil")
        return assemble_state_space(m, prepare_rfa(m), 1.225, speed)
    return make


def test_crossing_times_match_closed_form():
    # 1-DOF with viscous damping c and no spring inside the gap (helpers.check_affine_crossing has the closed form)
    from solver.timedomain.piecewise_affine import propagate_exact
    m, t = affine_crossing_case()
    ss = _ss(m)
    x0 = np.zeros(ss.n_states)
    x0[1] = AFFINE_CASE["v"]
    run = propagate_exact(ss, x0, t, "equivalent-stiffness", np.array([10.0]), 1e6, 100)
    check_affine_crossing(run, t, tol_t1=1e-13, tol_t2=1e-12, tol_x_inside=1e-14, tol_x_arc=1e-12)


def test_defective_free_region_falls_back_to_rk():
    # no spring and no damping inside the gap: a Jordan block, not diagonalizable
    ss = _ss(oscillator(mass=1.0, k_hinge=100.0, freeplay=0.02))
    r = simulate(ss, Disturbance("hinge", 0.1), duration_s=1.0)
    assert r.integrator == "rk" and "exact propagator unavailable" in r.note


def test_undamped_impact_oscillator_keeps_energy():
    # weak spring inside the gap (diagonalizable), no damping: every peak returns to the start value.
    # ~130 switches in 20 s; rounding per switch is ~1e-11, so 1e-8 bounds the accumulated error.
    m = oscillator(mass=1.0, k_free=1.0, k_hinge=100.0, freeplay=0.02)
    ss = _ss(m)
    r = simulate(ss, Disturbance("hinge", 0.1), duration_s=20.0, dt_s=1e-3)
    assert r.integrator == "exact" and len(r.switch_times) > 100
    from solver.lco import local_maxima
    _, peaks = local_maxima(r.hinge[0])
    np.testing.assert_allclose(peaks[peaks > 0.05], 0.1, rtol=1e-8)


def test_linear_system_matches_matrix_exponential(airfoil_ss):
    ss = airfoil_ss(17.447)
    m0 = ss.model.with_freeplay(0.0)
    ss0 = assemble_state_space(m0, ss.rfa, ss.density, ss.speed)
    r = simulate(ss0, Disturbance("modal", 0.01), duration_s=0.5, dt_s=1e-3)
    assert r.switch_times == []
    x0 = r.x[:, 0]
    ref = expm(ss0.matrix() * 0.5) @ x0
    np.testing.assert_allclose(r.x[:, -1], ref, atol=1e-12 * np.abs(x0).max())


@pytest.mark.parametrize("speed", [6.453, 17.447])
def test_exact_agrees_with_tight_rk(airfoil_ss, speed):
    ss = airfoil_ss(speed)
    d = Disturbance("modal", 0.01)
    ex = simulate(ss, d, duration_s=1.0, integrator="exact")
    rk = simulate(ss, d, duration_s=1.0, integrator="rk", rtol=1e-12, atol=1e-14)
    assert ex.integrator == "exact" and rk.integrator == "rk"
    err = np.abs(ex.hinge[0] - rk.hinge[0]).max() / np.abs(ex.hinge[0]).max()
    assert err < 1e-8
    np.testing.assert_allclose(ex.switch_times, rk.switch_times, atol=1e-9)


def test_formulations_identical(airfoil_ss):
    ss = airfoil_ss(10.3)
    d = Disturbance("modal", 0.01)
    for integ in ("exact", "rk"):
        a = simulate(ss, d, duration_s=1.0, formulation="equivalent-stiffness", integrator=integ)
        b = simulate(ss, d, duration_s=1.0, formulation="offset-moment", integrator=integ)
        assert np.abs(a.hinge[0] - b.hinge[0]).max() <= 1e-6 * np.abs(a.hinge[0]).max()


def test_homogeneous_in_freeplay_and_disturbance(airfoil_ss):
    ss = airfoil_ss(17.447)
    m3 = ss.model.with_freeplay(3 * ss.model.elements[0].freeplay_rad)
    ss3 = assemble_state_space(m3, ss.rfa, ss.density, ss.speed)
    d = Disturbance("modal", 0.01)
    r1 = simulate(ss, d, duration_s=3.0)
    r3 = simulate(ss3, d.scaled(3.0), duration_s=3.0)
    assert np.abs(r3.hinge[0] - 3 * r1.hinge[0]).max() <= 1e-9 * np.abs(r3.hinge[0]).max()


def test_divergence_reported_with_time(airfoil_ss):
    ss = airfoil_ss(26.0)                     # above the nominal flutter speed
    r = simulate(ss, Disturbance("modal", 0.01), duration_s=20.0)
    assert r.diverged and 0 < r.diverged_at < 20.0
    assert np.abs(r.hinge[0]).max() > r.divergence_bound_rad[0]
    assert r.t[-1] == pytest.approx(r.diverged_at)


def test_pulse_disturbance_runs_rk_then_exact(airfoil_ss):
    ss = airfoil_ss(17.447)
    p = simulate(ss, Disturbance("pulse", 0.1, duration_s=0.1), duration_s=2.0)
    rk = simulate(ss, Disturbance("pulse", 0.1, duration_s=0.1), duration_s=2.0, integrator="rk")
    assert p.integrator == "rk+exact"
    assert np.abs(p.hinge[0] - rk.hinge[0]).max() < 1e-6 * np.abs(rk.hinge[0]).max()
    assert np.abs(p.hinge[0]).max() > ss.model.elements[0].freeplay_rad


def test_tangent_start_on_edge_does_not_hang():
    # at rest exactly on the edge, with a preload pushing into the spring and one pulling out
    for preload in (0.0, 1e-3, -1e-3):
        m = oscillator(freeplay=0.02, c=0.1)
        m = m.with_elements([m.elements[0].with_freeplay(preload_nm=preload)])
        ss = _ss(m)
        r = simulate(ss, Disturbance("hinge", 0.02), duration_s=2.0, max_switches=10000)
        assert r.t[-1] == pytest.approx(2.0) and len(r.switch_times) < 10000


def test_actuator_with_rigid_backups_equals_bush():
    bush = _ss(oscillator(kind="bush", c=0.05))
    act = _ss(oscillator(kind="actuator", backups=(np.inf, np.inf), c=0.05))
    d = Disturbance("hinge", 0.08)
    a = simulate(bush, d, duration_s=2.0, integrator="rk")
    b = simulate(act, d, duration_s=2.0)
    assert b.integrator == "exponential"          # "auto" for an actuator
    np.testing.assert_allclose(a.hinge[0], b.hinge[0], atol=1e-9)


def test_actuator_backups_soften_response():
    # with compliant back-ups the rod's equivalent ratio follows the series formula
    act = _ss(oscillator(kind="actuator", backups=(200.0, 300.0), c=0.05))
    r = simulate(act, Disturbance("hinge", 0.08), duration_s=1.0)
    assert r.integrator == "exponential" and not r.diverged
    from solver.freeplay import actuator_stiffness_ratio, stiffness_ratio
    fs = actuator_stiffness_ratio(stiffness_ratio(r.hinge[0], 0.01), 50.0, 200.0, 300.0)
    np.testing.assert_allclose(r.ratios[0], fs)


def test_actuator_rejected_by_exact_and_offset_moment():
    act = _ss(oscillator(kind="actuator", backups=(200.0, 300.0)))
    with pytest.raises(ValueError, match="exact"):
        simulate(act, integrator="exact")
    with pytest.raises(ValueError, match="offset-moment"):
        simulate(act, formulation="offset-moment")


@pytest.mark.parametrize("kw, match", [
    (dict(duration_s=-1.0), "duration_s"), (dict(duration_s=np.nan), "duration_s"),
    (dict(dt_s=0.0), "dt_s"), (dict(dt_s=2.0, duration_s=1.0), "dt_s"),
    (dict(formulation="magic"), "formulation"), (dict(integrator="euler"), "integrator"),
])
def test_bad_input(airfoil_ss, kw, match):
    with pytest.raises(ValueError, match=match):
        simulate(airfoil_ss(10.0), **kw)


def test_bad_disturbance():
    with pytest.raises(ValueError, match="amplitude"):
        Disturbance("hinge", np.nan)
    with pytest.raises(ValueError, match="kind"):
        Disturbance("kick", 0.1)


def test_state_bound_ends_run_at_first_sample_beyond_it(airfoil_ss):
    # the states on the grid are evaluated after the event loop: the bound must still end the
    # run at the first sample beyond it, with the history and the switches before it unchanged
    from solver.timedomain.piecewise_affine import propagate_exact
    ss = airfoil_ss(17.447)
    x0 = np.zeros(ss.n_states)
    x0[0] = 0.01
    t = np.arange(2001) * 1e-3
    bound = np.array([10.0])
    free = propagate_exact(ss, x0, t, "equivalent-stiffness", bound, 1e6, 10000)
    peak = np.abs(free.x[:ss.n_modes]).max(axis=0)          # the bound applies to the modal displacements
    limit = 0.9 * peak.max()
    k = int(np.argmax(peak > limit))
    assert 100 < k < 2000
    run = propagate_exact(ss, x0, t, "equivalent-stiffness", bound, limit, 10000)
    assert run.diverged_at == pytest.approx(t[k]) and run.x.shape[1] == k + 1
    np.testing.assert_allclose(run.x, free.x[:, :k + 1], rtol=0, atol=1e-15 * np.abs(free.x).max())   # rounding only
    assert run.switch_times == [s for s in free.switch_times if s <= t[k]]


def test_hinge_bound_ends_run_at_first_sample_beyond_it(airfoil_ss):
    from solver.timedomain.piecewise_affine import propagate_exact
    ss = airfoil_ss(17.447)
    x0 = np.zeros(ss.n_states)
    x0[0] = 0.01
    t = np.arange(2001) * 1e-3
    free = propagate_exact(ss, x0, t, "equivalent-stiffness", np.array([10.0]), 1e6, 10000)
    hinge = (ss.hinge_rows() @ free.x)[0]
    limit = 0.9 * np.abs(hinge).max()
    k = int(np.argmax(np.abs(hinge) > limit))
    assert 100 < k < 2000
    run = propagate_exact(ss, x0, t, "equivalent-stiffness", np.array([limit]), 1e6, 10000)
    assert run.diverged_at == pytest.approx(t[k]) and run.x.shape[1] == k + 1
    np.testing.assert_allclose(run.x, free.x[:, :k + 1], rtol=0, atol=1e-15 * np.abs(free.x).max())
    assert run.switch_times == [s for s in free.switch_times if s <= t[k]]


def test_kernel_warm_up_runs_every_integrator():
    from solver.timedomain.warmup import compile_kernels
    out = compile_kernels()
    assert set(out) == {"bush/exact", "bush/exponential", "actuator/exponential"}
    assert all(t >= 0 for t in out.values())


def test_diagonalize_keeps_one_mode_per_conjugate_pair():
    """x = Re(vw @ vinv @ x), A vw = vw Λ, and one kept mode per pair (real-basis inverse)."""
    from solver.timedomain.piecewise_affine import diagonalize
    rng = np.random.default_rng(3)
    a = rng.normal(size=(9, 9))
    a[:2, :] = 0.0                                        # two zero eigenvalues (rigid-body-like)
    lam, vw, vinv, cond = diagonalize(a)
    full = np.linalg.eigvals(a)
    assert lam.size == np.count_nonzero(full.imag >= 0.0)
    assert np.all(lam.imag >= 0.0) and np.isfinite(cond)
    np.testing.assert_allclose(a @ vw, vw * lam, atol=1e-12 * np.abs(a).max() * np.abs(vw).max())
    x = rng.normal(size=9)
    np.testing.assert_allclose((vw @ (vinv @ x)).real, x, atol=1e-12)
    np.testing.assert_allclose(vinv @ vw * np.where(lam.imag > 0, 0.5, 1.0), np.eye(lam.size), atol=1e-12)
