"""The water surface of the particle fluid: what a viewer or a sensor sees instead of the particles.

3D: a triangle mesh of the fluid's boundary from splashsurf (Loeschner, Boettcher, Jeske & Bender 2023, "Weighted
Laplacian Smoothing for Surface Reconstruction of Particle-based Fluids"; its Python bindings ``pysplashsurf``):
marching cubes on the SPH-interpolated colour field at ISO_3D x rest density, smoothing length SMOOTHING x the
particle radius, cubes of CUBE_SIZE radii, with its weighted Laplacian mesh smoothing.
2D (the x-z plane): the iso-line c = 1/2 of the colour field c(x) = sum_j V W(x - x_j) (poly6, support h = 2
spacings as the solvers, V normalised so that c = 1 inside the rest lattice): the boundary of a half space of
particles lies where c = 1/2, half a spacing beyond the last particle centres. Marching squares on a grid of
spacing / 2 cells, each segment oriented with the water on its left (counter-clockwise around the water), so the
enclosed area is Green's sum 1/2 sum (x_p z_q - x_q z_p) without chaining the segments; the published mesh is the
line extruded one spacing in y (the slice a 2D particle stands for).
Both give a height map, the top of the water over each column (NaN where there is none), for users that treat the
tank as a height field.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.particles.kernels import JIT

ISO_2D = 0.5
ISO_3D = 0.6
"""splashsurf's usual threshold (its README's examples use 0.6): a little inside the half-space boundary."""
SMOOTHING = 2.0
"""splashsurf smoothing length in particle radii: its kernel's compact support is 2 x this = 2 spacings, the
solvers' own support."""
CUBE_SIZE = 0.75
"""splashsurf marching-cubes cells in particle radii: 1 radius runs 1.7x faster but its block and settled tank at
2 cm spacing enclose 2.8 % and 3.6 % too little (0.75: 2.1 % and 2.3 %)."""
MESH_SMOOTHING_ITERS = 15
MAX_GRID_NODES = 4_000_000
"""The 2D colour field's grid is coarsened to stay below this (particles thrown far up would otherwise make it
allocate without bound)."""


@dataclass(frozen=True)
class ParticleSurface:
    """World frame, z up. ``vertices`` (V, 3) float32 and ``triangles`` (T, 3) uint32 (normals out of the water,
    counter-clockwise seen from outside); ``heights`` (rows along y, columns along x) float32, the top of the water
    in each cell of ``resolution`` whose minimum corner is ``origin`` (NaN: no water; 2D: at the cell's centre, 3D:
    the highest mesh vertex over the cell); ``enclosed``
    the volume the mesh encloses (m^3; 2D: the area of the x-z section, m^2); ``segments`` (2D, (S, 2, 3)) the
    iso-line."""
    vertices: np.ndarray
    triangles: np.ndarray
    heights: np.ndarray
    origin: tuple[float, float]
    resolution: float
    enclosed: float
    segments: np.ndarray | None = None


def reconstruct(positions: np.ndarray, spacing: float, dimensions: int, origin=(0.0, 0.0, 0.0),
                tank_length: float | None = None, tank_width: float | None = None) -> ParticleSurface:
    """The surface of the fluid particles at ``positions`` ((n, 3) world, as ParticleFluid.positions), initial
    particle ``spacing`` (m). The height map covers the tank (``origin``, ``tank_length``, ``tank_width``) or, when
    they are not given, the particles."""
    positions = np.asarray(positions, dtype=np.float64)
    spacing = float(spacing)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise ValueError(f"positions must be (n, 3), got {positions.shape}")
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise ValueError(f"spacing must be finite and > 0, got {spacing}")
    if dimensions not in (2, 3):
        raise ValueError(f"dimensions must be 2 or 3, got {dimensions}")
    if dimensions == 2:
        return _surface_2d(positions, spacing, origin, tank_length)
    return _surface_3d(positions, spacing, origin, tank_length, tank_width)


# --- 2D -------------------------------------------------------------------------------------------------

