"""Tessendorf FFT ocean ("Simulating Ocean Water", SIGGRAPH course notes 2001) on an N x N periodic patch.

h(k, t) = h0(k) e^{-i w t} + conj(h0(-k)) e^{+i w t}, eta(x, t) = sum_k h(k, t) e^{i k.x}: a closed-form function of
time (any t, no stepping), real by construction (h(-k) = conj h(k)), periodic over the patch. The sign of w t makes
the wave h0(k) travel along +k (the notes' e^{+iwt} sends it along -k).

Per frame 8 real fields, all spectral (exact): height h, choppy displacement D = sum i k^/|k| h (sign chosen so that
choppiness lambda > 0 sharpens crests, as the trochoid x0 - A sin th does), slopes h_x, h_y and the displacement
derivatives D_xx, D_yy, D_xy, from which the normal of the displaced sheet and its Jacobian
J = (1 + l D_xx)(1 + l D_yy) - (l D_xy)^2 follow; J < 0 is a fold (foam). Two real fields share one complex
transform (plane = (F_a + i F_b) h, both Hermitian, so the inverse is a + i b): 4 in-place complex FFTs per frame,
which FFTW runs faster here than 8 real ones (0.31-0.41 vs 0.51 ms at N = 256). Central differences instead of
spectral D derivatives were tried and rejected: J off by 0.17 and normals by 0.09 for spectra with energy up to the
grid's Nyquist wavenumber.
A second, lazily computed batch gives the linear orbital velocity of the surface particles:
u_h = sum w coth(kh) k^ g, u_z = sum -i w g with g = h0 e^{-iwt} - conj(h0(-k)) e^{iwt}.
With deterministic amplitudes the waves along k and -k have different (jittered) frequencies w_a, w_b: the bin then
evolves as e^{-i d t} (h0 e^{-i wm t} + conj(h0(-k)) e^{i wm t}), wm = (w_a + w_b)/2, d = (w_a - w_b)/2, one more
sincos per bin (the same P, M form rotated), and the velocity is e^{-i d t} (wm g + d h).
"""
from __future__ import annotations

import math
import os

import numba as nb
import numpy as np

from water_sim.surfaces._fastmath import sincos
from water_sim.surfaces.base import PatchGeometry, SurfaceGrid, validate_time
from water_sim.surfaces.dispersion import angular_frequency, check_depth, orbit_ratio
from water_sim.surfaces.interpolation import bspline_transfer, interpolate_bspline, invert_spline_sheet
from water_sim.surfaces.lattice import (
    check_amplitudes,
    check_patch,
    frequency_wavenumbers,
    lattice_gaussian_pairs,
    lattice_indices,
    lattice_phases,
    lattice_variances,
)
from water_sim.surfaces.procedural import (
    NEWTON_ITERATIONS,
    NEWTON_TOLERANCE,
    PACKED_PLANES,
    PARALLEL_FROM_N,
    LagrangianState,
    ProceduralSurface,
    compile_serial_and_parallel,
)
from water_sim.surfaces.sea_state import SeaState

try:  # FFTW through pyfftw is 1.2-2.9x faster than numpy/scipy FFT here (docs/performance.md, section FFT ocean)
    import pyfftw
except ImportError:  # pragma: no cover - exercised only where pyfftw is missing
    pyfftw = None
import scipy.fft

MAX_CHOPPINESS = 10.0
VELOCITY_PLANES = 2   # (vx + i vy, vz)


def default_fft_threads(n: int) -> int:
    """Two FFT threads pay from N = 256 on (0.93 -> 0.53 ms there for a frame's transforms)."""
    return max(1, min(2, os.cpu_count() or 1)) if n >= 256 else 1


