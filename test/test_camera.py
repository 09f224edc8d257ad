"""The underwater pinhole camera (water_sim.optics.camera) against analytic values: Snell's window, reprojection,
Beer-Lambert attenuation, occlusion and face lighting, and input validation.

Expected values come from closed forms (Snell, the critical angle, exp(-a d)) and from the public, separately
tested Fresnel and Snell functions of water_sim.optics; never from the renderer's own output."""
import math

import numpy as np
import pytest

from water_sim.constants import WATER_REFRACTIVE_INDEX as N
from water_sim.optics import camera as cm
from water_sim.optics import refract, transmittance
from water_sim.optics.camera import BodyShape, HorizontalLight, PinholeCamera, UnderwaterView, render
from water_sim.surfaces.base import SurfaceGrid

pytestmark = pytest.mark.unit

CRITICAL = math.asin(1.0 / N)   # 48.61 deg
FLOAT32_REL = 2e-5
"""Relative tolerance of linear radiance: the kernel computes in float64 and stores float32 (relative rounding
6e-8), so 2e-5 leaves ample room while any modelling error (a missing factor, a wrong path length) is >= 1e-3."""


def surface(n=64, res=1.0, slope_x=0.0, level=0.0):
    """A plane z = level + slope_x x over a square grid centred on the origin (flat for slope 0)."""
    origin = (-0.5 * n * res, -0.5 * n * res)
    c = origin[0] + (np.arange(n) + 0.5) * res
    x, y = np.meshgrid(c, c)
    norm = math.sqrt(1.0 + slope_x ** 2)
    full = lambda v: np.full((n, n), v, np.float32)   # noqa: E731
    return SurfaceGrid(0.0, origin, res, x.astype(np.float32), y.astype(np.float32),
                       (level + slope_x * x).astype(np.float32), full(-slope_x / norm), full(0.0), full(1.0 / norm),
                       full(1.0))


def uniform_floor(z, value=1.0):
    return HorizontalLight((0.0, 0.0), 1.0, z, np.full((8, 8), value, np.float32), periodic=True)


def view(surf=None, floor=None, bodies=(), sun=(0.0, 0.0, -1.0), absorption=(0.0, 0.0, 0.0), **kw):
    return UnderwaterView(surf if surf is not None else surface(), 0.0,
                          floor if floor is not None else uniform_floor(-10.0), tuple(bodies), sun, absorption, **kw)


def pixel_rays(cam):
    """(x, y) = ((u - cx) / fx, (v - cy) / fy) of every pixel, (H, W) each: the optical-frame ray is (x, y, 1)."""
    fx, fy, cx, cy = cam.intrinsics()
    u, v = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
    return (u - cx) / fx, (v - cy) / fy


def veiling(a):
    return cm.BACKSCATTER_SCALE * np.exp(-np.asarray(a, float) * cm.BACKSCATTER_DEPTH)


# --- Snell's window -------------------------------------------------------------------------------------------

def test_snell_window_radius_is_the_critical_angle():
    cam = PinholeCamera((0.0, 0.0, -3.0), yaw=0.0, pitch=90.0, fov=120.0, width=301, height=301)
    a = (0.1, 0.05, 0.02)
    v = view(absorption=a)
    x, y = pixel_rays(cam)
    fx = cam.intrinsics()[0]
    theta = np.arctan(np.hypot(x, y))                  # angle of each pixel's ray from the vertical
    r_c = fx * math.tan(CRITICAL)                       # 98.6 px
    pixel_angle = fx / (fx * fx + r_c * r_c)            # d theta / d r at the rim: 0.29 deg

    # linear radiance: beyond the critical angle exactly the veiling light (TIR), inside brighter (T > 0). T falls
    # to 0 like sqrt(theta_c - theta), so the set is exact but for pixels within ~1e-4 rad of the rim
    lin = render(cam, v, linear=True)
    bright = (lin - veiling(a).astype(np.float32) > 1e-6).any(axis=-1)
    tir = theta > CRITICAL + 1e-4
    inside = theta < CRITICAL - 1e-4
    assert not bright[tir].any()
    assert np.array_equal(lin[tir], np.broadcast_to(veiling(a).astype(np.float32), lin[tir].shape))
    assert bright[inside].all()

    # the rgb8 image: the disk's area-equivalent radius in pixels, as an angle, is the critical angle within one
    # pixel's angle (the digital disk's area is within ~r^(2/3) pixels of pi r^2: < 0.05 px of radius)
    img = render(cam, v).astype(int)
    background = img[0, 0]                              # a corner: far beyond the critical angle
    disk = (img - background >= 2).any(axis=-1)
    radius = math.sqrt(disk.sum() / math.pi)
    assert abs(math.atan(radius / fx) - CRITICAL) < pixel_angle
    assert math.degrees(math.atan(radius / fx)) == pytest.approx(48.61, abs=0.3)


