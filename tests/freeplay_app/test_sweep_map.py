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
    from freeplay_app.envelope_view import FLUTTER_COLOUR, EnvelopeView
    from freeplay_app.study import APP_DEFAULT, Study
    view = EnvelopeView(Study(run_sweep=False, **APP_DEFAULT))
    assert not view.colour.visible and view.sweep_pipe.data == ([], None)
    view.set_sweep_rows(ROWS)
    assert view.colour.visible and view.colour.options == [FLUTTER_COLOUR, "allowable_freeplay_deg"]
    view.colour.value = "allowable_freeplay_deg"
    rows, out = view.sweep_pipe.data
    assert out == "allowable_freeplay_deg" and {r["surface"] for r in rows} == {view.study.surface} == {"elevator"}
    hv.render(view.pane.object)
    view.set_sweep_rows([])
    assert not view.colour.visible and view.sweep_pipe.data == ([], None)
