"""`freeplay lco` / `freeplay limits` on the aircraft: matched points, surfaces, combined, bad input."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

CLI = [sys.executable, "-m", "freeplay_app.cli"]
POINT = ["--mach", "0.5", "--altitude-ft", "13075"]


def run(*args):
    return subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=600)


def run_here(capsys, *args):
    """``freeplay ARGS`` in this process: (exit status, stderr)."""
    from freeplay_app.cli import main
    try:
        rc = main(list(args))
    except SystemExit as exc:          # argparse errors
        rc = exc.code
    return rc, capsys.readouterr().err


def lco(*args):
    p = run("lco", "--model", "vla-bush", *args, "--duration", "3", "--json")
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("args, words", [
    (["--surface", "elevator", *POINT, "--freeplay-deg", "0"], ["--freeplay-deg", ">= 1e-06"]),
    (["--surface", "elevator", *POINT, "--freeplay-deg", "-0.4"], ["--freeplay-deg", ">= 1e-06"]),
    (["--surface", "elevator", *POINT, "--freeplay-deg", "nan"], ["--freeplay-deg", ">= 1e-06"]),
    (["--surface", "all", *POINT, "--freeplay-deg", "elevator=0.4,rudder=nan"], ["rudder", ">= 1e-06"]),
    (["--surface", "all", *POINT, "--freeplay-deg", "elevator=0"], ["elevator", ">= 1e-06"]),
    (["--surface", "canard", *POINT, "--freeplay-deg", "0.4"], ["--surface", "canard", "elevator", "rudder"]),
    (["--surface", "all", *POINT, "--freeplay-deg", "canard=0.4"], ["--freeplay-deg", "canard", "aileron"]),
    (["--surface", "elevator", "--mach", "0.95", "--altitude-ft", "0", "--freeplay-deg", "0.4"],
     ["--mach", "0.95", "outside", "0.3-0.9"]),
    (["--surface", "elevator", "--mach", "0.3", "--altitude-ft", "0", "--freeplay-deg", "0.4"],
     ["--mach", "outside the flight envelope"]),
    (["--surface", "elevator", "--mach", "0.5", "--altitude-ft", "20000", "--freeplay-deg", "0.4"],
     ["altitude", "20000", "0-15000 ft"]),
    (["--surface", "elevator", "--altitude-ft", "5000", "--freeplay-deg", "0.4"], ["--mach", "required"]),
    (["--mach", "0.5", "--altitude-ft", "5000", "--freeplay-deg", "0.4"], ["--surface", "required"]),
    (["--surface", "elevator", *POINT, "--freeplay-deg", "elevator=0.4"], ["--surface all"]),
])
def test_lco_bad_input_exits_2_naming_the_parameter(args, words, capsys):
    rc, err = run_here(capsys, "lco", "--model", "vla-bush", *args)
    assert rc == 2, (rc, err)
    for w in words:
        assert w in err, (w, err)


@pytest.mark.parametrize("args, words", [
    (["--freeplay-deg", "0"], ["--freeplay-deg", ">= 1e-06"]),
    (["--freeplay-deg", "nan"], ["--freeplay-deg", "finite"]),
    (["--surfaces", "elevator,flap"], ["--surfaces", "flap", "rudder"]),
    (["--at", "0.95,0"], ["--at 0.95,0", "outside"]),
    (["--at", "0.3,0"], ["--at 0.3,0", "outside the flight envelope"]),
    (["--at", "0.5"], ["--at", "MACH,ALTITUDE_FT"]),
    (["--altitude-step-ft", "0"], ["--altitude-step-ft", ">= 100"]),
    (["--workers", "0"], ["--workers", ">= 1"]),
])
def test_limits_bad_input_exits_2_naming_the_parameter(args, words, capsys):
    rc, err = run_here(capsys, "limits", "--model", "vla-bush", *args)
    assert rc == 2, (rc, err)
    for w in words:
        assert w in err, (w, err)


def test_bad_input_in_a_real_process_has_no_traceback():
    p = run("lco", "--model", "vla-bush", "--surface", "canard", *POINT, "--freeplay-deg", "0.4")
    assert p.returncode == 2 and "canard" in p.stderr and "Traceback" not in p.stderr


# ------------------------------------------------------------------ lco at a matched point
def test_lco_matched_point_adds_seat_acceleration_and_allowable_freeplay():
    from solver.atmosphere import matched_point_ft
    d = lco("--surface", "elevator", *POINT, "--freeplay-deg", "0.4")
    v, rho = matched_point_ft(0.5, 13075)
    assert d["speed_m_s"] == pytest.approx(v, rel=1e-12) and d["density_kg_m3"] == pytest.approx(rho, rel=1e-12)
    assert d["mach"] == 0.5 and d["altitude_ft"] == 13075 and d["surface"] == "elevator"
    assert d["element"] == "elevator"
    assert d["freeplay_deg"]["elevator"] == pytest.approx(0.4) and d["freeplay_deg"]["rudder"] == 0.0
    assert d["acceleration_outputs"] == ["seat_ax", "seat_ay", "seat_az"]
    assert d["seat_accel_rms_g"] == d["acceleration_rms_g"]
    assert d["status"].startswith("lco"), d["status"]          # zero elevator stiffness flutters here
    assert d["seat_accel_rms_g"] > 0
    assert d["allowable_freeplay_deg"] == pytest.approx(0.4 * 0.12 / d["seat_accel_rms_g"], rel=1e-9)
    assert d["elements"]["elevator"]["hinge_amplitude_deg"] == pytest.approx(d["hinge_amplitude_deg"], rel=1e-12)


def test_lco_allowable_freeplay_does_not_depend_on_the_freeplay_of_the_run():
    a = lco("--surface", "elevator", *POINT, "--freeplay-deg", "0.4")
    b = lco("--surface", "elevator", *POINT, "--freeplay-deg", "0.8")
    assert b["hinge_amplitude_deg"] == pytest.approx(2 * a["hinge_amplitude_deg"], rel=1e-3)
    assert b["allowable_freeplay_deg"] == pytest.approx(a["allowable_freeplay_deg"], rel=1e-3)


def test_lco_all_surfaces_with_per_surface_freeplay():
    d = lco("--surface", "all", *POINT, "--freeplay-deg", "elevator=0.4", "--freeplay-deg", "rudder=0.3,aileron=1")
    fp = d["freeplay_deg"]
    assert fp["elevator"] == pytest.approx(0.4) and fp["rudder"] == pytest.approx(0.3)
    assert fp["aileron_left"] == pytest.approx(1.0) and fp["aileron_right"] == pytest.approx(1.0)
    assert d["surface"] == "all" and d["element"] == "elevator"
    assert set(d["elements"]) == {"aileron_left", "aileron_right", "elevator", "rudder"}
    if d["status"].startswith("lco"):
        s = d["allowable_scale"]
        assert s == pytest.approx(0.12 / d["seat_accel_rms_g"], rel=1e-12)
        assert d["allowable_freeplay_deg"]["rudder"] == pytest.approx(0.3 * s, rel=1e-12)
    # surfaces left out have no freeplay
    e = lco("--surface", "all", *POINT, "--freeplay-deg", "elevator=0.4")
    assert e["freeplay_deg"]["rudder"] == 0.0 and e["freeplay_deg"]["aileron_left"] == 0.0


def test_lco_human_output_names_the_point():
    p = run("lco", "--model", "vla-bush", "--surface", "elevator", *POINT, "--freeplay-deg", "0.4", "--duration", "1")
    assert p.returncode == 0, p.stderr
    assert "Mach 0.5, 13075 ft" in p.stdout and "elevator ±0.400" in p.stdout


# ------------------------------------------------------------------ limits
@pytest.mark.slow
def test_limits_at_explicit_points_with_combined():
    p = run("limits", "--model", "vla-bush", "--surfaces", "elevator,rudder", "--at", "0.5,13075", "--at", "0.5,5000",
            "--combined", "--workers", "2", "--duration", "3", "--json")
    assert p.returncode == 0, p.stderr
    assert p.stderr == ""                    # no progress bar when stderr is not a terminal
    d = json.loads(p.stdout)
    rows = {r["surface"]: r for r in d["surfaces"]}
    assert set(rows) == {"elevator", "rudder"}
    for r in rows.values():
        assert {"surface", "allowable_freeplay_deg", "mach", "altitude_ft", "seat_accel_rms_g"} <= set(r)
        assert len(r["points"]) == 2
        allow = [q["allowable_freeplay_deg"] for q in r["points"] if q["allowable_freeplay_deg"] is not None]
        if r["allowable_freeplay_deg"] is None:
            assert not allow and r["mach"] is None
        else:
            assert r["allowable_freeplay_deg"] == pytest.approx(min(allow))
            # δ_allow = δ0 · 0.12 g / a_rms at the critical point (δ0 = 1 deg by default)
            assert r["allowable_freeplay_deg"] == pytest.approx(0.12 / r["seat_accel_rms_g"], rel=1e-9)
            assert (r["mach"], r["altitude_ft"]) in [(0.5, 13075.0), (0.5, 5000.0)]
    el = rows["elevator"]
    assert el["allowable_freeplay_deg"] is not None          # elevator LCO expected at these points
    c = d["combined"]
    assert c is not None and set(c) == {"fixed-tightest", "uniform"}
    with_lco = [k for k, r in rows.items() if r["allowable_freeplay_deg"] is not None]
    tight = min(with_lco, key=lambda k: rows[k]["allowable_freeplay_deg"])
    ft = c["fixed-tightest"]
    assert ft["tightest_surface"] == tight
    assert ft["freeplay_deg"][tight] == pytest.approx(rows[tight]["allowable_freeplay_deg"], rel=1e-12)
    for k in with_lco:
        assert c["uniform"]["freeplay_deg"][k] <= rows[k]["allowable_freeplay_deg"] * (1 + 1e-9)
    assert c["uniform"]["seat_accel_rms_g"] == pytest.approx(0.12, rel=2e-2)
    assert d["combined_search"]["surfaces_without_lco"] == [k for k in rows if k not in with_lco]
    assert len(d["combined_search"]["uniform_points"]) == 2
    assert d["runs"] >= 4


def test_limits_default_table_surfaces_and_grid():
    import models
    from freeplay_app.core.case import surface_groups, table_surfaces
    from freeplay_app.core.jobs import envelope_grid_points
    from freeplay_app.core.envelope import inside_boundary
    from solver.atmosphere import matched_point_ft
    m = models.build_cached("vla-bush")
    assert table_surfaces(m) == ["aileron", "elevator", "rudder"]
    assert surface_groups(m)["aileron"] == ("aileron_left", "aileron_right")
    pts = envelope_grid_points(m, 500.0)
    assert len(pts) == 68
    assert {p.flight_mach for p in pts} == {0.3, 0.5, 0.7, 0.9}
    for p in pts:
        assert inside_boundary(p.flight_mach, p.altitude_ft, m.meta["envelope"]["boundary"])
        v, rho = matched_point_ft(p.flight_mach, p.altitude_ft)
        assert (p.speed_m_s, p.density_kg_m3, p.mach) == (v, rho, p.flight_mach)
    # both M 0.5 corners of the envelope are on the grid at a 500 ft step? 13075 is not a multiple of 500
    assert max(p.altitude_ft for p in pts if p.flight_mach == 0.5) == 13000.0


def test_grid_of_a_generic_envelope_model(fake_registry):
    from freeplay_app.core.jobs import envelope_grid_points
    from freeplay_app.core.envelope import inside_boundary
    m = fake_registry.build("envelope")
    pts = envelope_grid_points(m, 2500.0, mach_values=[0.01, 0.03, 0.06])
    b = m.meta["envelope"]["boundary"]
    assert pts and all(inside_boundary(p.flight_mach, p.altitude_ft, b) for p in pts)
    # the polygon's top edge falls from 10,000 ft at Mach 0.01 to 5,000 ft at Mach 0.06
    assert max(p.altitude_ft for p in pts if p.flight_mach == 0.06) == 5000.0
    assert max(p.altitude_ft for p in pts if p.flight_mach == 0.01) == 10000.0
    with pytest.raises(ValueError, match="altitude.step"):
        envelope_grid_points(m, float("nan"))


# the progress bar: tests/freeplay_app/test_cli_progress.py


def test_freeplay_argument_parser():
    import argparse
    from freeplay_app.cli import _freeplay_arg
    assert _freeplay_arg("0.4") == 0.4
    assert _freeplay_arg("elevator=0.4, rudder=0.3") == {"elevator": 0.4, "rudder": 0.3}
    for bad in ("x", "elevator=", "=0.3", "elevator=0.4,rudder"):
        with pytest.raises(argparse.ArgumentTypeError, match="--freeplay-deg"):
            _freeplay_arg(bad)
    # the range (0 < δ0 <= 30 deg) is the study layer's rule, the same for every front end
    from freeplay_app.core.case import Case, resolve
    for bad in (0.0, -1.0, 31.0, float("inf"), float("nan")):
        with pytest.raises(ValueError, match=r"--freeplay-deg .*>= 1e-06 and <= 30 deg"):
            resolve(Case(model="airfoil", speed_m_s=10.0, freeplay_deg=bad), {"freeplay_deg": "--freeplay-deg"})
    assert math.isfinite(_freeplay_arg("1e-3")) and math.isnan(_freeplay_arg("nan"))
    assert np.isclose(_freeplay_arg("aileron=10")["aileron"], 10.0)
