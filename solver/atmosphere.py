"""Standard atmosphere for matched-point flutter analysis (thin wrapper of ``ambiance``).

``ambiance`` (PyPI, Apache-2.0) implements the ICAO Standard Atmosphere 1993
(identical to the U.S. Standard Atmosphere 1976 up to 32 km) for
**geometric** altitudes from −5.004 km to 81.020 km.  This module only
converts units, checks the range and forms the matched point:

    V = M · a(h),   ρ = ρ(h).

Altitudes are metres inside; feet (1 ft = 0.3048 m exactly) only at the
edges (:func:`ft_to_m`, :func:`matched_point_ft`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FT", "ALTITUDE_RANGE_M", "AtmosphereState", "atmosphere", "ft_to_m", "m_to_ft", "matched_point",
           "matched_point_ft"]

#: one foot [m], exact
FT = 0.3048
#: validity range of the model (ambiance / ICAO 1993), geometric altitude [m]
ALTITUDE_RANGE_M = (-5004.0, 81020.0)


@dataclass(frozen=True)
class AtmosphereState:
    """Standard-atmosphere state at one or more geometric altitudes (SI)."""

    altitude_m: np.ndarray
    density_kg_m3: np.ndarray
    speed_of_sound_m_s: np.ndarray
    temperature_k: np.ndarray
    pressure_pa: np.ndarray


def ft_to_m(feet):
    return np.asarray(feet, float) * FT


def m_to_ft(metres):
    return np.asarray(metres, float) / FT


def _check_altitude(h, name="altitude_m", scale=1.0, unit="m"):
    h = np.asarray(h, float)
    lo, hi = ALTITUDE_RANGE_M
    if not np.all(np.isfinite(h)) or np.any(h < lo) or np.any(h > hi):
        raise ValueError(f"{name} must be within the standard atmosphere's range "
                         f"[{lo / scale:.6g}, {hi / scale:.6g}] {unit}, got {np.asarray(h) / scale}")
    return h


def atmosphere(altitude_m) -> AtmosphereState:
    """ISA state at geometric altitude(s) [m]; ValueError outside :data:`ALTITUDE_RANGE_M`."""
    from ambiance import Atmosphere
    h = _check_altitude(altitude_m)
    a = Atmosphere(np.atleast_1d(h))
    shape = np.shape(h)
    f = lambda x: np.asarray(x, float).reshape(shape)
    return AtmosphereState(f(np.atleast_1d(h)), f(a.density), f(a.speed_of_sound), f(a.temperature), f(a.pressure))


def matched_point(mach: float, altitude_m: float) -> tuple[float, float]:
    """(true airspeed [m/s], density [kg/m³]) of Mach ``mach`` at ``altitude_m``."""
    if not (np.isfinite(mach) and mach > 0):
        raise ValueError(f"mach must be > 0, got {mach}")
    st = atmosphere(float(altitude_m))
    return float(mach * st.speed_of_sound_m_s), float(st.density_kg_m3)


def matched_point_ft(mach: float, altitude_ft: float) -> tuple[float, float]:
    """:func:`matched_point` with the altitude in feet."""
    _check_altitude(ft_to_m(altitude_ft), "altitude_ft", FT, "ft")
    return matched_point(mach, float(ft_to_m(altitude_ft)))
