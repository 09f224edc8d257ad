"""A sea state: which spectrum, which spreading, wind, fetch, Hs/Tp, depth; and its directional wavenumber density.

The density F(kx, ky) (m^4) is the surface variance per unit area of wavenumber space, so that
``integral F dkx dky = m0`` and Hs = 4 sqrt(m0). Frequency spectra are mapped to wavenumber with the finite-depth
dispersion relation: F(k, theta) = S(omega(k)) c_g(k) D(theta, omega) / k.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from water_sim.surfaces import spectra
from water_sim.surfaces.dispersion import angular_frequency, group_speed
from water_sim.surfaces.spreading import SPREADING_NAMES, make_spreading, wrap_angle

SPECTRUM_NAMES = ("phillips", "pierson_moskowitz", "jonswap", "jonswap_dnv")


@dataclass(frozen=True)
class SeaState:
    """Inputs of the wave spectrum. ``wind_direction`` is the direction the wind blows *towards*, radians from +x
    (counter-clockwise, REP-103); ``depth`` = math.inf for deep water (finite depth also applies the TMA factor to
    the frequency spectra). ``gamma`` None means 3.3 (jonswap) or the DNV rule from Hs and Tp (jonswap_dnv)."""
    spectrum: str = "jonswap"
    wind_speed: float = 10.0       # U10 (m/s)
    wind_direction: float = 0.0    # rad
    fetch: float = 100_000.0       # m (jonswap)
    hs: float = 2.0                # m (jonswap_dnv)
    tp: float = 8.0                # s (jonswap_dnv)
    gamma: float | None = None
    spreading: str = "cos2s"
    spreading_s: float = 10.0      # exponent of the cos2s spreading
    depth: float = math.inf        # m
    small_wave_cutoff: float = 0.0  # m, Tessendorf's l (phillips)

    def __post_init__(self):
        if self.spectrum not in SPECTRUM_NAMES:
            raise ValueError(f"unknown spectrum {self.spectrum!r}; expected one of {', '.join(SPECTRUM_NAMES)}")
        if self.spreading not in SPREADING_NAMES:
            raise ValueError(f"unknown spreading {self.spreading!r}; expected one of {', '.join(SPREADING_NAMES)}")
        for name, low, high in (("wind_speed", 0.1, 60.0), ("fetch", 100.0, 1e7), ("hs", 1e-3, 30.0),
                                ("tp", 0.5, 30.0), ("spreading_s", 0.0, 1000.0), ("small_wave_cutoff", 0.0, 1e3)):
            value = float(getattr(self, name))
            if not (low <= value <= high):
                raise ValueError(f"{name} must be in [{low}, {high}], got {value}")
        if not math.isfinite(self.wind_direction):
            raise ValueError(f"wind_direction must be finite, got {self.wind_direction}")
        if not (self.depth > 0.0):
            raise ValueError(f"depth must be > 0 m (inf for deep water), got {self.depth}")
        if self.gamma is not None and not (1.0 <= self.gamma <= 10.0):
            raise ValueError(f"gamma must be in [1, 10], got {self.gamma}")

    def with_changes(self, **changes) -> "SeaState":
        return replace(self, **changes)

    def peak_frequency(self) -> float:
        """omega_p (rad/s) of the spectrum."""
        if self.spectrum == "pierson_moskowitz":
            return spectra.pierson_moskowitz_peak_frequency(self.wind_speed)
        if self.spectrum == "jonswap":
            return spectra.jonswap_fetch_parameters(self.wind_speed, self.fetch)[1]
        if self.spectrum == "jonswap_dnv":
            return 2.0 * math.pi / self.tp
        return float(angular_frequency(spectra.phillips_peak_wavenumber(self.wind_speed), self.depth))

    def frequency_spectrum(self, omega):
        """S(omega) including the TMA factor at finite depth (not defined for phillips)."""
        if self.spectrum == "pierson_moskowitz":
            s = spectra.pierson_moskowitz(omega, self.wind_speed)
        elif self.spectrum == "jonswap":
            s = spectra.jonswap(omega, self.wind_speed, self.fetch,
                                spectra.JONSWAP_GAMMA if self.gamma is None else self.gamma)
        elif self.spectrum == "jonswap_dnv":
            s = spectra.jonswap_dnv(omega, self.hs, self.tp, self.gamma)
        else:
            raise ValueError("phillips is a wavenumber spectrum; use omnidirectional_wavenumber_spectrum")
        if math.isfinite(self.depth):
            s = s * spectra.tma_factor(omega, self.depth)
        return s

    def omnidirectional_wavenumber_spectrum(self, k):
        """S(k) (m^3) with integral S dk = m0."""
        k = np.abs(np.asarray(k, dtype=float))
        if self.spectrum == "phillips":
            return spectra.phillips(k, self.wind_speed, small_wave_cutoff=self.small_wave_cutoff)
        safe_k = np.where(k > 0.0, k, 1.0)
        s = self.frequency_spectrum(angular_frequency(safe_k, self.depth)) * group_speed(safe_k, self.depth)
        return np.where(k > 0.0, s, 0.0)

    def directional_density(self, kx, ky):
        """F(kx, ky) (m^4): variance per dkx dky; zero at k = 0."""
        kx = np.asarray(kx, dtype=float)
        ky = np.asarray(ky, dtype=float)
        k = np.hypot(kx, ky)
        omega = angular_frequency(k, self.depth)
        spread = make_spreading(self.spreading, self.peak_frequency(), self.wind_speed, self.spreading_s)
        theta = np.arctan2(ky, kx)
        safe_k = np.where(k > 0.0, k, 1.0)
        density = self.omnidirectional_wavenumber_spectrum(k) * spread(wrap_angle(theta - self.wind_direction),
                                                                       omega) / safe_k
        return np.where(k > 0.0, density, 0.0)

    def significant_wave_height(self, k_max: float = 50.0, samples: int = 200_000) -> float:
        """Hs = 4 sqrt(m0) of the continuous spectrum (trapezoid in log k from 1e-4 to k_max rad/m)."""
        k = np.geomspace(1e-4, k_max, samples)
        m0 = np.trapezoid(self.omnidirectional_wavenumber_spectrum(k), k)
        return 4.0 * math.sqrt(m0)

