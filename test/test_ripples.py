"""The ripple layer over the procedural ocean: superposition, region, absorbing edges, queries (no ROS)."""
import numpy as np
import pytest

from water_sim.surfaces.ocean import OceanConfig, build_ocean
from water_sim.world import POOL_SAMPLE_WINDOW, RippleConfig, World

pytestmark = pytest.mark.unit

OCEAN = OceanConfig(grid_size=64, patch_size=128.0, choppiness=0.0, seed=4)
RIPPLES = RippleConfig(extent=40.0, depth=2.0)


def disturbed_world():
    world = World(OCEAN, ripple_config=RIPPLES)
    world.step(10.0)
    world.disturb("ocean", 0.0, 0.0, 1.5, 0.3)
    return world


def test_published_ocean_is_the_ocean_plus_the_ripples_inside_their_region():
    world = disturbed_world()
    snap = world.step(11.0)
    ocean = build_ocean(OCEAN)
    pure = ocean.height_map(11.0)
    ripple = snap.height_map - pure
    r, c = world.ripples.offset
    n = world.ripples.geometry.shape[0]
    assert n == 20 and (r, c) == (22, 22)            # 40 m of 2 m cells, centred on the 64-cell patch
    inside = np.zeros(pure.shape, bool)
    inside[r:r + n, c:c + n] = True
    assert np.abs(ripple[~inside]).max() == 0.0       # nothing changes outside the region
    assert np.abs(ripple[inside]).max() > 1e-3        # the ring of the disturbance, 1 s later
    # Exactly the height field's state, cell by cell (float32 addition).
    assert np.allclose(ripple[inside].reshape(n, n), world.ripples.field.height, atol=1e-6)
    assert np.allclose(snap.grid.z - ocean.grid(11.0).z, ripple, atol=1e-6)


def test_ocean_queries_include_the_ripples_at_their_current_time_only():
    world = disturbed_world()
    snap = world.step(10.5)
    x, y = np.array([0.0, 2.0, 60.0]), np.array([0.0, -1.0, 60.0])
    with_ripples, _ = world.sample("ocean", x, y, snap.t)
    pure = build_ocean(OCEAN).sample(x, y, snap.t)
    z, _, _, w = world.ripples.field.bilinear(x[:2], y[:2])
    assert np.allclose(with_ripples.z[:2], pure.z[:2] + z, atol=1e-9)
    assert with_ripples.z[2] == pure.z[2]             # outside the region
    assert np.allclose(with_ripples.velocity[:2, 2], pure.velocity[:2, 2] + w)
    assert np.allclose(np.linalg.norm(with_ripples.normal, axis=1), 1.0)
    later, _ = world.sample("ocean", x, y, snap.t + 5 * POOL_SAMPLE_WINDOW)
    assert np.array_equal(later.z, build_ocean(OCEAN).sample(x, y, snap.t + 5 * POOL_SAMPLE_WINDOW).z)


def test_ripples_leave_through_the_open_edges():
    world = disturbed_world()
    world.step(10.2)
    early = world.ripples.field.energy()
    world.step(40.0)
    # c = 4.4 m/s crosses the 40 m region in 9 s; after 30 s the absorbing edges (and 0.2/s damping: e^-12 on the
    # energy) leave far less than 1% of it.
    assert world.ripples.field.energy() < 1e-2 * early


def test_bad_ripple_settings_are_refused():
    with pytest.raises(ValueError):
        World(OCEAN, ripple_config=RippleConfig(extent=1000.0))    # larger than the patch
    with pytest.raises(ValueError):
        World(OCEAN, ripple_config=RippleConfig(extent=2.0))       # a single cell
    world = World(OCEAN, ripple_config=RIPPLES)
    world.step(0.0)
    with pytest.raises(ValueError):
        world.disturb("ocean", 50.0, 0.0, 1.0, 0.1)                # outside the ripple region


def test_a_body_dropped_on_the_ocean_makes_ripples_and_floats():
    world = World(OCEAN, ripple_config=RIPPLES)
    world.step(10.0)
    body = world.spawn_body("ocean", "box", (2.0, 2.0, 1.0), 500.0, (0.0, 0.0, 1.5), (0.0, 0.0, 0.0), "crate",
                            now=10.0)
    field = world.ripples.field
    for k in range(1, 61):
        world.step(10.0 + k / 20.0)           # 3 s at 20 Hz
    # The splash: waves around the body (the layer is open: its volume is not conserved, waves leave it).
    assert np.abs(field.height).max() > 0.01
    [(body_id, surface, box)] = world.bodies()
    assert body_id == body and surface == "ocean" and np.isfinite(box.position).all()
    # Floating (density 500: half submerged) on a sea with Hs ~ 2 m: its centre stays within the waves' reach.
    assert abs(box.position[2]) < 3.0


def test_body_coupling_moves_ripple_water_without_creating_any():
    from water_sim.surfaces.bodies import BodySystem
    from water_sim.surfaces.ripples import RippledOcean, RippleLayer, couple_bodies
    ocean = build_ocean(OCEAN)
    ripples = RippleLayer(ocean.geometry, 40.0, 2.0)
    bodies = BodySystem(RippledOcean(ocean, ripples))
    bodies.spawn("sphere", (1.0,), 300.0, (1.0, -2.0, 0.0))
    for _ in range(20):
        bodies.step(5)
        before = ripples.field.total_volume()
        couple_bodies(ripples, bodies, ocean)
        # apply_volume_change lowers the footprint and raises the ring by the same volume (float32 sums).
        assert ripples.field.total_volume() == pytest.approx(before, abs=1e-5)
        ripples.field.step(5)
    assert np.abs(ripples.field.height).max() > 1e-3


def test_pause_freezes_the_ripples_and_reset_calms_them():
    world = disturbed_world()
    world.step(11.0)
    world.set_paused(True, 11.0)
    frozen = world.ripples.field.t
    world.step(20.0)
    world.set_paused(False, 20.0)
    world.step(20.5)
    # 9 s of pause are not simulated: the ripples go on from their own 1 s (fixed steps: within one step).
    assert world.ripples.field.t == pytest.approx(frozen + 0.5, abs=world.ripples.field.time_step)
    world.reset()
    assert np.abs(world.step(21.0).height_map - build_ocean(OCEAN).height_map(21.0)).max() == 0.0
