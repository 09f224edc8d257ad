"""Weakly compressible SPH (Becker & Teschner 2007, "Weakly compressible SPH for free surface flows", SCA 2007).

Per step (float32, structure-of-arrays, particles re-sorted by grid cell every step and fixed-capacity neighbour
tables filled once after the sort by ``neighbours.neighbour_tables``; density and forces loop over the tables):
  density   rho_i = sum_j m W_poly6(x_ij) + sum_b psi_b W_poly6(x_ib)  (boundary particles: Akinci 2012)
  pressure  Tait p = B ((rho/rho0)^7 - 1), B = rho0 c^2 / 7 (kappa = c^2), clamped at p >= 0: free-surface
            particles lack neighbours and would otherwise pull the surface into clumps (tensile instability;
            the usual choice, e.g. SPlisHSPlasH's WCSPH). c = 10 v_max with v_max = sqrt(2 g H) the free-fall speed
            from the highest fluid point (scenes.py): Mach 0.1 keeps the density error ~1% (Monaghan 1994).
  forces    a_i = -sum_j m (p_i/rho_i^2 + p_j/rho_j^2 + Pi_ij) grad W_spiky - sum_b psi_b (2 p_i/rho_i^2 + Pi_ib)
            grad W_spiky + g: the symmetric (momentum-conserving) pressure force of Becker & Teschner's eq. 6;
            a boundary particle mirrors the fluid particle's pressure and density (p_b = p_i, rho_b = rho_i, hence
            2 p_i/rho_i^2; with Akinci's single p_i/rho_i^2 the floor carried a resting tank only at ~1.7x its
            hydrostatic pressure in the first layer, measured 4949 vs 2894 Pa); for viscosity
            for viscosity, Monaghan's artificial viscosity Pi_ij = -alpha c h (v_ij.x_ij) / ((r^2 + 0.01 h^2)
            rho_avg) for approaching pairs (v_ij.x_ij < 0) only, alpha = 0.08 by default (boundary particles have
            v = 0 and rho = rho_i, so walls have the same friction).
  integrate symplectic Euler v += dt a, x += dt v.
  step      dt = min(0.4 h / (c + v_max_now), 0.25 sqrt(h / a_max)): CFL on the CURRENT maximum speed (impacts reach
            several times sqrt(2 g H) locally, docs/performance.md, SPH) plus Monaghan's force condition.
Kernel support h = 2 x particle spacing; the particle mass m = rho0 / sum_lattice W makes a particle inside the
initial lattice exactly rho0, and the spiky gradient is scaled by ``lattice_gradient_correction`` (1.145 in 2D,
1.056 in 3D) so that the pressure gradient of a linear field is exact on that lattice (hydrostatics).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.config.schema import check_settings, setting
from water_sim.constants import GRAVITY, WATER_DENSITY
from water_sim.jit import serial_twin
from water_sim.particles.boundaries import make_boundary
from water_sim.particles.kernels import JIT, PARALLEL_FROM, constants, pick, poly6, spiky_grad_over_r
from water_sim.particles.neighbours import (
    TABLE_CAP,
    GridSpec,
    cell_indices,
    counting_sort,
    gather_rows,
    neighbour_tables,
    pair,
)

SUPPORT_FACTOR = 2.0
"""Kernel support h = SUPPORT_FACTOR x particle spacing."""


def lattice_mass(spacing: float, h: float, dim: int, rho0: float) -> float:
    """m such that sum_j m W_poly6 over an infinite lattice of ``spacing`` is rho0."""
    k = constants(h, dim)
    n = int(math.ceil(h / spacing))
    r = np.arange(-n, n + 1) * spacing
    grids = np.meshgrid(*([r] * dim), indexing="ij")
    r2 = sum(g * g for g in grids)
    w = np.where(r2 < h * h, k.poly6 * (h * h - r2) ** 3, 0.0).sum()
    return rho0 / float(w)


def lattice_gradient_correction(spacing: float, h: float, dim: int, mass: float, rho0: float) -> float:
    """gamma with -(1/dim) sum_j (m/rho0) gamma r_ij dW_spiky/dr = 1 on the rest lattice: the factor that makes the
    SPH gradient of a linear field exact there (first-order consistency). Uncorrected, the h = 2 spacing lattice
    gives 0.874 (2D) / 0.947 (3D), and a resting tank then needs 14% (2D) more pressure than rho g depth to
    carry its weight (measured before the correction: hydrostatic slope ~11.5 kPa/m instead of 9.81)."""
    k = constants(h, dim)
    n = int(math.ceil(h / spacing))
    r = np.arange(-n, n + 1) * spacing
    grids = np.meshgrid(*([r] * dim), indexing="ij")
    rr = np.sqrt(sum(g * g for g in grids))
    dw = np.where((rr < h) & (rr > 0), k.spiky_grad * (h - rr) ** 2, 0.0)
    s = float((mass / rho0 * rr * dw).sum()) / dim
    return -1.0 / s


def hydrostatic_precompression(points: np.ndarray, depth: float, c: float, gravity: float = GRAVITY) -> None:
    """Move the resting-water particles (n, dim), z = last column, at z < depth down in place to the Tait
    equilibrium rho/rho0 = 1 + g (depth - z) / c^2 (linearised): z' = z - g (depth z - z^2 / 2) / c^2. Starting
    from the uncompressed lattice the water would fall ~g depth^2 / (2 c^2) and ring with an acoustic mode that
    the artificial viscosity damps only slowly."""
    z = points[:, -1]
    below = z < depth
    zb = z[below]
    points[below, -1] = zb - gravity * (depth * zb - 0.5 * zb * zb) / (c * c)


class ParticleSolver:
    """State and grid shared by the solvers: internal coordinates relative to the tank's minimum corner
    (2D: rows x, z of a (3, n) array, row 2 = 0; 3D: x, y, z), gravity along -row (dim - 1)."""

    name = "base"
    min_step = 0.0
    """The shortest step the solver takes to land on a requested time (s)."""
    has_pressure = True
    """Whether ``p`` is a pressure (Pa) a user may read: PBF and the Lennard-Jones baseline have none (False)."""

    def __init__(self, fluid_points: np.ndarray, boundary_points: np.ndarray, dim: int, spacing: float,
                 domain_hi, rho0: float = WATER_DENSITY, gravity: float = GRAVITY):
        self.dim = dim
        self.spacing = float(spacing)
        self.h = SUPPORT_FACTOR * self.spacing
        self.kernel = constants(self.h, dim)
        self.rho0 = float(rho0)
        margin = 2.0 * self.h
        lo = np.zeros(3)
        hi = np.zeros(3)
        lo[:dim] = -margin
        hi[:dim] = np.asarray(domain_hi, np.float64) + margin
        hi[dim - 1] += 4.0 * margin          # room above the open top for splashes
        if dim == 2:
            hi[2] = 1e-6
        self.grid = GridSpec.covering(lo, hi, self.h)
        self.boundary = make_boundary(np.asarray(boundary_points, np.float64).reshape(-1, dim), self.grid,
                                      self.kernel, self.rho0)
        self.mass = lattice_mass(self.spacing, self.h, dim, self.rho0)
        self.grad_correction = lattice_gradient_correction(self.spacing, self.h, dim, self.mass, self.rho0)
        self.c_grad = self.kernel.spiky_grad * self.grad_correction
        n = fluid_points.shape[0]
        self.n = n
        self.x = np.zeros((3, n), np.float32)
        self.x[:dim] = np.asarray(fluid_points, np.float32).T
        self.v = np.zeros((3, n), np.float32)
        self.ids = np.arange(n, dtype=np.int64)
        self.rho = np.full(n, self.rho0, np.float32)
        self.p = np.zeros(n, np.float32)
        self.g = np.zeros(3, np.float32)
        self.g[dim - 1] = -gravity
        self.timings = {"neighbours": 0.0, "density": 0.0, "forces": 0.0, "integration": 0.0}
        self.steps = 0
        self._cell = np.empty(n, np.int64)
        self._order = np.empty(n, np.int64)
        self._starts = np.empty(self.grid.n_cells + 1, np.int64)
        self._tmp3 = np.empty((3, n), np.float32)
        self._tmp1 = np.empty((1, n), np.int64)

    # grid arguments for the numba kernels
    def _g(self):
        nx, ny, nz = self.grid.shape
        return self.grid.lo, self.grid.inv_h, nx, ny, nz

    def _sort(self, extra3=(), key="x"):
        """Counting-sort the particles by the cell of ``key`` (a (3, n) attribute) and permute x, v, the (3, n)
        arrays named in extra3 and ids."""
        lo, inv_h, nx, ny, nz = self._g()
        pick(cell_indices, self.n)(getattr(self, key), lo, inv_h, nx, ny, nz, self._cell)
        counting_sort(self._cell, self.grid.n_cells, self._order, self._starts)
        for name in ("x", "v") + tuple(extra3):
            arr = getattr(self, name)
            pick(gather_rows, self.n)(arr, self._order, self._tmp3)
            setattr(self, name, self._tmp3)
            self._tmp3 = arr
        pick(gather_rows, self.n)(self.ids.reshape(1, -1), self._order, self._tmp1)
        self.ids, self._tmp1 = self._tmp1.reshape(-1), self.ids.reshape(1, -1)
        return self._starts

    def _alloc_tables(self):
        """The fixed-capacity fluid and boundary neighbour tables of ``_tables`` and their overflow counter."""
        cap = TABLE_CAP[self.dim]
        self.cnt = np.zeros(self.n, np.int32)
        self.tab = np.zeros((self.n, cap), np.int32)
        self.bcnt = np.zeros(self.n, np.int32)
        self.btab = np.zeros((self.n, cap), np.int32)
        self.overflow = 0

    def _tables(self, starts):
        """Fill the neighbour tables of the sorted x (neighbours.neighbour_tables); ``overflow`` keeps the largest
        number of neighbours that did not fit."""
        b = self.boundary
        lo, inv_h, nx, ny, nz = self._g()
        over = pick(neighbour_tables, self.n)(self.x, starts, b.pos, b.starts, lo, inv_h, nx, ny, nz,
                                              np.float32(self.h ** 2), self.cnt, self.tab, self.bcnt, self.btab)
        self.overflow = max(self.overflow, int(over))

    def _count_step(self, **seconds: float) -> None:
        """One step done: add the seconds of each of its phases to ``timings``."""
        for phase, s in seconds.items():
            self.timings[phase] += s
        self.steps += 1

    def max_speed(self) -> float:
        kernel = _max_speed2 if self.n >= PARALLEL_FROM else _max_speed2_serial
        return float(np.sqrt(kernel(self.v))) if self.n else 0.0

    def state(self):
        return {k: getattr(self, k).copy() for k in ("x", "v", "ids", "rho", "p")}

    def restore(self, state):
        for k, val in state.items():
            setattr(self, k, val.copy())


@nb.njit(parallel=True, cache=True, error_model="numpy")   # no fastmath: it must see NaN/inf (the guard)
def _max_speed2(v):
    """max |v|^2, NaN if any component is NaN (a running sum carries NaN/inf; a max alone would drop it)."""
    n = v.shape[1]
    chunks = 64
    part = np.zeros(chunks, np.float32)
    bad = np.zeros(chunks, np.float32)
    for c in nb.prange(chunks):
        m = np.float32(0.0)
        total = np.float32(0.0)
        for i in range(c * n // chunks, (c + 1) * n // chunks):
            s = v[0, i] * v[0, i] + v[1, i] * v[1, i] + v[2, i] * v[2, i]
            total += s * np.float32(0.0)
            if s > m:
                m = s
        part[c] = m
        bad[c] = total
    m = np.float32(0.0)
    for c in range(chunks):
        if part[c] > m:
            m = part[c]
        m += bad[c]
    return m


_max_speed2_serial = nb.njit(cache=True, error_model="numpy")(serial_twin(_max_speed2.py_func))


@nb.njit(parallel=True, **JIT)
def _density_pressure(x, cnt, tab, bx, bcnt, btab, bpsi, h2, c_poly6, mass, rho0, B, rho, p, pr):
    self_w = c_poly6 * h2 * h2 * h2            # W_poly6(0): the table holds j != i only
    for i in nb.prange(x.shape[1]):
        xi = x[0, i]
        yi = x[1, i]
        zi = x[2, i]
        s = self_w
        sb = np.float32(0.0)
        for k in range(cnt[i]):
            j = tab[i, k]
            dx, dy, dz, r2 = pair(xi, yi, zi, x, j)
            s += poly6(r2, h2, c_poly6)
        for k in range(bcnt[i]):
            j = btab[i, k]
            dx, dy, dz, r2 = pair(xi, yi, zi, bx, j)
            sb += bpsi[j] * poly6(r2, h2, c_poly6)
        r = mass * s + sb
        rho[i] = r
        q = r / rho0
        q2 = q * q
        pi = B * (q2 * q2 * q2 * q - np.float32(1.0))
        if pi < 0.0:
            pi = np.float32(0.0)
        p[i] = pi
        pr[i] = pi / (r * r)


@nb.njit(parallel=True, **JIT)
def _forces(x, v, rho, pr, cnt, tab, bx, bcnt, btab, bpsi, h, c_grad, mass, alpha_c, gx, gy, gz, a, a2):
    h2 = h * h
    eps = np.float32(0.01) * h2
    zero = np.float32(0.0)
    for i in nb.prange(x.shape[1]):
        xi = x[0, i]
        yi = x[1, i]
        zi = x[2, i]
        vxi = v[0, i]
        vyi = v[1, i]
        vzi = v[2, i]
        pri = pr[i]
        rhoi = rho[i]
        ax = np.float32(0.0)
        ay = np.float32(0.0)
        az = np.float32(0.0)
        for k in range(cnt[i]):
            j = tab[i, k]
            dx, dy, dz, r2 = pair(xi, yi, zi, x, j)
            gw = spiky_grad_over_r(r2, h, c_grad)          # 0 at r = 0 (coincident particles)
            vr = min((vxi - v[0, j]) * dx + (vyi - v[1, j]) * dy + (vzi - v[2, j]) * dz, zero)
            visc = -alpha_c * h * vr / ((r2 + eps) * np.float32(0.5) * (rhoi + rho[j]))
            f = -mass * (pri + pr[j] + visc) * gw
            ax += f * dx
            ay += f * dy
            az += f * dz
        for k in range(bcnt[i]):
            j = btab[i, k]
            dx, dy, dz, r2 = pair(xi, yi, zi, bx, j)
            gw = spiky_grad_over_r(r2, h, c_grad)
            vr = min(vxi * dx + vyi * dy + vzi * dz, zero)
            visc = -alpha_c * h * vr / ((r2 + eps) * rhoi)
            f = -bpsi[j] * (pri + pri + visc) * gw
            ax += f * dx
            ay += f * dy
            az += f * dz
        a[0, i] = ax + gx
        a[1, i] = ay + gy
        a[2, i] = az + gz
        a2[i] = ax * ax + ay * ay + az * az


@nb.njit(parallel=True, **JIT)
def _integrate(x, v, a, dt):
    for i in nb.prange(x.shape[1]):
        for r in range(3):
            vi = v[r, i] + dt * a[r, i]
            v[r, i] = vi
            x[r, i] += dt * vi


@dataclass(frozen=True)
class WCSPHSettings:
    viscosity: float = setting(0.08, "Monaghan artificial viscosity alpha", low=0.0, high=1.0)
    sound_factor: float = setting(10.0, "Speed of sound as a multiple of the free-fall speed sqrt(2 g H) "
                                  "(10: Mach 0.1, ~1% density error, Monaghan 1994)", low=2.0, high=100.0)

    def __post_init__(self):
        check_settings(self)


class WCSPH(ParticleSolver):
    name = "wcsph"
    Settings = WCSPHSettings

    @classmethod
    def from_scene(cls, geometry, config) -> "WCSPH":
        s = config.solver_settings
        v_max = config.v_max_expected()
        if config.scene in ("tank", "drop"):
            hydrostatic_precompression(geometry.fluid, config.column_height, s.sound_factor * v_max, config.gravity)
        return cls(geometry.fluid, geometry.boundary, config.dimensions, config.particle_spacing, geometry.domain_hi,
                   v_max_expected=v_max, alpha=s.viscosity, sound_factor=s.sound_factor, gravity=config.gravity)

    def __init__(self, fluid_points, boundary_points, dim, spacing, domain_hi, v_max_expected: float,
                 alpha: float = 0.08, sound_factor: float = 10.0, rho0: float = WATER_DENSITY,
                 gravity: float = GRAVITY):
        super().__init__(fluid_points, boundary_points, dim, spacing, domain_hi, rho0, gravity)
        if not (math.isfinite(v_max_expected) and v_max_expected > 0):
            raise ValueError(f"v_max_expected must be finite and > 0, got {v_max_expected}")
        self.c = float(sound_factor * v_max_expected)
        self.B = self.rho0 * self.c * self.c / 7.0
        self.alpha = float(alpha)
        self.pr = np.zeros(self.n, np.float32)
        self.a = np.zeros((3, self.n), np.float32)
        self.a2 = np.zeros(self.n, np.float32)
        self._alloc_tables()

    def stable_dt(self, v_max: float, a_max: float) -> float:
        dt = 0.4 * self.h / (self.c + v_max)
        if a_max > 0:
            dt = min(dt, 0.25 * math.sqrt(self.h / a_max))
        return dt

    def step(self, dt_limit: float = math.inf) -> float:
        """One step of at most dt_limit seconds; returns the step taken."""
        t0 = time.perf_counter()
        self._tables(self._sort())
        t1 = time.perf_counter()
        b = self.boundary
        f32 = np.float32
        tabs = (self.cnt, self.tab, b.pos, self.bcnt, self.btab, b.psi)
        pick(_density_pressure, self.n)(self.x, *tabs, f32(self.h ** 2), f32(self.kernel.poly6), f32(self.mass),
                                        f32(self.rho0), f32(self.B), self.rho, self.p, self.pr)
        t2 = time.perf_counter()
        pick(_forces, self.n)(self.x, self.v, self.rho, self.pr, *tabs, f32(self.h), f32(self.c_grad), f32(self.mass),
                              f32(self.alpha * self.c), self.g[0], self.g[1], self.g[2], self.a, self.a2)
        t3 = time.perf_counter()
        a_max = float(np.sqrt(self.a2.max())) if self.n else 0.0
        dt = min(self.stable_dt(self.max_speed(), a_max), dt_limit)
        pick(_integrate, self.n)(self.x, self.v, self.a, f32(dt))
        t4 = time.perf_counter()
        self._count_step(neighbours=t1 - t0, density=t2 - t1, forces=t3 - t2, integration=t4 - t3)
        return dt

    def restore(self, state):
        super().restore(state)
        self.pr = np.zeros(self.n, np.float32)
