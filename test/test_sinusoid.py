"""Sums of sinusoids (Max 1981) with Finch's sharpened crests (GPU Gems 1 ch. 1)."""
import math

import numpy as np
import pytest

from water_sim.surfaces.lattice import WaveComponents, draw_components
from water_sim.surfaces.sea_state import SeaState
from water_sim.surfaces.wave_sum import SinusoidSum, sharpened_harmonics

pytestmark = pytest.mark.unit


def test_sharpened_crest_matches_finch_formula():
    patch = 80.0
    k = 2 * math.pi * 3 / patch
    waves = WaveComponents(np.array([0.7]), np.array([k]), np.array([0.0]), np.array([math.sqrt(9.81 * k)]),
                           np.array([0.2]))
    x = np.linspace(0, patch, 501)
    t = 1.3
    theta = k * x - waves.omega[0] * t + 0.2
    for sharpness in (1, 2, 3, 6):
        z = SinusoidSum(waves, 32, patch, sharpness).sample(x, np.zeros_like(x), t).z
        shape = 2 * 0.7 * ((np.cos(theta) + 1) / 2) ** sharpness
        # Finch: W = 2 A ((sin(.) + 1)/2)^k (cosine phase here); the model removes its mean 2A C(2k,k)/4^k.
        mean = 2 * 0.7 * math.comb(2 * sharpness, sharpness) / 4 ** sharpness
        assert np.allclose(z, shape - mean, atol=1e-6)


def test_plain_sum_is_the_cosine_sum_with_zero_mean():
    assert np.array_equal(sharpened_harmonics(1), [1.0])
    waves = draw_components(SeaState(), 16, 64, 128.0, seed=1)
    surface = SinusoidSum(waves, 64, 128.0, 1)
    grid = surface.grid(2.0)
    xs, ys = surface.geometry.cell_centres()
    gx, gy = np.meshgrid(xs, ys)
    direct = sum(a * np.cos(kx * gx + ky * gy - w * 2.0 + p)
                 for a, kx, ky, w, p in zip(waves.amplitude, waves.kx, waves.ky, waves.omega, waves.phase))
    assert np.abs(grid.z - direct).max() < 1e-5
    assert abs(grid.z.mean()) < 1e-6    # lattice waves average to zero over the patch
    assert np.array_equal(grid.x, np.broadcast_to(xs.astype(np.float32), grid.shape))   # no displacement


def test_sinusoid_tiles_and_normals_are_unit_and_up():
    waves = draw_components(SeaState(), 16, 64, 128.0, seed=1)
    surface = SinusoidSum(waves, 64, 128.0, 3)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-64, 64, 300), rng.uniform(-64, 64, 300)
    a = surface.sample(x, y, 1.0)
    b = surface.sample(x - 128.0, y + 128.0, 1.0)
    assert np.allclose(a.z, b.z, atol=1e-6)
    assert np.allclose(np.linalg.norm(a.normal, axis=1), 1.0) and np.all(a.normal[:, 2] > 0)


@pytest.mark.parametrize("sharpness", [0, 17, 2.5])
def test_bad_sharpness_is_rejected(sharpness):
    with pytest.raises(ValueError):
        sharpened_harmonics(sharpness)
