"""Gerstner (trochoidal) waves: trochoid geometry and kinematics, steepness guard, tiling, queries."""
import math

import numpy as np
import pytest

from water_sim.surfaces import reference
from water_sim.surfaces.lattice import WaveComponents, draw_components
from water_sim.surfaces.sea_state import SeaState
from water_sim.surfaces.wave_sum import GerstnerWaves, gerstner_steepness

pytestmark = pytest.mark.unit


def one_wave(patch, m, amplitude, depth=math.inf, n=64, phase=0.4):
    k = 2 * math.pi * m / patch
    w = math.sqrt(9.81 * k * (1.0 if math.isinf(depth) else math.tanh(k * depth)))
    return WaveComponents(np.array([amplitude]), np.array([k]), np.array([0.0]), np.array([w]), np.array([phase]))


def test_fast_grid_matches_numpy_reference():
    waves = draw_components(SeaState(), 32, 128, 300.0, seed=2)
    surface = GerstnerWaves(waves, 128, 300.0, choppiness=1.0)
    xs, ys = surface.geometry.cell_centres()
    for t in (0.0, 13.7, 5000.0):
        grid = surface.grid(t)
        ref = reference.gerstner_frame(waves, surface.steepness, xs, ys, t)
        assert np.abs(grid.z - ref["z"]).max() < 1e-5      # float32 tables against float64
        assert np.abs(grid.x - ref["x"]).max() < 1e-4
        assert np.abs(grid.jacobian - ref["jacobian"]).max() < 1e-5


def test_trochoid_eulerian_mean_level():
    # Single deep-water wave with Q = 1 (Gerstner's trochoid): the mean surface at fixed points lies kA^2/2 below
    # the orbit centres (docs/references.md, Wave sums).
    patch, m, amp = 100.0, 5, 0.8
    waves = one_wave(patch, m, amp)
    surface = GerstnerWaves(waves, 64, patch, choppiness=1.0)
    assert surface.steepness[0] == 1.0          # kA = 0.25 < 0.9: the guard leaves Q alone
    x = np.linspace(0.0, patch, 20_000, endpoint=False)
    z = surface.sample(x, np.zeros_like(x), 3.0).z
    k = 2 * math.pi * m / patch
    # Uniform sampling of a periodic function: the mean converges spectrally; 1e-5 m covers the inversion tolerance.
    assert z.mean() == pytest.approx(-k * amp ** 2 / 2, abs=1e-5)
    # The crest stands A + kA^2/2 above that mean level (sharp crest, flat trough).
    assert z.max() - (-k * amp ** 2 / 2) == pytest.approx(amp + k * amp ** 2 / 2, rel=1e-3)


def test_trochoid_particle_velocity_equals_its_motion():
    # For Q = 1 in deep water each surface point is a water particle on a circular orbit of radius A, speed A w
    # (Gerstner 1802): the velocity sample() returns equals the time derivative of the node's displaced position.
    patch, m, amp = 120.0, 3, 1.0
    waves = one_wave(patch, m, amp)
    surface = GerstnerWaves(waves, 64, patch, choppiness=1.0)
    t, dt = 7.0, 1e-4
    a, b = surface.grid(t - dt), surface.grid(t + dt)
    vx = (b.x - a.x) / (2 * dt)
    vz = (b.z - a.z) / (2 * dt)
    now = surface.grid(t)
    s = surface.sample(now.x[5], now.y[5], t)
    w = waves.omega[0]
    # Central difference in float32 positions: error ~ eps * x / dt = 6e-8 * 60 / 1e-4 -> 4e-2 m/s worst case.
    assert np.allclose(s.velocity[:, 0], vx[5], atol=5e-2 * amp * w)
    assert np.allclose(s.velocity[:, 2], vz[5], atol=5e-2 * amp * w)
    assert np.allclose(np.hypot(s.velocity[:, 0], s.velocity[:, 2]), amp * w, rtol=1e-6)


def test_steepness_guard_prevents_folds():
    # Eight waves each with kA = 0.3: sum Q k A = 2.4 for Q = 1 would fold; the guard scales Q so the sum is 0.9.
    patch, n = 200.0, 256
    ms = [(3, 1), (4, -2), (5, 0), (2, 3), (6, 2), (3, -4), (7, 1), (1, 5)]
    kx = np.array([2 * math.pi * a / patch for a, _ in ms])
    ky = np.array([2 * math.pi * b / patch for _, b in ms])
    k = np.hypot(kx, ky)
    amp = 0.3 / k
    waves = WaveComponents(amp, kx, ky, np.sqrt(9.81 * k), np.linspace(0, 5, 8))
    surface = GerstnerWaves(waves, n, patch, choppiness=1.0)
    assert np.sum(surface.steepness * k * amp) == pytest.approx(0.9)
    for t in np.linspace(0, 30, 7):
        assert surface.grid(t).jacobian.min() >= 0.1 - 1e-5    # J >= 1 - sum Q k A
    # Without the guard the same waves fold.
    xs, ys = surface.geometry.cell_centres()
    assert reference.gerstner_frame(waves, np.ones(8), xs, ys, 0.0)["jacobian"].min() < 0


def test_guard_rejects_bad_settings():
    waves = one_wave(100.0, 2, 0.5)
    with pytest.raises(ValueError):
        gerstner_steepness(waves, 1.5, math.inf, 0.9)
    with pytest.raises(ValueError):
        gerstner_steepness(waves, 0.5, math.inf, 1.0)


def test_gerstner_wave_travels_at_the_dispersion_phase_speed():
    # lambda = 50 m at h = 10 m: c = 8.147 m/s (docs/references.md, Dispersion).
    patch, m = 100.0, 2
    waves = one_wave(patch, m, 0.3, depth=10.0)
    surface = GerstnerWaves(waves, 64, patch, choppiness=0.5, depth=10.0)
    x = np.linspace(0, patch, 4000, endpoint=False)
    k = 2 * math.pi * m / patch

    def phase(t):
        z = surface.sample(x, np.zeros_like(x), t).z
        return np.angle(np.sum(z * np.exp(-1j * k * x)))

    dt = 0.5
    advance = -np.angle(np.exp(1j * (phase(2.0 + dt) - phase(2.0))))
    assert advance / (k * dt) == pytest.approx(8.147, abs=1e-3)


def test_sample_inverts_the_displacement_exactly_and_tiles():
    waves = draw_components(SeaState(wind_speed=14.0), 24, 64, 256.0, seed=9)
    surface = GerstnerWaves(waves, 64, 256.0, choppiness=1.0)
    grid = surface.grid(4.0)
    s = surface.sample(grid.x.ravel(), grid.y.ravel(), 4.0)
    # Analytic sums (no interpolation): only Newton's 1e-5 m tolerance and float32 grid rounding remain.
    assert np.abs(s.z - grid.z.ravel()).max() < 2e-5
    shifted = surface.sample(grid.x.ravel() + 256.0, grid.y.ravel() - 512.0, 4.0)
    assert np.allclose(shifted.z, s.z, atol=2e-5)
