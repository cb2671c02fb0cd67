"""``freeplay sweep``: a definition file (in-process here; the cluster is tests/freeplay_app/test_sweep_engine.py),
its errors, and the --model/--speeds shorthand, run as a real subprocess."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from freeplay_app.core import jobs
from freeplay_app.core.case import Case
from freeplay_app.core.jsonify import jsonable

CLI = [sys.executable, "-m", "freeplay_app.cli"]

AIRFOIL = """
model = "airfoil"
analyses = ["lco"]
outputs = ["hinge_amplitude_deg", "lco_status"]
[base]
duration_s = 0.5
[grid]
speed_m_s = [8.0, 12.0, 600.0]
"""


def run(*args, cwd=None):
    return subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=600, cwd=cwd)


def test_definition_file_runs_and_resumes(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text(AIRFOIL)
    p = run("sweep", str(toml), "--serial", "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert (d["total"], d["computed"], d["skipped"], d["failed"]) == (3, 3, 0, 1)
    assert d["folder"] == str(tmp_path / "s.results") and (tmp_path / "s.results" / "manifest.json").is_file()
    assert [r["status"] for r in d["rows"]] == ["ok", "ok", "failed"] and "speed range" in d["rows"][2]["error"]
    p = run("sweep", str(toml), "--serial")
    assert p.returncode == 0 and "0 computed, 3 already in the results, 0 failed" in p.stdout
    assert "failed point 2: speed_m_s 600 m/s is outside" in p.stdout


@pytest.mark.parametrize("args, word", [
    (["--speeds", "5,6"], "--speeds: the definition file"),
    (["--plot", "map.html"], "--plot maps over Mach x altitude"),
    (["--serial", "--workers", "2"], "--serial runs in this process"),
    (["--scheduler", "localhost:8786"], "scheduler must be an address like tcp://"),
])
def test_definition_file_errors_exit_2(tmp_path, args, word):
    toml = tmp_path / "s.toml"
    toml.write_text(AIRFOIL)
    p = run("sweep", str(toml), *args, cwd=tmp_path)
    assert p.returncode == 2 and word in p.stderr and "Traceback" not in p.stderr, p.stderr


def test_bad_definition_names_the_field(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text(AIRFOIL.replace("duration_s = 0.5", "duration_s = -1"))
    p = run("sweep", str(toml), "--serial")
    assert p.returncode == 2 and "base.duration_s" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "s.results").exists()


def test_speeds_shorthand_prints_what_it_printed_before():
    case = Case(model="airfoil", freeplay_deg=2.12, duration_s=1.0)
    _, doc = jobs.sweep(case, [8.0, 12.0, 17.5, 26.0])
    p = run("sweep", "--speeds", "8,12,17.5,26", "--duration", "1", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout) == json.loads(json.dumps(jsonable(doc)))
    p = run("sweep", "--speeds", "8,40", "--duration", "1")
    assert p.returncode == 2 and "--speed 40 m/s is outside the speed range" in p.stderr


@pytest.mark.slow
def test_plot_writes_a_map_with_the_flutter_regions(tmp_path):
    toml = tmp_path / "m.toml"
    toml.write_text('model = "vla-bush"\nanalyses = ["flutter_margin"]\n[base]\nsurface = "aileron"\n'
                    '[envelope]\naltitude_step_ft = 7500.0\nmach_step = 0.2\n')
    p = run("sweep", str(toml), "--serial", "--plot", str(tmp_path / "map.html"), "--plot-output", "flutter_margin",
            "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["failed"] == 0 and any(r["flutters"] for r in d["rows"]) and not all(r["flutters"] for r in d["rows"])
    html = (tmp_path / "map.html").read_text()
    assert "flutters at zero hinge stiffness" in html and "flutter margin (Vf/V - 1)" in html
