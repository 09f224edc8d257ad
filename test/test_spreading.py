"""Directional spreading functions: each integrates to 1 over the circle (docs/references.md, Spreading) and peaks
downwind."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from water_sim.surfaces import spreading

pytestmark = pytest.mark.validation

THETA = np.linspace(-math.pi, math.pi, 200_001)


def integral(d):
    return np.trapezoid(d, THETA)


def test_cos2_integrates_to_one_and_is_tessendorfs_factor():
    d = spreading.cos2(THETA)
    assert integral(d) == pytest.approx(1.0, abs=1e-9)
    # Proportional to |k^ . w^|^2 = cos^2(theta) (Tessendorf 2001), both directions.
    assert np.allclose(d * math.pi, np.cos(THETA) ** 2)


@pytest.mark.parametrize("s", [0.0, 0.5, 1.0, 5.0, 10.0, 40.0, 300.0])
def test_cos_2s_integrates_to_one(s):
    assert integral(spreading.cos_2s(THETA, s)) == pytest.approx(1.0, abs=1e-8)


def test_cos_2s_special_values():
    # s = 0 is isotropic: 1/(2 pi); s = 1: Gamma(2)/(2 sqrt(pi) Gamma(3/2)) = 1/pi, i.e. (1 + cos th)/(2 pi).
    assert np.allclose(spreading.cos_2s(THETA, 0.0), 1 / (2 * math.pi))
    assert np.allclose(spreading.cos_2s(THETA, 1.0), (1 + np.cos(THETA)) / (2 * math.pi))


@pytest.mark.parametrize("ratio", [0.3, 0.7, 1.0, 1.5, 3.0])
@pytest.mark.parametrize("u10", [5.0, 15.0])
def test_mitsuyasu_integrates_to_one(ratio, u10):
    wp = 0.877 * 9.81 / (1.026 * u10)
    d = spreading.make_spreading("mitsuyasu", wp, u10)
    # Small s (far below the peak) has a cusp at +-pi: adaptive quadrature, not the trapezoid.
    value, _ = quad(lambda th: float(d(np.array([th]), np.array([ratio * wp]))[0]), -math.pi, math.pi,
                    epsabs=1e-11, limit=200)
    assert value == pytest.approx(1.0, abs=1e-8)


def test_mitsuyasu_exponent():
    # Mitsuyasu et al. 1975: s(fp) = s_max = 11.5 (wp U10/g)^-2.5; s ~ f^5 below, f^-2.5 above the peak.
    wp, u10 = 0.8, 10.0
    s_max = 11.5 * (wp * u10 / 9.81) ** -2.5
    assert spreading.mitsuyasu_s(wp, wp, u10) == pytest.approx(s_max)
    assert spreading.mitsuyasu_s(0.5 * wp, wp, u10) == pytest.approx(s_max * 0.5 ** 5)
    assert spreading.mitsuyasu_s(2.0 * wp, wp, u10) == pytest.approx(s_max * 2.0 ** -2.5)


@pytest.mark.parametrize("ratio", [0.3, 0.56, 0.8, 0.95, 1.2, 1.6, 2.5, 5.0])
def test_donelan_banner_integrates_to_one(ratio):
    d = spreading.make_spreading("donelan_banner", 1.0, 10.0)(THETA, np.full_like(THETA, ratio))
    assert integral(d) == pytest.approx(1.0, abs=1e-8)


def test_donelan_banner_beta():
    # Donelan, Hamilton & Hui 1985: beta = 2.61 r^1.3 below r = 0.95, 2.28 r^-1.3 up to 1.6; Banner 1990 above.
    assert spreading.donelan_banner_beta(0.8, 1.0) == pytest.approx(2.61 * 0.8 ** 1.3)
    assert spreading.donelan_banner_beta(1.2, 1.0) == pytest.approx(2.28 * 1.2 ** -1.3)
    banner = 10 ** (-0.4 + 0.8393 * math.exp(-0.567 * math.log(4.0)))
    assert spreading.donelan_banner_beta(2.0, 1.0) == pytest.approx(banner)


@pytest.mark.parametrize("name", spreading.SPREADINGS.names())
def test_spreading_peaks_in_the_mean_direction(name):
    d = spreading.make_spreading(name, 1.0, 10.0)(THETA, np.ones_like(THETA))
    at_mean = spreading.make_spreading(name, 1.0, 10.0)(np.zeros(1), np.ones(1))[0]
    assert at_mean == pytest.approx(d.max(), rel=1e-12)   # cos2 (two-sided) is as high at +-pi, the others lower
    assert np.all(d >= 0)
    if name != "cos2":
        assert d[0] < 0.5 * at_mean


def test_unknown_spreading_is_rejected():
    with pytest.raises(ValueError, match="unknown spreading"):
        spreading.make_spreading("cos7", 1.0, 10.0)
