"""Spectra against published numbers (docs/references.md, section Spectra): PM fully developed sea, DNV JONSWAP, TMA,
Phillips."""
import math

import numpy as np
import pytest

from water_sim.surfaces import spectra

pytestmark = pytest.mark.validation

OMEGA = np.linspace(1e-3, 40.0, 400_001)  # rad/s; fine enough that the trapezoid error is < 1e-6 of m0


def moment(s, order=0):
    return np.trapezoid(OMEGA ** order * s, OMEGA)


# Fully developed sea, docs/references.md (Stewart 2008; U19.5 = 1.026 U10): U10, Hs, Tp.
PM_TABLE = [(5, 0.561, 3.75), (10, 2.245, 7.49), (15, 5.05, 11.24), (20, 8.98, 14.98)]


@pytest.mark.parametrize("u10, hs, tp", PM_TABLE)
def test_pierson_moskowitz_fully_developed_sea(u10, hs, tp):
    s = spectra.pierson_moskowitz(OMEGA, u10)
    # Table values are rounded to 3-4 significant digits: 0.3% covers the rounding.
    assert 4 * math.sqrt(moment(s)) == pytest.approx(hs, rel=3e-3)
    tp_model = 2 * math.pi / OMEGA[np.argmax(s)]
    assert tp_model == pytest.approx(tp, rel=3e-3)
    assert 2 * math.pi / spectra.pierson_moskowitz_peak_frequency(u10) == pytest.approx(tp, rel=3e-3)
    # Invariant of the fully developed sea: Tp / sqrt(Hs) = 5.00 s m^-1/2 at every wind speed.
    assert tp_model / math.sqrt(4 * math.sqrt(moment(s))) == pytest.approx(5.00, abs=0.01)


@pytest.mark.parametrize("gamma, expected", [(1.0, 1.000), (3.3, 1.0012), (5.0, 1.000)])
def test_dnv_jonswap_hs_from_m0(gamma, expected):
    # docs/references.md check values for Hs = 2, Tp = 8: 4 sqrt(m0) / Hs; quoted to 4 decimals.
    s = spectra.jonswap_dnv(OMEGA, 2.0, 8.0, gamma)
    assert 4 * math.sqrt(moment(s)) / 2.0 == pytest.approx(expected, abs=2e-4)


def test_dnv_gamma_rule():
    # DNV-RP-C205 3.5.5.5: gamma = 5 for Tp/sqrt(Hs) <= 3.6, exp(5.75 - 1.15 Tp/sqrt(Hs)) below 5, else 1.
    assert spectra.dnv_peak_enhancement(4.0, 7.0) == 5.0            # ratio 3.5
    assert spectra.dnv_peak_enhancement(4.0, 7.2) == 5.0            # ratio 3.6
    assert spectra.dnv_peak_enhancement(4.0, 8.0) == pytest.approx(math.exp(5.75 - 1.15 * 4.0))  # ratio 4
    assert spectra.dnv_peak_enhancement(4.0, 10.0) == 1.0           # ratio 5
    assert spectra.dnv_peak_enhancement(1.0, 12.0) == 1.0
    # Continuous at the upper switch (exp(5.75 - 5.75) = 1) and nearly so at the lower one (exp(1.61) = 5.00).
    assert math.exp(5.75 - 1.15 * 3.6) == pytest.approx(5.0, rel=2e-3)


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0])
def test_dnv_zero_crossing_period(gamma):
    # Tz = 2 pi sqrt(m0/m2) against the DNV polynomial fit; for gamma = 1 (PM) it is also 0.7104 Tp analytically
    # (m2 = sqrt(pi)/(4 sqrt(1.25)) Hs^2 wp^2 * 5/16). The fit is good to ~0.5%.
    tp = 8.0
    s = spectra.jonswap_dnv(OMEGA, 2.0, tp, gamma)
    tz = 2 * math.pi * math.sqrt(moment(s) / moment(s, 2))
    assert tz / tp == pytest.approx(spectra.dnv_zero_crossing_ratio(gamma), rel=5e-3)
    if gamma == 1.0:
        # m0/m2 = 4 sqrt(1.25) / (5 sqrt(pi)) / wp^2; truncating m2 at 40 rad/s drops its w^-3 tail, 5e-4 of m2.
        assert tz / tp == pytest.approx(math.sqrt(4 * math.sqrt(1.25) / (5 * math.sqrt(math.pi))), rel=1e-3)


