"""surface_limits (several surfaces, element groups, one pool) and combined_limits (critical point search)."""
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from solver.limits import FlightPoint, combined_limit, combined_limits, surface_limit, surface_limits
from solver.timedomain import Disturbance

from .test_limits import P, two_airfoils

BOTH = Disturbance("modal", 0.01, mode=(0, 3))            # both plunges


def test_surface_limits_equals_surface_limit_per_surface():
    m = two_airfoils()
    pts = [P, FlightPoint(12.0, 1.225, 0.0, "V 12")]
    with ThreadPoolExecutor(2) as ex:
        many = surface_limits(m, {"a": ("a",), "b": ("b",)}, pts, disturbance=BOTH, executor=ex)
    for k in "ab":
        one = surface_limit(m, k, pts, disturbance=BOTH)
        assert many[k].allowable_rad == one.allowable_rad
        assert many[k].critical.point == one.critical.point and len(many[k].points) == 2


def test_a_group_shares_its_freeplay():
    """Both uncoupled airfoils with freeplay at once: resultant acceleration √2 × one, limit 1/√2 × one."""
    m = two_airfoils()
    lim = surface_limits(m, {"a": ("a",), "ab": ("a", "b")}, [P], disturbance=BOTH)
    assert lim["ab"].critical.freeplay_rad == {"a": np.deg2rad(1.0), "b": np.deg2rad(1.0)}
    assert lim["ab"].allowable_rad / lim["a"].allowable_rad == pytest.approx(1 / np.sqrt(2), rel=2e-2)


def test_hinge_disturbance_goes_to_the_groups_element():
    m = two_airfoils()
    # fit="roger" (ungated, flagged): the test needs the two airfoils exactly uncoupled in the state space, which
    # only the Roger form keeps (the gated choice is a minimum-state fit, whose shared lag states couple the
    # blocks at the fit-error level, so "b"'s disturbance leaks into "a")
    rog = {"fit": "roger"}
    # a hinge rotation of "b" only: surface "a" alone sees no disturbance and decays (no LCO, no limit) ...
    lim = surface_limits(m, {"a": ("a",)}, [P], disturbance=Disturbance("hinge", 0.05, element="b"), **rog)
    assert lim["a"].allowable_rad is None
    # ... while a hinge disturbance without an element acts on each group's own element
    lim = surface_limits(m, {"a": ("a",), "b": ("b",)}, [P], disturbance=Disturbance("hinge", 0.05), **rog)
    assert lim["a"].allowable_rad == pytest.approx(lim["b"].allowable_rad, rel=1e-9)


def test_combined_limits_search_finds_the_critical_point():
    m = two_airfoils()
    pts = [FlightPoint(12.0, 1.225, 0.0, "V 12"), P]
    la = surface_limit(m, "a", pts, disturbance=BOTH)
    lb = surface_limit(m, "b", pts, disturbance=BOTH)
    with ThreadPoolExecutor(2) as ex:
        res = combined_limits(m, {"a": la.allowable_rad, "b": lb.allowable_rad}, pts, disturbance=BOTH,
                              candidates=[la.critical.point], executor=ex)
    scales = [r["scale"] for r in res["uniform_points"]]
    assert len(scales) == 2 and all(s is not None for s in scales)
    crit = pts[int(np.argmin(scales))]
    uni = res["uniform"]
    assert uni.point == crit
    direct = combined_limit(m, {"a": la.allowable_rad, "b": lb.allowable_rad}, crit, "uniform", disturbance=BOTH)
    assert uni.freeplay_rad == direct.freeplay_rad and uni.runs == 2
    ft = res["fixed-tightest"]
    assert ft.method == "fixed-tightest" and ft.runs >= 2
    # no configuration runs twice: the searches' first runs are the uniform runs at their points
    assert res["runs"] == len(pts) + (uni.runs - 1) + (ft.runs - 1) + res["speculative_unused"]


def test_bad_groups():
    m = two_airfoils()
    with pytest.raises(ValueError, match="groups"):
        surface_limits(m, {}, [P])
    with pytest.raises(ValueError, match="groups"):
        surface_limits(m, {"x": ()}, [P])
    with pytest.raises(ValueError):
        surface_limits(m, {"x": ("nope",)}, [P])
    with pytest.raises(ValueError, match="freeplay_rad"):
        surface_limits(m, {"a": ("a",)}, [P], freeplay_rad=float("nan"))
    with pytest.raises(ValueError, match="limits"):
        combined_limits(m, {"a": None}, [P])
