"""Sweep results folders (freeplay_app.core.results) on the serial engine: resume, bad points, refusals."""
from __future__ import annotations

import json
import math

import pytest

from freeplay_app.core import results
from freeplay_app.core.engine import run_sweep
from freeplay_app.core.results import ResultsError
from freeplay_app.core.sweep import SweepDefinition


def small(speeds=(8.0, 10.0, 12.0, 14.0, 16.0, 18.0), **kw):
    return SweepDefinition(model="airfoil", analyses=("lco", "allowable"), base={"duration_s": 0.5},
                           grid={"speed_m_s": list(speeds), "freeplay_deg": [1.0, 2.0]}, batch_size=2, **kw)


def same_rows(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        for k in x:
            if isinstance(x[k], float) and math.isnan(x[k]):
                assert isinstance(y[k], float) and math.isnan(y[k]), k
            else:
                assert x[k] == y[k], (k, x[k], y[k])


def test_folder_layout_and_rows(tmp_path):
    d = small()
    r = run_sweep(d, tmp_path / "res", serial=True)
    assert (r.computed, r.skipped, r.failed, r.total) == (12, 0, 0, 12)
    man = results.read_manifest(tmp_path / "res")
    assert man["schema"] == results.SCHEMA_VERSION and man["n_points"] == 12
    assert len(man["model_fingerprints"]["model"]) == 40 and man["code_version"]["package"]
    assert results.read_definition(tmp_path / "res") == d
    t = results.read_table(tmp_path / "res")
    assert t.num_rows == 12 and t.column("point_index").to_pylist() == list(range(12))
    rows = results.read_rows(tmp_path / "res")
    same_rows(rows, r.rows)
    assert all(row["status"] == "ok" and row["error"] is None for row in rows)
    # the allowable freeplay scales with the run's freeplay (homogeneity): the same at 1 and 2 deg
    for a, b in zip(rows[0::2], rows[1::2]):
        assert a["speed_m_s"] == b["speed_m_s"] and a["freeplay_deg"] == 1.0 and b["freeplay_deg"] == 2.0
        if a["allowable_freeplay_deg"] is not None:
            assert a["allowable_freeplay_deg"] == pytest.approx(b["allowable_freeplay_deg"], rel=1e-6)


def test_resume_computes_only_the_missing_points(tmp_path):
    d = small()
    full = run_sweep(d, None, serial=True)
    seen = []

    class Stop(Exception):
        pass

    def stop_after_two_batches(rows):
        seen.extend(rows)
        if len(seen) >= 4:
            raise Stop

    with pytest.raises(Stop):
        run_sweep(d, tmp_path / "res", serial=True, on_rows=stop_after_two_batches)
    assert len(results.read_rows(tmp_path / "res")) == 4          # what arrived was flushed on the way out
    calls = []
    r = run_sweep(d, tmp_path / "res", serial=True, progress=lambda done, total: calls.append((done, total)))
    assert (r.computed, r.skipped) == (8, 4)
    assert calls[0] == (4, 12) and calls[-1] == (12, 12)
    # the interrupted run's part and this run's, merged into one when the run ended
    assert len(list((tmp_path / "res" / "parts").glob("part-*.parquet"))) == 1
    same_rows(r.rows, full.rows)
    assert [row["point_id"] for row in r.rows] == [row["point_id"] for row in full.rows]
    r3 = run_sweep(d, tmp_path / "res", serial=True)
    assert (r3.computed, r3.skipped) == (0, 12)


def test_a_bad_point_is_recorded_not_fatal(tmp_path):
    d = small(speeds=(10.0, 500.0, 12.0))
    r = run_sweep(d, tmp_path / "res", serial=True)
    assert (r.computed, r.failed) == (6, 2)
    bad = [row for row in r.rows if row["status"] == "failed"]
    assert {row["speed_m_s"] for row in bad} == {500.0}
    assert all("outside the speed range" in row["error"] and row["hinge_amplitude_deg"] is None for row in bad)
    assert all(row["status"] == "ok" for row in r.rows if row["speed_m_s"] != 500.0)
    # a deterministic failure is a result: a resume does not redo it
    assert run_sweep(d, tmp_path / "res", serial=True).computed == 0


def snapshot(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_foreign_folder_is_refused_and_kept(tmp_path):
    folder = tmp_path / "res"
    run_sweep(small(speeds=(10.0,)), folder, serial=True)
    before = snapshot(folder)
    with pytest.raises(ResultsError, match="belongs to another sweep definition"):
        run_sweep(small(speeds=(10.0, 12.0)), folder, serial=True)
    assert snapshot(folder) == before
    man = json.loads((folder / "manifest.json").read_text())
    man["model_fingerprints"] = {"model": "0" * 40}
    (folder / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ResultsError, match="another version of model"):
        run_sweep(small(speeds=(10.0,)), folder, serial=True)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(ResultsError, match="not a sweep results folder"):
        run_sweep(small(speeds=(10.0,)), other, serial=True)
    assert (other / "notes.txt").read_text() == "mine" and len(list(other.iterdir())) == 1


def test_corrupt_folder_is_refused_and_kept(tmp_path):
    folder = tmp_path / "res"
    d = small(speeds=(10.0, 12.0))
    run_sweep(d, folder, serial=True)
    part = next((folder / "parts").glob("part-*.parquet"))
    part.write_bytes(part.read_bytes()[:100])
    before = snapshot(folder)
    with pytest.raises(ResultsError, match="is corrupt"):
        run_sweep(d, folder, serial=True)
    with pytest.raises(ResultsError, match="is corrupt"):
        results.read_rows(folder)
    assert snapshot(folder) == before
    (folder / "manifest.json").write_text("{not json")
    with pytest.raises(ResultsError, match="manifest.json is corrupt"):
        run_sweep(d, folder, serial=True)
    assert (folder / "manifest.json").read_text() == "{not json"


def test_compaction_merges_the_parts_and_survives_a_crash_at_any_step(tmp_path):
    import shutil
    from freeplay_app.core.sweep import points
    d = small(speeds=(8.0, 10.0, 12.0))
    pts = points(d)
    fps = {"model": "0" * 40}
    folder = results.open_results(tmp_path / "res", d, pts, fps)
    for i, p in enumerate(pts):                      # one part file per row, as a slow sweep writes them
        folder.write([{**p, "point_index": i, "allowable_freeplay_deg": 0.1 * i, "status": "ok", "error": None}])
    parts = tmp_path / "res" / "parts"
    before = sorted(parts.glob("part-*.parquet"))
    rows = results.read_rows(tmp_path / "res")
    assert len(before) == len(pts) == len(rows) == 6
    saved = tmp_path / "saved"
    shutil.copytree(parts, saved)
    # a crash after writing a merged file but before renaming it: a temporary file, ignored
    (parts / ".part-00099-cccccccc.parquet.tmp").write_bytes(before[0].read_bytes())
    same_rows(results.read_rows(tmp_path / "res"), rows)
    (parts / ".part-00099-cccccccc.parquet.tmp").unlink()
    assert folder.compact() == 6
    after = sorted(parts.glob("part-*.parquet"))
    assert len(after) == 1 and not list(parts.glob(".*.tmp"))
    same_rows(results.read_rows(tmp_path / "res"), rows)
    man = json.loads((tmp_path / "res" / "manifest.json").read_text())
    assert man == results.read_manifest(tmp_path / "res") and man["n_points"] == 6
    # a crash after the rename, before the replaced parts were deleted: they are ignored, then removed
    for f in saved.iterdir():
        shutil.copy(f, parts / f.name)
    assert len(list(parts.glob("part-*.parquet"))) == 7
    same_rows(results.read_rows(tmp_path / "res"), rows)             # no point twice
    again = results.open_results(tmp_path / "res", d, pts, fps)       # resume: everything done, leftovers gone
    assert again.done_ids == {r["point_id"] for r in rows}
    assert sorted(parts.glob("part-*.parquet")) == after
    # a later run's new rows and the merged part merge again; a single part is left alone
    assert again.compact() == 0
    (parts / after[0].name).rename(parts / "part-00000-aaaaaaaa.parquet")
    assert len(results.read_rows(tmp_path / "res")) == 6
    with pytest.raises(ResultsError, match="is corrupt"):              # a damaged part: refused, nothing changes
        (parts / "part-00009-bbbbbbbb.parquet").write_bytes(b"junk")
        again.compact()
    assert sorted(p.name for p in parts.glob("part-*.parquet")) == ["part-00000-aaaaaaaa.parquet",
                                                                    "part-00009-bbbbbbbb.parquet"]
    # a merged part listing a part that is not on disk any more (the normal case after a clean compaction)
    (parts / "part-00009-bbbbbbbb.parquet").unlink()
    same_rows(results.read_rows(tmp_path / "res"), rows)


def test_all_analyses_on_one_point():
    d = SweepDefinition(model="airfoil", analyses=("lco", "df", "flutter_margin", "allowable"),
                        base={"duration_s": 1.0, "speed_m_s": 15.0})
    row = run_sweep(d, None, serial=True).rows[0]
    assert row["status"] == "ok", row["error"]
    assert row["lco_status"].startswith("lco") and row["hinge_amplitude_deg"] > 0
    assert row["df_amplitude_deg"] > 0 and row["df_branches"] >= 1
    # the free flap flutters below 15 m/s (airfoil zero-stiffness flutter ~7 m/s): negative margin
    assert row["flutters"] is True and row["flutter_margin"] == pytest.approx(row["flutter_speed_m_s"] / 15.0 - 1)
    assert row["allowable_freeplay_deg"] == pytest.approx(row["lco_allowable_freeplay_deg"])


def test_allowable_is_the_limits_table_at_each_point():
    from freeplay_app.core import jobs
    from freeplay_app.core.case import Case
    speeds = [9.0, 14.0, 19.0]
    table = jobs.limits(Case(model="airfoil", freeplay_deg=1.5, duration_s=1.0), speeds=speeds)
    want = [p["allowable_freeplay_deg"] for p in table["surfaces"][0]["points"]]
    d = SweepDefinition(model="airfoil", analyses=("allowable",), base={"duration_s": 1.0, "freeplay_deg": 1.5},
                        grid={"speed_m_s": speeds})
    got = [row["allowable_freeplay_deg"] for row in run_sweep(d, None, serial=True).rows]
    assert got == want and any(w is not None for w in want)


def test_hinge_stiffness_tolerance_cases():
    from freeplay_app.core.case import Case, resolve
    nominal = resolve(Case(model="airfoil", speed_m_s=12.0)).model.elements[0]
    soft = resolve(Case(model="airfoil", speed_m_s=12.0, hinge_stiffness_factor=0.8)).model.elements[0]
    assert soft.stiffness == pytest.approx(0.8 * nominal.stiffness) and (soft.gk == 0.8 * nominal.gk).all()
    d = SweepDefinition(model="airfoil", analyses=("lco",), base={"duration_s": 1.0, "speed_m_s": 15.0},
                        grid={"hinge_stiffness_factor": [0.0, 0.8, 1.0]})
    rows = run_sweep(d, None, serial=True).rows
    assert rows[0]["status"] == "failed" and "must be > 0 for a time-domain run" in rows[0]["error"]
    plain = run_sweep(SweepDefinition(model="airfoil", analyses=("lco",),
                                      base={"duration_s": 1.0, "speed_m_s": 15.0}), None, serial=True).rows[0]
    assert rows[2]["hinge_amplitude_deg"] == plain["hinge_amplitude_deg"]         # factor 1: the model as built
    assert rows[1]["hinge_amplitude_deg"] != plain["hinge_amplitude_deg"]
