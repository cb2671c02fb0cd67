"""`freeplay import` and `--model path.npz`, run as real subprocesses."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

CLI = [sys.executable, "-m", "freeplay_app.cli"]
DATA = Path(__file__).resolve().parents[1] / "models" / "nastran" / "data"


def run(*args):
    return subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def hinged(tmp_path_factory):
    out = tmp_path_factory.mktemp("imp") / "hw.npz"
    p = run("import", "--op2", DATA / "hinged_wing.op2", "--bdf", DATA / "hinged_wing.bdf",
            "--study", DATA / "hinged_wing.toml", "--out", out, "--json")
    assert p.returncode == 0, p.stderr
    return out, json.loads(p.stdout)


def test_import_report(hinged):
    out, d = hinged
    assert out.is_file() and d["aero_route"] == "dlm" and d["n_modes"] == 8 and d["n_grids"] == 10
    assert d["aero"]["n_boxes"] == 56 and d["elements"][0]["name"] == "flap" and d["elements"][0]["concentrated"]
    assert d["acceleration_criterion"] == ["seat_x", "seat_y", "seat_z"] and d["warnings"] == []


def test_analyses_on_the_imported_model(hinged):
    out, _ = hinged
    free = json.loads(run("flutter", "--model", out, "--hinge-stiffness-factor", "0", "--json").stdout)
    nominal = json.loads(run("flutter", "--model", out, "--json").stdout)
    assert nominal["flutter_speed_m_s"] is None                   # no flutter to 80 m/s with the spring
    vf = free["flutter_speed_m_s"]
    assert 5.0 < vf < 80.0                                        # free flap: flutters inside the envelope
    p = run("lco", "--model", out, "--speed", 1.4 * vf, "--freeplay-deg", "1", "--disturbance", "hinge",
            "--duration", "3", "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["status"].startswith("lco") and d["hinge_amplitude_deg"] > 1.0
    assert d["allowable_freeplay_deg"] > 0 and d["integrator"] == "exact"


@pytest.fixture(scope="module")
def bah_dir():
    from models.nastran.bah import bah_data_dir
    return bah_data_dir()                                   # packaged with models.nastran: always there


def test_bah_route_a_flutter_matches_the_f06(bah_dir, tmp_path):
    out = tmp_path / "bah.npz"
    p = run("import", "--op2", bah_dir / "bah_plane_qhh.op2", "--op4", bah_dir / "bah_plane_qhh.op4",
            "--bdf", bah_dir / "bah_plane_qhh.bdf", "--f06", bah_dir / "bah_plane_qhh.f06", "--out", out)
    assert p.returncode == 0, p.stderr
    assert "no real eigenvector table" in p.stdout               # said, not hidden
    p = run("flutter", "--model", out, "--mach", "0.2", "--density", "1.225", "--speeds", "30:450:15", "--json")
    assert p.returncode == 0, p.stderr
    elastic = [c for c in json.loads(p.stdout)["crossings"] if c["onset"] and c["frequency_hz"] > 0.5]
    assert elastic, p.stdout
    from models.nastran.f06 import read_flutter_summary    # the F06's crossing, point 4 at M 0.2
    pt = next(q for q in read_flutter_summary(bah_dir / "bah_plane_qhh.f06") if q.mach == 0.2 and q.point == 4)
    i = next(j for j in range(pt.n - 1) if pt.damping[j] < 0 <= pt.damping[j + 1])
    t = -pt.damping[i] / (pt.damping[i + 1] - pt.damping[i])
    v06 = pt.velocity[i] + t * (pt.velocity[i + 1] - pt.velocity[i])
    assert abs(elastic[0]["speed_m_s"] / v06 - 1) < 0.01


@pytest.mark.parametrize("args, message", [
    (["--op2", DATA / "hinged_wing.op2", "--op4", DATA / "hinged_wing.op2"], "--op4 needs --bdf"),
    (["--op2", DATA / "hinged_wing.bdf", "--bdf", DATA / "hinged_wing.bdf"], "not an OP2"),
    (["--op2", DATA / "nothere.op2", "--bdf", DATA / "hinged_wing.bdf"], "no such file"),
])
def test_import_errors_exit_2_with_a_message(tmp_path, args, message):
    p = run("import", *args, "--out", tmp_path / "m.npz")
    assert p.returncode == 2 and message in p.stderr and "Traceback" not in p.stderr


def test_study_with_unknown_grid_and_truncated_op2(tmp_path):
    bad = tmp_path / "s.toml"
    bad.write_text((DATA / "hinged_wing.toml").read_text().replace("grid = 5", "grid = 4711"))
    p = run("import", "--op2", DATA / "hinged_wing.op2", "--bdf", DATA / "hinged_wing.bdf", "--study", bad,
            "--out", tmp_path / "m.npz")
    assert p.returncode == 2 and "grid 4711 is not in the modes" in p.stderr
    cut = tmp_path / "cut.op2"
    cut.write_bytes((DATA / "hinged_wing.op2").read_bytes()[:5000])
    p = run("import", "--op2", cut, "--bdf", DATA / "hinged_wing.bdf", "--out", tmp_path / "m.npz")
    assert p.returncode == 2 and "truncated" in p.stderr and "Traceback" not in p.stderr


def test_model_argument_errors(tmp_path):
    p = run("flutter", "--model", tmp_path / "none.npz")
    assert p.returncode == 2 and "no such model file" in p.stderr
    p = run("flutter", "--model", "boeing-747")
    assert p.returncode == 2 and "--model must be one of" in p.stderr
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    p = run("flutter", "--model", junk)
    assert p.returncode == 2 and "not a readable model file" in p.stderr


# ---- the deck's flight conditions (issue 14, import parity) ------------------------------------------------------
def _f06_crossing(f06, mach, point):
    """The F06's crossing of one tracked root: g interpolated linearly between the bracketing velocities."""
    from models.nastran.f06 import read_flutter_summary
    pt = next(q for q in read_flutter_summary(f06) if q.mach == mach and q.point == point)
    i = next(j for j in range(pt.n - 1) if pt.damping[j] < 0 <= pt.damping[j + 1])
    t = -pt.damping[i] / (pt.damping[i + 1] - pt.damping[i])
    return pt.velocity[i] + t * (pt.velocity[i + 1] - pt.velocity[i]), pt.frequency[i] + t * (
        pt.frequency[i + 1] - pt.frequency[i])


