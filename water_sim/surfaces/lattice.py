"""Wavenumbers of a periodic patch, seeded random numbers per wavenumber, and wave components drawn from a spectrum.

A patch of size L with N nodes per side holds the wavenumbers k = 2 pi / L (m, n), m, n in [-N/2, N/2). Every
surface model uses only these, so its patches tile seamlessly. The random numbers of a lattice point depend only on
(seed, m, n, stream), through a counter-based hash (SplitMix64, Steele et al. 2014), not on N, the platform or the
numpy version: the same seed gives the same waves on any machine, and a finer grid only adds shorter waves.

Streams of the hash: 1 and 2 the Gaussian pair of the Rayleigh amplitudes, 3 the weighted draw of the wave sums,
4 the phase and 5 the frequency jitter of the deterministic amplitudes (in every model: a lattice wave is the same
wave in all of them).

A patch must hold the spectrum's peak (``check_patch_holds_peak``): its lattice samples the spectrum with spacing
dk = 2 pi / L, and a patch under ~2 peak wavelengths puts one or two lattice waves under the peak, whose variance
F dk^2 misses m0 by tens of % (docs/references.md, section FFT ocean, table "Patch size").
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from water_sim.surfaces.dispersion import angular_frequency, wavenumber
from water_sim.surfaces.sea_state import SeaState

_MASK64 = np.uint64(0xFFFFFFFFFFFFFFFF)

AMPLITUDES = ("rayleigh", "deterministic")
"""How a lattice wave of variance v = F dk^2 gets its amplitude and phase: ``rayleigh`` (Tessendorf 2001: complex
Gaussian, |amplitude| Rayleigh-distributed, E[A^2 / 2] = v) or ``deterministic`` (A = sqrt(2 v) exactly, seeded
uniform phase)."""
PHASE_STREAM = 4
JITTER_STREAM = 5
FREQUENCY_JITTER = 0.5
"""Deterministic amplitudes: the wavenumber magnitude entering a wave's dispersion relation is |k| + FREQUENCY_JITTER
dk (u - 1/2), u seeded per lattice point (``frequency_wavenumbers``). The lattice puts many wavevectors on one |k|
((3, 4), (5, 0), (4, 3), ... and k, -k), which share one frequency and so interfere at a fixed point for ever: with
exact amplitudes the time-mean variance of a point still scattered by 2.5-5.6% (sd) in Hs, up to 14%. The jitter, a
quarter of the lattice spacing either way, gives each wave its own frequency, and a point's long-run variance is
then the sum of the waves' (docs/references.md, section FFT ocean)."""

MIN_PEAK_WAVELENGTHS = 2.0   # a patch holds at least this many peak wavelengths ...
PEAK_HS_TOLERANCE = 0.05     # ... and its lattice gives the Hs of the band 0 < k <= PEAK_BAND kp within this
PEAK_BAND = 4.0
RESOLVED_PEAK_WAVELENGTHS = 24.0   # from here on every spectrum measured was within 0.01%: not computed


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


def check_amplitudes(amplitudes: str) -> str:
    if amplitudes not in AMPLITUDES:
        raise ValueError(f"amplitudes must be one of {', '.join(AMPLITUDES)}, got {amplitudes!r}")
    return amplitudes


def lattice_phases(seed: int, m, n) -> np.ndarray:
    """The phase in [0, 2 pi) of lattice wave (m, n) under deterministic amplitudes (and of the wave sums)."""
    return 2.0 * math.pi * lattice_uniforms(seed, m, n, PHASE_STREAM)


def frequency_wavenumbers(seed: int, m, n, dk: float) -> np.ndarray:
    """The wavenumber magnitude whose frequency lattice wave (m, n) takes under deterministic amplitudes:
    dk (sqrt(m^2 + n^2) + FREQUENCY_JITTER (u - 1/2)), u from stream JITTER_STREAM; 0 at k = 0."""
    radius = np.hypot(np.asarray(m, dtype=float), np.asarray(n, dtype=float))
    jitter = FREQUENCY_JITTER * (lattice_uniforms(seed, m, n, JITTER_STREAM) - 0.5)
    return dk * np.where(radius > 0.0, radius + jitter, 0.0)


def peak_wavelength(sea_state: SeaState) -> float:
    """lambda_p = 2 pi / k_p (m), k_p from the spectrum's peak frequency by the sea state's dispersion relation."""
    return 2.0 * math.pi / float(wavenumber(sea_state.peak_frequency(), sea_state.depth))