class PackedInverseFFT:
    """Unnormalised in-place complex 2D inverse FFT of a fixed (P, N, N) complex64 array (``planes``).

    An FFTW plan (FFTW_MEASURE) on a preallocated aligned buffer when pyfftw is available, scipy.fft otherwise.
    """

    def __init__(self, planes: int, n: int, threads: int):
        if pyfftw is not None:
            self.planes = pyfftw.empty_aligned((planes, n, n), dtype=np.complex64)
            self._plan = pyfftw.FFTW(self.planes, self.planes, axes=(1, 2), direction="FFTW_BACKWARD",
                                     flags=("FFTW_MEASURE",), threads=threads)
        else:
            self.planes = np.zeros((planes, n, n), dtype=np.complex64)
            self._plan = None
        self._threads = threads
        self.planes[:] = 0.0

    @property
    def backend(self) -> str:
        return "fftw" if self._plan is not None else "scipy"

    def execute(self) -> np.ndarray:
        if self._plan is not None:
            self._plan.execute()
        else:
            self.planes[:] = scipy.fft.ifft2(self.planes, axes=(1, 2), norm="forward", workers=self._threads,
                                             overwrite_x=True)
        return self.planes


def _evolve_spectrum(p, m, omega, delta, detuned, kx, ky, t, out):
    """h = P cos(wt) - i M sin(wt) with P = A + B, M = A - B (A = h0(k), B = conj h0(-k)), times e^{-i delta t}
    when ``detuned``, then the packed planes (PACKED_LAYOUT) (F_a + i F_b) h into out (4, N, 2N) float32 (complex
    planes as interleaved re, im):
    (h, D_x): 1 - k^x;  (D_y, h_x): -kx + i k^y;  (h_y, D_xx): i (ky - kx k^x);  (D_yy, D_xy): -(ky + i kx) k^y.
    One output row per inner loop: loops writing several arrays at once did not vectorise (2.9x slower)."""
    rows = p.shape[0]
    cols = p.shape[1] // 2
    for i in nb.prange(rows):
        hr = np.empty(cols, np.float32)
        hi = np.empty(cols, np.float32)
        inv_k = np.empty(cols, np.float32)
        kyi = ky[i]
        p_row = p[i]
        m_row = m[i]
        w_row = omega[i]
        for j in range(cols):
            s, c = sincos(w_row[j] * t)
            hr[j] = p_row[2 * j] * c + m_row[2 * j + 1] * s
            hi[j] = p_row[2 * j + 1] * c - m_row[2 * j] * s
            inv_k[j] = np.float32(1.0) / math.sqrt(kx[j] * kx[j] + kyi * kyi + np.float32(1e-30))
        if detuned:
            d_row = delta[i]
            for j in range(cols):
                s, c = sincos(d_row[j] * t)
                re = hr[j] * c + hi[j] * s
                hi[j] = hi[j] * c - hr[j] * s
                hr[j] = re
        o = out[0, i]
        for j in range(cols):
            f = np.float32(1.0) - kx[j] * inv_k[j]
            o[2 * j] = f * hr[j]
            o[2 * j + 1] = f * hi[j]
        o = out[1, i]
        for j in range(cols):
            fr = -kx[j]
            fi = kyi * inv_k[j]
            o[2 * j] = fr * hr[j] - fi * hi[j]
            o[2 * j + 1] = fr * hi[j] + fi * hr[j]
        o = out[2, i]
        for j in range(cols):
            fi = kyi - kx[j] * kx[j] * inv_k[j]
            o[2 * j] = -fi * hi[j]
            o[2 * j + 1] = fi * hr[j]
        o = out[3, i]
        for j in range(cols):
            uy = kyi * inv_k[j]
            fr = -kyi * uy
            fi = -kx[j] * uy
            o[2 * j] = fr * hr[j] - fi * hi[j]
            o[2 * j + 1] = fr * hi[j] + fi * hr[j]


