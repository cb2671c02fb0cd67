"""Display resolution of the page's run plots (freeplay_app/plot_data.py ``display_indices``): bounded
size, every peak of the solver's samples kept; the exports keep every sample."""
from __future__ import annotations

import numpy as np
import pytest

from freeplay_app import plot_data
from freeplay_app.figures import StudyFigures


def _strict_extrema(y):
    """Indices i with y[i-1] < y[i] > y[i+1] or y[i-1] > y[i] < y[i+1] (no plateaus in these signals)."""
    d = np.diff(y)
    return np.flatnonzero(np.sign(d[1:]) * np.sign(d[:-1]) < 0) + 1


def _lco_like(n=30001, duration_s=30.0):
    """A growing then saturating two-frequency oscillation at 1 ms samples (an LCO onset)."""
    t = np.linspace(0.0, duration_s, n)
    amp = 1.0 - np.exp(-t / 3.0)
    return t, amp * (np.sin(2 * np.pi * 7.3 * t) + 0.3 * np.sin(2 * np.pi * 23.1 * t + 0.4))


@pytest.mark.parametrize("max_points", [1000, 2000])
def test_decimation_keeps_every_local_extremum_and_is_bounded(max_points):
    t, y = _lco_like(12001, 12.0)
    ext = _strict_extrema(y)
    assert 300 < ext.size < max_points // 2           # the case the decimation promises to keep whole
    i = plot_data.display_indices([y], max_points)
    assert i.size <= max_points and np.all(np.diff(i) > 0)
    assert i[0] == 0 and i[-1] == y.size - 1
    assert set(ext) <= set(i)                          # every peak and trough, at its own instant
    np.testing.assert_array_equal(y[i][np.searchsorted(i, ext)], y[ext])
    assert y[i].max() == y.max() and y[i].min() == y.min()


def test_a_noisy_line_keeps_each_buckets_extremes_within_the_bound():
    rng = np.random.default_rng(7)
    y = np.cumsum(rng.normal(size=20000)) + 5 * rng.normal(size=20000)   # far more extrema than points
    max_points = 1000
    i = plot_data.display_indices([y], max_points)
    assert i.size <= max_points
    assert y[i].max() == y.max() and y[i].min() == y.min()
    # every sample has a kept sample at least as high and one at least as low within one bucket's width
    w = -(-(y.size - 2) // ((max_points - 2) // 2))
    for k in range(0, y.size, 97):
        near = i[np.abs(i - k) <= w]
        assert y[near].max() >= y[k] and y[near].min() <= y[k]


def test_a_phase_portrait_keeps_the_extremes_of_both_coordinates():
    t, x = _lco_like(12001, 12.0)
    v = np.gradient(x, t)
    i = plot_data.display_indices([x, v], 2000)
    assert i.size <= 2000 and i.size < x.size / 4
    for z in (x, v):
        assert set(_strict_extrema(z)) <= set(i)


def test_short_lines_and_no_bound_are_left_whole():
    y = np.sin(np.linspace(0, 10, 300))
    np.testing.assert_array_equal(plot_data.display_indices([y], 2000), np.arange(300))
    np.testing.assert_array_equal(plot_data.display_indices([np.ones(5000)], None), np.arange(5000))
    # a line with non-finite samples (a diverging run) is still bounded
    z = np.concatenate([np.sin(np.linspace(0, 300, 6000)), np.full(100, np.nan)])
    assert plot_data.display_indices([z], 400).size <= 400


@pytest.fixture(scope="module")
def airfoil_run():
    from freeplay_app.study import Study
    s = Study(model="airfoil", run_sweep=False)
    assert s.lco is not None
    return s.lco


def test_the_page_draws_each_run_line_decimated_in_float32_and_the_export_every_sample(airfoil_run):
    lco = airfoil_run
    n = lco.result.t.size
    page, export = StudyFigures(lco.model, display_points=plot_data.DISPLAY_POINTS), StudyFigures(lco.model)
    page.set_run(lco)
    export.set_run(lco)
    hinge = np.rad2deg(lco.result.hinge[0])
    assert n > plot_data.DISPLAY_POINTS
    for figs, size, dtype in ((page, None, np.float32), (export, n, np.float64)):
        for src, keys in ((figs.hinge_source, ("time", "hinge")), (figs.acc_source, ("time", "acceleration"))):
            for k in keys:
                for line in src.data[k]:
                    assert line.dtype == dtype
                    assert (line.size <= plot_data.DISPLAY_POINTS) if size is None else line.size == size
        for src in (figs.hinge_phase_source, figs.acc_phase_source):
            for line in src.data.values():
                assert line.dtype == dtype and (size is not None or line.size <= plot_data.DISPLAY_POINTS)
    np.testing.assert_array_equal(export.hinge_source.data["hinge"][0], hinge)
    # the page's line passes through every peak of the solver's samples, at its instant
    t_page, h_page = page.hinge_source.data["time"][0], page.hinge_source.data["hinge"][0]
    ext = _strict_extrema(hinge)
    k = np.searchsorted(t_page, lco.result.t[ext].astype(np.float32))
    np.testing.assert_array_equal(h_page[k], hinge[ext].astype(np.float32))
    assert h_page.max() == np.float32(hinge.max()) and h_page.min() == np.float32(hinge.min())
