"""The allowable-freeplay table as the page shows it (freeplay_app.core.display) and its CSV header units."""
from __future__ import annotations

import csv
import io
import math

from freeplay_app import export
from freeplay_app.core.display import LIMITS_HEADINGS, NO_LCO, flight_point, limits_table_text

ROWS = [
    {"element_kind": "bush", "surface": "elevator", "elements": "elevator", "allowable_freeplay_deg": 0.3508269181116727,
     "mach": 0.7, "altitude_ft": 7500.0, "seat_accel_rms_g": 0.17102, "frequency_hz": 32.71, "note": ""},
    {"element_kind": "actuator", "surface": "rudder", "elements": "rudder",
     "allowable_freeplay_deg": 3.5082691811167273e-7, "mach": 0.5, "altitude_ft": 13075.0,
     "seat_accel_rms_g": 4.2e5, "frequency_hz": float("nan"), "note": ""},
    {"element_kind": "bush", "surface": "aileron", "elements": "aileron_left + aileron_right",
     "allowable_freeplay_deg": None, "mach": None, "altitude_ft": None, "seat_accel_rms_g": None,
     "frequency_hz": None, "note": "no LCO at the grid points (no zero-stiffness flutter)"},
    {"element_kind": "bush", "surface": "combined (uniform)", "elements": "elevator ±0.351, rudder ±0.2 deg",
     "allowable_freeplay_deg": float("nan"), "mach": 0.7, "altitude_ft": float("nan"), "seat_accel_rms_g": 0.12,
     "frequency_hz": None, "note": ""},
]


def test_the_table_shows_three_significant_digits_with_units_and_words():
    out = limits_table_text(ROWS)
    assert [list(r) for r in out] == [[h for h, _ in LIMITS_HEADINGS]] * len(ROWS)
    a, b, c, d = out
    assert a["allowable freeplay ±δ"] == "0.351 deg" and b["allowable freeplay ±δ"] == "3.51e-07 deg"
    assert a["critical point"] == "Mach 0.70 / 7,500 ft" and b["critical point"] == "Mach 0.50 / 13,075 ft"
    assert a["seat RMS at δ0"] == "0.171 g" and b["seat RMS at δ0"] == "4.20e+05 g"
    assert a["LCO frequency"] == "32.7 Hz" and b["LCO frequency"] == "—"
    assert c["allowable freeplay ±δ"] == NO_LCO == "no LCO" and c["critical point"] == "—"
    assert c["note"].startswith("no LCO at the grid points")
    assert d["allowable freeplay ±δ"] == "no LCO" and d["critical point"] == "—"      # NaN: never "nan"
    for r in out:
        assert not any("nan" in v.lower().replace("nano", "") or "None" in v for v in r.values()), r


def test_flight_point():
    assert flight_point(0.7, 7500.0) == "Mach 0.70 / 7,500 ft"
    assert flight_point(0.123, 25000.4) == "Mach 0.12 / 25,000 ft"
    assert flight_point(None, 0.0) == "—" and flight_point(0.5, math.inf) == "—"


def test_the_csv_keeps_full_precision_and_names_the_same_units():
    text = export.limits_csv(ROWS)
    out = list(csv.reader(io.StringIO(text)))
    header = out[0]
    for heading, unit in LIMITS_HEADINGS:
        if unit:
            assert any(f"_{unit.lower()}_" in h + "_" for h in header), (heading, unit, header)
    assert header[3] == "allowable_freeplay_deg" and "critical_mach" in header and "critical_altitude_ft" in header
    assert out[1][3] == repr(0.3508269181116727) and float(out[2][3]) == 3.5082691811167273e-7
    assert out[3][3] == ""                                  # no LCO: an empty cell, not NaN


def test_the_view_table_is_the_formatted_table():
    import pytest
    pytest.importorskip("panel")
    from freeplay_app.limits_view import LimitsView
    df = LimitsView._frame(ROWS)
    assert list(df.columns) == [h for h, _ in LIMITS_HEADINGS]
    assert df.iloc[0]["allowable freeplay ±δ"] == "0.351 deg" and df.iloc[2]["allowable freeplay ±δ"] == "no LCO"
    assert df.iloc[0]["critical point"] == "Mach 0.70 / 7,500 ft"
    assert LimitsView._frame([]).empty
