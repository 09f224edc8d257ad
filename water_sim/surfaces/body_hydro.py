"""A floating body's hydrostatics at rest (draft, waterplane, metacentric heights) and the frequency-domain
coefficients it carries: added mass and radiation damping in heave, roll and pitch at the body's own natural
frequency of each (docs/references.md, section Floating bodies).

Linear potential flow gives A(omega) and B(omega) per degree of freedom; a time-domain body would need the Cummins
convolution of the impulse response. We keep one frequency per degree of freedom, the natural one, where the
free response lives: the heave period and decay of a free body are then those of the BEM coefficients, and a
forced response is exact at that frequency (documented deviation elsewhere). The coefficients come from
``water_sim.surfaces.radiation`` (tables computed with the BEM code capytaine, deep water).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from water_sim.constants import GRAVITY, WATER_DENSITY
from water_sim.surfaces.body_shapes import SHAPES, shape_params, vertical_chord

HYDROSTATIC_COLUMNS = 96
"""Columns per side of the upright body's footprint when its rest hydrostatics are integrated (a rectangle's
waterplane inertia then errs by 1 / 96^2 = 1e-4)."""
DEEP_ADDED_MASS = 0.5
"""Heave added mass of a body far below the surface, in units of rho V: exact for a sphere in unbounded fluid
(Lamb, Hydrodynamics, sec. 92); used for every shape that sinks (no table covers submerged boxes; the order is
right: a cube's is 0.64)."""


@dataclass(frozen=True)
class RestHydrostatics:
    """The body upright at rest: body frame z up with the centre of mass at the origin."""
    floats: bool
    waterline: float        # m, the waterline's height in the body frame (G at 0)
    draft: float            # m, depth of the lowest point below the waterline
    volume: float           # m^3 submerged
    waterplane_area: float  # m^2
    gm_roll: float          # m, transverse metacentric height (about the body's x axis)
    gm_pitch: float         # m, longitudinal (about y)
    waterplane_inertia: tuple = (0.0, 0.0)   # m^4, second moments of the waterplane about the body's x and y

    def stiffness(self) -> np.ndarray:
        """Hydrostatic restoring coefficients C33 (N/m), C44, C55 (N m/rad)."""
        rho_g = WATER_DENSITY * GRAVITY
        return np.array([rho_g * self.waterplane_area, rho_g * self.volume * self.gm_roll,
                         rho_g * self.volume * self.gm_pitch])


@dataclass(frozen=True)
class HydroCoefficients:
    """Added mass and radiation damping of heave (kg, kg/s) and of roll and pitch about the body's x and y axes
    through its centre of mass (kg m^2, kg m^2/s), each at its natural frequency ``omega`` (rad/s; 0 where the
    degree of freedom has no restoring force and keeps the low-frequency value)."""
    added_mass: np.ndarray
    damping: np.ndarray
    omega: np.ndarray
    reference_volume: float   # m^3: the submerged volume they were computed for


def rest_hydrostatics(shape: str, size, density: float) -> RestHydrostatics:
    """Where the upright body floats (Archimedes: rho_b V = rho_w V_submerged), integrated over vertical
    columns of the shape."""
    cls = SHAPES[shape]
    size = np.asarray(size, dtype=np.float64)
    kind, params = cls.kind, shape_params(cls.kind, size)
    half = cls.half_extent(size)
    n = HYDROSTATIC_COLUMNS
    xs = (np.arange(n) + 0.5) / n * 2.0 * half[0] - half[0]
    ys = (np.arange(n) + 0.5) / n * 2.0 * half[1] - half[1]
    area = (2.0 * half[0] / n) * (2.0 * half[1] / n)
    eye = np.eye(3)
    lo = np.empty((n, n))
    hi = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            lo[i, j], hi[i, j] = vertical_chord(kind, params, eye, 0.0, 0.0, 0.0, xs[j], ys[i])
    hit = hi > lo
    lo, hi = np.where(hit, lo, 0.0), np.where(hit, hi, 0.0)
    volume = float(((hi - lo) * area).sum())
    target = min(density / WATER_DENSITY, 1.0) * volume

    def submerged(level):
        return float((np.clip(level - lo, 0.0, hi - lo) * area).sum())

    if density >= WATER_DENSITY:
        return RestHydrostatics(False, half[2], 2.0 * half[2], volume, 0.0, 0.0, 0.0, (0.0, 0.0))
    low, high = -half[2], half[2]
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if submerged(mid) < target else (low, mid)
    level = 0.5 * (low + high)
    h = np.clip(level - lo, 0.0, hi - lo)
    v_sub = float((h * area).sum())
    z_b = float(((lo + 0.5 * h) * h * area).sum()) / v_sub
    plane = hit & (lo < level) & (hi > level)
    x2 = (xs[None, :] ** 2 * plane).sum() * area
    y2 = (ys[:, None] ** 2 * plane).sum() * area
    return RestHydrostatics(True, level, level + half[2], v_sub, float(plane.sum() * area),
                            z_b + float(y2) / v_sub, z_b + float(x2) / v_sub, (float(y2), float(x2)))


def hydro_coefficients(shape: str, size, density: float, inertia: np.ndarray) -> HydroCoefficients:
    """The body's heave, roll and pitch added mass and radiation damping at its natural frequencies."""
    from water_sim.surfaces import radiation  # the table loads on the first floating body

    cls = SHAPES[shape]
    size = np.asarray(size, dtype=np.float64)
    mass = density * cls.volume(size)
    rest = rest_hydrostatics(shape, size, density)
    if not rest.floats:
        return HydroCoefficients(np.array([DEEP_ADDED_MASS * WATER_DENSITY * rest.volume, 0.0, 0.0]),
                                 np.zeros(3), np.zeros(3), rest.volume)
    stiffness = rest.stiffness()
    added, damping, omega = np.zeros(3), np.zeros(3), np.zeros(3)
    for k, (dof, inertial) in enumerate(((2, mass), (3, float(inertia[0])), (4, float(inertia[1])))):
        if k > 0 and shape == "sphere":
            continue   # a sphere turning about its centre moves no water (potential flow)
        if stiffness[k] > 0.0:
            w, coeffs = radiation.natural_frequency(shape, size, rest.draft, -rest.waterline, dof, inertial,
                                                    float(stiffness[k]))
        else:   # no restoring moment (e.g. a round hull in roll): the lowest tabulated frequency
            w = 0.0
            coeffs = radiation.radiation_coefficients(shape, size, rest.draft, 1e-3, -rest.waterline)
        added[k] = coeffs.added_mass[dof, dof]
        damping[k] = coeffs.damping[dof, dof] if w > 0.0 else 0.0
        omega[k] = w
    return HydroCoefficients(added, damping, omega, rest.volume)


def natural_periods(shape: str, size, density: float, inertia: np.ndarray, coefficients: HydroCoefficients):
    """(heave, roll, pitch) natural periods (s; inf without restoring), T = 2 pi sqrt((M + A) / C)."""
    rest = rest_hydrostatics(shape, size, density)
    mass = density * SHAPES[shape].volume(np.asarray(size, dtype=np.float64))
    inertial = np.array([mass, inertia[0], inertia[1]]) + coefficients.added_mass
    stiffness = rest.stiffness()
    return tuple(2.0 * math.pi * math.sqrt(m / c) if c > 0.0 else math.inf for m, c in zip(inertial, stiffness))
