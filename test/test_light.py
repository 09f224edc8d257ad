"""The light under water (water_sim.optics.underwater, water_sim.scene.water_light): shadows where geometry puts
them, Fresnel on a submerged face, Beer-Lambert losses, against geometry and Snell's law worked out here."""
import math

import numpy as np
import pytest

from water_sim.constants import WATER_REFRACTIVE_INDEX as N
from water_sim.optics import transmittance
from water_sim.optics.camera import BodyShape
from water_sim.optics.caustics import ReceiverGrid, caustics_from_grid
from water_sim.optics.underwater import (
    PURE_WATER_ABSORPTION,
    LightConfig,
    blockers,
    body_light,
    receiver_light,
)
from water_sim.scene import water_light
from water_sim.surfaces.base import SurfaceGrid
from water_sim.surfaces.ocean import OceanConfig
from water_sim.surfaces.sea_state import SeaState
from water_sim.world import POOL, PoolConfig, World

pytestmark = pytest.mark.unit


def _flat(n=64, res=0.25, origin=(0.0, 0.0)):
    c = np.arange(n, dtype=np.float32) * res + 0.5 * res
    x, y = np.meshgrid(c + origin[0], c + origin[1])
    zeros, ones = np.zeros_like(x), np.ones_like(x)
    return SurfaceGrid(0.0, origin, res, x, y, zeros, zeros, zeros, ones, ones)


def _refracted_angle(elevation_deg):
    """Snell: sin(theta_t) = sin(theta_i) / n with theta_i = 90 deg - elevation."""
    return math.asin(math.cos(math.radians(elevation_deg)) / N)


@pytest.mark.parametrize("elevation, azimuth", [(50.0, 30.0), (70.0, -120.0)])
def test_a_spheres_shadow_on_a_flat_floor_is_the_refracted_ray_ellipse(elevation, azimuth):
    light = LightConfig(sun_elevation=elevation, sun_azimuth=azimuth)
    grid = _flat()
    centre, radius, floor = np.array([8.0, 8.0, -1.5]), 0.8, -4.0
    sphere = BodyShape("sphere", tuple(centre), (radius,) * 3)
    receiver = ReceiverGrid((3.0, 3.0), 0.125, (80, 80))   # inside the light of the 16 m surface at this depth
    lit = receiver_light(grid, False, receiver, floor, light.sun_direction(), blockers([sphere]), 0.0)
    # geometry, worked out here: the refracted rays travel at theta_t from the vertical, horizontally away from
    # the sun; those that touch the sphere form a cylinder of radius r along the ray; the floor cuts it in an
    # ellipse centred where the ray through the centre lands, semi-axes r (across) and r / cos(theta_t) (along)
    theta_t = _refracted_angle(elevation)
    away = -np.array([math.cos(math.radians(azimuth)), math.sin(math.radians(azimuth))])
    landing = centre[:2] + away * (centre[2] - floor) * math.tan(theta_t)
    xs, ys = receiver.cell_centres()
    gx, gy = np.meshgrid(xs, ys)
    along = (gx - landing[0]) * away[0] + (gy - landing[1]) * away[1]
    across = -(gx - landing[0]) * away[1] + (gy - landing[1]) * away[0]
    ellipse = (along * math.cos(theta_t) / radius) ** 2 + (across / radius) ** 2
    shadow = lit.irradiance < 0.5
    assert shadow.sum() > 100                                  # a real shadow, many bins
    # every bin more than one bin from the ellipse's boundary is on the right side of it
    bin_ = receiver.resolution
    inner = ellipse < (1.0 - 1.5 * bin_ / radius) ** 2
    outer = ellipse > (1.0 + 1.5 * bin_ / radius) ** 2
    assert shadow[inner].all() and not shadow[outer].any()
    # and its area is the ellipse's, pi r^2 / cos(theta_t), within the boundary bins
    area = shadow.sum() * bin_ ** 2
    expected = math.pi * radius ** 2 / math.cos(theta_t)
    assert area == pytest.approx(expected, abs=2 * math.pi * radius / math.cos(theta_t) * bin_)
    # flat water elsewhere: exactly 1 (relative to flat water, the Fresnel loss divided out)
    assert np.allclose(lit.irradiance[outer], 1.0, atol=1e-5)


