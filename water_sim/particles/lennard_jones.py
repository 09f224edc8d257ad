"""The thesis baseline: pairwise Lennard-Jones-like particle water with exponents 4 and 2, on the same grid.

Force per unit mass on particle i from each neighbour j closer than the cutoff h = 2 r0 (the grid cell size):
    a_ij = k ((r0 / r)^4 - (r0 / r)^2) r_hat / r,   r_hat = (x_i - x_j) / r,
i.e. exactly the form of the thesis brief, F = k((r0/r)^4 - (r0/r)^2) r_hat / r: repulsive below the equilibrium
distance r0 (R0_FACTOR x particle spacing), attractive from r0 to the cutoff (cut there without shifting, as
in the baseline). Boundary particles (the same wall particles as SPH) apply only the repulsive part (r < r0), so
the water does not stick to the walls. k = K_FACTOR g depth (m^2/s^2): one vertical chain `depth` deep would
compress its bottom pair by ~g depth / (2 k) = 2.5 % of r0. Measured (2D, 1200 particles): the start lattice
repacks and the tank settles at ~1.23 x the SPH rest density (the many attracting neighbours within the cutoff),
and a dam-break column barely spreads (cohesion), which is why the SPH solvers replace it.
A pairwise dashpot -zeta ((v_i - v_j).r_hat) r_hat with zeta = DAMPING sqrt(2 k) / r0 (a fraction of the
pair's natural frequency) lets it settle; both pair terms are
antisymmetric, so momentum is conserved. Symplectic Euler with the fixed step dt = 0.1 r0 / sqrt(k) (the stiffest
mode, ~4 sqrt(k) / r0 with ~8 neighbours, times dt stays ~0.4 < 2). Density/pressure arrays are the SPH poly6
density (for density_error) and 0. Both loop over the neighbour tables filled once per step after the sort
(``neighbours.neighbour_tables``, as wcsph.py): the fluid table holds the pairs within the cutoff h (up to its
capacity, ``overflow``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.config.schema import check_settings, setting
from water_sim.constants import GRAVITY, WATER_DENSITY
from water_sim.particles.kernels import JIT, pick
from water_sim.particles.neighbours import pair
from water_sim.particles.wcsph import ParticleSolver, _density_pressure, _integrate

K_FACTOR = 20.0
R0_FACTOR = math.sqrt(1.2)
"""r0 / spacing. With r0 = spacing the 2D square start lattice is far from equilibrium: its 4 diagonal neighbours
at sqrt(2) r0 all attract and the tank collapsed to 1.47 x rest density (measured). r0^2 = 1.2 spacing^2 zeroes the
virial sum_j r f(r) = k sum_j ((r0/r)^4 - (r0/r)^2) over the 4 axis + 4 diagonal neighbours
(4 (u^2 - u) + 4 (u^2/4 - u/2) = 0, u = r0^2 / spacing^2), so the start lattice is (nearly) force-free."""
DAMPING = 0.1


@nb.njit(parallel=True, **JIT)
def _lj_forces(x, v, cnt, tab, bx, bcnt, btab, r0, k, zeta, gx, gy, gz, a):
    r02 = r0 * r0
    for i in nb.prange(x.shape[1]):
        xi = x[0, i]
        yi = x[1, i]
        zi = x[2, i]
        ax = np.float32(0.0)
        ay = np.float32(0.0)
        az = np.float32(0.0)
        for kk in range(cnt[i]):                  # the table holds the fluid j != i closer than the cutoff h
            j = tab[i, kk]
            dx, dy, dz, r2 = pair(xi, yi, zi, x, j)
            if r2 > 0.0:
                q = r02 / r2                      # (r0/r)^2
                vr = (v[0, i] - v[0, j]) * dx + (v[1, i] - v[1, j]) * dy + (v[2, i] - v[2, j]) * dz
                f = (k * (q * q - q) - zeta * vr) / r2   # k(..) r_hat / r -> k(..) x_ij / r^2
                ax += f * dx
                ay += f * dy
                az += f * dz
        for kk in range(bcnt[i]):
            j = btab[i, kk]
            dx, dy, dz, r2 = pair(xi, yi, zi, bx, j)
            if r2 < r02 and r2 > 0.0:
                q = r02 / r2
                vr = v[0, i] * dx + v[1, i] * dy + v[2, i] * dz
                f = (k * (q * q - q) - zeta * vr) / r2
                ax += f * dx
                ay += f * dy
                az += f * dz
        a[0, i] = ax + gx
        a[1, i] = ay + gy
        a[2, i] = az + gz


@dataclass(frozen=True)
class LennardJonesSettings:
    viscosity: float = setting(0.08, "Artificial viscosity alpha", low=0.0, high=1.0)

    def __post_init__(self):
        check_settings(self)


class LennardJones(ParticleSolver):
    name = "lennard_jones"
    has_pressure = False   # pair forces, no equation of state
    Settings = LennardJonesSettings

    @classmethod
    def from_scene(cls, geometry, config) -> "LennardJones":
        return cls(geometry.fluid, geometry.boundary, config.dimensions, config.particle_spacing, geometry.domain_hi,
                   depth=config.column_height, alpha=config.solver_settings.viscosity, gravity=config.gravity)

    def __init__(self, fluid_points, boundary_points, dim, spacing, domain_hi, depth: float, alpha: float = 0.08,
                 rho0: float = WATER_DENSITY, gravity: float = GRAVITY):
        super().__init__(fluid_points, boundary_points, dim, spacing, domain_hi, rho0, gravity)
        self.r0 = R0_FACTOR * self.spacing
        self.k = K_FACTOR * max(gravity, 1.0) * float(depth)
        self.zeta = DAMPING * math.sqrt(2.0 * self.k) / self.r0
        self.dt = 0.1 * self.r0 / math.sqrt(self.k)
        self.a = np.zeros((3, self.n), np.float32)
        self.pr = np.zeros(self.n, np.float32)
        self._alloc_tables()

    def step(self, dt_limit: float = math.inf) -> float:
        dt = min(self.dt, dt_limit)
        f32 = np.float32
        b = self.boundary
        t0 = time.perf_counter()
        self._tables(self._sort())
        t1 = time.perf_counter()
        pick(_density_pressure, self.n)(self.x, self.cnt, self.tab, b.pos, self.bcnt, self.btab, b.psi,
                                        f32(self.h ** 2), f32(self.kernel.poly6), f32(self.mass), f32(self.rho0),
                                        f32(0.0), self.rho, self.p, self.pr)
        t2 = time.perf_counter()
        pick(_lj_forces, self.n)(self.x, self.v, self.cnt, self.tab, b.pos, self.bcnt, self.btab, f32(self.r0),
                                 f32(self.k), f32(self.zeta), self.g[0], self.g[1], self.g[2], self.a)
        t3 = time.perf_counter()
        pick(_integrate, self.n)(self.x, self.v, self.a, f32(dt))
        t4 = time.perf_counter()
        self._count_step(neighbours=t1 - t0, density=t2 - t1, forces=t3 - t2, integration=t4 - t3)
        return dt
