"""Regenerate the figures of docs/validation.md (needs the ``docs`` extra: matplotlib).

    pip install -e ".[docs]" && python docs/make_figures.py

Every figure is computed here from the solver; nothing is read off the references.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import models  # noqa: E402
from solver.study import describing_function_curve, flutter_analysis, run_lco  # noqa: E402
from solver.timedomain import Disturbance  # noqa: E402

OUT = Path(__file__).parent / "img"
GAP = np.deg2rad(4.24)
DIST = Disturbance("modal", 0.01, mode=0)
COLORS = {"decays": "tab:gray", "lco-periodic": "tab:blue", "lco-nonperiodic": "tab:red", "diverges": "black"}


def regime_map():
    m = models.build("airfoil-conner")
    uf = flutter_analysis(m, np.arange(1.0, 35.0, 0.25)).flutter.speed_m_s
    speeds = np.arange(3.0, 24.01, 0.25)
    rows = [run_lco(m, v, disturbance=DIST, duration_s=30.0) for v in speeds]
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for v, st in zip(speeds, rows):
        r = st.result
        w = r.t >= st.metrics.window_start_s
        b = np.sqrt(np.mean(r.output("flap")[w] ** 2)) / GAP
        c = COLORS[st.metrics.status]
        ax[0].plot(v / uf, b, "o", color=c, ms=4)
        if st.metrics.is_lco:
            ax[1].plot(v / uf, st.metrics.frequency_hz, "o", color=c, ms=4)
    for lab, c in COLORS.items():
        ax[0].plot([], [], "o", color=c, label=lab)
    for x, txt in ((0.18, "Conner: LCO from 0.18"), (0.50, "jump 0.50")):
        for a in ax:
            a.axvline(x, color="k", lw=0.6, ls=":")
        ax[0].text(x, 0.05, txt, rotation=90, fontsize=7, va="bottom")
    ax[0].axvspan(0.33, 0.44, color="tab:red", alpha=0.08, label="Conner: non-periodic band")
    ax[0].set_ylabel("flap RMS / full gap")
    ax[0].legend(fontsize=7, loc="upper left")
    ax[1].set_ylabel("dominant frequency [Hz]")
    ax[1].set_xlabel(f"U / U_F  (U_F = {uf:.2f} m/s, p-k)")
    fig.suptitle("Regime map, Conner parameters, ±2.12° flap freeplay, 1 cm plunge disturbance, 30 s runs")
    fig.tight_layout()
    fig.savefig(OUT / "regime_map.png", dpi=110)
    plt.close(fig)


def time_histories():
    fig, ax = plt.subplots(3, 3, figsize=(10, 7))
    m = models.build("airfoil-conner")
    for i, v in enumerate((6.453, 10.3, 17.447)):
        st = run_lco(m, v, disturbance=DIST, duration_s=30.0)
        r = st.result
        w = r.t >= r.t[-1] - 1.0
        for j, (name, scale, unit) in enumerate((("flap", np.rad2deg(1), "deg"), ("pitch", np.rad2deg(1), "deg"),
                                                 ("plunge", 1e3, "mm"))):
            ax[i, j].plot(r.t[w], r.output(name)[w] * scale, lw=1)
            ax[i, j].set_title(f"{v} m/s: {name} [{unit}]  ({st.metrics.status})", fontsize=8)
            ax[i, j].tick_params(labelsize=7)
    for a in ax[-1]:
        a.set_xlabel("t [s]")
    fig.suptitle("Last second of 30 s runs (thesis Figs 3.7-3.15 style), Conner parameters")
    fig.tight_layout()
    fig.savefig(OUT / "lco_time_histories.png", dpi=110)
    plt.close(fig)


def flutter_plots():
    m = models.build("airfoil-conner")
    fig, ax = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    for col, fac in enumerate((1.0, 0.0)):
        pk = flutter_analysis(m, np.arange(1.0, 35.0, 0.25), hinge_stiffness_factor=fac).pk
        for j, lab in enumerate(pk.mode_labels):
            ax[0, col].plot(pk.speeds_m_s, pk.damping_g[j], label=lab)
            ax[1, col].plot(pk.speeds_m_s, pk.frequency_hz[j])
        ax[0, col].axhline(0, color="k", lw=0.6)
        ax[0, col].set_ylim(-0.6, 0.3)
        ax[0, col].set_title(f"hinge stiffness x{fac:g}" + (f": flutter {pk.flutter.speed_m_s:.2f} m/s"
                                                           if pk.flutter else ""), fontsize=9)
        ax[1, col].set_xlabel("V [m/s]")
    ax[0, 0].set_ylabel("g")
    ax[1, 0].set_ylabel("f [Hz]")
    ax[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "flutter_vg_vf.png", dpi=110)
    plt.close(fig)


def df_vs_time_domain():
    m = models.build("airfoil")
    speeds = np.arange(3.0, 24.01, 0.25)
    df = describing_function_curve(m, speeds)
    fig, ax = plt.subplots(figsize=(7, 4))
    for stable, style in ((True, "-"), (False, "--")):
        pts = [p for p in df.points if p.stable == stable]
        ax.plot([p.speed_m_s for p in pts], [np.rad2deg(p.amplitude_rad) for p in pts], "." if not stable else ".",
                ms=3, color="tab:orange" if stable else "tab:gray",
                label="describing function, " + ("stable" if stable else "unstable") + " LCO")
    for v in np.arange(4.0, 23.5, 1.0):
        st = run_lco(m, v, disturbance=DIST, duration_s=20.0)
        if st.metrics.is_lco:
            ax.plot(v, np.rad2deg(st.metrics.amplitude_rad), "o", color=COLORS[st.metrics.status], ms=5)
    ax.plot([], [], "o", color="tab:blue", label="time domain (max |δ| in converged window)")
    ax.set_xlabel("V [m/s]")
    ax.set_ylabel("flap LCO amplitude [deg]")
    ax.set_title("Describing function vs time domain, thesis matrices, ±2.12°", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "df_vs_time_domain.png", dpi=110)
    plt.close(fig)


def initial_condition():
    m = models.build("airfoil")
    fig, ax = plt.subplots(figsize=(7, 3))
    for a in (0.001, 0.002, 0.01):
        st = run_lco(m, 6.453, disturbance=Disturbance("modal", a), duration_s=10.0)
        ax.plot(st.result.t, np.rad2deg(st.result.hinge[0]), lw=0.8, label=f"plunge {a * 1e3:g} mm: {st.metrics.status}")
    ax.axhspan(-2.12, 2.12, color="k", alpha=0.07)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("flap [deg]")
    ax.set_title("6.453 m/s: the LCO needs a finite disturbance (thesis matrices)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "initial_condition_6453.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    OUT.mkdir(exist_ok=True)
    for fn in (regime_map, time_histories, flutter_plots, df_vs_time_domain, initial_condition):
        fn()
        print("wrote", fn.__name__)
