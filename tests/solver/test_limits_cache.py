"""The shared eigendecompositions (solver.timedomain.shared) and the combined search's scheduling change nothing.

Cached runs are bit-for-bit the uncached ones; the run-by-run scheduler of
combined_limits (speculative bisection runs on free slots, no configuration
run twice) gives the result of the sequential search; the search (safeguarded false position) meets the
bisection's tolerance definition and lands within its tolerance of the plain bisection's answer.
"""
import hashlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import models
from solver.limits import _FLOOR, _RESOLUTION, _fixed_search, _replay, combined_limits, surface_limits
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


def _accel(model, lim, point):
    tight = min(lim, key=lim.get)
    others = [k for k in lim if k != tight]

    def accel(f):
        fp = {e.name: 0.0 for e in model.elements}
        fp.update({tight: lim[tight], **{k: f * lim[k] for k in others}})
        st = run_lco(model, point.speed_m_s, density_kg_m3=point.density_kg_m3, mach=point.mach, freeplay_rad=fp,
                     disturbance=BOTH, duration_s=5.0, element=tight)
        return st.metrics.acceleration_rms_g or 0.0
    return tight, others, accel


def _plain_bisection(accel, limit_g=0.12, tol=1e-3):
    """The previous definition: bisection on f from [_FLOOR, 1]; returns (f, runs, final bracket)."""
    runs = [1.0]
    if accel(1.0) <= limit_g:
        return 1.0, 1, (1.0, 1.0)
    runs.append(_FLOOR)
    if accel(_FLOOR) >= limit_g * (1 + tol):
        return 0.0, 2, (0.0, _FLOOR)
    lo, hi = _FLOOR, 1.0
    while hi - lo > tol * hi:
        mid = 0.5 * (lo + hi)
        runs.append(mid)
        if accel(mid) > limit_g:
            hi = mid
        else:
            lo = mid
    return lo, len(runs), (lo, hi)


def _sequential_search(accel, limit_g=0.12, tol=1e-3):
    """:func:`_fixed_search` run by run, nothing shared; returns (f, runs, accelerations by factor)."""
    gen, seen = _fixed_search(limit_g, tol, True), {}
    f, _ = next(gen)
    try:
        while True:
            seen.setdefault(f, accel(f))
            f, _ = gen.send(seen[f])
    except StopIteration as stop:
        return stop.value[0], len(seen), seen


def _sequential_fixed_tightest(model, lim, point, limit_g=0.12, tol=1e-3):
    """The sequential search (the definition), one run per step, nothing shared."""
    tight, others, accel = _accel(model, lim, point)
    f, _, seen = _sequential_search(accel, limit_g, tol)
    return {tight: lim[tight], **{k: f * lim[k] for k in others}}, seen[f]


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
    assert "false position" in serial["fixed-tightest"].note


@pytest.mark.slow
def test_search_is_within_the_bisections_tolerance_in_fewer_runs():
    """On a real case (two airfoils, the other surface lowered to a factor inside (0, 1)) the search's
    answer meets the definition (a(f) ≤ limit, a run just above it exceeds) and is within tol·hi of the
    plain bisection's, with fewer runs."""
    m = two_airfoils()
    alone = surface_limits(m, {"a": ("a",), "b": ("b",)}, [P], disturbance=BOTH)
    lim = {"a": 0.7 * alone["a"].allowable_rad, "b": 1.6 * alone["b"].allowable_rad}
    _, _, accel = _accel(m, lim, P)
    tol = 1e-3
    f_bis, n_bis, (lo, hi) = _plain_bisection(accel, tol=tol)
    f_new, n_new, seen = _sequential_search(accel, tol=tol)
    assert 0 < f_bis < 1 and 0 < f_new < 1
    assert seen[f_new] <= 0.12 and any(x > f_new and a > 0.12 and x - f_new <= tol * x for x, a in seen.items())
    assert abs(f_new - f_bis) <= tol * max(hi, f_new)
    assert n_new < n_bis


