"""Fixtures of the app tests: a served app, headless Chromium, a small fake model registry.

Browser tests need ``/usr/bin/chromium`` (Debian's, driven by Playwright's
Python client; Playwright's own browser download cannot work here).  Without
it they are skipped, unless ``CI`` is ``"true"``: then they fail.
"""
from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tests.freeplay_app.served import ROOT, serve_app

BUILD = ROOT / "build"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]


def _need(condition: bool, why: str) -> None:
    if condition:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"{why} (required when CI=true)")
    pytest.skip(why)


@pytest.fixture(scope="session")
def served_app():
    """``panel serve freeplay_app`` on a free port (or ``FREEPLAY_TEST_PORT``) from the repo root, for the whole session.

    Yields :func:`tests.freeplay_app.served.serve_app`'s ``url``, ``port``, ``process``, ``log_path``
    (build/panel_serve_test.log when build/ exists).
    """
    port = int(os.environ.get("FREEPLAY_TEST_PORT") or 0) or None
    with serve_app(port, BUILD / "panel_serve_test.log" if BUILD.is_dir() else None, timeout_s=90.0,
                   stop_s=15.0) as server:
        yield server


@pytest.fixture(scope="session")
def browser():
    """Headless Debian Chromium through Playwright (skipped without it, failed when CI=true)."""
    _need(Path(CHROMIUM).exists(), f"{CHROMIUM} is not installed")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:  # pragma: no cover
        _need(False, "the playwright Python client is not installed")
    BUILD.mkdir(exist_ok=True)
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


# ------------------------------------------------------------------ a fake registry
def _two_surface_airfoil(envelope: bool = False):
    """The thesis airfoil with a second nonlinear element: the pitch spring as a bush "pitch"."""
    import models
    from models.airfoil import K_ALPHA
    from solver.model import NonlinearElement

    base = models.build_cached("airfoil")
    e2 = np.array([0.0, 1.0, 0.0])
    pitch = NonlinearElement(name="pitch", kind="bush", stiffness=K_ALPHA, freeplay_rad=np.deg2rad(0.5),
                             gk=K_ALPHA * np.outer(e2, e2), hinge_row=e2)
    kw = dict(base.__dict__)
    kw.update(name="two-surface", gk_free=np.diag([base.gk_free[0, 0], 0.0, 0.0]),
              elements=[base.elements[0], pitch], meta=dict(base.meta))
    if envelope:
        kw["name"] = "envelope"
        kw["meta"]["envelope"] = {"mach": [0.01, 0.06], "altitude_ft": [0.0, 10000.0], "default": [0.05, 0.0],
                                  "boundary": [[0.01, 0.0], [0.06, 0.0], [0.06, 5000.0], [0.01, 10000.0],
                                               [0.01, 0.0]]}
    return type(base)(**kw)


def _actuator_airfoil():
    """The airfoil with its flap spring replaced by an actuator rod in series with back-up springs."""
    import models
    from models.airfoil import K_BETA

    base = models.build_cached("airfoil")
    flap = base.elements[0]
    act = flap.with_freeplay(kind="actuator", stiffness=3 * K_BETA, gk=3 * K_BETA * np.outer(flap.hinge_row,
                                                                                              flap.hinge_row),
                             backup_main=6 * K_BETA, backup_cs=6 * K_BETA)
    kw = dict(base.__dict__)
    kw.update(name="pair-actuator", elements=[act], meta=dict(base.meta))
    return type(base)(**kw)


@pytest.fixture(scope="session")
def fake_registry():
    """A registry like :mod:`models`: the airfoil, a two-surface airfoil, an envelope airfoil,
    a bush/actuator pair of registry names and a model that cannot be built."""
    import models
    built = {"airfoil": models.build_cached("airfoil"), "two-surface": _two_surface_airfoil(),
             "envelope": _two_surface_airfoil(envelope=True), "pair-bush": models.build_cached("airfoil"),
             "pair-actuator": _actuator_airfoil()}

    def build_cached(name):
        if name == "broken":
            raise RuntimeError("this model is under construction")
        return built[name]

    def build(name, **kw):
        if kw:
            raise TypeError(f"no variants of {name}")
        return build_cached(name)
    return SimpleNamespace(MODELS={**{k: k for k in built}, "broken": "broken"}, DEFAULT_MODEL="airfoil",
                           FAMILIES={"pair": {"bush": "pair-bush", "actuator": "pair-actuator"}},
                           build_cached=build_cached, build=build)


def _fake_atmosphere(mach: float, altitude_ft: float) -> tuple[float, float]:
    """(speed [m/s], density [kg/m³]): 340 m/s and an exponential density (a stand-in for the ISA)."""
    return 340.0 * mach, 1.225 * float(np.exp(-altitude_ft * 0.3048 / 8500.0))


@pytest.fixture(scope="session")
def fake_atmosphere():
    """``(mach, altitude_ft) -> (speed_m_s, density_kg_m3)`` of a simple stand-in atmosphere."""
    return _fake_atmosphere
