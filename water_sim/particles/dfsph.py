"""Divergence-free SPH (Bender & Koschier 2015, "Divergence-Free Smoothed Particle Hydrodynamics", SCA 2015; and
"Divergence-Free SPH for Incompressible and Viscous Fluids", IEEE TVCG 23(3), 2017): a constant-density solver and
a divergence-free solver, both relaxed Jacobi iterations on one per-particle stiffness, with an adaptive CFL step.

Kernel: Mueller's spiky kernel for the density AND its gradient (support h = 2 spacings). DFSPH predicts the
density change from the velocities, so the gradient must be the derivative of the density kernel: with poly6
densities and spiky gradients the prediction was off by -50..+110 % per particle (measured), and with poly6 for
both (exact prediction) particles paired up, because the poly6 gradient vanishes at r -> 0 (seen: rho/rho0 = 4 in
a resting tank). Hence its own volumes: V = 1 / sum_lattice W (a particle inside the rest lattice has
rho^ = rho / rho0 = 1 exactly) and, for boundary particles, V_b = min(1 / sum_b' W_bb', V) (Akinci 2012's
psi_b / rho0, boundaries.py, with the spiky kernel, capped at V: the tank walls are sampled on the fluid's own
lattice, where Akinci's sum, blind to the fluid side, gives V_b = 1.02-1.26 V and the first fluid layer 1.3 %
compressed at rest; a constant-density solver then pushes the column off the floor and launches its surface).

Notation (float32, particles re-sorted by grid cell every step, fixed-capacity neighbour tables built once per
step by ``neighbours.neighbour_tables`` and used by every pass of it):
    rho^_i = V W(0) + sum_j V W_ij + sum_b V_b W_ib,    g_ij = V grad_i W_ij (stored per table entry),
    G_b,i = sum_b V_b grad_i W_ib,   div_i = sum_j (v_i - v_j).g_ij + v_i.G_b,i   (= d rho^_i / dt exactly).
Pressure acts through k_i = rho0 p_i / rho_i^2 (m^2/s^2):
    a_i = -gamma [sum_j (k_i + k_j) g_ij + 2 k_i G_b,i]
(the symmetric pressure force; a boundary particle mirrors the fluid particle's pressure and density, as in
wcsph.py: BOUNDARY_MIRROR = 2. With 1, the transpose of the constraint gradient, the walls were too weak: the
first fluid layer needs twice the pressure to hold the column, Jacobi builds it slowly, and in a 20k dam break
particles piled into the corner at 12 x rest density; with 2 the same run stays at 0.05 % mean / 1-5 % max.)
gamma = ``lattice_gradient_correction`` with these volumes (1.437 in 2D, 1.292 in 3D) makes the pressure gradient
of a linear field exact on the rest lattice; it cancels out of the dynamics (dk carries 1 / gamma) and only sets the
pressure level. The pressure reported is p_i = rho0 rho^_i^2 s_i k_i, k the sum of both solvers' (the SPlisHSPlasH
convention p = kappa rho with kappa = k rho^), s_i = -(gamma / d) sum (r_ij . g_ij) (fluid and boundary) the local
gain of the gradient, 1 on the rest lattice.
A change dk_i of particle i alone changes its predicted density by -dt^2 gamma D_i dk_i with
    D_i = (G_f,i + 2 G_b,i).(G_f,i + G_b,i) + sum_j |g_ij|^2,   G_f,i = sum_j g_ij
(Bender & Koschier's 1 / alpha_i, with the mirrored boundary term; it is the exact diagonal of the operator), so
the Jacobi updates are
    density:     e_i = rho^_i + dt div_i - 1,   divergence: e_i = dt div_i,   dk_i = omega e_i / (gamma dt^2 D_i),
    then         v_i -= dt gamma [sum_j (dk_i + dk_j) g_ij + 2 dk_i G_b,i],
projected so that each accumulated k_i stays >= 0 (pressure only pushes: a free-surface particle with a density
deficit is left alone). omega = OMEGA < 1: the largest eigenvalue of D^-1 A is ~2.2-2.5 here (measured on a
small tank), so unrelaxed Jacobi (omega = 1, as in the paper) diverges on the checkerboard mode. Iterations stop
when the mean residual (|e_i| where k_i > 0 or e_i > 0) over all fluid particles is below ``max_error`` /
``max_div_error`` and the largest e_i below MAX_FACTOR times that, after at least 2 / 1 iterations, at most
``max_iterations``. Warm start: each solver starts from the previous step's k (the divergence one halved, as in
SPlisHSPlasH), without which Jacobi never builds the hydrostatic pressure of a deep column within one step (the
bottom of a resting tank sank and rattled at ~0.3 m/s); the density one is scaled by min(1, dt_prev / dt), because
the part of k that removes an existing compression scales as 1 / dt^2: a k warm-started from a short step (one
that lands on a frame time) into a long one must not give a larger impulse than it had (seen: 70 m/s after a 1 us
step).

First step: k starts hydrostatic, k = g (local surface height - z) (Jacobi alone needs thousands of iterations to
build the pressure of a 30-layer column from zero, and the column would fall onto the floor meanwhile).

Step order (the paper's loop, rotated so that a step starts from positions only: a restore or an external change
of x or v needs no cached state):
  1. sort, neighbour tables, rho^, D, g at x (two coincident particles, clamped into a corner, are split along x
     as in pbf.py: the spiky gradient vanishes at r = 0);   2. divergence solve on v;
  3. dt = min(cfl spacing / v_max, max_dt, dt_limit), a remaining time between 1 and 2 steps split in halves
     (no sliver steps);
  4. non-pressure forces: v += dt (g + viscosity), the Laplacian form of Monaghan 2005 / SPlisHSPlasH's "standard"
     viscosity a_i = 2 (d + 2) nu [sum_j (v_ij . x_ij) / (r^2 + 0.01 h^2) g_ij + the same with the walls at rest],
     then XSPH smoothing v_i += c sum_j V (v_j - v_i) W_ij (c = ``xsph`` per step, as in pbf.py);
  5. density solve on v;   6. x += dt v, clamped into the tank box a quarter spacing inside the walls (a last
     resort, as in pbf.py).
The density reported (``rho``, fluid.density_error) is that of step 1, i.e. at the positions the step started
from (the state one step before the returned one, which is a CFL step of <= cfl spacings of motion).
Known limits: the Jacobi residual of every step stays in the velocity (mirror 2 is not exactly energy-neutral
either), so a resting tank keeps a ~0.02-0.1 m/s jitter that only viscosity removes, and the time-averaged
pressure of a resting tank is 5-30 % above rho g depth (test_dfsph.py); see the benchmark for speed.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.config.schema import check_settings, setting
from water_sim.constants import GRAVITY, WATER_DENSITY
from water_sim.particles.boundaries import boundary_kernel_sum
from water_sim.particles.kernels import JIT, constants, pick, spiky, spiky_grad_over_r, spiky_np
from water_sim.particles.neighbours import TABLE_CAP, neighbour_tables
from water_sim.particles.wcsph import ParticleSolver, lattice_gradient_correction

OMEGA = 0.5
FREE_TOL = 0.01
"""The divergence solver leaves particles with rho^ < 1 - FREE_TOL free to approach (the free surface and splashes:
SPlisHSPlasH skips particles with few neighbours for the same reason); otherwise it would push a surface apart
that is not compressed at all."""
DENSITY_WARM_START = 1.0
DIVERGENCE_WARM_START = 0.5
BOUNDARY_MIRROR = 2.0
BOUNDARY_CAP = True
FIX_SPEED = 0.1
"""m/s. The density solver removes an EXISTING compression (the part of rho^ - 1 that the velocities did not
predict) at most by dt FIX_SPEED / spacing per step, the compression that an approach at FIX_SPEED across one
spacing would make; the predicted compression from the velocities is always removed in full. Removed in one
step, a particle found 7.7 % compressed (the start lattice in a tank corner, where Akinci's psi over-weights the
wall; an impact) is shot out at several m/s, the faster the shorter the step (seen: a resting 1200-particle tank
splashing at 4 m/s within 3 steps of 0.2 ms)."""
MAX_FACTOR = 10.0
MIN_DENSITY_ITERATIONS = 2
MIN_DIVERGENCE_ITERATIONS = 1
MIN_STEP = 2e-5
"""s: advance_to stops this close to a requested time instead of a sliver step (the density solve corrects the
whole density error within the step, so a tiny dt would turn it into a large velocity)."""


@nb.njit(inline="always", **JIT)
def _spiky_w_grad(r2, h, c_w, c_grad):
    """(W_spiky, dW_spiky/dr / r) with one square root; both 0 outside the support, the gradient 0 at r = 0."""
    inv = np.float32(1.0) / math.sqrt(max(r2, h * h * np.float32(1e-12)))
    q = max(h - r2 * inv, r2 * 0.0)
    gq = c_grad * q * q * inv
    if r2 <= 0.0:
        gq = r2 * 0.0
    return c_w * q * q * q, gq


@nb.njit(parallel=True, **JIT)
def _density_factor(x, cnt, tab, bx, bcnt, btab, bvol, h, c_w, c_grad, vol, mirror, gamma, inv_dim, off, nbr, g, gb,
                    rho_hat, inv_d, gain):
    """rho^_i, the packed (CSR, offsets off) neighbour list nbr with its gradients g (nnz, 3), G_b (3, n) and
    1 / (gamma D_i) (0 where D_i vanishes: no neighbours)."""
    self_w = vol * c_w * h * h * h
    tiny = np.float32(1e-3) * h
    tiny2 = tiny * tiny
    for i in nb.prange(x.shape[1]):
        xi = x[0, i]
        yi = x[1, i]
        zi = x[2, i]
        r_ = self_w
        fx = np.float32(0.0)
        fy = np.float32(0.0)
        fz = np.float32(0.0)
        s2 = np.float32(0.0)
        sr = np.float32(0.0)
        o = off[i]
        for k in range(cnt[i]):
            j = tab[i, k]
            dx = xi - x[0, j]
            dy = yi - x[1, j]
            dz = zi - x[2, j]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < tiny2:                       # coincident (two clamped into a corner): the gradient vanishes;
                dx = tiny if i > j else -tiny    # split along x, antisymmetric in (i, j), as pbf.py does
                r2 = dx * dx + dy * dy + dz * dz
            w, f = _spiky_w_grad(r2, h, c_w, c_grad)
            r_ += vol * w
            f *= vol
            nbr[o + k] = j
            g[o + k, 0] = f * dx
            g[o + k, 1] = f * dy
            g[o + k, 2] = f * dz
            fx += f * dx
            fy += f * dy
            fz += f * dz
            s2 += f * f * r2
            sr += f * r2
        bxs = np.float32(0.0)
        bys = np.float32(0.0)
        bzs = np.float32(0.0)
        for k in range(bcnt[i]):
            j = btab[i, k]
            dx = xi - bx[0, j]
            dy = yi - bx[1, j]
            dz = zi - bx[2, j]
            r2 = dx * dx + dy * dy + dz * dz
            w, f = _spiky_w_grad(r2, h, c_w, c_grad)
            r_ += bvol[j] * w
            f *= bvol[j]
            bxs += f * dx
            bys += f * dy
            bzs += f * dz
            sr += f * r2
        gain[i] = -gamma * sr * inv_dim
        gb[0, i] = bxs
        gb[1, i] = bys
        gb[2, i] = bzs
        rho_hat[i] = r_
        d = (fx + mirror * bxs) * (fx + bxs) + (fy + mirror * bys) * (fy + bys) + (fz + mirror * bzs) * (fz + bzs) + s2
        inv_d[i] = np.float32(1.0) / (gamma * d) if d > np.float32(1e-6) * s2 + np.float32(1e-30) else np.float32(0.0)


@nb.njit(parallel=True, **JIT)
def _stiffness(v, rho_hat, off, nbr, g, gb, inv_d, dt, density, omega, max_fix, free_tol, k, dk, worst):
    """One Jacobi pass: the predicted error e_i of every particle and the stiffness change dk_i (projected so that
    k_i + dk_i >= 0; k_i updated); returns the sum of max(e_i, 0) (density: predicted compression; divergence:
    dt max(div_i, 0))."""
    err = np.float32(0.0)
    inv_dt = np.float32(1.0) / dt
    for i in nb.prange(v.shape[1]):
        vxi = v[0, i]
        vyi = v[1, i]
        vzi = v[2, i]
        div = vxi * gb[0, i] + vyi * gb[1, i] + vzi * gb[2, i]
        for p in range(np.uint64(off[i]), np.uint64(off[i + 1])):
            j = nbr[p]
            div += (vxi - v[0, j]) * g[p, 0] + (vyi - v[1, j]) * g[p, 1] + (vzi - v[2, j]) * g[p, 2]
        e = dt * div
        if density:
            e += min(rho_hat[i] - np.float32(1.0), max_fix)
        elif rho_hat[i] < np.float32(1.0) - free_tol:
            e = min(e, np.float32(0.0))   # not compressed: free to approach (free surface), only releases k
        d = max(omega * e * inv_d[i] * inv_dt * inv_dt, -k[i])
        k[i] += d
        dk[i] = d
        if k[i] > 0.0 or e > 0.0:     # the residual of the unilateral condition: an active pressure must also
            err += abs(e)             # not over-expand (a warm start would otherwise keep pumping)
        worst[i] = e
    return err


@nb.njit(parallel=True, **JIT)
def _apply(v, dk, off, nbr, g, gb, mirror, dt):
    """v_i -= dt [sum_j (dk_i + dk_j) g_ij + mirror dk_i G_b,i] (dt here is gamma dt)."""
    for i in nb.prange(v.shape[1]):
        di = dk[i]
        ax = mirror * di * gb[0, i]
        ay = mirror * di * gb[1, i]
        az = mirror * di * gb[2, i]
        for p in range(np.uint64(off[i]), np.uint64(off[i + 1])):
            s = di + dk[nbr[p]]
            ax += s * g[p, 0]
            ay += s * g[p, 1]
            az += s * g[p, 2]
        v[0, i] -= dt * ax
        v[1, i] -= dt * ay
        v[2, i] -= dt * az


@nb.njit(parallel=True, **JIT)
def _non_pressure(x, v, off, nbr, g, bx, bcnt, btab, bvol, h, c_grad, c_w, vol, xsph, visc, bvisc, eps, dt, gx, gy,
                  gz, vout):
    """vout = v + dt (g + visc sum_j (v_ij . x_ij) / (r^2 + eps) g_ij + bvisc sum_b (v_i . x_ib) / (r^2 + eps)
    V_b grad W_ib); visc = 2 (d + 2) nu, bvisc = 2 (d + 2) nu_wall (walls at rest)."""
    for i in nb.prange(x.shape[1]):
        xi = x[0, i]
        yi = x[1, i]
        zi = x[2, i]
        vxi = v[0, i]
        vyi = v[1, i]
        vzi = v[2, i]
        ax = np.float32(0.0)
        ay = np.float32(0.0)
        az = np.float32(0.0)
        sx = np.float32(0.0)
        sy = np.float32(0.0)
        sz = np.float32(0.0)
        for p in range(np.uint64(off[i]), np.uint64(off[i + 1])):
            j = nbr[p]
            dx = xi - x[0, j]
            dy = yi - x[1, j]
            dz = zi - x[2, j]
            r2 = dx * dx + dy * dy + dz * dz
            vr = (vxi - v[0, j]) * dx + (vyi - v[1, j]) * dy + (vzi - v[2, j]) * dz
            f = vr / (r2 + eps)
            ax += f * g[p, 0]
            ay += f * g[p, 1]
            az += f * g[p, 2]
            w = xsph * vol * spiky(r2, h, c_w)
            sx += w * (v[0, j] - vxi)
            sy += w * (v[1, j] - vyi)
            sz += w * (v[2, j] - vzi)
        bxs = np.float32(0.0)
        bys = np.float32(0.0)
        bzs = np.float32(0.0)
        for kk in range(bcnt[i]):
            j = btab[i, kk]
            dx = xi - bx[0, j]
            dy = yi - bx[1, j]
            dz = zi - bx[2, j]
            r2 = dx * dx + dy * dy + dz * dz
            f = (vxi * dx + vyi * dy + vzi * dz) / (r2 + eps) * bvol[j] * spiky_grad_over_r(r2, h, c_grad)
            bxs += f * dx
            bys += f * dy
            bzs += f * dz
        vout[0, i] = vxi + sx + dt * (visc * ax + bvisc * bxs + gx)
        vout[1, i] = vyi + sy + dt * (visc * ay + bvisc * bys + gy)
        vout[2, i] = vzi + sz + dt * (visc * az + bvisc * bzs + gz)


@nb.njit(parallel=True, **JIT)
def _advect_pressure(x, v, dt, k, rho_hat, gain, rho0, lo, hi, rho, p):
    """x += dt v, clamped into the tank box [lo, hi] (the velocity into a wall zeroed there); rho = rho0 rho^;
    p = rho0 rho^2 (k_density + k_divergence) (k rows 0, 1)."""
    for i in nb.prange(x.shape[1]):
        for r in range(3):
            xr = x[r, i] + dt * v[r, i]
            if xr < lo[r]:
                xr = lo[r]
                v[r, i] = max(v[r, i], np.float32(0.0))
            elif xr > hi[r]:
                xr = hi[r]
                v[r, i] = min(v[r, i], np.float32(0.0))
            x[r, i] = xr
        q = rho_hat[i]
        rho[i] = rho0 * q
        p[i] = rho0 * q * q * gain[i] * (k[0, i] + k[1, i])


def spiky_volumes(spacing: float, h: float, dim: int) -> float:
    """V with V sum_j W_spiky(x_ij) = 1 over an infinite lattice of ``spacing`` (the particle itself included)."""
    k = constants(h, dim)
    n = int(math.ceil(h / spacing))
    r = np.arange(-n, n + 1) * spacing
    grids = np.meshgrid(*([r] * dim), indexing="ij")
    rr = np.sqrt(sum(gr * gr for gr in grids))
    return 1.0 / float(np.where(rr < h, k.spiky * (h - rr) ** 3, 0.0).sum())


def boundary_volumes(boundary, grid, h: float, dim: int) -> np.ndarray:
    """V_b = 1 / sum_b' W_spiky(x_b - x_b') over the boundary particles (Akinci 2012, with the spiky kernel)."""
    sums = boundary_kernel_sum(boundary.pos, boundary.starts, grid, lambda r: spiky_np(r, h, dim))
    return (1.0 / sums).astype(np.float32)


@dataclass(frozen=True)
class DFSPHSettings:
    max_error: float = setting(0.001, "Density solver: mean compression target (fraction of rho0)", low=1e-5,
                               high=0.05)
    max_div_error: float = setting(0.001, "Divergence solver: mean dt div(v) target", low=1e-5, high=0.05)
    max_iterations: int = setting(100, "Iterations per solver and step at most", low=1, high=1000)
    viscosity: float = setting(1e-4, "Kinematic viscosity nu of fluid and walls", unit="m^2/s", low=0.0, high=0.1)
    xsph: float = setting(0.02, "XSPH velocity smoothing c per step", low=0.0, high=0.5)
    max_dt: float = setting(0.005, "Step cap (the step is CFL-adaptive below it)", unit="s", low=1e-5, high=0.05)
    cfl: float = setting(0.4, "CFL number: dt = cfl spacing / max speed", low=0.05, high=1.0)

    def __post_init__(self):
        check_settings(self)


class DFSPH(ParticleSolver):
    name = "dfsph"
    Settings = DFSPHSettings

    @classmethod
    def from_scene(cls, geometry, config) -> "DFSPH":
        s = config.solver_settings
        return cls(geometry.fluid, geometry.boundary, config.dimensions, config.particle_spacing, geometry.domain_hi,
                   max_error=s.max_error, max_div_error=s.max_div_error, max_iterations=s.max_iterations,
                   cfl=s.cfl, max_dt=s.max_dt, viscosity=s.viscosity, xsph=s.xsph, gravity=config.gravity)

    def __init__(self, fluid_points, boundary_points, dim, spacing, domain_hi, max_error: float = 0.001,
                 max_div_error: float = 0.001, max_iterations: int = 100, cfl: float = 0.4,
                 max_dt: float = 0.005, viscosity: float = 1e-4, wall_viscosity: float | None = None,
                 xsph: float = 0.0,
                 rho0: float = WATER_DENSITY, gravity: float = GRAVITY):
        super().__init__(fluid_points, boundary_points, dim, spacing, domain_hi, rho0, gravity)
        for name, val, lo, hi in (("max_error", max_error, 1e-6, 0.1), ("max_div_error", max_div_error, 1e-6, 0.1),
                                  ("cfl", cfl, 0.01, 2.0), ("max_dt", max_dt, 1e-6, 0.1),
                                  ("viscosity", viscosity, 0.0, 1.0)):
            if not (math.isfinite(val) and lo <= val <= hi):
                raise ValueError(f"{name} must be in [{lo}, {hi}], got {val}")
        if not 1 <= int(max_iterations) <= 1000:
            raise ValueError(f"max_iterations must be in [1, 1000], got {max_iterations}")
        self.max_error = float(max_error)
        self.max_div_error = float(max_div_error)
        self.max_iterations = int(max_iterations)
        self.cfl = float(cfl)
        self.max_dt = float(max_dt)
        self.viscosity = float(viscosity)
        self.xsph = float(xsph)
        self.wall_viscosity = float(viscosity if wall_viscosity is None else wall_viscosity)
        self.min_step = MIN_STEP
        self.omega = OMEGA
        self.vol = spiky_volumes(self.spacing, self.h, dim)
        self.mass = self.rho0 * self.vol
        # wcsph.lattice_gradient_correction with these volumes (0.78 V_poly6 in 2D): 1.43 in 2D
        self.gamma = lattice_gradient_correction(self.spacing, self.h, dim, self.mass, self.rho0)
        self.bvol = boundary_volumes(self.boundary, self.grid, self.h, dim)
        if BOUNDARY_CAP:
            self.bvol = np.minimum(self.bvol, np.float32(self.vol))
        n = self.n
        cap = TABLE_CAP[dim]
        self.cnt = np.zeros(n, np.int32)
        self.tab = np.zeros((n, cap), np.int32)
        self.bcnt = np.zeros(n, np.int32)
        self.btab = np.zeros((n, cap), np.int32)
        self.off = np.zeros(n + 1, np.int64)
        self.nbr = np.zeros(n * cap, np.int32)
        self.gtab = np.zeros((n * cap, 3), np.float32)
        self.gb = np.zeros((3, n), np.float32)
        self.rho_hat = np.ones(n, np.float32)
        self.inv_d = np.zeros(n, np.float32)
        self.gain = np.ones(n, np.float32)
        self.kw = np.zeros((3, n), np.float32)      # rows: k of the density solver, of the divergence solver
        self.dk = np.zeros(n, np.float32)
        self.worst = np.zeros(n, np.float32)
        self.vn = np.zeros((3, n), np.float32)
        self.overflow = 0
        q = 0.25 * self.spacing         # the last resort against leaking through the wall particles (as pbf.py)
        self.box_lo = np.full(3, -1e6, np.float32)
        self.box_hi = np.full(3, 1e6, np.float32)
        self.box_lo[:dim] = q
        self.box_hi[:dim] = np.asarray(domain_hi, np.float32) - q
        self.box_hi[dim - 1] = np.float32(1e6)        # open top
        if dim == 2:
            self.box_lo[2] = self.box_hi[2] = 0.0
        self.iterations = 0              # density-solver iterations of the last step
        self.div_iterations = 0          # divergence-solver iterations of the last step
        self.density_error_predicted = 0.0   # mean residual after the last density solve
        self.last_dt = 0.0
        self._hydrostatic_start(gravity)
        self.timings = {"neighbours": 0.0, "density": 0.0, "divergence": 0.0, "pressure": 0.0, "integration": 0.0}

    def _hydrostatic_start(self, gravity: float) -> None:
        """Warm start of the first step: k = g (local surface height - z), the surface of each column of width h
        being its highest particle + spacing / 2 (Jacobi alone needs thousands of iterations to build the
        pressure of a 30-layer column from zero; the first step would let the column fall onto the floor)."""
        if self.n == 0:
            return
        up = self.dim - 1
        z = self.x[up].astype(np.float64)
        key = np.floor(self.x[0] / self.h).astype(np.int64)
        if self.dim == 3:
            key = key * 100003 + np.floor(self.x[1] / self.h).astype(np.int64)
        _, inv = np.unique(key, return_inverse=True)
        top = np.full(inv.max() + 1, -np.inf)
        np.maximum.at(top, inv, z)
        self.kw[0] = (gravity * np.maximum(top[inv] + 0.5 * self.spacing - z, 0.0)).astype(np.float32)
        self.last_dt = self.max_dt

    def _solve(self, row: int, dt: float, density: bool, eta: float, min_iter: int, warm: float) -> tuple[int, float]:
        """Relaxed Jacobi iterations accumulating k row ``row``, warm-started from warm x the previous step's k;
        returns (iterations, mean residual)."""
        f32 = np.float32
        n = self.n
        k = self.kw[row]
        args = (self.off, self.nbr, self.gtab, self.gb)
        apply = pick(_apply, n)
        stiff = pick(_stiffness, n)
        if warm > 0.0:
            k *= f32(warm)
            apply(self.v, k, *args, f32(BOUNDARY_MIRROR), f32(self.gamma * dt))
        else:
            k[:] = 0.0
        max_fix = f32(FIX_SPEED * dt / self.spacing)
        it, err = 0, 0.0
        while it < self.max_iterations:
            err = float(stiff(self.v, self.rho_hat, *args, self.inv_d, f32(dt), density, f32(self.omega), max_fix,
                              f32(FREE_TOL), k, self.dk, self.worst)) / max(n, 1)
            if it >= min_iter and err <= eta and self.worst.max() <= MAX_FACTOR * eta:
                break           # this pass's dk is not applied: the error is already below the target
            apply(self.v, self.dk, *args, f32(BOUNDARY_MIRROR), f32(self.gamma * dt))
            it += 1
        return it, err

    def step(self, dt_limit: float = math.inf) -> float:
        f32 = np.float32
        b = self.boundary
        n = self.n
        t0 = time.perf_counter()
        starts = self._sort(extra3=("kw",))
        lo, inv_h, nx, ny, nz = self._g()
        over = pick(neighbour_tables, n)(self.x, starts, b.pos, b.starts, lo, inv_h, nx, ny, nz, f32(self.h ** 2),
                                         self.cnt, self.tab, self.bcnt, self.btab)
        self.overflow = max(self.overflow, int(over))
        np.cumsum(self.cnt, out=self.off[1:])
        t1 = time.perf_counter()
        pick(_density_factor, n)(self.x, self.cnt, self.tab, b.pos, self.bcnt, self.btab, self.bvol, f32(self.h),
                                 f32(self.kernel.spiky), f32(self.kernel.spiky_grad), f32(self.vol),
                                 f32(BOUNDARY_MIRROR), f32(self.gamma), f32(1.0 / self.dim), self.off, self.nbr,
                                 self.gtab, self.gb, self.rho_hat, self.inv_d, self.gain)
        t2 = time.perf_counter()
        dt_div = self.last_dt if self.last_dt > 0 else self.max_dt    # the divergence update does not depend on it
        self.div_iterations, _ = self._solve(1, dt_div, False, self.max_div_error, MIN_DIVERGENCE_ITERATIONS,
                                             DIVERGENCE_WARM_START)
        t3 = time.perf_counter()
        v_max = self.max_speed()
        dt = min(self.max_dt, self.cfl * self.spacing / max(v_max, 1e-9))
        if dt < dt_limit < 2.0 * dt:
            dt = 0.5 * dt_limit
        dt = min(dt, dt_limit)
        c = 2 * (self.dim + 2)
        pick(_non_pressure, n)(self.x, self.v, self.off, self.nbr, self.gtab, b.pos, self.bcnt, self.btab, self.bvol,
                               f32(self.h), f32(self.kernel.spiky_grad), f32(self.kernel.spiky), f32(self.vol),
                               f32(self.xsph), f32(c * self.viscosity),
                               f32(c * self.wall_viscosity), f32(0.01 * self.h ** 2), f32(dt), self.g[0], self.g[1],
                               self.g[2], self.vn)
        self.v, self.vn = self.vn, self.v
        t4 = time.perf_counter()
        warm = DENSITY_WARM_START * min(1.0, self.last_dt / dt)      # never a larger impulse than last step's
        self.iterations, self.density_error_predicted = self._solve(0, dt, True, self.max_error,
                                                                    MIN_DENSITY_ITERATIONS, warm)
        t5 = time.perf_counter()
        pick(_advect_pressure, n)(self.x, self.v, f32(dt), self.kw, self.rho_hat, self.gain, f32(self.rho0),
                                  self.box_lo, self.box_hi, self.rho, self.p)
        t6 = time.perf_counter()
        self._count_step(neighbours=t1 - t0, density=t2 - t1, divergence=t3 - t2, pressure=t5 - t4,
                         integration=(t4 - t3) + (t6 - t5))
        self.last_dt = dt
        return dt

    def state(self):
        s = super().state()
        s["kw"] = self.kw.copy()
        s["last_dt"] = np.array(self.last_dt)
        return s

    def restore(self, state):
        state = dict(state)
        self.last_dt = float(state.pop("last_dt", 0.0))
        super().restore(state)
