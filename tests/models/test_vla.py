"""The representative VLA: rigid-body properties, control-loop identification,
fictitious-mass basis, bush vs actuator, the modal-model interface, bad input."""
from dataclasses import replace

import numpy as np
import pytest

from models.fem import solve_modes
from models.vla import DEFAULT_ACTUATOR_AREAS_M2, VlaParameters, build_structure, to_modal_model
from models.vla.build import build_fe_variant, control_loop_tables
from models.vla.checks import backup_validation, bush_vs_actuator, fm_tradeoff, rod_formula_check
from models.vla.geometry import ACTUATED_SURFACES
from models.vla.structure import build_fe
from solver.model import GafTable

THESIS_TABLE_4_7 = {"symmetric wing bending": 12.42, "rudder rotation": 14.56, "antisymmetric wing bending": 22.18,
                    "symmetric HT bending": 29.03, "symmetric aileron rotation": 32.95,
                    "antisymmetric aileron rotation": 33.77, "symmetric wing in-plane bending": 37.05,
                    "antisymmetric wing in-plane bending": 42.72, "symmetric elevator rotation": 52.07}


@pytest.fixture(scope="module")
def structures():
    return {v: build_structure(v, cache=False) for v in ("actuator", "bush")}


@pytest.fixture(scope="module")
def fe_actuator():
    return build_fe_variant(VlaParameters(), "actuator", DEFAULT_ACTUATOR_AREAS_M2)


def test_free_free_aircraft_has_six_rigid_body_modes(fe_actuator):
    asm = fe_actuator.fe.assemble()
    f = solve_modes(asm.K, asm.M, 8).frequencies_hz
    assert np.all(np.abs(f[:6]) < 0.01), f[:6]
    assert f[6] > 5.0


def test_rigid_body_mass_properties_match_the_lumped_masses(fe_actuator):
    p = VlaParameters()
    fe = fe_actuator.fe
    R = fe.rigid_body_modes()
    Mrb = R.T @ (fe.global_matrix("M") @ R)
    expected = (p.fuselage_structure_kg + sum(v[0] for v in p.point_masses.values())
                + 2 * (p.surfaces["wing"].mass_kg + sum(n[2] for n in p.surfaces["wing"].nonstructural))
                + 2 * p.surfaces["htail"].mass_kg + p.surfaces["vtail"].mass_kg
                + sum((c.mass_kg + c.balance_mass_kg) * (1 if k in ("elevator", "rudder") else 2)
                      for k, c in p.controls.items()))
    assert 600 <= expected <= 750
    np.testing.assert_allclose(np.diag(Mrb)[:3], expected, rtol=1e-12)
    # centre of gravity and inertia about it, from the CONM2 data directly
    conm = [e for e in fe.elements if e.kind == "conm2"]
    m = np.array([e.props["m"] for e in conm])
    cg_i = np.array([e.props["cg"] for e in conm])
    cg = m @ cg_i / m.sum()
    S = Mrb[0:3, 3:6] / (-m.sum())                       # = skew(cg)
    np.testing.assert_allclose([S[2, 1], S[0, 2], S[1, 0]], cg, atol=1e-12)
    assert 1.9 < cg[0] < 2.6                              # near the wing quarter chord region
    assert abs(cg[1]) < 1e-9


@pytest.mark.parametrize("surface", ACTUATED_SURFACES)
def test_identification_reproduces_planted_backups(surface):
    p = VlaParameters()
    t = control_loop_tables(p, DEFAULT_ACTUATOR_AREAS_M2)[surface]
    spec = p.controls[surface.split("_")[0]]
    assert t.backup_cs == pytest.approx(spec.backup_cs, rel=1e-6)
    assert t.backup_main == pytest.approx(spec.backup_main, rel=1e-6)
    assert t.stiff_cs.control_loop_stiffness > t.original.control_loop_stiffness
    assert t.original.rotation_real_deg == pytest.approx(t.original.rotation_cs_deg - t.original.rotation_main_deg)


def test_identification_follows_a_different_planted_stiffness():
    p = VlaParameters()
    ctr = dict(p.controls)
    ctr["aileron"] = replace(ctr["aileron"], backup_cs=2.0e4, backup_main=9.0e3)
    q = replace(p, controls=ctr)
    t = control_loop_tables(q, DEFAULT_ACTUATOR_AREAS_M2)["aileron_right"]
    assert t.backup_cs == pytest.approx(2.0e4, rel=1e-6)
    assert t.backup_main == pytest.approx(9.0e3, rel=1e-6)
    k_act = t.original.actuator_stiffness
    assert t.total == pytest.approx(1 / (1 / k_act + 1 / 2.0e4 + 1 / 9.0e3), rel=1e-6)


def test_backups_identical_for_two_actuator_areas_and_rod_formula():
    d = backup_validation()
    for s, v in d.items():
        assert v["rel_diff_cs"] < 1e-6 and v["rel_diff_main"] < 1e-6, s
        assert v["total"][1] > v["total"][0]
    for s, v in rod_formula_check().items():
        assert v["rel_diff"] < 1e-5, s


