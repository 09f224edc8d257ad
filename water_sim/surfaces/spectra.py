"""Ocean wave spectra: one-sided frequency spectra S(omega) (m^2 s / rad) and the Phillips wavenumber spectrum.

Each function is a small unit with its published constants; ``m0 = integral S domega`` is the surface variance and
Hs = 4 sqrt(m0). Sources and check values: docs/references.md, section Spectra.
"""
from __future__ import annotations

import math

import numpy as np

from water_sim.constants import GRAVITY, PM_WIND_HEIGHT_FACTOR
from water_sim.surfaces.dispersion import check_depth, wavenumber

PM_ALPHA = 8.1e-3   # Phillips constant (Pierson & Moskowitz 1964)
PM_BETA = 0.74
JONSWAP_GAMMA = 3.3  # Hasselmann et al. 1973 mean peak enhancement
JONSWAP_SIGMA_LOW = 0.07   # omega <= omega_p
JONSWAP_SIGMA_HIGH = 0.09  # omega > omega_p


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (value > 0.0 and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite value > 0, got {value}")
    return value


def _safe_omega(omega):
    """omega as float array with zeros replaced by inf, so every spectrum is exactly 0 there."""
    omega = np.abs(np.asarray(omega, dtype=float))
    return np.where(omega > 0.0, omega, np.inf)


# --- Pierson-Moskowitz ---------------------------------------------------------------------------------------

def pierson_moskowitz(omega, wind_speed: float, gravity: float = GRAVITY):
    """Fully developed sea, Pierson & Moskowitz (1964): S = alpha g^2 w^-5 exp(-beta (w0/w)^4), w0 = g / U19.5.

    ``wind_speed`` is U10; U19.5 = 1.026 U10 (Stewart 2008, ch. 16).
    """
    u195 = PM_WIND_HEIGHT_FACTOR * _positive("wind_speed", wind_speed)
    w = _safe_omega(omega)
    w0 = gravity / u195
    return PM_ALPHA * gravity ** 2 * w ** -5 * np.exp(-PM_BETA * (w0 / w) ** 4)


def pierson_moskowitz_peak_frequency(wind_speed: float, gravity: float = GRAVITY) -> float:
    """omega_p = (4 beta / 5)^(1/4) g / U19.5 = 0.877 g / U19.5 (the maximum of the spectrum above)."""
    u195 = PM_WIND_HEIGHT_FACTOR * _positive("wind_speed", wind_speed)
    return (4.0 * PM_BETA / 5.0) ** 0.25 * gravity / u195


# --- JONSWAP -------------------------------------------------------------------------------------------------

def _peak_enhancement(w, omega_p: float, gamma: float):
    """gamma^r, r = exp(-(w - wp)^2 / (2 sigma^2 wp^2)), sigma 0.07 below / 0.09 above the peak."""
    sigma = np.where(w <= omega_p, JONSWAP_SIGMA_LOW, JONSWAP_SIGMA_HIGH)
    finite_w = np.where(np.isfinite(w), w, 0.0)
    r = np.exp(-((finite_w - omega_p) ** 2) / (2.0 * sigma ** 2 * omega_p ** 2))
    return gamma ** r


def jonswap_fetch_parameters(wind_speed: float, fetch: float, gravity: float = GRAVITY):
    """(alpha, omega_p) of the fetch-limited JONSWAP spectrum (Hasselmann et al. 1973).

    alpha = 0.076 (U10^2 / (F g))^0.22, omega_p = 22 (g^2 / (U10 F))^(1/3).
    """
    u10 = _positive("wind_speed", wind_speed)
    fetch = _positive("fetch", fetch)
    alpha = 0.076 * (u10 ** 2 / (fetch * gravity)) ** 0.22
    omega_p = 22.0 * (gravity ** 2 / (u10 * fetch)) ** (1.0 / 3.0)
    return alpha, omega_p


def jonswap(omega, wind_speed: float, fetch: float, gamma: float = JONSWAP_GAMMA, gravity: float = GRAVITY):
    """Fetch-limited JONSWAP: S = alpha g^2 w^-5 exp(-1.25 (wp/w)^4) gamma^r (Hasselmann et al. 1973)."""
    gamma = _positive("gamma", gamma)
    alpha, omega_p = jonswap_fetch_parameters(wind_speed, fetch, gravity)
    w = _safe_omega(omega)
    return (alpha * gravity ** 2 * w ** -5 * np.exp(-1.25 * (omega_p / w) ** 4)
            * _peak_enhancement(w, omega_p, gamma))


def dnv_peak_enhancement(hs: float, tp: float) -> float:
    """gamma from (Hs, Tp), DNV-RP-C205 (2007) 3.5.5.5: 5 if Tp/sqrt(Hs) <= 3.6, 1 if >= 5, else
    exp(5.75 - 1.15 Tp/sqrt(Hs))."""
    ratio = _positive("tp", tp) / math.sqrt(_positive("hs", hs))
    if ratio <= 3.6:
        return 5.0
    if ratio < 5.0:
        return math.exp(5.75 - 1.15 * ratio)
    return 1.0


def jonswap_dnv(omega, hs: float, tp: float, gamma: float | None = None):
    """JONSWAP parameterised by Hs and Tp, DNV-RP-C205 (2007) 3.5.5:

    S_J = A_gamma S_PM gamma^exp(-0.5 ((w - wp)/(sigma wp))^2), S_PM = 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (w/wp)^-4),
    A_gamma = 1 - 0.287 ln(gamma); gamma from ``dnv_peak_enhancement`` when not given.
    """
    hs = _positive("hs", hs)
    omega_p = 2.0 * math.pi / _positive("tp", tp)
    gamma = dnv_peak_enhancement(hs, tp) if gamma is None else _positive("gamma", gamma)
    w = _safe_omega(omega)
    s_pm = 5.0 / 16.0 * hs ** 2 * omega_p ** 4 * w ** -5 * np.exp(-1.25 * (w / omega_p) ** -4)
    return (1.0 - 0.287 * math.log(gamma)) * s_pm * _peak_enhancement(w, omega_p, gamma)


def dnv_zero_crossing_ratio(gamma: float) -> float:
    """Tz / Tp of the JONSWAP spectrum, DNV-RP-C205 (2007) 3.5.5.4 polynomial fit."""
    return 0.6673 + 0.05037 * gamma - 0.006230 * gamma ** 2 + 0.0003341 * gamma ** 3


# --- finite depth --------------------------------------------------------------------------------------------

def tma_factor(omega, depth: float, gravity: float = GRAVITY):
    """TMA depth factor (Bouws et al. 1985): Phi = tanh^2(kh) / (1 + 2kh / sinh(2kh)), k from w^2 = g k tanh kh.

    Phi -> 1 in deep water and -> (w sqrt(h/g))^2 / 2 in shallow water (Kitaigorodskii et al. 1975).
    """
    depth = check_depth(depth)
    w = np.abs(np.asarray(omega, dtype=float))
    if math.isinf(depth):
        return np.ones_like(w)
    kh = np.minimum(wavenumber(w, depth, gravity) * depth, 20.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.tanh(kh) ** 2 / (1.0 + 2.0 * kh / np.sinh(2.0 * kh))
    return np.where(kh > 0.0, phi, 0.0)


# --- Phillips (Tessendorf) -----------------------------------------------------------------------------------

def phillips(k, wind_speed: float, alpha: float = PM_ALPHA, small_wave_cutoff: float = 0.0,
             gravity: float = GRAVITY):
    """Omnidirectional Phillips wavenumber spectrum S(k) (m^3), integral S dk = m0.

    Tessendorf (2001) writes the 2D spectrum P(k) = A exp(-1/(kL)^2) / k^4 |k^.w^|^2 exp(-k^2 l^2), L = U^2/g.
    With the saturation-range level of Phillips (1958), S(w) = alpha g^2 w^-5, the 2D density is
    (alpha/2) k^-4 D(theta) (since S(k) = S(w) dw/dk = alpha/2 k^-3 in deep water), i.e. Tessendorf's
    A = alpha / (2 pi) for his cos^2 spreading. So S(k) = alpha/2 k^-3 exp(-1/(kL)^2) exp(-(k l)^2), whose variance
    is alpha L^2 / 4 for l = 0. The directional factor is applied by the spreading function.
    """
    length = _positive("wind_speed", wind_speed) ** 2 / gravity
    k = np.abs(np.asarray(k, dtype=float))
    safe_k = np.where(k > 0.0, k, np.inf)
    s = 0.5 * alpha * safe_k ** -3 * np.exp(-1.0 / (safe_k * length) ** 2)
    if small_wave_cutoff > 0.0:
        s = s * np.exp(-(np.where(k > 0.0, k, 0.0) * small_wave_cutoff) ** 2)
    return s


def phillips_peak_wavenumber(wind_speed: float, gravity: float = GRAVITY) -> float:
    """Maximum of the omnidirectional Phillips spectrum: k_p = sqrt(2/3) / L, L = U^2 / g."""
    return math.sqrt(2.0 / 3.0) * gravity / _positive("wind_speed", wind_speed) ** 2
