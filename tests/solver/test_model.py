import numpy as np
import pytest

import models
from solver.model import GafTable, ModalModel, NonlinearElement, load_model, save_model

from .helpers import oscillator


def test_roundtrip_npz_without_pickle(tmp_path):
    m = models.build("airfoil")
    p = save_model(m, tmp_path / "airfoil.npz")
    with np.load(p, allow_pickle=False) as data:       # readable without pickle
        assert "header" in data and data["gaf_q"].dtype == complex
    m2 = load_model(p)
    assert m2.name == m.name and m2.mode_names == m.mode_names
    for a in ("gm", "gc", "gk_free"):
        np.testing.assert_array_equal(getattr(m2, a), getattr(m, a))
    np.testing.assert_array_equal(m2.gaf.q, m.gaf.q)
    e, e2 = m.elements[0], m2.elements[0]
    assert (e2.name, e2.kind, e2.stiffness, e2.freeplay_rad) == (e.name, e.kind, e.stiffness, e.freeplay_rad)
    assert [o.name for o in m2.outputs] == [o.name for o in m.outputs]
    assert m2.meta == m.meta


def test_roundtrip_actuator_infinite_backup(tmp_path):
    m = oscillator(kind="actuator", backups=(np.inf, 300.0))
    m2 = load_model(save_model(m, tmp_path / "a.npz"))
    assert np.isinf(m2.elements[0].backup_main) and m2.elements[0].backup_cs == 300.0


def test_nominal_stiffness_and_ratios():
    m = models.build("airfoil")
    np.testing.assert_allclose(m.gk_nominal, np.diag([2818.8, 37.3, 3.9]))
    np.testing.assert_allclose(m.gk_with_ratios([0.5]), np.diag([2818.8, 37.3, 1.95]))
    assert m.elements[0].is_concentrated


def test_with_freeplay_copies():
    m = models.build("airfoil")
    m2 = m.with_freeplay({"flap": 0.01})
    assert m2.elements[0].freeplay_rad == 0.01 and m.elements[0].freeplay_rad == pytest.approx(np.deg2rad(2.12))
    with pytest.raises(ValueError, match="unknown elements"):
        m.with_freeplay({"rudder": 0.01})


@pytest.mark.parametrize("kw, match", [
    (dict(freeplay_rad=-0.1), "freeplay_rad"),
    (dict(freeplay_rad=np.nan), "freeplay_rad"),
    (dict(stiffness=0.0), "stiffness"),
    (dict(kind="spring"), "kind"),
    (dict(gap_center_rad=0.2), "gap_center_rad"),
])
def test_element_bad_input(kw, match):
    args = dict(name="e", kind="bush", stiffness=1.0, freeplay_rad=0.01, gk=[[1.0]], hinge_row=[1.0])
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        NonlinearElement(**args)


def test_gaf_bad_input():
    with pytest.raises(ValueError, match="empty"):
        GafTable(mach=[0.0], k=[], q=np.zeros((1, 0, 1, 1)), ref_chord_m=1.0)
    with pytest.raises(ValueError, match="finite"):
        GafTable(mach=[0.0], k=[0.0, 0.1], q=np.full((1, 2, 1, 1), np.nan), ref_chord_m=1.0)
    with pytest.raises(ValueError, match="increasing"):
        GafTable(mach=[0.0], k=[0.1, 0.0], q=np.zeros((1, 2, 1, 1)), ref_chord_m=1.0)


def test_model_shape_checks():
    m = oscillator()
    with pytest.raises(ValueError, match="gm must be"):
        ModalModel("x", ["a", "b"], np.eye(1), np.eye(2), np.eye(2), [], m.gaf)
