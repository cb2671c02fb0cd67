import numpy as np
import pytest

from solver.lco import analyse_lco, dominant_frequency


def test_sine_is_periodic_with_exact_frequency():
    t = np.arange(0, 10, 1e-3)
    y = 0.05 * np.sin(2 * np.pi * 7.3 * t)
    m = analyse_lco(t, y, 0.01, acceleration=np.sin(t))
    assert m.status == "lco-periodic" and m.period_multiplicity == 1
    assert m.frequency_hz == pytest.approx(7.3, rel=1e-3)
    assert m.amplitude_rad == pytest.approx(0.05, rel=1e-4)
    assert m.rms_rad == pytest.approx(0.05 / np.sqrt(2), rel=1e-3)


def test_period_two():
    t = np.arange(0, 20, 1e-3)
    y = 0.05 * np.sin(2 * np.pi * 5 * t) + 0.02 * np.sin(2 * np.pi * 2.5 * t)
    m = analyse_lco(t, y, 0.01)
    assert m.status == "lco-periodic" and m.period_multiplicity == 2


def test_irregular_is_nonperiodic():
    t = np.arange(0, 20, 1e-3)
    y = 0.05 * np.sin(2 * np.pi * 5 * t) + 0.02 * np.sin(2 * np.pi * 5 * np.sqrt(2) * t)
    assert analyse_lco(t, y, 0.01).status == "lco-nonperiodic"


def test_motion_inside_gap_decays():
    t = np.arange(0, 10, 1e-3)
    y = 0.05 * np.exp(-t) * np.sin(2 * np.pi * 3 * t)
    assert analyse_lco(t, y, 0.01).status == "decays"
    assert analyse_lco(t, y, 0.0).status == "decays"        # linear system that decays


def test_growth_transient_excluded_from_window():
    t = np.arange(0, 10, 1e-3)
    y = np.where(t < 2, 0.1, 0.05) * np.sin(2 * np.pi * 5 * t)
    m = analyse_lco(t, y, 0.01)
    assert m.window_start_s >= 2.0 and m.amplitude_rad == pytest.approx(0.05, rel=1e-3)


def test_diverged():
    t = np.arange(0, 1, 1e-3)
    assert analyse_lco(t, np.exp(t), 0.01, diverged_at_s=0.9).status == "diverges"


def test_dominant_frequency_of_constant_is_zero():
    assert dominant_frequency(np.arange(100) * 0.01, np.ones(100)) == 0.0


def test_slow_growth_without_bound_is_divergence():
    t = np.arange(0, 5, 1e-3)
    y = 0.05 * np.exp(0.5 * t) * np.sin(2 * np.pi * 5 * t)
    m = analyse_lco(t, y, 0.0)
    assert m.status == "diverges" and m.diverged_at_s is None
