"""Directional spreading functions D(theta; omega), each normalised so that integral_{-pi}^{pi} D dtheta = 1.

``delta_theta`` is the wave direction minus the mean (wind) direction, in radians; any real value is wrapped.
Sources: docs/references.md, section Spreading.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.special import gammaln

from water_sim.constants import GRAVITY
from water_sim.registry import Registry

Spreading = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""D(delta_theta, omega) -> density per radian."""


def wrap_angle(theta):
    """Angle in [-pi, pi)."""
    return (np.asarray(theta, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def cos2(delta_theta):
    """Tessendorf (2001) |k^ . w^|^2 normalised over the circle: cos^2(dtheta) / pi.

    Like the paper it keeps waves running against the wind (the factor is even in k); the other spreadings are
    one-sided.
    """
    return np.cos(np.asarray(delta_theta, dtype=float)) ** 2 / math.pi


def cos_2s(delta_theta, s):
    """Longuet-Higgins et al. (1963): D = Gamma(s+1) / (2 sqrt(pi) Gamma(s+1/2)) cos^{2s}(dtheta / 2)."""
    s = np.asarray(s, dtype=float)
    if np.any(~(s >= 0.0)) or np.any(~np.isfinite(s)):
        raise ValueError("cos-2s spreading exponent s must be finite and >= 0")
    half = 0.5 * wrap_angle(delta_theta)
    log_norm = gammaln(s + 1.0) - gammaln(s + 0.5) - math.log(2.0 * math.sqrt(math.pi))
    return np.exp(log_norm) * np.cos(half) ** (2.0 * s)


def mitsuyasu_s(omega, omega_p: float, wind_speed: float, gravity: float = GRAVITY):
    """Mitsuyasu et al. (1975): s = s_max (f/fp)^5 for f < fp, s_max (f/fp)^-2.5 above,
    s_max = 11.5 (wp U10 / g)^-2.5."""
    s_max = 11.5 * (omega_p * wind_speed / gravity) ** -2.5
    ratio = np.abs(np.asarray(omega, dtype=float)) / omega_p
    safe = np.where(ratio > 0.0, ratio, 1.0)
    return np.where(ratio < 1.0, s_max * ratio ** 5, s_max * safe ** -2.5)


def donelan_banner_beta(omega, omega_p: float):
    """beta of Donelan, Hamilton & Hui (1985), with Banner (1990) above 1.6 wp:
    2.61 r^1.3 (0.56 < r < 0.95), 2.28 r^-1.3 (0.95 <= r < 1.6), 10^(-0.4 + 0.8393 exp(-0.567 ln r^2)) above;
    r = w/wp; below r = 0.56 the value at 0.56 (outside the fit)."""
    r = np.maximum(np.abs(np.asarray(omega, dtype=float)) / omega_p, 0.56)
    return np.where(r < 0.95, 2.61 * r ** 1.3,
                    np.where(r < 1.6, 2.28 * r ** -1.3,
                             10.0 ** (-0.4 + 0.8393 * np.exp(-0.567 * np.log(r ** 2)))))


def donelan_banner(delta_theta, beta):
    """D = beta / (2 tanh(beta pi)) sech^2(beta dtheta): the sech^2 law normalised exactly over [-pi, pi]."""
    beta = np.asarray(beta, dtype=float)
    x = beta * wrap_angle(delta_theta)
    return beta / (2.0 * np.tanh(beta * math.pi)) / np.cosh(x) ** 2


def make_spreading(name: str, omega_p: float, wind_speed: float, s: float = 10.0) -> Spreading:
    """The registered spreading ``name`` with its parameters bound: D(delta_theta, omega).

    cos2s uses the fixed exponent ``s``; mitsuyasu and donelan_banner vary with omega / omega_p.
    """
    return SPREADINGS[name](omega_p, wind_speed, s)


SPREADINGS = Registry("spreading function")
"""name -> factory (omega_p, wind_speed, s) -> D(delta_theta, omega). Adding one: its D function and one line."""
SPREADINGS.register("cos2", lambda omega_p, wind_speed, s: lambda dth, omega: cos2(dth))
SPREADINGS.register("cos2s", lambda omega_p, wind_speed, s: lambda dth, omega: cos_2s(dth, s))
SPREADINGS.register("mitsuyasu", lambda omega_p, wind_speed, s:
                    lambda dth, omega: cos_2s(dth, mitsuyasu_s(omega, omega_p, wind_speed)))
SPREADINGS.register("donelan_banner", lambda omega_p, wind_speed, s:
                    lambda dth, omega: donelan_banner(dth, donelan_banner_beta(omega, omega_p)))
