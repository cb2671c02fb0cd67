"""A minimal bulk-data reader for the flutter cards of a SOL 145 deck.

Reads only ``AERO``, ``MKAERO1``, ``FLFACT``, ``FLUTTER`` and ``PARAM`` (and
follows ``INCLUDE``), enough to set up a p-k check on Nastran's own QHH.
Free-field (comma) and small-field (8-character, tabs expanded to 8
columns) cards with ``+``/``*``/blank continuations are handled; large-field
cards are not.  ``FLFACT  F1 THRU FNF NF`` is expanded (NF values from F1
to FNF, linear).  Values are returned in the deck's units.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

__all__ = ["read_flutter_cards", "FLUTTER_CARDS"]

FLUTTER_CARDS = ("AERO", "MKAERO1", "FLFACT", "FLUTTER", "PARAM")


def _fields(line: str) -> list[str]:
    line = line.split("$", 1)[0].rstrip()
    if "," in line:
        return [f.strip() for f in line.split(",")]
    line = line.expandtabs(8)
    return [line[i:i + 8].strip() for i in range(0, max(len(line), 8), 8)][:10]


def _cards(path: Path):
    """Yield (name, fields) of every bulk card, continuations joined (fields 2-9 of each line)."""
    text = path.read_text(errors="replace").splitlines()
    in_bulk = not any(ln.upper().startswith("BEGIN BULK") for ln in text)
    current = None
    for raw in text:
        if raw.upper().startswith("BEGIN BULK"):
            in_bulk = True
            continue
        if not in_bulk or not raw.strip() or raw.lstrip().startswith("$"):
            continue
        if raw.upper().startswith("INCLUDE"):
            inc = re.search(r"'([^']+)'", raw).group(1)
            if current:
                yield current
                current = None
            yield from _cards(path.parent / inc)
            continue
        f = _fields(raw)
        head = f[0]
        if head.startswith("+") or head.startswith("*") or head == "":
            if current is not None:
                body = f[1:9] if "," not in raw else f[1:]
                current[1].extend(body)
            continue
        if current:
            yield current
        body = f[1:9] if "," not in raw else f[1:]
        # free-field: a trailing continuation marker is the last field
        if "," in raw and body and body[-1].startswith("+"):
            body = body[:-1]
        current = (head.upper(), body)
    if current:
        yield current


def _num(s: str):
    s = s.strip()
    if not s:
        return None
    s = re.sub(r"(?<=[0-9.])([+-])(\d+)$", r"E\1\2", s)      # Nastran's 1.-3 → 1.E-3
    return float(s)


def read_flutter_cards(path: str | Path) -> dict:
    """The flutter cards of a deck.

    Returns
    -------
    dict
        ``aero``: {acsid, velocity, refc, rhoref, symxz, symxy};
        ``mkaero1``: list of (machs, ks) per card, in deck order;
        ``flfact``: id → ndarray; ``flutter``: id → {method, density, mach,
        velocity (FLFACT ids), imeth, nvalue, eps}; ``param``: name → str.
    """
    out = {"aero": None, "mkaero1": [], "flfact": {}, "flutter": {}, "param": {}}
    for name, f in _cards(Path(path)):
        f = [x for x in f]
        if name == "AERO":
            vals = [_num(x) if x else None for x in f[:6]] + [None] * 6
            out["aero"] = dict(zip(("acsid", "velocity", "refc", "rhoref", "symxz", "symxy"), vals[:6]))
        elif name == "MKAERO1":
            m = [_num(x) for x in f[:8] if x.strip()]
            k = [_num(x) for x in f[8:16] if x.strip()]
            out["mkaero1"].append((np.array(m), np.array(k)))
        elif name == "FLFACT":
            sid = int(_num(f[0]))
            vals = [x for x in f[1:] if x.strip()]
            if len(vals) >= 3 and vals[1].upper() == "THRU":
                f1, fnf, nf = _num(vals[0]), _num(vals[2]), int(_num(vals[3]))
                arr = np.linspace(f1, fnf, nf)
            else:
                arr = np.array([_num(x) for x in vals])
            out["flfact"][sid] = arr
        elif name == "FLUTTER":
            sid = int(_num(f[0]))
            g = f + [""] * 9
            out["flutter"][sid] = {"method": g[1].upper(), "density": int(_num(g[2])), "mach": int(_num(g[3])),
                                   "velocity": int(_num(g[4])), "imeth": g[5] or "L",
                                   "nvalue": _num(g[6]), "eps": _num(g[7]) or 1e-3}
        elif name == "PARAM":
            out["param"][f[0].upper()] = f[1] if len(f) > 1 else ""
    return out
