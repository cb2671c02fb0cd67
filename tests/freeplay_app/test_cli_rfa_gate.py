"""Time-domain commands run on the gated RFA (issue 15): refused with exit 2 and one line where the fit fails
its check against p-k, run with ``--accept-rfa`` carrying the failed check, and an ``rfa_check`` block in the
JSON of every time-domain command.  Real subprocesses (the gate cache is the session's temporary one)."""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

import models
from solver.model import GafTable, save_model

CLI = [sys.executable, "-m", "freeplay_app.cli"]


def run(*args):
    return subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def bad_model(tmp_path_factory):
    """The airfoil with a long pure delay in one GAF entry (a wing-to-tail-like lag no fit of up to 8 lags
    follows: every candidate of the selection fails the gate, 19 tried)."""
    m = models.build("airfoil")
    k = m.gaf.k
    q = m.gaf.q[0].copy()
    q[:, 1, 0] += np.abs(q[:, 1, 0]).max() * np.exp(-1j * k * 20.0)
    bad = dataclasses.replace(m, name="delayed", gaf=GafTable([0.0], k, q[None], m.gaf.ref_chord_m))
    path = tmp_path_factory.mktemp("gate") / "delayed.npz"
    save_model(bad, path)
    return path


def test_lco_is_refused_with_one_line_and_accepted_on_request(bad_model):
    p = run("lco", "--model", bad_model, "--speed", 8, "--freeplay-deg", 2, "--duration", 1, "--json")
    assert p.returncode == 2 and p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    msg = lines[0]
    assert msg.startswith("freeplay: error: RFA gate failed at Mach 0: nominal: state-space flutter speed")
    assert "p-k" in msg and "--accept-rfa" in msg and "fits tried, none passes" in msg
    p = run("lco", "--model", bad_model, "--speed", 8, "--freeplay-deg", 2, "--duration", 1, "--json",
            "--accept-rfa")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    rc = d["rfa_check"]
    assert rc["passed"] is False and rc["accepted"] is True and len(rc["machs"]) == 1
    b = rc["machs"][0]
    assert b["mach"] == 0.0 and not b["passed"] and b["accepted"] and b["failed_check"].startswith("nominal: ")
    assert b["max_fit_error"] > 0.5 and b["aero_states"] > 0 and abs(b["d_speed"]) > 0.02
    assert any(w.startswith("accepted although it failed the RFA gate") for w in d["warnings"])
    human = run("lco", "--model", bad_model, "--speed", 8, "--freeplay-deg", 2, "--duration", 1, "--accept-rfa")
    assert human.returncode == 0 and "gate FAILED (accepted: --accept-rfa)" in human.stdout


def test_sweep_and_limits_are_refused_before_any_run(bad_model):
    for args in (("sweep", "--speeds", "6,8"), ("limits", "--speeds", "6,8")):
        p = run(*args, "--model", bad_model, "--freeplay-deg", 2, "--duration", 0.5, "--json")
        assert p.returncode == 2 and "RFA gate failed at Mach 0" in p.stderr and len(p.stderr.splitlines()) == 1
    p = run("sweep", "--speeds", "6,8", "--model", bad_model, "--freeplay-deg", 2, "--duration", 0.5, "--json",
            "--accept-rfa")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["rfa_check"]["passed"] is False and d["rfa_check"]["accepted"] is True and len(d["rows"]) == 2


def test_time_domain_json_carries_the_passed_check():
    p = run("lco", "--model", "airfoil", "--speed", 10.3, "--freeplay-deg", 2.12, "--duration", 1, "--json")
    assert p.returncode == 0, p.stderr
    rc = json.loads(p.stdout)["rfa_check"]
    assert rc["passed"] is True and rc["accepted"] is False
    b = rc["machs"][0]
    for key in ("method", "n_lags", "aero_states", "max_fit_error", "rms_fit_error", "d_speed", "d_frequency"):
        assert b[key] is not None, key
    assert b["method"] in ("roger", "minimum-state") and abs(b["d_speed"]) <= 0.02 and abs(b["d_frequency"]) <= 0.02
    p = run("limits", "--model", "airfoil", "--speeds", "10.3", "--duration", 1, "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["rfa_check"]["machs"][0]["method"] == b["method"]
    p = run("model", "--model", "airfoil", "--json")
    assert p.returncode == 0, p.stderr
    mb = json.loads(p.stdout)["rfa_check"]
    assert mb["passed"] is True and [x["mach"] for x in mb["machs"]] == [0.0]
    assert mb["machs"][0]["aero_states"] == b["aero_states"]
