from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from scipy.linalg import block_diag

import models
from solver.limits import (FlightPoint, combined_limit, hinge_moment_ratio, initial_condition_table, modal_extremes,
                           scaling_check, surface_limit)
from solver.model import GafTable, ModalModel, NonlinearElement, OutputRow
from solver.study import run_lco
from solver.timedomain import Disturbance

P = FlightPoint(17.447, 1.225, 0.0, "V 17.447")
D = Disturbance("modal", 0.01, mode=0)


def two_airfoils():
    """Two identical, uncoupled airfoils: surfaces 'a' and 'b', criterion = resultant of both plunge accelerations."""
    a = models.build("airfoil")
    n = a.n_modes
    z = np.zeros(n)
    els = []
    for i, name in enumerate("ab"):
        row = np.concatenate([a.elements[0].hinge_row, z] if i == 0 else [z, a.elements[0].hinge_row])
        els.append(NonlinearElement(name, "bush", a.elements[0].stiffness, a.elements[0].freeplay_rad,
                                    a.elements[0].stiffness * np.outer(row, row), row))
    q = np.zeros((1, a.gaf.k.size, 2 * n, 2 * n), complex)
    q[:, :, :n, :n] = a.gaf.q
    q[:, :, n:, n:] = a.gaf.q
    acc = [OutputRow(f"plunge_acc_{s}", np.eye(2 * n)[i * n], 2, "m/s^2") for i, s in enumerate("ab")]
    return ModalModel("two", [f"{m}_{s}" for s in "ab" for m in a.mode_names], block_diag(a.gm, a.gm),
                      block_diag(a.gc, a.gc), block_diag(a.gk_free, a.gk_free), els,
                      GafTable(a.gaf.mach, a.gaf.k, q, a.gaf.ref_chord_m), outputs=acc,
                      meta={"acceleration_outputs": ["plunge_acc_a", "plunge_acc_b"], "density_kg_m3": 1.225})


def test_single_surface_limit_matches_the_single_airfoil():
    # fit="roger" on both (ungated, flagged): the same Roger fit of each block keeps the two airfoils exactly
    # uncoupled and equal to the single one; the gated choices of the two tables differ (a minimum-state fit
    # of the 6-mode table couples its blocks)
    st = run_lco(models.build("airfoil"), P.speed_m_s, disturbance=D, fit="roger")
    lim = surface_limit(two_airfoils(), "a", [P], freeplay_rad=st.freeplay_rad["flap"], disturbance=D, fit="roger")
    assert lim.allowable_rad == pytest.approx(st.allowable_freeplay_rad, rel=1e-6)
    assert lim.critical.point == P


def test_limit_is_the_minimum_over_points_and_runs_on_an_executor():
    pts = [FlightPoint(v, 1.225, 0.0, f"V {v}") for v in (12.0, 17.447, 21.0)]
    with ThreadPoolExecutor(2) as ex:          # any concurrent.futures executor
        lim = surface_limit(models.build("airfoil"), "flap", pts, disturbance=D, executor=ex)
    allow = [p.allowable_rad for p in lim.points]
    assert lim.allowable_rad == min(allow) and lim.critical.allowable_rad == min(allow)


def test_combined_uncoupled_surfaces():
    m = two_airfoils()
    D = Disturbance("modal", 0.01, mode=(0, 3))            # both plunges
    # fit="roger" (ungated, flagged): exactly uncoupled blocks (see test_single_surface_limit_matches_the_single_airfoil)
    rog = {"fit": "roger"}
    la = surface_limit(m, "a", [P], disturbance=D, **rog).allowable_rad
    lb = surface_limit(m, "b", [P], disturbance=D, **rog).allowable_rad
    assert la == pytest.approx(lb, rel=1e-9)
    uni = combined_limit(m, {"a": la, "b": lb}, P, method="uniform", disturbance=D, **rog)
    # uncoupled: the resultant of two equal accelerations is √2 times one
    assert uni.freeplay_rad["a"] / la == pytest.approx(1 / np.sqrt(2), rel=2e-2)
    assert uni.acceleration_rms_g == pytest.approx(0.12, rel=2e-2)
    fixed = combined_limit(m, {"a": la, "b": lb}, P, method="fixed-tightest", disturbance=D, **rog)
    tight, other = ("a", "b") if la <= lb else ("b", "a")     # equal to rounding: either may be the tightest
    # the tightest alone already meets 0.12 g on the resultant, so the other can have (almost) no freeplay
    assert fixed.freeplay_rad[tight] == pytest.approx(min(la, lb)) and fixed.freeplay_rad[other] < 0.05 * lb


