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
