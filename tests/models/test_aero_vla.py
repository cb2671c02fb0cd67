"""Aircraft GAFs, RFA, fast p-k and matched-point flutter of the VLA (issue 5)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from models.aero import flutter_map as fm
from models.aero.aircraft_pk import pk_sweep
from models.aero.vla_gaf import VLA_K, VLA_MACH, shipped_path, vla_box_modes, vla_gaf_key, vla_gaf_tables
from models.aero.vla_panels import vla_aero_grid


@pytest.fixture(scope="module")
def structures():
    from models.vla import build_structure
    return {v: build_structure(variant=v) for v in ("bush", "actuator")}


@pytest.fixture(scope="module")
def bush():
    import models
    return models.build("vla-bush")


def test_shipped_tables_match_the_structure(structures):
    # the structure build is deterministic on this machine (fresh == fresh == cache, bitwise); the tables
    # were regenerated against the current structure, panels and spline (python -m models.aero.vla_gaf)
    grid = vla_aero_grid()
    total = 0
    for v, s in structures.items():
        p = shipped_path(v)
        assert p.is_file(), f"shipped table {p} missing: run python -m models.aero.vla_gaf"
        total += p.stat().st_size
        with np.load(p) as d:
            key = vla_gaf_key(grid, vla_box_modes(s, grid), d["mach"], d["k"], float(d["ref_chord_m"]))
            assert str(d["key"]) == key, f"{v}: shipped GAFs are stale for this structure (regenerate them)"
            assert d["q"].shape == (len(VLA_MACH), len(VLA_K), s.n_modes, s.n_modes)
            np.testing.assert_array_equal(d["mach"], VLA_MACH)
            np.testing.assert_array_equal(d["k"], VLA_K)
    assert total < 5e6


@pytest.mark.slow
def test_regenerated_subset_equals_shipped(structures, tmp_path, monkeypatch):
    monkeypatch.setenv("FREEPLAY_CACHE", str(tmp_path))
    s = structures["bush"]
    t = vla_gaf_tables({"b": s}, mach=[0.5], k=[0.0, 0.45], cache=False, shipped=False)["b"]
    with np.load(shipped_path("bush")) as d:
        im, ik = VLA_MACH.index(0.5), [VLA_K.index(0.0), VLA_K.index(0.45)]
        ref = d["q"][im, ik]
    scale = np.abs(ref).max()
    assert np.abs(t.q[0] - ref).max() <= 1e-10 * scale


def test_gaf_physics_k0_real_and_damping_sign(bush):
    """Quasi-steady: Q(0) is real; the aerodynamic damping (−Q_I/k) of every elastic mode below the
    58 Hz cut-off (the band the mesh and the basis are built for) is positive."""
    q = bush.gaf.at_mach(0.3)
    assert np.abs(q[0].imag).max() <= 1e-12 * np.abs(q[0]).max()
    ik = list(bush.gaf.k).index(0.1)
    from scipy.linalg import eigh
    w2, x = eigh(bush.gk_nominal, bush.gm)
    f = np.sqrt(np.clip(w2, 0, None)) / 2 / np.pi
    elastic = (f > 5.0) & (f < 58.0)
    damp = -np.einsum("im,ij,jm->m", x, q[ik].imag, x)[elastic]
    assert np.all(damp > 0)


def test_fast_pk_equals_reference_pk_on_the_aircraft(bush):
    from solver.pk import pk_flutter
    from solver.study import prepare_rfa
    rfa = prepare_rfa(bush, 0.5)          # both solvers take Q above k = 3 from the same fit
    v, rho = 170.0, 1.0
    speeds = np.linspace(0.4 * v, v, 5)
    ref = pk_flutter(bush, rho, speeds, mach=0.5, stiffness_ratios=[1, 1, 0, 1], rfa=rfa, refine=False)
    new = pk_sweep(bush, rho, speeds, mach=0.5, stiffness_ratios=[1, 1, 0, 1], rfa=rfa, refine=False)
    assert new.converged.all()
    # same set of roots at every speed (branch order may differ where the reference swapped branches);
    # the near-zero rigid-body roots (|p| < 1 rad/s) are excluded: below k = 1e-4 the reference divides
    # Q_I by 1e-4 and pk_sweep uses the slope dQ_I/dk(0), and the notes call those roots ill-conditioned.
    for i in range(speeds.size):
        a = np.sort_complex(ref.roots[np.abs(ref.roots[:, i]) > 1.0, i])
        b = np.sort_complex(new.roots[np.abs(new.roots[:, i]) > 1.0, i])
        tol = 1e-6 * np.abs(a).max()
        # pk_sweep's branches are distinct roots ...
        assert np.min(np.abs(b[:, None] - b[None, :]) + np.eye(b.size) * 1e9) > tol
        # ... and every root the reference found is one of them (the reference can hold two branches on
        # one root where its duplicate separation fails; pk_sweep then has a root the reference lacks)
        assert np.max(np.min(np.abs(a[:, None] - b[None, :]), axis=1)) <= tol


def test_fast_pk_equals_reference_pk_on_the_airfoil():
    """Small case: the 3-DOF section, nominal flap; same roots and flutter point as solver.pk.pk_flutter."""
    import models
    from solver.pk import pk_flutter
    from solver.study import prepare_rfa
    m = models.build("airfoil")
    rfa = prepare_rfa(m, 0.0)
    speeds = np.linspace(2.0, 30.0, 15)
    ref = pk_flutter(m, 1.225, speeds, rfa=rfa)
    new = pk_sweep(m, 1.225, speeds, rfa=rfa)
    assert new.converged.all() and ref.converged.all()
    np.testing.assert_allclose(new.roots, ref.roots, rtol=0, atol=1e-9 * np.abs(ref.roots).max())
    assert new.flutter.mode == ref.flutter.mode
    assert new.flutter.speed_m_s == pytest.approx(ref.flutter.speed_m_s, rel=1e-6)
    assert new.flutter.frequency_hz == pytest.approx(ref.flutter.frequency_hz, rel=1e-6)


def test_pk_batched_gaf_values_and_k_slopes(bush):
    """BatchedGaf = the cubic splines of solver.pk (and the RFA above the table); its k-slopes (the Newton
    Jacobian of pk_sweep) = finite differences of the values."""
    from models.aero.aircraft_pk import BatchedGaf
    from solver.pk import GafInterpolator
    from solver.study import prepare_rfa
    q = bush.gaf.at_mach(0.5)
    rfa = prepare_rfa(bush, 0.5)
    k = np.array([1e-3, 0.02, 0.033, 0.1, 0.7, 2.5, 3.5, 10.0])
    for r in (None, rfa):
        g = BatchedGaf(bush.gaf.k, q, r)
        e = g.evaluate(k)
        ref = GafInterpolator(bush.gaf.k, q, r)
        for i, kk in enumerate(k):
            kc = kk if r is not None else min(kk, bush.gaf.k[-1])      # without the RFA: held at the last k
            qq = ref(kc)
            assert np.abs(e[i, 0] - qq.real).max() <= 1e-12 * np.abs(qq).max()
            assert np.abs(e[i, 2] - qq.imag / kc).max() <= 1e-12 * np.abs(qq.imag / kc).max()
        h = 1e-6
        for i, kk in enumerate(k):
            if kk < 1e-2:
                continue
            lo, hi = g.evaluate([kk - h, kk + h])
            for row, slope in ((0, 1), (2, 3)):
                fd = (hi[row] - lo[row]) / (2 * h)
                assert np.abs(e[i, slope] - fd).max() <= 1e-6 * max(np.abs(fd).max(), np.abs(e[i, row]).max())


def test_fast_pk_early_stop_keeps_the_tolerance(bush):
    """The early stop (error estimated from the quadratic convergence) leaves the roots and the flutter point
    where a sweep converged to 1e-13 puts them, to the 1e-9 tolerance."""
    from solver.atmosphere import matched_point_ft
    v, rho = matched_point_ft(0.5, 5000.0)
    speeds = v * np.linspace(0.25, 1.5, 26)
    a = pk_sweep(bush, rho, speeds, mach=0.5, stiffness_ratios=[1, 1, 0, 1])
    b = pk_sweep(bush, rho, speeds, mach=0.5, stiffness_ratios=[1, 1, 0, 1], tol=1e-13)
    assert a.converged.all() and b.converged.all()
    assert a.iterations.sum() < 4 * speeds.size                 # quadratic: ≈ 2-3 Newton iterations per speed
    big = np.abs(b.roots) > 1.0
    assert np.max(np.abs(a.roots - b.roots)[big] / np.abs(b.roots)[big]) <= 2e-9
    assert a.flutter.mode == b.flutter.mode and a.flutter.frequency_hz == pytest.approx(b.flutter.frequency_hz, 1e-8)
    assert a.flutter.speed_m_s == pytest.approx(b.flutter.speed_m_s, rel=1e-8)


def test_rfa_report_and_bad_fit_not_used(bush, monkeypatch):
    rep = fm.rfa_report(bush)
    assert [r["mach"] for r in rep] == list(VLA_MACH)
    assert all(np.isfinite(r["max_error"]) and r["rms_error"] <= r["max_error"] for r in rep)
    monkeypatch.setattr(fm, "RFA_ERROR_LIMIT", 0.0)
    rfa, warns = fm.checked_rfa(bush, 0.5)
    assert rfa is None and "not used" in warns[0]
    r = fm.matched_flutter(bush, 0.5, 0.0, speeds_m_s=np.linspace(50, 170, 4))
    assert r.rfa_used is False and any("not used" in w for w in r.warnings)


def test_matched_point_speed_density(bush):
    from solver.atmosphere import matched_point
    r = fm.matched_flutter(bush, 0.5, 3000.0)
    v, rho = matched_point(0.5, 3000.0)
    assert r.speed_m_s == pytest.approx(v) and r.density_kg_m3 == pytest.approx(rho)
    assert r.pk.speeds_m_s[fm._I_MATCHED] == pytest.approx(v)
    d = r.summary()
    assert d["flutters_at_matched_point"] == (d["margin"] is not None and d["margin"] <= 0) or d["flutters_at_matched_point"]
    json.dumps(d, default=float)


def test_bad_input_names_the_parameter(bush):
    with pytest.raises(ValueError, match="mach"):
        fm.matched_flutter(bush, 0.95, 0.0)
    with pytest.raises(ValueError, match="altitude"):
        fm.matched_flutter(bush, 0.5, 1e6)
    with pytest.raises(ValueError, match="surface"):
        fm.envelope_map(bush, "canard", 0.0, points=[(0.5, 0.0)])
    with pytest.raises(ValueError, match="hinge_stiffness_factor"):
        fm.matched_flutter(bush, 0.5, 0.0, {"elevator": -1.0})
    from models.aero.actuator_sizing import size_actuators
    with pytest.raises(ValueError, match="actuator"):
        size_actuators(bush, None)


def test_table_mach_rule(bush):
    assert [fm.table_mach(bush, m) for m in (0.3, 0.4, 0.6, 0.8, 0.9)] == [0.3, 0.5, 0.7, 0.9, 0.9]
    with pytest.raises(ValueError, match="mach"):
        fm.table_mach(bush, 0.05)


def _synthetic_matched(g_first_speed):
    """MatchedFlutter on a hand-made 3-branch V-g: branch 0 (20 Hz) crosses g = 0 at the third speed;
    branch 1 (30 Hz) has g = ``g_first_speed`` at the first speed and stays there; branch 2 (70 Hz,
    outside the flutter band) is unstable throughout."""
    from models.aero.aircraft_pk import AircraftPk
    from solver.pk import FlutterCrossing
    v = np.array([10.0, 20.0, 30.0, 40.0])
    g = np.array([[-0.2, -0.1, 0.05, 0.1], [g_first_speed] * 4, [0.3] * 4])
    f = np.array([[20.0] * 4, [30.0] * 4, [70.0] * 4])
    pk = AircraftPk(speeds_m_s=v, damping_g=g, frequency_hz=f, mode_labels=["a 20 Hz", "b 30 Hz", "c 70 Hz"],
                    crossings=[FlutterCrossing(mode=0, speed_m_s=26.7, frequency_hz=20.0, onset=True)])
    return fm.MatchedFlutter(mach=0.5, gaf_mach=0.5, altitude_m=0.0, speed_m_s=20.0, density_kg_m3=1.2,
                             factors={}, pk=pk, rfa_used=True, matched_index=1)


def test_mechanism_names_the_branch_unstable_from_the_first_speed():
    r = _synthetic_matched(0.02)            # branch 1 unstable from the first speed, before branch 0 crosses
    assert r.flutter_speed_m_s == 10.0 and r.margin == pytest.approx(-0.5)
    m = r.mechanism()
    assert m == {"mode": "b 30 Hz", "speed_m_s": 10.0, "frequency_hz": 30.0, "from_first_speed": True}
    d = r.summary(vg_table=False)
    assert d["flutter_mechanism"] == m and d["flutter_frequency_hz"] == 30.0
    r = _synthetic_matched(-0.02)           # branch 1 stable: the first crossing (branch 0) is the mechanism
    assert r.flutter_speed_m_s == 26.7
    assert r.mechanism() == {"mode": "a 20 Hz", "speed_m_s": 26.7, "frequency_hz": 20.0, "from_first_speed": False}
    assert r.summary(vg_table=False)["flutter_frequency_hz"] == 20.0


def test_envelope_map_base_factors(bush):
    d = fm.envelope_map(bush, "elevator", 0.0, points=[(0.5, 0.0)], base_factors={"rudder": 30.0})
    assert d["base_factors"] == {"rudder": 30.0}
    r = fm.matched_flutter(bush, 0.5, 0.0, {"rudder": 30.0, "elevator": 0.0})
    assert d["points"][0]["margin"] == pytest.approx(r.margin) and d["points"][0]["flutters"] == r.flutters


def test_cli_flutter_matched_and_envelope_map(capsys):
    from freeplay_app.cli import main
    assert main(["flutter", "--model", "vla-bush", "--mach", "0.5", "--altitude-ft", "5000", "--surface",
                 "elevator", "--hinge-stiffness-factor", "0", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["surface"] == "elevator" and d["hinge_stiffness_factors"]["elevator"] == 0.0
    assert d["hinge_stiffness_factors"]["rudder"] == 1.0
    assert isinstance(d["beyond_flutter_speed"], bool) and d["vg_table"]
    assert main(["flutter", "--model", "vla-bush", "--mach", "0.5", "--altitude-ft", "400000"]) == 2
    assert main(["flutter", "--model", "vla-bush", "--altitude-ft", "1000"]) == 2
    assert main(["envelope-map", "--model", "vla-bush", "--surface", "rudder", "--altitude-step-ft", "15000",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["envelope"][0] == d["envelope"][-1] and len(d["points"]) >= 3
    assert {"mach", "altitude_ft", "flutters", "margin"} <= set(d["points"][0])


def test_round_up_mm2():
    from models.aero.actuator_sizing import round_up_mm2
    got = [round_up_mm2(a * 1e-6) * 1e6 for a in (0.609, 4.888, 13.0, 1.0695, 0.1001, 67.0, 123.4)]
    np.testing.assert_allclose(got, [0.61, 4.9, 13.0, 1.1, 0.11, 67.0, 130.0], rtol=1e-12)


@pytest.fixture(scope="module")
def actuator():
    import models
    return models.build("vla-actuator")


def test_sizing_bounds_the_elevator_in_the_default_basis(actuator):
    # docs/vla_aero.md "Actuator sizing", first pass (basis 67 / 13 / 5 mm², rudder at its 1.1 mm² floor,
    # ailerons at 5 mm²): the elevator is flutter-free at 4.9 mm² and flutters at 4.49 mm² at the six
    # envelope corners (a rod area is the element's stiffness ratio in the fictitious-mass basis)
    from models.aero.actuator_sizing import envelope_min_margin
    from models.aero.envelope import ENVELOPE
    from models.aero.vla_model import SURFACE_ELEMENTS
    from models.vla import DEFAULT_ACTUATOR_AREAS_M2 as base
    corners = [tuple(p) for p in ENVELOPE[:-1].tolist()]
    mg, _ = envelope_min_margin(actuator, {}, corners)
    assert mg is None or mg > 0                                   # the default envelope is flutter-free

    def ratios(elevator_m2):
        areas = {**base, "rudder": 1.1e-6, "elevator": elevator_m2}
        return {e: areas[s] / base[s] for s in ("rudder", "elevator", "aileron") for e in SURFACE_ELEMENTS[s]}
    mg, at = envelope_min_margin(actuator, ratios(4.9e-6), corners)
    assert mg is None or mg > 0, (mg, at)
    mg, at = envelope_min_margin(actuator, ratios(4.49e-6), corners, stop_at_flutter=True)
    assert mg is not None and mg <= 0, (mg, at)