def test_scaling_check_is_linear():
    chk = scaling_check(models.build("airfoil"), "flap", P, np.deg2rad(1.0), disturbance=D)
    assert chk["amplitude_ratio"] == pytest.approx(2.0, rel=1e-9)
    assert chk["acceleration_ratio"] == pytest.approx(2.0, rel=1e-9)


def test_hinge_moment_and_modal_tables():
    st = run_lco(models.build("airfoil"), P.speed_m_s, disturbance=D)
    e = st.model.elements[0]
    hm = hinge_moment_ratio(st, 1.0)
    w = st.result.t >= st.metrics.window_start_s
    expected = e.stiffness * (np.abs(st.result.hinge[0][w]).max() - e.freeplay_rad) / 0.1
    assert hm == pytest.approx(expected, rel=1e-9)
    tab = modal_extremes(st)
    assert [r["mode"] for r in tab] == ["plunge", "pitch", "flap"]
    assert tab[2]["max_displacement"] == pytest.approx(np.abs(st.result.hinge[0][w]).max())
    with pytest.raises(ValueError, match="limit_hinge_moment_nm"):
        hinge_moment_ratio(st, 0.0)


def test_initial_condition_table_shows_the_threshold():
    pt = FlightPoint(6.453, 1.225, 0.0)
    rows = initial_condition_table(models.build("airfoil"), pt, [Disturbance("modal", a) for a in (0.001, 0.01)],
                                   duration_s=10.0)
    assert rows[0]["status"] == "decays" and rows[1]["status"].startswith("lco")


def test_bad_input():
    with pytest.raises(ValueError, match="speed_m_s"):
        FlightPoint(-1.0, 1.0)
    with pytest.raises(KeyError):
        surface_limit(models.build("airfoil"), "rudder", [P])
    with pytest.raises(ValueError, match="points"):
        surface_limit(models.build("airfoil"), "flap", [])
    with pytest.raises(ValueError, match="method"):
        combined_limit(models.build("airfoil"), {"flap": 0.01}, P, method="average")


def test_limit_within_a_frequency_band():
    pts = [FlightPoint(v, 1.225, 0.0, f"V {v}") for v in (12.0, 17.447, 21.0)]
    lim = surface_limit(models.build("airfoil"), "flap", pts, disturbance=D)
    lco = [p for p in lim.points if p.allowable_rad is not None]
    freqs = sorted(p.frequency_hz for p in lco)
    assert len(set(np.round(freqs, 3))) >= 2
    # everything within a band above every LCO frequency: the plain limit
    assert lim.within_frequency(freqs[-1] + 1.0) == (lim.allowable_rad, lim.critical)
    # a band below every LCO frequency: nothing
    assert lim.within_frequency(freqs[0] - 0.1) == (None, None)
    # a band between: the minimum over the points inside it only
    cut = 0.5 * (freqs[0] + freqs[1])
    a, c = lim.within_frequency(cut)
    inside = [p for p in lco if p.frequency_hz <= cut]
    assert a == min(p.allowable_rad for p in inside) and c.frequency_hz <= cut


def test_unresolved_point_is_flagged_not_silently_dropped():
    from solver.limits import FlightPoint, surface_limit
    m = models.build_cached("airfoil")
    pts = [FlightPoint(17.447, 1.225, 0.0, "ok"), FlightPoint(1e6, 1.225, 0.0, "overflow")]
    lim = surface_limit(m, "flap", pts, freeplay_rad=np.deg2rad(1.0), duration_s=2.0,
                        disturbance=Disturbance("modal", 0.01 * 1.0 / 2.12))
    assert [p.status for p in lim.points][1] == "unresolved"
    assert lim.allowable_rad is not None and lim.critical.point.label == "ok"
    assert lim.warnings and "1 of 2 points numerically unresolved (1e+06 m/s)" in lim.summary()["warnings"][0]


@pytest.mark.parametrize("speed, rho", [(0.0, 1.225), (17.0, 0.0)])
def test_flight_point_at_rest_or_in_vacuum_refused(speed, rho):
    # issue 16: a 0 m/s point became the critical point of a limit run
    with pytest.raises(ValueError, match="must be finite and > 0"):
        FlightPoint(speed, rho)
