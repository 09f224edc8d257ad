"""Reliability of the core (no ROS): every defect the black-box probes found, reproduced on the library, refused
or survived; time quantisation property-tested over random clock values."""
import math
import time
import tracemalloc

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from water_sim import budget
from water_sim.config import groups
from water_sim.particles.fluid import MAX_DISTURB_SPEED, ParticleFluid
from water_sim.particles.scenes import SPHConfig
from water_sim.scene_clock import TIME_RESOLUTION, steps_at
from water_sim.surfaces.base import MAX_COORDINATE
from water_sim.surfaces.bodies import MAX_FOOTPRINT_COLUMNS, BodySystem
from water_sim.surfaces.heightfield import HeightField
from water_sim.surfaces.ocean import OceanConfig, build_ocean
from water_sim.surfaces.sea_state import SeaState
from water_sim.world import MAX_BODIES, MAX_CLOCK_JUMP, MAX_SPH_LAG, PoolConfig, RippleConfig, World

pytestmark = pytest.mark.reliability

# Fetch-limited seas with 8 m and 5 m peak wavelengths: the default sea's 61 m waves need a patch of >= 122 m
# (OceanConfig refuses a patch under 2 peak wavelengths).
SHORT_SEA = SeaState(wind_speed=5.0, fetch=10_000.0)
SHORTER_SEA = SeaState(wind_speed=5.0, fetch=5_000.0)
OCEAN = OceanConfig(grid_size=32, patch_size=64.0, sea_state=SHORT_SEA)
POOL = PoolConfig()   # the defaults a user gets: 10 m x 6 m, 5 cm cells, 1 m deep


# --- time never goes back -------------------------------------------------------------------------------------------

@settings(max_examples=400, deadline=None)
@given(dt=st.floats(1e-4, 0.1), n=st.integers(0, 10 ** 7), offset=st.floats(-1e-6, 1e-6))
def test_steps_at_never_rounds_past_the_requested_time(dt, n, offset):
    t = n * dt + offset
    if t < 0:
        return
    k = steps_at(t, dt)
    assert k * dt <= t + TIME_RESOLUTION * (1 + 1e-6) + 1e-15 * t   # never past t (the rule's nanosecond slack)
    assert (k + 1) * dt > t + TIME_RESOLUTION - 1e-12 * max(t, 1.0)  # and the last such step


def test_the_pool_follows_a_clock_just_below_its_step_times():
    """The probe's deterministic failure: clock = pool start + (n dt - 20 ns) at pool time ~292 s ("cannot go back
    in time" from floor(t / dt * (1 + 1e-9)) rounding up to step n)."""
    field = HeightField(1.0, 1.0, 0.25, 1.0)
    dt = field.time_step
    n = math.ceil(292.0 / dt)
    for t in (n * dt - 20e-9, n * dt - 10e-9, n * dt, (n + 1) * dt - 20e-9):
        field.advance_to(t)
        assert field.steps_taken * dt <= t + TIME_RESOLUTION


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(start=st.floats(0.0, 700.0), increments=st.lists(
    st.one_of(st.floats(0.0, 0.1), st.sampled_from([0.0, 1e-9, 2e-8, 1e-6])), min_size=5, max_size=40),
    below=st.sampled_from([0.0, 1e-9, 2e-8, 5e-7]))
def test_pool_ripples_and_bodies_advance_over_any_increasing_clock(start, increments, below):
    """Random clock sequences, many of them landing a few nanoseconds below a step time: the pool (with a body,
    two-way coupled) and bodies on a procedural surface advance without ever refusing, and their state never
    lies after the requested time."""
    field = HeightField(1.0, 1.0, 0.25, 1.0)
    pool_bodies = BodySystem(field)
    pool_bodies.spawn("box", (0.3, 0.3, 0.2), 500.0, (0.5, 0.5, 0.0))
    ocean_bodies = BodySystem(build_ocean(OceanConfig(grid_size=16, patch_size=32.0, sea_state=SHORT_SEA)),
                              time_step=0.05)
    ocean_bodies.spawn("sphere", (0.5,), 500.0, (0.0, 0.0, 0.0))
    dt = field.time_step
    t = start
    for inc in increments:
        t += inc
        target = steps_at(t, dt) * dt - below if below else t   # just below a step time
        target = max(target, field.t)
        pool_bodies.advance_to(target)
        assert field.steps_taken * dt <= target + TIME_RESOLUTION
        body_t = min(target, 30.0)   # bodies on the ocean: a shorter run (each step samples the ocean)
        if body_t >= ocean_bodies.t:
            ocean_bodies.advance_to(body_t)
            assert ocean_bodies.t == pytest.approx(body_t, abs=TIME_RESOLUTION)


