"""Atomic file writes: the one way the packages write a cache entry, table or results file.

A file is written under a temporary name in its own folder and renamed onto its final name
(:func:`os.replace`, atomic on one file system) only once the writer has finished: a reader never
sees a partial file, a crash leaves at most a hidden ``.<name>.<random>.tmp`` and no damaged
target, and two processes writing the same file leave one complete copy.  The lowest layer
(``solver``) holds it so that :mod:`models` and :mod:`freeplay_app.core` use the same one.
"""
from __future__ import annotations

import contextlib
import os
import uuid
from pathlib import Path

__all__ = ["atomic_path", "atomic_file"]


@contextlib.contextmanager
def atomic_path(path, suffix: str = ".tmp"):
    """A temporary path beside ``path`` for a writer that opens files itself; renamed onto ``path`` at the end.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder must exist.
    suffix : str
        The ending of the temporary name (a writer that appends an extension of its own, such as
        :func:`numpy.savez` to a name without ``.npz``, needs that extension here; prefer
        :func:`atomic_file` for those).

    Yields
    ------
    pathlib.Path
        ``<folder>/.<name>.<8 hex digits><suffix>``, not yet existing.  When the block ends without
        an exception, that file replaces ``path``; when it raises, the temporary file is removed
        (if the writer made it) and the exception goes on.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}{suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_file(path, mode: str = "wb", encoding: str | None = None):
    """An open file object whose content replaces ``path`` (atomically) when the block ends without error.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder must exist.
    mode : str
        ``"wb"`` (bytes: :func:`numpy.savez`, :func:`numpy.savez_compressed`) or ``"w"`` (text).
    encoding : str, optional
        The text encoding (text mode only; e.g. ``"utf-8"``).

    Yields
    ------
    file object
        Open on a new temporary file beside ``path`` (see :func:`atomic_path`); closed before the
        rename, removed when the block raises.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w', got {mode!r}")
    with atomic_path(path) as tmp:
        with open(tmp, mode.replace("w", "x"), encoding=encoding) as fh:     # x: a new file, never another's
            yield fh
