"""Single-point statistics of the FFT ocean over long records: rayleigh against deterministic amplitudes (issue 13,
"Sea states that hold"; docs/references.md, section FFT ocean)."""
import math

import numpy as np
import pytest

from water_sim.surfaces.fft_ocean import FFTOcean
from water_sim.surfaces.sea_state import SeaState

pytestmark = pytest.mark.validation


def point_hs(ocean, rows, cols, times):
    """4 std of the height at grid nodes (rows, cols) over the record ``times`` (the model's own frames)."""
    s1 = np.zeros(len(rows))
    s2 = np.zeros(len(rows))
    for t in times:
        h = ocean.fields(t)[0].real[rows, cols].astype(np.float64)
        s1 += h
        s2 += h * h
    return 4 * np.sqrt(s2 / len(times) - (s1 / len(times)) ** 2)


# DNV JONSWAP Hs 2 m / Tp 8 s on 400 m (4 peak wavelengths), 128^2: the lattice gives Hs -0.2% (the tail beyond
# k = 1 rad/m); 8 nodes spread over the patch.
POINT_SEA = SeaState(spectrum="jonswap_dnv", hs=2.0, tp=8.0)
POINT_ROWS, POINT_COLS = np.array([3, 17, 40, 64, 77, 90, 101, 125]), np.array([60, 5, 99, 31, 122, 70, 12, 88])


def test_single_point_hs_over_half_an_hour_rayleigh_and_deterministic():
    # Rayleigh amplitudes freeze each point's variance at a random value (the outside check: 6.5-8.6% sd in Hs,
    # -11% .. +23%, not averaging out in time); deterministic ones leave only the record's own sampling error.
    # Measured over 48 points (docs/references.md, section FFT ocean): rayleigh sd 8.3%, deterministic mean -0.7%,
    # sd 2.8%. Over these 16 point-records: the deterministic mean within 2% (its standard error 0.7% plus the
    # 0.2% tail), its rms below 4.5% (3 standard errors above 2.8%), and rayleigh's rms at least twice it.
    times = np.arange(0.0, 1800.0, 0.25)
    errors = {}
    for amplitudes in ("deterministic", "rayleigh"):
        errors[amplitudes] = np.concatenate([
            point_hs(FFTOcean(POINT_SEA, 128, 400.0, choppiness=0.0, seed=seed, amplitudes=amplitudes, threads=1),
                     POINT_ROWS, POINT_COLS, times) / 2.0 - 1.0 for seed in (0, 1)])
    rms = {a: math.sqrt(np.mean(e ** 2)) for a, e in errors.items()}
    assert abs(errors["deterministic"].mean()) < 0.02, errors
    assert rms["deterministic"] < 0.045, errors
    assert rms["rayleigh"] > 2 * rms["deterministic"], errors


def test_deterministic_single_point_hs_converges_to_the_spectrums():
    # Each deterministic wave has its own frequency, so a point's variance over a record tends to the sum of the
    # waves' as the record grows (rayleigh's does not). The record's sampling error, measured for this sea: sd
    # 2.8% over 30 min, 1.6% over 2 h (roughly T^-0.4), so ~1.2% over 4 h: 3% is 2.5 sd; these 8 points lie
    # within 1.6%. Frames every 0.75 s: no wave on the grid (w <= 3.1 rad/s) is near the sampling's Nyquist
    # frequency 4.2 rad/s.
    ocean = FFTOcean(POINT_SEA, 128, 400.0, choppiness=0.0, seed=2, amplitudes="deterministic", threads=1)
    hs = point_hs(ocean, POINT_ROWS, POINT_COLS, np.arange(0.0, 4 * 3600.0, 0.75))
    assert np.all(np.abs(hs / 2.0 - 1.0) < 0.03), hs
