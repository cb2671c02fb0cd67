"""A sweep definition: one model, many cases of the study layer, the analyses run at each and the outputs kept.

A :class:`SweepDefinition` is what ``freeplay sweep sweep.toml`` runs and what
a script builds in Python (:meth:`SweepDefinition.from_dict`); the engine
(:mod:`freeplay_app.core.engine`) runs it on dask.distributed or in-process
and the results folder (:mod:`freeplay_app.core.results`) keeps one row per
point.  Each point is a :class:`~freeplay_app.core.case.Case` (interface
units: degrees, feet, m/s) made of

* ``base``: case fields shared by every point;
* ``envelope`` (envelope models): the (Mach, altitude [ft]) grid inside the
  model's envelope polygon (:func:`freeplay_app.core.jobs.envelope_map_points`);
* ``grid``: case field → list of values, the full cartesian product;
* ``cases``: an explicit list of case-field dicts.

The points are the product envelope × grid × cases, the last varying fastest
(fields of a later factor override an earlier one's).  Each point has a
stable ``point_id`` (a hash of its case fields), so that a stopped sweep
resumes where it was.

The TOML file (read with :mod:`tomllib`)::

    model = "vla-bush"                   # registry name or model .npz
    element_kind = "bush"                # optional
    analyses = ["allowable", "flutter_margin"]
    outputs = ["allowable_freeplay_deg", "flutter_margin"]   # optional: default every output of the analyses
    batch_size = 4                       # optional: points per task (default: automatic)

    [base]                               # any Case field
    freeplay_deg = 1.0
    duration_s = 3.0

    [envelope]                           # optional, envelope models
    altitude_step_ft = 2500.0
    mach_step = 0.1                      # or mach = [0.3, 0.5] / mach = "gaf" (the tabulated GAF Mach numbers)

    [grid]                               # optional
    surface = ["aileron", "elevator", "rudder"]

    [[cases]]                            # optional
    hinge_moment_limit_nm = 100.0
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Mapping

from .case import DISTURBANCES, Case
from .rules import MAX_SWEEP_POINTS, RULES, check, check_count

__all__ = ["SweepDefinition", "load", "points", "point_id", "ANALYSES", "OUTPUTS", "COMMON_OUTPUTS",
           "CASE_FIELDS", "OUTPUT_TYPES", "definition_hash", "analysis_outputs", "case_of",
           "speeds_definition", "SPEEDS_OUTPUTS"]

#: the case fields a point may set (every field of :class:`~freeplay_app.core.case.Case`)
CASE_FIELDS = tuple(f.name for f in fields(Case))

#: outputs every analysis gives: the resolved flight condition of the point
COMMON_OUTPUTS = ("element", "point_speed_m_s", "point_density_kg_m3", "gaf_mach")

#: the analyses a point may run, each with the outputs it gives
OUTPUTS = {
    # time-domain run of the case (solver.study.run_lco)
    "lco": ("lco_status", "hinge_amplitude_deg", "hinge_rms_deg", "frequency_hz", "period_multiplicity",
            "acceleration_rms_g", "seat_accel_rms_g", "lco_allowable_freeplay_deg",
            "allowable_freeplay_hinge_moment_deg", "diverged_at_s", "lco_warnings"),
    # describing-function LCO amplitude at the point (largest stable branch)
    "df": ("df_amplitude_deg", "df_frequency_hz", "df_stiffness_ratio", "df_branches"),
    # zero-stiffness flutter of the surface at the point (matched p-k for envelope models)
    "flutter_margin": ("flutters", "flutter_speed_m_s", "flutter_margin", "flutter_frequency_hz", "flutter_mode"),
    # allowable freeplay of the surface alone at the point (solver.limits.surface_limits, 0.12 g)
    "allowable": ("allowable_freeplay_deg", "allowable_status", "allowable_seat_accel_rms_g",
                  "allowable_frequency_hz", "allowable_hinge_amplitude_deg", "allowable_hinge_moment_nm"),
}
ANALYSES = tuple(OUTPUTS)

#: the Arrow type of each output ("float64", "int64", "bool", "string")
OUTPUT_TYPES = {**{k: "float64" for a in OUTPUTS.values() for k in a},
                "element": "string", "point_speed_m_s": "float64", "point_density_kg_m3": "float64",
                "gaf_mach": "float64", "lco_status": "string", "period_multiplicity": "int64",
                "lco_warnings": "string", "df_branches": "int64", "flutters": "bool", "flutter_mode": "string",
                "allowable_status": "string"}

_ENVELOPE_KEYS = ("altitude_step_ft", "mach_step", "mach")
_TOP_KEYS = ("model", "element_kind", "analyses", "outputs", "batch_size", "base", "grid", "cases", "envelope")
_CHOICES = {"disturbance": DISTURBANCES}


def analysis_outputs(analyses) -> tuple:
    """Every output of ``analyses`` (the common ones first)."""
    return COMMON_OUTPUTS + tuple(k for a in analyses for k in OUTPUTS[a])


def _field_kind(name: str) -> str:
    ann = str(next(f.type for f in fields(Case) if f.name == name))
    if name == "freeplay_deg":
        return "freeplay"
    if name == "disturbance_mode":
        return "mode"
    if "bool" in ann:
        return "bool"
    if "float" in ann:
        return "float"
    return "str"


def _check_value(name: str, value, where: str):
    """One case-field value, normalised (floats as float), or ValueError naming ``where``."""
    if name not in CASE_FIELDS:
        raise ValueError(f"{where}: unknown case field {name!r}; allowed: {list(CASE_FIELDS)}")
    kind = _field_kind(name)
    if value is None:
        return None
    if kind == "freeplay":
        if isinstance(value, Mapping):
            return {str(k): check("freeplay_deg", v, f"{where} ({k})") for k, v in value.items()}
        return check("freeplay_deg", value, where)
    if kind == "float":
        if isinstance(value, bool):
            raise ValueError(f"{where} must be a number, got {value!r}")
        rule = {"disturbance_amplitude": None}.get(name, name)
        if rule in RULES:
            return check(rule, value, where)
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{where} must be a number, got {value!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"{where} must be finite, got {value!r}")
        return v
    if kind == "bool":
        if not isinstance(value, bool):
            raise ValueError(f"{where} must be true or false, got {value!r}")
        return value
    if kind == "mode":
        if isinstance(value, bool) or not isinstance(value, (int, str)):
            raise ValueError(f"{where} must be a mode index or name, got {value!r}")
        return value
    if not isinstance(value, str):
        raise ValueError(f"{where} must be a string, got {value!r}")
    if name in _CHOICES and value not in _CHOICES[name]:
        raise ValueError(f"{where} must be one of {list(_CHOICES[name])}, got {value!r}")
    if name in ("formulation", "integrator"):
        from solver.timedomain import FORMULATIONS, INTEGRATORS
        allowed = FORMULATIONS if name == "formulation" else INTEGRATORS
        if value not in allowed:
            raise ValueError(f"{where} must be one of {list(allowed)}, got {value!r}")
    return value


@dataclass(frozen=True)
class SweepDefinition:
    """A sweep: model, points (base, envelope, grid, cases), analyses and outputs.

    Attributes
    ----------
    model : str
        Registry name (:data:`models.MODELS`) or model file (``.npz``).
    element_kind : str, optional
        Element kind of the model's family (``"bush"``, ``"actuator"``).
    analyses : tuple of str
        Subset of :data:`ANALYSES`: ``"lco"`` (time-domain LCO metrics), ``"df"`` (describing-function
        amplitude), ``"flutter_margin"`` (zero-stiffness flutter of the surface), ``"allowable"`` (allowable
        freeplay of the surface alone, 0.12 g).
    outputs : tuple of str
        Outputs kept per point (default: every output of the analyses, :func:`analysis_outputs`).
    base : dict
        Case fields of every point (interface units).
    grid : dict
        Case field → list of values; the full cartesian product.
    cases : tuple of dict
        Explicit case-field dicts (product with the grid).
    envelope : dict, optional
        ``{"altitude_step_ft": ft, "mach_step": M}`` or ``{"altitude_step_ft": ft, "mach": [M, ...] or "gaf"}``:
        the (Mach, altitude) grid inside the model's envelope (``"gaf"``: the tabulated GAF Mach numbers, the
        grid of ``freeplay limits``).
    batch_size : int, optional
        Points per task (default: automatic, a few per task).
    """

    model: str
    analyses: tuple = ("lco",)
    outputs: tuple = ()
    base: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    cases: tuple = ()
    envelope: dict | None = None
    element_kind: str | None = None
    batch_size: int | None = None

    def __post_init__(self):
        object.__setattr__(self, "analyses", tuple(self.analyses))
        object.__setattr__(self, "outputs", tuple(self.outputs))
        object.__setattr__(self, "cases", tuple(dict(c) for c in self.cases))
        object.__setattr__(self, "base", dict(self.base))
        object.__setattr__(self, "grid", {k: list(v) if isinstance(v, (list, tuple)) else v
                                          for k, v in dict(self.grid).items()})
        self.validate()

    # ------------------------------------------------------------ checks
    def validate(self) -> None:
        """One-line ValueError naming the field and the allowed values."""
        if not isinstance(self.model, str) or not self.model:
            raise ValueError(f"model must be a registry model name or a model .npz file, got {self.model!r}")
        if self.element_kind is not None and not isinstance(self.element_kind, str):
            raise ValueError(f"element_kind must be a string (bush, actuator), got {self.element_kind!r}")
        if not self.analyses:
            raise ValueError(f"analyses: name at least one of {list(ANALYSES)}")
        for a in self.analyses:
            if a not in OUTPUTS:
                raise ValueError(f"analyses: {a!r} is not an analysis; allowed: {list(ANALYSES)}")
        if len(set(self.analyses)) != len(self.analyses):
            raise ValueError(f"analyses: {list(self.analyses)} names an analysis twice")
        allowed = analysis_outputs(self.analyses)
        for o in self.outputs:
            if o not in allowed:
                raise ValueError(f"outputs: {o!r} is not an output of analyses {list(self.analyses)}; "
                                 f"allowed: {list(allowed)}")
        if self.batch_size is not None:
            if isinstance(self.batch_size, bool) or not isinstance(self.batch_size, int) or \
                    not 1 <= self.batch_size <= 1000:
                raise ValueError(f"batch_size must be a whole number 1-1000, got {self.batch_size!r}")
        for k in ("model", "element_kind"):
            for where, d in [("base", self.base), ("grid", self.grid)] + [(f"cases[{i}]", c)
                                                                        for i, c in enumerate(self.cases)]:
                if k in d:
                    raise ValueError(f"{where}.{k}: the model and element kind are set once, at the top of the "
                                     f"definition (model = ..., element_kind = ...)")
        for k, v in self.base.items():
            _check_value(k, v, f"base.{k}")
        for k, vs in self.grid.items():
            if not isinstance(vs, list) or not vs:
                raise ValueError(f"grid.{k} must be a non-empty list of values, got {vs!r}")
            for i, v in enumerate(vs):
                _check_value(k, v, f"grid.{k}[{i}]")
        for i, c in enumerate(self.cases):
            for k, v in c.items():
                _check_value(k, v, f"cases[{i}].{k}")
        if self.envelope is not None:
            if not isinstance(self.envelope, Mapping):
                raise ValueError(f"envelope must be a table with {list(_ENVELOPE_KEYS)}, got {self.envelope!r}")
            for k, v in self.envelope.items():
                if k not in _ENVELOPE_KEYS:
                    raise ValueError(f"envelope.{k}: unknown key; allowed: {list(_ENVELOPE_KEYS)}")
            check("altitude_step_ft", self.envelope.get("altitude_step_ft", 2500.0), "envelope.altitude_step_ft")
            ms = self.envelope.get("mach_step", 0.1)
            if isinstance(ms, bool) or not isinstance(ms, (int, float)) or not 0.01 <= ms <= 1.0:
                raise ValueError(f"envelope.mach_step must be a number 0.01-1, got {ms!r}")
            mach = self.envelope.get("mach")
            if mach is not None:
                if "mach_step" in self.envelope:
                    raise ValueError("envelope: give mach (the Mach numbers) or mach_step, not both")
                if mach != "gaf":
                    if isinstance(mach, str) or not isinstance(mach, (list, tuple)) or not mach:
                        raise ValueError(f"envelope.mach must be \"gaf\" (the tabulated GAF Mach numbers) or a list "
                                         f"of Mach numbers, got {mach!r}")
                    for i, x in enumerate(mach):
                        check("mach", x, f"envelope.mach[{i}]")
            for k in ("mach", "altitude_ft", "speed_m_s", "density_kg_m3"):
                if k in self.grid or any(k in c for c in self.cases):
                    raise ValueError(f"grid/cases {k}: the envelope sets the flight point (Mach, altitude); "
                                     f"drop [envelope] or {k}")
        n = 1
        for vs in self.grid.values():
            n *= len(vs)
        n *= max(1, len(self.cases))
        check_count(n, MAX_SWEEP_POINTS, "sweep points", "grid x cases")

    # ------------------------------------------------------------ conversions
    @property
    def kept_outputs(self) -> tuple:
        """The outputs kept per point (``outputs``, or every output of the analyses)."""
        return self.outputs or analysis_outputs(self.analyses)

    def to_dict(self) -> dict:
        """A JSON/TOML-ready dict (``from_dict(to_dict())`` gives the same definition)."""
        d = {"model": self.model, "analyses": list(self.analyses)}
        if self.element_kind is not None:
            d["element_kind"] = self.element_kind
        if self.outputs:
            d["outputs"] = list(self.outputs)
        if self.batch_size is not None:
            d["batch_size"] = self.batch_size
        if self.base:
            d["base"] = dict(self.base)
        if self.envelope is not None:
            d["envelope"] = dict(self.envelope)
        if self.grid:
            d["grid"] = {k: list(v) for k, v in self.grid.items()}
        if self.cases:
            d["cases"] = [dict(c) for c in self.cases]
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> "SweepDefinition":
        """The definition of a dict (a parsed TOML file); ValueError naming an unknown key."""
        if not isinstance(d, Mapping):
            raise ValueError(f"a sweep definition must be a table, got {type(d).__name__}")
        for k in d:
            if k not in _TOP_KEYS:
                raise ValueError(f"{k}: unknown key of a sweep definition; allowed: {list(_TOP_KEYS)}")
        if "model" not in d:
            raise ValueError("model is required (a registry model name or a model .npz file)")
        for k in ("base", "grid"):
            if k in d and not isinstance(d[k], Mapping):
                raise ValueError(f"{k} must be a table of case fields, got {d[k]!r}")
        for k in ("analyses", "outputs"):
            if k in d and (isinstance(d[k], str) or not isinstance(d[k], (list, tuple))):
                raise ValueError(f"{k} must be a list of names, got {d[k]!r}")
        cases = d.get("cases", ())
        if not isinstance(cases, (list, tuple)) or not all(isinstance(c, Mapping) for c in cases):
            raise ValueError(f"cases must be a list of tables of case fields, got {cases!r}")
        return cls(model=d["model"], element_kind=d.get("element_kind"), analyses=tuple(d.get("analyses", ("lco",))),
                   outputs=tuple(d.get("outputs", ())), base=dict(d.get("base", {})), grid=dict(d.get("grid", {})),
                   cases=tuple(cases), envelope=None if d.get("envelope") is None else dict(d["envelope"]),
                   batch_size=d.get("batch_size"))


def load(path) -> SweepDefinition:
    """Read a sweep definition TOML file (ValueError with the file and the field on bad input)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"sweep definition {str(p)!r}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ValueError(f"sweep definition {str(p)!r}: not a UTF-8 text file") from None
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"sweep definition {str(p)!r}: not valid TOML ({exc})") from None
    try:
        return SweepDefinition.from_dict(d)
    except ValueError as exc:
        raise ValueError(f"sweep definition {str(p)!r}: {exc}") from None


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def point_id(fields_: Mapping) -> str:
    """Stable id of a point: a hash of its case fields (normalised: floats as floats, keys sorted)."""
    norm = {k: v for k, v in fields_.items() if v is not None and k != "point_id"}
    return hashlib.sha1(_canonical(norm).encode()).hexdigest()[:16]


