"""The study layer: what the CLI, the app and the Python API share.

* :mod:`~freeplay_app.core.rules` — the input rules (allowed ranges, limits on work);
* :mod:`~freeplay_app.core.case` — the case (model reference, surfaces, freeplay law, flight point,
  disturbance, run settings) and its resolution into SI and a model;
* :mod:`~freeplay_app.core.jobs` — the jobs (LCO run, flutter, DF, sweep, envelope map, limits)
  and their JSON-ready summaries;
* :mod:`~freeplay_app.core.envelope` — flight conditions: airspeed, or Mach and altitude in an envelope;
* :mod:`~freeplay_app.core.work` — the background-work mechanism of the app (cancellation, progress);
* :mod:`~freeplay_app.core.sweep` — sweep definitions (TOML; points of many cases, analyses, outputs);
* :mod:`~freeplay_app.core.results` — a sweep's results folder (Parquet rows, manifest, resume);
* :mod:`~freeplay_app.core.engine` — the sweep engine on dask.distributed (the only importer of dask);
* :mod:`~freeplay_app.core.jsonify` — JSON-ready values.

This package imports :mod:`solver` and :mod:`models`, never a UI library nor
the front ends (``freeplay_app.cli``, ``freeplay_app.app``, ``freeplay_app.study``);
``tests/test_layers.py`` enforces it.

Example
-------
>>> from freeplay_app.core import Case, jobs
>>> run = jobs.lco(Case(model="airfoil", speed_m_s=17.447, freeplay_deg=2.12))   # doctest: +SKIP
>>> run.doc["status"]                                                            # doctest: +SKIP
'lco-periodic'
"""
from .case import SURFACE_ALL, Case, NoElementError, ResolvedCase, load, resolve, surface_groups, table_surfaces
from .jsonify import jsonable

__all__ = ["Case", "ResolvedCase", "NoElementError", "SURFACE_ALL", "load", "resolve", "surface_groups",
           "table_surfaces", "jsonable"]
