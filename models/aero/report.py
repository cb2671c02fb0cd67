"""Figures and tables of ``docs/vla_aero.md``: ``python -m models.aero.report``.

Writes ``docs/img/aero_panels.png`` (the VLA box model, boxes coloured by
surface / control surface) and prints the markdown tables (layout rule
numbers, DLM vs Theodorsen error vs k, spline rigid-body errors).
Needs matplotlib (extra ``docs``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["panels_figure", "tables", "main"]

DOCS = Path(__file__).resolve().parents[2] / "docs"


def panels_figure(path=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    from .vla_panels import vla_aero_grid
    g = vla_aero_grid()
    colours = {"": "#c8d7ea", "aileron": "#e4572e", "flap": "#f3a712", "elevator": "#29335c", "rudder": "#669bbc"}
    fc = [colours[next((k for k in colours if k and str(c).startswith(k)), "")] for c in g.control]
    fc = ["#9fb8ad" if s == "bridge" and c == "" else f for s, c, f in zip(g.surface, g.control, fc)]
    fig = plt.figure(figsize=(9, 6))
    ax = fig.add_subplot(111, projection="3d")
    ax.add_collection3d(Poly3DCollection(g.corners, facecolors=fc, edgecolors="k", linewidths=0.2))
    ax.set_xlim(0, 7)
    ax.set_ylim(-4.5, 4.5)
    ax.set_zlim(-1.5, 2.5)
    ax.set_box_aspect((7, 9, 4))
    ax.view_init(elev=30, azim=-125)
    ax.set_xlabel("x aft [m]")
    ax.set_ylabel("y right [m]")
    ax.set_zlabel("z up [m]")
    ax.set_title(f"VLA doublet-lattice model: {g.n} boxes (bridge green; aileron red, flap orange, "
                 "elevator navy, rudder blue)", fontsize=9)
    path = Path(path) if path else DOCS / "img" / "aero_panels.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def tables() -> str:
    from .panels import check_layout
    from .spline_check import rigid_body_check
    from .strip_check import theodorsen_strip_check
    from .vla_panels import box_rule, vla_aero_grid
    out = []
    rule = box_rule()
    chk = check_layout(vla_aero_grid(), rule["dx_max_m"])
    out.append("| V_min (m/s) | f_max (Hz) | Δx_max = 0.08 V_min/f_max (m) | largest box chord (m) | "
               "largest aspect ratio | min boxes per chord | boxes |")
    out.append("|---|---|---|---|---|---|---|")
    out.append(f"| {rule['v_min_m_s']:.2f} | {rule['f_max_hz']:g} | {rule['dx_max_m']:.4f} | "
               f"{chk['max_box_chord_m']:.4f} | {chk['max_aspect_ratio']:.2f} | {chk['min_boxes_per_chord']} | "
               f"{chk['n_boxes']} |")
    out.append("")
    k = [0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0]
    r = theodorsen_strip_check(k)
    out.append("| k | error (max_ij / max abs Q) | h column | α column | β column |")
    out.append("|---|---|---|---|---|")
    for i, kk in enumerate(k):
        c = r["column_error"][i]
        out.append(f"| {kk:g} | {r['error'][i]:.4f} | {c[0]:.4f} | {c[1]:.4f} | {c[2]:.4f} |")
    out.append("")
    rb = rigid_body_check()
    out.append("| motion | max error (relative) |")
    out.append("|---|---|")
    for m, e in rb["errors"].items():
        out.append(f"| {m} | {e:.1e} |")
    return "\n".join(out)


def main():
    print(panels_figure())
    print(tables())


if __name__ == "__main__":
    main()