def _lattice_volume(spacing: float, h: float, dim: int, coefficient: float) -> float:
    """V such that sum_lattice V W = 1 at a lattice site (poly6, support h)."""
    k = int(math.ceil(h / spacing))
    r = np.arange(-k, k + 1) * spacing
    r2 = sum(g * g for g in np.meshgrid(*([r] * dim), indexing="ij"))
    return 1.0 / float(np.where(r2 < h * h, coefficient * (h * h - r2) ** 3, 0.0).sum())


@nb.njit(**JIT)
def _colour_field_2d(px, pz, x0, z0, cell, h, weight, out):
    """out[i, j] += weight (h^2 - r^2)^3 at the nodes (x0 + j cell, z0 + i cell) within h of each particle."""
    nz, nx = out.shape
    h2 = h * h
    reach = int(h / cell) + 1
    for p in range(px.size):
        fj = int((px[p] - x0) / cell)
        fi = int((pz[p] - z0) / cell)
        for i in range(max(fi - reach, 0), min(fi + reach + 2, nz)):
            dz = z0 + i * cell - pz[p]
            for j in range(max(fj - reach, 0), min(fj + reach + 2, nx)):
                dx = x0 + j * cell - px[p]
                r2 = dx * dx + dz * dz
                if r2 < h2:
                    q = h2 - r2
                    out[i, j] += weight * q * q * q


@nb.njit(**JIT)
def _edge_crossing(fa, fb, ux, uz, vx, vz, ex, ez, m):
    """Where the field crosses 0 along the cell edge from (ux, uz) (value fa) to (vx, vz) (fb), stored at ex[m],
    ez[m] (cell units) when it does; returns the new count."""
    if (fa > 0) == (fb > 0):
        return m
    t = fa / (fa - fb)
    ex[m] = ux + t * (vx - ux)
    ez[m] = uz + t * (vz - uz)
    return m + 1


@nb.njit(**JIT)
def _segment_count(c, iso):
    """How many segments _marching_squares makes: 1 per cell the iso-line crosses, 2 for a saddle."""
    nz, nx = c.shape
    n = 0
    for i in range(nz - 1):
        for j in range(nx - 1):
            corners = (c[i, j] > iso) + (c[i, j + 1] > iso) + (c[i + 1, j + 1] > iso) + (c[i + 1, j] > iso)
            if corners == 0 or corners == 4:
                continue
            saddle = corners == 2 and (c[i, j] > iso) == (c[i + 1, j + 1] > iso)
            n += 2 if saddle else 1
    return n


@nb.njit(**JIT)
def _marching_squares(c, iso, x0, z0, cell, out):
    """The iso-line of c (nodes (x0 + j cell, z0 + i cell)) as segments out[k] = (xp, zp, xq, zq), each with the
    side c > iso on its left; returns how many (out holds _segment_count(c, iso))."""
    nz, nx = c.shape
    n = 0
    ex = np.empty(4)
    ez = np.empty(4)
    for i in range(nz - 1):
        for j in range(nx - 1):
            a = c[i, j] - iso            # (0, 0)
            b = c[i, j + 1] - iso        # (1, 0)
            d = c[i + 1, j + 1] - iso    # (1, 1)
            e = c[i + 1, j] - iso        # (0, 1)
            if (a > 0) == (b > 0) and (b > 0) == (d > 0) and (d > 0) == (e > 0):
                continue
            # crossings on the edges bottom (a-b), right (b-d), top (e-d), left (a-e), in cell units
            m = _edge_crossing(a, b, 0.0, 0.0, 1.0, 0.0, ex, ez, 0)
            m = _edge_crossing(b, d, 1.0, 0.0, 1.0, 1.0, ex, ez, m)
            m = _edge_crossing(e, d, 0.0, 1.0, 1.0, 1.0, ex, ez, m)
            m = _edge_crossing(a, e, 0.0, 0.0, 0.0, 1.0, ex, ez, m)
            pairs = 1
            order0, order1, order2, order3 = 0, 1, 2, 3
            if m == 4:   # saddle: the centre's value decides which corners the water joins
                pairs = 2
                centre = 0.25 * (a + b + d + e)
                if (centre > 0) == (a > 0):
                    order0, order1, order2, order3 = 0, 1, 2, 3   # cut off the b and e corners
                else:
                    order0, order1, order2, order3 = 0, 3, 1, 2   # cut off the a and d corners
            for k in range(pairs):
                s0 = order0 if k == 0 else order2
                s1 = order1 if k == 0 else order3
                ux, uz = ex[s0], ez[s0]
                vx, vz = ex[s1], ez[s1]
                # the bilinear field's gradient at the segment's middle decides its direction
                mu, mv = 0.5 * (ux + vx), 0.5 * (uz + vz)
                gu = (b - a) * (1.0 - mv) + (d - e) * mv
                gv = (e - a) * (1.0 - mu) + (d - b) * mu
                # left normal of (v - u) is (-(vz - uz), vx - ux): it must point up the gradient
                if -(vz - uz) * gu + (vx - ux) * gv < 0.0:
                    ux, uz, vx, vz = vx, vz, ux, uz
                out[n, 0] = x0 + (j + ux) * cell
                out[n, 1] = z0 + (i + uz) * cell
                out[n, 2] = x0 + (j + vx) * cell
                out[n, 3] = z0 + (i + vz) * cell
                n += 1
    return n