def test_aileron_actuator_is_the_thesis_rod():
    t = control_loop_tables(VlaParameters(), DEFAULT_ACTUATOR_AREAS_M2)["aileron_left"]
    # thesis 4.1.2: E 65500 N/mm2, L 258.77 mm, r 44 mm, A 5 mm2 -> 2.45e6 N mm/rad; total 1.46e6 N mm/rad
    assert t.original.actuator_stiffness == pytest.approx(2.45e3, rel=2e-3)
    assert t.total == pytest.approx(1.46e3, rel=3e-3)


@pytest.mark.parametrize("variant", ["actuator", "bush"])
def test_fictitious_mass_basis_meets_thesis_thresholds(structures, variant):
    s = structures[variant]
    assert set(s.fm_checks) == {"nominal", "elevator-free", "rudder-free", "ailerons-free"}
    for name, c in s.fm_checks.items():
        assert c["max_error_pct"] < 1.0, name
        assert c["min_mac_elastic"] >= 0.99, name
        assert c["rigid_subspace_mac"] >= 0.99, name
        n_rigid = sum(c["rigid"])
        assert n_rigid == 6 + {"nominal": 0, "elevator-free": 1, "rudder-free": 1, "ailerons-free": 2}[name]
        # enough elastic modes below the 58 Hz cut-off for the comparison to mean something: 11 nominal;
        # the sized 67 mm² rudder rod puts the rudder rotation mode above the cut-off, and with both
        # ailerons free their two rotation modes become rigid-body modes -> 9 left in that case
        assert sum(1 for f in c["direct_hz"] if f > 1.0) >= 9


def test_fewer_fictitious_mass_modes_are_worse():
    t = fm_tradeoff("bush", counts=(20, 40))
    assert t[0]["max_error_pct"] > 3 * t[1]["max_error_pct"]
    assert t[1]["max_error_pct"] < 1.0


def test_bush_vs_actuator_mac():
    d = bush_vs_actuator()
    assert d["min_mac"] >= 0.99
    assert d["max_difference_pct"] < 1.0
    assert len(d["mac"]) >= 10


#: the areas before the flutter-free sizing (``models/vla/geometry.py``): chosen so that the mode table
#: resembles thesis Table 4.7; the sizing then raised the rudder rod ×100, which moves the rudder
#: rotation mode above the 58 Hz cut-off
UNSIZED_AREAS_M2 = {"aileron": 5.0e-6, "elevator": 13.0e-6, "rudder": 0.67e-6}


def test_mode_table_resembles_thesis_table_4_7():
    # the structure before the design steps that moved it away from the thesis's table: unsized actuator
    # areas (docs/vla_aero.md) and the rudder without its balance weight (docs/vla_rudder_balance.md: the
    # 0.896 kg weight lowers this rudder rotation mode from 14.6 to 11.8 Hz)
    p = VlaParameters()
    p = replace(p, controls={**p.controls, "rudder": replace(p.controls["rudder"], balance_mass_kg=0.0,
                                                             balance_arm_m=0.0)})
    modes = build_structure("actuator", actuator_areas=UNSIZED_AREAS_M2, params=p).nominal_modes
    assert sum(1 for m in modes if m["frequency_hz"] < 0.01) == 6
    found = {}
    for m in modes:
        found.setdefault(m["description"].split(" + ")[0], m["frequency_hz"])
    for kind, f_ref in THESIS_TABLE_4_7.items():
        assert kind in found, (kind, sorted(found))
        assert found[kind] == pytest.approx(f_ref, rel=0.15), kind
    elastic = [m["description"].split(" + ")[0] for m in modes if m["frequency_hz"] > 1]
    assert elastic[:3] == ["symmetric wing bending", "rudder rotation", "antisymmetric wing bending"]


def test_elements_outputs_and_interface(structures):
    for v, s in structures.items():
        assert [e.name for e in s.elements] == list(ACTUATED_SURFACES)
        n = s.n_modes
        assert s.phi.shape[1] == n == 40 and s.gm.shape == (n, n)
        np.testing.assert_allclose(s.grid_modes([1901]).shape, (1, 6, n))
        for e in s.elements:
            np.testing.assert_allclose(e.hinge_row, s.output(f"hinge_{e.name}").row)
            assert e.is_concentrated == (v == "bush")
            assert e.total_stiffness == pytest.approx(s.control_loop[e.name]["total"], rel=1e-9)
        assert s.output("seat_az").derivative == 2 and s.output("seat_dz").derivative == 0
        assert {"hinge_flap_left", "hinge_flap_right"} <= {o.name for o in s.outputs}
        for k in ("wing_left", "wing_right", "aileron_left", "aileron_right", "flap_left", "flap_right",
                  "htail_left", "htail_right", "elevator", "vtail", "rudder"):
            assert all(g in s.grids for g in s.beam_lines[k])
        assert {c.name for c in s.planforms["wing_right"].controls} == {"aileron_right", "flap_right"}
    act = structures["actuator"]
    e = act.element("aileron_right")
    assert e.stiffness == pytest.approx(e.total_stiffness / (1 - e.total_stiffness * (1 / e.backup_main + 1 / e.backup_cs)))
    # left and right ailerons: a symmetric and an antisymmetric rotation mode both appear
    kinds = [m["description"] for m in act.nominal_modes]
    assert any(k.startswith("symmetric aileron rotation") for k in kinds)
    assert any(k.startswith("antisymmetric aileron rotation") for k in kinds)


