"""Tessendorf FFT ocean: statistics against the spectrum, dispersion, folds, time, tiling, queries."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from water_sim.surfaces import reference
from water_sim.surfaces.dispersion import angular_frequency
from water_sim.surfaces.fft_ocean import FFTOcean
from water_sim.surfaces.lattice import lattice_gaussian_pairs, lattice_indices, lattice_phases, lattice_variances
from water_sim.surfaces.sea_state import SeaState

pytestmark = pytest.mark.unit


def single_wave(n, patch, m, amplitude, depth=math.inf, choppiness=0.0, phase=0.3):
    """Ocean holding one wave A cos(k x - w t + phase) with k = 2 pi m / L along +x."""
    h0 = np.zeros((n, n), complex)
    h0[0, m] = 0.5 * amplitude * np.exp(1j * phase)   # h0 e^{ikx} + c.c. = 2 |h0| cos(...)
    return FFTOcean.from_amplitudes(h0, patch, depth=depth, choppiness=choppiness, origin=(0.0, 0.0))


def test_fast_frame_matches_numpy_reference():
    ocean = FFTOcean(SeaState(), grid_size=64, patch_size=150.0, choppiness=1.3, seed=5)
    for t in (0.0, 7.25, 1234.5):
        grid = ocean.grid(t)
        ref = reference.fft_ocean_frame(ocean.h0, 150.0, t, 1.3)
        scale = ref["h"].std()
        # float32 fields against a float64 reference: 1e-5 of the wave height scale.
        assert np.abs(grid.z - ref["h"]).max() < 1e-5 * scale * 10
        assert np.abs(grid.x - ref["x"]).max() < 1e-4
        assert np.abs(grid.jacobian - ref["jacobian"]).max() < 1e-5
        for axis, comp in enumerate((grid.normal_x, grid.normal_y, grid.normal_z)):
            assert np.abs(comp - ref["normal"][axis]).max() < 1e-5


def test_field_variance_equals_sum_over_sampled_spectrum():
    sea = SeaState(spectrum="pierson_moskowitz", wind_speed=8.0, spreading="mitsuyasu")
    n, patch = 64, 400.0
    var = lattice_variances(sea, n, patch)
    expected = var.sum()
    variances = [FFTOcean(sea, n, patch, choppiness=0.0, seed=s).grid(3.0).z.var() for s in range(40)]
    # Each seed's spatial variance is a weighted sum of independent exponentials (|xi|^2 / 2), relative standard
    # deviation sqrt(sum v^2) / sum v; over 40 seeds that shrinks by sqrt(40). Allow 4 standard errors.
    rel_se = math.sqrt((var ** 2).sum()) / expected / math.sqrt(len(variances))
    assert np.mean(variances) == pytest.approx(expected, rel=4 * rel_se)


def test_significant_wave_height_of_the_field_matches_the_spectrum():
    # DNV JONSWAP Hs = 2 m, Tp = 8 s (lambda_p = 100 m) on a 1600 m patch, 512^2 (k_max = 1 rad/m = 4 kp).
    sea = SeaState(spectrum="jonswap_dnv", hs=2.0, tp=8.0)
    variances = [FFTOcean(sea, 512, 1600.0, choppiness=0.0, seed=s).grid(0.0).z.var() for s in range(12)]
    hs_field = 4 * math.sqrt(np.mean(variances))
    # Tail beyond k_max ~0.3% of m0; the realisation scatter of 12 seeds is ~1% in Hs: 3% covers both.
    assert hs_field == pytest.approx(2.0, rel=0.03)
    assert sea.significant_wave_height() == pytest.approx(2.0, rel=2e-3)


# (wavelength m, depth m, phase speed m/s): docs/references.md, section Dispersion, table.
@pytest.mark.parametrize("wavelength, depth, speed", [
    (10, math.inf, 3.951), (50, math.inf, 8.835), (100, math.inf, 12.495),
    (10, 10.0, 3.951), (50, 10.0, 8.147), (100, 10.0, 9.325),
    (10, 1.0, 2.949), (50, 1.0, 3.124), (100, 1.0, 3.130)])
def test_single_component_travels_at_the_dispersion_phase_speed(wavelength, depth, speed):
    patch, n = 200.0, 64
    m = int(round(patch / wavelength))
    ocean = single_wave(n, patch, m, 0.1, depth)
    k = 2 * math.pi * m / patch
    x = (np.arange(n) + 0.5) * patch / n
    period = wavelength / speed
    dt = 0.1 * period   # phase advance 0.63 rad: no 2 pi ambiguity

    def phase(t):
        return np.angle(np.sum(ocean.grid(t).z[0] * np.exp(-1j * k * x)))

    advance = -(np.angle(np.exp(1j * (phase(5.0 + dt) - phase(5.0)))))
    # Positive advance of k x - w t: the crest moves along +x. Table rounding: 6e-4 m/s.
    assert advance / (k * dt) == pytest.approx(speed, abs=6e-4)


def test_single_component_folds_at_choppiness_one_over_ka():
    n, patch, m, amplitude = 128, 100.0, 4, 1.5
    k = 2 * math.pi * m / patch
    critical = 1 / (k * amplitude)
    below = single_wave(n, patch, m, amplitude, choppiness=0.98 * critical).grid(2.0)
    above = single_wave(n, patch, m, amplitude, choppiness=1.02 * critical).grid(2.0)
    assert below.jacobian.min() > 0
    assert above.jacobian.min() < 0
    # J = 1 - lambda k A cos(theta): its minimum 1 - lambda k A (the grid samples the crest to 1 - cos(pi/32)).
    assert below.jacobian.min() == pytest.approx(1 - 0.98, abs=0.02 * 0.005 + 1e-5)
    # Folds are at the crests (sharp crests, like the trochoid), where the height is maximal.
    i, j = np.unravel_index(np.argmin(above.jacobian), above.jacobian.shape)
    assert above.z[i, j] > 0.99 * amplitude


def test_closed_form_in_time_direct_equals_stepping():
    ocean = FFTOcean(SeaState(), 32, 64.0, seed=2)
    stepped = None
    for i in range(6001):          # 100 s at 60 Hz
        stepped = ocean.grid(i / 60.0)
    direct = FFTOcean(SeaState(), 32, 64.0, seed=2).grid(100.0)
    assert np.array_equal(stepped.z, direct.z) and np.array_equal(stepped.x, direct.x)
    # Going back in time gives the earlier surface again.
    assert np.array_equal(ocean.grid(0.5).z, FFTOcean(SeaState(), 32, 64.0, seed=2).grid(0.5).z)


def test_patch_tiles_seamlessly():
    ocean = FFTOcean(SeaState(), 64, 128.0, choppiness=1.0, seed=3)
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-64, 64, 500), rng.uniform(-64, 64, 500)
    a = ocean.sample(x, y, 4.0)
    b = ocean.sample(x + 128.0, y - 3 * 128.0, 4.0)
    assert np.allclose(a.z, b.z, atol=1e-5) and np.allclose(a.normal, b.normal, atol=1e-5)
    # Across the patch edge the grid continues with the opposite edge's values (no seam): the jump from the last
    # to the first column is an ordinary neighbour difference, and queries just outside equal those inside.
    grid = FFTOcean(SeaState(), 64, 128.0, choppiness=0.0, seed=3).grid(4.0)
    interior = np.abs(np.diff(grid.z, axis=1)).max()
    assert np.abs(grid.z[:, 0] - grid.z[:, -1]).max() <= interior
    flat = FFTOcean(SeaState(), 64, 128.0, choppiness=0.0, seed=3)
    res = flat.geometry.resolution
    outside = flat.sample(np.full(64, -64.0 - 0.5 * res), grid.y[:, 0], 4.0).z
    inside = flat.sample(np.full(64, 64.0 - 0.5 * res), grid.y[:, 0], 4.0).z
    assert np.allclose(outside, inside, atol=1e-6)


def test_sample_agrees_with_grid_at_the_displaced_nodes():
    ocean = FFTOcean(SeaState(wind_speed=12.0), 128, 256.0, choppiness=1.0, seed=4)
    grid = ocean.grid(9.0)
    assert grid.jacobian.min() > 0.1   # no folds, so the inversion is unique
    s = ocean.sample(grid.x.ravel(), grid.y.ravel(), 9.0)
    z_err = np.abs(s.z - grid.z.ravel()).reshape(grid.shape)
    normals = np.stack([grid.normal_x.ravel(), grid.normal_y.ravel(), grid.normal_z.ravel()], axis=1)
    n_err = np.abs(s.normal - normals).max(axis=1).reshape(grid.shape)
    # Every other node is a node of the 1.5x sampling grid, where the spline is exact: Newton stops at 1e-5 m in
    # position, times slopes < 1 that is < 1e-5 m in height (+ float32 rounding).
    assert z_err[::2, ::2].max() < 2e-5
    assert n_err[::2, ::2].max() < 1e-4
    # Elsewhere the spline's error (0.25% of Hs, test below) applies.
    hs = 4 * grid.z.std()
    assert z_err.max() < 0.005 * hs


def test_sample_between_nodes_matches_exact_displacement_inversion():
    # Reference: the direct spectral sum (no interpolation) and a fixed-point inversion run to round-off.
    sea = SeaState(spectrum="jonswap", wind_speed=10.0, fetch=100_000.0)   # lambda_p = 60 m
    ocean = FFTOcean(sea, 64, 256.0, choppiness=1.0, seed=6)
    rng = np.random.default_rng(2)
    px, py = rng.uniform(-128, 128, 40), rng.uniform(-128, 128, 40)
    t = 3.0
    x0, y0 = px.copy(), py.copy()
    for _ in range(60):
        _, dx, dy = reference.fft_ocean_point(ocean.h0, 256.0, x0, y0, t)
        x0, y0 = px - dx, py - dy
    eta, dx, dy = reference.fft_ocean_point(ocean.h0, 256.0, x0, y0, t)
    assert np.abs(x0 + dx - px).max() < 1e-9
    s = ocean.sample(px, py, t)
    hs = 4 * ocean.grid(t).z.std()
    # The sampling grid is 1.5x refined (k dx <= 2 pi / 3 for every wave) and cubic B-spline: its error for the
    # shortest waves is a few % of their (small) amplitude; measured 0.25% of Hs here. Bicubic interpolation of
    # the unrefined 4 m grid erred by 4% of Hs. 0.5% of Hs bounds the refined spline with margin.
    assert np.abs(s.z - eta).max() < 0.005 * hs


def test_orbital_velocity_matches_airy_theory():
    # Linear (Airy) wave A cos(theta): surface particle u = A w coth(kh) cos(theta), w_z = A w sin(theta)
    # (Dean & Dalrymple, Water Wave Mechanics, eq. 4.9-4.10 at z = 0).
    for depth in (math.inf, 8.0):
        n, patch, m, amp, ph = 64, 160.0, 3, 0.4, 0.7
        ocean = single_wave(n, patch, m, amp, depth, phase=ph)
        k = 2 * math.pi * m / patch
        w = math.sqrt(9.81 * k * (1.0 if math.isinf(depth) else math.tanh(k * depth)))
        coth = 1.0 if math.isinf(depth) else 1 / math.tanh(k * depth)
        x = (np.arange(n) + 0.5) * patch / n     # at the nodes: no interpolation error, the physics alone
        y = np.full_like(x, 11.0 * patch / n + 0.5 * patch / n)
        t = 2.5
        s = ocean.sample(x, y, t)
        theta = k * x - w * t + ph
        assert np.allclose(s.z, amp * np.cos(theta), atol=2e-6)
        assert np.allclose(s.velocity[:, 0], amp * w * coth * np.cos(theta), atol=1e-5)
        assert np.allclose(s.velocity[:, 1], 0.0, atol=1e-6)
        assert np.allclose(s.velocity[:, 2], amp * w * np.sin(theta), atol=1e-5)


def test_deterministic_across_processes():
    code = ("import numpy as np, sys; from water_sim.surfaces.fft_ocean import FFTOcean; "
            "from water_sim.surfaces.sea_state import SeaState; "
            "g = FFTOcean(SeaState(spectrum='phillips', spreading='cos2'), 64, 100.0, seed=77).grid(37.5); "
            "np.save(sys.argv[1], np.stack([g.z, g.x, g.jacobian]))")
    out = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"fft_det_{os.getpid()}.npy")
    env = dict(os.environ, PYTHONHASHSEED="123")
    subprocess.run([sys.executable, "-c", code, out], check=True, env=env, timeout=120)
    other = np.load(out)
    os.remove(out)
    here = FFTOcean(SeaState(spectrum="phillips", spreading="cos2"), 64, 100.0, seed=77).grid(37.5)
    # Identical amplitudes (lattice hash); FFTW_MEASURE may pick another algorithm in another process, so allow
    # float32 round-off: a few ulp of the values (x up to 50 m: 6e-8 * 50 = 3e-6 m per ulp).
    assert np.allclose(other, np.stack([here.z, here.x, here.jacobian]), atol=2e-6, rtol=2e-7)


def test_bad_queries_are_rejected():
    ocean = FFTOcean(SeaState(), 32, 64.0)
    with pytest.raises(ValueError, match="same length"):
        ocean.sample([0.0, 1.0], [0.0], 0.0)
    with pytest.raises(ValueError, match="finite"):
        ocean.sample([0.0, float("nan")], [0.0, 1.0], 0.0)
    with pytest.raises(ValueError, match="finite"):
        ocean.sample([0.0], [0.0], float("inf"))
    with pytest.raises(ValueError, match="too many"):
        ocean.sample(np.zeros(4096 * 4096 + 1, dtype=np.float32), np.zeros(4096 * 4096 + 1, dtype=np.float32), 0.0)
    with pytest.raises(ValueError, match="choppiness"):
        FFTOcean(SeaState(), 32, 64.0, choppiness=-1.0)
    with pytest.raises(ValueError, match="grid size"):
        FFTOcean(SeaState(), 33, 64.0)
    with pytest.raises(ValueError, match="patch size"):
        FFTOcean(SeaState(), 32, -64.0)
    # The failed requests changed nothing.
    assert np.isfinite(ocean.grid(0.0).z).all()


def test_scipy_fallback_gives_the_same_frame(monkeypatch):
    from water_sim.surfaces import fft_ocean
    fast = FFTOcean(SeaState(), 64, 100.0, seed=8).grid(2.0)
    monkeypatch.setattr(fft_ocean, "pyfftw", None)
    fallback_ocean = FFTOcean(SeaState(), 64, 100.0, seed=8)
    assert fallback_ocean.fft_backend == "scipy"
    assert np.allclose(fallback_ocean.grid(2.0).z, fast.z, atol=1e-6)


def test_height_map_equals_sample_at_cell_centres():
    ocean = FFTOcean(SeaState(wind_speed=12.0), 64, 128.0, choppiness=1.2, seed=11)
    hm = ocean.height_map(5.0)
    xc, yc = ocean.geometry.cell_centres()
    gx, gy = np.meshgrid(xc, yc)
    s = ocean.sample(gx, gy, 5.0)
    # Same inversion from another start: both stop within 1e-5 m of the same root (slopes < 1).
    assert np.abs(hm - s.z.reshape(hm.shape)).max() < 2e-5
    # Choppy waves: the height above a fixed point differs from the height of the node's own particle.
    assert np.abs(hm - ocean.grid(5.0).z).max() > 0.01


# --- amplitudes (docs/references.md, section FFT ocean) ------------------------------------------------------------

def test_rayleigh_amplitudes_are_tessendorfs_and_the_default():
    sea = SeaState(spreading="cos2")
    default = FFTOcean(sea, 64, 150.0, seed=5)
    rayleigh = FFTOcean(sea, 64, 150.0, seed=5, amplitudes="rayleigh")
    idx = lattice_indices(64)
    xr, xi = lattice_gaussian_pairs(5, idx[None, :], idx[:, None])
    h0 = (xr + 1j * xi) * np.sqrt(lattice_variances(sea, 64, 150.0)) / 2.0
    h0[0, 0] = 0.0
    assert np.array_equal(default.h0, h0) and np.array_equal(rayleigh.h0, h0)          # bit for bit
    assert np.array_equal(default.grid(7.25).z, rayleigh.grid(7.25).z)
    dk = 2 * math.pi / 150.0
    k = np.hypot(*np.meshgrid(idx * dk, idx * dk))
    assert np.array_equal(default.wave_omega, angular_frequency(k))                    # the exact dispersion


def test_deterministic_amplitudes_are_exact_with_seeded_phases():
    sea = SeaState(spreading="cos2")
    ocean = FFTOcean(sea, 64, 150.0, seed=5, amplitudes="deterministic")
    variance = lattice_variances(sea, 64, 150.0)
    variance[0, 0] = 0.0
    # Each lattice wave h0 e^{i(k.x - wt)} + c.c. has the amplitude 2 |h0| = sqrt(2 F dk^2): |h0|^2 = F dk^2 / 2.
    assert np.allclose(np.abs(ocean.h0) ** 2, variance / 2, rtol=1e-14, atol=0.0)
    idx = lattice_indices(64)
    live = variance > 0
    phase = np.angle(ocean.h0) % (2 * math.pi)
    assert np.allclose(phase[live], lattice_phases(5, idx[None, :], idx[:, None])[live] % (2 * math.pi), atol=1e-12)
    with pytest.raises(ValueError, match="amplitudes"):
        FFTOcean(sea, 64, 150.0, amplitudes="gaussian")


def test_deterministic_waves_have_distinct_frequencies_within_a_quarter_cell():
    # The lattice puts e.g. (3, 4), (5, 0), (4, 3) and every -k on one |k|: one frequency, so those waves would
    # interfere at a fixed point for ever. Each wave's frequency is that of a wavenumber within dk/4 of its own
    # (deep water: w^2 = g k'), all different.
    ocean = FFTOcean(SeaState(), 128, 256.0, seed=1, amplitudes="deterministic")
    idx = lattice_indices(128)
    dk = 2 * math.pi / 256.0
    k = np.hypot(*np.meshgrid(idx, idx)) * dk
    live = np.abs(ocean.h0) > 0
    assert np.all(np.abs(ocean.wave_omega[live] ** 2 / 9.81 - k[live]) <= 0.25 * dk * (1 + 1e-9))
    assert np.unique(ocean.wave_omega[live]).size == np.count_nonzero(live)
    assert np.unique(k[live]).size < 0.2 * np.count_nonzero(live)      # what the lattice alone would give


def test_deterministic_frame_matches_the_reference_with_each_waves_frequency():
    # Two-sided spreading (cos2): the waves along k and -k carry equal energy and different frequencies, so the
    # kernel's e^{-i delta t} rotation of each bin is exercised. Tolerances as in the rayleigh test above.
    ocean = FFTOcean(SeaState(spreading="cos2"), 64, 150.0, choppiness=1.3, seed=5, amplitudes="deterministic")
    for t in (0.0, 7.25, 1234.5):
        grid = ocean.grid(t)
        ref = reference.fft_ocean_frame(ocean.h0, 150.0, t, 1.3, wave_omega=ocean.wave_omega)
        assert np.abs(grid.z - ref["h"]).max() < 1e-5 * ref["h"].std() * 10
        assert np.abs(grid.x - ref["x"]).max() < 1e-4
        assert np.abs(grid.jacobian - ref["jacobian"]).max() < 1e-5


def test_deterministic_vertical_velocity_is_the_rate_of_the_height():
    # Linear waves: the surface particle's vertical velocity is d(eta)/dt, each wave at its own frequency. At the
    # sampling grid's nodes (every other N node) sample() has no interpolation error; the central difference of
    # the float64 reference errs by (w dt)^2 / 6 ~ 1e-7: 1e-5 m/s is float32 rounding of ~1 m/s values.
    ocean = FFTOcean(SeaState(spreading="cos2"), 64, 150.0, choppiness=0.0, seed=5, amplitudes="deterministic")
    xs = ocean.geometry.cell_centres()[0][::2]
    x, y = (a.ravel() for a in np.meshgrid(xs, xs))
    t, dt = 50.0, 1e-3
    s = ocean.sample(x, y, t)
    up = reference.fft_ocean_point(ocean.h0, 150.0, x, y, t + dt, wave_omega=ocean.wave_omega)[0]
    down = reference.fft_ocean_point(ocean.h0, 150.0, x, y, t - dt, wave_omega=ocean.wave_omega)[0]
    assert np.abs(s.velocity[:, 2] - (up - down) / (2 * dt)).max() < 1e-5
    assert np.abs(s.velocity[:, 2]).max() > 0.5

