"""The persistent cache of RFA gate results (solver.rfa_cache): hit, miss, corrupt entries, shipped tables."""
from __future__ import annotations

import numpy as np
import pytest

import models
from solver import rfa_cache, study


@pytest.fixture()
def airfoil():
    return models.build_cached("airfoil")


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    """An empty user cache and no shipped tables; the in-process cache forgotten; selections counted."""
    d = tmp_path / "rfa"
    monkeypatch.setenv(rfa_cache.CACHE_ENV, str(d))
    monkeypatch.setattr(rfa_cache, "SHIPPED_DIRS", [])
    study._CHECK_CACHE.clear()
    calls = []
    real = study.select_fit

    def counting(*a, **kw):
        calls.append(a[1])
        return real(*a, **kw)
    monkeypatch.setattr(study, "select_fit", counting)
    yield d, calls
    study._CHECK_CACHE.clear()


def _fit_arrays(fit):
    return [np.asarray(getattr(fit, k)) for k in ("lag_roots", "k_fit", "element_max_error", "coeffs", "quasi",
                                                  "d", "e") if hasattr(fit, k)]


def test_miss_then_hit_gives_the_same_fit_bit_for_bit(airfoil, cache):
    d, calls = cache
    f1, c1 = study.gated_rfa(airfoil, 0.0)
    assert calls == [0.0] and c1.passed
    files = list(d.glob("*.npz"))
    assert len(files) == 1 and files[0].name.startswith("airfoil-thesis_M0_")
    study._CHECK_CACHE.clear()                       # a new process: only the disk remains
    f2, c2 = study.gated_rfa(airfoil, 0.0)
    assert calls == [0.0]                            # no second selection
    assert type(f2) is type(f1) and f2.max_error == f1.max_error
    for a, b in zip(_fit_arrays(f1), _fit_arrays(f2)):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    assert c2.summary() == c1.summary()
    # the state space of the cached fit is the one that was gated
    from solver.statespace import assemble_state_space
    m1 = assemble_state_space(airfoil, f1, 1.225, 15.0).matrix(np.ones(1))
    m2 = assemble_state_space(airfoil, f2, 1.225, 15.0).matrix(np.ones(1))
    assert np.array_equal(m1, m2)


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage", "other-table"])
def test_a_corrupt_entry_is_recomputed_not_trusted(airfoil, cache, damage):
    d, calls = cache
    f1, c1 = study.gated_rfa(airfoil, 0.0)
    path = next(d.glob("*.npz"))
    raw = bytearray(path.read_bytes())
    if damage == "truncate":
        path.write_bytes(bytes(raw[: len(raw) // 2]))
    elif damage == "flip":                          # a flipped bit inside the compressed arrays
        raw[len(raw) // 3] ^= 0x10
        path.write_bytes(bytes(raw))
    elif damage == "garbage":
        path.write_bytes(b"not an npz at all")
    else:                                           # a sound entry, but of another table under this name
        other = models.build("airfoil")
        other.gaf.q[0] *= 1.01
        key = rfa_cache.entry_key(study.rfa_cache_parts(airfoil, 0.0))
        rfa_cache.store(d, key, study.rfa_cache_parts(airfoil, 0.0), airfoil.name,
                        study.prepare_rfa(other, 0.0), c1)
    study._CHECK_CACHE.clear()
    f2, c2 = study.gated_rfa(airfoil, 0.0)
    assert calls == [0.0, 0.0]                       # recomputed
    assert c2.summary() == c1.summary() and np.array_equal(_fit_arrays(f2)[0], _fit_arrays(f1)[0])
    study._CHECK_CACHE.clear()
    study.gated_rfa(airfoil, 0.0)                    # and the rewritten entry is sound again
    assert calls == [0.0, 0.0]


def test_key_changes_with_the_code_table_and_settings(airfoil, cache, monkeypatch):
    parts = study.rfa_cache_parts(airfoil, 0.0)
    key = rfa_cache.entry_key(parts)
    assert rfa_cache.code_version() == rfa_cache.CODE_VERSION      # stable within a process
    assert rfa_cache.entry_key(dict(parts)) == key
    assert rfa_cache.entry_key({**parts, "tolerance": 0.03}) != key
    other = models.build("airfoil")
    other.gaf.q[0, 3, 0, 0] += 1e-9
    assert rfa_cache.entry_key(study.rfa_cache_parts(other, 0.0)) != key
    monkeypatch.setattr(rfa_cache, "CODE_VERSION", "something-else")
    assert rfa_cache.entry_key(parts) != key
    # the code version ignores docstrings and comments, not code
    import ast

    def dump(src):
        return ast.dump(rfa_cache._strip_docstrings(ast.parse(src)), annotate_fields=False)
    a = 'def f(x):\n    """Doc."""\n    return x + 1  # one\n'
    assert dump(a) == dump('def f(x):\n    """Other words."""\n    # a comment\n    return x + 1\n')
    assert dump(a) != dump('def f(x):\n    """Doc."""\n    return x + 2\n')


def test_shipped_tables_are_read_only_and_the_cache_can_be_disabled(airfoil, cache, tmp_path, monkeypatch):
    d, calls = cache
    shipped = tmp_path / "shipped"
    f1, c1 = study.gated_rfa(airfoil, 0.0)
    shipped.mkdir()
    for p in d.glob("*.npz"):
        p.rename(shipped / p.name)
    monkeypatch.setattr(rfa_cache, "SHIPPED_DIRS", [shipped])
    monkeypatch.setenv(rfa_cache.CACHE_ENV, "off")
    assert rfa_cache.cache_dir() is None
    study._CHECK_CACHE.clear()
    f2, c2 = study.gated_rfa(airfoil, 0.0)
    assert calls == [0.0] and c2.summary() == c1.summary()       # from the shipped table
    assert not d.exists() or not list(d.glob("*.npz"))            # nothing written anywhere
    monkeypatch.setattr(rfa_cache, "SHIPPED_DIRS", [])
    study._CHECK_CACHE.clear()
    study.gated_rfa(airfoil, 0.0)
    assert calls == [0.0, 0.0]                                    # neither cache: computed, still not written
    assert not list(d.glob("*.npz")) and not list(shipped.glob(".*"))    # nor a temporary file


def test_cache_dir_defaults(monkeypatch, tmp_path):
    monkeypatch.delenv(rfa_cache.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert rfa_cache.cache_dir() == tmp_path / "freeplay-lco" / "rfa"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert str(rfa_cache.cache_dir()).endswith(".cache/freeplay-lco/rfa")
    monkeypatch.setenv(rfa_cache.CACHE_ENV, str(tmp_path / "x"))
    assert rfa_cache.cache_dir() == tmp_path / "x"