def definition_hash(defn: SweepDefinition) -> str:
    """Hash of what a results folder belongs to: the definition without its execution settings (batch size)."""
    d = defn.to_dict()
    d.pop("batch_size", None)
    return hashlib.sha1(_canonical(d).encode()).hexdigest()


def _envelope_points(defn: SweepDefinition) -> list[dict]:
    from . import case as _case
    from . import envelope as env
    from .jobs import envelope_map_points
    m = _case.load(defn.model, defn.element_kind)
    if not env.has_envelope(m):
        raise ValueError(f"envelope: {m.name} has no flight envelope (Mach/altitude); use grid speed_m_s")
    step = float(defn.envelope.get("altitude_step_ft", 2500.0))
    mach = defn.envelope.get("mach")
    if mach is not None:
        # the allowable-freeplay table's grid: these Mach numbers (or the tabulated GAF ones) x altitude steps
        from .jobs import envelope_grid_points
        fps = envelope_grid_points(m, step, None if mach == "gaf" else [float(x) for x in mach],
                                   flag="envelope.altitude_step_ft")
        return [{"mach": float(p.flight_mach), "altitude_ft": float(p.altitude_ft)} for p in fps]
    pts = envelope_map_points(m, float(defn.envelope.get("altitude_step_ft", 2500.0)),
                              float(defn.envelope.get("mach_step", 0.1)), flag="envelope.altitude_step_ft")
    return [{"mach": float(mach), "altitude_ft": float(h)} for mach, h in pts]


