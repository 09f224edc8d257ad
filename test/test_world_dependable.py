"""World as a dependable core: all-or-nothing reconfiguration, its own thread safety, "now" as the current state."""
import threading
import time

import numpy as np
import pytest

from water_sim.particles.scenes import SPHConfig
from water_sim.surfaces.ocean import OceanConfig
from water_sim.surfaces.sea_state import SeaState
from water_sim.world import POOL_SAMPLE_WINDOW, PoolConfig, RippleConfig, World

pytestmark = pytest.mark.unit

# A fetch-limited sea with a 8 m peak wavelength: the default sea's 61 m waves need a patch of >= 122 m
# (OceanConfig refuses a patch under 2 peak wavelengths).
SHORT_SEA = SeaState(wind_speed=5.0, fetch=10_000.0)
OCEAN = OceanConfig(grid_size=16, patch_size=32.0, sea_state=SHORT_SEA)
POOL = PoolConfig(size_x=2.0, size_y=1.0, resolution=0.05)


def test_a_change_whose_last_part_fails_changes_nothing():
    """The set {wind 8, sph on with a 1000 m x 1000 m tank} is refused by the particle fluid's neighbour grid (the
    last part built); the ocean, pool and their state stay exactly as they were."""
    world = World(OCEAN, POOL)
    world.step_pool(0.0)
    world.disturb("pool", 1.0, 0.5, 0.2, 0.05)
    world.step_pool(0.2)
    ocean, pool, heights = world.ocean, world.pool, world.pool.height.copy()
    windy = OceanConfig(grid_size=16, patch_size=32.0, sea_state=SHORT_SEA.with_changes(wind_speed=8.0))
    huge_tank = SPHConfig(tank_length=1000.0, tank_height=1000.0)   # a valid config, but too large to build
    with pytest.raises(ValueError, match="neighbour grid"):
        world.reconfigure(ocean=windy, pool=PoolConfig(size_x=3.0), sph=huge_tank)
    assert world.ocean_config == OCEAN and world.ocean is ocean and world.pool is pool
    assert world.config.sph is None and world.config.pool == POOL
    np.testing.assert_array_equal(world.pool.height, heights)


def test_unchanged_parts_keep_their_state_and_changed_ones_start_at_rest():
    world = World(OCEAN, POOL)
    world.step_pool(0.0)
    world.disturb("pool", 1.0, 0.5, 0.2, 0.05)
    pool = world.pool
    world.reconfigure(ocean=OceanConfig(grid_size=32, patch_size=32.0, sea_state=SHORT_SEA),
                      ripples=RippleConfig(extent=16.0))
    assert world.pool is pool and world.pool.height.max() > 0.04     # kept, with its bump
    assert world.step(1.0).height_map.shape == (32, 32) and world.ripples is not None
    world.reconfigure(pool=PoolConfig(size_x=3.0, size_y=1.0, resolution=0.05))
    assert world.pool is not pool and world.pool.height.max() == 0.0


def test_zero_stamp_answers_the_current_state_whatever_the_clock():
    """The pool's state lags the clock under load; a query without a stamp gets that state and its time."""
    world = World(OCEAN, POOL, RippleConfig(extent=16.0))
    world.step_pool(100.0)
    world.step_pool(100.5)
    world.step(100.5)
    sample, t = world.sample("pool", [1.0], [0.5], None, now=107.0)   # the clock ran 6.5 s ahead of the state
    assert t == pytest.approx(100.5, abs=world.pool.time_step) and sample.z.shape == (1,)
    with pytest.raises(ValueError, match="current state"):
        world.sample("pool", [1.0], [0.5], 107.0)                   # an explicit stamp must be near the state
    _, t_ocean = world.sample("ocean", [0.0], [0.0], None, now=107.0)
    assert t_ocean == pytest.approx(world.ripples.state_time())      # the ocean with its ripples' state
    _, t_plain = World(OCEAN).sample("ocean", [0.0], [0.0], None, now=107.0)
    assert t_plain == 107.0                                          # no ripples: the clock
    assert abs(world.sample("pool", [1.0], [0.5], t + 0.5 * POOL_SAMPLE_WINDOW)[1] - t) < 1e-9


def test_queries_against_reconfigure_reset_disturb_and_spawn_in_two_threads():
    """One thread queries and steps as the node's timer and query threads do; the other switches the pool off and
    on, changes the ocean's grid, resets, disturbs and spawns. Every refusal is a ValueError with a documented
    reason; no snapshot is torn (the grid and its height map always belong to one configuration)."""
    world = World(OCEAN, POOL)
    grids = {16, 32}
    stop = time.monotonic() + 3.0
    errors, refusals, counts = [], [], {"queries": 0, "changes": 0}

    def queries():
        t = 0.0
        while time.monotonic() < stop:
            t += 0.01
            try:
                snap = world.step(t)
                rows, cols = snap.height_map.shape
                if rows != cols or rows not in grids or snap.grid.z.shape != snap.height_map.shape:
                    errors.append(f"torn ocean snapshot {snap.grid.z.shape} / {snap.height_map.shape}")
                pool = world.step_pool(t)
                if pool is not None and pool.grid.z.shape != pool.height_map.shape:
                    errors.append("torn pool snapshot")
                for surface in ("pool", "ocean"):
                    try:
                        sample, _ = world.sample(surface, [1.0, 1.5], [0.5, 0.5], None, now=t)
                        if sample.z.shape != (2,) or not np.all(np.isfinite(sample.z)):
                            errors.append(f"bad {surface} sample {sample.z}")
                    except ValueError as error:
                        refusals.append(str(error))
                world.bodies()
                counts["queries"] += 1
            except Exception as error:   # noqa: BLE001 - the point of the test
                errors.append(repr(error))

    def changes():
        k = 0
        while time.monotonic() < stop:
            k += 1
            try:
                if k % 5 == 0:
                    world.reset()
                elif k % 2:
                    world.reconfigure(pool=None, ocean=OceanConfig(grid_size=32, patch_size=32.0, sea_state=SHORT_SEA))
                else:
                    world.reconfigure(pool=POOL, ocean=OCEAN)
                for action in (lambda: world.disturb("pool", 1.0, 0.5, 0.2, 0.01),
                               lambda: world.spawn_body("pool", "sphere", [0.1], 500.0, (1.0, 0.5, 0.0), (0, 0, 0),
                                                        "ball", 0.0),
                               lambda: world.spawn_body("ocean", "box", [1.0, 1.0, 0.5], 500.0, (0.0, 0.0, 0.0),
                                                        (0, 0, 0), "box", 0.0)):
                    try:
                        action()
                    except ValueError as error:
                        refusals.append(str(error))
                counts["changes"] += 1
            except Exception as error:   # noqa: BLE001
                errors.append(repr(error))

    threads = [threading.Thread(target=queries), threading.Thread(target=changes)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=30.0)
    assert not errors, errors[:5]
    assert counts["queries"] > 20 and counts["changes"] > 20, counts
    # the only refusals: the pool is switched off at that moment, or the last round's body is still where this
    # round spawns (bodies stay until a reset; spawning into a body is refused)
    assert all("unknown surface 'pool'" in r or "no pool" in r or "unknown target 'pool'" in r
               or "would overlap body" in r for r in refusals), \
        sorted(set(refusals))[:5]
