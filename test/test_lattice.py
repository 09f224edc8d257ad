"""Seeded lattice random numbers and wave-component draws."""
import math

import numpy as np
import pytest

from water_sim.surfaces import lattice
from water_sim.surfaces.sea_state import SeaState

pytestmark = pytest.mark.unit

MASK = (1 << 64) - 1


def splitmix64(z: int) -> int:
    """SplitMix64 (Steele, Lea & Flood 2014) in exact Python integers: the platform-independent reference."""
    z = (z + 0x9E3779B97F4A7C15) & MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def reference_uniform(seed: int, m: int, n: int, stream: int) -> float:
    key = splitmix64(seed ^ ((stream * 0x632BE59BD9B4E019) & MASK))
    z = splitmix64(key ^ splitmix64((m & MASK) ^ splitmix64(n & MASK)))
    return ((z >> 11) + 0.5) / 2 ** 53


def test_uniforms_match_exact_integer_reference():
    # Same seed, same numbers on any machine: the numpy uint64 arithmetic equals exact integer arithmetic.
    m = np.array([0, 1, -1, 37, -512, 2047])
    n = np.array([0, -3, 5, -37, 100, -2048])
    for seed in (0, 1, 123456789, 2 ** 62 + 5):
        for stream in (1, 2, 3, 4):
            got = lattice.lattice_uniforms(seed, m, n, stream)
            want = [reference_uniform(seed, int(a), int(b), stream) for a, b in zip(m, n)]
            assert got.tolist() == want


def test_lattice_numbers_do_not_depend_on_grid_size():
    idx64 = lattice.lattice_indices(64)
    idx256 = lattice.lattice_indices(256)
    a = lattice.lattice_uniforms(9, idx64[None, :], idx64[:, None], 1)
    b = lattice.lattice_uniforms(9, idx256[None, :], idx256[:, None], 1)
    # Lattice point (m, n) of the 64-grid is the same point in the 256-grid.
    rows = np.array([np.flatnonzero(idx256 == v)[0] for v in idx64])
    assert np.array_equal(a, b[np.ix_(rows, rows)])


def test_gaussians_are_standard_normal():
    idx = np.arange(-300, 300)
    xr, xi = lattice.lattice_gaussian_pairs(4, idx[None, :], idx[:, None])
    sample = np.concatenate([xr.ravel(), xi.ravel()])        # 720 000 numbers
    se = 1 / math.sqrt(sample.size)                          # standard error of the mean (unit variance)
    assert abs(sample.mean()) < 5 * se
    assert sample.var() == pytest.approx(1.0, abs=5 * math.sqrt(2) * se)
    assert abs(np.mean(xr * xi)) < 5 * math.sqrt(2) * se    # real and imaginary parts uncorrelated
    assert np.mean(sample ** 4) == pytest.approx(3.0, abs=0.05)  # Gaussian kurtosis


def test_lattice_variances_sum_to_spectrum_m0():
    sea = SeaState(spectrum="jonswap_dnv", hs=2.0, tp=8.0)
    var = lattice.lattice_variances(sea, 256, 1600.0)
    # Discrete sum of F dk^2 vs Hs = 2 m: the lattice misses the tail beyond k_max = 0.5 rad/m (~1.3% of m0)
    # and samples the peak with dk = 0.004 rad/m (kp = 0.063); 2% in Hs covers both.
    assert 4 * math.sqrt(var.sum()) == pytest.approx(2.0, rel=0.02)
    assert var[0, 0] == 0.0 and np.all(var[128, :] == 0) and np.all(var[:, 128] == 0)


def test_draw_components_keeps_variance_and_is_seeded():
    sea = SeaState()
    waves = lattice.draw_components(sea, 40, 128, 500.0, seed=3)
    total = lattice.lattice_variances(sea, 128, 500.0).sum()
    assert np.sum(waves.amplitude ** 2 / 2) == pytest.approx(total, rel=1e-12)
    again = lattice.draw_components(sea, 40, 128, 500.0, seed=3)
    other = lattice.draw_components(sea, 40, 128, 500.0, seed=4)
    assert np.array_equal(waves.kx, again.kx) and np.array_equal(waves.phase, again.phase)
    assert not np.array_equal(waves.kx, other.kx)
    # On the lattice, so the surface tiles.
    dk = 2 * math.pi / 500.0
    assert np.allclose(waves.kx / dk, np.round(waves.kx / dk), atol=1e-9)
    assert len(set(zip(waves.kx, waves.ky))) == 40


@pytest.mark.parametrize("n, size", [(3, 10.0), (7, 10.0), (8192, 10.0), (64, -1.0), (64, float("nan"))])
def test_bad_patches_are_rejected(n, size):
    with pytest.raises(ValueError):
        lattice.check_patch(n, size)


# --- the patch must hold the spectrum's peak (docs/references.md, section FFT ocean, table "Patch size") ----------