def points(defn: SweepDefinition) -> list[dict]:
    """The points of ``defn``: case-field dicts (with ``model``, ``element_kind`` and ``point_id``), in order.

    The product envelope × grid × cases, the last varying fastest; values normalised
    (:func:`_check_value`).  Bounded by :data:`~freeplay_app.core.rules.MAX_SWEEP_POINTS`.
    """
    env_pts = _envelope_points(defn) if defn.envelope is not None else [{}]
    grid_keys = list(defn.grid)
    combos = list(itertools.product(*[defn.grid[k] for k in grid_keys])) if grid_keys else [()]
    cases = list(defn.cases) or [{}]
    check_count(len(env_pts) * len(combos) * len(cases), MAX_SWEEP_POINTS, "sweep points",
                "envelope x grid x cases")
    base = {k: _check_value(k, v, f"base.{k}") for k, v in defn.base.items()}
    out, seen = [], {}
    for e in env_pts:
        for combo in combos:
            g = {k: _check_value(k, v, f"grid.{k}") for k, v in zip(grid_keys, combo)}
            for i, c in enumerate(cases):
                f = {"model": defn.model, "element_kind": defn.element_kind, **base, **e, **g,
                     **{k: _check_value(k, v, f"cases[{i}].{k}") for k, v in c.items()}}
                pid = point_id(f)
                if pid in seen:
                    raise ValueError(f"grid/cases: point {len(out)} repeats point {seen[pid]} "
                                     f"({ {k: v for k, v in f.items() if v is not None} }); every point once")
                seen[pid] = len(out)
                out.append({"point_id": pid, **f})
    return out


def case_of(point: Mapping) -> Case:
    """The :class:`~freeplay_app.core.case.Case` of a point dict."""
    return Case(**{k: v for k, v in point.items() if k in CASE_FIELDS and v is not None})


#: the outputs of a speeds sweep (``freeplay sweep --model ... --speeds ...``)
SPEEDS_OUTPUTS = ("lco_status", "period_multiplicity", "hinge_amplitude_deg", "hinge_rms_deg", "frequency_hz",
                  "acceleration_rms_g", "diverged_at_s")


def speeds_definition(case: Case, speeds) -> SweepDefinition:
    """The sweep definition of kind "speeds": time-domain runs of ``case`` over ``speeds`` [m/s]
    (the case's own fields, those not at their defaults, as the base)."""
    default = Case()
    base = {k: getattr(case, k) for k in CASE_FIELDS
            if k not in ("model", "element_kind", "speed_m_s") and getattr(case, k) != getattr(default, k)}
    return SweepDefinition(model=case.model, element_kind=case.element_kind, analyses=("lco",),
                           outputs=SPEEDS_OUTPUTS, base=base, grid={"speed_m_s": [float(s) for s in speeds]})
