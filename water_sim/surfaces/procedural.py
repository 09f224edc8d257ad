"""Shared machinery of the procedural surfaces (FFT, Gerstner, sinusoids): closed-form functions of time whose
surface is a displaced ("Lagrangian") sheet P(x0, t) = (x0 + d(x0, t), z(x0, t)).

``sample`` inverts the horizontal displacement by Newton's method: solve x0 + d(x0) = x for the water particle
label x0 above the query point, then read height, normal and velocity at x0. The 2x2 Jacobian of the map is the
same one whose sign marks folds, and Newton converges quadratically where the surface does not fold.
"""
from __future__ import annotations

import math
from abc import abstractmethod
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.jit import serial_twin
from water_sim.surfaces.base import (
    PatchGeometry,
    SurfaceGrid,
    SurfaceSample,
    WaterSurface,
    validate_points,
    validate_time,
)

FIELD_NAMES = ("h", "dx", "dy", "hx", "hy", "dxx", "dyy", "dxy")
"""The 8 grid fields of a sheet: height, horizontal displacement, height slopes, displacement derivatives."""

PACKED_PLANES = len(FIELD_NAMES) // 2
PACKED_LAYOUT = """Grid fields are stored packed as 4 complex64 planes (4, rows, cols), plane p = F[2p] + i F[2p+1] with
F = FIELD_NAMES: the FFT ocean gets two real fields from one complex transform (faster than two real ones here)."""

PARALLEL_FROM_N = 512

NEWTON_ITERATIONS = 12
NEWTON_TOLERANCE = 1e-5  # m: 10 um, just above the float32 resolution (6e-8 relative) of displacements of metres


@dataclass
class LagrangianState:
    """The displaced surface at particle labels (x0, y0): displacement d, its Jacobian entries, height and slopes
    with respect to the labels. Arrays of the query's length."""
    dx: np.ndarray
    dy: np.ndarray
    dxx: np.ndarray   # d(dx)/dx0
    dyy: np.ndarray   # d(dy)/dy0
    dxy: np.ndarray   # d(dx)/dy0 = d(dy)/dx0 (the displacement is a gradient field)
    z: np.ndarray
    zx: np.ndarray    # dz/dx0
    zy: np.ndarray    # dz/dy0


def displaced_normal(state: LagrangianState) -> tuple[np.ndarray, np.ndarray]:
    """Unit normal of the sheet, oriented upwards, and the fold measure J.

    The tangents are dP/dx0 = (1 + dxx, dxy, zx) and dP/dy0 = (dxy, 1 + dyy, zy); their cross product is the normal
    and its z component is J = det of the horizontal map (J < 0: the sheet folds over, Tessendorf 2001).
    """
    a = 1.0 + state.dxx
    b = 1.0 + state.dyy
    nx = state.dxy * state.zy - state.zx * b
    ny = state.zx * state.dxy - a * state.zy
    jac = a * b - state.dxy * state.dxy
    norm = np.sqrt(nx * nx + ny * ny + jac * jac)
    # Where the sheet folds (J < 0) the geometric normal points down; flip it so "up" is always the water side.
    scale = np.where(jac < 0.0, -1.0, 1.0) / np.where(norm > 0.0, norm, 1.0)
    return np.stack([nx * scale, ny * scale, jac * scale], axis=-1), jac


def compile_serial_and_parallel(kernel):
    """(serial, parallel) numba versions of a kernel: a parallel region costs ~50 us with OMP_WAIT_POLICY=PASSIVE,
    which pays only from N = 512 on."""
    options = dict(cache=True, fastmath=True, error_model="numpy", nogil=True)
    return nb.njit(**options)(serial_twin(kernel)), nb.njit(parallel=True, **options)(kernel)


def _displaced_sheet(packed, lam, xs, ys, out):
    """Grid frame from the packed fields (see PACKED_LAYOUT; passed as the (4, N, 2N) float32 view) into out
    (7, N, N) = x, y, z, normal x/y/z, J: displaced positions, upward unit normals (``displaced_normal``) and the
    Jacobian. One output row per inner loop, so each loop vectorises; memory-bound."""
    rows = packed.shape[1]
    cols = packed.shape[2] // 2
    one = np.float32(1.0)
    for i in nb.prange(rows):
        n0 = np.empty(cols, np.float32)
        n1 = np.empty(cols, np.float32)
        det = np.empty(cols, np.float32)
        inv = np.empty(cols, np.float32)
        p1 = packed[1, i]   # (dy, hx)
        p2 = packed[2, i]   # (hy, dxx)
        p3 = packed[3, i]   # (dyy, dxy)
        for j in range(cols):
            hx = p1[2 * j + 1]
            hy = p2[2 * j]
            a = one + lam * p2[2 * j + 1]
            b = one + lam * p3[2 * j]
            c = lam * p3[2 * j + 1]
            n0[j] = c * hy - hx * b
            n1[j] = hx * c - a * hy
            d = a * b - c * c
            det[j] = d
            norm_inv = one / math.sqrt(n0[j] * n0[j] + n1[j] * n1[j] + d * d)
            inv[j] = -norm_inv if d < 0 else norm_inv
        p0 = packed[0, i]   # (h, dx)
        o = out[0, i]
        for j in range(cols):
            o[j] = xs[j] + lam * p0[2 * j + 1]
        o = out[1, i]
        yi = ys[i]
        for j in range(cols):
            o[j] = yi + lam * p1[2 * j]
        o = out[2, i]
        for j in range(cols):
            o[j] = p0[2 * j]
        o = out[3, i]
        for j in range(cols):
            o[j] = n0[j] * inv[j]
        o = out[4, i]
        for j in range(cols):
            o[j] = n1[j] * inv[j]
        o = out[5, i]
        for j in range(cols):
            o[j] = det[j] * inv[j]
        out[6, i, :] = det


