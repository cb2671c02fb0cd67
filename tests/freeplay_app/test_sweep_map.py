"""Maps of sweep rows (freeplay_app/sweep_map.py) and the envelope view's sweep colours."""
from __future__ import annotations

import holoviews as hv
import pytest

from freeplay_app import sweep_map

ROWS = [{"point_id": str(i), "point_index": i, "model": "vla-bush", "element_kind": None, "surface": s, "mach": m,
         "altitude_ft": h, "allowable_freeplay_deg": v, "flutters": f, "status": "ok", "error": None}
        for i, (s, m, h, v, f) in enumerate([("elevator", 0.5, 0.0, 0.2, False), ("elevator", 0.7, 0.0, None, True),
                                             ("rudder", 0.5, 0.0, 0.9, False), ("rudder", 0.7, 0.0, 1.1, False)])]


def test_map_panels_cells_and_flutter_marks():
    assert sweep_map.map_outputs(ROWS) == ["allowable_freeplay_deg"]
    assert list(sweep_map.panels(ROWS)) == ["surface elevator", "surface rudder"]
    ov = sweep_map.sweep_map(sweep_map.panels(ROWS)["surface elevator"], "allowable_freeplay_deg")
    rects = [el for el in ov if isinstance(el, hv.Rectangles)]
    assert [len(r) for r in rects] == [1, 1]                    # one coloured cell, one without a value
    x0, y0, x1, y1 = (rects[0].dimension_values(i)[0] for i in range(4))
    assert (x0, x1) == pytest.approx((0.4, 0.6))                # a cell is the grid step wide
    marks = [el for el in ov if isinstance(el, hv.Points)]
    assert [len(p) for p in marks] == [1] and marks[0].dimension_values(0)[0] == 0.7
    html = sweep_map.map_html(ROWS, "allowable_freeplay_deg", boundary=[[0.3, 0.0], [0.9, 0.0], [0.3, 0.0]])
    assert "surface rudder" in html and "flutters at zero hinge stiffness" in html
    with pytest.raises(ValueError, match="plot output must be one of"):
        sweep_map.map_html(ROWS, "surface")
    with pytest.raises(ValueError, match="no Mach and altitude"):
        sweep_map.sweep_map([{"speed_m_s": 10.0, "allowable_freeplay_deg": 1.0}], "allowable_freeplay_deg")


def test_envelope_view_colours_a_sweep_output():
    pytest.importorskip("panel")
    from freeplay_app.envelope_view import FLUTTER_COLOUR, SWEEP_SOURCE, EnvelopeView
    from freeplay_app.study import APP_DEFAULT, Study
    view = EnvelopeView(Study(run_sweep=False, **APP_DEFAULT))
    assert not view.colour.visible and not view.colour_text.visible and view.sweep_pipe.data == ([], None, None)
    view.set_sweep_rows(ROWS)
    key = (SWEEP_SOURCE, "allowable_freeplay_deg")
    assert view.colour.visible and view.colour.options == {FLUTTER_COLOUR: FLUTTER_COLOUR,
                                                           "allowable freeplay (deg) — sweep": key}
    assert view.colour.value == key                       # a source's first rows show its allowable freeplay
    view.colour.value = FLUTTER_COLOUR
    assert view.sweep_pipe.data == ([], None, None)
    view.colour.value = key
    rows, out, cell = view.sweep_pipe.data
    assert out == "allowable_freeplay_deg" and {r["surface"] for r in rows} == {view.study.surface} == {"elevator"}
    assert view.colour_text.visible and "0.2 … 0.2" in view.colour_text.object and "1 of 2 points" in \
        view.colour_text.object
    hv.render(view.pane.object)
    # rows differing in more than the point (here the freeplay): one panel at a time
    view.set_sweep_rows([dict(r, freeplay_deg=f, allowable_freeplay_deg=f * (r["allowable_freeplay_deg"] or 0))
                         for r in ROWS for f in (1.0, 2.0)])
    assert view.panel_select.visible and view.panel_select.options == ["freeplay_deg 1.0", "freeplay_deg 2.0"]
    view.panel_select.value = "freeplay_deg 2.0"
    rows, out, _ = view.sweep_pipe.data
    assert {r["freeplay_deg"] for r in rows} == {2.0} and len(rows) == 2
    view.set_sweep_rows([])
    assert not view.colour.visible and not view.colour_text.visible and view.sweep_pipe.data == ([], None, None)
    assert not view.panel_select.visible
