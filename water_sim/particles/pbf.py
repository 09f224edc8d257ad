"""Position Based Fluids (Macklin & Mueller 2013, "Position Based Fluids", ACM TOG 32(4)).

Per (sub)step of fixed dt (frame_dt / substeps; 1/60 s frames with 3 substeps by default):
  1. v += dt g; x* = x + dt v (prediction), clamped into the tank box;
  2. particles sorted by the cell of x*, fixed-capacity neighbour tables (fluid and boundary) filled in one grid
     pass and reused by every pass of the substep;
  3. ``iterations`` Jacobi passes of the density constraint C_i = rho_i / rho0 - 1 (rho_i from poly6, boundary
     particles with Akinci psi_b, boundaries.py), unilateral (only C_i > 0 is corrected, so the free surface does
     not clump; this replaces the paper's s_corr tensile term, which is not used):
        lambda_i = -C_i / (sum_k |grad_k C_i|^2 + eps),  grad_j C_i = -(m / rho0) grad W_ij (spiky),
        dx_i = (1 / rho0) [sum_j m (lambda_i + lambda_j) grad W_ij + sum_b psi_b 2 lambda_i grad W_ib]
     (a boundary particle mirrors lambda_i, as the WCSPH boundary mirrors the pressure; with the single lambda_i
     of the constraint gradient the bottom of a 20k-particle dam break sank onto the floor clamp plane at 3-9x
     rest density; exactly coincident particles, whose spiky gradient vanishes, are split along x),
     eps = EPS_RELAX x the value of sum_k |grad_k C_i|^2 inside the rest lattice (constraint-force mixing);
     each pass's correction is limited to MAX_CORRECTION spacings; x* is re-clamped into the tank box after each
     pass (the last resort against tunnelling at large dt:
     box obstacles rely on their particles alone);
  4. v = (x* - x) / dt, then XSPH viscosity v_i += c sum_j (m / rho_j) (v_j - v_i) W_ij; x = x*.
Vorticity confinement (the paper's section 5) is skipped. The density reported is that of the last constraint
pass (before its correction), so the error it gives is an upper bound of the state's.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.config.schema import check_settings, setting
from water_sim.constants import GRAVITY, WATER_DENSITY
from water_sim.particles.kernels import JIT, pick, poly6, spiky_grad_over_r
from water_sim.particles.neighbours import TABLE_CAP, neighbour_tables
from water_sim.particles.wcsph import ParticleSolver

EPS_RELAX = 0.01
MAX_CORRECTION = 0.5
"""A single constraint pass moves a particle at most this many spacings (guards the large step against
explosive corrections where particles were pushed deep into each other)."""
JITTER = 1e-3
"""The start lattice is perturbed by up to JITTER spacings (seeded): particles of one lattice column share x
exactly, and two of them clamped onto the floor would then coincide, where the spiky gradient vanishes and they
could never separate again (seen in a 20k dam break before this)."""
"""Over-relaxation of the Jacobi position corrections."""


@nb.njit(parallel=True, **JIT)
def _predict(x, v, xp, dt, gx, gy, gz, lo, hi):
    for i in nb.prange(x.shape[1]):
        v[0, i] += dt * gx
        v[1, i] += dt * gy
        v[2, i] += dt * gz
        for r in range(3):
            xp[r, i] = min(max(x[r, i] + dt * v[r, i], lo[r]), hi[r])


@nb.njit(parallel=True, **JIT)
def _lambda(xp, cnt, tab, bx, bcnt, btab, bpsi, h, c_poly6, c_grad, mass, rho0, eps, rho, lam):
    h2 = h * h
    self_w = c_poly6 * h2 * h2 * h2
    mr = mass / rho0
    for i in nb.prange(xp.shape[1]):
        xi = xp[0, i]
        yi = xp[1, i]
        zi = xp[2, i]
        r_ = mass * self_w
        gx = np.float32(0.0)
        gy = np.float32(0.0)
        gz = np.float32(0.0)
        s2 = np.float32(0.0)
        for k in range(cnt[i]):
            j = tab[i, k]
            dx = xi - xp[0, j]
            dy = yi - xp[1, j]
            dz = zi - xp[2, j]
            r2 = dx * dx + dy * dy + dz * dz
            r_ += mass * poly6(r2, h2, c_poly6)
            g = mr * spiky_grad_over_r(r2, h, c_grad)
            gx += g * dx
            gy += g * dy
            gz += g * dz
            s2 += g * g * r2
        for k in range(bcnt[i]):
            j = btab[i, k]
            dx = xi - bx[0, j]
            dy = yi - bx[1, j]
            dz = zi - bx[2, j]
            r2 = dx * dx + dy * dy + dz * dz
            r_ += bpsi[j] * poly6(r2, h2, c_poly6)
            g = bpsi[j] / rho0 * spiky_grad_over_r(r2, h, c_grad)
            gx += g * dx
            gy += g * dy
            gz += g * dz
        rho[i] = r_
        c = r_ / rho0 - np.float32(1.0)
        if c < 0.0:
            c = np.float32(0.0)
        lam[i] = -c / (s2 + gx * gx + gy * gy + gz * gz + eps)


@nb.njit(parallel=True, **JIT)
def _delta(xp, lam, cnt, tab, bx, bcnt, btab, bpsi, h, c_grad, mass, rho0, lo, hi, max_step, xq):
    tiny = np.float32(1e-3) * h
    mr = mass / rho0
    for i in nb.prange(xp.shape[1]):
        xi = xp[0, i]
        yi = xp[1, i]
        zi = xp[2, i]
        li = lam[i]
        ax = np.float32(0.0)
        ay = np.float32(0.0)
        az = np.float32(0.0)
        for k in range(cnt[i]):
            j = tab[i, k]
            dx = xi - xp[0, j]
            dy = yi - xp[1, j]
            dz = zi - xp[2, j]
            if dx * dx + dy * dy + dz * dz < tiny * tiny:    # coincident: the gradient vanishes; split along x,
                dx = tiny if i > j else -tiny                # antisymmetric in (i, j)
            g = mr * (li + lam[j]) * spiky_grad_over_r(dx * dx + dy * dy + dz * dz, h, c_grad)
            ax += g * dx
            ay += g * dy
            az += g * dz
        for k in range(bcnt[i]):
            j = btab[i, k]
            dx = xi - bx[0, j]
            dy = yi - bx[1, j]
            dz = zi - bx[2, j]
            g = bpsi[j] / rho0 * (li + li) * spiky_grad_over_r(dx * dx + dy * dy + dz * dz, h, c_grad)
            ax += g * dx
            ay += g * dy
            az += g * dz
        # x*_i + dp_i, the correction limited to max_step, clamped into the box, into the second buffer xq
        d2 = ax * ax + ay * ay + az * az
        s = np.float32(1.0)
        if d2 > max_step * max_step:
            s = max_step / math.sqrt(d2)
        xq[0, i] = min(max(xi + s * ax, lo[0]), hi[0])
        xq[1, i] = min(max(yi + s * ay, lo[1]), hi[1])
        xq[2, i] = min(max(zi + s * az, lo[2]), hi[2])


@nb.njit(parallel=True, **JIT)
def _finish(x, v, xp, vn, rho, cnt, tab, h, c_poly6, mass, c_xsph, inv_dt):
    n = x.shape[1]
    for i in nb.prange(n):
        for r in range(3):
            v[r, i] = (xp[r, i] - x[r, i]) * inv_dt
    h2 = h * h
    for i in nb.prange(n):
        xi = xp[0, i]
        yi = xp[1, i]
        zi = xp[2, i]
        ax = np.float32(0.0)
        ay = np.float32(0.0)
        az = np.float32(0.0)
        for k in range(cnt[i]):
            j = tab[i, k]
            dx = xi - xp[0, j]
            dy = yi - xp[1, j]
            dz = zi - xp[2, j]
            w = mass / rho[j] * poly6(dx * dx + dy * dy + dz * dz, h2, c_poly6)
            ax += w * (v[0, j] - v[0, i])
            ay += w * (v[1, j] - v[1, i])
            az += w * (v[2, j] - v[2, i])
        vn[0, i] = v[0, i] + c_xsph * ax
        vn[1, i] = v[1, i] + c_xsph * ay
        vn[2, i] = v[2, i] + c_xsph * az
    for i in nb.prange(n):
        for r in range(3):
            x[r, i] = xp[r, i]


@dataclass(frozen=True)
class PBFSettings:
    iterations: int = setting(3, "Constraint iterations per substep", low=1, high=100)
    substeps: int = setting(8, "Substeps per frame (step = frame_dt / substeps)", low=1, high=100)
    frame_dt: float = setting(1.0 / 60.0, "Frame time (s)", unit="s", low=1e-4, high=0.1)
    xsph: float = setting(0.02, "XSPH viscosity c", low=0.0, high=0.5)

    def __post_init__(self):
        check_settings(self)


class PBF(ParticleSolver):
    name = "pbf"
    Settings = PBFSettings
    has_pressure = False
    """A position constraint has no pressure; the one its Lagrange multipliers stand for is not the water's
    (docs/references.md, section PBF has no pressure)."""

    @classmethod
    def from_scene(cls, geometry, config) -> "PBF":
        s = config.solver_settings
        return cls(geometry.fluid, geometry.boundary, config.dimensions, config.particle_spacing, geometry.domain_hi,
                   dt=s.frame_dt / s.substeps, iterations=s.iterations, xsph=s.xsph, gravity=config.gravity)

    def __init__(self, fluid_points, boundary_points, dim, spacing, domain_hi, dt: float = 1.0 / 180.0,
                 iterations: int = 4, xsph: float = 0.02, rho0: float = WATER_DENSITY, gravity: float = GRAVITY):
        super().__init__(fluid_points, boundary_points, dim, spacing, domain_hi, rho0, gravity)
        if not (math.isfinite(dt) and 0 < dt <= 0.1):
            raise ValueError(f"dt must be in (0, 0.1] s, got {dt}")
        self.dt = float(dt)
        self.min_step = 0.5 * self.dt
        self.iterations = int(iterations)
        self.xsph = float(xsph)
        n = self.n
        rng = np.random.default_rng(12345)
        self.x[:dim] += (JITTER * self.spacing * rng.uniform(-1.0, 1.0, (dim, n))).astype(np.float32)
        self.xp = np.zeros((3, n), np.float32)
        self.dp = np.zeros((3, n), np.float32)
        self.vn = np.zeros((3, n), np.float32)
        self.lam = np.zeros(n, np.float32)
        cap = TABLE_CAP[dim]
        self.cnt = np.zeros(n, np.int32)
        self.tab = np.zeros((n, cap), np.int32)
        self.bcnt = np.zeros(n, np.int32)
        self.btab = np.zeros((n, cap), np.int32)
        self.overflow = 0
        q = 0.25 * self.spacing
        self.box_lo = np.zeros(3, np.float32)
        self.box_hi = np.zeros(3, np.float32)
        self.box_lo[:dim] = q
        self.box_hi[:dim] = np.asarray(domain_hi, np.float32) - q
        self.box_hi[dim - 1] = np.float32(1e6)        # open top
        # sum_k |grad_k C_i|^2 inside the rest lattice, for the relaxation eps
        k = int(math.ceil(self.h / self.spacing))
        r = np.arange(-k, k + 1) * self.spacing
        grids = np.meshgrid(*([r] * dim), indexing="ij")
        rr = np.sqrt(sum(g * g for g in grids))
        dw = np.where((rr < self.h) & (rr > 0), self.kernel.spiky_grad * (self.h - rr) ** 2, 0.0)
        self.eps = EPS_RELAX * float(((self.mass / self.rho0 * dw) ** 2).sum())

    def step(self, dt_limit: float = math.inf) -> float:
        dt = min(self.dt, dt_limit)
        f32 = np.float32
        b = self.boundary
        t0 = time.perf_counter()
        pick(_predict, self.n)(self.x, self.v, self.xp, f32(dt), self.g[0], self.g[1], self.g[2], self.box_lo,
                               self.box_hi)
        starts = self._sort(extra3=("xp",), key="xp")
        lo, inv_h, nx, ny, nz = self._g()
        over = pick(neighbour_tables, self.n)(self.xp, starts, b.pos, b.starts, lo, inv_h, nx, ny, nz, f32(self.h ** 2),
                                     self.cnt, self.tab, self.bcnt, self.btab)
        self.overflow = max(self.overflow, int(over))
        off, idx, boff, bidx = self.cnt, self.tab, self.bcnt, self.btab
        t1 = time.perf_counter()
        args_l = (f32(self.h), f32(self.kernel.poly6), f32(self.kernel.spiky_grad), f32(self.mass), f32(self.rho0),
                  f32(self.eps))
        td = 0.0
        for _ in range(self.iterations):
            ta = time.perf_counter()
            pick(_lambda, self.n)(self.xp, off, idx, b.pos, boff, bidx, b.psi, *args_l, self.rho, self.lam)
            tb = time.perf_counter()
            td += tb - ta
            pick(_delta, self.n)(self.xp, self.lam, off, idx, b.pos, boff, bidx, b.psi, f32(self.h),
                                 f32(self.kernel.spiky_grad), f32(self.mass), f32(self.rho0), self.box_lo,
                                 self.box_hi, f32(MAX_CORRECTION * self.spacing), self.dp)
            self.xp, self.dp = self.dp, self.xp      # Jacobi: every correction from the same x*
        t2 = time.perf_counter()
        pick(_finish, self.n)(self.x, self.v, self.xp, self.vn, self.rho, off, idx, f32(self.h), f32(self.kernel.poly6),
                f32(self.mass), f32(self.xsph), f32(1.0 / dt))
        self.v, self.vn = self.vn, self.v
        t3 = time.perf_counter()
        self._count_step(neighbours=t1 - t0, density=td, forces=t2 - t1 - td, integration=t3 - t2)
        return dt
