"""Vectorisable sin/cos for numba kernels.

This numba has no vectorised sin/cos and its scalar libm calls cost 2.5-7x in the hot loops (docs/performance.md,
section numba traps). The phase is reduced to [-pi, pi] in float64 (so t = 1e4 s keeps ~1e-12 rad),
then Taylor polynomials of degree 17 / 18 (remainder pi^19/19! = 2.3e-8) are evaluated in float32 by Horner:
absolute error below 1e-6, the float32 resolution of the fields.
"""
import math

import numba as nb
import numpy as np

TWO_PI = 2.0 * math.pi
INV_TWO_PI = 1.0 / TWO_PI

_S3, _S5, _S7, _S9 = -1 / 6, 1 / 120, -1 / 5040, 1 / 362880
_S11, _S13, _S15, _S17 = -1 / 39916800, 1 / 6227020800, -1 / 1307674368000, 1 / 355687428096000
_C2, _C4, _C6, _C8 = -1 / 2, 1 / 24, -1 / 720, 1 / 40320
_C10, _C12, _C14, _C16, _C18 = (-1 / 3628800, 1 / 479001600, -1 / 87178291200, 1 / 20922789888000,
                                -1 / 6402373705728000)


@nb.njit(inline="always", fastmath=True, error_model="numpy")
def reduce_phase(phase):
    """phase (float64) mapped to [-pi, pi], returned as float32."""
    return np.float32(phase - TWO_PI * math.floor(phase * INV_TWO_PI + 0.5))


@nb.njit(inline="always", fastmath=True, error_model="numpy")
def sincos_reduced(r):
    """(sin r, cos r) for float32 r in [-pi, pi]."""
    r2 = r * r
    s = np.float32(_S17)
    s = s * r2 + np.float32(_S15)
    s = s * r2 + np.float32(_S13)
    s = s * r2 + np.float32(_S11)
    s = s * r2 + np.float32(_S9)
    s = s * r2 + np.float32(_S7)
    s = s * r2 + np.float32(_S5)
    s = s * r2 + np.float32(_S3)
    s = (s * r2 + np.float32(1.0)) * r
    c = np.float32(_C18)
    c = c * r2 + np.float32(_C16)
    c = c * r2 + np.float32(_C14)
    c = c * r2 + np.float32(_C12)
    c = c * r2 + np.float32(_C10)
    c = c * r2 + np.float32(_C8)
    c = c * r2 + np.float32(_C6)
    c = c * r2 + np.float32(_C4)
    c = c * r2 + np.float32(_C2)
    c = c * r2 + np.float32(1.0)
    return s, c


@nb.njit(inline="always", fastmath=True, error_model="numpy")
def sincos(phase):
    """(sin, cos) of a float64 phase of any size, as float32."""
    return sincos_reduced(reduce_phase(phase))