@nb.njit(**JIT)
def _column_tops(c, iso, z0, cell, out):
    """The highest z in each column j of c where c falls through iso going up (NaN where c < iso throughout)."""
    nz, nx = c.shape
    for j in range(nx):
        out[j] = np.nan
        for i in range(nz - 1, 0, -1):
            if c[i - 1, j] > iso >= c[i, j]:
                out[j] = z0 + (i - 1 + (c[i - 1, j] - iso) / (c[i - 1, j] - c[i, j])) * cell
                break


def _cluster_outline(px, pz, spacing, h, weight):
    """One cluster's iso-line on its own grid: (segments (S, 4), grid x of the nodes, their column tops)."""
    pad = h + spacing
    x_lo, x_hi = float(px.min()) - pad, float(px.max()) + pad
    z_lo, z_hi = float(pz.min()) - pad, float(pz.max()) + pad
    cell = 0.5 * spacing
    while (x_hi - x_lo) * (z_hi - z_lo) / cell ** 2 > MAX_GRID_NODES:
        cell *= 2.0
    nx, nz = int(math.ceil((x_hi - x_lo) / cell)) + 1, int(math.ceil((z_hi - z_lo) / cell)) + 1
    field = np.zeros((nz, nx))
    _colour_field_2d(px, pz, x_lo, z_lo, cell, h, weight, field)
    raw = np.empty((_segment_count(field, ISO_2D), 4))   # counted first: the grid may hold millions of cells
    count = _marching_squares(field, ISO_2D, x_lo, z_lo, cell, raw) if len(raw) else 0
    tops = np.empty(nx)
    _column_tops(field, ISO_2D, z_lo, cell, tops)
    return raw[:count], x_lo + np.arange(nx) * cell, tops


