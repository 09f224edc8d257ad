"""The composed world: ocean and pool stepped on one clock, queries, pauses, refusals (no ROS)."""
import math

import numpy as np
import pytest

from water_sim.surfaces.ocean import OceanConfig
from water_sim.surfaces.sea_state import SeaState
from water_sim.world import POOL_SAMPLE_WINDOW, PoolConfig, World

pytestmark = pytest.mark.unit

# A fetch-limited sea with a 8 m peak wavelength: the default sea's 61 m waves need a patch of >= 122 m
# (OceanConfig refuses a patch under 2 peak wavelengths).
SHORT_SEA = SeaState(wind_speed=5.0, fetch=10_000.0)
SMALL_OCEAN = OceanConfig(grid_size=32, patch_size=64.0, sea_state=SHORT_SEA)
SMALL_POOL = PoolConfig(size_x=4.0, size_y=2.0, resolution=0.05, depth=0.5, damping=0.0, origin=(10.0, -1.0))


def test_ocean_step_is_the_model_at_the_clock_time_and_pause_freezes_it():
    world = World(SMALL_OCEAN)
    a = world.step(100.0)
    assert a.t == 100.0 and np.array_equal(a.height_map, world.ocean.height_map(100.0))
    world.set_paused(True, 100.0)
    assert world.step(105.0).t == 100.0
    world.set_paused(False, 105.0)
    assert world.step(105.0).t == 105.0


def test_pool_time_follows_the_clock_from_its_first_step_and_pauses():
    world = World(SMALL_OCEAN, SMALL_POOL)
    assert world.surfaces == ("ocean", "pool")
    first = world.step_pool(50.0)
    assert first.t == 50.0 and world.pool.t == 0.0
    later = world.step_pool(51.0)
    dt = world.pool.time_step
    # Fixed internal steps: the pool's state time is the clock time rounded down to whole steps.
    assert 51.0 - dt <= later.t <= 51.0 and world.pool.t == pytest.approx(1.0, abs=dt)
    world.set_paused(True, 51.0)
    assert world.step_pool(60.0).t == later.t            # paused: no simulated time passes
    world.set_paused(False, 60.0)
    resumed = world.step_pool(60.5)
    # 9 s of pause are not simulated: the pool goes on from 1 s of its own time.
    assert world.pool.t == pytest.approx(1.5, abs=dt) and resumed.t == pytest.approx(60.5, abs=dt)


def test_pool_disturb_sample_and_reset():
    world = World(SMALL_OCEAN, SMALL_POOL)
    world.step_pool(0.0)
    message = world.disturb("pool", 12.0, 0.0, 0.2, 0.05)
    assert "pool" in message
    state = world.step_pool(0.0)
    assert state.height_map.max() == pytest.approx(0.05, rel=0.05)   # the bump, not yet spread
    s, t = world.sample("pool", [12.0], [0.0], state.t)
    assert t == state.t
    assert s.z[0] == pytest.approx(0.05, rel=0.05)
    with pytest.raises(ValueError, match="only its current state"):
        world.sample("pool", [12.0], [0.0], state.t + 10 * POOL_SAMPLE_WINDOW)
    world.reset()
    assert np.abs(world.step_pool(1.0).height_map).max() == 0.0


@pytest.mark.parametrize("target, x, y, radius, strength, reason", [
    ("pool", 0.0, 0.0, 0.2, 0.05, "outside the pool"),  # it spans x 10..14
    ("pool", 12.0, 0.0, -1.0, 0.05, "radius"),
    ("pool", 12.0, math.nan, 0.2, 0.05, "finite"),
    ("pool", 12.0, 0.0, 0.2, 5.0, "strength"),          # more than the depth
    ("ocean", 0.0, 0.0, 1.0, 0.1, "procedural"),
    ("lake", 0.0, 0.0, 1.0, 0.1, "unknown target"),
])
def test_bad_disturbances_are_refused_and_change_nothing(target, x, y, radius, strength, reason):
    world = World(SMALL_OCEAN, SMALL_POOL)
    world.step_pool(0.0)
    before = world.pool.height.copy()
    with pytest.raises(ValueError, match=reason):
        world.disturb(target, x, y, radius, strength)
    assert np.array_equal(world.pool.height, before)


def test_without_a_pool_the_pool_is_unknown():
    world = World(SMALL_OCEAN)
    assert world.step_pool(0.0) is None
    with pytest.raises(ValueError, match="unknown surface"):
        world.sample("pool", [0.0], [0.0], 0.0)
    with pytest.raises(ValueError, match="unknown target"):
        world.disturb("pool", 0.0, 0.0, 1.0, 0.1)


def test_invalid_configurations_leave_the_running_world_untouched():
    world = World(SMALL_OCEAN, SMALL_POOL)
    pool = world.pool
    with pytest.raises(ValueError):
        world.reconfigure(pool=PoolConfig(boundary="sponge"))
    with pytest.raises(ValueError):
        world.reconfigure(pool=PoolConfig(depth=-1.0))
    assert world.pool is pool
    with pytest.raises(ValueError):
        world.reconfigure(ocean=OceanConfig(grid_size=33))
    assert world.ocean_config == SMALL_OCEAN


def test_restart_sph_starts_the_particle_scene_again_from_its_initial_state():
    from water_sim.particles.scenes import SPHConfig
    cfg = SPHConfig(solver="pbf", particle_spacing=0.025)
    world = World(OceanConfig(grid_size=16, patch_size=32.0, sea_state=SHORT_SEA), sph_config=cfg)
    first = world.step_sph(100.0)
    assert first.t == 100.0   # the scene starts at the clock time of its first step
    moved = world.step_sph(100.5)
    assert moved.t > 100.4 and not np.array_equal(moved.positions, first.positions)
    world.restart_sph()
    again = world.step_sph(200.0)
    assert again.t == 200.0
    np.testing.assert_array_equal(again.positions, first.positions)
    with pytest.raises(ValueError, match="no particle fluid"):
        World(OceanConfig(grid_size=16, patch_size=32.0, sea_state=SHORT_SEA)).restart_sph()