# --- requests that killed the node ----------------------------------------------------------------------------------

def test_a_sample_at_1e308_is_refused_and_one_at_the_coordinate_limit_is_answered():
    """The FFT ocean's sample crashed (SIGSEGV) at |x| >= ~1e19; beyond MAX_COORDINATE (1e9 m) is refused."""
    world = World(OCEAN)
    for x in (1e308, -1e19, 2 * MAX_COORDINATE):
        with pytest.raises(ValueError, match="within"):
            world.sample("ocean", [x], [0.0], 1.0)
    sample, _ = world.sample("ocean", [MAX_COORDINATE, 3.0], [-MAX_COORDINATE, 2.0], 1.0)
    assert np.isfinite(sample.z).all() and np.isfinite(sample.normal).all()
    # Periodic patch: x and x + k L are the same point (to the float64 resolution of 1e9 m, ~1.2e-7 m).
    k = math.floor((MAX_COORDINATE - 3.0) / 64.0)
    far, _ = world.sample("ocean", [3.0 + k * 64.0], [2.0], 1.0)
    assert far.z[0] == pytest.approx(sample.z[1], abs=1e-4)   # float32 model internals, heights ~0.5 m


def test_time_beyond_the_ros_range_is_refused():
    world = World(OCEAN)
    with pytest.raises(ValueError, match="time"):
        world.sample("ocean", [0.0], [0.0], 1e308)
    with pytest.raises(ValueError, match="time"):
        world.step(1e300)


@pytest.mark.parametrize("shape, size", [("sphere", (1e-300, 0, 0)), ("box", (1e-120, 1e-120, 1e-120)),
                                          ("box", (1.0, 1.0, 1e-120)), ("sphere", (0.004, 0, 0))])
def test_bodies_too_small_to_have_a_mass_are_refused(shape, size):
    """Radius 1e-300 or edges 1e-120 were accepted, then mass 0 divided by zero in the next tick."""
    world = World(OCEAN, POOL)
    for surface in ("pool", "ocean"):
        with pytest.raises(ValueError, match=">= 0.01 m"):
            world.spawn_body(surface, shape, size, 500.0, (5.0, 3.0, 0.0), (0.0, 0.0, 0.0), "", 0.0)
    assert world.bodies() == []


def test_a_body_narrower_than_a_pool_cell_is_refused_on_the_pool_and_floats_on_the_ocean():
    world = World(OCEAN, POOL)
    with pytest.raises(ValueError, match="narrower than one cell"):
        world.spawn_body("pool", "box", (0.03, 0.03, 0.03), 500.0, (5.0, 3.0, 0.0), (0, 0, 0), "", 0.0)
    world.spawn_body("ocean", "box", (0.03, 0.03, 0.03), 500.0, (5.0, 3.0, 0.0), (0, 0, 0), "", 0.0)
    for t in np.arange(0.05, 1.0, 0.05):
        world.step(t)
    (_, _, body), = world.bodies()
    assert np.isfinite(body.position).all() and abs(body.position[2]) < 2.0


@pytest.mark.parametrize("velocity, position", [((1e308, 0, 0), (5.0, 3.0, 0.0)), ((101.0, 0, 0), (5.0, 3.0, 0.0)),
                                                 ((0, 0, 0), (1e308, 0.0, 0.0)), ((0, 0, 0), (0.0, 0.0, 1e5))])
def test_bodies_with_unbounded_speed_or_position_are_refused(velocity, position):
    """Velocity 1e308 m/s on the ocean was accepted, then the position overflowed (OverflowError, exit 1)."""
    world = World(OCEAN)
    with pytest.raises(ValueError, match="speed|position"):
        world.spawn_body("ocean", "sphere", (0.5, 0, 0), 500.0, position, velocity, "", 0.0)


