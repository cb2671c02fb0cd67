"""MSC Nastran's BAH wing SOL 145 run as a :class:`solver.model.ModalModel`.

Data: ``../shared/data/nastran/bah_plane/`` (MSC Nastran 2008 r1, PK method,
subcase 1 at Mach 0, subcase 2 at Mach 0.2): the deck ``bah_plane_qhh.bdf``
(with its INCLUDEs), its F06 and ``bah_plane_qhh.op4`` (QHH written by an
OUTPUT4 in the AMP loop).

Units: the deck is in **SI** (m, kg, s, N: MAT1 E = 70e9 Pa, CONM2 masses
in kg, AERO RHOREF = 1.225 kg/m³, REFC = 4.0 m); the project's reference
note that calls it an inch/lbf deck does not match the cards, so no
conversion is applied (a factor would show up at once in the comparison of
frequencies and speeds).  Velocities are m/s.

Setup (Nastran's own numbers only):

* generalized mass and stiffness: the REAL EIGENVALUES table after
  residual-vector augmentation, first ``PARAM,LMODES`` (10) modes
  (generalized masses 1.0, GK = diag(ω²));
* no structural damping (the TABDMP1 is not selected by SDAMP);
* QHH: one 10×10 matrix per (M, k) in MKAERO1 order — card by card, Mach
  outer, k inner — re-sorted by Mach and k here;
* k = ω (REFC/2)/V, ρ = RHOREF × FLFACT density ratio, |V| (a negative FLFACT
  velocity only requests eigenvectors).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.model import GafTable, ModalModel

from .bdf import read_flutter_cards
from .f06 import FlutterPoint, read_flutter_summary, read_real_eigenvalues
from .op4 import read_op4

__all__ = ["BAH_DIR", "BahCase", "BahData", "bah_data_dir", "load_bah", "qhh_order"]

BAH_DIR = Path(__file__).resolve().parents[3] / "shared" / "data" / "nastran" / "bah_plane"


def bah_data_dir() -> Path:
    """The BAH data folder (env ``FREEPLAY_BAH_DIR`` overrides); raises FileNotFoundError if absent."""
    d = Path(os.environ.get("FREEPLAY_BAH_DIR", BAH_DIR))
    if not (d / "bah_plane_qhh.op4").is_file():
        raise FileNotFoundError(f"BAH Nastran data not found in {d} (set FREEPLAY_BAH_DIR)")
    return d


@dataclass
class BahCase:
    """One FLUTTER card: Mach, density [kg/m³] and the velocities [m/s] of its subcase."""

    subcase: int
    flutter_id: int
    mach: float
    density_kg_m3: float
    velocities_m_s: np.ndarray
    f06_points: list


@dataclass
class BahData:
    model: ModalModel
    cases: list
    ref_chord_m: float
    cards: dict


def qhh_order(mkaero1) -> list[tuple[float, float]]:
    """(Mach, k) of each QHH matrix in OUTPUT4 order: card by card, Mach outer, k inner."""
    order = []
    for machs, ks in mkaero1:
        for m in machs:
            for k in ks:
                order.append((float(m), float(k)))
    return order


def load_bah(directory: str | Path | None = None) -> BahData:
    """Read the BAH deck, F06 and QHH into a ModalModel and the flutter cases."""
    d = Path(directory) if directory is not None else bah_data_dir()
    cards = read_flutter_cards(d / "bah_plane_qhh.bdf")
    qhh = read_op4(d / "bah_plane_qhh.op4")["QHH"]
    order = qhh_order(cards["mkaero1"])
    if len(order) != len(qhh):
        raise ValueError(f"QHH has {len(qhh)} matrices, MKAERO1 cards give {len(order)} (M, k) pairs")
    machs = sorted({m for m, _ in order})
    ks = sorted({k for _, k in order})
    n = qhh[0].shape[0]
    q = np.full((len(machs), len(ks), n, n), np.nan, complex)
    for (m, k), mat in zip(order, qhh):
        q[machs.index(m), ks.index(k)] = mat
    if np.isnan(q).any():
        raise ValueError("QHH does not cover every (Mach, k) pair of the MKAERO1 cards")
    eig = read_real_eigenvalues(d / "bah_plane_qhh.f06")
    lmodes = int(cards["param"].get("LMODES", n))
    if lmodes != n:
        raise ValueError(f"PARAM LMODES = {lmodes} but QHH is {n}×{n}")
    gm = np.diag(eig["gen_mass"][:n])
    gk = np.diag(eig["gen_stiffness"][:n])
    refc = float(cards["aero"]["refc"])
    gaf = GafTable(mach=np.array(machs), k=np.array(ks), q=q, ref_chord_m=refc)
    model = ModalModel(name="bah-nastran", mode_names=[f"mode {i + 1} ({c:.4g} Hz)" for i, c in
                                                        enumerate(eig["cycles"][:n])],
                       gm=gm, gc=np.zeros((n, n)), gk_free=gk, elements=[], gaf=gaf,
                       description="MSC Nastran BAH wing: QHH (OP4), generalized mass/stiffness (F06)",
                       meta={"source": str(d), "units": "SI"})
    points = read_flutter_summary(d / "bah_plane_qhh.f06")
    cases = []
    rhoref = float(cards["aero"]["rhoref"])
    for sc, (fid, fl) in enumerate(sorted(cards["flutter"].items()), start=1):
        if fl["method"] != "PK":
            continue
        mach = float(cards["flfact"][fl["mach"]][0])
        ratio = float(cards["flfact"][fl["density"]][0])
        v = np.unique(np.abs(cards["flfact"][fl["velocity"]]))
        pts = [p for p in points if abs(p.mach - mach) < 1e-6 and abs(p.density_ratio - ratio) < 1e-9]
        cases.append(BahCase(subcase=sc, flutter_id=fid, mach=mach, density_kg_m3=rhoref * ratio,
                             velocities_m_s=v, f06_points=pts))
    return BahData(model=model, cases=cases, ref_chord_m=refc, cards=cards)