def test_snell_window_follows_the_surface_normal():
    # a tilted plane z = 0.1 x, normal n = (-0.1, 0, 1) / |.| everywhere: the window is the set of rays within the
    # critical angle of n (a disk shifted toward -x), whatever the point each ray meets
    cam = PinholeCamera((0.0, 0.0, -4.0), yaw=0.0, pitch=90.0, fov=140.0, width=301, height=301)
    lin = render(cam, view(surf=surface(slope_x=0.1)), linear=True)
    x, y = pixel_rays(cam)
    rays = np.stack([x, y, np.ones(x.shape)], -1) @ cam.world_from_optical().T
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    n = np.array([-0.1, 0.0, 1.0]) / math.sqrt(1.01)
    angle = np.arccos(np.clip(rays @ n, -1.0, 1.0))
    bright = (lin - veiling((0.0, 0.0, 0.0)).astype(np.float32) > 1e-6).any(axis=-1)
    assert bright[angle < CRITICAL - 1e-4].all()
    assert not bright[angle > CRITICAL + 1e-4].any()
    # the disk really is off-centre, toward -x: looking up with yaw 0 the optical y (down the image) is world +x,
    # so the image's top half holds more of it
    assert bright[:150].sum() > 1.2 * bright[151:].sum()


# --- reprojection -------------------------------------------------------------------------------------------

def test_project_hand_computed():
    cam = PinholeCamera((1.0, 2.0, -3.0), yaw=0.0, pitch=0.0, fov=90.0, width=640, height=480)
    fx, fy, cx, cy = cam.intrinsics()
    assert (fx, fy, cx, cy) == pytest.approx((320.0, 320.0, 319.5, 239.5), abs=1e-9)   # tan 45 = 1
    pts = [(11.0, 2.0, -3.0),     # straight ahead (+x), 10 m
           (11.0, 3.0, -3.0),     # 1 m to the left (+y): u = cx - 320 * 0.1
           (11.0, 2.0, -2.0),     # 1 m up: v = cy - 32
           (0.0, 2.0, -3.0)]      # behind
    u, v, front = cam.project(pts)
    assert front.tolist() == [True, True, True, False]
    assert u[:3] == pytest.approx([319.5, 287.5, 319.5], abs=1e-9)
    assert v[:3] == pytest.approx([239.5, 239.5, 207.5], abs=1e-9)
    assert np.isnan(u[3]) and np.isnan(v[3])
    # yaw 90 looks along +y: a point ahead on +y is centred, one at +x (now to the right) has u > cx
    cam90 = PinholeCamera((0.0, 0.0, -3.0), yaw=90.0, fov=90.0)
    u, v, front = cam90.project([(0.0, 5.0, -3.0), (1.0, 5.0, -3.0)])
    assert front.all() and u[0] == pytest.approx(319.5) and v[0] == pytest.approx(239.5) and u[1] > 319.5
    # looking straight down with yaw 0, the top of the image (v < cy) is toward +x, the left (u < cx) toward +y
    down = PinholeCamera((0.0, 0.0, -3.0), yaw=0.0, pitch=-90.0, fov=90.0)
    u, v, _ = down.project([(1.0, 0.0, -8.0), (0.0, 1.0, -8.0)])
    assert v[0] < 239.5 and u[0] == pytest.approx(319.5)
    assert u[1] < 319.5 and v[1] == pytest.approx(239.5)


@pytest.mark.parametrize("yaw, pitch, pitch_fov", [(0.0, 0.0, 60.0), (37.0, -65.0, 75.0), (-120.0, 20.0, 100.0)])
def test_world_from_optical_is_a_rotation(yaw, pitch, pitch_fov):
    r = PinholeCamera((0.0, 0.0, -1.0), yaw=yaw, pitch=pitch, fov=pitch_fov).world_from_optical()
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-12) and np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
    forward = r[:, 2]
    assert math.degrees(math.asin(forward[2])) == pytest.approx(pitch, abs=1e-9)
    assert r[2, 0] == pytest.approx(0.0, abs=1e-12)    # no roll: optical x (right) stays horizontal


@pytest.mark.parametrize("pose", [dict(yaw=0.0, pitch=-90.0), dict(yaw=30.0, pitch=-50.0)])
def test_bright_floor_bin_lands_on_its_projection(pose):
    # the floor map is 1 but for one bin of 40; with no absorption every other floor pixel has the same radiance,
    # so the brightest pixel is the one whose ray meets the floor nearest the bin's centre (the bilinear peak):
    # within one pixel of project(centre) in u and in v (bins 0.05 m, pixel footprints <= 0.04 m)
    cam = PinholeCamera((0.0, 0.0, -3.0), fov=60.0, width=161, height=121, **pose)
    floor_z, res, n = -6.0, 0.05, 200
    origin = (-5.0, -5.0)
    forward = cam.world_from_optical()[:, 2]
    centre_hit = np.array(cam.position) + forward * (floor_z - cam.position[2]) / forward[2]
    for offset in ((0.0, 0.0), (0.6, -0.4)):
        j = int(math.floor((centre_hit[0] + offset[0] - origin[0]) / res))
        i = int(math.floor((centre_hit[1] + offset[1] - origin[1]) / res))
        irr = np.ones((n, n), np.float32)
        irr[i, j] = 40.0
        point = (origin[0] + (j + 0.5) * res, origin[1] + (i + 0.5) * res, floor_z)
        u, v, front = cam.project([point])
        assert front[0] and 2 <= u[0] <= cam.width - 3 and 2 <= v[0] <= cam.height - 3
        lin = render(cam, view(floor=HorizontalLight(origin, res, floor_z, irr)), linear=True)
        vi, ui = np.unravel_index(np.argmax(lin.sum(axis=-1)), lin.shape[:2])
        assert abs(ui - u[0]) <= 1.0 and abs(vi - v[0]) <= 1.0, (ui, vi, u[0], v[0])
        if offset != (0.0, 0.0):
            assert abs(ui - cam.intrinsics()[2]) > 10 or abs(vi - cam.intrinsics()[3]) > 10   # off-centre


