"""Actuator areas the thesis's way (section 4.1.2): the smallest rod area with a flutter-free envelope.

On the actuator variant the rod is the nonlinear element, and its generalized
stiffness is linear in the rod area (K_act = (EA/L) r², thesis 4.5), so an
area A is the stiffness ratio A/A_0 on that element in the fictitious-mass
basis built with the default areas A_0 (the fictitious masses sit at both rod
ends, so the basis represents any rod stiffness: methodology §6).  For each
surface (both ailerons together), in the order :data:`ORDER` and with the
surfaces already sized at their chosen areas (the others at default), the
ratio is scanned over :data:`AREA_RATIOS` from the largest down to the first
ratio that flutters; the chosen area is the smallest scanned one from which
every larger one is flutter-free (no in-band onset below the matched speed,
margin > 0) at every matched point checked (default: the envelope
polygon's corners, where the speed or the density is extreme).  The rudder
comes first because the nominal aircraft's flutter mechanism is the fin/rudder
one (``docs/vla_aero.md``).  The
control-loop stiffness follows from the series springs of methodology §4
with the structure's back-up stiffnesses.
"""
from __future__ import annotations

from solver.atmosphere import ft_to_m

from .flutter_map import matched_flutter
from .vla_model import SURFACE_ELEMENTS

__all__ = ["AREA_RATIOS", "ORDER", "envelope_min_margin", "size_actuators"]

#: scanned area ratios A/A_0
AREA_RATIOS = (0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)
#: sizing order
ORDER = ("rudder", "elevator", "aileron")


def envelope_min_margin(model, factors: dict, points, stop_at_flutter: bool = False) -> tuple[float | None, tuple]:
    """Smallest margin V_f/V − 1 over ``points`` (None: no flutter up to 2 V anywhere) and its point.

    ``stop_at_flutter``: return at the first point with margin ≤ 0 (its margin, not the minimum).
    """
    worst, at = None, None
    for m, h in points:
        r = matched_flutter(model, m, float(ft_to_m(h)), factors)
        mg = r.margin
        if mg is not None and (worst is None or mg < worst):
            worst, at = mg, (m, h)
        if stop_at_flutter and worst is not None and worst <= 0:
            break
    return worst, at


def size_actuators(model, structure, points=None, ratios=AREA_RATIOS) -> dict:
    """Per surface: scanned margins, chosen area [m²] and control-loop stiffness [N·m/rad].

    Parameters
    ----------
    model : ModalModel
        ``vla-actuator`` (elements are rods).
    structure : models.vla.VlaStructure
        The same structure (default areas and back-up stiffnesses).
    points : list of (mach, altitude_ft), optional
        Default: the corners of :data:`models.aero.envelope.ENVELOPE`.
    """
    if model.meta.get("variant") != "actuator":
        raise ValueError(f"model must be the actuator variant (vla-actuator), got {model.name!r}")
    from .envelope import ENVELOPE
    pts = [tuple(p) for p in ENVELOPE[:-1].tolist()] if points is None else points
    out = {}
    fixed: dict = {}
    for surf in ORDER:
        names = SURFACE_ELEMENTS[surf]
        a0 = float(structure.areas[surf])
        scan = []
        for r in sorted(ratios, reverse=True):          # from the stiffest down to the first failure
            mg, at = envelope_min_margin(model, {**fixed, **{e: float(r) for e in names}}, pts, stop_at_flutter=True)
            scan.append({"area_ratio": float(r), "area_mm2": a0 * r * 1e6, "min_margin": mg, "at": at,
                         "flutter_free": mg is None or mg > 0})
            if not scan[-1]["flutter_free"]:
                break
        scan.reverse()
        free = [x for x in scan if x["flutter_free"]]
        chosen = free[0] if free else None
        loop = structure.control_loop[names[0]]
        res = {"default_area_mm2": a0 * 1e6, "scan": scan, "chosen": chosen, "with": dict(fixed)}
        fixed.update({e: (chosen or scan[-1])["area_ratio"] for e in names})
        if chosen is not None:
            k_act = loop["actuator"] * chosen["area_ratio"]
            res["control_loop_nm_per_rad"] = {
                "actuator": k_act, "backup_main": loop["backup_main"], "backup_cs": loop["backup_cs"],
                "total": 1.0 / (1.0 / k_act + 1.0 / loop["backup_main"] + 1.0 / loop["backup_cs"])}
        out[surf] = res
    return out
