"""Numbers as an engineer reads them: significant digits with their unit, words for what is not a number.

Shared by the CLI's human output and the app's tables so that a value looks
the same everywhere.
"""
from __future__ import annotations

import math

__all__ = ["sig", "with_unit", "deg3", "flight_point", "LIMITS_HEADINGS", "NO_LCO", "limits_table_text"]


def sig(x, digits: int = 3, none: str = "—") -> str:
    """``x`` to ``digits`` significant digits, trailing zeros kept (``0.400``, ``1.83``, ``3.51e-07``).

    ``None`` gives ``none``; ``inf`` gives ``"∞"``; ``NaN`` gives ``none``.
    """
    if x is None:
        return none
    x = float(x)
    if math.isnan(x):
        return none
    if math.isinf(x):
        return "∞" if x > 0 else "-∞"
    s = f"{x:#.{digits}g}"
    return s.rstrip(".") if "e" not in s else s


def with_unit(x, unit: str, digits: int = 3, none: str = "—") -> str:
    """``sig(x)`` followed by its unit (``"0.351 deg"``); ``none`` alone when there is no value."""
    s = sig(x, digits, none)
    return s if s == none else f"{s} {unit}"


def deg3(x, none: str = "—") -> str:
    """An angle [deg] as the page and the command line print it: three decimals (``2.120``), or three
    significant digits below 0.01 (``3.51e-07``) so that a tiny freeplay never shows as ``0.000``."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return none
    x = float(x)
    return f"{x:.3f}" if x == 0 or abs(x) >= 0.01 or math.isinf(x) else sig(x)


def flight_point(mach, altitude_ft, none: str = "—") -> str:
    """An envelope point as the page prints it: ``"Mach 0.70 / 7,500 ft"`` (``none`` without a point)."""
    if mach is None or altitude_ft is None:
        return none
    mach, altitude_ft = float(mach), float(altitude_ft)
    if not (math.isfinite(mach) and math.isfinite(altitude_ft)):
        return none
    return f"Mach {mach:.2f} / {altitude_ft:,.0f} ft"


#: headings of the allowable-freeplay table on the page (the keys of :func:`limits_table_text`'s rows)
#: with the unit its values carry ("" for text); the CSV (:data:`freeplay_app.export.LIMITS_CSV_COLUMNS`)
#: names the same units in its header
LIMITS_HEADINGS = (("element", ""), ("surface", ""), ("elements / freeplays", ""), ("allowable freeplay ±δ", "deg"),
                   ("critical point", "ft"), ("seat RMS at δ0", "g"), ("LCO frequency", "Hz"), ("note", ""))

#: the words for an allowable freeplay that does not exist (no LCO at any grid point)
NO_LCO = "no LCO"


def limits_table_text(rows: list[dict]) -> list[dict]:
    """The allowable-freeplay table as the page shows it: one dict of strings per row, keyed by heading.

    Numbers get three significant digits and their unit (``"0.351 deg"``,
    ``"3.51e-07 deg"``, ``"0.412 g"``, ``"32.7 Hz"``), a missing allowable
    freeplay reads ``"no LCO"``, an infinite one ``"∞ deg"``, the critical
    point ``"Mach 0.70 / 7,500 ft"``, anything else missing ``"—"``.

    Parameters
    ----------
    rows : list of dict
        Rows of the table (:class:`freeplay_app.limits_view.LimitsTable`): allowable freeplay [deg],
        critical Mach, altitude [ft], seat RMS acceleration [g], frequency [Hz].
    """
    out = []
    for r in rows:
        a = r.get("allowable_freeplay_deg")
        a = None if a is not None and isinstance(a, float) and math.isnan(a) else a
        out.append({
            "element": str(r.get("element_kind") or "—"),
            "surface": str(r.get("surface") or "—"),
            "elements / freeplays": str(r.get("elements") or "—"),
            "allowable freeplay ±δ": NO_LCO if a is None else with_unit(a, "deg"),
            "critical point": flight_point(r.get("mach"), r.get("altitude_ft")),
            "seat RMS at δ0": with_unit(r.get("seat_accel_rms_g"), "g"),
            "LCO frequency": with_unit(r.get("frequency_hz"), "Hz"),
            "note": str(r.get("note") or ""),
        })
    return out
