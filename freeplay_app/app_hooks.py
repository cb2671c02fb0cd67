"""Bokeh server hooks of the directory app (``panel serve freeplay_app`` loads this file).

``on_server_loaded`` warms the process-wide result caches of
:mod:`freeplay_app.study` with the app's default study
(:data:`freeplay_app.study.APP_DEFAULT`, the aircraft's elevator: model
build, the run, matched-point flutter, describing function, then the page's
import and the Mach sweep) on a background thread, so that the first browser
session finds them ready; the flutter map is left to the sessions (it starts
once a page has its first results).  Sessions share only these immutable caches.

Then it starts ``python -m solver.timedomain.warmup`` in a separate process:
on a fresh install numba compiles the integrators' kernels there (≈ 14 s,
once; the on-disk cache serves every later process in well under a second),
so the first actuator run of a session does not wait for the compiler.

``on_session_destroyed`` runs after a browser session was destroyed (the page
has freed its own state by then): it collects the session's reference cycles
and returns the freed heap to the system, so that the server's memory comes
back down after many users have left (docs/app.md, "Many sessions").
"""
import ctypes
import gc
import logging
import subprocess
import sys
import threading

log = logging.getLogger("freeplay_app")


def _warm() -> None:
    try:
        from freeplay_app.study import APP_DEFAULT, Study
        s = Study(run_sweep=False, **APP_DEFAULT)   # computes and caches the default run, flutter, DF
        import freeplay_app.app  # noqa: F401  (Panel, Bokeh models: imported before the first session)
        s.run_sweep = True                          # then its Mach sweep (cached for the sessions)
    except Exception:  # a failed warm-up only costs time: the session computes again
        log.exception("warming the default study failed")


def _kernel_warmup() -> None:
    """Run the kernel warm-up process and reap it (no zombie left behind when it exits)."""
    try:
        proc = subprocess.Popen([sys.executable, "-m", "solver.timedomain.warmup"], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    except OSError:  # the kernels then compile at the first run that needs them
        log.exception("starting the kernel warm-up failed")
        return
    proc.wait()


def _release_memory() -> None:
    """Collect the closed session's cycles and hand the freed heap back to the system (glibc)."""
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):   # not glibc: the memory is reused by the next sessions instead
        pass


def on_session_destroyed(session_context) -> None:
    """After Bokeh destroyed a session: release the memory a moment later, once every session-destroyed
    callback (the page's own, ``StudyApp._session_destroyed``) has run."""
    try:
        from tornado.ioloop import IOLoop
        IOLoop.current().call_later(1.0, _release_memory)
    except RuntimeError:           # no event loop (called outside the server)
        _release_memory()


def _warm_then_kernels() -> None:
    """The default study first, then the kernel warm-up process: on an installed machine (kernels cached)
    that process only costs its ~2 s of CPU for imports, which at start-up competed on a 2-core machine
    with the first page and its runs; the kernels it warms are those of the other element kinds and
    integrators (the default study's own are compiled or loaded by the server's first run)."""
    _warm()
    _kernel_warmup()


def on_server_loaded(server_context) -> None:
    threading.Thread(target=_warm_then_kernels, name="freeplay-warm", daemon=True).start()
