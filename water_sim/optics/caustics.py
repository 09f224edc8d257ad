"""Caustics: sunlight irradiance on a horizontal receiver plane under the water surface, relative to flat water,
by the caustic mesh (warped triangles; docs/references.md, section Caustics).

Each cell of the surface grid is split into two triangles along its (i, j)-(i+1, j+1) diagonal. A triangle carries
the sunlight that crosses it: E0 times its area projected onto the plane normal to the sun (zero when it faces away:
self-shadowed), times the mean Fresnel transmittance of its vertices (optional). The sun direction refracted by
Snell through each vertex normal, intersected with the plane z = plane_z, maps the triangle to its refracted
triangle, and its flux is spread uniformly over that triangle's exact footprint: irradiance = flat-water area over
refracted area (Wallace, WebGL Water 2011; Shah, Konttinen & Pattanaik 2007). A folded (inverted) triangle is one
more branch whose flux adds where it lands. The area of each footprint inside each bin is exact: scan conversion
with signed-area accumulation (every edge adds, in each row it crosses, the signed area to its right, weighted by
the densities on its two sides; a prefix sum along the row then gives every bin its covered area times density).
So a bin holds the bin average of the piecewise-linear mapping's irradiance: it converges with the surface's
sampling (second order in the cell size) instead of carrying point-splat noise, and conserves energy exactly
(over a periodic tile the mean is 1, or the flux-weighted mean transmittance).

Not modelled: one part of the surface shadowing another (crests in front), light reflected inside the water,
absorption (water.py applies it), bodies in the way (``shadows`` applies them at the receiver). Triangles with a
vertex whose normal faces away from the sun, whose ray does not go down or that lies at or below the plane carry
nothing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.constants import WATER_REFRACTIVE_INDEX
from water_sim.jit import serial_twin
from water_sim.optics.fresnel import UNIT_TOLERANCE, check_indices, rs_rp_cos
from water_sim.surfaces.base import MAX_SAMPLE_POINTS, PatchGeometry, SurfaceGrid

JIT = dict(cache=True, error_model="numpy", nogil=True)
POINT_AREA = 1e-6
"""Refracted triangles smaller than this (bins^2, a focus) put their flux into the bin of their centroid: their
density would be flux / ~0 times a coverage of ~0."""
FAR_BINS = 1e6
"""Hits are clamped this many bins beyond the receiver (grazing rays), so bin indices stay integers."""
PARALLEL_FROM_CELLS = 1 << 15
"""Windows of this many cells or more run the parallel builds of the kernels: starting a parallel region costs
0.1-0.2 ms here (OpenMP threads waking under OMP_WAIT_POLICY=passive), more than a body slice's whole work."""
SOURCE_MARGIN = 0.35
"""A receiver smaller than the surface sees light from the cells above it along the flat-water refracted ray,
plus this fraction of its depth below the surface on each side: a wave slope of 45 deg tilts the refracted ray by
atan(0.2) (Snell, n = 1.333), 0.2 of the depth."""