DISPLACED_SHEET = compile_serial_and_parallel(_displaced_sheet)


class ProceduralSurface(WaterSurface):
    """A surface given by ``lagrangian_state(x0, y0, t)``; implements ``sample`` by displacement inversion."""

    def __init__(self, geometry: PatchGeometry):
        self._geometry = geometry
        xs, ys = geometry.cell_centres()
        self._node_x = xs.astype(np.float32)
        self._node_y = ys.astype(np.float32)
        self._parallel = int(max(geometry.shape) >= PARALLEL_FROM_N)

    @property
    def geometry(self) -> PatchGeometry:
        return self._geometry

    @abstractmethod
    def lagrangian_state(self, x0: np.ndarray, y0: np.ndarray, t: float) -> LagrangianState:
        """The sheet at particle labels (float64 arrays of equal length)."""

    @abstractmethod
    def orbital_velocity(self, x0: np.ndarray, y0: np.ndarray, t: float) -> np.ndarray:
        """(n, 3) linear orbital velocity of the surface particles with labels (x0, y0)."""

    def _grid_from_fields(self, packed: np.ndarray, t: float, lam: float) -> SurfaceGrid:
        """The immutable grid frame of the packed fields (PACKED_LAYOUT); each frame gets its own memory block."""
        block = np.empty((7,) + self.geometry.shape, dtype=np.float32)
        DISPLACED_SHEET[self._parallel](packed.view(np.float32), np.float32(lam), self._node_x, self._node_y,
                                        block)
        block.flags.writeable = False
        x, y, z, nx, ny, nz, jac = block
        return SurfaceGrid(t=float(t), origin=self.geometry.origin, resolution=self.geometry.resolution,
                           x=x, y=y, z=z, normal_x=nx, normal_y=ny, normal_z=nz, jacobian=jac)

    def invert_displacement(self, x, y, t: float):
        """Particle labels (x0, y0) whose displaced position is (x, y), and the state there."""
        x0, y0 = x.copy(), y.copy()
        state = self.lagrangian_state(x0, y0, t)
        for _ in range(NEWTON_ITERATIONS):
            rx = x0 + state.dx - x
            ry = y0 + state.dy - y
            if rx.size == 0 or max(np.abs(rx).max(), np.abs(ry).max()) <= NEWTON_TOLERANCE:
                break
            a = 1.0 + state.dxx
            b = 1.0 + state.dyy
            det = a * b - state.dxy * state.dxy
            # Near a fold det -> 0 and a full Newton step is unbounded: fall back to the fixed-point step there.
            ok = det > 0.05
            safe = np.where(ok, det, 1.0)
            x0 = x0 - np.where(ok, (b * rx - state.dxy * ry) / safe, rx)
            y0 = y0 - np.where(ok, (a * ry - state.dxy * rx) / safe, ry)
            state = self.lagrangian_state(x0, y0, t)
        return x0, y0, state

    def sample(self, x, y, t: float) -> SurfaceSample:
        return self._sample(x, y, t, with_velocity=True)

    def height_map(self, t: float) -> np.ndarray:
        xc, yc = self.geometry.cell_centres()
        gx, gy = np.meshgrid(xc, yc)
        return self._sample(gx, gy, t, with_velocity=False).z.reshape(self.geometry.shape).astype(np.float32)

    def _sample(self, x, y, t: float, with_velocity: bool) -> SurfaceSample:
        x, y = validate_points(x, y)
        t = validate_time(t)
        x0, y0, state = self.invert_displacement(x, y, t)
        normal, _ = displaced_normal(state)
        velocity = (self.orbital_velocity(x0, y0, t) if with_velocity
                    else np.zeros((x.size, 3)))
        return SurfaceSample(z=np.asarray(state.z, dtype=np.float64), normal=normal.astype(np.float64),
                             velocity=np.asarray(velocity, dtype=np.float64))
