"""Underwater camera benchmark: a 640 x 480 render (water_sim.optics.camera.render, rgb8) of a 256^2 FFT ocean seen
from below, a 512^2 caustic floor map and four bodies with two light slices each, against a plain numpy version
of the same ray casting for the floor and the surface only (no bodies; whole-array numpy, float64).

The note gives the largest difference of the numpy version's linear radiance from the renderer's on the same
scene without bodies (a cross-check of the two implementations; numpy's float64 vs the kernel's float32 output)."""
from __future__ import annotations

import dataclasses

import numpy as np

from water_sim.bench import BenchResult, median_ms
from water_sim.optics import ReceiverGrid, caustics_from_grid
from water_sim.optics import camera as cm
from water_sim.optics.fresnel import reflectance
from water_sim.surfaces.ocean import OceanConfig, build_ocean
from water_sim.surfaces.sea_state import SeaState

WIDTH, HEIGHT = 640, 480
SURFACE_SIZE = 256
FLOOR_SIZE = 512
PATCH = 64.0          # m
FLOOR_Z = -12.0       # m
SUN = np.array([0.35, 0.15, -1.0]) / np.linalg.norm([0.35, 0.15, -1.0])
ABSORPTION = (0.35, 0.06, 0.025)   # per metre, R G B (clear sea water)
CAMERA = cm.PinholeCamera((0.0, 0.0, -5.0), yaw=20.0, pitch=12.0, fov=90.0, width=WIDTH, height=HEIGHT)
SLICE_BINS = 64


def build_scene(with_bodies: bool = True, t: float = 3.0) -> cm.UnderwaterView:
    """The benchmark's view: surface, caustic floor and (optionally) four bodies lit by caustic slices."""
    # U10 7 m/s over 20 km of fetch: a 16 m peak wavelength, 3.9 of them across the 64 m patch (it must hold >= 2)
    sea = SeaState(wind_speed=7.0, fetch=20_000.0)
    ocean = build_ocean(OceanConfig(sea_state=sea, grid_size=SURFACE_SIZE, patch_size=PATCH,
                                    choppiness=1.0))
    grid = ocean.grid(t)
    geo = ocean.geometry
    floor_rx = ReceiverGrid(geo.origin, geo.resolution * SURFACE_SIZE / FLOOR_SIZE, (FLOOR_SIZE, FLOOR_SIZE), True)
    floor = cm.HorizontalLight(geo.origin, floor_rx.resolution, FLOOR_Z,
                               caustics_from_grid(grid, SUN, FLOOR_Z, floor_rx, periodic=True), periodic=True)
    bodies = ()
    if with_bodies:
        specs = (("sphere", (6.0, 1.0, -4.5), (1.0, 1.0, 1.0), (0.85, 0.35, 0.15)),
                 ("box", (9.0, 4.5, -8.0), (1.5, 1.0, 1.2), (0.9, 0.8, 0.2)),
                 ("sphere", (12.0, -3.0, -9.0), (1.5, 1.5, 1.5), (0.3, 0.6, 0.9)),
                 ("box", (5.0, -2.5, -11.0), (1.0, 1.0, 1.0), (0.8, 0.8, 0.8)))
        made = []
        for kind, centre, half, albedo in specs:
            res = 2.0 * max(half[0], half[1]) / SLICE_BINS
            origin = (centre[0] - SLICE_BINS * res / 2, centre[1] - SLICE_BINS * res / 2)
            rx = ReceiverGrid(origin, res, (SLICE_BINS, SLICE_BINS))
            slices = tuple(cm.HorizontalLight(origin, res, z, caustics_from_grid(grid, SUN, z, rx, periodic=True))
                           for z in (centre[2] - half[2], centre[2] + half[2]))
            made.append(cm.BodyShape(kind, centre, half, albedo, slices))
        bodies = tuple(made)
    return cm.UnderwaterView(grid, 0.0, floor, bodies, tuple(SUN), ABSORPTION, surface_periodic=True)


def _bilinear_periodic(a, origin, res, x, y):
    rows, cols = a.shape
    fx = (x - origin[0]) / res - 0.5
    fy = (y - origin[1]) / res - 0.5
    j0, i0 = np.floor(fx), np.floor(fy)
    wx, wy = fx - j0, fy - i0
    j0, i0 = j0.astype(np.int64) % cols, i0.astype(np.int64) % rows
    j1, i1 = (j0 + 1) % cols, (i0 + 1) % rows
    return ((1 - wy) * ((1 - wx) * a[i0, j0] + wx * a[i0, j1])
            + wy * ((1 - wx) * a[i1, j0] + wx * a[i1, j1]))