def test_a_box_top_under_flat_water_gets_the_fresnel_transmittance():
    light = LightConfig(sun_elevation=40.0, sun_azimuth=0.0)
    sun = light.sun_direction()
    grid = _flat()
    top = ReceiverGrid((6.0, 6.0), 0.1, (20, 20))
    e = caustics_from_grid(grid, sun, -0.7, top, fresnel=True)
    # Fresnel (Born & Wolf 1.5.2) at incidence i = 50 deg, worked out here: sin t = sin i / n
    i = math.radians(50.0)
    t = math.asin(math.sin(i) / N)
    rs = ((math.cos(i) - N * math.cos(t)) / (math.cos(i) + N * math.cos(t))) ** 2
    rp = ((N * math.cos(i) - math.cos(t)) / (N * math.cos(i) + math.cos(t))) ** 2
    expected = 1.0 - 0.5 * (rs + rp)
    assert expected == pytest.approx(transmittance(math.cos(i), 1.0, N), abs=1e-12)
    assert 0.96 < expected < 0.97                          # below normal incidence's 0.9796
    assert np.allclose(e, expected, atol=1e-5)
    # the body's own slices are relative to flat water: 1 on every slice, nothing shades it
    box = BodyShape("box", (7.0, 7.0, -1.0), (0.5, 0.5, 0.3))
    slices = body_light(grid, False, box, 0, sun, blockers([box]), 0.0)
    assert [s.z for s in slices] == pytest.approx([-1.3, -1.0, -0.7])
    assert all(np.allclose(s.irradiance, 1.0, atol=1e-5) for s in slices)


def test_a_body_is_shaded_by_the_body_above_it_and_not_by_itself():
    light = LightConfig(sun_elevation=90.0)
    sun = light.sun_direction()
    grid = _flat()
    upper = BodyShape("box", (8.0, 8.0, -0.5), (1.0, 1.0, 0.2))
    lower = BodyShape("sphere", (8.0, 8.0, -2.0), (0.4, 0.4, 0.4))
    geo = blockers([upper, lower])
    assert all(np.all(s.irradiance < 1e-6) for s in body_light(grid, False, lower, 1, sun, geo, 0.0))
    assert all(np.allclose(s.irradiance, 1.0, atol=1e-5) for s in body_light(grid, False, upper, 0, sun, geo, 0.0))


@pytest.mark.parametrize("elevation", [90.0, 35.0])
def test_the_floor_loses_light_by_beer_lambert_along_the_refracted_path(elevation):
    # a 16 m patch holds a 5 m fetch-limited sea (the default sea's 61 m waves need >= 122 m)
    short_sea = SeaState(wind_speed=5.0, fetch=5_000.0)
    world = World(OceanConfig(grid_size=16, patch_size=16.0, sea_state=short_sea),
                  PoolConfig(size_x=4.0, size_y=3.0, resolution=0.1, depth=2.5))
    light = LightConfig(sun_elevation=elevation, absorption_scale=3.0)
    water = water_light(world, POOL, world.step_pool(0.0).grid, light, 64)
    transmission = water.caustics(light).transmission
    path = 2.5 / math.cos(_refracted_angle(elevation))
    assert transmission == pytest.approx(np.exp(-3.0 * PURE_WATER_ABSORPTION * path), rel=1e-9)
    # red goes first (Pope & Fry: 0.34 /m at 650 nm against 0.0092 /m at 450 nm)
    assert transmission[0] < transmission[1] < transmission[2]
    # while the map itself stays loss-free: flat water reads 1 where the walls let the light in (bins cut by the
    # wall's shadow edge aside)
    e = water.floor.irradiance
    lit = e[(e > 1e-3) & (e < 1 - 1e-3)].size, np.count_nonzero(np.abs(e - 1.0) < 1e-5)
    assert lit[1] > 0.3 * e.size and lit[0] < 0.1 * e.size


def test_light_settings_refuse_bad_values():
    for bad in (dict(sun_elevation=100.0), dict(sun_elevation=math.nan), dict(absorption_scale=-1.0),
                dict(ocean_floor_depth=0.0)):
        with pytest.raises(ValueError):
            LightConfig(**bad)