def test_a_body_with_an_extreme_aspect_ratio_is_refused_before_its_footprint_is_made():
    world = World(OceanConfig(grid_size=32, patch_size=1024.0))
    with pytest.raises(ValueError, match="footprint columns"):
        world.spawn_body("ocean", "box", (1000.0, 0.01, 0.01), 500.0, (0, 0, 0), (0, 0, 0), "", 0.0)
    assert MAX_FOOTPRINT_COLUMNS <= 128 * 128


def test_the_columns_under_all_bodies_are_bounded():
    """MAX_BODIES bodies of a large footprint would make each body step sample millions of points; the total is
    bounded (an 8 m x 0.8 m box needs ~10^4 columns: a handful fit)."""
    from water_sim.surfaces.bodies import MAX_TOTAL_FOOTPRINT_COLUMNS
    world = World(OceanConfig(grid_size=32, patch_size=1024.0))
    spawned = 0
    with pytest.raises(ValueError, match="footprint columns"):
        for k in range(MAX_BODIES):
            world.spawn_body("ocean", "box", (8.0, 0.8, 0.5), 500.0, (0.0, 20.0 * k - 400.0, 0.0), (0, 0, 0), "",
                             0.0)
            spawned += 1
    columns = sum(world._ocean_bodies.footprint_columns(b) for b in world._ocean_bodies.bodies.values())
    assert 1 <= spawned < MAX_BODIES and columns <= MAX_TOTAL_FOOTPRINT_COLUMNS


def test_the_world_holds_at_most_max_bodies():
    world = World(OCEAN, POOL)
    for k in range(MAX_BODIES):     # 16 x 16 spheres on the 10 x 6 m pool
        world.spawn_body("pool", "sphere", (0.1, 0, 0), 500.0, (0.3 + 0.6 * (k % 16), 0.3 + 0.35 * (k // 16), 0.0),
                         (0, 0, 0), "", 0.0)
    with pytest.raises(ValueError, match="already"):
        world.spawn_body("ocean", "sphere", (0.1, 0, 0), 500.0, (0, 0, 0), (0, 0, 0), "", 0.0)


def test_pool_points_outside_it_are_refused_not_answered_with_nan():
    world = World(OCEAN, POOL)
    with pytest.raises(ValueError, match="1 of 2 points lie outside the pool"):
        world.sample("pool", [5.0, 1e6], [3.0, 3.0], None)
    sample, _ = world.sample("pool", [0.0, 10.0], [0.0, 6.0], None)   # the closed rectangle is inside
    assert np.isfinite(sample.z).all()


def test_repeated_maximal_pool_disturbances_stay_within_what_the_basin_holds():
    """100 maximal disturbs drove a 1 m deep pool to -7.2 .. +12.4 m; now each one that would take the surface
    beyond half the depth is refused, and the moving water never leaves a column dry (|height| < depth)."""
    world = World(OCEAN, POOL)
    rng = np.random.default_rng(1)
    refused = 0
    t = 0.0
    for k in range(100):
        try:
            x, y = (5.0, 3.0) if k < 50 else (rng.uniform(0.5, 9.5), rng.uniform(0.5, 5.5))
            world.disturb("pool", x, y, 0.5, 0.5 if k < 50 else rng.choice([-0.5, 0.5]))
        except ValueError as error:
            assert "within +-0.5 m" in str(error)
            refused += 1
        t += 0.1
        snapshot = world.step_pool(t)
        assert snapshot.height_map.min() >= -1.0 - 1e-6 and snapshot.height_map.max() <= 1.0 + 1e-6
    assert refused > 0


def test_ripple_disturbances_are_bounded_likewise():
    world = World(OCEAN, ripple_config=RippleConfig(extent=32.0, depth=2.0))
    world.step(0.0)
    world.disturb("ocean", 0.0, 0.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="within"):
        world.disturb("ocean", 0.0, 0.0, 2.0, 1.0)


def test_particle_pushes_cannot_add_up_to_a_blow_up_and_a_stopped_fluid_refuses_them():
    fluid = ParticleFluid(SPHConfig())
    x = fluid.config.origin[0] + 0.1
    pushes = 0
    with pytest.raises(ValueError, match="would move particles at"):
        for _ in range(100):
            fluid.disturb(x, 0.0, 0.2, MAX_DISTURB_SPEED)
            pushes += 1
    assert pushes >= 1 and float(np.linalg.norm(fluid.velocities, axis=1).max()) <= MAX_DISTURB_SPEED + 1e-4
    fluid.failed = "blow-up (forced by the test)"
    with pytest.raises(ValueError, match="stopped"):
        fluid.disturb(x, 0.0, 0.2, 1.0)


# --- budgets --------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("change, part", [
    ({"ocean.grid_size": 2048}, "frame time"),                                      # ran at 0.1 Hz in 2.8 GB
    ({"ocean.model": "sinusoid", "ocean.wave_count": 1024, "ocean.grid_size": 2048}, "frame time"),
    ({"pool.enabled": True, "pool.size_x": 204.8, "pool.size_y": 204.8}, "frame time"),   # 4096^2, 470 MB messages
    ({"pool.enabled": True, "pool.size_x": 1000.0, "pool.size_y": 1000.0, "pool.resolution": 0.001}, "memory"),
    ({"sph.enabled": True, "sph.dimensions": 3, "sph.tank_length": 1000.0, "sph.tank_width": 400.0,
      "sph.tank_height": 1.0, "sph.particle_spacing": 0.01, "sph.column_width": 0.02, "sph.column_height": 0.02},
     "memory"),                                                                     # ~1e10 boundary particles
])
def test_the_probes_heavy_configurations_are_refused_with_the_estimate(change, part):
    values = dict(groups.defaults(), **change)
    with pytest.raises(ValueError, match=f"estimated .* MiB .* {part} over limits"):
        groups.world_config_from(values)


