"""The study layer (freeplay_app/core): one case for the CLI, the app and Python; import parity."""
from __future__ import annotations

import json
import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import models
from freeplay_app.cli import main
from freeplay_app.core import jobs
from freeplay_app.core.case import Case, load, resolve
from solver.model import save_model

ROOT = Path(__file__).resolve().parents[2]


def cli(capsys, *args):
    rc = main([str(a) for a in args])
    out = capsys.readouterr()
    return rc, out.out, out.err


def cli_json(capsys, *args):
    rc, out, err = cli(capsys, *args, "--json")
    assert rc == 0, err
    return json.loads(out)


# ------------------------------------------------------------------ families
def test_the_registry_answers_the_family_and_kind_question():
    assert models.family_of("vla-bush") == models.family_of("vla-actuator") == "vla"
    assert models.kind_of("vla-actuator") == "actuator" and models.kind_of("airfoil") == "bush"
    assert models.kinds("vla-bush") == ("bush", "actuator") and models.kinds("agard") == ("bush",)
    assert models.variant("vla-bush", "actuator") == "vla-actuator"
    with pytest.raises(ValueError, match="element kind must be one of"):
        models.variant("airfoil", "actuator")
    with pytest.raises(ValueError, match="model must be one of"):
        models.family_of("no-such-model")


def test_no_model_name_is_parsed_for_its_kind():
    """The kind is a property of the case: no code splits a model name at '-' to find it."""
    pat = re.compile(r"""(rpartition|rsplit|split)\(\s*["']-["']""")
    bad = [f"{p.relative_to(ROOT)}:{i}" for d in ("freeplay_app", "models", "solver") for p in (ROOT / d).rglob("*.py")
           for i, line in enumerate(p.read_text().splitlines(), 1) if pat.search(line)]
    assert not bad


def test_element_kind_of_a_case_selects_the_family_member():
    assert load("vla-bush", "actuator").name == "vla-actuator"
    with pytest.raises(ValueError, match="element kind must be one of"):
        load("airfoil", "actuator")


# ------------------------------------------------------------------ one rule set
def test_the_same_rule_refuses_the_same_value_everywhere(capsys):
    from freeplay_app.study import Study
    rc, _, err = cli(capsys, "lco", "--speed", "10", "--freeplay-deg", "40")
    assert rc == 2 and "--freeplay-deg" in err and "<= 30 deg" in err
    with pytest.raises(ValueError, match="<= 30 deg"):
        resolve(Case(speed_m_s=10.0, freeplay_deg=40.0))
    s = Study(run_sweep=False)
    assert not s.apply(freeplay_deg=40.0) and "30" in s.error          # the widget's bounds are the rule's
    assert s.param.freeplay_deg.bounds == (0.0, 30.0)


def test_gap_offset_and_preload_reach_the_solver(capsys):
    d = cli_json(capsys, "lco", "--speed", "10.3", "--duration", "2", "--gap-offset-deg", "0.5",
                 "--preload-nm", "0.05")
    run = jobs.lco(Case(speed_m_s=10.3, duration_s=2.0, gap_offset_deg=0.5, preload_nm=0.05))
    e = run.study.model.element("flap")
    assert e.gap_center_rad == pytest.approx(math.radians(0.5)) and e.preload_nm == 0.05
    assert d["hinge_amplitude_deg"] == pytest.approx(run.doc["hinge_amplitude_deg"], rel=1e-12)
    base = jobs.lco(Case(speed_m_s=10.3, duration_s=2.0)).doc
    assert abs(d["hinge_amplitude_deg"] - base["hinge_amplitude_deg"]) > 1e-3      # the law changed the run
    rc, _, err = cli(capsys, "lco", "--speed", "10.3", "--gap-offset-deg", "3")
    assert rc == 2 and "--gap-offset-deg" in err and "freeplay" in err


def test_hinge_moment_criterion_beside_the_acceleration_one(capsys):
    d = cli_json(capsys, "lco", "--speed", "17.447", "--duration", "3", "--hinge-moment-limit-nm", "5")
    assert d["status"].startswith("lco") and d["hinge_moment_limit_nm"] == 5.0
    # the 10 % criterion: allowable = δ0 / (M_lco / (0.1 M_limit)); the response scales with δ0
    assert d["allowable_freeplay_hinge_moment_deg"] == pytest.approx(2.12 / d["hinge_moment_ratio"], rel=1e-12)


# ------------------------------------------------------------------ import parity
@pytest.fixture(scope="module")
def airfoil_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("models") / "airfoil.npz"
    save_model(models.build("airfoil"), p)
    return p


@pytest.fixture(scope="module")
def hingeless_file(tmp_path_factory):
    """The airfoil with its flap spring folded into the structure: a linear model (no nonlinear element)."""
    m = models.build("airfoil")
    gk = m.gk_free + sum(e.gk for e in m.elements)
    lin = replace(m, name="airfoil-linear", elements=[], gk_free=gk)
    p = tmp_path_factory.mktemp("models") / "linear.npz"
    save_model(lin, p)
    return p


