"""The input rules of a study: one table of allowed ranges for the CLI, the app, study files and Python.

Every value a person gives passes through :func:`check` with the name of its
rule; the message names the parameter as that front end spells it (``flag``:
``--freeplay-deg`` on the command line, the widget label in the app) and the
allowed range with its unit.  The app takes its widget bounds from the same
table (:func:`bounds`), so a range is written once.

Units are those of the interface: degrees for angles, feet for altitude,
m/s for airspeed; :mod:`freeplay_app.core.case` converts to SI.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Rule", "RULES", "check", "bounds", "rule", "check_count", "MAX_SPEEDS", "MAX_GRID_POINTS",
           "MAX_SAMPLES", "MAX_MAP_POINTS", "MAX_SWEEP_POINTS"]

from solver.pk import MAX_SPEEDS            # noqa: E402  the most speeds of one p-k / DF / sweep request
from solver.timedomain import MAX_SAMPLES   # noqa: E402  the most output samples of one time-domain run

#: the most points of one envelope grid or point list (limits table, DF points)
MAX_GRID_POINTS = 5000
#: the most matched points of one flutter map (a p-k sweep of ~70 speeds each: ~0.3 s per point)
MAX_MAP_POINTS = 150
#: the most points of one sweep definition (freeplay_app.core.sweep; ~0.1-1 s of work each)
MAX_SWEEP_POINTS = 20000


@dataclass(frozen=True)
class Rule:
    """An allowed range ``lo … hi`` (each end open or closed) of one input, in interface units.

    Attributes
    ----------
    name : str
        The case field (Python name).
    label : str
        What it is, with its unit, for messages.
    unit : str
        Unit of ``lo``/``hi`` ("" for dimensionless).
    lo, hi : float
        Allowed range.
    lo_open, hi_open : bool
        True: the end itself is not allowed.
    """

    name: str
    label: str
    unit: str
    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False

    def describe(self) -> str:
        """The range as text, e.g. ``"> 0 and <= 30 deg"``."""
        lo = f"{'>' if self.lo_open else '>='} {self.lo:g}"
        hi = f"{'<' if self.hi_open else '<='} {self.hi:g}"
        return f"{lo} and {hi}{(' ' + self.unit) if self.unit else ''}"

    def contains(self, v: float) -> bool:
        return ((v > self.lo if self.lo_open else v >= self.lo) and
                (v < self.hi if self.hi_open else v <= self.hi))


def _r(name, label, unit, lo, hi, lo_open=False, hi_open=False):
    return name, Rule(name, label, unit, float(lo), float(hi), lo_open, hi_open)


#: the rule of every numeric input, by case field
RULES = dict([
    # below a micro-degree a gap is no longer a physical quantity (and its radians approach underflow)
    _r("freeplay_deg", "freeplay, half gap", "deg", 1e-6, 30.0),
    _r("gap_offset_deg", "gap offset (centre of the free band)", "deg", -30.0, 30.0),
    _r("preload_nm", "preload hinge moment", "N m", -1e7, 1e7),
    _r("hinge_moment_limit_nm", "limit hinge moment", "N m", 0.0, 1e9, lo_open=True),
    _r("speed_m_s", "airspeed", "m/s", 0.0, 2000.0, lo_open=True),
    _r("density_kg_m3", "air density", "kg/m^3", 0.0, 10.0, lo_open=True),
    _r("mach", "Mach number", "", 0.0, 5.0),
    _r("altitude_ft", "altitude", "ft", -2000.0, 100000.0),
    _r("duration_s", "simulated duration", "s", 0.0, 120.0, lo_open=True),
    _r("dt_s", "output step", "s", 1e-6, 0.1),
    _r("disturbance_m", "plunge / modal displacement", "m or modal unit", -1.0, 1.0),
    _r("disturbance_deg", "initial hinge rotation / pulse", "deg", -45.0, 45.0),
    _r("pulse_s", "pulse length", "s", 0.001, 2.0),
    _r("hinge_stiffness_factor", "factor on the hinge stiffness", "", 0.0, 100.0),
    _r("structural_damping", "added modal damping ratio (fraction of critical)", "", 0.0, 0.2),
    _r("altitude_step_ft", "altitude step of the grid", "ft", 100.0, 50000.0),
    _r("workers", "worker processes", "", 1, 256),
    _r("sweep_points", "time-domain sweep points", "", 3, 60),
    _r("n_modes", "fictitious-mass modes kept", "", 1, 200),
    _r("actuator_area_mm2", "actuator rod area", "mm^2", 0.0, 1e5, lo_open=True),
    # the motion on screen (freeplay_app/core/motion.py): wall-clock seconds per simulated second,
    # and the factor on the aircraft's elastic deflection in the drawing
    _r("slow_motion", "slow-motion factor (wall-clock s per simulated s)", "", 0.1, 1000.0),
    _r("deflection_scale", "deflection scale factor of the drawing", "", 0.0, 1e6, lo_open=True),
])


def rule(name: str) -> Rule:
    """The rule of input ``name`` (KeyError if there is none)."""
    return RULES[name]


def check(name: str, value, flag: str | None = None, integer: bool = False) -> float:
    """``value`` as a float if rule ``name`` allows it, else ``ValueError`` naming ``flag``.

    Parameters
    ----------
    name : str
        Key of :data:`RULES`.
    value : float or str
        The value as given (a string is parsed).
    flag : str, optional
        How the front end names the input (default ``name``).
    integer : bool
        The value must be a whole number.
    """
    r = RULES[name]
    flag = flag or name
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{flag} ({r.label}) must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{flag} ({r.label}) must be finite: {r.describe()}, got {value!r}")
    if not r.contains(v):
        raise ValueError(f"{flag} ({r.label}) must be {r.describe()}, got {v:g}")
    if integer and v != int(v):
        raise ValueError(f"{flag} ({r.label}) must be a whole number, got {v:g}")
    return int(v) if integer else v


def bounds(name: str) -> tuple[float, float]:
    """(lo, hi) of rule ``name``, for a widget."""
    r = RULES[name]
    return r.lo, r.hi


def check_count(n: int, limit: int, what: str, flag: str) -> None:
    """Refuse ``n`` items of ``what`` above ``limit`` before any work starts."""
    if n > limit:
        raise ValueError(f"{flag}: {n:,} {what} exceed the limit of {limit:,} per request; "
                         f"use a coarser step or split the request")