@dataclass(frozen=True)
class ReceiverGrid:
    """A horizontal rectangle of square bins: row i along y, column j along x, bin (i, j) covers
    [origin + j res, origin + (j + 1) res) in x (likewise y). ``periodic``: the receiver is exactly one tile of a
    periodic surface and light wraps around; otherwise light outside is dropped."""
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

    @property
    def size(self) -> tuple[float, float]:
        """(extent along x, extent along y), m."""
        return self.shape[1] * float(self.resolution), self.shape[0] * float(self.resolution)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x (cols,) and y (rows,) of the bin centres, float64."""
        return PatchGeometry(tuple(map(float, self.origin)), float(self.resolution),
                             tuple(map(int, self.shape))).cell_centres()

    @classmethod
    def covering(cls, geometry: PatchGeometry, periodic: bool, bins: int | None = None) -> "ReceiverGrid":
        """The receiver over a surface's patch: square bins, ``bins`` along its longer side (default: the patch's
        own cells)."""
        rows, cols = geometry.shape
        if bins is None:
            return cls(geometry.origin, geometry.resolution, (rows, cols), periodic)
        bins = int(bins)
        if bins < 1:
            raise ValueError(f"bins must be >= 1, got {bins}")
        size_x, size_y = geometry.size
        res = max(size_x, size_y) / bins
        shape = (max(1, round(size_y / res)), max(1, round(size_x / res)))
        if periodic and (abs(shape[0] * res - size_y) > 1e-9 * size_y or abs(shape[1] * res - size_x) > 1e-9 * size_x):
            raise ValueError(f"a periodic receiver must tile the patch {geometry.size} exactly with square bins")
        return cls(geometry.origin, res, shape, periodic)


def _vertex_hits(x, y, z, nx, ny, nz, i0, j0, ni, nj, period_x, period_y, sx, sy, sz, n_water, fresnel,
                 plane_z, ox, oy, inv_res, lo_x, hi_x, lo_y, hi_y, px, py, pz, hx, hy, tr, ok):
    """Window vertices (ni + 1, nj + 1) from grid index (i0 + a, j0 + b), wrapped with a period shift when the
    surface is periodic (period > 0): position, hit in receiver bins (clamped), transmittance, usable.
    Returns (non-finite inputs, non-unit normals)."""
    rows, cols = x.shape
    eta = 1.0 / n_water
    eta2 = eta * eta
    col = np.empty(nj + 1, np.int64)
    col_shift = np.empty(nj + 1)
    for b in range(nj + 1):
        col[b] = (j0 + b) % cols
        col_shift[b] = ((j0 + b) // cols) * period_x
    bad = np.zeros((ni + 1, 2), np.int64)
    for a in nb.prange(ni + 1):
        gi = (i0 + a) % rows
        shift_y = ((i0 + a) // rows) * period_y
        for b in range(nj + 1):
            gj = col[b]
            shift_x = col_shift[b]
            qx = np.float64(x[gi, gj]) + shift_x
            qy = np.float64(y[gi, gj]) + shift_y
            qz = np.float64(z[gi, gj])
            mx, my, mz = np.float64(nx[gi, gj]), np.float64(ny[gi, gj]), np.float64(nz[gi, gj])
            finite = (math.isfinite(qx) and math.isfinite(qy) and math.isfinite(qz) and math.isfinite(mx)
                      and math.isfinite(my) and math.isfinite(mz))
            unit = abs(mx * mx + my * my + mz * mz - 1.0) <= 2.0 * UNIT_TOLERANCE
            bad[a, 0] += not finite
            bad[a, 1] += finite and not unit
            c = -(sx * mx + sy * my + sz * mz)
            k = 1.0 - eta2 * (1.0 - c * c)            # cos^2 of the transmission angle
            cos_t = math.sqrt(max(k, 0.0))
            f = eta * c - cos_t                       # t = eta s + (eta c - cos_t) n (fresnel.refract_one)
            tx = eta * sx + f * mx
            ty = eta * sy + f * my
            tz = eta * sz + f * mz
            good = finite and unit and c > 0.0 and mz > 0.0 and qz > plane_z and k >= 0.0 and tz < 0.0
            lam = (plane_z - qz) / tz if good else 0.0
            fx = min(max((qx + lam * tx - ox) * inv_res, lo_x), hi_x)
            fy = min(max((qy + lam * ty - oy) * inv_res, lo_y), hi_y)
            px[a, b], py[a, b], pz[a, b] = qx, qy, qz
            hx[a, b], hy[a, b] = fx, fy
            if fresnel and good:
                rs, rp = rs_rp_cos(c, cos_t, 1.0, n_water)
                tr[a, b] = 1.0 - 0.5 * (rs + rp)
            else:
                tr[a, b] = 1.0
            ok[a, b] = good
    return bad[:, 0].sum(), bad[:, 1].sum()


@nb.njit(inline="always", **JIT)
def _walk(buf, x0, y0, x1, y1, d):
    """One piece of an edge, inside the buffer's rows, through the bins it crosses (a grid walk, Amanatides & Woo
    1987): in each bin the piece adds d times its share of the row height, split between its bin and the next by
    its mean x (the area right of a straight piece within one bin). Pieces left of the buffer (x < 0) put it all in
    column 0, pieces right of it nothing."""
    width = buf.shape[1] - 1
    ex, ey = x1 - x0, y1 - y0
    k = int(math.floor(x0))
    r = int(math.floor(y0))
    step_x = 1 if ex > 0.0 else -1
    step_y = 1 if ey > 0.0 else -1
    inf = 1e300
    dt_x = abs(1.0 / ex) if ex != 0.0 else inf
    dt_y = abs(1.0 / ey) if ey != 0.0 else inf
    next_x = ((k + 1.0 - x0) if ex > 0.0 else (x0 - k)) * dt_x if ex != 0.0 else inf
    next_y = ((r + 1.0 - y0) if ey > 0.0 else (y0 - r)) * dt_y if ey != 0.0 else inf
    t = 0.0
    rows = buf.shape[0]
    while t < 1.0:
        t_end = min(next_x, next_y, 1.0)
        if 0 <= r < rows:
            share = d * (t_end - t) * ey
            if k < 0:
                buf[r, 0] += share
            elif k < width:
                part = share * (k + 1.0 - (x0 + 0.5 * (t + t_end) * ex))
                buf[r, k] += part
                buf[r, k + 1] += share - part
        t = t_end
        if next_x <= next_y:
            k += step_x
            next_x += dt_x
        else:
            r += step_y
            next_y += dt_y


@nb.njit(inline="always", **JIT)
def _edge(buf, xa, ya, xb, yb, w):
    """Add w times the area right of the edge (xa, ya) -> (xb, yb) in each row it crosses, as differences along
    the row (a downward edge adds, an upward one subtracts: a counter-clockwise polygon sums to +w inside)."""
    if ya == yb or w == 0.0:
        return
    rows = float(buf.shape[0])
    width = float(buf.shape[1] - 1)
    # clip to the buffer's rows (parametrically), then split at x = 0 and x = width: outside pieces become
    # vertical, off the buffer's sides (their rows still count, their columns do not)
    ta = max(0.0, (0.0 - ya) / (yb - ya)) if ya < 0.0 or yb < 0.0 else 0.0
    tb = min(1.0, (rows - ya) / (yb - ya)) if ya > rows or yb > rows else 1.0
    if ya < 0.0 and yb < 0.0 or ya > rows and yb > rows or ta >= tb:
        return
    x0, y0 = xa + ta * (xb - xa), ya + ta * (yb - ya)
    x1, y1 = xa + tb * (xb - xa), ya + tb * (yb - ya)
    d = -w   # share = d * dy: an edge going down (dy < 0) adds w per unit of height
    c1 = (0.0 - x0) / (x1 - x0) if (x0 < 0.0) != (x1 < 0.0) else 2.0
    c2 = (width - x0) / (x1 - x0) if (x0 > width) != (x1 > width) else 2.0
    if c2 < c1:
        c1, c2 = c2, c1
    s0 = 0.0
    for s1 in (c1, c2, 1.0):
        if s1 > 1.0 or s1 <= s0:
            continue
        px0, py0 = x0 + s0 * (x1 - x0), y0 + s0 * (y1 - y0)
        px1, py1 = x0 + s1 * (x1 - x0), y0 + s1 * (y1 - y0)
        s0 = s1
        mid = 0.5 * (px0 + px1)
        if mid > width:
            continue
        if mid < 0.0:
            px0 = px1 = -0.5
        _walk(buf, px0, py0, px1, py1, d)


@nb.njit(**JIT)
def _densities(px, py, pz, hx, hy, tr, ok, sx, sy, sz, flux_scale, lower, upper, focused, a0, a1):
    """Relative irradiance of each triangle's footprint (negative where it is inverted: a fold), cell rows
    [a0, a1): lower (a, b) (a, b+1) (a+1, b+1), upper (a, b) (a+1, b+1) (a+1, b); a focused triangle (area <
    POINT_AREA) has density 0 and its flux in ``focused`` (a, b, lower/upper), to be deposited whole. Branch-free
    per cell, so the loop vectorises."""
    nj = px.shape[1] - 1
    for a in range(a0, a1):
        for b in range(nj):
            # corners p00 (a, b), p01 (a, b+1), p11 (a+1, b+1), p10 (a+1, b)
            ux, uy, uz = px[a, b + 1] - px[a, b], py[a, b + 1] - py[a, b], pz[a, b + 1] - pz[a, b]
            vx, vy, vz = px[a + 1, b + 1] - px[a, b], py[a + 1, b + 1] - py[a, b], pz[a + 1, b + 1] - pz[a, b]
            wx, wy, wz = px[a + 1, b] - px[a, b], py[a + 1, b] - py[a, b], pz[a + 1, b] - pz[a, b]
            # area projected onto the plane normal to the sun, -s . (u x v) / 2 (> 0: facing the sun)
            lit_l = -(sx * (uy * vz - uz * vy) + sy * (uz * vx - ux * vz) + sz * (ux * vy - uy * vx)) * 0.5
            lit_u = -(sx * (vy * wz - vz * wy) + sy * (vz * wx - vx * wz) + sz * (vx * wy - vy * wx)) * 0.5
            h00x, h00y = hx[a, b], hy[a, b]
            ex1, ey1 = hx[a, b + 1] - h00x, hy[a, b + 1] - h00y
            ex2, ey2 = hx[a + 1, b + 1] - h00x, hy[a + 1, b + 1] - h00y
            ex3, ey3 = hx[a + 1, b] - h00x, hy[a + 1, b] - h00y
            area_l = 0.5 * (ex1 * ey2 - ey1 * ex2)
            area_u = 0.5 * (ex2 * ey3 - ey2 * ex3)
            t00, t01, t11, t10 = tr[a, b], tr[a, b + 1], tr[a + 1, b + 1], tr[a + 1, b]
            good_l = ok[a, b] & ok[a, b + 1] & ok[a + 1, b + 1] & (lit_l > 0.0)
            good_u = ok[a, b] & ok[a + 1, b + 1] & ok[a + 1, b] & (lit_u > 0.0)
            flux_l = lit_l * flux_scale * (t00 + t01 + t11) * (1.0 / 3.0) if good_l else 0.0
            flux_u = lit_u * flux_scale * (t00 + t11 + t10) * (1.0 / 3.0) if good_u else 0.0
            wide_l = abs(area_l) >= POINT_AREA
            wide_u = abs(area_u) >= POINT_AREA
            # an unfolded cell (both triangles lit, the same way round) spreads its flux evenly over its whole
            # refracted quad: its diagonal then carries no density step and is skipped (a third of the edges)
            quad = good_l & good_u & wide_l & wide_u & (area_l * area_u > 0.0)
            rho_quad = (flux_l + flux_u) / (area_l + area_u) if quad else 0.0
            lower[a, b] = rho_quad if quad else (flux_l / area_l if wide_l else 0.0)
            upper[a, b] = rho_quad if quad else (flux_u / area_u if wide_u else 0.0)
            focused[a, b, 0] = 0.0 if wide_l else flux_l
            focused[a, b, 1] = 0.0 if wide_u else flux_u


@nb.njit(**JIT)
def _deposit_focused(hx, hy, focused, off_x, off_y, buf, a0, a1):
    """Triangles smaller than POINT_AREA: their whole flux into the bin of their centroid."""
    nj = hx.shape[1] - 1
    for a in range(a0, a1):
        for b in range(nj):
            for up in range(2):
                flux = focused[a, b, up]
                if flux == 0.0:
                    continue
                if up:
                    cx = (hx[a, b] + hx[a + 1, b + 1] + hx[a + 1, b]) / 3.0 + off_x
                    cy = (hy[a, b] + hy[a + 1, b + 1] + hy[a + 1, b]) / 3.0 + off_y
                else:
                    cx = (hx[a, b] + hx[a, b + 1] + hx[a + 1, b + 1]) / 3.0 + off_x
                    cy = (hy[a, b] + hy[a, b + 1] + hy[a + 1, b + 1]) / 3.0 + off_y
                if 0.0 <= cy < buf.shape[0] and 0.0 <= cx < buf.shape[1] - 1:
                    r, k = int(cy), int(cx)
                    buf[r, k] += flux
                    buf[r, k + 1] -= flux


def _rasterise(px, py, pz, hx, hy, tr, ok, sx, sy, sz, flux_scale, off_x, off_y, chunks, bufs):
    """All triangles of the window into per-chunk difference buffers (numba has no atomics)."""
    ni = px.shape[0] - 1
    nj = px.shape[1] - 1
    lower = np.empty((ni, nj))
    upper = np.empty((ni, nj))
    focused = np.empty((ni, nj, 2))
    for k in nb.prange(chunks):
        a0, a1 = k * ni // chunks, (k + 1) * ni // chunks
        _densities(px, py, pz, hx, hy, tr, ok, sx, sy, sz, flux_scale, lower, upper, focused, a0, a1)
        _deposit_focused(hx, hy, focused, off_x, off_y, bufs[k], a0, a1)
    for k in nb.prange(chunks):
        buf = bufs[k]
        a_end = (k + 1) * ni // chunks
        for a in range(k * ni // chunks, a_end + (1 if k == chunks - 1 else 0)):
            for b in range(nj + 1):
                xa, ya = hx[a, b] + off_x, hy[a, b] + off_y
                if b < nj:   # (a, b) -> (a, b+1): lower of cell (a, b), upper of cell (a-1, b) reversed
                    w = (lower[a, b] if a < ni else 0.0) - (upper[a - 1, b] if a > 0 else 0.0)
                    _edge(buf, xa, ya, hx[a, b + 1] + off_x, hy[a, b + 1] + off_y, w)
                if a < ni:   # (a, b) -> (a+1, b): lower of cell (a, b-1), upper of cell (a, b) reversed
                    w = (lower[a, b - 1] if b > 0 else 0.0) - (upper[a, b] if b < nj else 0.0)
                    _edge(buf, xa, ya, hx[a + 1, b] + off_x, hy[a + 1, b] + off_y, w)
                    if b < nj and upper[a, b] != lower[a, b]:   # diagonal (a, b) -> (a+1, b+1)
                        _edge(buf, xa, ya, hx[a + 1, b + 1] + off_x, hy[a + 1, b + 1] + off_y,
                              upper[a, b] - lower[a, b])


def _resolve(bufs, off_r, off_c, periodic, out):
    """Sum the chunk buffers, prefix-sum each row, and add (wrapped when periodic) into out."""
    rows, cols = out.shape
    chunks, brows, bcols = bufs.shape
    width = bcols - 1
    for r in nb.prange(brows):
        i = r - off_r
        if periodic:
            i %= rows
        elif i < 0 or i >= rows:
            continue
        acc = 0.0
        j = (-off_c) % cols if periodic else -off_c   # the output column of buffer column 0, stepped along
        for c in range(width):
            for k in range(chunks):
                acc += bufs[k, r, c]
            if 0 <= j < cols:
                out[i, j] += acc
            j += 1
            if periodic and j == cols:
                j = 0


class _Builds:
    """A kernel's serial and parallel builds (prange is range in the serial one; the serial build is a twin under
    its own name, so the two do not share one cache entry); ``pick(parallel)``."""

    def __init__(self, kernel):
        self.serial = nb.njit(**JIT)(serial_twin(kernel))
        self.parallel = nb.njit(parallel=True, **JIT)(kernel)

    def pick(self, parallel: bool):
        return self.parallel if parallel else self.serial


_VERTEX_HITS, _RASTERISE, _RESOLVE = _Builds(_vertex_hits), _Builds(_rasterise), _Builds(_resolve)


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


def flat_water_ray(sun_direction, n_water: float = WATER_REFRACTIVE_INDEX) -> np.ndarray:
    """The sun's direction under flat water (Snell), unit, z < 0."""
    sx, sy, sz = _sun(sun_direction)
    _, n_water = check_indices(1.0, n_water)
    eta = 1.0 / n_water
    c = -sz
    cos_t = math.sqrt(1.0 - eta * eta * (1.0 - c * c))
    return np.array([eta * sx, eta * sy, eta * sz + (eta * c - cos_t)])


