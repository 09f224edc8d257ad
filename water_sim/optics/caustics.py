"""Caustics: sunlight irradiance on a horizontal receiver plane under the water surface, relative to flat water,
by photon splatting (docs/references.md, section Caustics).

Each surface vertex carries the flux of its share of the horizontal area of the flat-water (undisplaced) grid,
E0 |s_z| A_cell (times the Fresnel transmittance T(cos i) from air into water, optional, and an optional per-vertex
area factor such as the Jacobian of a choppy sheet). Its ray, the sun direction s refracted by Snell through the
vertex normal, is intersected with the plane z = plane_z and the flux is deposited into the receiver's bins with
bilinear weights (cell centres origin + (j + 0.5) res). Irradiance = deposit / (E0 |s_z| res^2). This equals
E/E0 = sum over fold branches 1/|det J| of the surface-to-plane map (Wallace, WebGL Water 2011: flat-water over
refracted triangle area), blurred by the bilinear hat of one bin, and conserves energy exactly: over a periodic
tile the mean is 1 (or the flux-weighted mean T).

Not modelled: shadowing of one part of the surface by another (rays are not tested against crests in front),
light reflected inside the water, absorption. Vertices whose normal faces away from the sun (c = -s.n <= 0),
vertices at or below the plane, and rays that do not go down are dropped.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.constants import WATER_REFRACTIVE_INDEX
from water_sim.optics.fresnel import UNIT_TOLERANCE, check_indices, rs_rp_cos
from water_sim.surfaces.base import MAX_SAMPLE_POINTS, PatchGeometry, SurfaceGrid

JIT = dict(cache=True, error_model="numpy", nogil=True)
PARALLEL_FROM = 1 << 17
"""Vertices from which the per-thread-copy parallel splat runs. Measured on the 2-core box: equal to the serial
kernel at 256^2 (~0.9-1.3 ms either way: the launch plus zeroing and summing the copies eats the gain), 3.7 vs
6.8 ms at 512^2."""
MAX_BIN_INDEX = 1e9
"""Hits further than this many bins from the receiver origin are dropped (grazing rays; keeps int conversion
defined)."""


@dataclass(frozen=True)
class ReceiverGrid:
    """A horizontal rectangle of square bins: row i along y, column j along x, centres origin + (j + 0.5) res.
    ``periodic``: hits wrap around (the receiver must then be exactly one tile of a periodic surface); otherwise
    deposits outside are dropped."""
    origin: tuple[float, float]
    resolution: float
    shape: tuple[int, int]
    periodic: bool = False

    def __post_init__(self):
        if len(self.origin) != 2 or not all(math.isfinite(float(o)) for o in self.origin):
            raise ValueError(f"receiver origin must be two finite numbers, got {self.origin}")
        res = float(self.resolution)
        if not (math.isfinite(res) and res > 0.0):
            raise ValueError(f"receiver resolution must be finite and > 0, got {self.resolution}")
        if (len(self.shape) != 2 or any(int(s) != s or s < 1 for s in self.shape)
                or self.shape[0] * self.shape[1] > MAX_SAMPLE_POINTS):
            raise ValueError(f"receiver shape must be two positive integers (at most {MAX_SAMPLE_POINTS} bins), "
                             f"got {self.shape}")

    @property
    def bin_area(self) -> float:
        return float(self.resolution) ** 2

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x (cols,) and y (rows,) of the bin centres, float64."""
        return PatchGeometry(tuple(map(float, self.origin)), float(self.resolution),
                             tuple(map(int, self.shape))).cell_centres()

    @classmethod
    def covering(cls, geometry: PatchGeometry, periodic: bool, coarsen: int = 1) -> "ReceiverGrid":
        """The receiver over a surface's patch, with bins ``coarsen`` surface cells wide (coarser = smoother)."""
        coarsen = int(coarsen)
        rows, cols = geometry.shape
        if coarsen < 1 or rows % coarsen or cols % coarsen:
            raise ValueError(f"coarsen must be a positive divisor of the patch shape {geometry.shape}, got {coarsen}")
        return cls(geometry.origin, geometry.resolution * coarsen, (rows // coarsen, cols // coarsen), periodic)


BLOCK = 2048
"""Vertices per block of the two-pass splat. One pass deposited each hit as it was computed: neighbouring vertices
share bins, so every read-modify-write waited for the previous vertex's whole refraction (sqrt, divisions) and the
loop ran latency-bound at ~34 ns/vertex. Computing a block's hits first (independent, overlapped) and then
depositing them took it to the numbers in the bench."""


@nb.njit(**JIT)
def _splat(x, y, z, nx, ny, nz, area, use_area, start, stop, sx, sy, sz, n_water, fresnel, weight,
           plane_z, ox, oy, inv_res, periodic, out):
    """Deposit vertices [start, stop) into out (rows, cols); returns (non-finite inputs, non-unit normals)."""
    rows, cols = out.shape
    bad_value = 0
    bad_normal = 0
    hit_i = np.empty(BLOCK, np.int64)
    hit_j = np.empty(BLOCK, np.int64)
    hit_wx = np.empty(BLOCK, np.float64)
    hit_wy = np.empty(BLOCK, np.float64)
    hit_w = np.empty(BLOCK, np.float64)
    eta = 1.0 / n_water
    eta2 = eta * eta
    for b0 in range(start, stop, BLOCK):
        b1 = min(b0 + BLOCK, stop)
        for p in range(b0, b1):  # pass 1, branch-free (vectorises): refract (fresnel.py) and intersect
            px, py, pz = np.float64(x[p]), np.float64(y[p]), np.float64(z[p])
            mx, my, mz = np.float64(nx[p]), np.float64(ny[p]), np.float64(nz[p])
            a = np.float64(area[p]) if use_area else 1.0
            finite = (math.isfinite(px) & math.isfinite(py) & math.isfinite(pz) & math.isfinite(mx)
                      & math.isfinite(my) & math.isfinite(mz) & math.isfinite(a))
            unit = abs(mx * mx + my * my + mz * mz - 1.0) <= 2.0 * UNIT_TOLERANCE
            bad_value += not finite
            bad_normal += finite & (not unit)
            c = -(sx * mx + sy * my + sz * mz)
            k = 1.0 - eta2 * (1.0 - c * c)            # cos^2 of the transmission angle; < 0 is TIR
            cos_t = math.sqrt(max(k, 0.0))
            f = eta * c - cos_t                       # t = eta s + (eta c - cos_t) n (refract_one)
            tx = eta * sx + f * mx
            ty = eta * sy + f * my
            tz = eta * sz + f * mz
            rs, rp = rs_rp_cos(c, cos_t, 1.0, n_water)
            w = weight * a * ((1.0 - 0.5 * (rs + rp)) if fresnel else 1.0)
            lam = (plane_z - pz) / tz
            fx = (px + lam * tx - ox) * inv_res - 0.5
            fy = (py + lam * ty - oy) * inv_res - 0.5
            # dropped: bad input, self-shadowed, overhang underside, below the plane, folded away, TIR, upward
            ok = (finite & unit & (c > 0.0) & (mz > 0.0) & (pz > plane_z) & (a > 0.0) & (k >= 0.0) & (tz < 0.0)
                  & (abs(fx) < MAX_BIN_INDEX) & (abs(fy) < MAX_BIN_INDEX))
            fx = fx if ok else 0.0
            fy = fy if ok else 0.0
            fj = math.floor(fx)
            fi = math.floor(fy)
            q = p - b0
            hit_j[q] = int(fj)
            hit_i[q] = int(fi)
            hit_wx[q] = fx - fj
            hit_wy[q] = fy - fi
            hit_w[q] = w if ok else 0.0
        for h in range(b1 - b0):  # pass 2: bilinear deposit
            j0 = hit_j[h]
            i0 = hit_i[h]
            wx = hit_wx[h]
            wy = hit_wy[h]
            w = hit_w[h]
            if w == 0.0:
                continue
            j1 = j0 + 1
            i1 = i0 + 1
            w00 = np.float32(w * (1.0 - wx) * (1.0 - wy))
            w01 = np.float32(w * wx * (1.0 - wy))
            w10 = np.float32(w * (1.0 - wx) * wy)
            w11 = np.float32(w * wx * wy)
            if periodic:  # one integer modulo per axis, only when out of range
                if j0 < 0 or j0 >= cols:
                    j0 %= cols
                j1 = j0 + 1 if j0 + 1 < cols else 0
                if i0 < 0 or i0 >= rows:
                    i0 %= rows
                i1 = i0 + 1 if i0 + 1 < rows else 0
                out[i0, j0] += w00
                out[i0, j1] += w01
                out[i1, j0] += w10
                out[i1, j1] += w11
            else:
                in_j0 = 0 <= j0 < cols
                in_j1 = 0 <= j1 < cols
                if 0 <= i0 < rows:
                    if in_j0:
                        out[i0, j0] += w00
                    if in_j1:
                        out[i0, j1] += w01
                if 0 <= i1 < rows:
                    if in_j0:
                        out[i1, j0] += w10
                    if in_j1:
                        out[i1, j1] += w11
    return bad_value, bad_normal


@nb.njit(parallel=True, **JIT)
def _splat_parallel(x, y, z, nx, ny, nz, area, use_area, sx, sy, sz, n_water, fresnel, weight,
                    plane_z, ox, oy, inv_res, periodic, chunks, out):
    """Per-thread receiver copies (numba has no atomics), summed at the end."""
    n = x.size
    rows, cols = out.shape
    bufs = np.zeros((chunks, rows, cols), np.float32)
    bad = np.zeros((chunks, 2), np.int64)
    for k in nb.prange(chunks):
        bad[k, 0], bad[k, 1] = _splat(x, y, z, nx, ny, nz, area, use_area, k * n // chunks, (k + 1) * n // chunks,
                                      sx, sy, sz, n_water, fresnel, weight, plane_z, ox, oy, inv_res, periodic,
                                      bufs[k])
    for i in nb.prange(rows):
        for k in range(chunks):
            for j in range(cols):
                out[i, j] += bufs[k, i, j]
    return bad[:, 0].sum(), bad[:, 1].sum()


def _sun(sun_direction) -> tuple[float, float, float]:
    s = np.asarray(sun_direction, dtype=np.float64)
    if s.shape != (3,):
        raise ValueError(f"sun_direction must have shape (3,), got {s.shape}")
    if not np.isfinite(s).all():
        raise ValueError(f"sun_direction must be finite, got {s}")
    norm = float(np.sqrt(s @ s))
    if abs(norm - 1.0) > UNIT_TOLERANCE:
        raise ValueError(f"sun_direction must be a unit vector, got |s| = {norm}")
    if not s[2] < 0.0:
        raise ValueError(f"sun_direction points from the sun, so its z must be < 0 (sun above the horizon), "
                         f"got {s}")
    return float(s[0]), float(s[1]), float(s[2])


def _splat_components(x, y, z, nx, ny, nz, area, cell_area, sun_direction, plane_z, receiver, fresnel, n_water):
    if not isinstance(receiver, ReceiverGrid):
        raise ValueError(f"receiver must be a ReceiverGrid, got {type(receiver).__name__}")
    sx, sy, sz = _sun(sun_direction)
    _, n_water = check_indices(1.0, n_water)
    cell_area = float(cell_area)
    if not (math.isfinite(cell_area) and cell_area > 0.0):
        raise ValueError(f"cell_area must be finite and > 0, got {cell_area}")
    plane_z = float(plane_z)
    if not math.isfinite(plane_z):
        raise ValueError(f"plane_z must be finite, got {plane_z}")
    if x.size > MAX_SAMPLE_POINTS:
        raise ValueError(f"too many surface points: {x.size} > {MAX_SAMPLE_POINTS}")
    rows, cols = map(int, receiver.shape)
    res = float(receiver.resolution)
    if receiver.periodic and x.size:
        tile, covered = rows * cols * res * res, x.size * cell_area
        if abs(tile - covered) > 1e-5 * covered:
            raise ValueError(f"a periodic receiver must cover exactly the surface tile: receiver area {tile} m^2, "
                             f"surface points cover {covered} m^2")
    out = np.zeros((rows, cols), np.float32)
    if x.size == 0:
        return out
    zmax = float(np.max(z))
    if math.isfinite(zmax) and plane_z >= zmax:
        raise ValueError(f"the receiver plane z = {plane_z} is not below the water surface (highest point "
                         f"{zmax}): no light can reach it from above")
    use_area = area is not None
    if area is None:
        area = x[:1]   # unused placeholder of the same type
    args = (x, y, z, nx, ny, nz, area, use_area)
    tail = (sx, sy, sz, n_water, bool(fresnel), cell_area / (res * res), plane_z, float(receiver.origin[0]),
            float(receiver.origin[1]), 1.0 / res, bool(receiver.periodic), out)
    if x.size >= PARALLEL_FROM:
        bad_value, bad_normal = _splat_parallel(*args, *tail[:-1], nb.get_num_threads(), out)
    else:
        bad_value, bad_normal = _splat(*args, 0, x.size, *tail)
    if bad_value:
        raise ValueError(f"{bad_value} surface points, normals or area factors are not finite (NaN or inf)")
    if bad_normal:
        raise ValueError(f"{bad_normal} normals are not unit vectors (|n| off by more than {UNIT_TOLERANCE})")
    return out


def caustics_on_plane(points, normals, cell_area: float, sun_direction, plane_z: float, receiver: ReceiverGrid,
                      fresnel: bool = True, n_water: float = WATER_REFRACTIVE_INDEX, area_factor=None) -> np.ndarray:
    """Irradiance on the plane z = plane_z relative to flat water without Fresnel loss, float32 (rows, cols) of
    ``receiver``.

    points, normals: (..., 3) displaced surface points and their unit upward normals (e.g. (R, C, 3) of a grid);
    cell_area: flat-water horizontal area per point (m^2; the undisplaced cell, resolution^2);
    sun_direction: unit vector from the sun, z < 0; fresnel: weight by the air-to-water transmittance;
    area_factor: optional (...) per-point multiplier of cell_area (the Jacobian of a choppy sheet; <= 0 deposits
    nothing). Raises ValueError on bad input, a plane not below the highest surface point, or a periodic receiver
    that is not the surface's tile."""
    p = np.asarray(points, dtype=np.float32)
    m = np.asarray(normals, dtype=np.float32)
    if p.ndim < 1 or p.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., 3), got {p.shape}")
    if m.shape != p.shape:
        raise ValueError(f"normals must have the shape of points {p.shape}, got {m.shape}")
    p = p.reshape(-1, 3)
    m = m.reshape(-1, 3)
    area = None
    if area_factor is not None:
        area = np.asarray(area_factor, dtype=np.float32)
        if area.shape != np.shape(points)[:-1]:
            raise ValueError(f"area_factor must have shape {np.shape(points)[:-1]}, got {area.shape}")
        area = area.ravel()
    return _splat_components(p[:, 0], p[:, 1], p[:, 2], m[:, 0], m[:, 1], m[:, 2], area, cell_area,
                             sun_direction, plane_z, receiver, fresnel, n_water)


def caustics_from_grid(grid: SurfaceGrid, sun_direction, plane_z: float, receiver: ReceiverGrid,
                       fresnel: bool = True, n_water: float = WATER_REFRACTIVE_INDEX,
                       use_jacobian: bool = True) -> np.ndarray:
    """``caustics_on_plane`` of a SurfaceGrid without stacking its arrays; cell_area = resolution^2 and, with
    ``use_jacobian``, each point's flat-water area scaled by the grid's Jacobian (a choppy sheet's compressed
    cells catch less light; folded points, J <= 0, deposit nothing)."""
    if not isinstance(grid, SurfaceGrid):
        raise ValueError(f"grid must be a SurfaceGrid, got {type(grid).__name__}")
    arrays = [np.ascontiguousarray(a, dtype=np.float32)
              for a in (grid.x, grid.y, grid.z, grid.normal_x, grid.normal_y, grid.normal_z, grid.jacobian)]
    if any(a.shape != arrays[0].shape or a.ndim != 2 for a in arrays):
        raise ValueError(f"grid arrays must share one (rows, cols) shape, got {[a.shape for a in arrays]}")
    flat = [a.ravel() for a in arrays]
    return _splat_components(*flat[:6], flat[6] if use_jacobian else None, float(grid.resolution) ** 2,
                             sun_direction, plane_z, receiver, fresnel, n_water)