def numpy_render(camera: cm.PinholeCamera, view: cm.UnderwaterView) -> np.ndarray:
    """The reference: the renderer's model for the floor plane and a periodic surface (no bodies), whole-array
    numpy; float64 linear radiance (height, width, 3)."""
    fx, fy, cx, cy = camera.intrinsics()
    u, v = np.meshgrid(np.arange(camera.width), np.arange(camera.height))
    d = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones(u.shape)], -1) @ camera.world_from_optical().T
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    o = np.array(camera.position)
    a = np.array(view.absorption)
    b_inf = view.veiling_light_of(a)
    t0, big_t0 = view.sun_in_water()
    g = view.surface
    depth_f = view.mean_level - view.floor.z
    out = np.broadcast_to(b_inf, d.shape).copy()
    t_hit = np.full(d.shape[:2], cm.MAX_DISTANCE)
    # floor
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(d[..., 2] < 0.0, (view.floor.z - o[2]) / d[..., 2], np.inf)
    floor = t_floor < cm.MAX_DISTANCE
    tf = t_floor[floor]
    e_h = _bilinear_periodic(view.floor.irradiance.astype(np.float64), view.floor.origin, view.floor.resolution,
                             o[0] + tf * d[floor][:, 0], o[1] + tf * d[floor][:, 1])
    lo = np.array(view.floor_albedo) * big_t0 * (e_h[:, None] * np.exp(-a * depth_f / abs(t0[2]))
                                                 + cm.AMBIENT * np.exp(-a * depth_f))
    att = np.exp(-a * tf[:, None])
    out[floor] = lo * att + b_inf * (1.0 - att)
    t_hit[floor] = tf
    # surface: fixed-point iterations from the mean plane
    up = d[..., 2] > 0.0
    du = d[up]
    far = 2.0 * cm.MAX_DISTANCE
    t = np.minimum((view.mean_level - o[2]) / du[:, 2], far)
    z = g.z.astype(np.float64)
    for _ in range(cm.FIXED_POINT_ITERATIONS):
        h = _bilinear_periodic(z, g.origin, g.resolution, o[0] + t * du[:, 0], o[1] + t * du[:, 1])
        t = np.clip((h - o[2]) / du[:, 2], 0.0, far)
    sx, sy = o[0] + t * du[:, 0], o[1] + t * du[:, 1]
    n = np.stack([_bilinear_periodic(c.astype(np.float64), g.origin, g.resolution, sx, sy)
                  for c in (g.normal_x, g.normal_y, g.normal_z)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    cos_i = (du * n).sum(-1)
    window = (cos_i > 0.0) & (1.0 - cos_i ** 2 <= 1.0 / view.n_water ** 2) & (t < cm.MAX_DISTANCE)
    c = np.clip(cos_i, 0.0, 1.0)
    trans = np.where(window, 1.0 - reflectance(c, view.n_water, 1.0), 0.0)
    eta = view.n_water
    k = np.maximum(1.0 - eta * eta * (1.0 - c * c), 0.0)
    q = eta * du + (eta * (-c) + np.sqrt(k))[:, None] * n        # refract: m = -n on the incident side
    g_sun = np.maximum(-(q @ np.array(view.sun_direction)), 0.0) ** 32
    sky = np.array(cm.SKY) * cm.SKY_BRIGHTNESS
    lo = (trans * (1.0 + cm.SUN_GLOW * g_sun))[:, None] * sky + (1.0 - trans)[:, None] * b_inf
    att = np.exp(-a * t[:, None])
    res = np.where(window[:, None], lo * att + b_inf * (1.0 - att), b_inf)
    out[up] = res
    return out


def run(repeats: int | None = None, sizes=None):
    """One row: the 640 x 480 render with four bodies (``sizes`` is ignored: one scene)."""
    view = build_scene(True)
    plain = dataclasses.replace(view, bodies=())
    reps = repeats or 30
    fast = median_ms(lambda i: cm.render(CAMERA, view), reps)
    ref_reps = repeats or 5
    ref = median_ms(lambda i: numpy_render(CAMERA, plain), ref_reps, warmup=1)
    diff = float(np.abs(cm.render(CAMERA, plain, linear=True) - numpy_render(CAMERA, plain)).max())
    rate = 1e3 / fast
    yield BenchResult("camera_render", WIDTH * HEIGHT, fast, ref, reps,
                      f"[{WIDTH}x{HEIGHT}, {SURFACE_SIZE}^2 surface, {FLOOR_SIZE}^2 floor, 4 bodies; "
                      f"{rate:.0f} Hz; reference: numpy floor + surface only; max |fast - numpy| {diff:.1e}]",
                      extra={"hz": round(rate, 1), "max_abs_diff": diff})


if __name__ == "__main__":
    for r in run():
        print(r.as_text())