def _source_window(grid_shape, origin, res, periodic_surface, receiver, plane_z, level, ray):
    """Cells (i0, j0, ni, nj) whose light can reach the receiver: all of a non-periodic grid, one tile of a
    periodic one, or a window above a receiver smaller than the surface."""
    rows, cols = grid_shape
    if receiver.periodic:
        return 0, 0, rows, cols
    depth = max(level - plane_z, 0.0)
    back = depth / abs(ray[2])
    rx, ry = receiver.origin
    sx, sy = receiver.size
    margin = SOURCE_MARGIN * depth + 2.0 * res
    x0, x1 = rx - ray[0] * back - margin, rx + sx - ray[0] * back + margin
    y0, y1 = ry - ray[1] * back - margin, ry + sy - ray[1] * back + margin
    j0, j1 = math.floor((x0 - origin[0]) / res), math.ceil((x1 - origin[0]) / res)
    i0, i1 = math.floor((y0 - origin[1]) / res), math.ceil((y1 - origin[1]) / res)
    if periodic_surface:
        if j1 - j0 > cols:
            j0, j1 = (j0 + j1 - cols) // 2, (j0 + j1 - cols) // 2 + cols
        if i1 - i0 > rows:
            i0, i1 = (i0 + i1 - rows) // 2, (i0 + i1 - rows) // 2 + rows
        return i0, j0, i1 - i0, j1 - j0
    i0, j0 = max(i0, 0), max(j0, 0)
    i1, j1 = min(i1, rows - 1), min(j1, cols - 1)
    return i0, j0, max(i1 - i0, 0), max(j1 - j0, 0)


