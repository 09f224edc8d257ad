"""Uniform-grid neighbour search: cells of size h (the kernel support), particles counting-sorted by cell.

Positions are structure-of-arrays float32 ``(3, n)`` (x, y, z rows; a 2D fluid uses rows 0 and 1 and leaves row 2
at 0, so the grid has nz = 1). ``cell_indices`` maps every particle to its flat cell (z * ny + y) * nx + x, clamped
to the grid: clamping is 1-Lipschitz in cell units, so two particles closer than h still land in the same or
adjacent cells and no pair is lost. ``counting_sort`` gives the stable order by cell and ``starts`` (n_cells + 1):
the particles of cell c are order[starts[c]:starts[c + 1]]. Solvers permute their arrays into this order, so a
row of 3 adjacent cells (x - 1 .. x + 1) is ONE contiguous index range

    for cz in range(max(z - 1, 0), min(z + 2, nz)):
        for cy in range(max(y - 1, 0), min(y + 2, ny)):
            row = (cz * ny + cy) * nx
            for j in range(np.uint64(starts[row + max(x - 1, 0)]), np.uint64(starts[row + min(x + 2, nx)])):
                ...   # candidate neighbour j, test r^2 < h^2

(the unsigned bounds let numba vectorise the inner loop, docs/performance.md, numba traps). ``neighbour_list``
stores the pairs found that way (CSR); ``neighbour_tables`` fills fixed-capacity tables in one pass after each sort,
and every solver (wcsph.py, lennard_jones.py, pbf.py, dfsph.py) loops over those tables instead of walking the grid
itself (``pair`` reads one table entry).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.particles.kernels import JIT, pick

MAX_CELLS = 64_000_000


@dataclass(frozen=True)
class GridSpec:
    lo: np.ndarray        # (3,) float32 minimum corner
    h: float              # cell size = kernel support
    shape: tuple          # (nx, ny, nz)

    @classmethod
    def covering(cls, lo, hi, h: float) -> "GridSpec":
        lo = np.asarray(lo, np.float64)
        hi = np.asarray(hi, np.float64)
        shape = tuple(int(max(1, math.ceil((b - a) / h))) for a, b in zip(lo, hi))
        if shape[0] * shape[1] * shape[2] > MAX_CELLS:
            raise ValueError(f"neighbour grid of {shape} cells is too large (> {MAX_CELLS})")
        return cls(lo.astype(np.float32), float(h), shape)

    @property
    def n_cells(self) -> int:
        return self.shape[0] * self.shape[1] * self.shape[2]

    @property
    def inv_h(self) -> np.float32:
        return np.float32(1.0 / self.h)


@nb.njit(inline="always", **JIT)
def cell_coord(x, lo, inv_h, n):
    c = int(math.floor((x - lo) * inv_h))
    return min(max(c, 0), n - 1)


@nb.njit(parallel=True, **JIT)
def cell_indices(pos, lo, inv_h, nx, ny, nz, out):
    for i in nb.prange(pos.shape[1]):
        cx = cell_coord(pos[0, i], lo[0], inv_h, nx)
        cy = cell_coord(pos[1, i], lo[1], inv_h, ny)
        cz = cell_coord(pos[2, i], lo[2], inv_h, nz)
        out[i] = (cz * ny + cy) * nx + cx


@nb.njit(**JIT)
def counting_sort(cell, n_cells, order, starts):
    """Stable counting sort of particle indices by cell: fills order (n,) and starts (n_cells + 1,)."""
    starts[:] = 0
    for i in range(cell.size):
        starts[cell[i] + 1] += 1
    for c in range(n_cells):
        starts[c + 1] += starts[c]
    fill = starts[:-1].copy()
    for i in range(cell.size):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1


@nb.njit(parallel=True, **JIT)
def gather_rows(src, order, dst):
    """dst[:, k] = src[:, order[k]] for a (rows, n) array."""
    for k in nb.prange(order.size):
        o = order[k]
        for r in range(src.shape[0]):
            dst[r, k] = src[r, o]


def build(pos: np.ndarray, grid: GridSpec):
    """Sort particles (3, n) float32 into ``grid``: returns (order, starts, cell)."""
    n = pos.shape[1]
    cell = np.empty(n, np.int64)
    nx, ny, nz = grid.shape
    cell_indices(pos, grid.lo, grid.inv_h, nx, ny, nz, cell)
    order = np.empty(n, np.int64)
    starts = np.empty(grid.n_cells + 1, np.int64)
    counting_sort(cell, grid.n_cells, order, starts)
    return order, starts, cell


TABLE_CAP = {2: 40, 3: 160}
"""Neighbour-table capacity per particle (fluid and boundary tables each). At rest a particle has ~12 (2D) / ~33
(3D) neighbours within h = 2 spacings; the cap allows ~3x rest density. Extra neighbours of a denser spot are
dropped (counted in ``overflow``, the largest excess seen) rather than overrunning the table."""


@nb.njit(parallel=True, **JIT)
def neighbour_tables(x, starts, bx, bstarts, lo, inv_h, nx, ny, nz, h2, cnt, tab, bcnt, btab):
    """One grid pass filling the fixed-capacity fluid and boundary neighbour tables (int32, rows i: the first
    cnt[i] / bcnt[i] entries of tab[i] / btab[i] are the fluid / boundary neighbours j != i closer than h, in cell
    order); returns the largest number of neighbours that did not fit. Built once per (sub)step and reused by every
    solver pass of it (wcsph.py, lennard_jones.py, pbf.py, dfsph.py)."""
    n = x.shape[1]
    cap = tab.shape[1]
    cap1 = cap - 1
    over = np.zeros(n, np.int32)
    for i in nb.prange(n):
        xi = x[0, i]
        yi = x[1, i]
        zi = x[2, i]
        cx = cell_coord(xi, lo[0], inv_h, nx)
        cy = cell_coord(yi, lo[1], inv_h, ny)
        cz = cell_coord(zi, lo[2], inv_h, nz)
        k = 0
        kb = 0
        for z in range(max(cz - 1, 0), min(cz + 2, nz)):
            for y in range(max(cy - 1, 0), min(cy + 2, ny)):
                row = (z * ny + y) * nx
                c0 = row + max(cx - 1, 0)
                c1 = row + min(cx + 2, nx)
                for j in range(np.uint64(starts[c0]), np.uint64(starts[c1])):
                    dx = xi - x[0, j]
                    dy = yi - x[1, j]
                    dz = zi - x[2, j]
                    # branch-free: write every candidate into the next free slot, keep it only if it is a
                    # neighbour (~30 % of the candidates are: a branch here mispredicts)
                    tab[i, min(k, cap1)] = j
                    k += (dx * dx + dy * dy + dz * dz < h2) & (j != np.uint64(i))
                for j in range(np.uint64(bstarts[c0]), np.uint64(bstarts[c1])):
                    dx = xi - bx[0, j]
                    dy = yi - bx[1, j]
                    dz = zi - bx[2, j]
                    btab[i, min(kb, cap1)] = j
                    kb += dx * dx + dy * dy + dz * dz < h2
        cnt[i] = k if k < cap else cap1         # on overflow the last slot holds the last candidate: dropped
        bcnt[i] = kb if kb < cap else cap1
        over[i] = max(k, kb) - cap
    return max(over.max(), 0)


@nb.njit(inline="always", **JIT)
def pair(xi, yi, zi, x, j):
    """(dx, dy, dz, r^2) of x_i - x_j for the table entry j (column j of the (3, n) array x)."""
    dx = xi - x[0, j]
    dy = yi - x[1, j]
    dz = zi - x[2, j]
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


@nb.njit(parallel=True, **JIT)
def _count_or_fill(pos, other, ostarts, lo, inv_h, nx, ny, nz, h2, exclude_self, offsets, out, fill):
    for i in nb.prange(pos.shape[1]):
        xi = pos[0, i]
        yi = pos[1, i]
        zi = pos[2, i]
        cx = cell_coord(xi, lo[0], inv_h, nx)
        cy = cell_coord(yi, lo[1], inv_h, ny)
        cz = cell_coord(zi, lo[2], inv_h, nz)
        k = offsets[i] if fill else 0
        for z in range(max(cz - 1, 0), min(cz + 2, nz)):
            for y in range(max(cy - 1, 0), min(cy + 2, ny)):
                row = (z * ny + y) * nx
                a = np.uint64(ostarts[row + max(cx - 1, 0)])
                b = np.uint64(ostarts[row + min(cx + 2, nx)])
                for j in range(a, b):
                    if exclude_self and j == i:
                        continue
                    dx = xi - other[0, j]
                    dy = yi - other[1, j]
                    dz = zi - other[2, j]
                    if dx * dx + dy * dy + dz * dz < h2:
                        if fill:
                            out[k] = j
                        k += 1
        if not fill:
            offsets[i + 1] = k


def neighbour_list(pos, other, ostarts, grid: GridSpec, exclude_self: bool):
    """CSR neighbour list of every particle of ``pos`` among ``other`` (already sorted into ``grid``, with its
    ``ostarts``): returns (offsets (n + 1,), indices into other). exclude_self when pos is other."""
    n = pos.shape[1]
    nx, ny, nz = grid.shape
    h2 = np.float32(grid.h * grid.h)
    offsets = np.zeros(n + 1, np.int64)
    dummy = np.empty(0, np.int64)
    kernel = pick(_count_or_fill, n)
    kernel(pos, other, ostarts, grid.lo, grid.inv_h, nx, ny, nz, h2, exclude_self, offsets, dummy, False)
    np.cumsum(offsets, out=offsets)
    out = np.empty(offsets[-1], np.int64)
    kernel(pos, other, ostarts, grid.lo, grid.inv_h, nx, ny, nz, h2, exclude_self, offsets, out, True)
    return offsets, out


def neighbour_pairs(points: np.ndarray, h: float) -> set:
    """All unordered pairs (i, j), i < j, of points (n, 2|3) closer than h, found through the grid (for tests)."""
    pts = np.asarray(points, np.float32)
    n, d = pts.shape
    pos = np.zeros((3, n), np.float32)
    pos[:d] = pts.T
    grid = GridSpec.covering(pos.min(axis=1), pos.max(axis=1) + 1e-6, h)
    order, starts, _ = build(pos, grid)
    sorted_pos = np.empty_like(pos)
    gather_rows(pos, order, sorted_pos)
    offsets, idx = neighbour_list(sorted_pos, sorted_pos, starts, grid, True)
    pairs = set()
    for k in range(n):
        for j in idx[offsets[k]:offsets[k + 1]]:
            a, b = int(order[k]), int(order[j])
            pairs.add((min(a, b), max(a, b)))
    return pairs
