"""Freeplay LCO study app: ``panel serve freeplay_app`` (see docs/app.md).

This package is kept import-light: importing it does not import Panel,
HoloViews or Bokeh (the command-line interface ``freeplay_app.cli`` is used
without them).  The Panel app lives in :mod:`freeplay_app.app` and
:mod:`freeplay_app.main`; the browser-free study component in
:mod:`freeplay_app.study`; the plots in :mod:`freeplay_app.plots`.
"""

__all__: list[str] = []
