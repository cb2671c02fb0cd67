"""The shared eigendecompositions (solver.timedomain.shared) and the combined search's scheduling change nothing.

Cached runs are bit-for-bit the uncached ones; the run-by-run scheduler of
combined_limits (speculative bisection runs on free slots, no configuration
run twice) gives the result of the plain sequential bisection.
"""
import hashlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import models
from solver.limits import _FLOOR, _replay, combined_limits, surface_limits
from solver.study import run_lco
from solver.timedomain import Disturbance, shared

from .test_limits import P, two_airfoils
from .test_limits_groups import BOTH


def _run(model, speed, fp, el, **kw):
    return run_lco(model, speed, freeplay_rad=fp, disturbance=Disturbance("hinge", 0.02, el), duration_s=1.0,
                   element=el, **kw)


def _same(a, b):
    ra, rb = a.result, b.result
    return (np.array_equal(ra.x, rb.x) and np.array_equal(ra.hinge, rb.hinge)
            and np.array_equal(ra.xi_ddot, rb.xi_ddot) and ra.switch_times == rb.switch_times
            and a.metrics == b.metrics)


def _digest(obj) -> str:
    h = hashlib.sha1()
    for v in vars(obj).values():
        for a in (v if isinstance(v, tuple) else (v,)):
            if isinstance(a, np.ndarray):
                h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def test_cached_bush_runs_are_the_uncached_runs():
    m = models.build_cached("airfoil")
    shared.clear()
    with shared.caching(False):
        ref = _run(m, 17.447, {"flap": np.deg2rad(1.0)}, "flap")
    assert shared.stats()["entries"] == 0
    first = _run(m, 17.447, {"flap": np.deg2rad(1.0)}, "flap")
    misses = shared.stats()["misses"]
    again = _run(m, 17.447, {"flap": np.deg2rad(1.0)}, "flap")
    st = shared.stats()
    assert misses > 0 and st["misses"] == misses and st["hits"] >= misses     # the second run reused them all
    assert _same(ref, first) and _same(ref, again)
    # another speed is another state matrix: no false hit
    other = _run(m, 12.0, {"flap": np.deg2rad(1.0)}, "flap")
    assert shared.stats()["misses"] > misses and not np.array_equal(other.result.x, again.result.x)


@pytest.mark.slow
def test_cached_actuator_runs_are_the_uncached_runs_and_the_cache_is_not_written():
    m = models.build_cached("vla-actuator")
    fp = {e.name: np.deg2rad(0.5) for e in m.elements}          # all surfaces: the combined search's matrix
    el = "elevator"
    from solver.atmosphere import matched_point_ft
    v, rho = matched_point_ft(0.5, 7000.0)    # Mach 0.5 (the actuator's Mach 0.7 table fails the RFA gate, issue 15)
    kw = dict(density_kg_m3=rho, mach=0.5)
    shared.clear()
    with shared.caching(False):
        ref = _run(m, v, fp, el, **kw)
    first = _run(m, v, fp, el, **kw)
    entries = [e[1] for e in shared._CACHE.values()]
    before = [_digest(e) for e in entries]
    other = _run(m, v, {**fp, "aileron_left": np.deg2rad(0.25), "aileron_right": np.deg2rad(0.25)}, el, **kw)
    assert shared.stats()["hits"] >= 1                          # same matrix, other freeplays: shared
    assert [_digest(e) for e in entries] == before              # a run does not write into a shared set-up
    with shared.caching(False):
        other_ref = _run(m, v, {**fp, "aileron_left": np.deg2rad(0.25), "aileron_right": np.deg2rad(0.25)},
                         el, **kw)
    assert _same(ref, first) and _same(other_ref, other)


def _sequential_fixed_tightest(model, lim, point, limit_g=0.12, tol=1e-3):
    """The plain bisection (the definition), one run per step, nothing shared."""
    tight = min(lim, key=lim.get)
    others = [k for k in lim if k != tight]

    def accel(f):
        fp = {e.name: 0.0 for e in model.elements}
        fp.update({tight: lim[tight], **{k: f * lim[k] for k in others}})
        st = run_lco(model, point.speed_m_s, density_kg_m3=point.density_kg_m3, mach=point.mach, freeplay_rad=fp,
                     disturbance=BOTH, duration_s=5.0, element=tight)
        return st.metrics.acceleration_rms_g or 0.0
    if accel(1.0) <= limit_g:
        f = 1.0
    elif accel(_FLOOR) >= limit_g * (1 + tol):
        f = 0.0
    else:
        lo, hi = _FLOOR, 1.0
        while hi - lo > tol * hi:
            mid = 0.5 * (lo + hi)
            if accel(mid) > limit_g:
                hi = mid
            else:
                lo = mid
        f = lo
    return {tight: lim[tight], **{k: f * lim[k] for k in others}}, accel(f)


@pytest.mark.slow
def test_scheduled_combined_search_is_the_sequential_one_cached_or_not():
    m = two_airfoils()
    pts = [P, type(P)(12.0, 1.225, 0.0, "V 12")]
    alone = surface_limits(m, {"a": ("a",), "b": ("b",)}, pts, disturbance=BOTH)
    # a (the tightest) below its own limit, b above: the resultant of both plunges needs b lowered (bisection)
    lim = {"a": 0.7 * alone["a"].allowable_rad, "b": 1.6 * alone["b"].allowable_rad}
    with shared.caching(False):
        serial = combined_limits(m, lim, pts, disturbance=BOTH, candidates=[P])
    with ThreadPoolExecutor(3) as ex:
        spec = combined_limits(m, lim, pts, disturbance=BOTH, candidates=[P], executor=ex, slots=3)
    for k in ("uniform", "fixed-tightest"):
        assert spec[k].freeplay_rad == serial[k].freeplay_rad
        assert spec[k].acceleration_rms_g == serial[k].acceleration_rms_g and spec[k].point == serial[k].point
    assert spec["uniform_points"] == serial["uniform_points"]
    assert serial["speculative_unused"] == 0
    assert spec["runs"] == serial["runs"] + spec["speculative_unused"]
    crit = serial["fixed-tightest"].point
    fp, a = _sequential_fixed_tightest(m, lim, crit)
    assert serial["fixed-tightest"].freeplay_rad == fp and serial["fixed-tightest"].acceleration_rms_g == a
    assert "bisection" in serial["fixed-tightest"].note


def test_replay_asks_for_the_bisection_and_speculates_along_the_last_decision():
    limit = 0.12

    def accel(f):                       # monotone: the criterion is met below f = 0.3
        return 0.12 * (1 + (f - 0.3))
    memo, asked = {}, []
    while True:
        done, path = _replay(memo, limit, 1e-3, True, 1)
        if done is not None:
            break
        asked.append(path[0])
        memo[path[0]] = (accel(path[0]), "lco", True)
    assert asked[:3] == [1.0, _FLOOR, 0.5 * (_FLOOR + 1.0)]
    assert done[0] == pytest.approx(0.3, rel=2e-3) and accel(done[0]) <= limit
    assert len(asked) == len(set(asked))                     # the final bracket is not run again
    # a search that keeps lowering: the speculative path is the next mids towards the floor
    memo = {1.0: (1.0, "lco", True), _FLOOR: (0.1, "lco", True), 0.5 * (1 + _FLOOR): (1.0, "lco", True)}
    _, path = _replay(memo, limit, 1e-3, True, 3)
    m1 = 0.5 * (_FLOOR + 0.5 * (1 + _FLOOR))
    assert path == [m1, 0.5 * (_FLOOR + m1), 0.5 * (_FLOOR + 0.5 * (_FLOOR + m1))]