def _evolve_velocity(p, m, omega, delta, detuned, coth_kh, kx, ky, t, out):
    """g = M cos(wt) - i P sin(wt); planes (u_x + i u_y) = w coth(kh) (k^x + i k^y) g and u_z = -i w g into out
    (2, N, 2N) float32. ``detuned``: w g is replaced by e^{-i delta t} (w g + delta h), h = P cos(wt) - i M sin(wt)
    (each wave's own frequency times its own term)."""
    rows = p.shape[0]
    cols = p.shape[1] // 2
    for i in nb.prange(rows):
        gr = np.empty(cols, np.float32)
        gi = np.empty(cols, np.float32)
        kyi = ky[i]
        if detuned:   # gr, gi carry the frequency factor: q = e^{-i delta t} (w g + delta h)
            for j in range(cols):
                s, c = sincos(omega[i, j] * t)
                w = np.float32(omega[i, j])
                d = np.float32(delta[i, j])
                qr = w * (m[i, 2 * j] * c + p[i, 2 * j + 1] * s) + d * (p[i, 2 * j] * c + m[i, 2 * j + 1] * s)
                qi = w * (m[i, 2 * j + 1] * c - p[i, 2 * j] * s) + d * (p[i, 2 * j + 1] * c - m[i, 2 * j] * s)
                s, c = sincos(delta[i, j] * t)
                gr[j] = qr * c + qi * s
                gi[j] = qi * c - qr * s
            o = out[0, i]
            for j in range(cols):
                scale = coth_kh[i, j] / math.sqrt(kx[j] * kx[j] + kyi * kyi + np.float32(1e-30))
                fr = scale * kx[j]
                fi = scale * kyi
                o[2 * j] = fr * gr[j] - fi * gi[j]
                o[2 * j + 1] = fr * gi[j] + fi * gr[j]
            o = out[1, i]
            for j in range(cols):
                o[2 * j] = gi[j]
                o[2 * j + 1] = -gr[j]
            continue
        for j in range(cols):
            s, c = sincos(omega[i, j] * t)
            gr[j] = m[i, 2 * j] * c + p[i, 2 * j + 1] * s
            gi[j] = m[i, 2 * j + 1] * c - p[i, 2 * j] * s
        o = out[0, i]
        for j in range(cols):
            scale = np.float32(omega[i, j]) * coth_kh[i, j] / math.sqrt(kx[j] * kx[j] + kyi * kyi
                                                                        + np.float32(1e-30))
            fr = scale * kx[j]
            fi = scale * kyi
            o[2 * j] = fr * gr[j] - fi * gi[j]
            o[2 * j + 1] = fr * gi[j] + fi * gr[j]
        o = out[1, i]
        for j in range(cols):
            w = np.float32(omega[i, j])
            o[2 * j] = w * gi[j]
            o[2 * j + 1] = -w * gr[j]


_EVOLVE_SPECTRUM = compile_serial_and_parallel(_evolve_spectrum)
_EVOLVE_VELOCITY = compile_serial_and_parallel(_evolve_velocity)


class SpectralGrid:
    """The spectrum of one FFTOcean evaluated on an M x M node grid (M >= N: zero-padded for the sampling grid),
    optionally scaled per wavenumber (the B-spline prefilter), with its frame buffers."""

    def __init__(self, h0: np.ndarray, m: int, patch_size: float, first_node: tuple[float, float], depth: float,
                 surface_tension: float, threads: int, scale: np.ndarray | None = None,
                 dispersion_k: np.ndarray | None = None):
        n = h0.shape[0]
        idx_n = lattice_indices(n)
        idx = lattice_indices(m)
        full = np.zeros((m, m), dtype=np.complex128)
        rows = np.where(idx_n >= 0, idx_n, idx_n + m)   # lattice point (a, b) of the N grid in the M grid
        full[np.ix_(rows, rows)] = h0
        if scale is not None:
            full *= scale
        dk = 2.0 * math.pi / patch_size
        minus = (-np.arange(m)) % m
        kx = (idx * dk)[None, :]
        ky = (idx * dk)[:, None]
        # The FFT puts node (0, 0) at the first cell centre: shift so that eta is defined in world coordinates.
        shift = np.exp(1j * (kx * first_node[0] + ky * first_node[1]))
        a = full * shift
        b = np.conj(full[minus][:, minus]) * shift
        self.p = np.ascontiguousarray((a + b).astype(np.complex64)).view(np.float32)
        self.m = np.ascontiguousarray((a - b).astype(np.complex64)).view(np.float32)
        k = np.hypot(kx, ky)
        if dispersion_k is None:
            self.omega = angular_frequency(k, depth, surface_tension)
            self.delta = np.zeros((1, 1))
        else:   # the wave along k has w_a(k), the one along -k w_a(-k): their mean and half difference
            k_wave = k.copy()
            k_wave[np.ix_(rows, rows)] = dispersion_k
            w_a = angular_frequency(k_wave, depth, surface_tension)
            w_b = w_a[minus][:, minus]
            self.omega = 0.5 * (w_a + w_b)
            self.delta = 0.5 * (w_a - w_b)
        self.detuned = dispersion_k is not None
        self.coth_kh = orbit_ratio(k, depth).astype(np.float32)
        self.kx = (idx * dk).astype(np.float32)
        self.ky = (idx * dk).astype(np.float32)
        self.size = m
        self.parallel = int(m >= PARALLEL_FROM_N)
        self._threads = threads
        self._fft = PackedInverseFFT(PACKED_PLANES, m, threads)
        self._velocity_fft = None
        self._fields_time = None
        self._velocity_time = None

    @property
    def backend(self) -> str:
        return self._fft.backend

    def fields(self, t: float) -> np.ndarray:
        """The packed fields (PACKED_LAYOUT) at time t, (4, M, M) complex64, in a buffer reused by the next
        call."""
        if self._fields_time != t:
            _EVOLVE_SPECTRUM[self.parallel](self.p, self.m, self.omega, self.delta, self.detuned, self.kx, self.ky,
                                            t, self._fft.planes.view(np.float32))
            self._fft.execute()
            self._fields_time = t
        return self._fft.planes

    def velocity_fields(self, t: float) -> np.ndarray:
        """Orbital velocity of the surface particles at their labels: (u_x + i u_y, u_z), (2, M, M) complex64."""
        if self._velocity_fft is None:
            self._velocity_fft = PackedInverseFFT(VELOCITY_PLANES, self.size, self._threads)
        if self._velocity_time != t:
            _EVOLVE_VELOCITY[self.parallel](self.p, self.m, self.omega, self.delta, self.detuned, self.coth_kh,
                                            self.kx, self.ky, t, self._velocity_fft.planes.view(np.float32))
            self._velocity_fft.execute()
            self._velocity_time = t
        return self._velocity_fft.planes


