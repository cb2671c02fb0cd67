"""The app's "Import Nastran model" card and the per-session model registry.

* :class:`SessionRegistry` — the :mod:`models` registry plus the models this
  browser session imported (``MODELS``, ``DEFAULT_MODEL``, ``build_cached``,
  ``build`` like :mod:`models`); imported models are never shared between
  sessions.
* :func:`import_uploads` — the server side of an upload, without widgets:
  the uploaded files are written under sanitised names into a fresh
  temporary folder (removed afterwards), size limits are checked, and
  :func:`models.nastran.importer.import_nastran` runs with that folder as
  the only place a BDF ``INCLUDE`` may resolve to.  Errors come back as one
  message, never a traceback.
* :class:`ImportPanel` — file inputs (OP2, OP4, BDF + includes, F06, study
  file), an *Import* button and the report of what was found; a successful
  import adds the model to the session's selector and selects it.
"""
from __future__ import annotations

import html
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import panel as pn

import models as _models

__all__ = ["SessionRegistry", "UploadError", "import_uploads", "ImportPanel", "MAX_UPLOAD_BYTES",
           "MAX_TOTAL_UPLOAD_BYTES", "ROLES"]

#: per-file and total upload limits [bytes] (the readers have their own limits, models/nastran/limits.py);
#: the environment variables FREEPLAY_MAX_UPLOAD_BYTES and FREEPLAY_MAX_TOTAL_UPLOAD_BYTES override them
MAX_UPLOAD_BYTES = 200 * 1024 ** 2
MAX_TOTAL_UPLOAD_BYTES = 400 * 1024 ** 2
ENV_MAX_UPLOAD_BYTES = "FREEPLAY_MAX_UPLOAD_BYTES"
ENV_MAX_TOTAL_UPLOAD_BYTES = "FREEPLAY_MAX_TOTAL_UPLOAD_BYTES"
MAX_FILES = 50
#: upload role → (label, accepted extensions, several files)
ROLES = {"op2": ("Modes (OP2)", ".op2", False), "op4": ("QHH (OP4, route a)", ".op4,.pch,.txt", False),
         "bdf": ("Deck (BDF + INCLUDE files)", ".bdf,.dat,.nas,.inc,.blk,.bulk", True),
         "f06": ("F06 (optional: eigenvalues)", ".f06", False), "study": ("Study file (TOML)", ".toml", False)}
_SAFE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+\-]{0,120}$")


class UploadError(ValueError):
    """An upload that cannot be imported (the message says why)."""


class SessionRegistry:
    """:mod:`models` plus this session's imported models (same interface as :mod:`models`)."""

    def __init__(self, base=None):
        self._base = base or _models
        self.imported: dict = {}
        self.DEFAULT_MODEL = getattr(self._base, "DEFAULT_MODEL", next(iter(self._base.MODELS)))
        #: families of the base registry (imported models have no siblings)
        self.FAMILIES = dict(getattr(self._base, "FAMILIES", None) or {})

    @property
    def MODELS(self) -> dict:  # noqa: N802 (the registry interface)
        out = dict(self._base.MODELS)
        out.update({k: m.description for k, m in self.imported.items()})
        return out

    def build_cached(self, name: str):
        if name in self.imported:
            return self.imported[name]
        return self._base.build_cached(name)

    def build(self, name: str, **params):
        if name in self.imported:
            if params:
                raise TypeError(f"imported model {name!r} takes no build parameters")
            return self.imported[name]
        return self._base.build(name, **params)

    def add(self, model) -> str:
        """Register ``model`` under a name not used yet ("import: <name>", numbered if needed)."""
        base = f"import: {model.name}"
        name, i = base, 2
        while name in self.MODELS:
            name, i = f"{base} ({i})", i + 1
        self.imported[name] = model
        return name


