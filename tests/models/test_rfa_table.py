"""The shipped RFA gate table (models/data/rfa_fits, ``python -m models.rfa_table``) is complete and current:
a fresh clone's first time-domain run on a registry model does not pay for the gate."""
from __future__ import annotations

import models
from models.rfa_table import TABLE_MODELS, expected_entries, main
from solver import rfa_cache
from solver.study import rfa_cache_parts


def test_every_registry_model_with_a_time_domain_is_in_the_table():
    with_elements = [n for n in models.MODELS if models.build_cached(n).elements]
    assert sorted(with_elements) == sorted(TABLE_MODELS)
    assert models.RFA_TABLE_DIR in rfa_cache.SHIPPED_DIRS


def test_shipped_entries_are_current_and_sound(capsys):
    have = {p.name for p in models.RFA_TABLE_DIR.glob("*.npz")}
    exp = expected_entries()
    stale = [(n, m) for n, m, f in exp if f not in have]
    assert not stale, f"regenerate the table: python -m models.rfa_table ({stale})"
    assert have == {f for _, _, f in exp}                 # nothing left over from older keys
    for name, mach, fname in exp:
        m = models.build_cached(name)
        got = rfa_cache._read(models.RFA_TABLE_DIR / fname, rfa_cache.entry_key(rfa_cache_parts(m, mach)), m)
        assert got is not None, fname
        fit, chk = got
        assert chk.mach == mach and fit.n_aero_states == chk.aero_states and not chk.accepted
    assert main(["--check"]) == 0
    assert "0 of" in capsys.readouterr().out