@functools.lru_cache(maxsize=256)
def patch_peak_hs_ratio(sea_state: SeaState, patch_size: float) -> float:
    """Hs of the patch's lattice over the band 0 < |k| <= PEAK_BAND k_p, 4 sqrt(sum F dk^2), divided by the
    continuous spectrum's Hs over the same band, 4 sqrt(integral S dk): how well the patch samples the peak,
    independent of the grid size (which only cuts the tail). 1.0 (not computed) from RESOLVED_PEAK_WAVELENGTHS
    peak wavelengths on."""
    patch_size = float(patch_size)
    k_p = 2.0 * math.pi / peak_wavelength(sea_state)
    if patch_size * k_p / (2.0 * math.pi) >= RESOLVED_PEAK_WAVELENGTHS:
        return 1.0
    dk = 2.0 * math.pi / patch_size
    band = PEAK_BAND * k_p
    idx = np.arange(-int(band / dk), int(band / dk) + 1)
    kx, ky = (idx * dk)[None, :], (idx * dk)[:, None]
    variance = np.where(np.hypot(kx, ky) <= band, sea_state.directional_density(kx, ky), 0.0) * dk * dk
    k = np.geomspace(1e-3 * k_p, band, 20_000)
    m0 = np.trapezoid(sea_state.omnidirectional_wavenumber_spectrum(k), k)
    return math.sqrt(variance.sum() / m0) if m0 > 0.0 else 0.0


def patch_holds_peak(sea_state: SeaState, patch_size: float) -> bool:
    """Whether a patch of ``patch_size`` holds the spectrum's peak (``check_patch_holds_peak``)."""
    return (patch_size >= MIN_PEAK_WAVELENGTHS * peak_wavelength(sea_state)
            and abs(patch_peak_hs_ratio(sea_state, patch_size) - 1.0) <= PEAK_HS_TOLERANCE)


_SHORTER_WAVES = {"jonswap_dnv": "a shorter tp", "jonswap": "a lower wind_speed or a shorter fetch",
                  "pierson_moskowitz": "a lower wind_speed", "phillips": "a lower wind_speed"}


def check_patch_holds_peak(sea_state: SeaState, patch_size: float) -> None:
    """ValueError unless the patch holds >= MIN_PEAK_WAVELENGTHS peak wavelengths and its lattice gives the peak
    band's Hs within PEAK_HS_TOLERANCE (measurements: docs/references.md, section FFT ocean). The message names
    the smallest patch that would (searched upwards in 2% steps)."""
    if patch_holds_peak(sea_state, patch_size):
        return
    wavelength = peak_wavelength(sea_state)
    held = patch_size / wavelength
    if held < MIN_PEAK_WAVELENGTHS:
        why = f"it needs >= {MIN_PEAK_WAVELENGTHS:g} to resolve the spectrum's peak"
    else:
        error = patch_peak_hs_ratio(sea_state, patch_size) - 1.0
        why = (f"too few to resolve this peak: the patch's waves give an Hs {abs(error):.0%} "
               f"{'above' if error > 0 else 'below'} the spectrum's (tolerance {PEAK_HS_TOLERANCE:.0%})")
    size = math.ceil(max(patch_size, MIN_PEAK_WAVELENGTHS * wavelength))
    while not patch_holds_peak(sea_state, size):
        size = math.ceil(size * 1.02)
    hint = _SHORTER_WAVES.get(sea_state.spectrum, "a sea state with shorter waves")
    raise ValueError(f"ocean.patch_size {patch_size:g} m holds {held:.2f} peak wavelengths of this sea state "
                     f"(lambda_p {wavelength:.0f} m), {why}; use ocean.patch_size >= {size} m or "
                     f"{hint}")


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
                    depth: float | None = None, amplitudes: str = "deterministic") -> WaveComponents:
    """``count`` lattice waves drawn from the spectrum (seeded, by weight F dk^2, without replacement).

    Amplitudes are scaled so that the waves carry the lattice's whole variance: sum A^2 / 2 = sum F dk^2, so Hs
    is kept (``deterministic``: phase from ``lattice_phases``, frequency jittered as ``frequency_wavenumbers``
    says). ``rayleigh`` multiplies each amplitude by |xi| / sqrt(2) and takes the phase arg(xi), xi = xi_r + i xi_i
    the lattice Gaussian pair of the FFT ocean, with the exact dispersion: Hs is then kept in the mean over seeds
    only. Either way a wave is the FFT ocean's lattice wave of the same seed and amplitudes (scaled by the variance
    the unchosen waves leave). Draw order: the ``count`` lattice points with the largest u^(1/w) (Efraimidis &
    Spirakis 2006 weighted sampling), u from the lattice hash, so the choice too is a pure function of the seed.
    """
    check_amplitudes(amplitudes)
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
    m_chosen, n_chosen = m_grid.ravel()[chosen], n_grid.ravel()[chosen]
    kx = m_chosen * dk
    ky = n_chosen * dk
    amplitude = np.sqrt(2.0 * weights.sum() * weights[chosen] / weights[chosen].sum())
    if amplitudes == "rayleigh":
        xi_r, xi_i = lattice_gaussian_pairs(seed, m_chosen, n_chosen)
        amplitude = amplitude * np.hypot(xi_r, xi_i) / math.sqrt(2.0)
        phase = np.arctan2(xi_i, xi_r)
        k_dispersion = np.hypot(kx, ky)
    else:
        phase = lattice_phases(seed, m_chosen, n_chosen)
        k_dispersion = frequency_wavenumbers(seed, m_chosen, n_chosen, dk)
    omega = angular_frequency(k_dispersion, sea_state.depth if depth is None else depth)
    return WaveComponents(amplitude, kx, ky, omega, phase)
