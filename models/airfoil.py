"""The 3-DOF typical section with flap freeplay (Conner, Tang, Dowell & Virgin 1997).

Coordinates ξ = [h, α, β]: plunge h positive down [m], pitch α nose up [rad],
flap β trailing edge down relative to the airfoil [rad] (Theodorsen's).  The
flap hinge spring Kβ is the nonlinear element (a bush with δ = β).

Two parameter sets:

``"thesis"``
    The matrices of thesis eqs 3.53-3.61 (the ZAERO example deck's): mass
    matrix with m_hh = 3.293 kg and the thesis's full damping matrix.
``"conner"``
    Conner et al. Table A.1: m_hh = 3.393 kg/m, the same inertias, and a modal
    damping matrix built from ζ_h = 0.0113, ζ_α = 0.01626, ζ_β = 0.0115 on the
    coupled in-vacuo modes of the nominal structure (ordered h, α, β by
    frequency), kept fixed for every hinge stiffness.

Both: b = 0.127 m, a = −0.5, c = 0.5, Kh = 2818.8 N/m, Kα = 37.3 N·m/rad,
Kβ = 3.9 N·m/rad, ρ = 1.225 kg/m³, freeplay ±2.12°.  Everything is per unit
span (the model's "generalized mass" is kg per metre of span, which is what
the references tabulate).
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import eigh

from solver.model import GafTable, ModalModel, NonlinearElement, OutputRow

from .theodorsen import theodorsen_gaf

__all__ = ["ZAERO_K", "AIRFOIL_PARAMETERS", "build_airfoil", "conner_damping"]

#: Reduced frequencies of the ZAERO example deck for this benchmark.
ZAERO_K = np.array([0.0, 0.02, 0.05] + [round(0.1 * i, 10) for i in range(1, 14)] + [1.5, 2.0, 2.5, 3.0])

SEMICHORD_M = 0.127
ELASTIC_AXIS_A = -0.5
HINGE_C = 0.5
K_H = 2818.8
K_ALPHA = 37.3
K_BETA = 3.9
DENSITY = 1.225
S_ALPHA = 0.08587
S_BETA = 0.00395
I_ALPHA = 0.01347
I_BETA = 0.0003264
ZETA = {"h": 0.0113, "alpha": 0.01626, "beta": 0.0115}

THESIS_MASS = np.array([[3.293, 0.0859, 0.0039], [0.0859, 0.0135, 0.0008], [0.0039, 0.0008, 0.000326]])
THESIS_DAMPING = np.array([[3.29618, 0.03517, -0.000356], [0.03517, 0.03042, 0.00202], [-0.000356, 0.00202, 0.0007757]])

AIRFOIL_PARAMETERS = ("thesis", "conner")


def conner_mass(m_hh: float = 3.393) -> np.ndarray:
    """Mass matrix from Conner Table A.1 [kg/m, kg·m/m, kg·m²/m]."""
    b, a, c = SEMICHORD_M, ELASTIC_AXIS_A, HINGE_C
    m_ab = I_BETA + b * (c - a) * S_BETA
    return np.array([[m_hh, S_ALPHA, S_BETA], [S_ALPHA, I_ALPHA, m_ab], [S_BETA, m_ab, I_BETA]])


def conner_damping(mass: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """Modal damping matrix C = M Φ diag(2ζω) Φᵀ M (mass-normalised Φ).

    The damping ratios are assigned to the coupled modes in frequency order
    (plunge, pitch, flap), as in Conner et al.
    """
    w2, phi = eigh(stiffness, mass)
    omega = np.sqrt(w2)
    zeta = np.array([ZETA["h"], ZETA["alpha"], ZETA["beta"]])
    return mass @ phi @ np.diag(2.0 * zeta * omega) @ phi.T @ mass


def build_airfoil(parameters: str = "thesis", freeplay_deg: float = 2.12, k: np.ndarray | None = None,
                  m_hh: float | None = None) -> ModalModel:
    """Build the 3-DOF airfoil :class:`ModalModel`.

    Parameters
    ----------
    parameters : {"thesis", "conner"}
    freeplay_deg : float
        Flap freeplay δ0 [deg] (half gap), ≥ 0.
    k : array, optional
        Reduced frequencies of the GAF table (default :data:`ZAERO_K`).
    m_hh : float, optional
        Override the plunge mass [kg/m] (e.g. 3.393 with the thesis matrices).
    """
    if parameters not in AIRFOIL_PARAMETERS:
        raise ValueError(f"parameters must be one of {AIRFOIL_PARAMETERS}, got {parameters!r}")
    if freeplay_deg is None or not np.isfinite(freeplay_deg) or freeplay_deg < 0:
        raise ValueError(f"freeplay_deg must be finite and >= 0 deg, got {freeplay_deg}")
    k = ZAERO_K if k is None else np.asarray(k, dtype=float)
    stiff_nominal = np.diag([K_H, K_ALPHA, K_BETA])
    if parameters == "thesis":
        gm = THESIS_MASS.copy()
        if m_hh is not None:
            gm[0, 0] = m_hh
        gc = THESIS_DAMPING.copy()
    else:
        gm = conner_mass(3.393 if m_hh is None else m_hh)
        gc = conner_damping(gm, stiff_nominal)
    e3 = np.array([0.0, 0.0, 1.0])
    flap = NonlinearElement(
        name="flap", kind="bush", stiffness=K_BETA, freeplay_rad=np.deg2rad(freeplay_deg),
        gk=K_BETA * np.outer(e3, e3), hinge_row=e3,
    )
    q = theodorsen_gaf(k, SEMICHORD_M, ELASTIC_AXIS_A, HINGE_C)
    gaf = GafTable(mach=np.array([0.0]), k=k, q=q[None], ref_chord_m=2 * SEMICHORD_M)
    outputs = [
        OutputRow("plunge", np.array([1.0, 0, 0]), 0, "m", "plunge h (down +)"),
        OutputRow("pitch", np.array([0, 1.0, 0]), 0, "rad", "pitch α (nose up +)"),
        OutputRow("flap", e3, 0, "rad", "flap β (TE down +)"),
        OutputRow("plunge_acceleration", np.array([1.0, 0, 0]), 2, "m/s^2", "plunge acceleration (down +)"),
    ]
    return ModalModel(
        name=f"airfoil-{parameters}",
        mode_names=["plunge", "pitch", "flap"],
        gm=gm, gc=gc, gk_free=np.diag([K_H, K_ALPHA, 0.0]),
        elements=[flap], gaf=gaf, outputs=outputs,
        description=("3-DOF typical section with flap freeplay (Conner et al. 1997), "
                     f"{parameters} parameter set, incompressible Theodorsen GAFs"),
        meta={
            "kind": "airfoil", "parameters": parameters, "density_kg_m3": DENSITY,
            "semichord_m": SEMICHORD_M, "elastic_axis_a": ELASTIC_AXIS_A, "hinge_c": HINGE_C,
            "speed_range_m_s": [0.0, 30.0], "default_speed_m_s": 17.447,
            "acceleration_output": "plunge_acceleration",
            "source": "Conner, Tang, Dowell & Virgin, J. Fluids Struct. 11 (1997) 89-109; thesis eqs 3.53-3.61",
        },
    )
