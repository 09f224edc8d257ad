"""Periodic cubic B-spline evaluation of fields on a patch grid.

A cubic B-spline through the grid values needs coefficients c with c * [1/6, 2/3, 1/6] = values (Unser, "Splines:
a perfect fit for signal and image processing", IEEE SPM 1999). For spectral fields that prefilter is a division by
its transfer function B(kappa) = (2 + cos kappa) / 3 per axis in the spectrum (``bspline_transfer``), so the FFT
delivers the coefficients directly. The spline is C2, fourth-order accurate, and exact at the nodes.
"""
import math

import numba as nb
import numpy as np


def bspline_transfer(kappa):
    """Transfer function of the sampled cubic B-spline [1/6, 2/3, 1/6] at phase step kappa = k dx (rad)."""
    return (2.0 + np.cos(kappa)) / 3.0


@nb.njit(cache=True, fastmath=True, error_model="numpy", nogil=True)
def _interpolate_bspline(planes, u, v, out):
    n_planes, rows, cols = planes.shape
    sixth = 1.0 / 6.0
    for p in range(u.size):
        fu = math.floor(u[p])
        fv = math.floor(v[p])
        tu = u[p] - fu
        tv = v[p] - fv
        j0 = int(fu) % cols
        i0 = int(fv) % rows
        su = 1.0 - tu
        sv = 1.0 - tv
        wu0 = sixth * su * su * su
        wu1 = sixth * (3.0 * tu * tu * tu - 6.0 * tu * tu + 4.0)
        wu2 = sixth * (-3.0 * tu * tu * tu + 3.0 * tu * tu + 3.0 * tu + 1.0)
        wu3 = sixth * tu * tu * tu
        wv0 = sixth * sv * sv * sv
        wv1 = sixth * (3.0 * tv * tv * tv - 6.0 * tv * tv + 4.0)
        wv2 = sixth * (-3.0 * tv * tv * tv + 3.0 * tv * tv + 3.0 * tv + 1.0)
        wv3 = sixth * tv * tv * tv
        jm = (j0 - 1) % cols
        j1 = (j0 + 1) % cols
        j2 = (j0 + 2) % cols
        im = (i0 - 1) % rows
        i1 = (i0 + 1) % rows
        i2 = (i0 + 2) % rows
        for f in range(n_planes):
            c = planes[f]
            value = (wv0 * (wu0 * c[im, jm] + wu1 * c[im, j0] + wu2 * c[im, j1] + wu3 * c[im, j2])
                     + wv1 * (wu0 * c[i0, jm] + wu1 * c[i0, j0] + wu2 * c[i0, j1] + wu3 * c[i0, j2])
                     + wv2 * (wu0 * c[i1, jm] + wu1 * c[i1, j0] + wu2 * c[i1, j1] + wu3 * c[i1, j2])
                     + wv3 * (wu0 * c[i2, jm] + wu1 * c[i2, j0] + wu2 * c[i2, j1] + wu3 * c[i2, j2]))
            out[2 * f, p] = value.real
            out[2 * f + 1, p] = value.imag


