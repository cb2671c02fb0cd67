import numpy as np
import pytest

import models
from solver.study import allowable_freeplay, describing_function_curve, run_lco
from solver.timedomain import Disturbance


def test_default_case_is_an_lco_with_allowable_freeplay():
    st = run_lco(models.build("airfoil"), 17.447)
    assert st.metrics.is_lco and st.metrics.converged
    assert st.allowable_freeplay_rad == pytest.approx(
        st.freeplay_rad["flap"] * 0.12 / st.metrics.acceleration_rms_g)
    s = st.summary()
    assert s["status"].startswith("lco") and s["hinge_amplitude_deg"] > 2.12


def test_allowable_freeplay_scaling_check():
    m = models.build("airfoil")
    a = run_lco(m, 17.447, freeplay_rad=np.deg2rad(1.0), disturbance=Disturbance("modal", 0.01))
    b = run_lco(m, 17.447, freeplay_rad=np.deg2rad(2.0), disturbance=Disturbance("modal", 0.02))
    assert b.metrics.acceleration_rms_g / a.metrics.acceleration_rms_g == pytest.approx(2.0, rel=1e-9)
    assert a.allowable_freeplay_rad == pytest.approx(b.allowable_freeplay_rad, rel=1e-9)


def test_initial_condition_dependence_at_6453():
    # Conner: at 6.453 m/s the LCO needs a finite disturbance
    m = models.build("airfoil")
    small = run_lco(m, 6.453, disturbance=Disturbance("modal", 0.001), duration_s=10)
    large = run_lco(m, 6.453, disturbance=Disturbance("modal", 0.01), duration_s=10)
    assert small.metrics.status == "decays" and large.metrics.is_lco


def test_decaying_run_has_unbounded_allowable_freeplay():
    st = run_lco(models.build("airfoil"), 3.0)
    assert st.metrics.status == "decays" and np.isinf(st.allowable_freeplay_rad)


def test_df_amplitude_proportional_to_freeplay():
    m = models.build("airfoil")
    a = describing_function_curve(m, [17.447], freeplay_rad=0.01)
    b = describing_function_curve(m, [17.447], freeplay_rad=0.03)
    assert len(a.points) == len(b.points) == 1
    assert b.points[0].amplitude_rad == pytest.approx(3 * a.points[0].amplitude_rad, rel=1e-9)
    assert allowable_freeplay(0.0, 0.2) is None


@pytest.mark.parametrize("kw, match", [(dict(speed_m_s=-1.0), "speed"), (dict(speed_m_s=np.nan), "speed"),
                                       (dict(density_kg_m3=-1.0), "density"),
                                       (dict(freeplay_rad=-0.01), "freeplay_rad"),
                                       (dict(freeplay_rad={"flap": np.inf}), "freeplay_rad")])
def test_bad_input(kw, match):
    args = dict(model=models.build("airfoil"), speed_m_s=10.0)
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        run_lco(**args)
