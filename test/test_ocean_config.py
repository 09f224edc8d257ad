"""The ocean factory: every model answers the same query interface in the same shapes."""
import math

import numpy as np
import pytest

from water_sim.surfaces.ocean import OCEAN_MODELS, OceanConfig, build_ocean
from water_sim.surfaces.sea_state import SPECTRA, SeaState
from water_sim.surfaces.spreading import SPREADINGS

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("model", OCEAN_MODELS.names())
def test_every_model_answers_grid_sample_and_height_map(model):
    # a 64 m patch holds this 8 m sea (the default sea's 61 m waves need >= 122 m)
    ocean = build_ocean(OceanConfig(model=model, grid_size=32, patch_size=64.0, choppiness=0.8,
                                    sea_state=SeaState(wind_speed=5.0, fetch=10_000.0)))
    grid = ocean.grid(1.0)
    assert grid.shape == (32, 32) and grid.z.dtype == np.float32 and not grid.z.flags.writeable
    s = ocean.sample(np.array([0.0, 3.0]), np.array([1.0, -2.0]), 1.0)
    assert s.z.shape == (2,) and s.normal.shape == (2, 3) and s.velocity.shape == (2, 3)
    hm = ocean.height_map(1.0)
    assert hm.shape == (32, 32) and np.isfinite(hm).all()
    assert ocean.geometry.origin == (-32.0, -32.0) and ocean.geometry.resolution == 2.0


@pytest.mark.parametrize("spectrum", SPECTRA.names())
@pytest.mark.parametrize("spreading", SPREADINGS.names())
def test_every_spectrum_and_spreading_builds_a_finite_ocean(spectrum, spreading):
    sea = SeaState(spectrum=spectrum, spreading=spreading, depth=15.0)
    grid = build_ocean(OceanConfig(sea_state=sea, grid_size=32, patch_size=200.0)).grid(0.5)
    assert np.isfinite(grid.z).all() and grid.z.std() > 0


@pytest.mark.parametrize("changes", [
    dict(model="spectral"), dict(grid_size=31), dict(patch_size=0.0), dict(choppiness=11.0),
    dict(model="gerstner", choppiness=1.5), dict(centre=(math.nan, 0.0))])
def test_invalid_configs_are_rejected(changes):
    with pytest.raises(ValueError):
        OceanConfig(**changes)


@pytest.mark.parametrize("changes", [
    dict(spectrum="bretschneider"), dict(spreading="cos9"), dict(wind_speed=-1.0), dict(wind_speed=float("nan")),
    dict(depth=0.0), dict(hs=100.0), dict(tp=0.0), dict(fetch=1.0), dict(gamma=0.5)])
def test_invalid_sea_states_are_rejected(changes):
    with pytest.raises(ValueError):
        SeaState(**changes)


# --- the patch holds the spectrum's peak (docs/references.md, section FFT ocean, table "Patch size") ----------

def test_the_storm_on_the_default_patch_is_refused_with_the_size_that_would_hold_it():
    # Hs 8 m / Tp 13 s: lambda_p = g Tp^2 / (2 pi) = 264 m on a 256 m patch (the outside check's case).
    storm = SeaState(spectrum="jonswap_dnv", hs=8.0, tp=13.0)
    with pytest.raises(ValueError, match=r"ocean\.patch_size 256 m holds 0\.97 peak wavelengths of this sea state "
                                         r"\(lambda_p 264 m\).*use ocean\.patch_size >= 528 m or a shorter tp"):
        OceanConfig(sea_state=storm)
    for model in OCEAN_MODELS.names():   # every model: the check is the config's
        with pytest.raises(ValueError, match="peak wavelengths"):
            OceanConfig(model=model, sea_state=storm)
    assert OceanConfig(sea_state=storm, patch_size=528.0).patch_size == 528.0


def test_the_defaults_and_the_shipped_config_files_hold_their_peaks():
    from pathlib import Path

    from water_sim.config import groups
    from water_sim.surfaces.lattice import MIN_PEAK_WAVELENGTHS, patch_peak_hs_ratio, peak_wavelength
    assert OceanConfig().patch_size / peak_wavelength(SeaState()) > MIN_PEAK_WAVELENGTHS
    files = sorted((Path(__file__).resolve().parents[1] / "config").glob("*.yaml"))
    assert len(files) >= 5
    for path in files:
        config = groups.OCEAN.build(groups.load_parameter_file(path))   # raises if refused
        assert config.patch_size / peak_wavelength(config.sea_state) > MIN_PEAK_WAVELENGTHS, path
        assert patch_peak_hs_ratio(config.sea_state, config.patch_size) == pytest.approx(1.0, abs=0.05), path


# --- amplitudes: the same lattice waves in every model ---------------------------------------------------------------

@pytest.mark.parametrize("amplitudes", ["rayleigh", "deterministic"])
def test_the_sinusoid_sum_of_every_lattice_wave_is_the_fft_ocean(amplitudes):
    # With all lattice waves drawn (their scale factor is then 1) the sum of sinusoids is the FFT ocean without
    # choppiness, wave for wave: same amplitudes, phases and frequencies from the same seed. float32 fields:
    # 1e-5 of the height scale.
    from water_sim.surfaces.lattice import lattice_variances
    sea = SeaState(wind_speed=5.0, fetch=10_000.0)
    count = int(np.count_nonzero(lattice_variances(sea, 16, 32.0) > 0))
    base = dict(sea_state=sea, grid_size=16, patch_size=32.0, seed=4, amplitudes=amplitudes, choppiness=0.0)
    fft = build_ocean(OceanConfig(model="fft", **base))
    waves = build_ocean(OceanConfig(model="sinusoid", wave_count=count, **base))
    for t in (0.0, 3.3, 400.0):
        a, b = fft.grid(t).z, waves.grid(t).z
        assert np.abs(a - b).max() < 1e-5 * a.std() * 10


def test_amplitudes_is_a_choice():
    assert OceanConfig().amplitudes == "rayleigh"
    with pytest.raises(ValueError, match="amplitudes"):
        OceanConfig(amplitudes="uniform")