def test_replay_asks_for_the_search_and_speculates_along_the_last_decision():
    limit, tol = 0.12, 1e-3

    def accel(f):                       # monotone: the criterion is met below f = 0.3
        return 0.12 * (1 + (f - 0.3))
    memo, asked = {}, []
    while True:
        done, path = _replay(memo, limit, tol, True, 1)
        if done is not None:
            break
        asked.append(path[0])
        memo[path[0]] = (accel(path[0]), "lco", True)
    g0, g1 = accel(_FLOOR) - limit, accel(1.0) - limit
    assert asked[:3] == [1.0, _FLOOR, _FLOOR - g0 * (1.0 - _FLOOR) / (g1 - g0)]     # false position
    assert done[0] == pytest.approx(0.3, rel=tol) and accel(done[0]) <= limit
    assert any(f > done[0] and accel(f) > limit and f - done[0] <= tol * f for f in asked)
    assert len(asked) == len(set(asked)) and len(asked) <= 6          # a bisection needs 12 runs here
    # speculation: the search's own guess of the outcomes not known yet (its last decision repeats)
    memo = {f: (accel(f), "lco", True) for f in asked[:3]}
    _, path = _replay(memo, limit, tol, True, 3)
    assert path[0] == asked[3] and len(path) == 3 and len(set(path)) == 3


def test_search_meets_the_tolerance_definition_and_beats_bisection_on_average():
    """Monotone criteria with the crossing anywhere in (_FLOOR, 1): above the resolution the answer is the
    bisection's to within tol·hi; below it the answer meets the criterion and lies under a run at a factor
    ≤ the resolution that exceeds it (conservative); never far more runs, and on average far fewer."""
    rng = np.random.default_rng(3)
    tol, n_bis, n_new = 1e-3, [], []
    for i in range(60):
        r = 10 ** rng.uniform(-5.5, -0.01)
        shape = [lambda f: 0.12 * (1 + 0.5 * (f - r)), lambda f: 0.12 + 1e-3 * np.tanh((f - r) / 0.01),
                 lambda f: 0.12 * (f / r) ** 0.3][i % 3]
        f_b, nb, (lo, hi) = _plain_bisection(shape, tol=tol)
        f_n, nn, seen = _sequential_search(shape, tol=tol)
        assert shape(f_n) <= 0.12
        if r > _RESOLUTION:
            assert abs(f_n - f_b) <= tol * max(hi, f_n)
        else:
            # resolved anyway (the bracket closed first) or stopped under a run at ≤ the resolution that exceeds
            assert (abs(f_n - f_b) <= tol * max(hi, f_n)
                    or any(f_n < x <= _RESOLUTION and a > 0.12 for x, a in seen.items()))
        assert nn <= nb + 3
        n_bis.append(nb)
        n_new.append(nn)
    assert np.mean(n_new) < 0.6 * np.mean(n_bis)


def test_search_ends_within_a_bound_on_noisy_and_step_criteria():
    """A criterion that is not monotone (noise, a step, a sign flip at every factor) still ends in a valid
    bracket, within 3 runs per halving of a bisection's (no stall on the false-position side)."""
    rng = np.random.default_rng(7)
    shapes = [lambda f: 0.12 + rng.normal() * 1e-3, lambda f: 0.12 + (1e-3 if f > 0.37 else -1e-3),
              lambda f: 0.12 + 1e-9 * np.sign(np.sin(1e9 * f)), lambda f: 0.1 + 0.04 * (f > 2e-6)]
    for shape in shapes:
        for tol in (1e-3, 0.1):
            f, n, seen = _sequential_search(shape, tol=tol)
            assert f in (0.0, 1.0, _FLOOR) or seen[f] <= 0.12
            bisection_runs = 2 + np.ceil(np.log2(1.0 / (tol * max(f, _FLOOR))))
            assert n <= 3 * bisection_runs


def test_search_stops_at_its_resolution_on_the_safe_side():
    """A crossing far below the resolution (the others need next to no freeplay) ends after a few runs,
    with a factor that meets the criterion and a note that says it is below the resolution."""
    limit, tol, r = 0.12, 1e-3, 3e-6

    def accel(f):
        return 0.12 * (1 + 0.5 * (f - r))
    f, n, seen = _sequential_search(accel, limit, tol)
    f_b, n_b, _ = _plain_bisection(accel, limit, tol)
    assert accel(f) <= limit and f <= r and n <= 5 < n_b
    gen = _fixed_search(limit, tol, True)
    x, _ = next(gen)
    try:
        while True:
            x, _ = gen.send(accel(x))
    except StopIteration as stop:
        assert stop.value[0] == f and "below the search's resolution" in stop.value[1]
