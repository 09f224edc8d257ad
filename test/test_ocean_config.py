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
    ocean = build_ocean(OceanConfig(model=model, grid_size=32, patch_size=64.0, choppiness=0.8))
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
