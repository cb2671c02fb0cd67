"""A small reader of formatted (ASCII) Nastran OUTPUT4 files.

Format (MSC Nastran DMAP Programmer's Guide, OUTPUT4; checked against
``../shared/data/nastran/bah_plane/bah_plane_qhh.op4`` and the notes in
``../shared/design/nastran_and_panelaero_notes.md``), for each matrix:

* header record ``NCOL NROW NFORM NTYPE`` (4 × I8), ``NAME`` (A8) and a
  Fortran format such as ``1P,5E16.9`` (values per line and field width);
  NTYPE 1/2 = real single/double, 3/4 = complex single/double;
* column records ``ICOL IROW NW`` (3 × I8) followed by NW words (a complex
  value is two words, real then imaginary) for rows IROW, IROW+1, …; a
  column may have several such strings and all-zero columns are omitted;
* a closing record with ICOL = NCOL + 1 (one dummy word).

Only the dense, non-sparse ASCII form is read (negative NROW — the sparse
"BIGMAT" form — raises ``ValueError``).  Numbers are read by fixed field
width because consecutive negative values touch ("-7.2E-04-2.5E-05").
pyNastran (``read_op4``) reads the same files but pins numpy < 2.

Values are returned as stored: no unit conversion is applied (QHH is
dimensionless in a consistent unit system).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

__all__ = ["read_op4"]

_FMT = re.compile(r"(\d+)\s*[EeDd](\d+)\.(\d+)")


def _parse_format(text: str) -> tuple[int, int]:
    m = _FMT.search(text)
    if not m:
        raise ValueError(f"OP4: cannot read the value format from {text!r}")
    return int(m.group(1)), int(m.group(2))


def _read_values(lines, pos, n_words, per_line, width):
    vals = []
    while len(vals) < n_words:
        line = lines[pos].rstrip("\n")
        pos += 1
        for i in range(per_line):
            field = line[i * width:(i + 1) * width]
            if not field.strip():
                break
            vals.append(float(field.replace("D", "E").replace("d", "e")))
            if len(vals) == n_words:
                break
    return np.array(vals), pos


def read_op4(path: str | Path) -> dict[str, list[np.ndarray]]:
    """Read every matrix of a formatted OP4 file.

    Returns
    -------
    dict
        name → list of 2-D arrays (nrow, ncol), in file order (an OUTPUT4
        inside a loop writes the same name many times); complex dtype for
        NTYPE 3/4, float otherwise.
    """
    lines = Path(path).read_text().splitlines()
    out: dict[str, list[np.ndarray]] = {}
    pos = 0
    while pos < len(lines):
        head = lines[pos]
        if not head.strip():
            pos += 1
            continue
        try:
            ncol, nrow, _nform, ntype = (int(head[i * 8:(i + 1) * 8]) for i in range(4))
        except ValueError as exc:
            raise ValueError(f"OP4 {path}: bad header at line {pos + 1}: {head!r}") from exc
        name = head[32:40].strip()
        per_line, width = _parse_format(head[40:])
        if nrow < 0:
            raise ValueError(f"OP4 {path}: matrix {name!r} is in sparse (BIGMAT) form, not supported")
        if ntype not in (1, 2, 3, 4):
            raise ValueError(f"OP4 {path}: matrix {name!r} has unknown type {ntype}")
        cplx = ntype in (3, 4)
        mat = np.zeros((nrow, ncol), complex if cplx else float)
        pos += 1
        while True:
            rec = lines[pos]
            icol, irow, nw = (int(rec[i * 8:(i + 1) * 8]) for i in range(3))
            vals, pos = _read_values(lines, pos + 1, nw, per_line, width)
            if icol > ncol:
                break
            if cplx:
                vals = vals[0::2] + 1j * vals[1::2]
            mat[irow - 1:irow - 1 + vals.size, icol - 1] = vals
        out.setdefault(name, []).append(mat)
    return out
