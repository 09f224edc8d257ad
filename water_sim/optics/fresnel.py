"""Exact Fresnel reflectance of a smooth dielectric interface and Snell refraction of direction vectors.

Amplitude coefficients (Born & Wolf, Principles of Optics, 1.5.2), incidence angle i, transmission angle t with
n1 sin i = n2 sin t:
    r_s = (n1 cos i - n2 cos t) / (n1 cos i + n2 cos t),   r_p = (n2 cos i - n1 cos t) / (n2 cos i + n1 cos t),
R_s = r_s^2, R_p = r_p^2, unpolarised R = (R_s + R_p) / 2, T = 1 - R (no absorption). Beyond the critical angle
asin(n2/n1) (only from the denser side) sin t > 1: total internal reflection, R = 1.

Refraction (Snell in vector form; e.g. Glassner, An Introduction to Ray Tracing, 1989): with unit incident d,
unit normal m on the incident side (d . m < 0), eta = n1/n2, c = -d . m,
    t = eta d + (eta c - sqrt(1 - eta^2 (1 - c^2))) m,
a unit vector; the square root's argument < 0 is TIR.

The scalar numba functions are the one implementation: the numpy-facing functions loop them over arrays and the
caustics kernel inlines them.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

JIT = dict(cache=True, fastmath=False, error_model="numpy", nogil=True)
"""fastmath off: TIR and grazing-angle branches compare against exact 1.0."""
UNIT_TOLERANCE = 1e-3
"""How far |v| may be from 1 for a direction or normal to count as unit (float32 inputs carry ~1e-7)."""


@nb.njit(inline="always", **JIT)
def rs_rp_cos(cos_i, cos_t, n1, n2):
    """(R_s, R_p) from both cosines (no TIR check; branch-free for vectorised callers)."""
    rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)
    rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t)
    return rs * rs, rp * rp


@nb.njit(inline="always", **JIT)
def rs_rp(cos_i, n1, n2):
    """(R_s, R_p) for incidence cosine cos_i in [0, 1] from medium n1 into n2; (1, 1) under TIR."""
    sin_t2 = (n1 / n2) ** 2 * (1.0 - cos_i * cos_i)
    if sin_t2 >= 1.0:
        return 1.0, 1.0
    return rs_rp_cos(cos_i, math.sqrt(1.0 - sin_t2), n1, n2)


@nb.njit(inline="always", **JIT)
def refract_one(dx, dy, dz, mx, my, mz, n1, n2):
    """Transmitted unit direction of unit d through unit normal m (either orientation: it is flipped to the
    incident side), the incidence cosine, and ok = False (zero vector) under TIR."""
    c = -(dx * mx + dy * my + dz * mz)
    if c < 0.0:
        mx, my, mz, c = -mx, -my, -mz, -c
    eta = n1 / n2
    k = 1.0 - eta * eta * (1.0 - c * c)
    if k < 0.0:
        return 0.0, 0.0, 0.0, c, False
    f = eta * c - math.sqrt(k)
    return eta * dx + f * mx, eta * dy + f * my, eta * dz + f * mz, c, True


@nb.njit(**JIT)
def _rs_rp_array(cos_i, n1, n2, rs, rp):
    for i in range(cos_i.size):
        rs[i], rp[i] = rs_rp(cos_i[i], n1, n2)


@nb.njit(**JIT)
def _refract_array(d, m, n1, n2, out, ok):
    for i in range(d.shape[0]):
        tx, ty, tz, _, good = refract_one(d[i, 0], d[i, 1], d[i, 2], m[i, 0], m[i, 1], m[i, 2], n1, n2)
        out[i, 0], out[i, 1], out[i, 2] = tx, ty, tz
        ok[i] = good


def check_indices(n1, n2) -> tuple[float, float]:
    n1, n2 = float(n1), float(n2)
    if not (math.isfinite(n1) and math.isfinite(n2) and n1 > 0.0 and n2 > 0.0):
        raise ValueError(f"refractive indices must be finite and > 0, got n1={n1}, n2={n2}")
    return n1, n2


def reflectance_sp(cos_incidence, n1, n2) -> tuple[np.ndarray, np.ndarray]:
    """(R_s, R_p), float64 arrays of cos_incidence's shape, for light going from index n1 into n2.
    cos_incidence must lie in [0, 1] (ValueError otherwise)."""
    n1, n2 = check_indices(n1, n2)
    c = np.asarray(cos_incidence, dtype=np.float64)
    if not np.isfinite(c).all():
        raise ValueError("cos_incidence must be finite (no NaN or inf)")
    if c.size and (c.min() < 0.0 or c.max() > 1.0):
        raise ValueError(f"cos_incidence must be in [0, 1], got range [{c.min()}, {c.max()}]")
    flat = np.ascontiguousarray(c).ravel()
    rs, rp = np.empty_like(flat), np.empty_like(flat)
    _rs_rp_array(flat, n1, n2, rs, rp)
    return rs.reshape(c.shape), rp.reshape(c.shape)


def reflectance(cos_incidence, n1, n2) -> np.ndarray:
    """Unpolarised reflectance (R_s + R_p) / 2; 1 under total internal reflection."""
    rs, rp = reflectance_sp(cos_incidence, n1, n2)
    return 0.5 * (rs + rp)


def transmittance(cos_incidence, n1, n2) -> np.ndarray:
    """Unpolarised transmittance 1 - R (lossless interface)."""
    return 1.0 - reflectance(cos_incidence, n1, n2)


def _unit_vectors(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    if a.ndim not in (1, 2) or a.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (3,) or (n, 3), got {a.shape}")
    a = a.reshape(-1, 3)
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    norm = np.sqrt((a * a).sum(axis=1))
    if a.size and np.abs(norm - 1.0).max() > UNIT_TOLERANCE:
        raise ValueError(f"{name} must be unit vectors (|v| within {UNIT_TOLERANCE} of 1), got |v| in "
                         f"[{norm.min()}, {norm.max()}]")
    return np.ascontiguousarray(a)


def refract(d, normal, n1, n2) -> tuple[np.ndarray, np.ndarray]:
    """Refract unit directions d (n, 3) (or (3,)) through unit normals (same shape, or one (3,) normal for all)
    from index n1 into n2. Returns (t, ok): t (n, 3) float64 unit transmitted directions, zero where ok is False
    (total internal reflection). The normal's orientation does not matter."""
    n1, n2 = check_indices(n1, n2)
    single = np.ndim(d) == 1
    d = _unit_vectors(d, "d")
    m = _unit_vectors(normal, "normal")
    if m.shape[0] == 1 and d.shape[0] != 1:
        m = np.ascontiguousarray(np.broadcast_to(m, d.shape))
    if m.shape != d.shape:
        raise ValueError(f"d and normal must have matching shapes, got {d.shape} and {m.shape}")
    out = np.empty_like(d)
    ok = np.empty(d.shape[0], dtype=np.bool_)
    _refract_array(d, m, n1, n2, out, ok)
    if single:
        return out[0], ok[0]
    return out, ok
