"""The flutter summary card (freeplay_app.cards.flutter_card) of the airfoil and of the aircraft."""
from __future__ import annotations

import re

import pytest

from freeplay_app.cards import flutter_card
from freeplay_app.core.display import sig
from freeplay_app.study import APP_DEFAULT, Study


def test_no_result_yet():
    c = flutter_card(None, None)
    assert c["status_key"] == "" and c["rows"] == [] and c["explanation"] == "no flutter analysis yet"


def test_airfoil_flutter_card_gives_both_speeds_with_units():
    s = Study(run_sweep=False)
    nom, free = s.flutter_nominal, s.flutter_free
    c = flutter_card(nom, free)
    rows = dict(c["rows"])
    v0, vz = nom.flutter.speed_m_s, free.flutter.speed_m_s
    assert rows["flutter speed, nominal stiffness"].startswith(f"{sig(v0)} m/s at ")
    assert rows["flutter speed, zero hinge stiffness"].startswith(f"{sig(vz)} m/s at ")
    assert re.search(r"at \d[\d.]* Hz \(", rows["flutter speed, nominal stiffness"])
    assert rows["density"].endswith(" kg/m³")
    assert c["status_key"] == "flutters"        # the thesis airfoil flutters in its speed range


@pytest.mark.slow
def test_aircraft_flutter_card_names_the_matched_point_and_the_free_surface():
    s = Study(run_sweep=False, **APP_DEFAULT)
    nom, free = s.flutter_nominal, s.flutter_free
    c = flutter_card(nom, free)
    rows = dict(c["rows"])
    assert rows["envelope point"] == "Mach 0.70 / 7,500 ft"
    assert rows["matched airspeed"] == f"{sig(nom.matched.speed_m_s)} m/s"
    assert "flutter speed, elevator free" in rows
    want = {(True, True): "flutters", (False, True): "free-flutters", (False, False): "stable"}
    assert c["status_key"] == want[(nom.flutters, free.flutters)]
    vf = free.matched.flutter_speed_m_s
    if vf is not None:
        assert rows["flutter speed, elevator free"].startswith(f"{sig(vf)} m/s at ")
        assert rows["margin, elevator free"] == f"{sig(100 * free.matched.margin)} % of the matched airspeed"
    else:
        assert rows["flutter speed, elevator free"] == "none up to 2 × matched"
