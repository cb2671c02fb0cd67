"""The motion on screen: the study's current run played back (airfoil section or aircraft stick model).

:class:`MotionView` (a ``pn.viewable.Viewer``) shows the geometry of
:mod:`freeplay_app.core.motion` in Bokeh figures — one per view, equal
scale in x and y — with a play/scrub control (``pn.widgets.Player`` over the
frame index), the slow-motion factor, the animated span (converged window or
the whole run), the aircraft's deflection scale (automatic, or the user's),
and time histories (hinge rotation with its freeplay band, the acceleration
criterion) with a cursor at the frame's instant.  A frame change updates the
``ColumnDataSource`` s and the cursor ``Span`` s in place; the figures are
built once per kind of motion (airfoil / aircraft).  "Download GIF" exports
the animation (:mod:`freeplay_app.animation_export`).

The view computes only while ``active`` (the app's "Motion" section sets it
when the section is opened) and then follows the study's run.
"""
from __future__ import annotations

import logging

import numpy as np
import panel as pn
import param
from bokeh.layouts import column as bk_column
from bokeh.layouts import row as bk_row
from bokeh.models import ColumnDataSource, Label, Range1d, Span
from bokeh.plotting import figure

from . import animation_export
from .core.motion import ROLES, motion_of
from .core.rules import bounds
from .study import Study

__all__ = ["MotionView", "SLOW_MOTION_CHOICES"]

log = logging.getLogger(__name__)

#: the slow-motion factors offered (wall-clock seconds per simulated second)
SLOW_MOTION_CHOICES = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0]
#: width of a row of views [px] (the frames; axes and toolbars come on top) and the tallest view
FRAME_WIDTH_PX = 900
MAX_FRAME_HEIGHT_PX = 420
_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2"]


