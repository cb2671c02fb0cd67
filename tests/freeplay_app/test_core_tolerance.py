"""Tolerance studies (freeplay_app.core.tolerance) and the tolerance fields of the case layer."""
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import eigh

import models
from freeplay_app.core import sweep
from freeplay_app.core.case import Case, resolve, with_tolerances
from freeplay_app.core.tolerance import tolerance_band, tolerance_study
from solver.limits import FlightPoint, surface_limit

ROOT = Path(__file__).resolve().parents[2]


def _row(surface, k, z, alt, allow, status="ok"):
    return {"surface": surface, "hinge_stiffness_factor": k, "structural_damping": z, "mach": 0.5,
            "altitude_ft": alt, "allowable_freeplay_deg": allow, "status": status, "error": None}


def test_band_is_min_median_max_of_the_cases_own_minima():
    rows = [_row("elevator", 0.8, 0.0, 0, 0.30), _row("elevator", 0.8, 0.0, 5000, 0.20),    # case: 0.20
            _row("elevator", 1.0, 0.0, 0, 0.50), _row("elevator", 1.0, 0.0, 5000, None),    # case: 0.50
            _row("elevator", 1.2, 0.0, 0, 0.90), _row("elevator", 1.2, 0.0, 5000, 0.70),    # case: 0.70
            _row("rudder", 1.0, 0.0, 0, None), _row("rudder", 1.0, 0.0, 5000, None),        # no LCO at all
            _row("rudder", 1.2, 0.0, 0, 0.4), _row("rudder", 1.2, 0.0, 5000, None, status="failed")]
    b = tolerance_band(rows)
    e = b["elevator"]
    assert (e["min_deg"], e["median_deg"], e["max_deg"]) == (0.20, 0.50, 0.70)
    assert e["min_case"] == {"hinge_stiffness_factor": 0.8, "structural_damping": 0.0}
    assert [c["critical"]["altitude_ft"] for c in e["cases"]] == [5000, 0, 5000]
    r = b["rudder"]
    # a failed point: its case cannot vouch for a limit (listed, not in the band); no LCO: no limit, counted
    assert r["min_deg"] is None and r["cases_without_lco"] == 1 and len(r["failed_cases"]) == 1
    assert r["failed_cases"][0]["case"]["hinge_stiffness_factor"] == 1.2


def test_bad_rows_are_refused():
    with pytest.raises(ValueError, match="rows"):
        tolerance_band([])
    with pytest.raises(ValueError, match="allowable_freeplay_deg"):
        tolerance_band([{"surface": "a", "status": "ok"}])
    with pytest.raises(ValueError, match="fields"):
        tolerance_band([_row("a", 1.0, 0.0, 0, 0.1)], fields=("mass",))


def test_with_tolerances_scales_the_elements_and_adds_modal_damping():
    m = models.build_cached("vla-actuator")
    t = with_tolerances(m, 0.8, 0.03)
    for a, b in zip(m.elements, t.elements):
        assert b.stiffness == pytest.approx(0.8 * a.stiffness) and b.total_stiffness == pytest.approx(
            0.8 * a.total_stiffness)
        assert np.allclose(b.gk, 0.8 * a.gk)
    lam, phi = eigh(t.gk_nominal, t.gm)
    w = np.sqrt(np.clip(lam, 0, None))
    c = phi.T @ (t.gc - m.gc) @ phi
    assert np.allclose(np.diag(c)[w > 1] / (2 * w[w > 1]), 0.03, rtol=1e-6)
    assert with_tolerances(m) is m
    with pytest.raises(ValueError, match="hinge stiffness factor.*> 0"):
        with_tolerances(m, 0.0)
    with pytest.raises(ValueError, match="structural damping"):
        resolve(Case(model="airfoil", speed_m_s=12.0, structural_damping=0.5))


def test_tolerance_study_on_the_serial_engine_is_surface_limit_on_the_changed_model():
    defn = sweep.SweepDefinition.from_dict({
        "model": "airfoil", "analyses": ["allowable"], "outputs": ["element", "allowable_freeplay_deg"],
        "base": {"freeplay_deg": 1.0, "duration_s": 2.0, "disturbance": "modal", "disturbance_amplitude": 0.01},
        "grid": {"speed_m_s": [12.0, 17.447], "hinge_stiffness_factor": [0.8, 1.2],
                 "structural_damping": [0.0, 0.02]}})
    out = tolerance_study(defn, None, serial=True)
    band = out["bands"]["flap"]
    assert out["run"]["computed"] == 8 and len(band["cases"]) == 4
    assert band["min_deg"] <= band["median_deg"] <= band["max_deg"] and band["min_deg"] < band["max_deg"]
    # the case's allowable is the minimum over the speeds of surface_limit on the model with that tolerance
    from solver.timedomain import Disturbance
    m = with_tolerances(models.build_cached("airfoil"), 0.8, 0.02)
    pts = [FlightPoint(v, m.meta["density_kg_m3"], float(m.gaf.mach[0]), "") for v in (12.0, 17.447)]
    from freeplay_app.core.case import rfa_kwargs              # the gated fit of every time-domain job
    ref = surface_limit(m, "flap", pts, math.radians(1.0), Disturbance("modal", 0.01), duration_s=2.0,
                        **rfa_kwargs())
    case = next(c for c in band["cases"] if c["case"] == {"hinge_stiffness_factor": 0.8, "structural_damping": 0.02})
    assert case["allowable_freeplay_deg"] == pytest.approx(math.degrees(ref.allowable_rad), rel=1e-12)


def test_the_example_definition_reads():
    d = sweep.load(ROOT / "docs" / "examples" / "tolerance_study.toml")
    assert "allowable" in d.analyses and len(sweep.points(d)) == 162
