"""A sea state: which spectrum, which spreading, wind, fetch, Hs/Tp, depth; and its directional wavenumber density.

The density F(kx, ky) (m^4) is the surface variance per unit area of wavenumber space, so that
``integral F dkx dky = m0`` and Hs = 4 sqrt(m0). Frequency spectra are mapped to wavenumber with the finite-depth
dispersion relation: F(k, theta) = S(omega(k)) c_g(k) D(theta, omega) / k.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from water_sim.config.schema import check_settings, setting
from water_sim.registry import Registry
from water_sim.surfaces import spectra
from water_sim.surfaces.dispersion import angular_frequency, group_speed
from water_sim.surfaces.spreading import SPREADINGS, make_spreading, wrap_angle


class PiersonMoskowitz:
    """Fully developed sea (Pierson & Moskowitz 1964) from U10."""
    wavenumber_spectrum = None

    @staticmethod
    def peak_frequency(sea: "SeaState") -> float:
        return spectra.pierson_moskowitz_peak_frequency(sea.wind_speed)

    @staticmethod
    def frequency_spectrum(omega, sea: "SeaState"):
        return spectra.pierson_moskowitz(omega, sea.wind_speed)


class Jonswap:
    """Fetch-limited JONSWAP (Hasselmann et al. 1973) from U10 and fetch; gamma 3.3 unless given."""
    wavenumber_spectrum = None

    @staticmethod
    def peak_frequency(sea: "SeaState") -> float:
        return spectra.jonswap_fetch_parameters(sea.wind_speed, sea.fetch)[1]

    @staticmethod
    def frequency_spectrum(omega, sea: "SeaState"):
        return spectra.jonswap(omega, sea.wind_speed, sea.fetch,
                               spectra.JONSWAP_GAMMA if sea.gamma is None else sea.gamma)


class JonswapDNV:
    """JONSWAP by Hs and Tp (DNV-RP-C205, with its gamma rule unless gamma is given)."""
    wavenumber_spectrum = None

    @staticmethod
    def peak_frequency(sea: "SeaState") -> float:
        return 2.0 * math.pi / sea.tp

    @staticmethod
    def frequency_spectrum(omega, sea: "SeaState"):
        return spectra.jonswap_dnv(omega, sea.hs, sea.tp, sea.gamma)


class Phillips:
    """Tessendorf's Phillips spectrum: a wavenumber spectrum (no frequency form)."""
    frequency_spectrum = None

    @staticmethod
    def peak_frequency(sea: "SeaState") -> float:
        return float(angular_frequency(spectra.phillips_peak_wavenumber(sea.wind_speed), sea.depth))

    @staticmethod
    def wavenumber_spectrum(k, sea: "SeaState"):
        return spectra.phillips(k, sea.wind_speed, small_wave_cutoff=sea.small_wave_cutoff)


SPECTRA = Registry("spectrum")
"""name -> spectrum: ``peak_frequency(sea)`` and either ``frequency_spectrum(omega, sea)`` (mapped to wavenumber
with the dispersion relation, TMA-corrected at finite depth) or ``wavenumber_spectrum(k, sea)``. Adding one: its
class and one line."""
SPECTRA.register("phillips", Phillips)
SPECTRA.register("pierson_moskowitz", PiersonMoskowitz)
SPECTRA.register("jonswap", Jonswap)
SPECTRA.register("jonswap_dnv", JonswapDNV)


@dataclass(frozen=True)
class SeaState:
    """Inputs of the wave spectrum. ``wind_direction`` is the direction the wind blows *towards*, radians from +x
    (counter-clockwise, REP-103); ``depth`` = math.inf for deep water (finite depth also applies the TMA factor to
    the frequency spectra). ``gamma`` None means 3.3 (jonswap) or the DNV rule from Hs and Tp (jonswap_dnv)."""
    spectrum: str = setting("jonswap", "Wave spectrum", choices=SPECTRA)
    wind_speed: float = setting(10.0, "Wind speed U10 at 10 m", unit="m/s", low=0.1, high=60.0)
    wind_direction: float = setting(0.0, "Direction the wind blows towards (counter-clockwise from +x)", unit="rad",
                                    low=-2 * math.pi, high=2 * math.pi)
    fetch: float = setting(100_000.0, "Fetch of the fetch-limited JONSWAP spectrum", unit="m", low=100.0, high=1e7)
    hs: float = setting(2.0, "Significant wave height (jonswap_dnv)", unit="m", low=0.001, high=30.0)
    tp: float = setting(8.0, "Peak period (jonswap_dnv)", unit="s", low=0.5, high=30.0)
    gamma: float | None = setting(None, "JONSWAP peak enhancement; 0 = 3.3 (jonswap) or the DNV rule (jonswap_dnv)",
                                  low=1.0, high=10.0, off=0.0)
    spreading: str = setting("cos2s", "Directional spreading function", choices=SPREADINGS)
    spreading_s: float = setting(10.0, "Exponent s of the cos2s spreading", low=0.0, high=1000.0)
    depth: float = setting(math.inf, "Water depth for finite-depth dispersion and TMA; 0 = deep water", unit="m",
                           low=0.01, high=11_000.0, off=0.0)
    small_wave_cutoff: float = setting(0.0, "Tessendorf's small-wave cutoff l (phillips)", unit="m", low=0.0,
                                       high=1000.0)

    def __post_init__(self):
        check_settings(self)

    def with_changes(self, **changes) -> "SeaState":
        return replace(self, **changes)

    @property
    def model(self):
        """The registered spectrum."""
        return SPECTRA[self.spectrum]

    def peak_frequency(self) -> float:
        """omega_p (rad/s) of the spectrum."""
        return self.model.peak_frequency(self)

    def frequency_spectrum(self, omega):
        """S(omega) including the TMA factor at finite depth (not defined for wavenumber spectra)."""
        if self.model.frequency_spectrum is None:
            raise ValueError(f"{self.spectrum} is a wavenumber spectrum; use omnidirectional_wavenumber_spectrum")
        s = self.model.frequency_spectrum(omega, self)
        if math.isfinite(self.depth):
            s = s * spectra.tma_factor(omega, self.depth)
        return s

    def omnidirectional_wavenumber_spectrum(self, k):
        """S(k) (m^3) with integral S dk = m0."""
        k = np.abs(np.asarray(k, dtype=float))
        if self.model.wavenumber_spectrum is not None:
            return self.model.wavenumber_spectrum(k, self)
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