def test_the_default_and_the_shipped_configurations_fit_the_budget():
    from pathlib import Path
    for path in sorted(Path(__file__).resolve().parents[1].glob("config/*.yaml")):
        groups.world_config_from(groups.load_parameter_file(path))


def test_memory_estimates_bound_what_is_allocated():
    """The budget's estimate is an upper bound of what building the parts allocates (tracemalloc counts numpy's
    buffers), so a configuration within limits.memory_mb does not exceed it through the parts. One-time loading
    (numba kernels from their cache, FFT wisdom) is the process's: done first, on a tiny world of each kind."""
    tiny = World(OceanConfig(grid_size=16, patch_size=16.0, sea_state=SHORTER_SEA), PoolConfig(size_x=1.0, size_y=1.0),
                 sph_config=SPHConfig(dimensions=3, particle_spacing=0.05, tank_length=0.5, tank_width=0.25,
                                      tank_height=0.3, column_width=0.15, column_height=0.15))
    tiny.step(1.0), tiny.step_pool(1.0), tiny.step_sph(1.0, max_wall_s=0.1)
    for config in (groups.world_config_from(dict(groups.defaults(), **{"ocean.grid_size": 512})),
                   groups.world_config_from(dict(groups.defaults(), **{"pool.enabled": True,
                                                                         "pool.resolution": 0.02})),
                   groups.world_config_from(dict(groups.defaults(), **{"sph.enabled": True, "sph.dimensions": 3,
                                                                         "sph.particle_spacing": 0.02}))):
        tracemalloc.start()
        world = World(config.ocean, config.pool, config.ripples, config.sph)
        world.step(1.0)
        world.step_pool(1.0)
        world.step_sph(1.0, max_wall_s=0.1)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert peak <= budget.estimate(config, 30.0).memory_total, config


# --- clock faults ---------------------------------------------------------------------------------------------------

def test_a_clock_jump_back_resets_the_simulated_parts_and_now_stays_answerable():
    world = World(OCEAN, POOL)
    for t in (100.0, 100.1, 100.2):
        world.follow_clock(t)
        world.step_pool(t)
    world.disturb("pool", 5.0, 3.0, 0.3, 0.2)
    world.step_pool(100.3)
    assert world.follow_clock(5.0).startswith("the clock went back")
    assert world.clock_events["jumps_back"] == 1
    snapshot = world.step_pool(5.0)
    assert snapshot.t == 5.0 and np.abs(snapshot.height_map).max() == 0.0   # at rest, on the new clock
    sample, t = world.sample("pool", [5.0], [3.0], None)
    assert t == 5.0 and sample.z[0] == 0.0