def sampling_factor(n: int) -> float:
    """Refinement of the sampling grid: 1.5 up to N = 512 (<= 28 MB of fields), 1 above (memory).

    Measured against exact direct sums (JONSWAP, 4 m grid): max height error 4% of Hs unrefined (1.0), 0.25% at 1.5,
    0.06% at 2.0; 2.0 costs 1.8x the FFT time of 1.5, which breaks the 10 ms budget of a 10^4-point query.
    """
    return 1.5 if n <= 512 else 1.0


class FFTOcean(ProceduralSurface):
    """Tessendorf FFT ocean patch of ``grid_size`` N nodes and ``patch_size`` L metres per side.

    Amplitudes h0(k) = (xi_r + i xi_i) sqrt(F(k) dk^2) / 2 from the sea state's directional density F, so the
    expected field variance is sum F dk^2 = m0 (docs/references.md, section FFT ocean); xi are seeded per
    wavenumber (lattice.py). ``amplitudes="deterministic"``: h0(k) = sqrt(F dk^2 / 2) e^{i phi}, phi seeded per
    wavenumber, so every lattice wave has the amplitude sqrt(2 F dk^2) and the variance is m0 for every seed; each
    wave also gets its own frequency (``lattice.frequency_wavenumbers``, within a quarter lattice spacing of the
    dispersion relation's), so that at a fixed point too the variance tends to m0 over time (Rayleigh amplitudes,
    and waves sharing a frequency, freeze each point's variance at a random value). ``wave_omega`` holds each
    bin's frequency.

    ``grid`` evaluates the spectrum exactly at the N x N nodes. ``sample`` reads a second evaluation on a grid
    refined 1.5x by zero padding (the same band-limited field), stored as cubic B-spline coefficients (the prefilter
    1/B(k) is applied in the spectrum, Unser 1999): off-node values then err by ~0.25% of Hs where bicubic
    interpolation of the N grid erred by ~4% for spectra with energy up to the grid's Nyquist wavenumber.
    Not thread-safe: one caller at a time (the frame buffers are reused).
    """

    def __init__(self, sea_state: SeaState | None = None, grid_size: int = 256, patch_size: float = 256.0,
                 choppiness: float = 1.0, seed: int = 0, origin: tuple[float, float] | None = None,
                 surface_tension: float = 0.0, threads: int | None = None, amplitudes: str = "rayleigh"):
        sea_state = SeaState() if sea_state is None else sea_state
        n, patch_size = check_patch(grid_size, patch_size)
        variance = lattice_variances(sea_state, n, patch_size)
        idx = lattice_indices(n)
        dispersion_k = None
        if check_amplitudes(amplitudes) == "rayleigh":
            xi_r, xi_i = lattice_gaussian_pairs(seed, idx[None, :], idx[:, None])
            h0 = (xi_r + 1j * xi_i) * np.sqrt(variance) / 2.0
        else:
            h0 = np.sqrt(variance / 2.0) * np.exp(1j * lattice_phases(seed, idx[None, :], idx[:, None]))
            dispersion_k = frequency_wavenumbers(seed, idx[None, :], idx[:, None], 2.0 * math.pi / patch_size)
        self.sea_state = sea_state
        self.seed = int(seed)
        self.amplitudes = amplitudes
        self._setup(h0, patch_size, sea_state.depth, choppiness, origin, surface_tension, threads, dispersion_k)

    @classmethod
    def from_amplitudes(cls, h0: np.ndarray, patch_size: float, depth: float = math.inf, choppiness: float = 1.0,
                        origin: tuple[float, float] | None = None, surface_tension: float = 0.0,
                        threads: int | None = None) -> "FFTOcean":
        """An ocean with given complex amplitudes h0 (N, N) in numpy FFT order [ky, kx] (k = 0 and Nyquist are
        ignored): for tests and users with their own spectra."""
        ocean = cls.__new__(cls)
        ocean.sea_state = None
        ocean.seed = None
        ocean.amplitudes = None
        h0 = np.array(h0, dtype=np.complex128)
        if h0.ndim != 2 or h0.shape[0] != h0.shape[1] or not np.isfinite(h0).all():
            raise ValueError("h0 must be a finite square complex array")
        ocean._setup(h0, patch_size, depth, choppiness, origin, surface_tension, threads)
        return ocean

    def _setup(self, h0, patch_size, depth, choppiness, origin, surface_tension, threads, dispersion_k=None):
        n, patch_size = check_patch(h0.shape[0], patch_size)
        self.depth = check_depth(depth)
        self.choppiness = self._check_choppiness(choppiness)
        self.n = n
        self.patch_size = patch_size
        resolution = patch_size / n
        if origin is None:
            origin = (-0.5 * patch_size, -0.5 * patch_size)
        if not all(math.isfinite(o) for o in origin):
            raise ValueError(f"origin must be finite, got {origin}")
        super().__init__(PatchGeometry((float(origin[0]), float(origin[1])), resolution, (n, n)))
        idx = lattice_indices(n)
        h0 = h0.copy()
        nyquist = idx == -(n // 2)
        h0[nyquist, :] = 0.0
        h0[:, nyquist] = 0.0
        h0[0, 0] = 0.0
        self.h0 = h0
        k = np.hypot(*np.meshgrid(idx * (2.0 * math.pi / patch_size), idx * (2.0 * math.pi / patch_size)))
        # The frequency of the wave h0(k) e^{i (k.x - w t)} of each bin, (N, N) numpy FFT order [ky, kx].
        self.wave_omega = angular_frequency(k if dispersion_k is None else dispersion_k, self.depth, surface_tension)
        threads = default_fft_threads(n) if threads is None else int(threads)
        first = (origin[0] + 0.5 * resolution, origin[1] + 0.5 * resolution)
        self._values = SpectralGrid(h0, n, patch_size, first, self.depth, surface_tension, threads,
                                    dispersion_k=dispersion_k)
        m = int(round(n * sampling_factor(n)))
        self._sampling_resolution = patch_size / m
        # Every other N-grid node is a node of the sampling grid too (1.5x), where sample() equals grid() (the
        # spline interpolates its nodes); the sampling grid is periodic, where it starts is free.
        self._sampling_first_node = first
        self._sampling_args = (h0, m, patch_size, self._sampling_first_node, self.depth, surface_tension,
                               default_fft_threads(m) if threads is None else threads)
        self._dispersion_k = dispersion_k
        self._sampling = None   # built on the first sample() call

    @staticmethod
    def _check_choppiness(value: float) -> float:
        value = float(value)
        if not (0.0 <= value <= MAX_CHOPPINESS):
            raise ValueError(f"choppiness must be in [0, {MAX_CHOPPINESS}], got {value}")
        return value

    def set_choppiness(self, value: float) -> None:
        """Change lambda without rebuilding the spectrum (it only scales the displacement)."""
        self.choppiness = self._check_choppiness(value)

    @property
    def fft_backend(self) -> str:
        return self._values.backend

    # --- frames -------------------------------------------------------------------------------------------

    def fields(self, t: float) -> np.ndarray:
        """The grid fields at the N x N nodes at time t, packed (PACKED_LAYOUT): (4, N, N) complex64, in a buffer
        reused by the next call."""
        return self._values.fields(validate_time(t))

    def grid(self, t: float) -> SurfaceGrid:
        return self._grid_from_fields(self.fields(t), t, self.choppiness)

    # --- point queries ------------------------------------------------------------------------------------

    def _sampling_grid(self) -> SpectralGrid:
        if self._sampling is None:
            m = self._sampling_args[1]
            kappa = 2.0 * math.pi * lattice_indices(m) / m
            prefilter = 1.0 / bspline_transfer(kappa)
            self._sampling = SpectralGrid(*self._sampling_args, scale=prefilter[None, :] * prefilter[:, None],
                                          dispersion_k=self._dispersion_k)
        return self._sampling

    def _grid_coordinates(self, x0, y0):
        res = self._sampling_resolution
        return (x0 - self._sampling_first_node[0]) / res, (y0 - self._sampling_first_node[1]) / res

    def invert_displacement(self, x, y, t: float):
        """The generic Newton inversion fused into one numba pass over the points (each point stops when it has
        converged; 3-4x faster than iterating whole arrays)."""
        u, v = self._grid_coordinates(x, y)
        fields, u0, v0 = invert_spline_sheet(self._sampling_grid().fields(t), u, v, self.choppiness,
                                             self._sampling_resolution, NEWTON_TOLERANCE, NEWTON_ITERATIONS)
        return (self._sampling_first_node[0] + u0 * self._sampling_resolution,
                self._sampling_first_node[1] + v0 * self._sampling_resolution,
                self._state_from_fields(fields))

    def height_map(self, t: float) -> np.ndarray:
        """Height above every cell centre (the N-grid nodes), as ``sample`` computes it, but starting Newton from one
        fixed-point step with the exact node displacements (saves an iteration) and skipping normals/velocity."""
        t = validate_time(t)
        shape = self.geometry.shape
        nodes = self.fields(t)
        res = self._sampling_resolution
        cols = np.broadcast_to(np.arange(shape[1]) * (self.geometry.resolution / res), shape).ravel()
        rows = np.broadcast_to((np.arange(shape[0]) * (self.geometry.resolution / res))[:, None], shape).ravel()
        u_start = cols - self.choppiness * nodes[0].imag.ravel() / res
        v_start = rows - self.choppiness * nodes[1].real.ravel() / res
        fields, _, _ = invert_spline_sheet(self._sampling_grid().fields(t), cols, rows, self.choppiness, res,
                                           NEWTON_TOLERANCE, NEWTON_ITERATIONS, u_start, v_start)
        return fields[0].reshape(shape).astype(np.float32)

    def _state_from_fields(self, fields) -> LagrangianState:
        h, dx, dy, hx, hy, dxx, dyy, dxy = fields
        lam = self.choppiness
        return LagrangianState(dx=lam * dx, dy=lam * dy, dxx=lam * dxx, dyy=lam * dyy, dxy=lam * dxy,
                               z=h, zx=hx, zy=hy)

    def lagrangian_state(self, x0, y0, t) -> LagrangianState:
        u, v = self._grid_coordinates(x0, y0)
        return self._state_from_fields(interpolate_bspline(self._sampling_grid().fields(t), u, v))

    def orbital_velocity(self, x0, y0, t) -> np.ndarray:
        u, v = self._grid_coordinates(x0, y0)
        return interpolate_bspline(self._sampling_grid().velocity_fields(t), u, v)[:3].T