def test_the_storm_on_the_default_patch_is_what_the_outside_check_found():
    # Hs 8 m / Tp 13 s (jonswap_dnv) on 256 m: MHKiT 1.1.2 found a lattice Hs of 9.13 m on the same inputs. The
    # peak wavelength g Tp^2 / (2 pi) = 264 m is longer than the patch: 0.97 peak wavelengths.
    sea = SeaState(spectrum="jonswap_dnv", hs=8.0, tp=13.0)
    assert lattice.peak_wavelength(sea) == pytest.approx(9.81 * 13.0 ** 2 / (2 * math.pi), rel=1e-12)
    var = lattice.lattice_variances(sea, 256, 256.0)
    assert 4 * math.sqrt(var.sum()) == pytest.approx(9.13, abs=0.01)     # MHKiT's figure, to its 2 decimals
    assert not lattice.patch_holds_peak(sea, 256.0)
    with pytest.raises(ValueError, match=r"256 m holds 0\.97 peak wavelengths .*lambda_p 264 m.*>= 528 m or a "
                                         r"shorter tp"):
        lattice.check_patch_holds_peak(sea, 256.0)


def test_peak_band_hs_ratio_of_holding_and_coarse_patches():
    # The default sea on the default patch (4.2 peak wavelengths): its lattice gives the band's Hs to 0.3%
    # (measured); 1% bounds it. DNV JONSWAP Hs 2 / Tp 8 on 1600 m (16 peak wavelengths): 0.01%.
    assert lattice.patch_peak_hs_ratio(SeaState(), 256.0) == pytest.approx(1.0, abs=0.01)
    assert lattice.patch_peak_hs_ratio(SeaState(spectrum="jonswap_dnv", hs=2.0, tp=8.0), 1600.0) == pytest.approx(
        1.0, abs=0.001)
    # A narrow sea (gamma 5, cos-2s s = 100) on 3 peak wavelengths: one lattice wave under a peak narrower than
    # dk overstates Hs by 9% (measured): refused although it holds more than 2 peak wavelengths.
    narrow = SeaState(spectrum="jonswap_dnv", hs=4.0, tp=7.0, gamma=5.0, spreading_s=100.0)
    assert lattice.patch_peak_hs_ratio(narrow, 230.0) > 1.05
    with pytest.raises(ValueError, match="too few to resolve this peak: the patch's waves give an Hs 9% above"):
        lattice.check_patch_holds_peak(narrow, 230.0)
    # The suggested size is itself accepted.
    with pytest.raises(ValueError) as refused:
        lattice.check_patch_holds_peak(narrow, 230.0)
    suggested = float(str(refused.value).split(">= ")[1].split(" m")[0])
    lattice.check_patch_holds_peak(narrow, suggested)


# --- amplitudes ----------------------------------------------------------------------------------------------------

def test_deterministic_draw_has_exact_amplitudes_seeded_phases_and_jittered_frequencies():
    sea = SeaState()
    waves = lattice.draw_components(sea, 40, 128, 500.0, seed=3, amplitudes="deterministic")
    default = lattice.draw_components(sea, 40, 128, 500.0, seed=3)      # the wave sums' draw: deterministic
    assert np.array_equal(waves.omega, default.omega) and np.array_equal(waves.phase, default.phase)
    total = lattice.lattice_variances(sea, 128, 500.0).sum()
    assert np.sum(waves.amplitude ** 2 / 2) == pytest.approx(total, rel=1e-12)   # Hs kept for every seed
    dk = 2 * math.pi / 500.0
    m, n = np.round(waves.kx / dk).astype(int), np.round(waves.ky / dk).astype(int)
    assert np.array_equal(waves.phase, lattice.lattice_phases(3, m, n))
    # Each wave's frequency is that of a wavenumber within dk/4 of its own: w^2 = g k' with |k' - |k|| <= dk/4.
    k_prime = waves.omega ** 2 / 9.81
    assert np.all(np.abs(k_prime - waves.k) <= 0.25 * dk * (1 + 1e-9))
    assert np.unique(waves.omega).size == len(waves)


def test_rayleigh_draw_scales_by_the_lattice_gaussians():
    sea = SeaState()
    det = lattice.draw_components(sea, 40, 128, 500.0, seed=3, amplitudes="deterministic")
    ray = lattice.draw_components(sea, 40, 128, 500.0, seed=3, amplitudes="rayleigh")
    assert np.array_equal(det.kx, ray.kx) and np.array_equal(det.ky, ray.ky)   # the same waves are drawn
    dk = 2 * math.pi / 500.0
    xr, xi = lattice.lattice_gaussian_pairs(3, np.round(ray.kx / dk).astype(int), np.round(ray.ky / dk).astype(int))
    assert np.allclose(ray.amplitude, det.amplitude * np.hypot(xr, xi) / math.sqrt(2), rtol=1e-14)
    assert np.allclose(np.cos(ray.phase), xr / np.hypot(xr, xi), atol=1e-14)
    assert np.allclose(ray.omega, np.sqrt(9.81 * ray.k), rtol=1e-14)            # exact dispersion
    with pytest.raises(ValueError, match="amplitudes"):
        lattice.draw_components(sea, 40, 128, 500.0, seed=3, amplitudes="uniform")