def interpolate_bspline(planes: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Values at fractional grid coordinates (u along cols, v along rows; node (0, 0) at u = v = 0, periodic) of
    the periodic cubic splines whose B-spline coefficients are the complex ``planes`` (P, rows, cols), each holding
    two real fields (re, im). Returns (2P, n) float64: re of plane 0, im of plane 0, re of plane 1, ..."""
    planes = np.ascontiguousarray(planes)
    u = np.ascontiguousarray(u, dtype=np.float64)
    v = np.ascontiguousarray(v, dtype=np.float64)
    out = np.empty((2 * planes.shape[0], u.size), dtype=np.float64)
    _interpolate_bspline(planes, u, v, out)
    return out


@nb.njit(inline="always", fastmath=True, error_model="numpy")
def _wrapped_stencil(x, size):
    """Cell index of x wrapped into [0, size), its fraction, and the 4 stencil indices (i-1 .. i+2), without
    integer division (the modulo of the naive version cost ~40% of an evaluation)."""
    x = x - size * math.floor(x / size)
    i = int(x)
    if i >= size:   # x rounded up to size
        i = 0
    t = np.float32(x - i)
    im = i - 1 if i > 0 else size - 1
    i1 = i + 1 if i + 1 < size else 0
    i2 = i1 + 1 if i1 + 1 < size else 0
    return t, im, i, i1, i2


@nb.njit(inline="always", fastmath=True, error_model="numpy")
def _bspline_weights(t):
    s = np.float32(1.0) - t
    sixth = np.float32(1.0 / 6.0)
    t2 = t * t
    t3 = t2 * t
    return (sixth * s * s * s, sixth * (np.float32(3.0) * t3 - np.float32(6.0) * t2 + np.float32(4.0)),
            sixth * (np.float32(-3.0) * t3 + np.float32(3.0) * t2 + np.float32(3.0) * t + np.float32(1.0)),
            sixth * t3)


@nb.njit(inline="always", fastmath=True, error_model="numpy")
def _spline_planes4(planes, u, v):
    """The 4 packed planes' splines at (u, v) (float32 arithmetic): a tuple of 4 complex64 values."""
    rows, cols = planes.shape[1], planes.shape[2]
    tu, jm, j0, j1, j2 = _wrapped_stencil(u, cols)
    tv, im, i0, i1, i2 = _wrapped_stencil(v, rows)
    wu0, wu1, wu2, wu3 = _bspline_weights(tu)
    wv = _bspline_weights(tv)
    ii = (im, i0, i1, i2)
    a0 = np.complex64(0)
    a1 = np.complex64(0)
    a2 = np.complex64(0)
    a3 = np.complex64(0)
    for a in range(4):
        i = ii[a]
        w = wv[a]
        r0 = planes[0, i]
        r1 = planes[1, i]
        r2 = planes[2, i]
        r3 = planes[3, i]
        a0 += w * (wu0 * r0[jm] + wu1 * r0[j0] + wu2 * r0[j1] + wu3 * r0[j2])
        a1 += w * (wu0 * r1[jm] + wu1 * r1[j0] + wu2 * r1[j1] + wu3 * r1[j2])
        a2 += w * (wu0 * r2[jm] + wu1 * r2[j0] + wu2 * r2[j1] + wu3 * r2[j2])
        a3 += w * (wu0 * r3[jm] + wu1 * r3[j0] + wu2 * r3[j1] + wu3 * r3[j2])
    return a0, a1, a2, a3


@nb.njit(cache=True, fastmath=True, error_model="numpy", parallel=True, nogil=True)
def _invert_spline_sheet(planes, u, v, lam, cells_per_metre, tolerance, accept_step, iterations, out, u0_out,
                         v0_out):
    """For each query point (u, v) (grid cells), Newton on u0 + lam D(u0) = u with the splines of the packed sheet
    planes (PACKED_LAYOUT, B-spline coefficients), starting from (u0_out, v0_out); writes the 8 FIELD_NAMES at the
    solution and the labels into u0_out, v0_out.

    Converged when the residual is below ``tolerance``, or when a Newton step is below ``accept_step``: the
    residual after such a step is ~|D''| step^2, far below tolerance, and the height moves along its slope by the
    step (error ~|h''| step^2 / 2); the other fields keep their values of the last evaluation. This saves ~17% of
    the evaluations of a height map with identical results to 1e-6 m.
    """
    for p in nb.prange(u.size):
        uq = u[p]
        vq = v[p]
        u0 = u0_out[p]
        v0 = v0_out[p]
        a0, a1, a2, a3 = _spline_planes4(planes, u0, v0)
        height = a0.real
        for _ in range(iterations):
            ru = u0 + lam * a0.imag * cells_per_metre - uq
            rv = v0 + lam * a1.real * cells_per_metre - vq
            if abs(ru) <= tolerance and abs(rv) <= tolerance:
                break
            ja = 1.0 + lam * a2.imag
            jb = 1.0 + lam * a3.real
            jc = lam * a3.imag
            det = ja * jb - jc * jc
            if det > 0.05:
                du = (jb * ru - jc * rv) / det
                dv = (ja * rv - jc * ru) / det
            else:   # near a fold the Newton step is unbounded: fixed-point step
                du = ru
                dv = rv
            u0 -= du
            v0 -= dv
            if det > 0.05 and abs(du) <= accept_step and abs(dv) <= accept_step:
                height = a0.real - (a1.imag * du + a2.real * dv) / cells_per_metre
                break
            a0, a1, a2, a3 = _spline_planes4(planes, u0, v0)
            height = a0.real
        out[0, p] = height
        out[1, p] = a0.imag
        out[2, p] = a1.real
        out[3, p] = a1.imag
        out[4, p] = a2.real
        out[5, p] = a2.imag
        out[6, p] = a3.real
        out[7, p] = a3.imag
        u0_out[p] = u0
        v0_out[p] = v0


ACCEPT_STEP = 1e-4
"""m: a Newton step this small ends the inversion (see _invert_spline_sheet)."""


def invert_spline_sheet(planes: np.ndarray, u: np.ndarray, v: np.ndarray, lam: float, resolution: float,
                        tolerance: float, iterations: int, u_start=None, v_start=None):
    """Displacement inversion on the spline of a packed sheet (see procedural.ProceduralSurface.invert_displacement
    for the method), from the query points or a better start: returns (fields (8, n), u0, v0), labels in cells."""
    u = np.ascontiguousarray(u, dtype=np.float64)
    v = np.ascontiguousarray(v, dtype=np.float64)
    out = np.empty((8, u.size), dtype=np.float64)
    u0 = np.array(u if u_start is None else u_start, dtype=np.float64)
    v0 = np.array(v if v_start is None else v_start, dtype=np.float64)
    _invert_spline_sheet(planes, u, v, float(lam), 1.0 / resolution, tolerance / resolution,
                         ACCEPT_STEP / resolution, int(iterations), out, u0, v0)
    return out, u0, v0
