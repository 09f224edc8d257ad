"""Straightforward numpy implementations of the procedural surfaces, written for clarity, not speed.

They are the baselines of ``python -m water_sim.bench ocean`` and an independent cross-check of the optimised
kernels in the tests (full complex spectra, one ``numpy.fft.ifft2`` per field, float64, direct sums over waves).
"""
from __future__ import annotations

import math

import numpy as np

from water_sim.surfaces.dispersion import angular_frequency
from water_sim.surfaces.lattice import WaveComponents, lattice_indices


def _normals_and_jacobian(lam, dxx, dyy, dxy, hx, hy):
    a = 1.0 + lam * dxx
    b = 1.0 + lam * dyy
    c = lam * dxy
    normal = np.stack([c * hy - hx * b, hx * c - a * hy, a * b - c * c])
    jac = normal[2].copy()
    normal = normal / np.linalg.norm(normal, axis=0) * np.where(jac < 0, -1.0, 1.0)
    return normal, jac


def _spectrum_at(h0: np.ndarray, patch_size: float, t: float, depth: float, wave_omega=None):
    """h(k, t) = h0 e^{-iwt} + conj(h0(-k)) e^{iw(-k)t} (k = 0 and Nyquist removed), kx, ky, |k| and the unit
    vectors, full (N, N) numpy FFT order. ``wave_omega``: the frequency of each bin's wave (default: w(|k|))."""
    n = h0.shape[0]
    dk = 2.0 * math.pi / patch_size
    idx = lattice_indices(n)
    kx, ky = np.meshgrid(idx * dk, idx * dk)
    k = np.hypot(kx, ky)
    h0 = h0.copy()
    nyquist = idx == -(n // 2)
    h0[nyquist, :] = 0.0
    h0[:, nyquist] = 0.0
    h0[0, 0] = 0.0
    minus = (-np.arange(n)) % n
    omega = angular_frequency(k, depth) if wave_omega is None else np.asarray(wave_omega, dtype=float)
    h = h0 * np.exp(-1j * omega * t) + np.conj(h0[minus][:, minus]) * np.exp(1j * omega[minus][:, minus] * t)
    unit_x = np.divide(kx, k, out=np.zeros_like(k), where=k > 0)
    unit_y = np.divide(ky, k, out=np.zeros_like(k), where=k > 0)
    return h, kx, ky, unit_x, unit_y


def fft_ocean_frame(h0: np.ndarray, patch_size: float, t: float, choppiness: float, depth: float = math.inf,
                    origin: tuple[float, float] | None = None, wave_omega=None) -> dict[str, np.ndarray]:
    """One FFT ocean frame as in Tessendorf (2001): height, displacement, slopes, normals, Jacobian (all spectral,
    one real inverse FFT per field).

    Same conventions as ``FFTOcean``: h(k,t) = h0 e^{-iwt} + conj(h0(-k)) e^{iwt}, nodes at cell centres.
    """
    n = h0.shape[0]
    res = patch_size / n
    if origin is None:
        origin = (-0.5 * patch_size, -0.5 * patch_size)
    h, kx, ky, unit_x, unit_y = _spectrum_at(h0, patch_size, t, depth, wave_omega)
    x_first, y_first = origin[0] + 0.5 * res, origin[1] + 0.5 * res
    h = h * np.exp(1j * (kx * x_first + ky * y_first))

    def field(spectrum):
        return (np.fft.ifft2(spectrum) * n * n).real

    out = {
        "h": field(h),
        "dx": field(1j * unit_x * h),
        "dy": field(1j * unit_y * h),
        "hx": field(1j * kx * h),
        "hy": field(1j * ky * h),
        "dxx": field(-kx * unit_x * h),
        "dyy": field(-ky * unit_y * h),
        "dxy": field(-kx * unit_y * h),
    }
    xs = origin[0] + (np.arange(n) + 0.5) * res
    ys = origin[1] + (np.arange(n) + 0.5) * res
    gx, gy = np.meshgrid(xs, ys)
    out["x"] = gx + choppiness * out["dx"]
    out["y"] = gy + choppiness * out["dy"]
    normal, jac = _normals_and_jacobian(choppiness, out["dxx"], out["dyy"], out["dxy"], out["hx"], out["hy"])
    out["normal"] = normal
    out["jacobian"] = jac
    return out


def fft_ocean_point(h0: np.ndarray, patch_size: float, x, y, t: float, depth: float = math.inf, wave_omega=None):
    """eta and the displacement D at arbitrary points by the direct spectral sum (O(N^2) per point)."""
    h, kx, ky, unit_x, unit_y = (a.ravel() for a in _spectrum_at(h0, patch_size, t, depth, wave_omega))
    phase = np.exp(1j * (np.outer(np.atleast_1d(x), kx) + np.outer(np.atleast_1d(y), ky)))
    eta = (phase @ h).real
    disp_x = (phase @ (1j * unit_x * h)).real
    disp_y = (phase @ (1j * unit_y * h)).real
    return eta, disp_x, disp_y


def gerstner_frame(waves: WaveComponents, steepness: np.ndarray, xs: np.ndarray, ys: np.ndarray, t: float):
    """Gerstner sum (Fournier & Reeves 1986; GPU Gems 1 ch. 1) on a grid, one wave at a time, float64."""
    gx, gy = np.meshgrid(xs, ys)
    x, y, z = gx.copy(), gy.copy(), np.zeros_like(gx)
    sxx = np.zeros_like(gx)
    syy = np.zeros_like(gx)
    sxy = np.zeros_like(gx)
    zx = np.zeros_like(gx)
    zy = np.zeros_like(gx)
    for a, kx, ky, w, ph, q in zip(waves.amplitude, waves.kx, waves.ky, waves.omega, waves.phase, steepness):
        k = math.hypot(kx, ky)
        theta = kx * gx + ky * gy - w * t + ph
        s, c = np.sin(theta), np.cos(theta)
        x -= q * a * kx / k * s
        y -= q * a * ky / k * s
        z += a * c
        sxx -= q * a * kx * kx / k * c
        syy -= q * a * ky * ky / k * c
        sxy -= q * a * kx * ky / k * c
        zx -= a * kx * s
        zy -= a * ky * s
    normal, jac = _normals_and_jacobian(1.0, sxx, syy, sxy, zx, zy)
    return {"x": x, "y": y, "z": z, "normal": normal, "jacobian": jac}
