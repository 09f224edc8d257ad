"""Surfaces made of a sum of W plane waves on the patch lattice: the machinery behind Gerstner and sinusoid sums.

Each wave contributes, with theta = k . x0 - omega t + phase, cosine terms (height, displacement derivatives) and
sine terms (displacement, slopes) with per-wave coefficients; a model is just its coefficient table. Wave vectors
lie on the lattice 2 pi / L (m, n) so the surface tiles, which also makes the grid phase separable:
e^{i theta} = e^{i kx x_j} e^{i ky y_i} e^{i (phase - omega t)}, two small tables instead of a sin/cos per node
and wave.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from water_sim.surfaces._fastmath import sincos
from water_sim.surfaces.base import PatchGeometry, SurfaceGrid, validate_time
from water_sim.surfaces.dispersion import check_depth, orbit_ratio
from water_sim.surfaces.lattice import WaveComponents
from water_sim.surfaces.procedural import (
    FIELD_NAMES,
    PACKED_PLANES,
    LagrangianState,
    ProceduralSurface,
    compile_serial_and_parallel,
)

# Which FIELD_NAMES entries are sums of cosines and which of sines.
COS_FIELDS = (0, 5, 6, 7)   # h, dxx, dyy, dxy
SIN_FIELDS = (1, 2, 3, 4)   # dx, dy, hx, hy


def _wave_sum_grid(ex_r, ex_i, ey_r, ey_i, rot_r, rot_i, coef, out):
    """F[f][i, j] = sum_w coef[f, w] * (cos or sin)(theta_wij) for the 8 FIELD_NAMES, into out: the packed
    planes (PACKED_LAYOUT) as a (4, N, 2N) float32 view.

    e^{i theta} = ey[i, w] * ex[j, w] * rot[w]; the inner loop over waves is a vectorised reduction.
    """
    rows = ey_r.shape[0]
    cols = ex_r.shape[0]
    waves = ex_r.shape[1]
    for i in nb.prange(rows):
        rr = np.empty(waves, np.float32)
        ri = np.empty(waves, np.float32)
        for w in range(waves):
            rr[w] = ey_r[i, w] * rot_r[w] - ey_i[i, w] * rot_i[w]
            ri[w] = ey_r[i, w] * rot_i[w] + ey_i[i, w] * rot_r[w]
        for j in range(cols):
            h = np.float32(0.0)
            dx = np.float32(0.0)
            dy = np.float32(0.0)
            hx = np.float32(0.0)
            hy = np.float32(0.0)
            dxx = np.float32(0.0)
            dyy = np.float32(0.0)
            dxy = np.float32(0.0)
            for w in range(waves):
                c = rr[w] * ex_r[j, w] - ri[w] * ex_i[j, w]
                s = rr[w] * ex_i[j, w] + ri[w] * ex_r[j, w]
                h += coef[0, w] * c
                dxx += coef[5, w] * c
                dyy += coef[6, w] * c
                dxy += coef[7, w] * c
                dx += coef[1, w] * s
                dy += coef[2, w] * s
                hx += coef[3, w] * s
                hy += coef[4, w] * s
            out[0, i, 2 * j] = h
            out[0, i, 2 * j + 1] = dx
            out[1, i, 2 * j] = dy
            out[1, i, 2 * j + 1] = hx
            out[2, i, 2 * j] = hy
            out[2, i, 2 * j + 1] = dxx
            out[3, i, 2 * j] = dyy
            out[3, i, 2 * j + 1] = dxy


def _sheet_sum_points(x, y, t, kx, ky, omega, phase, coef, out):
    """out[f, p] = sum_w coef[f, w] * (cos or sin)(kx x + ky y - omega t + phase) for the 8 FIELD_NAMES at
    arbitrary points."""
    for p in nb.prange(x.size):
        h = 0.0
        dx = 0.0
        dy = 0.0
        hx = 0.0
        hy = 0.0
        dxx = 0.0
        dyy = 0.0
        dxy = 0.0
        for w in range(kx.size):
            s, c = sincos(kx[w] * x[p] + ky[w] * y[p] - omega[w] * t + phase[w])
            h += coef[0, w] * c
            dxx += coef[5, w] * c
            dyy += coef[6, w] * c
            dxy += coef[7, w] * c
            dx += coef[1, w] * s
            dy += coef[2, w] * s
            hx += coef[3, w] * s
            hy += coef[4, w] * s
        out[0, p] = h
        out[1, p] = dx
        out[2, p] = dy
        out[3, p] = hx
        out[4, p] = hy
        out[5, p] = dxx
        out[6, p] = dyy
        out[7, p] = dxy


def _velocity_sum_points(x, y, t, kx, ky, omega, phase, coef, out):
    """out = (vx, vy, vz) = sum_w (coef[0] cos, coef[1] cos, coef[2] sin) at arbitrary points."""
    for p in nb.prange(x.size):
        vx = 0.0
        vy = 0.0
        vz = 0.0
        for w in range(kx.size):
            s, c = sincos(kx[w] * x[p] + ky[w] * y[p] - omega[w] * t + phase[w])
            vx += coef[0, w] * c
            vy += coef[1, w] * c
            vz += coef[2, w] * s
        out[0, p] = vx
        out[1, p] = vy
        out[2, p] = vz


_WAVE_SUM_GRID = compile_serial_and_parallel(_wave_sum_grid)
_SHEET_SUM_POINTS = compile_serial_and_parallel(_sheet_sum_points)
_VELOCITY_SUM_POINTS = compile_serial_and_parallel(_velocity_sum_points)
PARALLEL_FROM_POINTS = 2_000


def airy_velocity_coefficients(waves: WaveComponents, depth: float) -> np.ndarray:
    """(3, W): linear (Airy) orbital velocity of the surface particle of a wave A cos(theta):
    u_h = A w coth(kh) k^ cos(theta), u_z = A w sin(theta) (Dean & Dalrymple, Water Wave Mechanics, ch. 4)."""
    k = waves.k
    coth = orbit_ratio(k, depth)
    speed = waves.amplitude * waves.omega
    return np.stack([speed * coth * waves.kx / k, speed * coth * waves.ky / k, speed])


class WaveSumSurface(ProceduralSurface):
    """A periodic patch (N x N nodes, size L) whose surface is a sum of lattice waves with coefficient tables."""

    def __init__(self, waves: WaveComponents, coefficients: np.ndarray, velocity_coefficients: np.ndarray,
                 grid_size: int, patch_size: float, origin: tuple[float, float] | None = None):
        if origin is None:
            origin = (-0.5 * patch_size, -0.5 * patch_size)
        resolution = patch_size / grid_size
        super().__init__(PatchGeometry((float(origin[0]), float(origin[1])), resolution, (grid_size, grid_size)))
        self.waves = waves
        self._coef = np.ascontiguousarray(coefficients, dtype=np.float32)
        self._coef64 = np.ascontiguousarray(coefficients, dtype=np.float64)
        self._velocity_coef = np.ascontiguousarray(velocity_coefficients, dtype=np.float64)
        xs, ys = self.geometry.cell_centres()
        ex = np.exp(1j * np.outer(xs, waves.kx))
        ey = np.exp(1j * np.outer(ys, waves.ky))
        self._ex_r, self._ex_i = (np.ascontiguousarray(a, dtype=np.float32) for a in (ex.real, ex.imag))
        self._ey_r, self._ey_i = (np.ascontiguousarray(a, dtype=np.float32) for a in (ey.real, ey.imag))

    def fields(self, t: float) -> np.ndarray:
        """The grid fields, packed (PACKED_LAYOUT): (4, N, N) complex64, a new array."""
        t = validate_time(t)
        # Reduce the phase in float64 before the float32 tables: t = 1e4 s keeps ~1e-12 rad.
        phase = np.mod(self.waves.phase - self.waves.omega * t, 2.0 * math.pi)
        out = np.empty((PACKED_PLANES,) + self.geometry.shape, dtype=np.complex64)
        _WAVE_SUM_GRID[self._parallel](self._ex_r, self._ex_i, self._ey_r, self._ey_i,
                                       np.cos(phase).astype(np.float32), np.sin(phase).astype(np.float32),
                                       self._coef, out.view(np.float32))
        return out

    def grid(self, t: float) -> SurfaceGrid:
        return self._grid_from_fields(self.fields(t), t, 1.0)

    def _point_sums(self, kernels, x0, y0, t, coef) -> np.ndarray:
        out = np.empty((coef.shape[0], x0.size), dtype=np.float64)
        w = self.waves
        kernels[int(x0.size >= PARALLEL_FROM_POINTS)](
            np.ascontiguousarray(x0, dtype=np.float64), np.ascontiguousarray(y0, dtype=np.float64), float(t),
            w.kx, w.ky, w.omega, w.phase, coef, out)
        return out

    def lagrangian_state(self, x0, y0, t) -> LagrangianState:
        h, dx, dy, hx, hy, dxx, dyy, dxy = self._point_sums(_SHEET_SUM_POINTS, x0, y0, t, self._coef64)
        return LagrangianState(dx=dx, dy=dy, dxx=dxx, dyy=dyy, dxy=dxy, z=h, zx=hx, zy=hy)

    def orbital_velocity(self, x0, y0, t) -> np.ndarray:
        return self._point_sums(_VELOCITY_SUM_POINTS, x0, y0, t, self._velocity_coef).T


def gerstner_steepness(waves: WaveComponents, choppiness: float, depth: float, max_total: float) -> np.ndarray:
    """Per-wave steepness Q_i: ``choppiness`` for all, scaled down so that sum Q_i k_i A_i coth(k_i h) <=
    ``max_total`` < 1. Then the Jacobian of the horizontal map is >= 1 - max_total > 0 everywhere: the sheet never
    folds (GPU Gems 1 ch. 1 gives the deep-water form sum Q_i k_i A_i <= 1)."""
    if not (0.0 <= choppiness <= 1.0):
        raise ValueError(f"Gerstner choppiness (steepness Q) must be in [0, 1], got {choppiness}")
    if not (0.0 < max_total < 1.0):
        raise ValueError(f"max_total steepness must be in (0, 1), got {max_total}")
    k = waves.k
    orbit = orbit_ratio(k, depth)
    total = choppiness * float(np.sum(k * waves.amplitude * orbit))
    scale = min(1.0, max_total / total) if total > 0.0 else 1.0
    return np.full(k.shape, choppiness * scale)


class GerstnerWaves(WaveSumSurface):
    """Gerstner (trochoidal) waves, Fournier & Reeves (1986), GPU Gems 1 ch. 1 (Finch):

    x = x0 - sum Q_i A_i coth(k_i h) k^_i sin(theta_i),  z = sum A_i cos(theta_i),  w_i^2 = g k_i tanh(k_i h).
    With Q = 1 in deep water each wave is the exact trochoid of Gerstner (1802); its Eulerian mean level lies
    kA^2/2 below the orbit centres. Steepness is guarded (``gerstner_steepness``) so the sheet never self-intersects.
    """

    def __init__(self, waves: WaveComponents, grid_size: int, patch_size: float, choppiness: float = 1.0,
                 depth: float = math.inf, max_total_steepness: float = 0.9,
                 origin: tuple[float, float] | None = None):
        depth = check_depth(depth)
        self.steepness = gerstner_steepness(waves, choppiness, depth, max_total_steepness)
        k = waves.k
        orbit = orbit_ratio(k, depth)
        qa = self.steepness * waves.amplitude * orbit
        ux, uy = waves.kx / k, waves.ky / k
        coef = np.zeros((len(FIELD_NAMES), len(waves)))
        coef[0] = waves.amplitude                 # h = sum A cos
        coef[1] = -qa * ux                        # dx = -sum Q A k^x sin
        coef[2] = -qa * uy
        coef[3] = -waves.amplitude * waves.kx     # h_x = -sum A kx sin
        coef[4] = -waves.amplitude * waves.ky
        coef[5] = -qa * ux * waves.kx             # d(dx)/dx0 = -sum Q A k^x kx cos
        coef[6] = -qa * uy * waves.ky
        coef[7] = -qa * ux * waves.ky
        super().__init__(waves, coef, airy_velocity_coefficients(waves, depth), grid_size, patch_size, origin)
        self.depth = depth


def sharpened_harmonics(exponent: int) -> np.ndarray:
    """Cosine-series coefficients b_m (m = 1..k) of Finch's sharpened crest 2 ((cos th + 1)/2)^k minus its mean:
    ((1 + cos th)/2)^k = cos^{2k}(th/2) = 4^-k [C(2k, k) + 2 sum_m C(2k, k-m) cos(m th)] (GPU Gems 1 ch. 1).
    k = 1 gives the plain sinusoid, b = [1]."""
    if exponent != int(exponent) or not (1 <= exponent <= 16):
        raise ValueError(f"sharpness exponent must be an integer in [1, 16], got {exponent}")
    exponent = int(exponent)
    return np.array([2.0 * 2.0 * math.comb(2 * exponent, exponent - m) / 4.0 ** exponent
                     for m in range(1, exponent + 1)])


class SinusoidSum(WaveSumSurface):
    """Sum of sinusoids (Max 1981), optionally with sharpened crests (Finch, GPU Gems 1 ch. 1):

    z = sum_i 2 A_i [((cos theta_i + 1)/2)^k - mean], k = ``sharpness`` (1: plain A cos theta). The mean of each
    sharpened wave is removed so the mean level stays at z = 0. A sharpened wave is expanded into its k harmonics
    (wave vectors m k_i, frequencies m w_i: the crest shape travels at the fundamental's phase speed), so it stays
    on the lattice and tiles. No horizontal displacement.
    """

    def __init__(self, waves: WaveComponents, grid_size: int, patch_size: float, sharpness: int = 1,
                 depth: float = math.inf, origin: tuple[float, float] | None = None):
        depth = check_depth(depth)
        b = sharpened_harmonics(sharpness)
        m = np.arange(1, b.size + 1)[:, None]
        expanded = WaveComponents(
            amplitude=(b[:, None] * waves.amplitude[None, :]).ravel(),
            kx=(m * waves.kx[None, :]).ravel(), ky=(m * waves.ky[None, :]).ravel(),
            omega=(m * waves.omega[None, :]).ravel(), phase=(m * waves.phase[None, :]).ravel())
        coef = np.zeros((len(FIELD_NAMES), len(expanded)))
        coef[0] = expanded.amplitude
        coef[3] = -expanded.amplitude * expanded.kx
        coef[4] = -expanded.amplitude * expanded.ky
        super().__init__(expanded, coef, airy_velocity_coefficients(expanded, depth), grid_size, patch_size,
                         origin)
        self.fundamentals = waves
        self.sharpness = int(sharpness)
        self.depth = depth
