"""Entry point of ``panel serve freeplay_app`` (a Panel directory app).

Run from the repository root after ``pip install -e .``::

    panel serve freeplay_app            # then open http://localhost:5006/freeplay_app
    panel serve freeplay_app --args --sweep-results results/    # and show a sweep's results folder

Bokeh executes this file as a script once per browser session, so it uses
absolute imports and builds a new page (new widgets, new study) each time.
"""
import sys

import holoviews as hv
import panel as pn

from freeplay_app import results_source
from freeplay_app.app import create_app, exception_handler

# the server's options: ``panel serve freeplay_app --args --sweep-results DIR`` (Bokeh gives them to the script)
results_source.configure(sys.argv[1:])

pn.extension("tabulator", notifications=True, exception_handler=exception_handler, loading_indicator=False)
hv.extension("bokeh", logo=False)

create_app().servable(title="Freeplay LCO study")
