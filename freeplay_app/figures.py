"""The study's figures as Bokeh models whose data are updated in place.

:class:`StudyFigures` builds the six figures of a study once — hinge
rotation, acceleration, the two phase portraits, the LCO-amplitude overlay
(describing function, time-domain sweep, current run) and V-g/V-f — each with
a fixed set of renderers fed by ``ColumnDataSource`` s.  A new result only
replaces the data of the sources it concerns (:meth:`StudyFigures.set_run`,
:meth:`~StudyFigures.set_df`, :meth:`~StudyFigures.set_sweep`,
:meth:`~StudyFigures.set_flutter`) and moves a few annotations, so the page
receives one small patch per result and never a new figure.  The columns come
from :mod:`freeplay_app.plot_data`.

V-g/V-f draw the branches that matter (:func:`freeplay_app.plot_data.key_branches`:
the flutter and zero-stiffness-flutter modes and the surface's own mode); the
other branches are sent only while :attr:`StudyFigures.all_modes` is on.  No
legend lies inside a plot frame (legends are placed right of the frame) and
the hover names the mode; every title has the size :data:`TITLE_SIZE`.

The live page (:mod:`freeplay_app.app`) shows them in ``pn.pane.Bokeh`` with
``display_points`` (each time history and phase portrait decimated for the
screen, peaks kept, float32); the standalone HTML export
(:func:`freeplay_app.export.plots_html`) and the report draw the same figures
once with every sample.
"""
from __future__ import annotations

import numpy as np
from bokeh.core.properties import value
from bokeh.layouts import column
from bokeh.models import (BoxAnnotation, ColumnDataSource, DataRange1d, GlyphRenderer, HoverTool, Legend, LegendItem,
                          Line, Span)
from bokeh.plotting import figure

from . import plot_data as pd

__all__ = ["TITLE_SIZE", "HEIGHT", "StudyFigures"]

TITLE_SIZE = pd.TITLE_SIZE
HEIGHT = 260
DF_HEIGHT = 340
_TOOLS = "pan,xwheel_zoom,box_zoom,reset,save"
_OTHER_COLOR = "#9e9e9e"


def _figure(title: str, xlabel: str, ylabel: str, x_range=None, height: int = HEIGHT):
    fig = figure(height=height, sizing_mode="stretch_width", title=title, x_axis_label=xlabel, y_axis_label=ylabel,
                 tools=_TOOLS, toolbar_location="above", x_range=x_range or DataRange1d(), output_backend="canvas",
                 min_border_right=10)
    fig.title.text_font_size = TITLE_SIZE
    fig.title.text_font_style = "bold"
    return fig


def _legend(fig, items) -> Legend:
    """A legend right of the plot frame (never over the data)."""
    legend = Legend(items=items, location="top_left", label_text_font_size="8pt", spacing=0, padding=4,
                    glyph_width=18, glyph_height=12, click_policy="hide")
    fig.add_layout(legend, "right")
    return legend


#: legend entries of the time plots (one per drawn surface or acceleration output, at most this many)
MAX_LEGEND_LINES = 8


def _proxy(fig, **visuals):
    """An empty renderer with fixed visuals for a legend entry: a legend drawn from a colour-mapped source
    that shrinks or empties breaks BokehJS (a range error while painting the legend).

    A bare ``GlyphRenderer`` on one empty source per figure (4 Bokeh models, against 9 for
    ``fig.line([], [])`` with its own source, selection and hover/muted glyphs): the page has 20 of them.
    """
    src = getattr(fig, "_fp_proxy_source", None)
    if src is None:
        src = ColumnDataSource({"x": [], "y": []})
        fig._fp_proxy_source = src
    r = GlyphRenderer(data_source=src, glyph=Line(x="x", y="y", **visuals), nonselection_glyph=None,
                      muted_glyph=None, hover_glyph=None)
    fig.renderers.append(r)
    return r


def _line_legend(fig, colors) -> list:
    """Legend entries (hidden until :func:`_show_lines`) for the lines of a multi-line plot."""
    items = [LegendItem(label=value(""), renderers=[_proxy(fig, line_color=c, line_width=2)], visible=False)
             for c in colors]
    legend = _legend(fig, items)
    legend.visible = False
    return legend


def _show_lines(legend, names) -> None:
    for k, item in enumerate(legend.items):
        shown = k < len(names) and len(names) > 1
        label = names[k] if k < len(names) else ""
        if item.visible != shown:
            item.visible = shown
        if getattr(item.label, "value", None) != label:
            item.label = value(label)            # a plain string would be read as a column name
    legend.visible = len(names) > 1


