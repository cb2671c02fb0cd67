"""The study's Bokeh figures (freeplay_app/figures.py) and their columns (freeplay_app/plot_data.py):
the key p-k branches on V-g/V-f, the "all modes" toggle, updates in place."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from freeplay_app import plot_data
from freeplay_app.figures import StudyFigures
from solver.pk import FlutterCrossing, PkResult

N_MODES = 8


def _study(onset_modes, surface=None):
    """A p-k result of ``N_MODES`` branches whose damping crosses zero upwards on ``onset_modes``."""
    v = np.linspace(10.0, 100.0, 10)
    g = np.array([-0.05 - 0.01 * j + 0.0 * v for j in range(N_MODES)])
    crossings = []
    for j in onset_modes:
        g[j] = np.linspace(-0.05, 0.05, v.size)
        crossings.append(FlutterCrossing(mode=j, speed_m_s=55.0, frequency_hz=5.0 + j, onset=True))
    f = np.array([1.0 + j + 0.01 * v for j in range(N_MODES)])
    pk = PkResult(speeds_m_s=v, damping_g=g, frequency_hz=f, mode_labels=[f"fm{j + 7}" for j in range(N_MODES)],
                  crossings=crossings)
    return SimpleNamespace(pk=pk, surface=surface, flutter=pk.flutter)


def _model(surface_mode: int):
    """Model-like: one elevator element whose hinge rotation is largest in mode ``surface_mode``."""
    row = np.full(N_MODES, 0.01)
    row[surface_mode] = 1.0
    return SimpleNamespace(meta={"surface_groups": {"elevator": ["elevator"]}},
                           elements=[SimpleNamespace(name="elevator", hinge_row=row)],
                           mode_names=[f"fm{j + 7}" for j in range(N_MODES)])


def test_key_branches_are_the_flutter_modes_and_the_surface_mode():
    nominal, free = _study([5]), _study([2], surface="elevator")
    assert plot_data.key_branches(nominal, free) == [2, 5]
    assert plot_data.key_branches(nominal, free, _model(6)) == [2, 5, 6]
    # no onset: the branch closest to instability (mode 0 has the largest damping here)
    assert plot_data.key_branches(_study([]), None) == [0]


def test_vg_sends_only_the_key_modes_until_all_modes_is_on():
    nominal, free = _study([5]), _study([2], surface="elevator")
    figs = StudyFigures(_model(6))
    figs.set_flutter(nominal, free)
    src = figs.g_sources
    assert src["nominal"].data["mode"] == src["free"].data["mode"] == ["fm9", "fm12", "fm13"]
    assert figs.f_sources["nominal"].data["mode"] == ["fm9", "fm12", "fm13"]
    assert src["nominal_other"].data["mode"] == [] and not figs.g_renderers["nominal_other"].visible
    np.testing.assert_allclose(src["free"].data["damping"][0], free.pk.damping_g[2])
    assert list(figs.g_crossings["nominal"].data["mode"]) == ["fm12"]
    ids = [m.id for f in figs.figures for m in f.references()]
    figs.set_all_modes(True)
    assert len(src["nominal_other"].data["mode"]) == N_MODES - 3 and figs.g_renderers["free_other"].visible
    assert not set(src["nominal_other"].data["mode"]) & set(src["nominal"].data["mode"])
    figs.set_all_modes(False)
    assert src["nominal_other"].data["mode"] == [] and not figs.f_renderers["nominal_other"].visible
    assert [m.id for f in figs.figures for m in f.references()] == ids      # toggled in place


def test_a_mode_keeps_its_colour_between_nominal_and_zero_stiffness():
    nominal, free = _study([5]), _study([2], surface="elevator")
    figs = StudyFigures(_model(6))
    figs.set_flutter(nominal, free)
    assert figs.g_sources["nominal"].data["color"] == figs.g_sources["free"].data["color"]
    assert len(set(figs.g_sources["nominal"].data["color"])) == 3


@pytest.mark.parametrize("which", ["g", "f"])
def test_flutter_figures_name_the_mode_in_the_hover_and_keep_legends_outside(which):
    from bokeh.models import HoverTool, Legend
    fig = StudyFigures().vg_fig if which == "g" else StudyFigures().vf_fig
    tips = [t.tooltips for t in fig.tools if isinstance(t, HoverTool)]
    assert any(("mode", "@mode") in tt for tt in tips)
    assert [m for m in fig.right if isinstance(m, Legend)] and not [m for m in fig.center if isinstance(m, Legend)]


def test_no_legend_entry_is_drawn_from_a_colour_mapped_source():
    """BokehJS fails painting a legend entry whose colour is read from a source that shrank or emptied
    (a RangeError in the page, seen on the sweep's layer): every legend entry has fixed colours."""
    from bokeh.models import Legend
    figs = StudyFigures()
    for fig in figs.figures:
        for legend in [m for m in fig.right if isinstance(m, Legend)]:
            for item in legend.items:
                assert not isinstance(item.label, dict) or "field" not in item.label
                for r in item.renderers:
                    for prop in ("line_color", "fill_color"):
                        spec = getattr(r.glyph, prop, None)
                        assert not (isinstance(spec, dict) and "field" in spec), (fig.title.text, prop)
                        assert not getattr(spec, "field", None), (fig.title.text, prop)
