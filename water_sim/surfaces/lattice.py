"""Wavenumbers of a periodic patch, seeded random numbers per wavenumber, and wave components drawn from a spectrum.

A patch of size L with N nodes per side holds the wavenumbers k = 2 pi / L (m, n), m, n in [-N/2, N/2). Every
surface model uses only these, so its patches tile seamlessly. The random numbers of a lattice point depend only on
(seed, m, n, stream), through a counter-based hash (SplitMix64, Steele et al. 2014), not on N, the platform or the
numpy version: the same seed gives the same waves on any machine, and a finer grid only adds shorter waves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from water_sim.surfaces.dispersion import angular_frequency
from water_sim.surfaces.sea_state import SeaState

_MASK64 = np.uint64(0xFFFFFFFFFFFFFFFF)


def check_patch(n: int, patch_size: float) -> tuple[int, float]:
    n = int(n)
    if n < 4 or n > 4096 or n % 2:
        raise ValueError(f"grid size must be an even number in [4, 4096], got {n}")
    patch_size = float(patch_size)
    if not (0.01 <= patch_size <= 1e6):
        raise ValueError(f"patch size must be in [0.01, 1e6] m, got {patch_size}")
    return n, patch_size


def lattice_indices(n: int) -> np.ndarray:
    """Signed lattice index of each FFT bin, numpy order: 0, 1, ..., N/2-1, -N/2, ..., -1 (int64)."""
    return np.fft.fftfreq(n, 1.0 / n).astype(np.int64)


def _splitmix64(z: np.ndarray) -> np.ndarray:
    z = z + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def lattice_uniforms(seed: int, m, n, stream: int) -> np.ndarray:
    """Uniform numbers in (0, 1), one per lattice point (m, n), a pure function of (seed, m, n, stream)."""
    if not (0 <= int(seed) < 2 ** 63):
        raise ValueError(f"seed must be in [0, 2^63), got {seed}")
    m = np.asarray(m, dtype=np.int64).astype(np.uint64)
    n = np.asarray(n, dtype=np.int64).astype(np.uint64)
    with np.errstate(over="ignore"):
        key = _splitmix64(np.full(np.broadcast(m, n).shape, np.uint64(int(seed)), dtype=np.uint64)
                          ^ np.uint64(stream * 0x632BE59BD9B4E019 & 0xFFFFFFFFFFFFFFFF))
        z = _splitmix64(key ^ _splitmix64(m ^ _splitmix64(n)))
    # 53 random bits, shifted off zero so log() below stays finite.
    return ((z >> np.uint64(11)).astype(np.float64) + 0.5) * (1.0 / 2 ** 53)


def lattice_gaussian_pairs(seed: int, m, n) -> tuple[np.ndarray, np.ndarray]:
    """Two independent standard normal numbers per lattice point (Box-Muller)."""
    u1 = lattice_uniforms(seed, m, n, 1)
    u2 = lattice_uniforms(seed, m, n, 2)
    radius = np.sqrt(-2.0 * np.log(u1))
    return radius * np.cos(2.0 * math.pi * u2), radius * np.sin(2.0 * math.pi * u2)


def lattice_variances(sea_state: SeaState, n: int, patch_size: float) -> np.ndarray:
    """Variance F(k) dk^2 of each lattice wavenumber, (N, N) numpy FFT order [row = ky, col = kx].

    The mean (k = 0) and the Nyquist row and column are zero: a Nyquist mode is a standing wave whose derivative
    and direction are undefined on the grid.
    """
    n, patch_size = check_patch(n, patch_size)
    dk = 2.0 * math.pi / patch_size
    idx = lattice_indices(n)
    kx = (idx * dk)[None, :]
    ky = (idx * dk)[:, None]
    variance = sea_state.directional_density(kx, ky) * dk * dk
    nyquist = idx == -(n // 2)
    variance[nyquist, :] = 0.0
    variance[:, nyquist] = 0.0
    return variance


@dataclass(frozen=True)
class WaveComponents:
    """W plane waves A cos(k . x - omega t + phase) (float64 arrays of length W)."""
    amplitude: np.ndarray
    kx: np.ndarray
    ky: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    @property
    def k(self) -> np.ndarray:
        return np.hypot(self.kx, self.ky)

    def __len__(self) -> int:
        return self.amplitude.size


def draw_components(sea_state: SeaState, count: int, n: int, patch_size: float, seed: int,
                    depth: float | None = None) -> WaveComponents:
    """``count`` lattice waves drawn from the spectrum (seeded, by weight F dk^2, without replacement).

    Amplitudes are scaled so that the waves carry the lattice's whole variance: sum A^2 / 2 = sum F dk^2, so Hs
    is kept. Draw order: the ``count`` lattice points with the largest u^(1/w) (Efraimidis & Spirakis 2006
    weighted sampling), u from the lattice hash, so the choice too is a pure function of the seed.
    """
    count = int(count)
    if not (1 <= count <= 4096):
        raise ValueError(f"wave count must be in [1, 4096], got {count}")
    n, patch_size = check_patch(n, patch_size)
    variance = lattice_variances(sea_state, n, patch_size)
    idx = lattice_indices(n)
    m_grid, n_grid = np.meshgrid(idx, idx)   # m along kx (columns), n along ky (rows)
    weights = variance.ravel()
    positive = np.flatnonzero(weights > 0.0)
    if positive.size < count:
        raise ValueError(f"the spectrum has only {positive.size} non-zero lattice waves, {count} requested")
    u = lattice_uniforms(seed, m_grid.ravel()[positive], n_grid.ravel()[positive], 3)
    with np.errstate(over="ignore"):   # a weight so small that its key is -inf: drawn last, the right order
        keys = np.log(u) / weights[positive]
    chosen = positive[np.argsort(-keys, kind="stable")[:count]]
    dk = 2.0 * math.pi / patch_size
    kx = m_grid.ravel()[chosen] * dk
    ky = n_grid.ravel()[chosen] * dk
    amplitude = np.sqrt(2.0 * weights.sum() * weights[chosen] / weights[chosen].sum())
    phase = 2.0 * math.pi * lattice_uniforms(seed, m_grid.ravel()[chosen], n_grid.ravel()[chosen], 4)
    omega = angular_frequency(np.hypot(kx, ky), sea_state.depth if depth is None else depth)
    return WaveComponents(amplitude, kx, ky, omega, phase)
