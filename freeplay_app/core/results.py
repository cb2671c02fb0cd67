"""A sweep's results folder: the definition, a manifest, and one tidy Parquet row per point.

Layout::

    results/
      definition.json      the sweep definition (SweepDefinition.to_dict())
      manifest.json        schema, definition hash, model fingerprints, code version, created time, resumes
      parts/part-00000-<hex>.parquet ...   rows, written as they arrive (each file written atomically)

When a sweep run ends, :meth:`ResultsFolder.compact` merges the part files
into one (``part-<n>-<hex>.parquet`` whose Parquet metadata lists the parts it
replaces): the merged file is written under a temporary name and renamed —
the commit point — and only then are the parts it replaces deleted.  A
reader ignores a replaced part that a crash left behind (and the next
:func:`open_results` deletes it), so a folder is never without a row nor
with a row twice, whatever moment a crash hits.

One row per point: ``point_id``, ``point_index`` (its place in
:func:`freeplay_app.core.sweep.points`), the point's case fields (interface
units; a per-surface freeplay mapping as JSON text), the kept outputs,
``status`` (``"ok"`` or ``"failed"``) and ``error`` (the message of a point
that failed, else null).  A folder is resumed only by the definition and the
model it belongs to; a foreign folder (another definition or another model —
the model's fingerprint changed) or a corrupt one (manifest or part file
unreadable) is refused with a message and never overwritten.

Readers other modules code against: :func:`read_manifest`, :func:`read_rows`,
:func:`read_table`.
"""
from __future__ import annotations

import contextlib
import json
import subprocess
import time
import uuid
from pathlib import Path
from typing import Mapping

from solver.files import atomic_file, atomic_path

from .sweep import CASE_FIELDS, OUTPUT_TYPES, SweepDefinition, definition_hash

__all__ = ["SCHEMA_VERSION", "ResultsError", "ResultsFolder", "open_results", "read_manifest", "read_rows",
           "read_table", "read_definition", "code_version", "row_schema"]

SCHEMA_VERSION = 1
_MANIFEST = "manifest.json"
_DEFINITION = "definition.json"
_PARTS = "parts"
#: key of a merged part's Parquet metadata: JSON list of the part file names it replaces
_REPLACES = b"freeplay.replaces"


class ResultsError(ValueError):
    """A results folder that cannot be used: foreign, corrupt, or not a results folder."""


def code_version() -> dict:
    """The package version and, in a git checkout, its commit (``+dirty`` with local changes)."""
    from importlib import metadata
    try:
        version = metadata.version("freeplay-lco")
    except metadata.PackageNotFoundError:
        version = None
    commit = None
    root = Path(__file__).resolve().parents[2]
    if (root / ".git").exists():
        try:
            commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                                    text=True, timeout=5).stdout.strip() or None
            dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=5).stdout.strip()
            if commit and dirty:
                commit += "+dirty"
        except (OSError, subprocess.SubprocessError):
            commit = None
    return {"package": version, "commit": commit}


def _pa():
    import pyarrow as pa
    return pa


def _case_type(name: str, values: list):
    """Arrow type of a case-field column from its values over the points."""
    pa = _pa()
    vals = [v for v in values if v is not None]
    if any(isinstance(v, Mapping) for v in vals):
        return pa.string()                       # JSON text of {surface: deg}
    if vals and all(isinstance(v, bool) for v in vals):
        return pa.bool_()
    if vals and all(isinstance(v, int) and not isinstance(v, bool) for v in vals) and name == "disturbance_mode":
        return pa.int64()
    if vals and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return pa.float64()
    return pa.string()


def row_schema(defn: SweepDefinition, pts: list[dict]):
    """The Arrow schema of ``defn``'s rows: ids, the points' case fields, the kept outputs, status, error."""
    pa = _pa()
    used = [k for k in CASE_FIELDS if any(p.get(k) is not None for p in pts) or k in ("model", "element_kind")]
    cols = [pa.field("point_id", pa.string()), pa.field("point_index", pa.int64())]
    cols += [pa.field(k, _case_type(k, [p.get(k) for p in pts])) for k in used]
    types = {"float64": pa.float64(), "int64": pa.int64(), "bool": pa.bool_(), "string": pa.string()}
    cols += [pa.field(k, types[OUTPUT_TYPES[k]]) for k in defn.kept_outputs]
    cols += [pa.field("status", pa.string()), pa.field("error", pa.string())]
    return pa.schema(cols)


def read_manifest(folder) -> dict:
    """The manifest of a results folder (ResultsError if missing or unreadable)."""
    p = Path(folder) / _MANIFEST
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ResultsError(f"results {str(folder)!r}: no {_MANIFEST}: not a sweep results folder") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultsError(f"results {str(folder)!r}: {_MANIFEST} is corrupt ({type(exc).__name__}: {exc}); "
                           f"refusing to use it — move it away or choose another --results folder") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA_VERSION or "definition_hash" not in doc:
        raise ResultsError(f"results {str(folder)!r}: {_MANIFEST} is not a sweep manifest of schema "
                           f"{SCHEMA_VERSION}; refusing to use it")
    return doc


