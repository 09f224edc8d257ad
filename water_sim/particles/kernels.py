"""SPH smoothing kernels of Mueller, Charypar & Gross 2003 ("Particle-Based Fluid Simulation for Interactive
Applications", SCA 2003), support radius h, for 2 and 3 dimensions (docs/references.md, section SPH kernels).

3D (the paper):  poly6 315/(64 pi h^9) (h^2 - r^2)^3;  spiky 15/(pi h^6) (h - r)^3, gradient
                 -45/(pi h^6) (h - r)^2 r_hat;  viscosity 15/(2 pi h^3) (-r^3/(2h^3) + r^2/h^2 + h/(2r) - 1),
                 Laplacian 45/(pi h^6) (h - r).
2D (normalised over the disc, computed):  poly6 4/(pi h^8);  spiky 10/(pi h^5), so its gradient is
                 -30/(pi h^5) (h - r)^2 r_hat (the often-copied -10/(pi h^5) is NOT the derivative);
                 viscosity 10/(3 pi h^2). The 2D Laplacian of the viscosity kernel is W'' + W'/r =
                 C (4/h^2 - 9 r/(2 h^3) + h/(2 r^3)): unlike 3D it keeps an r^-3 term, so the solvers here use
                 Monaghan's artificial viscosity instead (wcsph.py) and it is given only for completeness.
Every kernel integrates to 1 over its support (test_sph_kernels).

The numba versions take the precomputed coefficient (``KernelConstants``) and squared distances so the neighbour
loops stay branch-light; the numpy versions (``*_np``) are for tests and set-up.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.jit import serial_twin

JIT = dict(cache=True, fastmath=True, error_model="numpy", nogil=True)
"""numba options of every particle kernel (docs/performance.md, section numba traps: error_model='numpy' lets
divisions vectorise)."""
PARALLEL_FROM = 2000
"""Below this many particles the serial build of a kernel runs: a parallel region costs ~70-140 us here (measured:
a 1200-particle WCSPH step took 1.09 ms with all five kernels parallel)."""
_SERIAL = {}


def pick(kernel, n: int):
    """The parallel numba kernel for n >= PARALLEL_FROM, else its serial build (compiled on first use)."""
    if n >= PARALLEL_FROM:
        return kernel
    ser = _SERIAL.get(kernel)
    if ser is None:
        ser = _SERIAL[kernel] = nb.njit(**JIT)(serial_twin(kernel.py_func))
    return ser


@dataclass(frozen=True)
class KernelConstants:
    h: float
    dim: int
    poly6: float        # W = poly6 (h^2 - r^2)^3
    spiky: float        # W = spiky (h - r)^3
    spiky_grad: float   # grad W = spiky_grad (h - r)^2 r_hat  (negative)
    visc: float         # W = visc (-r^3/(2h^3) + r^2/h^2 + h/(2r) - 1)
    visc_lap: float     # 3D: lap W = visc_lap (h - r)


def constants(h: float, dim: int) -> KernelConstants:
    h = float(h)
    if not (math.isfinite(h) and h > 0.0):
        raise ValueError(f"kernel support h must be finite and > 0, got {h}")
    if dim == 3:
        return KernelConstants(h, 3, 315.0 / (64.0 * math.pi * h ** 9), 15.0 / (math.pi * h ** 6),
                               -45.0 / (math.pi * h ** 6), 15.0 / (2.0 * math.pi * h ** 3), 45.0 / (math.pi * h ** 6))
    if dim == 2:
        c = 10.0 / (3.0 * math.pi * h ** 2)
        return KernelConstants(h, 2, 4.0 / (math.pi * h ** 8), 10.0 / (math.pi * h ** 5),
                               -30.0 / (math.pi * h ** 5), c, math.nan)
    raise ValueError(f"dim must be 2 or 3, got {dim}")


# --- numpy versions (tests, set-up) ------------------------------------------------------------------------

def poly6_np(r, h, dim):
    r = np.asarray(r, np.float64)
    return np.where(r < h, constants(h, dim).poly6 * np.clip(h * h - r * r, 0.0, None) ** 3, 0.0)


def spiky_np(r, h, dim):
    r = np.asarray(r, np.float64)
    return np.where(r < h, constants(h, dim).spiky * np.clip(h - r, 0.0, None) ** 3, 0.0)


def spiky_grad_np(r, h, dim):
    """Radial component dW/dr of the spiky kernel (the gradient is this times r_hat)."""
    r = np.asarray(r, np.float64)
    return np.where(r < h, constants(h, dim).spiky_grad * np.clip(h - r, 0.0, None) ** 2, 0.0)


def viscosity_np(r, h, dim):
    r = np.asarray(r, np.float64)
    rs = np.maximum(r, 1e-300)
    w = -rs ** 3 / (2 * h ** 3) + rs ** 2 / h ** 2 + h / (2 * rs) - 1.0
    return np.where(r < h, constants(h, dim).visc * w, 0.0)


def viscosity_laplacian_np(r, h, dim):
    r = np.asarray(r, np.float64)
    k = constants(h, dim)
    if dim == 3:
        return np.where(r < h, k.visc_lap * (h - r), 0.0)
    rs = np.maximum(r, 1e-300)
    return np.where(r < h, k.visc * (4.0 / h ** 2 - 4.5 * rs / h ** 3 + h / (2.0 * rs ** 3)), 0.0)


# --- numba versions (inlined into the neighbour loops) -----------------------------------------------------

@nb.njit(inline="always", **JIT)
def poly6(r2, h2, c_poly6):
    """W_poly6 from the squared distance; 0 outside the support. Branch-free (a max), so loops vectorise."""
    q = max(h2 - r2, r2 * 0.0)
    return c_poly6 * q * q * q


@nb.njit(inline="always", **JIT)
def spiky(r2, h, c_spiky):
    """W_spiky = c (h - r)^3 from the squared distance; 0 outside the support. Branch-free."""
    q = max(h - math.sqrt(r2), r2 * 0.0)
    return c_spiky * q * q * q


@nb.njit(inline="always", **JIT)
def spiky_grad_over_r(r2, h, c_grad):
    """dW_spiky/dr / r, so grad W = this * (x_i - x_j); 0 at r = 0 and outside the support. Branch-free (max and
    a select), so loops vectorise."""
    inv = 1.0 / math.sqrt(max(r2, h * h * 1e-12))
    r = r2 * inv
    q = max(h - r, r * 0.0)
    if r2 <= 0.0:
        q = r * 0.0
    return c_grad * q * q * inv


@nb.njit(inline="always", **JIT)
def viscosity_laplacian_3d(r2, h, c_lap):
    r = math.sqrt(r2)
    if r >= h:
        return r2 * 0.0
    return c_lap * (h - r)
