"""solver.files: a write either replaces the file whole or leaves it as it was, and no temporary file stays."""
from __future__ import annotations

import numpy as np
import pytest

from solver.files import atomic_file, atomic_path


def test_atomic_file_writes_bytes_and_text_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "t.npz"
    with atomic_file(target) as fh:
        np.savez(fh, a=np.arange(3.0))
        assert not target.exists()                    # not visible before the block ends
    with np.load(target) as d:
        assert d["a"].tolist() == [0.0, 1.0, 2.0]
    text = tmp_path / "t.json"
    with atomic_file(text, "w", encoding="utf-8") as fh:
        fh.write("±1 deg\n")
    assert text.read_bytes() == "±1 deg\n".encode()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.json", "t.npz"]


def test_a_failed_write_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    target = tmp_path / "t.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="writer broke"):
        with atomic_file(target) as fh:
            fh.write(b"half of the new")
            raise RuntimeError("writer broke")
    assert target.read_bytes() == b"old"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"new")
            raise RuntimeError("writer broke")
    assert [p.name for p in tmp_path.iterdir()] == ["t.bin"] and target.read_bytes() == b"old"


def test_atomic_path_names_a_hidden_sibling_that_replaces_the_target(tmp_path):
    target = tmp_path / "part-00000.parquet"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".part-00000.parquet.") and tmp.suffix == ".tmp"
        assert not tmp.exists()
        tmp.write_bytes(b"rows")
    assert target.read_bytes() == b"rows" and [p.name for p in tmp_path.iterdir()] == [target.name]
    with atomic_path(target) as a, atomic_path(target) as b:
        assert a != b                                 # two writers of one file never share a temporary name
        a.write_bytes(b"a")
        b.write_bytes(b"b")
    assert target.read_bytes() in (b"a", b"b") and [p.name for p in tmp_path.iterdir()] == [target.name]


def test_atomic_file_refuses_other_modes(tmp_path):
    with pytest.raises(ValueError, match="mode must be 'wb' or 'w', got 'ab'"):
        with atomic_file(tmp_path / "t", "ab"):
            pass
