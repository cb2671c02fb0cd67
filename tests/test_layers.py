"""The layer rule of docs/architecture.md, read from the source: no upward import, no cycle.

Layers, bottom up (an arrow is "may import"):

    solver  <-  models  <-  freeplay_app.core  <-  freeplay_app front ends (cli, app, study, views, validation)

* ``solver`` imports neither ``models`` nor ``freeplay_app`` nor any UI library;
* ``models`` imports no ``freeplay_app`` and no UI library;
* ``freeplay_app.core`` (the study layer) imports no UI library and no front end;
* nothing imports the command line (``freeplay_app.cli``) but its own entry points;
* the module import graph of the three packages has no cycle.

Every ``import`` statement counts, inside functions too (a deferred import
is still a dependency).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("solver", "models", "freeplay_app")
UI = ("panel", "holoviews", "bokeh", "param")
FRONT_ENDS = ("freeplay_app.cli", "freeplay_app.cli_import", "freeplay_app.app", "freeplay_app.app_hooks",
              "freeplay_app.study", "freeplay_app.plots", "freeplay_app.export", "freeplay_app.importer",
              "freeplay_app.envelope_view", "freeplay_app.limits_view", "freeplay_app.compare_view",
              "freeplay_app.page_probes", "freeplay_app.validation", "freeplay_app.validation_agard",
              "freeplay_app.validation_vla", "freeplay_app.main", "freeplay_app.cards")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            out[_module_name(p)] = p
    return out


def _imports(name: str, path: Path, known: set) -> set[str]:
    """Absolute names of every module ``name`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                root = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                mod = ".".join(root + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            for a in node.names:          # ``from pkg import module`` imports the module
                sub = f"{mod}.{a.name}"
                if sub in known:
                    out.add(sub)
    return out


GRAPH = None


def _graph() -> dict[str, set]:
    global GRAPH
    if GRAPH is None:
        mods = _modules()
        known = set(mods)
        GRAPH = {n: _imports(n, p, known) for n, p in mods.items()}
    return GRAPH


def _under(mod: str, pkg: str) -> bool:
    return mod == pkg or mod.startswith(pkg + ".")


def _offenders(source_pkg: str, forbidden) -> list[str]:
    return sorted(f"{n} imports {m}" for n, deps in _graph().items() if _under(n, source_pkg)
                  for m in deps if any(_under(m, f) for f in forbidden))


def test_solver_imports_no_model_app_or_ui():
    assert not _offenders("solver", ("models", "freeplay_app") + UI)


def test_models_import_no_app_or_ui():
    assert not _offenders("models", ("freeplay_app",) + UI)


def test_study_layer_imports_no_ui_and_no_front_end():
    assert not _offenders("freeplay_app.core", UI + FRONT_ENDS)


def test_nothing_imports_the_command_line():
    bad = sorted(f"{n} imports {m}" for n, deps in _graph().items() for m in deps
                 if _under(m, "freeplay_app.cli") and not m.startswith("freeplay_app.cli_import")
                 and n not in ("freeplay_app.cli", "freeplay_app.__main__"))
    assert not bad


def _cycle() -> list[str] | None:
    # (a module that re-imports itself under ``python -m`` is not a cycle)
    g = {n: {m for m in deps if m in _graph() and m != n} for n, deps in _graph().items()}
    # a package's __init__ importing its own submodules is not a dependency cycle of the code
    for n in g:
        g[n] = {m for m in g[n] if not (m.startswith(n + ".") and _modules()[n].name == "__init__.py")}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(g[n]):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                c = visit(m)
                if c:
                    return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(g):
        if n not in state:
            c = visit(n)
            if c:
                return c
    return None


def test_no_import_cycle():
    c = _cycle()
    assert c is None, " -> ".join(c)


def test_the_rule_catches_an_upward_import(tmp_path, monkeypatch):
    """The checks are not vacuous: an upward import and a cycle planted in a copy of the graph are found."""
    global GRAPH
    g = {k: set(v) for k, v in _graph().items()}
    try:
        GRAPH = {**g, "solver.model": g["solver.model"] | {"freeplay_app.core.case"}}
        assert _offenders("solver", ("freeplay_app",))
        assert _cycle() is not None
    finally:
        GRAPH = g


@pytest.mark.parametrize("pkg", PACKAGES)
def test_every_module_is_parsed(pkg):
    assert any(_under(n, pkg) for n in _graph())


def test_reliability_page_lists_every_input_rule():
    """docs/reliability.md shows the rule table of freeplay_app/core/rules.py (a new rule must be documented)."""
    from freeplay_app.core.rules import RULES
    text = (ROOT / "docs" / "reliability.md").read_text()
    assert not [k for k in RULES if f"`{k}`" not in text]


def test_only_the_sweep_engine_imports_dask():
    """The solver and the models run anywhere: dask.distributed is the sweep engine's (freeplay_app.core.engine)."""
    cluster = ("dask", "distributed")
    bad = [o for o in _offenders("solver", cluster) + _offenders("models", cluster) + _offenders("freeplay_app", cluster)
           if not o.startswith("freeplay_app.core.engine ")]
    assert not bad
    assert _offenders("freeplay_app.core.engine", cluster)            # the check sees the engine's own import