def test_jonswap_fetch_limited_peak_and_enhancement():
    # Hasselmann et al. 1973: peak at wp = 22 (g^2/(U10 F))^(1/3), S(wp) / S_PM-shape(wp) = gamma = 3.3.
    u10, fetch = 10.0, 100_000.0
    alpha, wp = spectra.jonswap_fetch_parameters(u10, fetch)
    assert wp == pytest.approx(22 * (9.81 ** 2 / (u10 * fetch)) ** (1 / 3), rel=1e-12)
    assert alpha == pytest.approx(0.076 * (u10 ** 2 / (fetch * 9.81)) ** 0.22, rel=1e-12)
    s = spectra.jonswap(OMEGA, u10, fetch)
    assert OMEGA[np.argmax(s)] == pytest.approx(wp, abs=2e-4)
    shape_at_peak = alpha * 9.81 ** 2 * wp ** -5 * math.exp(-1.25)
    assert float(spectra.jonswap(wp, u10, fetch)) / shape_at_peak == pytest.approx(3.3, rel=1e-12)
    # With gamma = 1 the JONSWAP shape is PM's with beta = 1.25 (peak form): m0 = alpha g^2 / (5 wp^4).
    s1 = spectra.jonswap(OMEGA, u10, fetch, gamma=1.0)
    assert moment(s1) == pytest.approx(alpha * 9.81 ** 2 / (5 * wp ** 4), rel=1e-5)


def test_tma_factor_limits():
    omega = np.array([0.05, 0.1, 0.2])
    depth = 2.0
    # Shallow limit (Kitaigorodskii et al. 1975): Phi -> omega_h^2 / 2, omega_h = omega sqrt(h/g) << 1.
    omega_h = omega * math.sqrt(depth / 9.81)
    assert np.allclose(spectra.tma_factor(omega, depth), omega_h ** 2 / 2, rtol=0.03)  # O(omega_h^2) correction
    # Deep water: Phi -> 1.
    assert np.allclose(spectra.tma_factor(np.array([3.0, 6.0]), 100.0), 1.0, atol=1e-12)
    assert np.all(spectra.tma_factor(np.array([3.0]), math.inf) == 1.0)


def test_phillips_variance_and_peak():
    # Omnidirectional Phillips S(k) = alpha/2 k^-3 exp(-1/(kL)^2): m0 = alpha L^2 / 4 (integral by substitution
    # u = 1/(kL)^2), peak at k = sqrt(2/3)/L (docs/references.md).
    u = 12.0
    length = u ** 2 / 9.81
    k = np.geomspace(1e-5, 50.0, 1_000_001)
    s = spectra.phillips(k, u)
    assert np.trapezoid(s, k) == pytest.approx(spectra.PM_ALPHA * length ** 2 / 4, rel=1e-5)
    assert k[np.argmax(s)] == pytest.approx(math.sqrt(2 / 3) / length, rel=1e-4)
    assert spectra.phillips_peak_wavenumber(u) == pytest.approx(math.sqrt(2 / 3) / length, rel=1e-12)
    # The small-wave factor exp(-k^2 l^2) removes the short waves only.
    damped = spectra.phillips(k, u, small_wave_cutoff=0.1)
    assert np.trapezoid(damped, k) < np.trapezoid(s, k)
    assert damped[np.searchsorted(k, 0.05)] == pytest.approx(s[np.searchsorted(k, 0.05)], rel=1e-4)


@pytest.mark.parametrize("call", [
    lambda: spectra.pierson_moskowitz(1.0, 0.0),
    lambda: spectra.pierson_moskowitz(1.0, float("nan")),
    lambda: spectra.jonswap(1.0, 10.0, -5.0),
    lambda: spectra.jonswap_dnv(1.0, -1.0, 8.0),
    lambda: spectra.jonswap_dnv(1.0, 2.0, float("inf")),
])
def test_invalid_inputs_are_rejected(call):
    with pytest.raises(ValueError):
        call()


def test_spectra_vanish_at_zero_frequency():
    assert float(spectra.pierson_moskowitz(0.0, 10.0)) == 0.0
    assert float(spectra.jonswap(0.0, 10.0, 1e5)) == 0.0
    assert float(spectra.jonswap_dnv(0.0, 2.0, 8.0)) == 0.0
    assert float(spectra.phillips(0.0, 10.0)) == 0.0
