"""Linear dispersion relations of surface water waves, omega(k), and their inverses.

Depth ``math.inf`` means deep water. All functions take numpy arrays (or scalars) in SI units.
"""
from __future__ import annotations

import math

import numpy as np

from water_sim.constants import GRAVITY, SURFACE_TENSION, WATER_DENSITY

# tanh(k h) == 1 to double precision beyond this k h; avoids overflow in sinh/cosh.
_DEEP_KH = 20.0


def _depth_factor(k, depth):
    """tanh(k h), exactly 1 in deep water."""
    if math.isinf(depth):
        return np.ones_like(np.asarray(k, dtype=float))
    return np.tanh(np.minimum(np.asarray(k, dtype=float) * depth, _DEEP_KH))


def orbit_ratio(k, depth: float):
    """coth(k h): horizontal over vertical semi-axis of a linear wave's surface particle orbit (1 in deep water;
    Dean & Dalrymple, Water Wave Mechanics, ch. 4). 0 at k = 0, which carries no wave."""
    k = np.abs(np.asarray(k, dtype=float))
    if math.isinf(depth):
        return np.where(k > 0.0, 1.0, 0.0)
    kh = np.minimum(k * depth, _DEEP_KH)
    return np.where(kh > 0.0, 1.0 / np.tanh(np.where(kh > 0.0, kh, 1.0)), 0.0)


def check_depth(depth: float) -> float:
    depth = float(depth)
    if not (depth > 0.0):  # also rejects NaN
        raise ValueError(f"water depth must be > 0 m (math.inf for deep water), got {depth}")
    return depth


def angular_frequency(k, depth: float = math.inf, surface_tension: float = 0.0,
                      gravity: float = GRAVITY, density: float = WATER_DENSITY):
    """omega(k) for gravity(-capillary) waves.

    omega^2 = (g k + sigma k^3 / rho) tanh(k h)  (Lamb, Hydrodynamics, art. 267); sigma = 0 gives pure gravity
    waves, h = inf deep water (omega^2 = g k).
    """
    depth = check_depth(depth)
    k = np.abs(np.asarray(k, dtype=float))
    restoring = gravity * k + (surface_tension / density) * k ** 3
    return np.sqrt(restoring * _depth_factor(k, depth))


def deep_water_omega(k, gravity: float = GRAVITY):
    """omega^2 = g k."""
    return angular_frequency(k, math.inf, 0.0, gravity)


def finite_depth_omega(k, depth: float, gravity: float = GRAVITY):
    """omega^2 = g k tanh(k h)."""
    return angular_frequency(k, depth, 0.0, gravity)


def capillary_gravity_omega(k, depth: float = math.inf, surface_tension: float = SURFACE_TENSION,
                            gravity: float = GRAVITY, density: float = WATER_DENSITY):
    """omega^2 = (g k + sigma k^3 / rho) tanh(k h)."""
    return angular_frequency(k, depth, surface_tension, gravity, density)


def phase_speed(k, depth: float = math.inf, surface_tension: float = 0.0, gravity: float = GRAVITY):
    """c = omega / k."""
    k = np.abs(np.asarray(k, dtype=float))
    safe_k = np.where(k > 0.0, k, 1.0)
    c = angular_frequency(safe_k, depth, surface_tension, gravity) / safe_k
    # k -> 0: the shallow-water limit sqrt(g h) (infinite in deep water).
    return np.where(k > 0.0, c, math.sqrt(gravity * depth) if math.isfinite(depth) else math.inf)


def group_speed(k, depth: float = math.inf, gravity: float = GRAVITY):
    """c_g = d omega / d k for gravity waves: c/2 (1 + 2kh / sinh 2kh)."""
    depth = check_depth(depth)
    k = np.abs(np.asarray(k, dtype=float))
    safe_k = np.where(k > 0.0, k, 1.0)
    c = phase_speed(safe_k, depth, 0.0, gravity)
    if math.isinf(depth):
        return np.where(k > 0.0, 0.5 * c, math.inf)
    kh2 = np.minimum(2.0 * safe_k * depth, 2.0 * _DEEP_KH)
    return np.where(k > 0.0, 0.5 * c * (1.0 + kh2 / np.sinh(kh2)), math.sqrt(gravity * depth))


def wavenumber(omega, depth: float = math.inf, gravity: float = GRAVITY):
    """Inverse of omega^2 = g k tanh(k h) by Newton iteration (gravity waves).

    Both omega^2/g (tanh < 1) and omega/sqrt(g h) (tanh x < x) are lower bounds of the root; Newton from the
    larger converges quadratically (at most one overshoot, then monotone); 30 iterations are far more than needed.
    """
    depth = check_depth(depth)
    omega = np.abs(np.asarray(omega, dtype=float))
    k = omega ** 2 / gravity
    if math.isinf(depth):
        return k
    k = np.maximum(k, omega / math.sqrt(gravity * depth))
    for _ in range(30):
        kh = np.minimum(k * depth, _DEEP_KH)
        t = np.tanh(kh)
        f = gravity * k * t - omega ** 2
        df = gravity * t + gravity * kh * (1.0 - t ** 2)
        step = np.where(df > 0, f / np.where(df > 0, df, 1.0), 0.0)
        k = k - step
        if np.all(np.abs(step) <= 1e-13 * np.maximum(k, 1e-300)):
            break
    return k
