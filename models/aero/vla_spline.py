"""Spline regions of the VLA box model: which beam carries which boxes.

======================  ==========================================  ============
boxes                   beam line (``VlaStructure.beam_lines`` name)  arms
======================  ==========================================  ============
wing_<side>, main       ``wing_<side>``                              ± x
flap_/aileron_<side>    ``flap_<side>`` / ``aileron_<side>``          ± x
bridge                  ``fuselage`` (nodes within the root chord)    ± x, ± s
htail_<side>, main      ``htail_<side>``                             ± x
elevator (both halves)  ``elevator``                                 ± x
vtail, main / rudder    ``vtail`` / ``rudder``                        ± x
======================  ==========================================  ============

Arm length (arms at ±½ and ±1 × arm): 0.8 × the main-surface chord ahead of the
control surface (so the arms reach both edges for a beam between 20 % and
80 % chord), 1.05 × the control-surface chord, 0.5 m for the bridge.
"""
from __future__ import annotations

import numpy as np

from .panels import AeroGrid
from .spline import spline_region

__all__ = ["vla_regions", "synthetic_beam_lines"]


def _region_normal(grid, mask):
    n = grid.normal[mask].mean(axis=0)
    return n / np.linalg.norm(n)


def vla_regions(grid: AeroGrid, beams: dict, bridge_arm_m: float = 0.5) -> list:
    """Spline regions; ``beams``: name → (node_index (n,), node_xyz (n, 3))."""
    regions = []
    surf = np.array([str(s) for s in grid.surface])
    ctrl = np.array([str(c) for c in grid.control])
    used = np.zeros(grid.n, bool)
    for c in sorted(set(ctrl) - {""}):
        m = ctrl == c
        idx, xyz = beams[c]
        arm = 1.05 * float(np.median(grid.chord[m])) * max(1, np.bincount(grid.strip[m]).max())
        regions.append(spline_region(c, m, xyz, idx, arm, _region_normal(grid, m)))
        used |= m
    for s in sorted(set(surf)):
        m = (surf == s) & ~used
        if not m.any():
            continue
        if s == "bridge":
            idx, xyz = beams["fuselage"]
            x = grid.offset_k[m, 0]
            sel = (xyz[:, 0] >= x.min() - 0.6) & (xyz[:, 0] <= x.max() + 0.6)
            if sel.sum() < 1:
                raise ValueError("no fuselage beam node near the bridge boxes")
            regions.append(spline_region(s, m, xyz[sel], idx[sel], bridge_arm_m, _region_normal(grid, m),
                                         lateral_arms=True))
        else:
            idx, xyz = beams[s]
            n_chord = np.bincount(grid.strip[m]).max()
            arm = 0.8 * float(np.median(grid.chord[m])) * n_chord
            regions.append(spline_region(s, m, xyz, idx, arm, _region_normal(grid, m)))
    return regions


def synthetic_beam_lines(params=None, n_nodes: int = 6) -> dict:
    """Beam lines made from the planforms (elastic-axis and hinge lines), for checks without the FE model.

    Returns name → (node_index, xyz) with node indices into one stacked array.
    """
    from models.vla.geometry import VlaParameters
    p = VlaParameters() if params is None else params
    lines = {}

    def add(name, pts):
        lines[name] = np.asarray(pts, float)

    def mirror(pts):
        return np.asarray(pts) * [1, -1, 1]

    for surf, pf in (("wing", p.wing_planform), ("htail", p.htail_planform), ("vtail", p.vtail_planform)):
        xi = p.surfaces[surf].xi_ea
        pts = [pf.point(e, xi) for e in np.linspace(0, 1, n_nodes)]
        if surf == "vtail":
            add("vtail", pts)
        else:
            add(f"{surf}_right", pts)
            add(f"{surf}_left", mirror(pts))
    for name, spec in p.controls.items():
        pf = p.planform(spec.parent)
        pts = [pf.point(e, spec.hinge_fraction) for e in np.linspace(spec.eta_start, spec.eta_end, n_nodes)]
        if spec.parent == "wing":
            add(f"{name}_right", pts)
            add(f"{name}_left", mirror(pts))
        elif name == "elevator":
            add(name, np.vstack([mirror(pts[::-1]), pts[1:]]) if spec.eta_start == 0 else np.vstack([mirror(pts), pts]))
        else:
            add(name, pts)
    add("fuselage", [(x, 0.0, 0.0) for x in p.fuselage_stations])
    out, start = {}, 0
    for k, v in lines.items():
        out[k] = (np.arange(start, start + len(v)), v)
        start += len(v)
    return out
