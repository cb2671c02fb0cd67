"""Eigendecompositions shared by the runs of one flight point: a small per-process LRU keyed by content.

The runs of an allowable-freeplay table that share a flight point (same
model, Mach, speed and density) and a stiffness configuration (which
elements are in their free band, which are linear at nominal) integrate the
same state matrix: the combined search's bisection runs all elements with
freeplay at one point ten or more times, and the bush propagator's
all-engaged region is the same matrix for every surface at a point.  The
set-up of such a matrix — its eigendecomposition
(:func:`.piecewise_affine.diagonalize`) and, for the exponential integrator,
the step tables of its reference system — is a pure function of a few
arrays, so it is computed once per process and reused.

The key is a BLAKE2b digest of those arrays (dtype, shape and bytes) and
the scalar settings; a hit is confirmed by comparing the stored arrays with
``np.array_equal``, so a reused set-up is always the one the arrays would
give (results are bit-for-bit those of an uncached run:
``tests/solver/test_limits_cache.py``).  The model fingerprint, the flight
point and the stiffness configuration are all inside the state matrix, so
the cache never needs to be told when a model changes.  At most
:data:`MAX_ENTRIES` set-ups are kept (least recently used evicted; about
3 MB each on the 204-state aircraft); :func:`caching` switches the cache off
(the uncached reference of the tests and the benchmark).
"""
from __future__ import annotations

import contextlib
import hashlib
import threading
from collections import OrderedDict
from typing import Callable

import numpy as np

__all__ = ["MAX_ENTRIES", "lookup", "clear", "stats", "caching"]

#: set-ups kept per process (least recently used evicted)
MAX_ENTRIES = 16

_LOCK = threading.Lock()
_CACHE: OrderedDict = OrderedDict()
_STATS = {"hits": 0, "misses": 0}
_ENABLED = [True]


def _digest(parts: tuple) -> str:
    h = hashlib.blake2b(digest_size=20)
    for p in parts:
        if isinstance(p, np.ndarray):
            h.update(f"{p.dtype.str}{p.shape}".encode())
            h.update(np.ascontiguousarray(p).data)
        else:
            h.update(repr(p).encode())
        h.update(b"|")
    return h.hexdigest()


def _same(a: tuple, b: tuple) -> bool:
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not (isinstance(x, np.ndarray) and isinstance(y, np.ndarray) and x.dtype == y.dtype
                    and x.shape == y.shape and np.array_equal(x, y)):
                return False
        elif x != y:
            return False
    return True


def lookup(kind: str, parts: tuple, build: Callable):
    """``build()``, or the object an earlier call with equal ``parts`` built (same ``kind``).

    Parameters
    ----------
    kind : str
        What is built (e.g. ``"exact"``, ``"exponential"``): separate name spaces.
    parts : tuple
        Every input of ``build`` (arrays and scalars); they must not be changed afterwards.
    build : callable
        Builds the object from ``parts``; the object must not be changed by its users.
    """
    if not _ENABLED[0]:
        return build()
    key = (kind, _digest(parts))
    with _LOCK:
        hit = _CACHE.get(key)
        if hit is not None:
            _CACHE.move_to_end(key)
    if hit is not None and _same(hit[0], parts):
        with _LOCK:
            _STATS["hits"] += 1
        return hit[1]
    obj = build()
    with _LOCK:
        _STATS["misses"] += 1
        _CACHE[key] = (parts, obj)
        _CACHE.move_to_end(key)
        while len(_CACHE) > MAX_ENTRIES:
            _CACHE.popitem(last=False)
    return obj


def clear() -> None:
    """Forget every set-up and reset the counters."""
    with _LOCK:
        _CACHE.clear()
        _STATS.update(hits=0, misses=0)


def stats() -> dict:
    """``{"hits", "misses", "entries"}`` of this process."""
    with _LOCK:
        return {**_STATS, "entries": len(_CACHE)}


@contextlib.contextmanager
def caching(enabled: bool):
    """Switch the cache on or off inside a ``with`` block (process-wide; the previous state is restored)."""
    old = _ENABLED[0]
    _ENABLED[0] = bool(enabled)
    try:
        yield
    finally:
        _ENABLED[0] = old