def read_definition(folder) -> SweepDefinition:
    """The sweep definition stored in a results folder."""
    p = Path(folder) / _DEFINITION
    try:
        return SweepDefinition.from_dict(json.loads(p.read_text(encoding="utf-8")))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, ValueError) as exc:
        raise ResultsError(f"results {str(folder)!r}: {_DEFINITION} is unreadable ({exc})") from None


def _all_part_files(folder) -> list[Path]:
    d = Path(folder) / _PARTS
    return sorted(d.glob("part-*.parquet")) if d.is_dir() else []


def _replaced(files: list[Path]) -> set[str]:
    """Names of the part files that a merged part among ``files`` replaces (left behind by a crash)."""
    import pyarrow.parquet as pq
    out: set[str] = set()
    for f in files:
        try:
            meta = pq.read_schema(f).metadata or {}
        except FileNotFoundError:
            continue
        except Exception:            # a damaged file: read_table names it
            continue
        if _REPLACES in meta:
            try:
                out.update(json.loads(meta[_REPLACES].decode("utf-8")))
            except (ValueError, UnicodeDecodeError):
                continue
    return out


def _part_files(folder) -> list[Path]:
    """The part files holding the folder's rows (without those a merged part replaces)."""
    files = _all_part_files(folder)
    gone = _replaced(files)
    return [f for f in files if f.name not in gone]


def read_table(folder):
    """Every row of a results folder as one ``pyarrow.Table``, ordered by ``point_index`` (one row per point).

    Raises
    ------
    ResultsError
        The manifest or a part file is unreadable, or a part's columns differ from the manifest's.
    """
    pa = _pa()
    man = read_manifest(folder)
    schema = pa.schema([pa.field(n, pa.type_for_alias(t)) for n, t in man["columns"]])
    for attempt in range(3):
        try:
            tables = _read_parts(folder, schema)
            break
        except FileNotFoundError:
            # a part deleted between listing and reading: a compaction committed meanwhile; list again
            if attempt == 2:
                raise ResultsError(f"results {str(folder)!r}: its part files keep changing while read; "
                                   f"try again") from None
    t = pa.concat_tables(tables) if tables else schema.empty_table()
    if t.num_rows:
        import pyarrow.compute as pc
        t = t.take(pc.sort_indices(t, [("point_index", "ascending")]))
        ids = t.column("point_id").to_pylist()
        if len(set(ids)) != len(ids):
            raise ResultsError(f"results {str(folder)!r}: a point appears twice in the part files; "
                               f"refusing to use the folder")
    return t


def _read_parts(folder, schema) -> list:
    """The part files as tables of ``schema`` (FileNotFoundError if one vanished while read)."""
    import pyarrow.parquet as pq
    pa = _pa()
    tables = []
    for f in _part_files(folder):
        try:
            t = pq.read_table(f)
        except FileNotFoundError:
            raise
        except Exception as exc:          # any damage of a part file: refused, named
            raise ResultsError(f"results {str(folder)!r}: part file {f.name} is corrupt ({type(exc).__name__}: "
                               f"{exc}); refusing to use the folder") from None
        if t.schema.names != schema.names:
            raise ResultsError(f"results {str(folder)!r}: part file {f.name} has columns {t.schema.names}, "
                               f"not the manifest's; refusing to use the folder")
        try:
            tables.append(t.cast(schema))
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as exc:
            raise ResultsError(f"results {str(folder)!r}: part file {f.name} does not match the manifest's "
                               f"types ({exc})") from None
    return tables


def read_rows(folder) -> list[dict]:
    """Every row of a results folder as dicts, ordered by ``point_index``."""
    return read_table(folder).to_pylist()


def _write_json(path: Path, doc) -> None:
    with atomic_file(path, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(doc, indent=1, sort_keys=True, default=str))