def _caustics(x, y, z, nx, ny, nz, origin, res, period, sun_direction, plane_z, receiver, fresnel, n_water):
    if not isinstance(receiver, ReceiverGrid):
        raise ValueError(f"receiver must be a ReceiverGrid, got {type(receiver).__name__}")
    sx, sy, sz = _sun(sun_direction)
    _, n_water = check_indices(1.0, n_water)
    plane_z = float(plane_z)
    if not math.isfinite(plane_z):
        raise ValueError(f"plane_z must be finite, got {plane_z}")
    if x.size > MAX_SAMPLE_POINTS:
        raise ValueError(f"too many surface points: {x.size} > {MAX_SAMPLE_POINTS}")
    rows, cols = map(int, receiver.shape)
    out = np.zeros((rows, cols), np.float32)
    if x.ndim != 2 or min(x.shape) < 2:
        raise ValueError(f"the surface must be a grid of at least 2 x 2 points, got shape {x.shape}")
    if receiver.periodic:
        size = receiver.size
        if period is None or any(abs(p - s) > 1e-6 * s for p, s in zip(period, size)):
            raise ValueError(f"a periodic receiver must be exactly the surface's tile: receiver {size} m, "
                             f"surface tile {period}")
    zmax = float(np.max(z))
    if math.isfinite(zmax) and plane_z >= zmax:
        raise ValueError(f"the receiver plane z = {plane_z} is not below the water surface (highest point "
                         f"{zmax}): no light can reach it from above")
    level = float(np.mean(z, dtype=np.float64)) if math.isfinite(zmax) else 0.0
    ray = flat_water_ray((sx, sy, sz), n_water)
    i0, j0, ni, nj = _source_window(x.shape, origin, res, period is not None, receiver, plane_z, level, ray)
    if ni < 1 or nj < 1:
        return out
    rx, ry = map(float, receiver.origin)
    inv_res = 1.0 / float(receiver.resolution)
    # hits beyond a receiver tile on either side are clamped there (a periodic buffer spans at most 3 tiles)
    far_x, far_y = (float(cols), float(rows)) if receiver.periodic else (FAR_BINS, FAR_BINS)
    shape = (ni + 1, nj + 1)
    px, py, pz, hx, hy, tr = (np.empty(shape) for _ in range(6))
    ok = np.empty(shape, np.bool_)
    px_, py_ = (float(period[0]), float(period[1])) if period is not None else (0.0, 0.0)
    parallel = ni * nj >= PARALLEL_FROM_CELLS
    bad_value, bad_normal = _VERTEX_HITS.pick(parallel)(
        x, y, z, nx, ny, nz, i0, j0, ni, nj, px_, py_, sx, sy, sz, n_water, bool(fresnel), plane_z, rx, ry, inv_res,
        -far_x, cols + far_x, -far_y, rows + far_y, px, py, pz, hx, hy, tr, ok)
    if bad_value:
        raise ValueError(f"{bad_value} surface points or normals are not finite (NaN or inf)")
    if bad_normal:
        raise ValueError(f"{bad_normal} normals are not unit vectors (|n| off by more than {UNIT_TOLERANCE})")
    if not ok.any():
        return out
    if receiver.periodic:
        lo_c, hi_c = math.floor(hx[ok].min()), math.ceil(hx[ok].max())
        lo_r, hi_r = math.floor(hy[ok].min()), math.ceil(hy[ok].max())
    else:
        lo_c, hi_c, lo_r, hi_r = 0, cols, 0, rows
    chunks = max(1, min(nb.get_num_threads(), ni // 16)) if parallel else 1
    bufs = np.zeros((chunks, hi_r - lo_r, hi_c - lo_c + 1))
    flux_scale = inv_res * inv_res / abs(sz)    # relative to flat water: E0 |s_z| per bin area
    _RASTERISE.pick(parallel)(px, py, pz, hx, hy, tr, ok, sx, sy, sz, flux_scale, float(-lo_c), float(-lo_r),
                              chunks, bufs)
    _RESOLVE.pick(parallel)(bufs, -lo_r, -lo_c, bool(receiver.periodic), out)
    return np.maximum(out, 0.0, out=out)   # unlit bins: the prefix sums cancel to +-1e-15, not always 0


def caustics_on_plane(points, normals, sun_direction, plane_z: float, receiver: ReceiverGrid,
                      fresnel: bool = True, n_water: float = WATER_REFRACTIVE_INDEX, period=None) -> np.ndarray:
    """Irradiance on the plane z = plane_z relative to flat water without Fresnel loss, float32 (rows, cols) of
    ``receiver``.

    points, normals: (rows, cols, 3) displaced surface grid points (cell (i, j) has corners (i, j), (i, j+1),
    (i+1, j+1), (i+1, j)) and their unit upward normals; sun_direction: unit vector from the sun, z < 0;
    fresnel: weight by the air-to-water transmittance; period: (Lx, Ly) when the grid is one tile of a periodic
    surface (point (i, j + cols) is point (i, j) shifted by Lx); a periodic receiver must be that tile. Raises
    ValueError on bad input or a plane not below the highest surface point."""
    p = np.asarray(points, dtype=np.float32)
    m = np.asarray(normals, dtype=np.float32)
    if p.ndim != 3 or p.shape[-1] != 3:
        raise ValueError(f"points must have shape (rows, cols, 3), got {p.shape}")
    if m.shape != p.shape:
        raise ValueError(f"normals must have the shape of points {p.shape}, got {m.shape}")
    if period is not None:
        period = tuple(float(v) for v in period)
        if len(period) != 2 or not all(math.isfinite(v) and v > 0.0 for v in period):
            raise ValueError(f"period must be two finite lengths > 0, got {period}")
    origin = (float(p[0, 0, 0]), float(p[0, 0, 1]))
    res = float(np.hypot(*(p[min(1, p.shape[0] - 1), min(1, p.shape[1] - 1), :2] - p[0, 0, :2]))) / math.sqrt(2.0)
    return _caustics(*(np.ascontiguousarray(p[..., k]) for k in range(3)),
                     *(np.ascontiguousarray(m[..., k]) for k in range(3)), origin, max(res, 1e-12), period,
                     sun_direction, plane_z, receiver, fresnel, n_water)


def caustics_from_grid(grid: SurfaceGrid, sun_direction, plane_z: float, receiver: ReceiverGrid,
                       fresnel: bool = True, n_water: float = WATER_REFRACTIVE_INDEX,
                       periodic: bool = False) -> np.ndarray:
    """``caustics_on_plane`` of a SurfaceGrid; ``periodic``: the grid is one tile of a periodic surface (an FFT
    ocean). A receiver smaller than the grid uses only the cells above it (``SOURCE_MARGIN``)."""
    if not isinstance(grid, SurfaceGrid):
        raise ValueError(f"grid must be a SurfaceGrid, got {type(grid).__name__}")
    arrays = [np.ascontiguousarray(a, dtype=np.float32)
              for a in (grid.x, grid.y, grid.z, grid.normal_x, grid.normal_y, grid.normal_z)]
    if any(a.shape != arrays[0].shape or a.ndim != 2 for a in arrays):
        raise ValueError(f"grid arrays must share one (rows, cols) shape, got {[a.shape for a in arrays]}")
    rows, cols = arrays[0].shape
    res = float(grid.resolution)
    # the grid's points sit at cell centres: the window's origin is the first centre
    origin = (float(grid.origin[0]) + 0.5 * res, float(grid.origin[1]) + 0.5 * res)
    period = (cols * res, rows * res) if periodic else None
    return _caustics(*arrays, origin, res, period, sun_direction, plane_z, receiver, fresnel, n_water)