def test_modal_model_nominal_frequencies_and_container(structures):
    s = structures["bush"]
    # an in-vacuo container test: a zero aerodynamic table (no aerodynamics is claimed here)
    gaf = GafTable(mach=[0.0], k=[0.0], q=np.zeros((1, 1, s.n_modes, s.n_modes)), ref_chord_m=1.35)
    m = to_modal_model(s, gaf, freeplay_rad=np.radians(0.5))
    from scipy.linalg import eigh
    w2 = eigh(m.gk_nominal, m.gm, eigvals_only=True)
    f = np.sqrt(np.abs(w2)) / (2 * np.pi)
    elastic = [x["frequency_hz"] for x in s.nominal_modes if x["frequency_hz"] > 1]
    np.testing.assert_allclose(f[6:6 + len(elastic)], elastic, rtol=1e-6)
    assert all(e.freeplay_rad == pytest.approx(np.radians(0.5)) for e in m.elements)
    with pytest.raises(ValueError, match="modes"):
        to_modal_model(s, GafTable(mach=[0.0], k=[0.0], q=np.zeros((1, 1, 3, 3)), ref_chord_m=1.0))


def test_cache_roundtrip(tmp_path, monkeypatch):
    monkeypatch.setenv("FREEPLAY_CACHE", str(tmp_path))
    a = build_structure("bush", n_modes=20)
    files = list(tmp_path.glob("vla-bush-20-*.npz"))
    assert len(files) == 1
    b = build_structure("bush", n_modes=20)
    np.testing.assert_array_equal(a.gm, b.gm)
    np.testing.assert_array_equal(a.elements[2].gk, b.elements[2].gk)
    assert a.nominal_modes == b.nominal_modes and a.planforms == b.planforms
    c = build_structure("bush", n_modes=20, actuator_areas={"rudder": 2e-4})
    assert len(list(tmp_path.glob("vla-bush-20-*.npz"))) == 2
    assert c.control_loop["rudder"]["total"] > a.control_loop["rudder"]["total"]


def _with_control(**kw):
    p = VlaParameters()
    ctr = dict(p.controls)
    ctr["aileron"] = replace(ctr["aileron"], **kw)
    return replace(p, controls=ctr)


@pytest.mark.parametrize("make, word", [
    (lambda: build_structure("actuator", actuator_areas={"aileron": -5e-6}, cache=False), "actuator_areas"),
    (lambda: build_structure("actuator", actuator_areas={"spoiler": 5e-6}, cache=False), "actuator_areas"),
    (lambda: build_structure("wing", cache=False), "variant"),
    (lambda: build_fe(_with_control(backup_cs=-1.0), "actuator", DEFAULT_ACTUATOR_AREAS_M2), "backup_cs"),
    (lambda: build_fe(_with_control(eta_end=0.53), "actuator", DEFAULT_ACTUATOR_AREAS_M2), "hinge line"),
    (lambda: build_fe(_with_control(cg_aft_m=0.5), "actuator", DEFAULT_ACTUATOR_AREAS_M2), "outside"),
    (lambda: build_fe(replace(VlaParameters(), point_masses={"pilot": (86.0, (2.5, 3.0, 0.0), (1, 1, 1), 2.7)}),
                      "actuator", DEFAULT_ACTUATOR_AREAS_M2), "outside the fuselage"),
    (lambda: build_fe(replace(VlaParameters(), fuselage_gj=-1.0), "actuator", DEFAULT_ACTUATOR_AREAS_M2),
     "fuselage_gj"),
])
def test_bad_input_raises_value_error_naming_the_parameter(make, word):
    with pytest.raises(ValueError, match=word):
        make()


def test_cli_model_json(tmp_path, monkeypatch, capsys):
    import json
    from freeplay_app.cli import main
    monkeypatch.setenv("FREEPLAY_CACHE", str(tmp_path))
    assert main(["model", "--model", "vla-bush", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["modes"][0].keys() == {"frequency_hz", "description"}
    assert set(d["control_loop_stiffness_nm_per_rad"]) == set(ACTUATED_SURFACES)
    assert set(d["control_loop_stiffness_nm_per_rad"]["rudder"]) == {"actuator", "backup_main", "backup_cs", "total"}
    assert d["fictitious_mass_check"]["nominal"]["min_mac"] >= 0.99
    assert main(["model", "--model", "vla-actuator", "--rudder-area-mm2", "-1"]) == 2
