"""The repository stands alone: fail any test that opens a file beside the repository.

A ``sys.addaudithook`` sees every ``open`` event (``open``, ``io.open_code``,
``os.open``) of this process.  A path is *outside* when its real path lies
under the repository's parent folder (where ``../shared`` sits in CI) but not
in the repository.  Not counted: Python's own trees (``sys.prefix``,
``sys.path`` entries, site-packages), the temporary folder, the home folder
and the system folders, except when one of them is the parent itself (a clone
at ``/tmp/x`` or ``~/x``): then only the parent's hidden entries (``~/.cache``,
...) and, for a temporary parent, its ``tmp*``/``pytest-of-*`` entries and
those that appeared after the session started (other programs' temporary
files, e.g. matplotlib's) are not counted.  The test during which such a file was opened fails, naming the
path; an open outside any test fails the session.  Subprocesses are not seen:
``tests/test_standalone.py`` greps the sources for that.
"""
from __future__ import annotations

import os
import site
import sys
import tempfile
from pathlib import Path

import pytest

REPO = os.path.realpath(Path(__file__).resolve().parents[1])
PARENT = os.path.dirname(REPO)
_SYSTEM = ("/usr", "/proc", "/dev", "/sys", "/etc", "/lib", "/lib32", "/lib64", "/bin", "/sbin", "/opt", "/var",
           "/run", "/tmp", "/home", "/root", "/snap", "/nix", "/srv", "/mnt", "/media", "/boot")


def _under(path: str, root: str) -> bool:
    return path == root or path.startswith(root.rstrip(os.sep) + os.sep)


def _exempt_roots() -> list[str]:
    roots = [sys.prefix, sys.base_prefix, sys.exec_prefix, tempfile.gettempdir(), os.path.expanduser("~"),
             *site.getsitepackages(), site.getusersitepackages(), *sys.path, *_SYSTEM]
    real = {os.path.realpath(r) for r in roots if r}
    return sorted(r for r in real if not _under(REPO, r))          # an ancestor of the repo would exempt all


EXEMPT = _exempt_roots()
_TEMP_PARENT = os.path.realpath(tempfile.gettempdir()) == PARENT
_AT_START = set(os.listdir(PARENT)) if os.path.isdir(PARENT) else set()
_cache: dict[str, bool] = {}
current = [None]                        #: node id of the running test (None: collection, session)
violations: list[tuple[str | None, str]] = []


def outside_repo(path: str) -> bool:
    """True when ``path`` is a file beside the repository that a user's clone may not have."""
    real = os.path.realpath(path)
    if not _under(real, PARENT) or _under(real, REPO) or any(_under(real, r) for r in EXEMPT):
        return False
    top = os.path.relpath(real, PARENT).split(os.sep)[0]
    if top.startswith("."):
        return False
    return not (_TEMP_PARENT and (top not in _AT_START or top.startswith(("tmp", "pytest-of-"))))


def _audit(event, args):
    if event != "open" or not args or isinstance(args[0], int):
        return
    try:
        path = os.path.abspath(os.fsdecode(args[0]))
        bad = _cache.get(path)
        if bad is None:
            bad = _cache[path] = outside_repo(path)
        if bad:
            violations.append((current[0], path))
    except Exception:                   # never break the open being audited
        pass


sys.addaudithook(_audit)

# the persistent RFA gate cache (solver.rfa_cache): a fresh temporary directory per session, never the user's
# ~/.cache (the shipped table, models/data/rfa_fits, is read as in a fresh clone); subprocesses inherit it
os.environ["FREEPLAY_RFA_CACHE"] = tempfile.mkdtemp(prefix="freeplay-rfa-cache-")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    current[0] = item.nodeid
    yield
    current[0] = None


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    rep = (yield).get_result()
    mine = [p for n, p in violations if n == item.nodeid]
    if mine:
        violations[:] = [(n, p) for n, p in violations if n != item.nodeid]
        rep.outcome = "failed"
        rep.longrepr = (f"{item.nodeid} opened files outside the repository {REPO} (a user's clone has no "
                        f"{PARENT}/...): " + ", ".join(sorted(set(mine))))


def pytest_sessionfinish(session, exitstatus):
    if violations:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter):
    for nodeid, path in violations:
        terminalreporter.write_line(f"opened outside the repository ({nodeid or 'outside any test'}): {path}",
                                    red=True)


@pytest.fixture
def open_guard():
    """The guard's classifier and record (for the guard's own test)."""
    return outside_repo, violations