def _numbers(d, prefix=""):
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            if k in ("run_time_s", "model", "csv", "time_s"):
                continue
            out.update(_numbers(v, f"{prefix}/{k}"))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.update(_numbers(v, f"{prefix}/{i}"))
    elif isinstance(d, (int, float)) and not isinstance(d, bool):
        out[prefix] = float(d)
    return out


@pytest.mark.parametrize("command", [
    ["lco", "--speed", "12", "--duration", "2"],
    ["df", "--speeds", "10,17.447"],
    ["sweep", "--speeds", "10,17.447", "--duration", "2"],
    ["flutter", "--speeds", "5:30:1"],
    ["limits", "--speeds", "12,17.447", "--duration", "2", "--workers", "1"],
])
def test_every_command_takes_a_model_file_with_the_registry_results(capsys, airfoil_file, command):
    a = _numbers(cli_json(capsys, *command, "--model", "airfoil"))
    b = _numbers(cli_json(capsys, *command, "--model", airfoil_file))
    assert a.keys() == b.keys() and a
    for k in a:
        assert b[k] == pytest.approx(a[k], rel=1e-9, abs=1e-12), k


def test_model_summary_of_a_model_file(capsys, airfoil_file):
    d = cli_json(capsys, "model", "--model", airfoil_file)
    assert d["n_modes"] == 3 and d["elements"][0]["name"] == "flap" and len(d["modes"]) == 3


@pytest.mark.parametrize("command", [
    ["lco", "--speed", "12"], ["df", "--speeds", "10,12"], ["sweep", "--speeds", "10,12"],
    ["limits", "--speeds", "12"],
])
def test_a_model_without_a_hinge_exits_2_with_one_line(capsys, hingeless_file, command):
    rc, out, err = cli(capsys, *command, "--model", hingeless_file)
    assert rc == 2 and "no nonlinear element" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_a_model_without_a_hinge_still_has_its_flutter_and_summary(capsys, hingeless_file):
    d = cli_json(capsys, "flutter", "--model", hingeless_file, "--speeds", "5:30:1")
    assert d["flutter_speed_m_s"] == pytest.approx(23.85, rel=0.02)
    assert cli_json(capsys, "model", "--model", hingeless_file)["elements"] == []


def test_an_unreadable_model_file_is_refused(capsys, tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    rc, _, err = cli(capsys, "lco", "--model", bad, "--speed", "10")
    assert rc == 2 and "not a readable model file" in err


def test_an_output_folder_is_checked_before_the_run(capsys):
    rc, _, err = cli(capsys, "lco", "--speed", "10", "--csv", "/nonexistent/x.csv")
    assert rc == 2 and "--csv" in err and "does not exist" in err


# ------------------------------------------------------------------ the app's kind switch
def test_the_kind_switch_keeps_the_case(fake_registry):
    from freeplay_app.study import Study
    s = Study(registry=fake_registry, model="pair-bush", run_sweep=False, duration_s=1.0)
    s.apply(freeplay_deg=1.5, speed_m_s=12.0)
    s.element_kind = "actuator"
    assert s.model == "pair-actuator" and s.element_kind == "actuator"
    assert (s.surface, s.freeplay_deg, s.speed_m_s) == ("flap", 1.5, 12.0)
    assert s.lco is not None and s.lco.model.elements[0].kind == "actuator" and not s.error
    s.element_kind = "bush"
    assert s.model == "pair-bush" and (s.freeplay_deg, s.speed_m_s) == (1.5, 12.0)


def test_study_inputs_come_from_the_case_layer():
    from freeplay_app.study import Study
    s = Study(run_sweep=False, speed_m_s=12.0)
    rc = resolve(s.case())
    inp = s.inputs()
    assert inp.speed_m_s == rc.speed_m_s and dict(inp.freeplay_rad) == rc.freeplay_rad
    assert inp.disturbance == rc.disturbance and inp.element == rc.element
    assert np.isclose(inp.density_kg_m3, rc.density_kg_m3)


def test_rfa_check_command(capsys):
    d = cli_json(capsys, "rfa-check", "--model", "airfoil", "--fit", "roger")
    (m,) = d["machs"]
    assert d["passed"] and m["passed"] and m["method"] == "roger" and m["aero_states"] == 12
    (auto,) = cli_json(capsys, "rfa-check", "--model", "airfoil")["machs"]       # default: the time domain's fit
    assert auto["passed"] and auto["aero_states"] <= m["aero_states"] and auto["max_error"] <= m["max_error"]
    names = {c["name"] for c in m["cases"]}
    assert "nominal" in names and any("flap" in n for n in names)
    rc, _, err = cli(capsys, "rfa-check", "--model", "airfoil", "--mach", "0.5")
    assert rc == 2 and "--mach" in err and "tabulated" in err
