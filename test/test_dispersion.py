"""Dispersion relations against the published/computed values in docs/references.md, section Dispersion."""
import math

import numpy as np
import pytest

from water_sim.surfaces import dispersion

pytestmark = pytest.mark.validation

# Phase speed c = sqrt(g/k tanh kh) (m/s), docs/references.md table (computed, g = 9.81), quoted to 4 digits.
PHASE_SPEED_TABLE = [  # (wavelength m, depth m, c m/s)
    (10, 1, 2.949), (50, 1, 3.124), (100, 1, 3.130),
    (10, 10, 3.951), (50, 10, 8.147), (100, 10, 9.325),
    (10, math.inf, 3.951), (50, math.inf, 8.835), (100, math.inf, 12.495),
]


@pytest.mark.parametrize("wavelength, depth, expected", PHASE_SPEED_TABLE)
def test_phase_speed_matches_table(wavelength, depth, expected):
    c = dispersion.phase_speed(2 * math.pi / wavelength, depth)
    # The table is rounded to the last digit given: half a unit there is <= 0.02%.
    assert c == pytest.approx(expected, abs=6e-4)


def test_shallow_water_limit_is_sqrt_gh():
    # docs/references.md: shallow limit sqrt(g h) = 3.132 m/s at h = 1 m; kh = 2 pi / 10 000 is deep in the limit.
    assert dispersion.phase_speed(2 * math.pi / 10_000.0, 1.0) == pytest.approx(3.132, abs=6e-4)
    assert dispersion.phase_speed(0.0, 1.0) == pytest.approx(math.sqrt(9.81), rel=1e-12)


def test_capillary_gravity_minimum_phase_speed():
    # docs/references.md: minimum phase speed 0.2312 m/s at lambda = 1.712 cm (sigma = 0.0728 N/m, rho = 1000).
    wavelengths = np.linspace(0.005, 0.05, 200_001)
    k = 2 * math.pi / wavelengths
    c = dispersion.capillary_gravity_omega(k) / k
    i = int(np.argmin(c))
    assert c[i] == pytest.approx(0.2312, abs=1e-4)
    assert wavelengths[i] == pytest.approx(0.01712, abs=1e-5)


def test_deep_and_finite_depth_functions_agree_with_the_general_relation():
    k = np.geomspace(1e-3, 10.0, 50)
    assert np.allclose(dispersion.deep_water_omega(k), np.sqrt(9.81 * k), rtol=1e-14)
    assert np.allclose(dispersion.finite_depth_omega(k, 5.0), np.sqrt(9.81 * k * np.tanh(5.0 * k)), rtol=1e-14)


def test_wavenumber_inverts_the_dispersion_relation():
    omega = np.geomspace(0.05, 20.0, 200)
    for depth in (0.5, 3.0, 40.0, math.inf):
        k = dispersion.wavenumber(omega, depth)
        assert np.allclose(dispersion.finite_depth_omega(k, depth) if math.isfinite(depth)
                           else dispersion.deep_water_omega(k), omega, rtol=1e-12)


def test_group_speed_limits():
    # Deep water c_g = c/2; shallow water c_g -> c = sqrt(g h) (Lamb 1932, art. 236).
    k = np.array([0.5, 1.0, 4.0])
    assert np.allclose(dispersion.group_speed(k), 0.5 * dispersion.phase_speed(k), rtol=1e-14)
    assert dispersion.group_speed(1e-5, 2.0) == pytest.approx(math.sqrt(9.81 * 2.0), rel=1e-6)


@pytest.mark.parametrize("depth", [0.0, -1.0, float("nan")])
def test_invalid_depth_is_rejected(depth):
    with pytest.raises(ValueError, match="depth"):
        dispersion.angular_frequency(1.0, depth)
