"""Standard atmosphere wrapper against tabulated U.S. Standard Atmosphere 1976 values."""
import numpy as np
import pytest

from solver.atmosphere import atmosphere, ft_to_m, matched_point, matched_point_ft

# U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), geometric altitude: (h m, T K, p Pa, rho kg/m3, a m/s)
TABLE = [
    (0.0, 288.150, 101325.0, 1.2250, 340.294),
    (1000.0, 281.651, 89876.0, 1.1117, 336.435),
    (3000.0, 268.659, 70121.0, 0.90925, 328.584),
    (5000.0, 255.676, 54048.0, 0.73643, 320.545),
    (11000.0, 216.774, 22700.0, 0.36480, 295.154),
    (20000.0, 216.650, 5529.3, 0.088910, 295.069),
]


@pytest.mark.parametrize("h,t,p,rho,a", TABLE)
def test_tabulated_values(h, t, p, rho, a):
    st = atmosphere(h)
    assert float(st.temperature_k) == pytest.approx(t, rel=2e-5)
    assert float(st.pressure_pa) == pytest.approx(p, rel=2e-4)
    assert float(st.density_kg_m3) == pytest.approx(rho, rel=2e-4)
    assert float(st.speed_of_sound_m_s) == pytest.approx(a, rel=2e-5)


def test_vector_and_matched_point():
    st = atmosphere(np.array([0.0, 3000.0]))
    assert st.density_kg_m3.shape == (2,)
    v, rho = matched_point(0.5, 0.0)
    assert v == pytest.approx(0.5 * 340.294, rel=1e-5) and rho == pytest.approx(1.225, rel=1e-6)
    v2, rho2 = matched_point_ft(0.3, 15000.0)
    assert ft_to_m(15000.0) == pytest.approx(4572.0)
    v3, rho3 = matched_point(0.3, 4572.0)
    assert (v2, rho2) == (v3, rho3)
    # thesis eq. 4.24 uses 322.2 m/s for the speed of sound at 15,000 ft
    assert v2 / 0.3 == pytest.approx(322.2, abs=0.1)


@pytest.mark.parametrize("bad", [-6000.0, 90000.0, float("nan")])
def test_out_of_range_altitude(bad):
    with pytest.raises(ValueError, match="altitude_m"):
        atmosphere(bad)


def test_out_of_range_feet_and_mach():
    with pytest.raises(ValueError, match="altitude_ft"):
        matched_point_ft(0.3, 300000.0)
    with pytest.raises(ValueError, match="mach"):
        matched_point(-0.1, 0.0)