class MotionView(pn.viewable.Viewer):
    """Play back the study's current run.

    Parameters
    ----------
    study : Study
    active : bool
        Compute and follow the study's run (False: nothing is computed).
    """

    study = param.ClassSelector(class_=Study, constant=True)
    active = param.Boolean(default=False)
    slow_motion = param.Selector(objects=SLOW_MOTION_CHOICES, default=10.0, label="Slow motion (× real time)")
    window = param.Selector(objects=["converged", "whole run"], default="converged", label="Animated span")
    scale = param.Number(default=None, allow_None=True, bounds=bounds("deflection_scale"),
                         inclusive_bounds=(False, True), label="Deflection scale (aircraft; empty: automatic)")

    def __init__(self, study: Study, **params):
        super().__init__(study=study, **params)
        self.motion = None
        self._kind = None
        self._lco = None
        self.player = pn.widgets.Player(start=0, end=1, value=0, interval=40, loop_policy="loop",
                                        # no faster/slower buttons: the speed is the slow-motion factor
                                        visible_buttons=["first", "previous", "reverse", "pause", "play", "next",
                                                         "last"],
                                        sizing_mode="stretch_width", css_classes=["fp-motion-player"])
        self.w_slow = pn.widgets.Select.from_param(self.param.slow_motion, width=190)
        self.w_window = pn.widgets.Select.from_param(self.param.window, width=160)
        self.w_scale = pn.widgets.FloatInput.from_param(self.param.scale, width=260, css_classes=["fp-motion-scale"])
        self.dl_gif = pn.widgets.FileDownload(callback=self._gif, filename="motion.gif", label="Download GIF",
                                              color="primary", variant="outline", width=160,
                                              css_classes=["fp-motion-gif"])
        self.caption = pn.pane.HTML("", css_classes=["fp-motion-caption"], margin=(0, 10))
        self.message = pn.pane.Alert("", alert_type="info", visible=False, sizing_mode="stretch_width",
                                     css_classes=["fp-motion-message"])
        self.figures = pn.pane.Bokeh(None, sizing_mode="stretch_width", css_classes=["fp-motion-figures"])
        self.sources, self.cursors, self.frame_label, self.ranges = {}, [], None, {}
        self.player.param.watch(self._on_frame, "value")
        self.param.watch(self._on_active, ["active"])
        self.param.watch(self._on_settings, ["slow_motion", "window"])
        self.param.watch(self._on_scale, ["scale"])
        study.param.watch(self._on_lco, ["lco"])
        self._panel = pn.Column(
            pn.Row(self.w_slow, self.w_window, self.w_scale, self.dl_gif, sizing_mode="stretch_width"),
            self.player, self.caption, self.message, self.figures, sizing_mode="stretch_width")
        if self.active:
            self._refresh()

    # ------------------------------------------------------------ reactions
    def _on_active(self, *_):
        if self.active:
            self._refresh()

    def _on_lco(self, *_):
        if self.active:
            self._refresh()

    def _on_settings(self, *_):
        if self.motion is None:
            return
        self.motion.set_slow_motion(self.slow_motion, self.window)
        if self.motion.kind == "aircraft" and self.scale is None:
            self.motion.set_scale(None)
        self._update_player()
        self._update_ranges()
        self._on_frame()

    def _on_scale(self, *_):
        if self.motion is None or self.motion.kind != "aircraft":
            return
        self.motion.set_scale(self.scale)
        self._update_ranges()
        self._on_frame()

    def _say(self, text: str, kind: str = "info") -> None:
        self.message.object = text
        self.message.alert_type = kind
        self.message.visible = bool(text)

    def _refresh(self) -> None:
        """(Re)compute the motion of the study's run; rebuild the figures only for a new kind of motion."""
        lco = self.study.lco
        if lco is self._lco and self.motion is not None:
            return
        self._lco = lco
        if lco is None:
            self.motion = None
            self._say("No run yet.")
            return
        try:
            self.motion = motion_of(lco, self.window, self.slow_motion,
                                    self.scale if lco.result.state_space.model.meta.get("kind") != "airfoil"
                                    else None)
        except ValueError as exc:
            self.motion = None
            self._say(str(exc), "warning")
            return
        m = self.motion
        self._say(m.plan.note)
        self.w_scale.visible = m.kind == "aircraft"
        layout = self._build_figures() if m.kind != self._kind else None
        self._update_histories()
        self._update_player()
        self._update_ranges()
        self.dl_gif.filename = f"motion_{m.model.name}_{lco.element}_{lco.speed_m_s:.1f}ms.gif".replace(" ", "_")
        self._on_frame()
        if layout is not None:          # attached last: the browser receives the figures with their data
            self.figures.object = layout

    def _update_player(self) -> None:
        m = self.motion
        # a plain update (not discard_events): the browser's player must get the new end too
        self.player.param.update(end=max(m.n_frames - 1, 1), value=min(self.player.value, m.n_frames - 1),
                                 interval=max(1, int(round(m.plan.interval_ms))))

    # ------------------------------------------------------------ figures
    def _build_figures(self):
        """The Bokeh figures of the current kind of motion (returned, not yet shown)."""
        m = self.motion
        self._kind = m.kind
        self.sources, self.ranges = {}, {}
        figs = []
        frame = m.frame(0)
        for view, (title, xl, yl) in m.views.items():
            xr, yr = Range1d(0, 1), Range1d(0, 1)
            # fixed axes and a frame sized to them: equal scale in x and y (_update_ranges)
            fig = figure(title=title, x_axis_label=xl, y_axis_label=yl, x_range=xr, y_range=yr,
                         frame_width=400, frame_height=300, tools="pan,wheel_zoom,box_zoom,reset,save",
                         name=f"motion_{view}")
            self.ranges[view] = (xr, yr, fig)
            for role in frame[view]:
                kind, colour, alpha, width, dash = ROLES[role]
                src = ColumnDataSource(dict(xs=[], ys=[]), name=f"motion_{view}_{role}")
                if kind == "polygon":
                    fig.patches("xs", "ys", source=src, fill_color=colour, fill_alpha=alpha, line_color=colour,
                                line_width=width)
                else:
                    fig.multi_line("xs", "ys", source=src, line_color=colour, line_width=width, line_dash=dash)
                self.sources[(view, role)] = src
            figs.append(fig)
        self.frame_label = Label(x=8, y=8, x_units="screen", y_units="screen", text="",
                                 text_font_size="11pt", background_fill_color="white", background_fill_alpha=0.7)
        figs[-1].add_layout(self.frame_label)          # the widest view (a saved PNG carries the instant)
        self.history_figs = self._history_figures()
        by_name = dict(zip(m.views, figs))
        rows = [bk_row(*[by_name[v] for v in row]) for row in m.layout]
        return bk_column(*rows, *self.history_figs, sizing_mode="stretch_width")

    def _history_figures(self):
        m = self.motion
        x = Range1d(m.plan.start_s, m.plan.end_s)
        self.cursors = []
        self.hist_sources = {}
        out = []
        fig = figure(title="Hinge rotation (deg) with the freeplay band", x_axis_label="t (s)",
                     y_axis_label="δ (deg)", x_range=x, height=200, sizing_mode="stretch_width",
                     tools="pan,wheel_zoom,box_zoom,reset,save", name="motion_hinge")
        for j in range(6):
            c = _COLOURS[j % len(_COLOURS)]
            src = ColumnDataSource(dict(t=[], y=[], lo=[], hi=[]), name=f"motion_hinge_{j}")
            fig.line("t", "y", source=src, line_color=c, line_width=1.5)
            fig.line("t", "lo", source=src, line_color=c, line_dash="dashed", line_width=1)
            fig.line("t", "hi", source=src, line_color=c, line_dash="dashed", line_width=1)
            self.hist_sources[("hinge", j)] = src
        out.append(fig)
        fig2 = figure(title="Acceleration criterion (g)", x_axis_label="t (s)", y_axis_label="a (g)", x_range=x,
                      height=170, sizing_mode="stretch_width", tools="pan,wheel_zoom,box_zoom,reset,save",
                      name="motion_acceleration")
        for j in range(3):
            src = ColumnDataSource(dict(t=[], y=[]), name=f"motion_acceleration_{j}")
            fig2.line("t", "y", source=src, line_color=_COLOURS[j], line_width=1.2)
            self.hist_sources[("acc", j)] = src
        out.append(fig2)
        for f in out:
            span = Span(location=m.plan.start_s, dimension="height", line_color="#d62728", line_width=2,
                        name="motion_cursor")
            f.add_layout(span)
            self.cursors.append(span)
        self.history_range = x
        return out

    def _update_histories(self) -> None:
        m = self.motion
        t = m.t
        step = max(1, t.size // 4000)          # the curves need no more than ~4000 points
        hist = list(m.histories().items())
        for j in range(6):
            src = self.hist_sources[("hinge", j)]
            if j < len(hist):
                _name, (d, d0, ctr) = hist[j]
                ones = np.ones(t[::step].size)
                src.data = dict(t=t[::step], y=np.rad2deg(d[::step]), lo=np.rad2deg(ctr - d0) * ones,
                                hi=np.rad2deg(ctr + d0) * ones)
            else:
                src.data = dict(t=[], y=[], lo=[], hi=[])
        acc = m.lco.acceleration() / 9.80665 if m.lco.acceleration_outputs else np.zeros((0, t.size))
        for j in range(3):
            src = self.hist_sources[("acc", j)]
            src.data = dict(t=t[::step], y=acc[j][::step]) if j < len(acc) else dict(t=[], y=[])
        self.history_range.start, self.history_range.end = m.plan.start_s, m.plan.end_s

    def _update_ranges(self) -> None:
        """Fixed axes over the whole animation, each view's frame sized to its extent (equal scale),
        the rows of ``motion.layout`` fitted to :data:`FRAME_WIDTH_PX`."""
        m = self.motion
        ext = m.extents()
        for row in m.layout:
            aspects = [(ext[v][1] - ext[v][0]) / max(ext[v][3] - ext[v][2], 1e-12) for v in row]
            h = min(MAX_FRAME_HEIGHT_PX, (FRAME_WIDTH_PX - 90 * (len(row) - 1)) / sum(aspects))
            for v, asp in zip(row, aspects):
                x0, x1, y0, y1 = ext[v]
                xr, yr, fig = self.ranges[v]
                xr.start, xr.end, yr.start, yr.end = x0, x1, y0, y1
                fig.frame_height, fig.frame_width = int(round(h)), int(round(h * asp))
        if hasattr(self, "history_range"):
            self.history_range.start, self.history_range.end = m.plan.start_s, m.plan.end_s

    def _on_frame(self, *_) -> None:
        m = self.motion
        if m is None:
            return
        k = int(min(max(self.player.value, 0), m.n_frames - 1))
        frame = m.frame(k)
        for view, roles in frame.items():
            for role, arrs in roles.items():
                src = self.sources.get((view, role))
                if src is not None:
                    src.data = dict(xs=[a[:, 0] for a in arrs], ys=[a[:, 1] for a in arrs])
        t = float(m.t[m.sample(k)])
        for span in self.cursors:
            span.location = t
        text = m.caption(k)
        if self.frame_label is not None:
            self.frame_label.text = text
        self.caption.object = (f'<span data-frame="{k}" data-t="{t:.6g}">{text} — frame {k + 1} of '
                               f'{m.n_frames}</span>')

    # ------------------------------------------------------------ export
    def _gif(self):
        if self.motion is None:
            self._refresh()
        if self.motion is None:
            raise ValueError("no motion to export: run a case first")
        try:
            return animation_export.gif_bytes(self.motion)
        except RuntimeError as exc:          # Pillow missing: one line in the page
            self._say(str(exc), "warning")
            raise

    def __panel__(self):
        return self._panel
