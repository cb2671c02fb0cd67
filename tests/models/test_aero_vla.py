"""Aircraft GAFs of the VLA, its surface tables, actuator sizing and the flutter CLI (issue 5); the p-k and
matched-point analyses are tested in tests/solver/test_pk.py and test_flutter.py."""
from __future__ import annotations

import json

import numpy as np
import pytest

from models.aero.vla_gaf import (FINGERPRINT_TOL, VLA_K, VLA_MACH, shipped_path, vla_box_modes, vla_gaf_fingerprint,
                                 vla_gaf_tables)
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
            # the loader's rule (models.aero.vla_gaf._load): the stored fingerprint within FINGERPRINT_TOL of the
            # structure's. The exact key (modes rounded to 7 digits) is not: builds on other CPUs/BLAS differ by
            # ~2e-7 in the rigid-body eigenspace, which can flip a rounded digit.
            fp = vla_gaf_fingerprint(grid, vla_box_modes(s, grid))
            assert np.max(np.abs(d["fingerprint"] - fp)) <= FINGERPRINT_TOL, \
                f"{v}: shipped GAFs are stale for this structure (regenerate them)"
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
    # bitwise-equal structures give 1e-10; a structure built on another CPU/BLAS differs by ~2e-7 in its
    # rigid-body eigenspace (models.aero.vla_gaf.FINGERPRINT_TOL), measured 1.4e-8 relative in these GAFs
    # (2026-12-25 machine); a real change of the structure, panels or kernel moves them by far more
    assert np.abs(t.q[0] - ref).max() <= 1e-6 * scale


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


def test_surface_factors_with_base(bush):
    from models.aero.vla_model import surface_factors
    assert surface_factors("all", 0.5) == 0.5
    assert surface_factors("elevator", 0.0, {"rudder": 30.0, "elevator": 2.0}) == {"rudder": 30.0, "elevator": 0.0}
    assert surface_factors(None, 0.0, {"rudder": 30.0}) == {e.name: 0.0 for e in bush.elements}
    with pytest.raises(ValueError, match="surface"):
        surface_factors("canard", 0.0)
    from models.aero.actuator_sizing import size_actuators
    with pytest.raises(ValueError, match="actuator"):
        size_actuators(bush, None)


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