# --- attenuation ---------------------------------------------------------------------------------------------

def test_beer_lambert_floor_straight_down():
    # camera h = 5 m above a uniformly lit floor 7 m under the mean level, oblique sun; every pixel's path is
    # d = h |(x, y, 1)|. Expected (module docstring): L = albedo T0 (E e^{-a D/|t0z|} + AMB e^{-a D}) e^{-a d}
    # + B_inf (1 - e^{-a d}); without absorption L0 = albedo T0 (E + AMB)
    h, floor_z, e = 5.0, -7.0, 1.5
    cam = PinholeCamera((0.3, -0.2, floor_z + h), pitch=-90.0, yaw=15.0, fov=70.0, width=41, height=31)
    el, az = math.radians(50.0), math.radians(30.0)
    sun = (-math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), -math.sin(el))
    a = np.array([0.3, 0.08, 0.03])
    albedo = np.array((0.6, 0.5, 0.4))
    t0, ok = refract(np.array(sun), [0.0, 0.0, 1.0], 1.0, N)
    assert ok
    big_t0 = float(transmittance(-sun[2], 1.0, N))
    depth = 0.0 - floor_z
    kw = dict(floor=uniform_floor(floor_z, e), sun=sun, floor_albedo=tuple(albedo))
    lin0 = render(cam, view(absorption=(0.0, 0.0, 0.0), **kw), linear=True).astype(float)
    lina = render(cam, view(absorption=tuple(a), **kw), linear=True).astype(float)
    x, y = pixel_rays(cam)
    d = (h * np.sqrt(1.0 + x * x + y * y))[..., None]
    expected0 = albedo * big_t0 * (e + cm.AMBIENT)
    assert lin0 == pytest.approx(np.broadcast_to(expected0, lin0.shape), rel=FLOAT32_REL)
    sun_loss = np.exp(-a * depth / abs(t0[2]))
    direct = albedo * big_t0 * e * sun_loss
    ambient = albedo * big_t0 * cm.AMBIENT * np.exp(-a * depth)
    view_loss = np.exp(-a * d)
    expected = (direct + ambient) * view_loss + veiling(a) * (1.0 - view_loss)
    assert lina == pytest.approx(expected, rel=FLOAT32_REL)
    # the direct term alone, ratio to the loss-free image: exp(-a d) exp(-a D / |t0_z|)
    ratio = (lina - ambient * view_loss - veiling(a) * (1.0 - view_loss)) / (lin0 - albedo * big_t0 * cm.AMBIENT)
    assert ratio == pytest.approx(view_loss * sun_loss, rel=1e-4)   # a difference of float32 values: 1e-4