def _rot(axis, deg):
    """The rotation by ``deg`` about the world axis 0 (x), 1 (y) or 2 (z), worked out here."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    i, j = [k for k in range(3) if k != axis]
    m = np.eye(3)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m if axis != 1 else m.T   # about y: z -> x is the positive sense


_C40, _S40 = math.cos(math.radians(40.0)), math.sin(math.radians(40.0))


@pytest.mark.parametrize("kind, half, rot, heading, along, across, disk", [
    # a 2 x 1 box turned 30 deg about z: the turned 2 x 1 rectangle
    ("box", (1.0, 0.5, 0.2), _rot(2, 30.0), 30.0, 1.0, 0.5, False),
    # tilted 40 deg about y: seen from above its (x', z') rectangle spans lx cos 40 + lz sin 40 along x, ly across
    ("box", (1.0, 0.5, 0.2), _rot(1, 40.0), 0.0, _C40 + 0.2 * _S40, 0.5, False),
    # a cylinder (r 0.4, L 1.6) lying along the direction 60 deg from x: an L x 2r rectangle
    ("cylinder", (0.8, 0.4, 0.4), _rot(2, 60.0), 60.0, 0.8, 0.4, False),
    # the same cylinder standing (its x turned onto z): a disk of radius r
    ("cylinder", (0.8, 0.4, 0.4), _rot(1, -90.0), 0.0, 0.4, 0.4, True),
])
def test_the_shadow_of_a_rotated_body_under_a_vertical_sun_is_its_footprint(kind, half, rot, heading, along, across,
                                                                            disk):
    """A vertical sun casts the body's vertical projection (half sizes ``along`` the heading and ``across`` it, or
    a disk, worked out here): bins clear of its edge by 1.5 bins are on the right side of it, and the shadowed
    area (bins x bin^2) is the footprint's within a quarter of perimeter x bin. Counting bin centres inside a
    convex shape errs by at most the bins its boundary cuts, ~perimeter x bin (0.12-0.3 m^2 here), but each cut
    bin errs by a fraction in (-1, 1) of mean zero along a boundary that crosses the grid at an angle, so the sum
    stays far below that (0.0-0.017 m^2 seen); a quarter of it still refuses an ignored tilt (2.0 instead of
    1.79 m^2) and the edge test refuses a wrong heading bin by bin."""
    light = LightConfig(sun_elevation=90.0)
    centre, floor = np.array([8.0, 8.0, -1.5]), -4.0
    body = BodyShape(kind, tuple(centre), half, rotation=rot)
    receiver = ReceiverGrid((5.0, 5.0), 0.05, (120, 120))
    lit = receiver_light(_flat(), False, receiver, floor, light.sun_direction(), blockers([body]), 0.0)
    xs, ys = receiver.cell_centres()
    gx, gy = np.meshgrid(xs - centre[0], ys - centre[1])
    c, s = math.cos(math.radians(heading)), math.sin(math.radians(heading))
    u, v = gx * c + gy * s, -gx * s + gy * c

    def footprint(margin):   # inside the footprint shrunk (margin > 0) or grown (< 0) by margin
        if disk:
            return np.hypot(u, v) <= along - margin
        return (np.abs(u) <= along - margin) & (np.abs(v) <= across - margin)

    shadow = lit.irradiance < 0.5
    bin_ = receiver.resolution
    inner, outer = footprint(1.5 * bin_), ~footprint(-1.5 * bin_)
    assert inner.sum() > 100 and outer.sum() > 5000
    assert shadow[inner].all() and not shadow[outer].any()
    if disk:
        area, perimeter = math.pi * along ** 2, 2.0 * math.pi * along
    else:
        area, perimeter = 4.0 * along * across, 4.0 * (along + across)
    assert shadow.sum() * bin_ ** 2 == pytest.approx(area, abs=0.25 * perimeter * bin_)


def test_a_rotated_bodys_light_slices_cover_its_world_bounding_box():
    # a 2 x 1 x 0.6 box turned 45 deg about z spans (1 + 0.5) / sqrt(2) each way in x and y (worked out here):
    # its slices' rectangle covers that, from its bottom to its top (deep enough: all three below the water)
    sun = LightConfig(sun_elevation=90.0).sun_direction()
    box = BodyShape("box", (8.0, 8.0, -2.0), (1.0, 0.5, 0.3), rotation=_rot(2, 45.0))
    slices = body_light(_flat(), False, box, 0, sun, blockers([box]), 0.0)
    w = 1.5 / math.sqrt(2.0)
    assert [s.z for s in slices] == pytest.approx([-2.3, -2.0, -1.7])
    for s in slices:
        rows, cols = s.irradiance.shape
        assert s.origin == pytest.approx((8.0 - w, 8.0 - w))
        assert cols * s.resolution >= 2.0 * w - 1e-12 and rows * s.resolution >= 2.0 * w - 1e-12
        assert np.allclose(s.irradiance, 1.0, atol=1e-5)   # nothing above it shades it (not even itself)


def test_light_slices_inside_a_rotated_body_are_dark():
    # a thin plank (2 x 0.4 x 2) turned 45 deg about z, a small ball inside it 0.7 m along the plank's length
    # (outside where the plank would be unturned: 0.49 m off its axis, beyond its 0.2 m half width): the ball's
    # slices start inside the plank, whose faces the rays from there do not enter, so only the inside test in the
    # plank's own frame darkens them
    sun = LightConfig(sun_elevation=90.0).sun_direction()
    centre = np.array([8.0, 8.0, -2.0])
    plank = BodyShape("box", tuple(centre), (1.0, 0.2, 1.0), rotation=_rot(2, 45.0))
    ball = BodyShape("sphere", tuple(centre + 0.7 * np.array([math.sqrt(0.5), math.sqrt(0.5), 0.0])), (0.1,) * 3)
    slices = body_light(_flat(), False, ball, 1, sun, blockers([plank, ball]), 0.0)
    assert len(slices) == 3 and all(np.all(s.irradiance == 0.0) for s in slices)
    alone = body_light(_flat(), False, ball, 0, sun, blockers([ball]), 0.0)
    assert all(np.allclose(s.irradiance, 1.0, atol=1e-5) for s in alone)