def _safe_name(name: str) -> str:
    leaf = str(name)
    if "/" in leaf or "\\" in leaf or not _SAFE.match(leaf) or ".." in leaf:
        raise UploadError(f"file name {name!r} is not allowed (letters, digits, '._+-' only, no folders)")
    return leaf


@dataclass
class _Upload:
    role: str
    name: str
    data: bytes


def import_uploads(files: dict, registry: SessionRegistry | None = None):
    """Import uploaded files: ``{role: [(file name, bytes), ...]}`` with roles from :data:`ROLES`.

    Returns
    -------
    (registry name or None, ImportResult)

    Raises
    ------
    UploadError
        Missing or oversized files, unsafe names, or anything the readers refuse (their message).
    """
    from models.nastran.importer import import_nastran
    from models.nastran.limits import env_limit
    per_file = env_limit(ENV_MAX_UPLOAD_BYTES, MAX_UPLOAD_BYTES)
    total = env_limit(ENV_MAX_TOTAL_UPLOAD_BYTES, MAX_TOTAL_UPLOAD_BYTES)
    ups = []
    for role, items in files.items():
        if role not in ROLES:
            raise UploadError(f"unknown upload role {role!r}; allowed: {list(ROLES)}")
        for name, data in items or []:
            if data is None:
                continue
            if len(data) > per_file:
                raise UploadError(f"{name}: {len(data)} bytes is more than the limit of {per_file} bytes per uploaded "
                                  f"file (set the environment variable {ENV_MAX_UPLOAD_BYTES} of the server to "
                                  "change it)")
            ups.append(_Upload(role, _safe_name(name), bytes(data)))
    if len(ups) > MAX_FILES:
        raise UploadError(f"at most {MAX_FILES} files per import, got {len(ups)}")
    if sum(len(u.data) for u in ups) > total:
        raise UploadError(f"the files add up to more than {total} bytes (set the environment variable "
                          f"{ENV_MAX_TOTAL_UPLOAD_BYTES} of the server to change it)")
    names = [u.name for u in ups]
    if len(set(names)) != len(names):
        raise UploadError(f"two uploaded files have the same name: {sorted(n for n in names if names.count(n) > 1)}")
    by = {r: [u for u in ups if u.role == r] for r in ROLES}
    if not by["op2"]:
        raise UploadError("upload the modes (OP2)")
    if not by["bdf"]:
        raise UploadError("upload the deck (BDF): its AERO/MKAERO1 cards order the QHH, or its CAERO cards give "
                          "the aerodynamics")
    with tempfile.TemporaryDirectory(prefix="freeplay_upload_") as tmp:
        root = Path(tmp)
        for u in ups:
            (root / u.name).write_bytes(u.data)
        # the main deck: the BDF that no other uploaded BDF includes (or the only one)
        decks = [u.name for u in by["bdf"]]
        included = set()
        for u in by["bdf"]:
            for m in re.finditer(rb"(?im)^\s*INCLUDE\s*'([^']+)'", u.data):
                included.add(Path(m.group(1).decode("latin-1").replace("\\", "/")).name)
        mains = [d for d in decks if d not in included]
        if len(mains) != 1:
            raise UploadError(f"cannot tell the main deck among {decks}: upload one BDF and the files it INCLUDEs")
        one = lambda r: (root / by[r][0].name) if by[r] else None
        try:
            res = import_nastran(op2=one("op2"), op4=one("op4"), bdf=root / mains[0], f06=one("f06"),
                                 study=one("study"), root=root)
        except (ValueError, KeyError, IndexError, OverflowError, FloatingPointError) as exc:
            raise UploadError(str(exc)) from None
    from .core.jobs import model_rfa_check
    res.model.meta["rfa_check"] = model_rfa_check(res.model)      # the time-domain fits and their gate
    name = registry.add(res.model) if registry is not None else None
    return name, res