def test_rays_that_hit_nothing_see_the_veiling_light():
    # looking horizontally over a floor 200+ m away in every pixel that goes down: the far rows see B_inf
    a = (0.2, 0.05, 0.02)
    cam = PinholeCamera((0.0, 0.0, -1.0), pitch=0.0, fov=10.0, width=21, height=21)
    lin = render(cam, view(absorption=a, floor=uniform_floor(-1.5)), linear=True)
    horizon_row = lin[cam.height // 2]          # the central row is exactly horizontal: no hit at all
    assert horizon_row == pytest.approx(np.broadcast_to(veiling(a), horizon_row.shape), rel=FLOAT32_REL)


def test_floor_map_is_bilinear_and_unmodified_sunlight_outside():
    # a 2 x 2 map of [[1, 2], [3, 4]] (row i along y) over [-1, 1]^2, bin centres at +-0.5: the relative
    # irradiance is bilinear between the centres, clamped to the edge bins out to the map's rectangle and 1.0
    # beyond it (non-periodic). No absorption, vertical sun: L = albedo T0 (E + AMB) exactly
    floor_z = -5.0
    irr = np.array([[1.0, 2.0], [3.0, 4.0]], np.float32)
    cam = PinholeCamera((0.1, -0.05, -2.0), pitch=-90.0, fov=90.0, width=41, height=41)
    lin = render(cam, view(floor=HorizontalLight((-1.0, -1.0), 1.0, floor_z, irr)), linear=True).astype(float)
    x, y = pixel_rays(cam)
    rays = np.stack([x, y, np.ones(x.shape)], -1) @ cam.world_from_optical().T
    hit = np.array(cam.position) + rays * ((floor_z - cam.position[2]) / rays[..., 2])[..., None]
    fx = np.clip(hit[..., 0] - (-1.0) - 0.5, 0.0, 1.0)       # (x - origin) / res - 0.5, clamped to [0, cols - 1]
    fy = np.clip(hit[..., 1] - (-1.0) - 0.5, 0.0, 1.0)
    e = (1 - fy) * ((1 - fx) * 1.0 + fx * 2.0) + fy * ((1 - fx) * 3.0 + fx * 4.0)
    outside = (np.abs(hit[..., 0]) > 1.0) | (np.abs(hit[..., 1]) > 1.0)
    e[outside] = 1.0
    assert outside.any() and (~outside).any()
    big_t0 = float(transmittance(1.0, 1.0, N))
    expected = np.array((0.76, 0.70, 0.50)) * big_t0 * (e[..., None] + cm.AMBIENT)
    assert lin == pytest.approx(expected, rel=FLOAT32_REL)


# --- bodies ----------------------------------------------------------------------------------------------------

def test_body_occludes_the_floor_and_takes_its_slice_light():
    # vertical sun: t0 = (0, 0, -1), T0 = T(normal incidence); no absorption. The centre pixel looking down sees
    # the box's top face (z = -4.5, normal +z): albedo T0 (E + AMB), E from the slices at z = -6 (0.5) and
    # z = -4 (2.0), linear in z: 0.5 + 1.5 * 0.75 = 1.625
    big_t0 = float(transmittance(1.0, 1.0, N))
    albedo = np.array((0.2, 0.9, 0.1))
    cam = PinholeCamera((0.0, 0.0, -2.0), pitch=-90.0, fov=40.0, width=31, height=31)
    plain = BodyShape("box", (0.0, 0.0, -5.0), (1.0, 1.0, 0.5), tuple(albedo))
    lit = BodyShape("box", (0.0, 0.0, -5.0), (1.0, 1.0, 0.5), tuple(albedo),
                    light=(HorizontalLight((-1.0, -1.0), 0.25, -6.0, np.full((8, 8), 0.5, np.float32)),
                           HorizontalLight((-1.0, -1.0), 0.25, -4.0, np.full((8, 8), 2.0, np.float32))))
    floor_only = render(cam, view(floor=uniform_floor(-8.0)), linear=True)[15, 15]
    assert floor_only == pytest.approx(np.array((0.76, 0.70, 0.50)) * big_t0 * (1.0 + cm.AMBIENT), rel=FLOAT32_REL)
    centre = render(cam, view(floor=uniform_floor(-8.0), bodies=[plain]), linear=True)[15, 15]
    assert centre == pytest.approx(albedo * big_t0 * (1.0 + cm.AMBIENT), rel=FLOAT32_REL)
    centre = render(cam, view(floor=uniform_floor(-8.0), bodies=[lit]), linear=True)[15, 15]
    assert centre == pytest.approx(albedo * big_t0 * (1.625 + cm.AMBIENT), rel=FLOAT32_REL)
    # a sphere in front of the box hides it (nearest hit wins): its top point, normal +z, E = 1
    ball_albedo = np.array((0.9, 0.1, 0.5))
    ball = BodyShape("sphere", (0.0, 0.0, -3.5), (0.5, 0.5, 0.5), tuple(ball_albedo))
    centre = render(cam, view(floor=uniform_floor(-8.0), bodies=[lit, ball]), linear=True)[15, 15]
    assert centre == pytest.approx(ball_albedo * big_t0 * (1.0 + cm.AMBIENT), rel=FLOAT32_REL)


def test_faces_away_from_the_sun_get_only_ambient():
    # sun from the -x side (travelling +x, elevation 40 deg): the box's -x face (normal -x) gets
    # E max(0, -t0.N) / |t0_z| = t0_x / |t0_z| of direct light, its +x face (-t0.N < 0) only the ambient
    el = math.radians(40.0)
    sun = (math.cos(el), 0.0, -math.sin(el))
    t0, _ = refract(np.array(sun), [0.0, 0.0, 1.0], 1.0, N)
    big_t0 = float(transmittance(math.sin(el), 1.0, N))
    albedo = np.array((0.7, 0.6, 0.5))
    box = BodyShape("box", (0.0, 0.0, -5.0), (1.0, 1.0, 1.0), tuple(albedo))
    v = view(floor=uniform_floor(-12.0), bodies=[box], sun=sun)
    facing = PinholeCamera((-4.0, 0.0, -5.0), yaw=0.0, fov=30.0, width=21, height=21)     # sees the -x face
    away = PinholeCamera((4.0, 0.0, -5.0), yaw=180.0, fov=30.0, width=21, height=21)      # sees the +x face
    lit = render(facing, v, linear=True)[10, 10]
    dark = render(away, v, linear=True)[10, 10]
    assert lit == pytest.approx(albedo * big_t0 * (t0[0] / abs(t0[2]) + cm.AMBIENT), rel=FLOAT32_REL)
    assert dark == pytest.approx(albedo * big_t0 * cm.AMBIENT, rel=FLOAT32_REL)
    # the underside of a sphere seen from below, with a vertical sun: ambient only as well
    ball = BodyShape("sphere", (0.0, 0.0, -4.0), (1.0, 1.0, 1.0), tuple(albedo))
    below = PinholeCamera((0.0, 0.0, -8.0), pitch=90.0, fov=20.0, width=21, height=21)
    under = render(below, view(floor=uniform_floor(-12.0), bodies=[ball]), linear=True)[10, 10]
    assert under == pytest.approx(albedo * float(transmittance(1.0, 1.0, N)) * cm.AMBIENT, rel=FLOAT32_REL)


# --- rotated bodies and cylinders ------------------------------------------------------------------------------

def rot_z(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def hit(body, o, d):
    """(t, normal) of cm.ray_body_hit for the BodyShape ``body`` and the ray o + t d."""
    t, nx, ny, nz = cm.ray_body_hit(np.array(cm.body_row(body)), *map(float, o), *map(float, d))
    return t, np.array([nx, ny, nz])


def inside(kind, half, rot, centre, p):
    """Whether the world points p (n, 3) are inside the body (its own-frame inequalities, worked out here)."""
    q = (np.atleast_2d(p) - centre) @ rot   # R^T (p - c), row vectors
    if kind == "box":
        return np.all(np.abs(q) <= half, axis=1)
    return (np.abs(q[:, 0]) <= half[0]) & (q[:, 1] ** 2 + q[:, 2] ** 2 <= half[1] ** 2)


def entry(kind, half, rot, centre, o, d, t_max=20.0, step=1e-3):
    """The ray's first inside point, found by marching and bisection on ``inside`` (no intersection formulas)."""
    ts = np.arange(0.0, t_max, step)
    k = int(np.argmax(inside(kind, half, rot, centre, o + ts[:, None] * d)))
    lo, hi = ts[k - 1], ts[k]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if inside(kind, half, rot, centre, o + mid * d)[0] else (mid, hi)
    return hi


def face_normal(kind, half, rot, centre, p):
    """The outward normal at a surface point p, from which bound it is on (box: the largest |q_k| / h_k; cylinder:
    cap or round side), and the gap to the runner-up bound (small: an edge, the normal ambiguous)."""
    q = rot.T @ (p - centre)
    if kind == "box":
        ratio = np.abs(q) / half
        k = int(np.argmax(ratio))
        n = np.zeros(3)
        n[k] = math.copysign(1.0, q[k])
        return rot @ n, ratio[k] - np.sort(ratio)[-2]
    radial = math.hypot(q[1], q[2])
    cap, side = abs(q[0]) / half[0], radial / half[1]
    n = np.array([math.copysign(1.0, q[0]), 0.0, 0.0]) if cap > side else np.array([0.0, q[1], q[2]]) / radial
    return rot @ n, abs(cap - side)


def test_a_box_turned_90_degrees_about_z_is_the_upright_box_with_x_and_y_swapped():
    rng = np.random.default_rng(1)
    centre = np.array([1.0, -2.0, -5.0])
    turned = BodyShape("box", tuple(centre), (1.0, 0.5, 0.3), rotation=rot_z(90.0))
    swapped = BodyShape("box", tuple(centre), (0.5, 1.0, 0.3))
    hits = 0
    for _ in range(300):
        o = centre + rng.uniform(-4.0, 4.0, 3)
        d = centre + rng.uniform(-1.2, 1.2, 3) - o
        d /= np.linalg.norm(d)
        (t1, n1), (t2, n2) = hit(turned, o, d), hit(swapped, o, d)
        if np.isfinite(t2):
            hits += 1
            assert t1 == pytest.approx(t2, abs=1e-12) and n1 == pytest.approx(n2, abs=1e-12)
        else:
            assert not np.isfinite(t1)
    assert hits > 100


def test_a_box_turned_45_degrees_is_hit_at_its_corner_and_on_its_face():
    # a square box (half edge h) turned 45 deg about z: along x its vertical edge is sqrt(2) h from the centre; along
    # the diagonal (1, 1, 0) / sqrt(2) its +x face is h away, with that diagonal as its normal
    h, centre = 0.6, np.array([2.0, 3.0, -4.0])
    box = BodyShape("box", tuple(centre), (h, h, 0.4), rotation=rot_z(45.0))
    t, _ = hit(box, centre - (5.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    assert t == pytest.approx(5.0 - math.sqrt(2.0) * h, abs=1e-12)
    diagonal = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    t, n = hit(box, centre + 5.0 * diagonal, -diagonal)
    assert t == pytest.approx(5.0 - h, abs=1e-12) and n == pytest.approx(diagonal, abs=1e-12)
    # the world bounding box: |R| h, (h + h) / sqrt(2) across
    assert box.world_half_extent == pytest.approx((math.sqrt(2.0) * h, math.sqrt(2.0) * h, 0.4), abs=1e-12)


def test_a_cylinders_round_side_and_cap_are_hit_where_the_circle_and_the_plane_are():
    r, length, centre = 0.5, 2.0, np.array([1.0, 2.0, -6.0])
    cyl = BodyShape("cylinder", tuple(centre), (0.5 * length, r, r))   # axis along x
    # up through the round side at x = 0.3, y = 0.2 from the axis: z = -sqrt(r^2 - 0.2^2), normal (0, 0.2, z) / r
    z = -math.sqrt(r * r - 0.2 ** 2)
    t, n = hit(cyl, centre + (0.3, 0.2, -3.0), (0.0, 0.0, 1.0))
    assert t == pytest.approx(3.0 + z, abs=1e-12) and n == pytest.approx((0.0, 0.2 / r, z / r), abs=1e-12)
    # along the axis into the -x cap, off the axis by 0.3: the cap plane x = -L/2, normal -x
    t, n = hit(cyl, centre + (-4.0, 0.0, 0.3), (1.0, 0.0, 0.0))
    assert t == pytest.approx(4.0 - 0.5 * length, abs=1e-12) and n == pytest.approx((-1.0, 0.0, 0.0), abs=1e-12)
    # a ray parallel to the axis but outside the radius misses; one from inside (the origin in the body) too
    assert not np.isfinite(hit(cyl, centre + (-4.0, 0.0, 0.6), (1.0, 0.0, 0.0))[0])
    assert not np.isfinite(hit(cyl, centre, (0.0, 0.0, 1.0))[0])
    # stood up (the body's x turned onto world z, about y by -90 deg): hit on its top cap from above
    standing = BodyShape("cylinder", tuple(centre), (0.5 * length, r, r), rotation=rot_y(-90.0))
    t, n = hit(standing, centre + (0.2, -0.3, 5.0), (0.0, 0.0, -1.0))
    assert t == pytest.approx(5.0 - 0.5 * length, abs=1e-12) and n == pytest.approx((0.0, 0.0, 1.0), abs=1e-12)
    assert standing.world_half_extent == pytest.approx((r, r, 0.5 * length), abs=1e-12)
    # a cylinder's half extent is (L/2, r, r)
    with pytest.raises(ValueError, match="cylinder"):
        BodyShape("cylinder", tuple(centre), (1.0, 0.5, 0.4))


@pytest.mark.parametrize("kind, half", [("box", (0.9, 0.5, 0.3)), ("cylinder", (1.0, 0.4, 0.4))])
def test_rotated_bodies_are_entered_where_marching_finds_them_inside(kind, half):
    """Random rotations and rays through interior points (at least 0.2 of the smallest half extent deep, so a
    1 mm march cannot step over them): the kernel's entry distance equals the marched and bisected one, and its
    normal the face's the point is on (away from edges, where it is ambiguous)."""
    rng = np.random.default_rng(7)
    half = np.array(half)
    checked = 0
    for _ in range(40):
        rot, centre = random_rotation(rng), rng.uniform(-3.0, 3.0, 3) + (0.0, 0.0, -6.0)
        body = BodyShape(kind, tuple(centre), tuple(half), rotation=rot)
        if kind == "box":
            local = rng.uniform(-0.8, 0.8, 3) * half
        else:
            a, rad = rng.uniform(0.0, 2.0 * math.pi), 0.8 * half[1] * math.sqrt(rng.uniform())
            local = np.array([rng.uniform(-0.8, 0.8) * half[0], rad * math.cos(a), rad * math.sin(a)])
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        o = centre + rot @ local - 6.0 * d
        t, n = hit(body, o, d)
        expected = entry(kind, half, rot, centre, o, d)
        assert t == pytest.approx(expected, abs=1e-9)
        normal, gap = face_normal(kind, half, rot, centre, o + expected * d)
        if gap > 1e-6:
            assert n == pytest.approx(normal, abs=1e-6)
            checked += 1
    assert checked > 30


def test_the_camera_sees_a_turned_box_top_as_the_turned_square():
    # looking straight down at a box turned 45 deg about z under a vertical sun: its top face (z = -4.5) covers
    # the pixels whose ray meets that plane inside the turned square |x'|, |y'| <= 1 (worked out here), lit
    # albedo T0 (1 + AMB); the others see the floor beyond it (the square is convex around the camera's axis)
    big_t0 = float(transmittance(1.0, 1.0, N))
    albedo = np.array((0.2, 0.9, 0.1))
    box = BodyShape("box", (0.0, 0.0, -5.0), (1.0, 1.0, 0.5), tuple(albedo), rotation=rot_z(45.0))
    cam = PinholeCamera((0.0, 0.0, -2.0), pitch=-90.0, fov=90.0, width=81, height=81)
    lin = render(cam, view(floor=uniform_floor(-8.0), bodies=[box]), linear=True)
    x, y = pixel_rays(cam)
    d = np.stack([x, y, np.ones_like(x)], -1) @ cam.world_from_optical().T
    t = (-4.5 + 2.0) / d[..., 2]
    px, py = t * d[..., 0], t * d[..., 1]
    c = math.cos(math.radians(45.0))
    edge = np.maximum(np.abs(c * px + c * py), np.abs(-c * px + c * py))   # max(|x'|, |y'|) on the top plane
    on_top, off = edge < 0.97, edge > 1.03
    assert on_top.sum() > 300 and off.sum() > 300
    assert lin[on_top] == pytest.approx(np.broadcast_to(albedo * big_t0 * (1.0 + cm.AMBIENT), lin[on_top].shape),
                                        rel=FLOAT32_REL)
    floor = np.array((0.76, 0.70, 0.50)) * big_t0 * (1.0 + cm.AMBIENT)
    assert lin[off] == pytest.approx(np.broadcast_to(floor, lin[off].shape), rel=FLOAT32_REL)


def test_a_tilted_top_face_gets_the_cosine_of_its_tilt():
    # turned 30 deg about y, the top face's normal is (sin 30, 0, cos 30): under a vertical sun it receives
    # E max(0, -t0.N) / |t0_z| = cos 30 deg of the direct light; the centre pixel looking down sees it
    big_t0 = float(transmittance(1.0, 1.0, N))
    albedo = np.array((0.7, 0.6, 0.5))
    box = BodyShape("box", (0.0, 0.0, -5.0), (1.0, 1.0, 0.5), tuple(albedo), rotation=rot_y(30.0))
    cam = PinholeCamera((0.0, 0.0, -2.0), pitch=-90.0, fov=20.0, width=21, height=21)
    centre = render(cam, view(floor=uniform_floor(-8.0), bodies=[box]), linear=True)[10, 10]
    assert centre == pytest.approx(albedo * big_t0 * (math.cos(math.radians(30.0)) + cm.AMBIENT), rel=FLOAT32_REL)


def test_the_camera_sees_a_lying_cylinder_lit_by_the_cosine_of_its_side():
    # a cylinder (r = 1, L = 4) along the direction 30 deg from x, seen from above under a vertical sun: each
    # pixel's ray meets the circle (y', z') of the cross-section (solved here, in the frame turned by 30 deg) at
    # normal (0, y', z') / r, lit albedo T0 (max(0, n_z) + AMB); pixels beyond its silhouette or caps see the floor
    big_t0 = float(transmittance(1.0, 1.0, N))
    albedo = np.array((0.9, 0.3, 0.6))
    rot = rot_z(30.0)
    cyl = BodyShape("cylinder", (0.0, 0.0, -5.0), (2.0, 1.0, 1.0), tuple(albedo), rotation=rot)
    cam = PinholeCamera((0.0, 0.0, -2.0), pitch=-90.0, fov=100.0, width=101, height=101)
    lin = render(cam, view(floor=uniform_floor(-8.0), bodies=[cyl]), linear=True)
    x, y = pixel_rays(cam)
    d = np.stack([x, y, np.ones_like(x)], -1) @ cam.world_from_optical().T
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    o = np.array([0.0, 0.0, 3.0])                   # the camera relative to the cylinder's centre
    dl, ol = d @ rot, rot.T @ o                     # body frame
    a = dl[..., 1] ** 2 + dl[..., 2] ** 2
    b = ol[1] * dl[..., 1] + ol[2] * dl[..., 2]
    disc = b * b - a * (ol[1] ** 2 + ol[2] ** 2 - 1.0)
    t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    along = ol[0] + t * dl[..., 0]
    side = (disc > 0.05) & (np.abs(along) < 1.95)   # on the round side, clear of its rim and its caps
    off = (disc < -0.05) | ((disc > 0) & (np.abs(along) > 2.3))
    assert side.sum() > 1000 and off.sum() > 1000
    nz = (ol[2] + t * dl[..., 2])[side]             # n_z = z' / r (the body's z is the world's)
    expected = albedo * big_t0 * (np.maximum(nz, 0.0)[:, None] + cm.AMBIENT)
    assert lin[side] == pytest.approx(expected, rel=FLOAT32_REL)
    floor = np.array((0.76, 0.70, 0.50)) * big_t0 * (1.0 + cm.AMBIENT)
    assert lin[off] == pytest.approx(np.broadcast_to(floor, lin[off].shape), rel=FLOAT32_REL)


def test_rgb8_output_and_tone_map():
    cam = PinholeCamera((0.0, 0.0, -2.0), pitch=-90.0, fov=40.0, width=33, height=17)
    v = view(floor=uniform_floor(-8.0, 1.0))
    img = render(cam, v)
    assert img.dtype == np.uint8 and img.shape == (17, 33, 3)
    lin = render(cam, v, linear=True)
    assert lin.dtype == np.float32 and lin.shape == (17, 33, 3)
    exact = 255.0 * np.clip(cm.EXPOSURE * lin.astype(float), 0.0, 1.0) ** (1.0 / cm.GAMMA)
    assert np.abs(img - exact).max() <= 1.0   # the tone map's table is within one level (TONE_LUT_SIZE)


# --- validation ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, match", [
    (dict(position=(math.nan, 0.0, -1.0)), "finite"),
    (dict(position=(0.0, math.inf, -1.0)), "finite"),
    (dict(position=(0.0, -1.0)), "3 finite numbers"),
    (dict(position=(0.0, 0.0, -1.0), width=0), "width"),
    (dict(position=(0.0, 0.0, -1.0), width=5000), "width"),
    (dict(position=(0.0, 0.0, -1.0), height=2.5), "height"),
    (dict(position=(0.0, 0.0, -1.0), fov=0.0), "fov"),
    (dict(position=(0.0, 0.0, -1.0), fov=180.0), "fov"),
    (dict(position=(0.0, 0.0, -1.0), pitch=100.0), "pitch"),
    (dict(position=(0.0, 0.0, -1.0), yaw=math.nan), "yaw"),
])
def test_camera_refuses_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PinholeCamera(**kwargs)


def test_render_refuses_a_camera_out_of_the_water():
    v = view(surf=surface(slope_x=0.05), floor=uniform_floor(-10.0))   # highest point 0.05 * 31.5 = 1.575 m
    with pytest.raises(ValueError, match="under water"):
        render(PinholeCamera((0.0, 0.0, 1.6), width=8, height=8), v)
    with pytest.raises(ValueError, match="above the floor"):
        render(PinholeCamera((0.0, 0.0, -10.5), width=8, height=8), v)
    assert render(PinholeCamera((0.0, 0.0, 1.5), width=8, height=8), v).shape == (8, 8, 3)   # under a crest
    with pytest.raises(ValueError, match="PinholeCamera"):
        render("camera", v)


@pytest.mark.parametrize("change, match", [
    (dict(sun=(0.0, 0.0, -0.9)), "unit"),
    (dict(sun=(0.0, 0.6, 0.8)), "z must be < 0"),
    (dict(sun=(0.0, 0.0, math.nan)), "finite"),
    (dict(absorption=(0.1, -0.1, 0.0)), ">= 0"),
    (dict(absorption=(0.1, 0.1)), "3 finite numbers"),
    (dict(floor=uniform_floor(1.0)), "below the water surface"),
    (dict(floor="floor"), "HorizontalLight"),
    (dict(bodies=["ball"]), "BodyShape"),
    (dict(n_water=0.5), "n_water"),
    (dict(floor_albedo=(0.5, 0.5, 1.5)), r"\[0, 1\]"),
])
def test_view_refuses_bad_input(change, match):
    with pytest.raises(ValueError, match=match):
        view(**change)


def test_wrong_array_shapes_are_refused():
    s = surface(n=16)
    bad = SurfaceGrid(s.t, s.origin, s.resolution, s.x, s.y, s.z, s.normal_x[:8], s.normal_y, s.normal_z, s.jacobian)
    with pytest.raises(ValueError, match="shape"):
        view(surf=bad)
    one_d = SurfaceGrid(s.t, s.origin, s.resolution, s.x, s.y, s.z[0], s.normal_x[0], s.normal_y[0], s.normal_z[0],
                        s.jacobian)
    with pytest.raises(ValueError, match="shape"):
        view(surf=one_d)
    nan = s.z.copy()
    nan[3, 3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        view(surf=SurfaceGrid(s.t, s.origin, s.resolution, s.x, s.y, nan, s.normal_x, s.normal_y, s.normal_z,
                              s.jacobian))
    with pytest.raises(ValueError, match="SurfaceGrid"):
        view(surf=np.zeros((4, 4)))
    with pytest.raises(ValueError, match="rows, cols"):
        HorizontalLight((0.0, 0.0), 1.0, -5.0, np.ones(16, np.float32))
    with pytest.raises(ValueError, match="rows, cols"):
        HorizontalLight((0.0, 0.0), 1.0, -5.0, np.ones((2, 2, 2), np.float32))
    with pytest.raises(ValueError, match=">= 0"):
        HorizontalLight((0.0, 0.0), 1.0, -5.0, -np.ones((2, 2), np.float32))
    with pytest.raises(ValueError, match="resolution"):
        HorizontalLight((0.0, 0.0), 0.0, -5.0, np.ones((2, 2), np.float32))


@pytest.mark.parametrize("kwargs, match", [
    (dict(kind="cone"), "kind"),
    (dict(kind="sphere", half_extent=(1.0, 1.0, 2.0)), "sphere"),
    (dict(kind="cylinder", half_extent=(1.0, 1.0, 2.0)), "cylinder"),
    (dict(rotation=((1.0, 0.0), (0.0, 1.0))), "3x3"),
    (dict(rotation=np.diag([1.0, 1.0, 1.01])), "rotation matrix"),
    (dict(rotation=np.diag([1.0, 1.0, -1.0])), "det"),
    (dict(rotation=np.full((3, 3), np.nan)), "finite"),
    (dict(half_extent=(1.0, 0.0, 1.0)), "> 0"),
    (dict(centre=(0.0, math.nan, 0.0)), "finite"),
    (dict(albedo=(0.5, 0.5, -0.1)), r"\[0, 1\]"),
    (dict(light=(HorizontalLight((0.0, 0.0), 1.0, -4.0, np.ones((2, 2), np.float32)),
                 HorizontalLight((0.0, 0.0), 1.0, -5.0, np.ones((2, 2), np.float32)))), "increasing z"),
])
def test_body_refuses_bad_input(kwargs, match):
    base = dict(kind="box", centre=(0.0, 0.0, -5.0), half_extent=(1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match=match):
        BodyShape(**{**base, **kwargs})
