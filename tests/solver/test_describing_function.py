import numpy as np
import pytest

from solver.describing_function import amplitude_from_stiffness_ratio, freeplay_describing_function
from solver.freeplay import freeplay_moment


@pytest.mark.parametrize("amp", [0.021, 0.03, 0.05, 0.2, 2.0])
def test_describing_function_matches_fourier_first_harmonic(amp):
    d0 = 0.02
    th = np.linspace(0, 2 * np.pi, 20001)[:-1]
    t = freeplay_moment(amp * np.sin(th), 1.0, d0)
    first = 2 * np.mean(t * np.sin(th)) / amp      # first-harmonic gain / K
    assert freeplay_describing_function(amp, d0) == pytest.approx(first, abs=1e-6)


def test_limits_and_inverse():
    d0 = 0.037
    assert freeplay_describing_function(d0, d0) == 0.0
    assert freeplay_describing_function(0.5 * d0, d0) == 0.0
    assert freeplay_describing_function(1e6, d0) == pytest.approx(1.0, abs=1e-6)
    for r in [0.0, 0.05, 0.3, 0.7, 0.99]:
        a = amplitude_from_stiffness_ratio(r, d0)
        assert freeplay_describing_function(a, d0) == pytest.approx(r, abs=1e-12)
    assert np.isinf(amplitude_from_stiffness_ratio(1.0, d0))
    with pytest.raises(ValueError):
        amplitude_from_stiffness_ratio(-0.1, d0)
    with pytest.raises(ValueError):
        freeplay_describing_function(1.0, -1.0)