def report_html(name: str | None, res) -> str:
    """The import report as HTML (what was found)."""
    d = res.report
    esc = html.escape
    rows = [("model", name or d["name"]), ("modes", f"{d['n_modes']}: " + ", ".join(f"{f:.3g}" for f in
                                                                                   d["frequencies_hz"]) + " Hz"),
            ("grids with mode shapes", d["n_grids"]),
            ("aerodynamics", f"{d['aero_route']}: Mach {d['gaf']['mach']}, {len(d['gaf']['k'])} k, "
                             f"c = {d['gaf']['ref_chord_m']:g} m")]
    if "aero" in d:
        rows.append(("aero boxes", f"{d['aero']['n_boxes']} ({'; '.join(d['aero']['splines'])})"))
    rows.append(("elements", ", ".join(f"{e['name']} ({e['kind']}, {e['stiffness_nm_per_rad']:.4g} N·m/rad, "
                                       f"±{e['freeplay_deg']:.3g}°)" for e in d["elements"]) or
                 "none: linear model (flutter only)"))
    rows.append(("outputs", ", ".join(d["outputs"]) or "none"))
    rows.append(("deck units", f"{d['units']['length']}, {d['units']['mass']} (shown in SI)"))
    for fc in d.get("flight_conditions", []):
        rows.append(("from the deck", fc["description"]))
    for b in (res.model.meta.get("rfa_check") or {}).get("machs", []):
        rows.append((f"time-domain RFA, Mach {b['mach']:g}",
                     f"{b['method']}, {b['aero_states']} states, fit error {b['max_fit_error']:.1%}: "
                     + ("checked against p-k" if b["passed"] else f"FAILS its check ({b['failed_check']}): "
                                                                   f"time-domain runs refused")))
    body = "".join(f"<tr><td class='k'>{esc(k)}</td><td>{esc(str(v))}</td></tr>" for k, v in rows)
    warn = "".join(f"<li>{esc(w)}</li>" for w in res.warnings)
    return (f"<div class='fp-import' data-ok='1'><table>{body}</table>"
            + (f"<b>Warnings</b><ul>{warn}</ul>" if warn else "") + "</div>")


class ImportPanel(pn.viewable.Viewer):
    """File uploads, an Import button and the report; a new model becomes selectable in ``study``."""

    def __init__(self, study, registry: SessionRegistry, **params):
        super().__init__(**params)
        self.study = study
        self.registry = registry
        self.inputs = {r: pn.widgets.FileInput(accept=acc, multiple=multi, sizing_mode="stretch_width",
                                               css_classes=[f"fp-upload-{r}"])
                       for r, (label, acc, multi) in ROLES.items()}
        self.button = pn.widgets.Button(label="Import", color="primary", css_classes=["fp-import-button"])
        self.report = pn.pane.HTML("<div class='fp-import' data-ok='0'>Upload the files, then Import.</div>",
                                   sizing_mode="stretch_width", css_classes=["fp-import-report"])
        self.button.on_click(self._on_import)
        items = []
        for r, w in self.inputs.items():
            items += [pn.pane.Markdown(ROLES[r][0], margin=(4, 5, 0, 5)), w]
        self.card = pn.Card(*items, self.button, self.report, title="Import Nastran model", collapsed=True,
                            sizing_mode="stretch_width", css_classes=["fp-import-card"])

    def files(self) -> dict:
        out = {}
        for r, w in self.inputs.items():
            if w.value is None:
                continue
            vals = w.value if isinstance(w.value, list) else [w.value]
            names = w.filename if isinstance(w.filename, list) else [w.filename]
            out[r] = list(zip(names, vals))
        return out

    def _on_import(self, *_):
        try:
            name, res = import_uploads(self.files(), self.registry)
        except UploadError as exc:
            self.report.object = (f"<div class='fp-import' data-ok='0'><b>Import failed:</b> "
                                  f"{html.escape(str(exc))}</div>")
            return
        self.report.object = report_html(name, res)
        self.study.param.model.objects = list(self.registry.MODELS)
        self.study.model = name

    def __panel__(self):
        return self.card
