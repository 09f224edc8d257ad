"""Static boundaries as particles with the volume-based contributions of Akinci, Ihmsen, Akinci, Solenthaler &
Teschner 2012 ("Versatile Rigid-Fluid Coupling for Incompressible SPH", ACM TOG 31(4)).

Each boundary particle b stands for the volume V_b = 1 / sum_k W(x_b - x_k) (k over the boundary particles around
it, itself included), and acts on the fluid like a fluid particle of mass psi_b = rho0 V_b: it adds psi_b W_ib to
a fluid density and pushes with -psi_b (2 p_i / rho_i^2) grad W_ib (the fluid particle's pressure and density
mirrored onto the boundary particle; Akinci's eq. 10 has one p_i/rho_i^2 term, which made the first fluid layer
carry ~1.7x the hydrostatic pressure, see wcsph.py). Because psi adapts to the local sampling, an unevenly
sampled wall (corners, a single layer)
gives the same density to a fluid particle next to it as a dense one, so the wall neither sucks nor pushes.

Geometry (internal coordinates relative to the tank's minimum corner; 2D: (x, z, 0), 3D: (x, y, z)): the tank
box [0, L] x [0, H] (x [0, W]) has a floor and side walls (open top) of ``layers`` particle layers outside the
box; obstacles are axis-aligned boxes sampled by ``layers`` layers inside their surface. Two layers cover the
kernel support h = 2 spacing used by the solvers.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from water_sim.particles.kernels import KernelConstants, poly6_np
from water_sim.particles.neighbours import GridSpec, build, gather_rows, neighbour_list


def lattice(lo, hi, spacing: float) -> np.ndarray:
    """Cell-centred points (m, d) filling the box [lo, hi] with a spacing adjusted to fit it exactly."""
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    axes = []
    for a, b in zip(lo, hi):
        n = max(1, int(round((b - a) / spacing)))
        axes.append(a + (np.arange(n) + 0.5) * (b - a) / n)
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def tank_walls(dim: int, spacing: float, length: float, height: float, width: float = 0.0,
               layers: int = 2) -> np.ndarray:
    """Floor + side walls of the open tank, (m, dim) internal coordinates."""
    t = layers * spacing
    if dim == 2:
        parts = [lattice((-t, -t), (length + t, 0.0), spacing),
                 lattice((-t, 0.0), (0.0, height), spacing),
                 lattice((length, 0.0), (length + t, height), spacing)]
    else:
        parts = [lattice((-t, -t, -t), (length + t, width + t, 0.0), spacing),
                 lattice((-t, -t, 0.0), (0.0, width + t, height), spacing),
                 lattice((length, -t, 0.0), (length + t, width + t, height), spacing),
                 lattice((0.0, -t, 0.0), (length, 0.0, height), spacing),
                 lattice((0.0, width, 0.0), (length, width + t, height), spacing)]
    return np.concatenate(parts, axis=0)


def box_obstacle(lo, hi, spacing: float, layers: int = 2) -> np.ndarray:
    """Particles in the shell of thickness layers * spacing inside the box [lo, hi] (internal coordinates)."""
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    pts = lattice(lo, hi, spacing)
    t = layers * spacing
    inner = np.all((pts > lo + t) & (pts < hi - t), axis=1)
    return pts[~inner]


@dataclass
class BoundaryParticles:
    """Boundary particles (3, m) float32 sorted into the solver's grid, with their cell ``starts`` and psi_b."""
    pos: np.ndarray
    psi: np.ndarray
    starts: np.ndarray

    @property
    def count(self) -> int:
        return self.pos.shape[1]


def boundary_kernel_sum(pos: np.ndarray, starts: np.ndarray, grid: GridSpec, kernel_of_r) -> np.ndarray:
    """sum_k W(|x_b - x_k|) over the boundary particles k within h of each b, itself included (float64): the
    denominator of Akinci's V_b = 1 / sum_k W_bk, for a kernel given as a numpy function of r. Set-up only."""
    m = pos.shape[1]
    if m == 0:
        return np.zeros(0)
    offsets, idx = neighbour_list(pos, pos, starts, grid, exclude_self=False)
    own = np.repeat(np.arange(m), np.diff(offsets))
    r = np.sqrt(((pos[:, own].astype(np.float64) - pos[:, idx]) ** 2).sum(axis=0))
    return np.bincount(own, weights=kernel_of_r(r), minlength=m)


def make_boundary(points: np.ndarray, grid: GridSpec, kernel: KernelConstants, rho0: float) -> BoundaryParticles:
    """Sort boundary points (m, 2|3) internal coordinates into ``grid`` and compute psi_b = rho0 / sum_k W_bk."""
    m, d = points.shape if len(points) else (0, kernel.dim)
    raw = np.zeros((3, m), np.float32)
    if m:
        raw[:d] = np.asarray(points, np.float32).T
    order, starts, _ = build(raw, grid)
    pos = np.empty_like(raw)
    gather_rows(raw, order, pos)
    sums = boundary_kernel_sum(pos, starts, grid, lambda r: poly6_np(r, kernel.h, kernel.dim))
    return BoundaryParticles(pos, (rho0 / sums).astype(np.float32), starts)