def test_a_clock_jump_forward_is_not_simulated_and_the_state_carries_on():
    """A jump of ~1e6 s killed the node ("needs 3480103 steps > 100000"); now it is skipped in well under a
    second and the pool, its bodies and the ripples go on from their state."""
    world = World(OCEAN, POOL, RippleConfig(extent=32.0))
    world.spawn_body("pool", "box", (0.4, 0.4, 0.2), 500.0, (5.0, 3.0, 0.0), (0, 0, 0), "", 0.0)
    world.spawn_body("ocean", "sphere", (0.5, 0, 0), 500.0, (0, 0, 0), (0, 0, 0), "", 10.0)
    for t in (10.0, 10.1, 10.2):
        world.follow_clock(t)
        world.step(t)
        world.step_pool(t)
    before = world.pool.steps_taken
    start = time.perf_counter()
    later = 10.2 + 1e6
    assert "jumped forward" in world.follow_clock(later)
    world.step(later)
    snapshot = world.step_pool(later)
    assert time.perf_counter() - start < 2.0   # no hours of steps (a jump of 1e6 s is 1e8 pool steps)
    assert world.pool.steps_taken - before <= 1
    assert snapshot.t == pytest.approx(later, abs=world.pool.time_step + 1e-6)
    assert len(world.bodies()) == 2 and world.clock_events["jumps_forward"] == 1
    assert world.follow_clock(later + 0.5 * MAX_CLOCK_JUMP) is None   # an ordinary step is simulated
    assert world.follow_clock(later + 0.5 * MAX_CLOCK_JUMP + 20.0, period=10.0) is None   # a 0.1 Hz tick too


def test_a_jump_forward_while_paused_is_skipped_once():
    world = World(OCEAN, POOL)
    for t in (10.0, 10.1):
        world.follow_clock(t)
        world.step_pool(t)
    world.set_paused(True, 10.1)
    world.follow_clock(5000.0)
    world.set_paused(False, 5000.0)
    world.follow_clock(5000.5)
    snapshot = world.step_pool(5000.5)
    assert snapshot.t == pytest.approx(5000.5, abs=world.pool.time_step + 1e-6)   # it goes on at the clock


def test_a_stopped_clock_holds_the_state():
    world = World(OCEAN, POOL)
    world.follow_clock(1.0)
    world.step_pool(1.0)
    world.disturb("pool", 5.0, 3.0, 0.3, 0.2)
    first = world.step_pool(1.0).height_map.copy()
    for _ in range(5):
        assert world.follow_clock(1.0) is None
        np.testing.assert_array_equal(world.step_pool(1.0).height_map, first)


def test_a_particle_fluid_that_cannot_keep_up_drops_its_lag():
    """The SPH lag grew without bound (160-333 s after 11 min); beyond MAX_SPH_LAG it is dropped and counted."""
    world = World(OCEAN, sph_config=SPHConfig())
    world.step_sph(0.0)
    state = world.step_sph(5.0, max_wall_s=1e-3)   # 5 s asked for, a millisecond of work allowed
    assert state.behind_s == 0.0 and world.clock_events["sph_dropped_s"] > MAX_SPH_LAG
    state = world.step_sph(5.02, max_wall_s=5.0)
    assert state.behind_s <= MAX_SPH_LAG


@pytest.mark.parametrize("model", ["fft", "gerstner", "sinusoid"])
def test_depths_near_zero_are_refused_and_the_shallowest_allowed_is_finite(model):
    """ocean.depth 1e-300 .. 1e-3 m was accepted and made the FFT and Gerstner oceans NaN; the range now starts at
    1 cm (0 = deep water), where every spectrum's ocean is finite."""
    for depth in (1e-300, 1e-10, 1e-3):
        with pytest.raises(ValueError, match="depth"):
            SeaState(depth=depth)
    for spectrum in ("phillips", "pierson_moskowitz", "jonswap", "jonswap_dnv"):
        # Phillips' peak (a wavenumber spectrum: 78 m at any depth) needs a patch of >= 157 m; the frequency
        # spectra's peaks at 1 cm depth are 2 m long.
        ocean = build_ocean(OceanConfig(model=model, grid_size=32, patch_size=256.0 if spectrum == "phillips" else 64.0,
                                        sea_state=SeaState(depth=0.01, spectrum=spectrum)))
        grid = ocean.grid(3.0)
        sample = ocean.sample(np.array([1.0, -5.0]), np.array([2.0, 7.0]), 3.0)
        assert np.isfinite(grid.z).all() and np.isfinite(grid.normal_z).all() and np.isfinite(sample.z).all()