def _surface_2d(positions, spacing, origin, tank_length) -> ParticleSurface:
    h = 2.0 * spacing
    coefficient = 4.0 / (math.pi * h ** 8)                    # 2D poly6 (kernels.py)
    weight = _lattice_volume(spacing, h, 2, coefficient) * coefficient
    px, pz = positions[:, 0], positions[:, 2]
    y = float(origin[1])
    # Particles more than two kernel radii apart in height share no field: each such layer gets a grid of its
    # own, so a few particles thrown far up neither enlarge nor coarsen the water's grid. A lone particle's field
    # peaks at 1/pi < 1/2: it makes no outline and needs no grid.
    order = np.argsort(pz, kind="stable")
    layers = [k for k in np.split(order, np.flatnonzero(np.diff(pz[order]) > 2.0 * h) + 1) if len(k) > 1]
    outlines = [_cluster_outline(px[k], pz[k], spacing, h, weight) for k in layers]
    seg = np.concatenate([o[0] for o in outlines]) if outlines else np.zeros((0, 4))
    count = len(seg)
    enclosed = 0.5 * float((seg[:, 0] * seg[:, 3] - seg[:, 2] * seg[:, 1]).sum())
    segments = np.zeros((count, 2, 3), np.float32)
    segments[:, :, 0] = seg[:, [0, 2]]
    segments[:, :, 1] = y
    segments[:, :, 2] = seg[:, [1, 3]]
    # the line extruded +-spacing/2 in y: four vertices and two triangles per segment, normals out of the water
    # (the segment's right side)
    vertices = np.repeat(segments, 2, axis=1)                 # p, p, q, q
    vertices[:, [0, 3], 1] = y - 0.5 * spacing
    vertices[:, [1, 2], 1] = y + 0.5 * spacing
    vertices = vertices[:, [0, 3, 2, 1]].reshape(-1, 3)        # p-, q-, q+, p+
    base = (np.arange(count, dtype=np.uint32) * 4)[:, None]
    triangles = np.concatenate([base + np.array([0, 2, 1], np.uint32), base + np.array([0, 3, 2], np.uint32)])
    # height map: columns of one spacing over the tank (or the particles), the highest layer's top crossing at the
    # grid node nearest each column's centre
    if tank_length is not None:
        x_start, length = float(origin[0]), float(tank_length)
    elif len(px):
        x_start, length = float(px.min()), float(px.max() - px.min()) + spacing
    else:
        x_start, length = float(origin[0]), spacing
    columns = max(1, int(round(length / spacing)))
    centres = x_start + (np.arange(columns) + 0.5) * spacing
    heights = np.full(columns, -np.inf)
    for _, grid_x, tops in outlines:
        cell = grid_x[1] - grid_x[0] if len(grid_x) > 1 else spacing
        node = np.rint((centres - grid_x[0]) / cell).astype(np.int64)
        inside = (node >= 0) & (node < len(grid_x))
        found = np.where(inside, tops[np.clip(node, 0, len(grid_x) - 1)], np.nan)
        heights = np.where(np.isfinite(found), np.maximum(heights, found), heights)
    heights = np.where(np.isfinite(heights), heights, np.nan).astype(np.float32)[None, :]
    return ParticleSurface(vertices, triangles.astype(np.uint32), heights, (x_start, y - 0.5 * spacing), spacing,
                           enclosed, segments)


# --- 3D -------------------------------------------------------------------------------------------------

def _surface_3d(positions, spacing, origin, tank_length, tank_width) -> ParticleSurface:
    import pysplashsurf  # imported where it is used: a pip-only dependency (package.xml), needed for 3D only

    radius = 0.5 * spacing
    if positions.shape[0] == 0:
        vertices, triangles = np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32)
    else:
        mesh, _ = pysplashsurf.reconstruction_pipeline(
            np.ascontiguousarray(positions), particle_radius=radius, rest_density=1000.0,
            smoothing_length=SMOOTHING, cube_size=CUBE_SIZE, iso_surface_threshold=ISO_3D, multi_threading=True,
            mesh_smoothing_weights=True, mesh_smoothing_iters=MESH_SMOOTHING_ITERS, subdomain_grid=True)
        vertices = np.asarray(mesh.mesh.vertices, dtype=np.float32)
        triangles = np.asarray(mesh.mesh.triangles, dtype=np.uint32)
    a, b, c = (vertices[triangles[:, k]].astype(np.float64) for k in range(3))
    enclosed = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0) if len(triangles) else 0.0
    if tank_length is not None and tank_width is not None:
        x0, y0 = float(origin[0]), float(origin[1])
        cols, rows = max(1, int(round(tank_length / spacing))), max(1, int(round(tank_width / spacing)))
    elif len(vertices):
        x0, y0 = float(vertices[:, 0].min()), float(vertices[:, 1].min())
        cols = max(1, int(math.ceil((float(vertices[:, 0].max()) - x0) / spacing)))
        rows = max(1, int(math.ceil((float(vertices[:, 1].max()) - y0) / spacing)))
    else:
        x0, y0, cols, rows = float(origin[0]), float(origin[1]), 1, 1
    heights = np.full((rows, cols), -np.inf)
    if len(vertices):
        j = np.floor((vertices[:, 0] - x0) / spacing).astype(np.int64)
        i = np.floor((vertices[:, 1] - y0) / spacing).astype(np.int64)
        inside = (i >= 0) & (i < rows) & (j >= 0) & (j < cols)
        np.maximum.at(heights, (i[inside], j[inside]), vertices[inside, 2])
    heights = np.where(np.isfinite(heights), heights, np.nan).astype(np.float32)
    return ParticleSurface(vertices, triangles, heights, (x0, y0), spacing, enclosed)