def _column(v, dtype=float):
    """A column as the page reads it: an empty array as an empty list, every array (also each line of a
    multi-line column) a C-ordered ``dtype`` copy of its own, not a view into a result's array nor the same
    object twice (the page reported "Offset is outside the bounds of the DataView" before)."""
    if isinstance(v, np.ndarray):
        return [] if v.size == 0 else np.array(v, dtype=dtype, order="C")     # an own buffer per column
    if isinstance(v, list):
        return [np.array(x, dtype=dtype, order="C") if isinstance(x, np.ndarray) else x for x in v]
    return v


def _set(source: ColumnDataSource, data: dict, dtype=float) -> None:
    source.data = {k: _column(v, dtype) for k, v in data.items()}


def _same(old: dict, new: dict) -> bool:
    """True if the columns ``new`` equal a source's current ``old`` data (same keys, equal values)."""
    if old.keys() != new.keys():
        return False
    for k, v in new.items():
        a, b = old[k], v
        if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            if len(a) != len(b) or not np.array_equal(np.asarray(a, float), np.asarray(b, float), equal_nan=True):
                return False
        elif list(a) != list(b):
            return False
    return True


class StudyFigures:
    """The study's Bokeh figures and their data sources (one set per page or export).

    Parameters
    ----------
    model : solver.model.ModalModel, optional
        The model (for the control surface's own mode on V-g/V-f); :meth:`set_model` changes it.
    all_modes : bool
        Draw every p-k branch (up to :data:`freeplay_app.plot_data.MAX_BRANCHES`), not only the key ones.
    display_points : int, optional
        The live page: at most this many points per line of the time histories and phase portraits
        (:func:`freeplay_app.plot_data.display_indices`, peaks kept) sent as float32.  ``None`` (the
        HTML export and the report): every sample of the solver, float64.
    """

    def __init__(self, model=None, all_modes: bool = False, display_points: int | None = None):
        self.model = model
        self.all_modes = bool(all_modes)
        self.display_points = display_points
        self._dtype = float if display_points is None else np.float32
        self._flutter = (None, None)
        self._build_run()
        self._build_df()
        self._build_flutter()

    # ------------------------------------------------------------ construction
    def _build_run(self) -> None:
        t_range = DataRange1d()
        self.hinge_fig = f = _figure("Hinge rotation", "time (s)", "hinge rotation δ (deg)", x_range=t_range)
        self.hinge_band = BoxAnnotation(fill_color="#bbbbbb", fill_alpha=0.35, line_alpha=0, visible=False)
        self.hinge_window = BoxAnnotation(fill_color="#2ca02c", fill_alpha=0.06, line_alpha=0, visible=False)
        f.add_layout(self.hinge_band)
        f.add_layout(self.hinge_window)
        self.hinge_source = ColumnDataSource({"time": [], "hinge": [], "name": [], "color": []})
        r = f.multi_line("time", "hinge", source=self.hinge_source, line_color="color", line_width=1.2)
        f.add_tools(HoverTool(renderers=[r], tooltips=[("surface", "@name"), ("t (s)", "$x{0.000}"),
                                                        ("δ (deg)", "$y{0.000}")]))
        self.hinge_legend = _line_legend(f, [pd.COLORS[k % len(pd.COLORS)] for k in range(MAX_LEGEND_LINES)])

        self.acc_fig = f = _figure("Acceleration", "time (s)", "acceleration (g)", x_range=t_range)
        self.acc_source = ColumnDataSource({"time": [], "acceleration": [], "name": [], "color": []})
        r = f.multi_line("time", "acceleration", source=self.acc_source, line_color="color", line_width=1.0)
        f.add_tools(HoverTool(renderers=[r], tooltips=[("output", "@name"), ("t (s)", "$x{0.000}"),
                                                        ("a (g)", "$y{0.0000}")]))
        self.acc_legend = _line_legend(f, [pd.COLORS[(k + 2) % len(pd.COLORS)] for k in range(MAX_LEGEND_LINES)])
        self.acc_lines = {k: Span(location=None, dimension="width", line_color=c, line_dash=d, line_width=w)
                          for k, c, d, w in (("rms+", "black", "dashed", 1.2), ("rms-", "black", "dashed", 1.2),
                                             ("limit+", "#d62728", "dotted", 1.5), ("limit-", "#d62728", "dotted", 1.5))}
        for s in self.acc_lines.values():
            f.add_layout(s)

        self.hinge_phase_fig = f = _figure("Phase portrait: hinge", "hinge rotation δ (deg)",
                                           "rotation rate dδ/dt (deg/s)")
        self.hinge_phase_source = ColumnDataSource({"hinge_window": [], "hinge_rate": []})
        f.line("hinge_window", "hinge_rate", source=self.hinge_phase_source, line_color=pd.COLORS[0], line_width=1.0)
        self.phase_lines = [Span(location=None, dimension="height", line_color="#888888", line_dash="dashed")
                            for _ in range(2)]
        for s in self.phase_lines:
            f.add_layout(s)
        self.acc_phase_fig = f = _figure("Phase portrait: acceleration", "acceleration (g)",
                                         "acceleration rate da/dt (g/s)")
        self.acc_phase_source = ColumnDataSource({"acceleration_window": [], "jerk": []})
        f.line("acceleration_window", "jerk", source=self.acc_phase_source, line_color=pd.COLORS[2], line_width=1.0)

    def _build_df(self) -> None:
        self.df_fig = f = _figure("LCO amplitude vs airspeed (red dotted line: flutter speed, nominal stiffness)",
                                  "airspeed V (m/s)", "LCO amplitude max|δ| (deg)", height=DF_HEIGHT)
        empty = {"speed": [], "amplitude": []}
        self.df_sources = {"stable": ColumnDataSource(dict(empty)), "unstable": ColumnDataSource(dict(empty))}
        r_st = f.line("speed", "amplitude", source=self.df_sources["stable"], line_color="black", line_width=2.0)
        r_un = f.line("speed", "amplitude", source=self.df_sources["unstable"], line_color="black", line_width=1.5,
                      line_dash="dashed")
        # one layer per status with a fixed colour (see _proxy: no colour mapping under a legend)
        self.sweep_sources, r_sw = {}, {}
        for status, label in pd.SWEEP_CLASSES:
            src = self.sweep_sources[status] = ColumnDataSource({**empty, "frequency": [], "status": []})
            r_sw[status] = f.scatter("speed", "amplitude", source=src, size=8, marker="circle",
                                     fill_color=pd.STATUS_COLORS[status], line_color="white")
        f.add_tools(HoverTool(renderers=list(r_sw.values()), tooltips=[
            ("run", "@status"), ("V (m/s)", "@speed{0.0}"), ("amplitude (deg)", "@amplitude{0.000}"),
            ("frequency (Hz)", "@frequency{0.00}")]))
        self.current_source = ColumnDataSource(dict(empty))
        r_cur = f.scatter("speed", "amplitude", source=self.current_source, marker="star", size=18,
                          fill_color="#ff7f0e", line_color="black")
        self.flutter_span = Span(location=None, dimension="height", line_color="#d62728", line_dash="dotted",
                                 line_width=1.5)
        f.add_layout(self.flutter_span)
        self.df_legend = _legend(f, [LegendItem(label="describing function, stable", renderers=[r_st]),
                                     LegendItem(label="describing function, unstable", renderers=[r_un]),
                                     *[LegendItem(label=label, renderers=[r_sw[status]])
                                       for status, label in pd.SWEEP_CLASSES],
                                     LegendItem(label="current run", renderers=[r_cur])])

    def _build_flutter(self) -> None:
        v_range = DataRange1d()
        self.vg_fig = self._flutter_fig("g", v_range)
        self.vf_fig = self._flutter_fig("f", v_range)

    def _flutter_fig(self, which: str, v_range):
        y = "damping" if which == "g" else "frequency"
        title = ("V-g: damping of the key modes (solid: nominal hinge stiffness, dashed: zero)" if which == "g"
                 else "V-f: frequency of the key modes (orange: current airspeed)")
        f = _figure(title, "airspeed V (m/s)", "damping g" if which == "g" else "frequency (Hz)", x_range=v_range)
        empty = {"speed": [], y: [], "mode": [], "color": []}
        src = {k: ColumnDataSource(dict(empty)) for k in ("nominal", "free", "nominal_other", "free_other")}
        rs = {}
        for k, s in src.items():
            other = k.endswith("other")
            rs[k] = f.multi_line("speed", y, source=s, line_color="color",
                                 line_width=(1.0 if other else (1.8 if k == "nominal" else 1.3)),
                                 line_alpha=0.6 if other else 1.0,
                                 line_dash="solid" if k.startswith("nominal") else "dashed")
            rs[k].visible = not other or self.all_modes
        case = {"nominal": "nominal", "free": "zero", "nominal_other": "nominal", "free_other": "zero"}
        for k, r in rs.items():
            f.add_tools(HoverTool(renderers=[r], tooltips=[("mode", "@mode"), ("hinge stiffness", case[k]),
                                                            ("V (m/s)", "$x{0.0}"), (y, "$y{0.000}")]))
        cross = {k: ColumnDataSource({"speed": [], y: [], "mode": []}) for k in ("nominal", "free")}
        rc = {k: f.scatter("speed", y, source=s, marker="x", size=10, line_width=2, line_color="#d62728")
              for k, s in cross.items()}
        f.add_tools(HoverTool(renderers=list(rc.values()), tooltips=[("flutter onset", "@mode"),
                                                                      ("V (m/s)", "@speed{0.0}")]))
        if which == "g":
            f.add_layout(Span(location=0.0, dimension="width", line_color="black", line_width=0.8))
        speed = Span(location=None, dimension="height", line_color="#ff7f0e", line_width=2,
                     name=f"current_speed_{which}")
        f.add_layout(speed)
        legend = _legend(f, [LegendItem(label="nominal stiffness", renderers=[_proxy(f, line_color="#444444",
                                                                                  line_width=1.8)]),
                             LegendItem(label="zero stiffness", renderers=[_proxy(f, line_color="#444444",
                                                                               line_width=1.3, line_dash="dashed")]),
                             LegendItem(label="other modes (all modes)",
                                        renderers=[_proxy(f, line_color=_OTHER_COLOR, line_width=1.0)]),
                             LegendItem(label="flutter onset", renderers=[rc["nominal"]])])
        setattr(self, f"{which}_sources", src)
        setattr(self, f"{which}_renderers", rs)
        setattr(self, f"{which}_crossings", cross)
        setattr(self, f"{which}_speed", speed)
        setattr(self, f"{which}_legend", legend)
        return f

    # ------------------------------------------------------------ updates
    @property
    def figures(self) -> list:
        """Every figure, in page order."""
        return [self.hinge_fig, self.acc_fig, self.hinge_phase_fig, self.acc_phase_fig, self.df_fig, self.vg_fig,
                self.vf_fig]

    def set_model(self, model) -> None:
        """The model whose surface mode V-g/V-f mark (a new model: call :meth:`set_flutter` after)."""
        self.model = model

    def set_run(self, lco, elements=None) -> None:
        """A new time-domain run: hinge rotation, acceleration, phase portraits, current point, speed markers."""
        n, dt = self.display_points, self._dtype
        h = pd.hinge_columns(lco, elements, max_points=n)
        _set(self.hinge_source, {k: h[k] for k in ("time", "hinge", "name", "color")}, dt)
        _show_lines(self.hinge_legend, h["name"])
        for box, (lo, hi), attrs in ((self.hinge_band, h["band"] or (0, 0), ("bottom", "top")),
                                     (self.hinge_window, h["window"] or (0, 0), ("left", "right"))):
            box.update(**{attrs[0]: lo, attrs[1]: hi}, visible=h["band"] is not None)
        if lco is None:
            self.hinge_fig.title.text = "Hinge rotation"
        else:
            self.hinge_fig.title.text = (f"Hinge rotation ({lco.element} band ±{(h['band'][1] - h['band'][0]) / 2:.2f}°,"
                                         f" shaded window: converged)")
        a = pd.acceleration_columns(lco, max_points=n)
        _set(self.acc_source, {k: a[k] for k in ("time", "acceleration", "name", "color")}, dt)
        _show_lines(self.acc_legend, a["name"])
        rms = a["rms_g"]
        lim = a["limit_g"]
        for k, v in (("rms+", rms), ("rms-", None if rms is None else -rms), ("limit+", lim),
                     ("limit-", None if lim is None else -lim)):
            self.acc_lines[k].location = None if v is None else float(v)
        if lco is None or not a["name"]:
            self.acc_fig.title.text = "Acceleration"
            self.acc_fig.yaxis.axis_label = "acceleration (g)"
        else:
            label = pd.acceleration_label(lco)
            rms_text = "—" if rms is None else f"{rms:.3f} g"
            self.acc_fig.title.text = f"{label[0].upper()}{label[1:]}: RMS {rms_text}, limit {lim:g} g"
            self.acc_fig.yaxis.axis_label = f"{pd.acceleration_label(lco, short=True)} (g)"
        p = pd.hinge_phase_columns(lco, max_points=n)
        _set(self.hinge_phase_source, {"hinge_window": p["hinge_window"], "hinge_rate": p["hinge_rate"]}, dt)
        d0 = p["freeplay_deg"]
        self.phase_lines[0].location = None if d0 is None else d0
        self.phase_lines[1].location = None if d0 is None else -d0
        self.hinge_phase_fig.title.text = ("Phase portrait: hinge" if lco is None else
                                           f"Phase portrait: {lco.element} hinge, {lco.metrics.window_start_s:.2f}-"
                                           f"{lco.metrics.window_end_s:.2f} s")
        q = pd.acceleration_phase_columns(lco, max_points=n)
        _set(self.acc_phase_source, {"acceleration_window": q["acceleration_window"], "jerk": q["jerk"]}, dt)
        self.acc_phase_fig.title.text = ("Phase portrait: acceleration" if q["label"] is None or lco is None
                                         else f"Phase portrait: {q['label']}")
        self.acc_phase_fig.xaxis.axis_label = f"{q['label'] or 'acceleration'} (g)"
        _set(self.current_source, pd.current_point_columns(lco))
        self.set_speed(None if lco is None else lco.speed_m_s)

    def set_speed(self, speed_m_s) -> None:
        """Move the current-airspeed lines of V-g/V-f."""
        v = None if speed_m_s is None else float(speed_m_s)
        for span in (self.g_speed, self.f_speed):
            if span.location != v:
                span.location = v

    def set_df(self, curve) -> None:
        """A new (or rescaled) describing-function curve."""
        cols = pd.df_columns(curve)
        for key, src in self.df_sources.items():
            _set(src, cols[key])

    def set_sweep(self, sweep) -> None:
        """The time-domain sweep points so far."""
        cols = pd.sweep_columns(sweep)
        labels = dict(pd.SWEEP_CLASSES)
        for status, src in self.sweep_sources.items():
            keep = np.array([st == labels[status] for st in cols["status"]], bool)
            data = {"speed": cols["speed"][keep] if keep.size else [], "amplitude": cols["amplitude"][keep] if keep.size else [],
                    "frequency": cols["frequency"][keep] if keep.size else [],
                    "status": [st for st, k in zip(cols["status"], keep) if k]}
            if not _same(src.data, data):        # a layer the new points did not touch is not sent again
                _set(src, data)

    def set_flutter(self, nominal, free) -> None:
        """New p-k results (nominal and zero hinge stiffness): the key branches, the others if shown."""
        self._flutter = (nominal, free)
        v = None if nominal is None or nominal.flutter is None else float(nominal.flutter.speed_m_s)
        self.flutter_span.location = v
        key = pd.key_branches(nominal, free, self.model)
        for which in ("g", "f"):
            src = getattr(self, f"{which}_sources")
            _set(src["nominal"], pd.flutter_columns(nominal, which, key))
            _set(src["free"], pd.flutter_columns(free, which, key))
            for name, st in (("nominal", nominal), ("free", free)):
                _set(getattr(self, f"{which}_crossings")[name], pd.crossing_columns(st, which))
        self._set_others()

    def set_all_modes(self, on: bool) -> None:
        """Show (and send) every branch, or only the key ones."""
        self.all_modes = bool(on)
        self._set_others()

    def _set_others(self) -> None:
        nominal, free = self._flutter
        key = set(pd.key_branches(nominal, free, self.model))
        for which in ("g", "f"):
            src = getattr(self, f"{which}_sources")
            rs = getattr(self, f"{which}_renderers")
            for name, st in (("nominal_other", nominal), ("free_other", free)):
                if self.all_modes and st is not None:
                    others = [j for j in pd.shown_branches(st) if j not in key]
                    cols = pd.flutter_columns(st, which, others)
                    cols["color"] = [_OTHER_COLOR] * len(cols["mode"])
                else:
                    cols = pd.flutter_columns(None, which, [])
                if len(src[name].data["mode"]) or len(cols["mode"]):
                    _set(src[name], cols)
                rs[name].visible = self.all_modes

    def layout(self):
        """Every figure in one column (the standalone HTML export)."""
        return column(*self.figures, sizing_mode="stretch_width")