def _import_bah(bah_dir, bdf, out, *extra):
    p = run("import", "--op2", bah_dir / "bah_plane_qhh.op2", "--op4", bah_dir / "bah_plane_qhh.op4",
            "--bdf", bdf, "--f06", bah_dir / "bah_plane_qhh.f06", "--out", out, *extra)
    assert p.returncode == 0, p.stderr
    return p


def test_every_command_on_the_bah_worked_example(bah_dir, tmp_path):
    """The BAH import (no study file: no hinge) through every command: the time-domain ones exit 2 with one
    line naming the missing nonlinear element; flutter, model and rfa-check run on it."""
    out = tmp_path / "bah.npz"
    _import_bah(bah_dir, bah_dir / "bah_plane_qhh.bdf", out)
    for args in (["lco", "--speed", "100"], ["df", "--speeds", "100,200"], ["sweep", "--speeds", "100,200"],
                 ["limits", "--speeds", "100"]):
        p = run(*args, "--model", out)
        assert p.returncode == 2 and "no nonlinear element" in p.stderr, (args, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    d = json.loads(run("model", "--model", out, "--json").stdout)
    assert d["n_modes"] == 10 and d["elements"] == []
    p = run("envelope-map", "--model", out)
    assert p.returncode == 2 and "aircraft" in p.stderr
    d = json.loads(run("rfa-check", "--model", out, "--mach", "0", "--fit", "roger", "--json").stdout)
    assert d["machs"][0]["mach"] == 0.0 and d["machs"][0]["method"] == "roger"


def test_bah_pk_deck_without_flags_gives_its_own_f06_flutter_point(bah_dir, tmp_path):
    """Plain `freeplay flutter --model bah.npz`: both PK cards flown over their own velocity lists, and the crossing
    interpolated as Nastran does is the F06's (394.03 m/s, 3.178 Hz at Mach 0.2)."""
    out = tmp_path / "bah.npz"
    p = _import_bah(bah_dir, bah_dir / "bah_plane_qhh.bdf", out)
    assert "from the deck: FLUTTER 501 (PK): Mach 0, 1 density 1.225 kg/m^3, 22 velocities" in p.stdout
    assert "from the deck: FLUTTER 502 (PK): Mach 0.2, 1 density 1.225 kg/m^3, 30 velocities 30..450" in p.stdout
    d = json.loads(run("flutter", "--model", out, "--json").stdout)
    assert d["flight_source"] == "deck" and [r["flutter_card"] for r in d["paths"]] == [501, 502]
    v06, f06 = _f06_crossing(bah_dir / "bah_plane_qhh.f06", 0.2, 4)
    assert d["mach"] == 0.2 and d["flutter_mode"] == 3
    assert abs(d["flutter_speed_m_s"] / v06 - 1) < 1e-3 and abs(d["flutter_frequency_hz"] / f06 - 1) < 1e-3
    assert d["density_kg_m3"] == pytest.approx(1.225, rel=1e-12)
    assert d["dynamic_pressure_pa"] == pytest.approx(0.5 * 1.225 * d["flutter_speed_m_s"] ** 2, rel=1e-3)
    # a crossing below the GAF table (the rigid-body root, k < 0.001) is listed, never taken as flutter
    # (the batched p-k of solver.pk no longer finds the spurious one the frozen-k iteration found there)
    low = [c for c in d["crossings"] if not c["in_table"]]
    assert all(c["reduced_frequency"] < 1e-3 for c in low)


@pytest.mark.slow
def test_pknl_deck_without_flags_follows_its_path(bah_dir, tmp_path):
    """tests/models/nastran/data/bah_pknl.bdf (the BAH deck with a PKNL card, 15 paired density-velocity points):
    imported and flown without flags, the crossing along the path is the one a fixed-density analysis at the
    crossing's density finds (speed, frequency, dynamic pressure within 0.5 %)."""
    out = tmp_path / "pknl.npz"
    p = _import_bah(bah_dir, DATA / "bah_pknl.bdf", out, "--json")
    rep = json.loads(p.stdout)
    (fc,) = rep["flight_conditions"]
    assert fc["method"] == "PKNL" and fc["flutter_card"] == 502
    path = fc["path"]
    assert len(path["density_kg_m3"]) == len(path["speed_m_s"]) == len(path["mach"]) == 15
    assert path["speed_m_s"][0] == 320.0 and path["density_kg_m3"][0] == pytest.approx(1.08 * 1.225)
    assert "path of 15 paired points" in fc["description"]
    p = run("flutter", "--model", out, "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["flight_source"] == "deck" and d["paths"][0]["n_points"] == 15
    rho, v, f, q = (d[k] for k in ("density_kg_m3", "flutter_speed_m_s", "flutter_frequency_hz",
                                   "dynamic_pressure_pa"))
    assert 1.1515 < rho < 1.323 and 320 < v < 460 and f > 1.0
    fixed = json.loads(run("flutter", "--model", out, "--mach", "0.2", "--density", repr(rho), "--speeds",
                           "15:480:15", "--json").stdout)
    ref = next(c for c in fixed["crossings"] if c["onset"] and c["mode"] == d["flutter_mode"])
    assert abs(v / ref["speed_m_s"] - 1) < 5e-3
    assert abs(f / ref["frequency_hz"] - 1) < 5e-3
    assert abs(q / (0.5 * rho * ref["speed_m_s"] ** 2) - 1) < 5e-3
    human = run("flutter", "--model", out).stdout
    assert "FLUTTER 502 (PKNL)" in human and "dynamic pressure" in human


def test_k_method_deck_reduced_frequencies_are_not_velocities(bah_dir, tmp_path):
    """A KE variant of the PKNL fixture: its FLFACT 6 holds reduced frequencies; they are kept as such, never as
    speeds; flutter says it is a K-method deck and runs p-k at its densities over the model's speed range."""
    for inc in ("structure_bah.inc", "aero_bah.inc", "interface_bah.inc"):
        (tmp_path / inc).write_text((DATA / inc).read_text())
    text = (DATA / "bah_pknl.bdf").read_text()
    text = text.replace("FLUTTER, 502, PKNL,", "FLUTTER, 502, KE,").replace(
        "FLFACT,4,1.08, THRU, 0.94, 15", "FLFACT,4,1.").replace("FLFACT,5,.2, THRU, .2, 15", "FLFACT,5,.2").replace(
        "FLFACT,6,320., THRU, 460., 15", "FLFACT,6,0.05, THRU, 0.5, 10")
    assert "KE" in text and "0.05, THRU" in text
    (tmp_path / "ke.bdf").write_text(text)
    out = tmp_path / "ke.npz"
    p = _import_bah(bah_dir, tmp_path / "ke.bdf", out, "--json")
    rep = json.loads(p.stdout)
    (fc,) = rep["flight_conditions"]
    assert fc["method"] == "KE" and fc["reduced_frequencies"] == pytest.approx(list(np.linspace(0.05, 0.5, 10)))
    assert "velocities_m_s" not in fc and "path" not in fc and "speed_range_m_s" not in rep["flight"]
    assert "reduced frequencies" in fc["description"]
    p = run("flutter", "--model", out, "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["flight_source"] == "deck K-method" and any("not velocities" in n for n in d["notes"])
    speeds = [row["speed_m_s"] for row in d["paths"][0]["vg_table"]]
    assert min(speeds) >= 2.0 - 1e-9 and max(speeds) == pytest.approx(100.0)   # the model's range, not 0.05..0.5
