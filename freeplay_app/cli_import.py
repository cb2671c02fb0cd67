"""``freeplay import``: build a model file from Nastran output, and ``--model path.npz``.

::

    freeplay import --op2 modes.op2 --op4 qhh.op4 --bdf deck.bdf [--f06 run.f06] [--study study.toml] --out m.npz
    freeplay import --op2 modes.op2 --bdf deck.bdf [--study study.toml] --out m.npz     # our DLM on CAERO cards
    freeplay flutter --model m.npz [--mach 0.2 --density 1.225 --speeds 30:450:15]

Route (a) reads Nastran's QHH (OP4) and orders it by the deck's MKAERO1
cards; route (b) (no ``--op4``) computes the GAFs with our doublet lattice
on the deck's CAERO1 boxes.  Without ``--study`` the model is linear
(flutter only) and its flight defaults (density, Mach, speed range) come
from the deck's first FLUTTER card; every FLUTTER card's flight conditions
are kept in the model (``meta["flight_conditions"]``, see
:mod:`models.nastran.flight`), printed a line per card, and ``freeplay
flutter --model m.npz`` without ``--density``/``--speeds`` follows them.  The model file is the project's
``.npz`` + JSON format (:func:`solver.model.save_model`, no pickle).

:func:`register` adds the subcommand to the ``freeplay`` parser.  Every
analysis command takes the written file as ``--model m.npz`` (the study
layer, :func:`freeplay_app.core.case.load`).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

__all__ = ["register", "cmd_import"]


def _existing(flag):
    def conv(text):
        p = Path(text)
        if not p.is_file():
            raise argparse.ArgumentTypeError(f"{flag}: no such file {text!r}")
        return p
    return conv


def _k_list(text):
    try:
        k = np.array([float(x) for x in text.split(",")])
    except ValueError:
        raise argparse.ArgumentTypeError(f"--k must be a comma list of reduced frequencies, got {text!r}")
    if k.size == 0 or not np.all(np.isfinite(k)) or np.any(k < 0) or np.any(np.diff(k) <= 0):
        raise argparse.ArgumentTypeError(f"--k must be finite, >= 0 and increasing, got {text!r}")
    return k


def cmd_import(args):
    from models.nastran.importer import import_nastran
    from solver.model import save_model
    from .core.case import check_output_path
    out = Path(args.out)
    if out.suffix.lower() != ".npz":
        raise ValueError(f"--out must end in .npz, got {args.out!r}")
    check_output_path(out, "--out")
    res = import_nastran(op2=args.op2, op4=args.op4, bdf=args.bdf, f06=args.f06, study=args.study,
                         name=args.name, k_list=args.k)
    from .core.jobs import model_rfa_check
    res.model.meta["rfa_check"] = model_rfa_check(res.model)      # the time-domain fits, gated, kept in the file
    save_model(res.model, out)
    doc = dict(res.report, out=str(out), rfa_check=res.model.meta["rfa_check"])

    def human(d):
        print(f"{d['name']}: {d['n_modes']} modes ({', '.join(f'{f:.3g}' for f in d['frequencies_hz'])} Hz), "
              f"{d['n_grids']} grids with mode shapes")
        g = d["gaf"]
        print(f"  aerodynamics ({d['aero_route']}): Mach {g['mach']}, {len(g['k'])} reduced frequencies "
              f"{g['k'][0]:g}..{g['k'][-1]:g}, reference chord {g['ref_chord_m']:g} m")
        if "aero" in d:
            a = d["aero"]
            print(f"  {a['n_boxes']} aerodynamic boxes on {len(a['caero'])} CAERO1 cards, splines {a['splines']}")
        for e in d["elements"]:
            print(f"  element {e['name']} ({e['kind']}): {e['stiffness_nm_per_rad']:.4g} N m/rad, "
                  f"freeplay ±{e['freeplay_deg']:.3f} deg" + ("" if e["concentrated"] else ", not concentrated"))
        if not d["elements"]:
            print("  no nonlinear elements: a linear model (flutter only)")
        if d["outputs"]:
            print(f"  outputs: {', '.join(d['outputs'])}")
        fl = {k: v for k, v in d["flight"].items() if k != "flight_points"}
        if fl:
            print("  flight defaults: " + ", ".join(f"{k} {v}" for k, v in fl.items())
                  + (" (study file [flight])" if d.get("study_flight_keys") else ""))
        for fc in d.get("flight_conditions", []):
            print(f"  from the deck: {fc['description']}")
        pts = d["flight"].get("flight_points", [])
        if pts:
            print(f"  study file flight_points: {len(pts)} ("
                  + ", ".join(f"{p['label']}: {p['speed_m_s']:g} m/s, {p['density_kg_m3']:g} kg/m^3"
                              + (f", Mach {p['mach']:g}" if "mach" in p else "") for p in pts) + ")")
        rc = d.get("rfa_check") or {}
        if rc.get("note"):
            print(f"  time-domain RFA: {rc['note']}")
        for b in rc.get("machs", []):
            print(f"  time-domain RFA at Mach {b['mach']:g}: {b['method']} fit, {b['aero_states']} aerodynamic "
                  f"states, fit error max {b['max_fit_error']:.1%}, gate vs p-k "
                  + ("passed" if b["passed"] else f"FAILED ({b['failed_check']}): time-domain runs refused "
                                                  f"there unless --accept-rfa"))
        for w in d["warnings"]:
            print(f"  warning: {w}")
        print(f"  written to {d['out']}")
    if args.json:
        import json
        from .core.jsonify import jsonable
        json.dump(jsonable(doc), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        human(doc)


def register(sub) -> None:
    """Add ``freeplay import`` to the subparsers ``sub``."""
    sp = sub.add_parser("import", help="build a model file from Nastran OP2 (+ OP4 QHH or BDF aero) and a study file")
    sp.add_argument("--op2", type=_existing("--op2"), required=True,
                    help="modes: OP2 of SOL 103/145 with real eigenvectors (LAMA, OUGV1)")
    sp.add_argument("--op4", type=_existing("--op4"), default=None, help="QHH written by OUTPUT4 (route a)")
    sp.add_argument("--bdf", type=_existing("--bdf"), default=None,
                    help="the deck: AERO/MKAERO1 for --op4; CAERO1/PAERO1/SPLINE1/2/4/SET1 for our DLM (route b)")
    sp.add_argument("--f06", type=_existing("--f06"), default=None,
                    help="eigenvalues/generalized masses when the OP2 has no LAMA (optional)")
    sp.add_argument("--study", type=_existing("--study"), default=None,
                    help="study file (TOML): elements, outputs, units, envelope (docs/nastran.md)")
    sp.add_argument("--k", type=_k_list, default=None,
                    help="reduced frequencies k = omega c/2V for route (b) (default: the deck's MKAERO cards)")
    sp.add_argument("--name", default=None, help="model name (default: the study file's name or the OP2 file name)")
    sp.add_argument("--out", required=True, help="model file to write (.npz)")
    sp.add_argument("--json", action="store_true", help="print the import report as JSON")
    sp.set_defaults(func=cmd_import)