class ResultsFolder:
    """An open results folder of one definition: the points on disk and a writer of new rows.

    Made by :func:`open_results`; :meth:`write` adds rows as one part file (written to a temporary
    name and renamed, so a crash never leaves a partial file).
    """

    def __init__(self, folder: Path, schema, done_ids: set, manifest: dict):
        self.folder = Path(folder)
        self.schema = schema
        self.done_ids = set(done_ids)
        self.manifest = manifest

    def write(self, rows: list[dict]) -> None:
        """Append ``rows`` (one per point, not on disk yet) as a new part file."""
        import pyarrow.parquet as pq
        pa = _pa()
        rows = [r for r in rows if r["point_id"] not in self.done_ids]
        if not rows:
            return
        enc = []
        for r in rows:
            e = {}
            for name in self.schema.names:
                v = r.get(name)
                if isinstance(v, Mapping):
                    v = json.dumps(v, sort_keys=True)
                e[name] = v
            enc.append(e)
        table = pa.Table.from_pylist(enc, schema=self.schema)
        d = self.folder / _PARTS
        d.mkdir(exist_ok=True)
        n = len(_part_files(self.folder))
        name = f"part-{n:05d}-{uuid.uuid4().hex[:8]}.parquet"
        with atomic_path(d / name) as tmp:
            pq.write_table(table, tmp)
        self.done_ids.update(r["point_id"] for r in rows)

    def compact(self) -> int:
        """Merge the part files into one (when a sweep run ends); returns the number of files merged.

        The rows are read with :func:`read_table` (a damaged folder raises :class:`ResultsError`, nothing
        changes), written ordered by ``point_index`` to a temporary file and renamed to a new part name —
        from then on it holds the rows — and the parts it replaces (named in its metadata) are deleted.
        Nothing happens with fewer than two part files.
        """
        import pyarrow.parquet as pq
        _remove_replaced(self.folder)
        files = _part_files(self.folder)
        if len(files) < 2:
            return 0
        table = read_table(self.folder)
        names = [f.name for f in files]
        meta = dict(table.schema.metadata or {})
        meta[_REPLACES] = json.dumps(names).encode("utf-8")
        table = table.replace_schema_metadata(meta)
        d = self.folder / _PARTS
        name = f"part-{len(_all_part_files(self.folder)):05d}-{uuid.uuid4().hex[:8]}.parquet"
        with atomic_path(d / name) as tmp:      # the rename is the commit point: the merged part replaces the others
            pq.write_table(table, tmp)
        _remove_replaced(self.folder)
        return len(names)


def _remove_replaced(folder) -> None:
    """Delete the part files a merged part replaces (left behind by a compaction that was interrupted)."""
    files = _all_part_files(folder)
    for name in _replaced(files):
        with contextlib.suppress(FileNotFoundError):
            (Path(folder) / _PARTS / name).unlink()


def open_results(folder, defn: SweepDefinition, pts: list[dict], fingerprints: Mapping) -> ResultsFolder:
    """Create or resume the results folder of ``defn`` (points ``pts``, model ``fingerprints``).

    A new (absent or empty) folder gets the definition and the manifest.  An existing one is resumed
    only if its manifest belongs to the same definition (:func:`~freeplay_app.core.sweep.definition_hash`)
    and the same model fingerprints, and every part file reads; otherwise :class:`ResultsError` (nothing
    is written).  A resume by another code version is recorded in the manifest's ``resumed`` list.
    """
    folder = Path(folder)
    schema = row_schema(defn, pts)
    h = definition_hash(defn)
    fps = {str(k): v for k, v in fingerprints.items()}
    if folder.exists() and not folder.is_dir():
        raise ResultsError(f"results {str(folder)!r} is a file, not a folder")
    if folder.is_dir() and any(folder.iterdir()):
        man = read_manifest(folder)
        if man["definition_hash"] != h:
            raise ResultsError(f"results {str(folder)!r} belongs to another sweep definition (model "
                               f"{man.get('model')!r}, {man.get('n_points')} points); refusing to overwrite it — "
                               f"choose another --results folder")
        if man.get("model_fingerprints") != fps:
            raise ResultsError(f"results {str(folder)!r} was computed with another version of model "
                               f"{defn.model!r} (fingerprint {man.get('model_fingerprints')} != {fps}); refusing "
                               f"to mix results — choose another --results folder")
        if [list(c) for c in man["columns"]] != [[f.name, str(f.type)] for f in schema]:
            raise ResultsError(f"results {str(folder)!r}: the manifest's columns differ from this definition's; "
                               f"refusing to use the folder")
        t = read_table(folder)
        _remove_replaced(folder)                # what an interrupted compaction left behind
        done = set(t.column("point_id").to_pylist())
        ver = code_version()
        if ver != man.get("code_version"):
            man.setdefault("resumed", []).append({"time_utc": _now(), "code_version": ver, "points_on_disk": len(done)})
            _write_json(folder / _MANIFEST, man)
        return ResultsFolder(folder, schema, done, man)
    folder.mkdir(parents=True, exist_ok=True)
    man = {"schema": SCHEMA_VERSION, "definition_hash": h, "model": defn.model, "element_kind": defn.element_kind,
           "model_fingerprints": fps, "code_version": code_version(), "created_utc": _now(), "n_points": len(pts),
           "columns": [[f.name, str(f.type)] for f in schema], "resumed": []}
    _write_json(folder / _DEFINITION, defn.to_dict())
    _write_json(folder / _MANIFEST, man)
    return ResultsFolder(folder, schema, set(), man)


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
