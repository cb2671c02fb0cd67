"""The server's ``freeplay sweep`` results folder, shown on the app's envelope map while it fills.

The folder is chosen by whoever starts the server, never by a browser::

    panel serve freeplay_app --args --sweep-results results/

(:func:`configure`, called by ``freeplay_app/main.py`` with the script's
arguments).  There is no widget, URL parameter or environment variable for
it: a page can only show the one folder of its server.  The folder is read
with the readers of :mod:`freeplay_app.core.results` (a folder those readers
refuse — not a results folder, a corrupt manifest or part file — gives their
message, shown in the page), and re-read when its files change, so a sweep
still running fills the map in (:func:`snapshot`: one read per change for
every session of the process).
"""
from __future__ import annotations

import logging
import threading
from dataclasses import dataclass, field
from pathlib import Path

from .core import results

__all__ = ["OPTION", "ResultsSnapshot", "configure", "configured", "snapshot", "reset"]

log = logging.getLogger(__name__)

#: the server option (after ``panel serve freeplay_app --args``)
OPTION = "--sweep-results"

_LOCK = threading.Lock()
_STATE: dict = {"folder": None, "error": "", "cache": None}


@dataclass(frozen=True)
class ResultsSnapshot:
    """What a results folder held when it was last read.

    Attributes
    ----------
    folder : pathlib.Path or None
        The configured folder (None: the server shows none).
    rows : list of dict
        Its rows (:func:`freeplay_app.core.results.read_rows`), ordered by ``point_index``.
    n_points : int
        Points of its definition (the manifest's ``n_points``; 0 if unknown).
    error : str
        Why the folder cannot be shown ("" if it can): the readers' message, or a bad server option.
    version : tuple
        Changes whenever the folder's files change (names, sizes, modification times).
    """

    folder: Path | None
    rows: list = field(default_factory=list)
    n_points: int = 0
    error: str = ""
    version: tuple = ()

    @property
    def complete(self) -> bool:
        """Every point of the definition is on disk (the folder will not change any more)."""
        return not self.error and self.n_points > 0 and len(self.rows) >= self.n_points

    @property
    def failed(self) -> int:
        """Rows whose point failed."""
        return sum(1 for r in self.rows if r.get("status") == "failed")


def configure(argv: list[str] | None) -> None:
    """Take the server option from the app script's arguments (``[]``/None: no folder).

    ``--sweep-results DIR`` (or ``--sweep-results=DIR``) names the folder; any other argument is refused
    with a message shown in the page (the server keeps serving).
    """
    args = list(argv or [])
    folder, error = None, ""
    i = 0
    while i < len(args):
        a = args[i]
        if a == OPTION:
            if i + 1 >= len(args) or not args[i + 1] or args[i + 1].startswith("--"):
                error = f"server option {OPTION} needs a folder (panel serve freeplay_app --args {OPTION} DIR)"
                break
            folder = args[i + 1]
            i += 2
        elif a.startswith(OPTION + "="):
            folder = a.split("=", 1)[1]
            if not folder:
                error = f"server option {OPTION} needs a folder (panel serve freeplay_app --args {OPTION} DIR)"
                break
            i += 1
        else:
            error = f"unknown server option {a!r} of the app; allowed: {OPTION} DIR"
            break
    with _LOCK:
        new = (Path(folder).expanduser().resolve() if folder and not error else None, error)
        if (_STATE["folder"], _STATE["error"]) != new:
            _STATE.update(folder=new[0], error=new[1], cache=None)


def configured() -> Path | None:
    """The configured folder (None if the server shows none, or its option was bad: see :func:`snapshot`)."""
    return _STATE["folder"]


def reset() -> None:
    """Show no folder (tests)."""
    with _LOCK:
        _STATE.update(folder=None, error="", cache=None)


def _version(folder: Path) -> tuple:
    files = [folder / "manifest.json", folder / "definition.json"]
    parts = folder / "parts"
    if parts.is_dir():
        files += sorted(parts.glob("part-*.parquet"))
    out = []
    for f in files:
        try:
            st = f.stat()
        except OSError:
            continue
        out.append((f.name, st.st_size, st.st_mtime_ns))
    return tuple(out)


def snapshot() -> ResultsSnapshot | None:
    """The configured folder as it is now (re-read only if its files changed); None if none is configured."""
    with _LOCK:
        folder, error, cache = _STATE["folder"], _STATE["error"], _STATE["cache"]
        if error:
            return ResultsSnapshot(None, error=error, version=("error", error))
        if folder is None:
            return None
        version = _version(folder)
        if cache is not None and cache.version == version:
            return cache
        try:
            man = results.read_manifest(folder)
            rows = results.read_rows(folder)
            snap = ResultsSnapshot(folder, rows, int(man.get("n_points") or 0), "", version)
        except results.ResultsError as exc:
            snap = ResultsSnapshot(folder, error=str(exc), version=version)
        except Exception as exc:       # anything else of a damaged folder: a message, never a traceback
            log.exception("reading the sweep results %s failed", folder)
            snap = ResultsSnapshot(folder, error=f"results {str(folder)!r}: unreadable ({type(exc).__name__}: "
                                                 f"{exc})", version=version)
        _STATE["cache"] = snap
        return snap
