"""The one way the tests start the app: ``panel serve freeplay_app`` on a local port, waited for, stopped.

Used by the session-wide ``served_app`` fixture (tests/freeplay_app/conftest.py) and by tests that
need a server of their own (e.g. tests/freeplay_app/test_browser_sessions.py measures its memory).
"""
from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

__all__ = ["ROOT", "free_port", "serve_app"]

#: the repository root: the server's working directory and the first entry of its ``PYTHONPATH``
ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    """A TCP port of 127.0.0.1 that is free now (the OS picks it)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def serve_app(port: int | None = None, log_path: Path | None = None, timeout_s: float = 120.0,
              stop_s: float = 20.0, args: tuple = ()):
    """Run ``panel serve freeplay_app`` from the repository root until the block ends.

    Parameters
    ----------
    port : int, optional
        The port on 127.0.0.1 (the only websocket origin allowed); a free one when ``None``.
    log_path : pathlib.Path, optional
        The file the server's stdout and stderr are written to (truncated first); discarded when ``None``.
    timeout_s : float
        How long the server may take to open its port [s]; the test fails after it, or at once when the
        server exits first.
    stop_s : float
        How long the server has to stop after SIGTERM before it is killed [s].
    args : tuple of str
        The app's own arguments (``panel serve ... --args ARGS``), e.g. ``("--sweep-results", DIR)``.

    Yields
    ------
    types.SimpleNamespace
        ``url`` (the page, ``http://127.0.0.1:<port>/freeplay_app``), ``port``, ``process``
        (the :class:`subprocess.Popen`) and ``log_path``.

    Notes
    -----
    The wait only opens a TCP connection: an HTTP GET would build a session of its own.
    """
    port = port or free_port()
    cmd = [sys.executable, "-m", "panel", "serve", "freeplay_app", "--port", str(port), "--address", "127.0.0.1",
           "--allow-websocket-origin", f"127.0.0.1:{port}"] + (["--args", *map(str, args)] if args else [])
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    with contextlib.ExitStack() as stack:
        log = stack.enter_context(open(log_path, "w")) if log_path is not None else subprocess.DEVNULL
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, env=env)
        try:
            end = time.monotonic() + timeout_s
            while True:
                if proc.poll() is not None:
                    pytest.fail(f"panel serve exited with {proc.returncode}")
                try:
                    with socket.create_connection(("127.0.0.1", port), timeout=1):
                        break
                except OSError:
                    if time.monotonic() > end:
                        pytest.fail(f"panel serve did not open its port within {timeout_s:g} s")
                    time.sleep(0.1)
            yield SimpleNamespace(url=f"http://127.0.0.1:{port}/freeplay_app", port=port, process=proc,
                                  log_path=log_path)
        finally:
            proc.terminate()
            try:
                proc.wait(stop_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
