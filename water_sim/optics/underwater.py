"""The light under water: the sun, caustics on every receiver with the shadows of bodies, and the water's absorption.

Receivers (docs/references.md, section Light under water): the ocean floor (one periodic tile of the FFT ocean),
the pool floor and the submerged part of every body. A floor bin is lit by the caustic map of its surface
(caustics.py) times its visibility: the flat-water refracted sun ray from the bin centre up to the mean level must
not pass through a body (so a sphere's shadow on a flat floor is the ellipse the refracted rays draw). A body is lit
on horizontal slices over its footprint (the camera interpolates between them and turns horizontal irradiance into
the irradiance of each face, max(0, -t . n) / |t_z|), each slice shadowed by the other bodies.

Maps are relative to flat water with the same sun (flat water = exactly 1): the Fresnel loss of flat water is
divided out, what waves add or take (focusing, slope-dependent transmittance) stays. Absorption is Beer-Lambert per
colour channel, exp(-a d / |t_z|) on the sun's path to depth d (Pope & Fry 1997 for pure water, times
``absorption_scale``); the maps stay loss-free and the camera and the Rerun colours apply it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.config.schema import check_settings, setting
from water_sim.constants import WATER_REFRACTIVE_INDEX
from water_sim.optics.camera import GEO_SIZE, BodyShape, HorizontalLight, body_row, ray_body_hit
from water_sim.optics.caustics import ReceiverGrid, caustics_from_grid, flat_water_ray
from water_sim.optics.fresnel import transmittance

JIT = dict(cache=True, error_model="numpy", nogil=True)
PURE_WATER_ABSORPTION = np.array([0.340, 0.0565, 0.00922])
"""Absorption of pure water (1/m) at 650, 550 and 450 nm, the R, G, B channels (Pope & Fry 1997, Table 3)."""
BODY_SLICES = 3
"""Horizontal light slices per body (bottom, middle, top of its submerged part)."""
BODY_SLICE_BINS = 24
"""Bins along the longer side of a body's slice."""
SLICE_CLEARANCE = 0.01
"""A body's top slice stays this far (m) below the lowest water point above it, so light reaches it from above."""


@dataclass(frozen=True)
class LightConfig:
    """The sun, the ocean floor and the water's clarity (changeable while the node runs)."""
    sun_elevation: float = setting(60.0, "Sun elevation above the horizon", unit="deg", low=5.0, high=90.0)
    sun_azimuth: float = setting(30.0, "Direction the sunlight comes from (from +x towards +y)", unit="deg",
                                 low=-360.0, high=360.0)
    ocean_floor_depth: float = setting(10.0, "Depth of the caustics-lit ocean floor below the mean level",
                                       unit="m", low=0.5, high=1000.0)
    absorption_scale: float = setting(1.0, "Absorption of the water relative to pure water (Pope & Fry 1997: "
                                      "0.34, 0.057, 0.0092 /m in R, G, B): > 1 murkier, < 1 clearer, 0 none",
                                      low=0.0, high=100.0)

    def __post_init__(self):
        check_settings(self)

    def sun_direction(self) -> np.ndarray:
        """Unit vector along the sunlight (pointing down, from the sun)."""
        el, az = math.radians(self.sun_elevation), math.radians(self.sun_azimuth)
        return np.array([-math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), -math.sin(el)])

    def absorption(self) -> np.ndarray:
        """Absorption coefficients (1/m), R, G, B."""
        return PURE_WATER_ABSORPTION * self.absorption_scale


@dataclass(frozen=True)
class CausticsConfig:
    """The caustics topics caustics/<surface>/image."""
    resolution: int = setting(256, "Bins along the longer side of each caustics map", low=16, high=1024)

    def __post_init__(self):
        check_settings(self)


def sun_transmission(depth, ray, absorption) -> np.ndarray:
    """Beer-Lambert loss per channel of sunlight that went ``depth`` metres down along the refracted ``ray``:
    exp(-a depth / |t_z|), (..., 3)."""
    path = np.asarray(depth, dtype=np.float64)[..., None] / abs(float(ray[2]))
    return np.exp(-np.asarray(absorption, dtype=np.float64) * np.maximum(path, 0.0))


def flat_transmittance(sun_direction, n_water: float = WATER_REFRACTIVE_INDEX) -> float:
    """Fresnel transmittance of flat water for the sun."""
    return float(transmittance(-float(sun_direction[2]), 1.0, n_water))


def blockers(bodies) -> np.ndarray:
    """(n, GEO_SIZE) float64 rows of BodyShapes (``camera.body_row``: kind, centre, half extents along the body's
    axes, rotation, world bounding-box half extents)."""
    out = np.zeros((len(bodies), GEO_SIZE))
    for k, b in enumerate(bodies):
        out[k] = body_row(b)
    return out


@nb.njit(inline="always", **JIT)
def _blocked(body, px, py, pz, dx, dy, dz, t_max):
    """Does the ray p + s d, 0 < s < t_max, pass through the body (a ``blockers`` row), or start inside it? The
    intersection is the camera's (``ray_body_hit``), the inside test is made in the body's frame."""
    t, _, _, _ = ray_body_hit(body, px, py, pz, dx, dy, dz)
    if t < t_max:
        return True
    ox, oy, oz = px - body[1], py - body[2], pz - body[3]
    if body[0] == 0.0:
        return ox * ox + oy * oy + oz * oz <= body[4] * body[4]
    lx = body[7] * ox + body[10] * oy + body[13] * oz    # R^T (p - c)
    ly = body[8] * ox + body[11] * oy + body[14] * oz
    lz = body[9] * ox + body[12] * oy + body[15] * oz
    if body[0] == 1.0:
        return abs(lx) <= body[4] and abs(ly) <= body[5] and abs(lz) <= body[6]
    return abs(lx) <= body[4] and ly * ly + lz * lz <= body[5] * body[5]


@nb.njit(**JIT)
def _visibility(x0, y0, res, z, level, dx, dy, dz, geo, skip, out):
    """0 in the bins whose centre's ray (up along d to ``level``) passes through a body; each body is tested only
    over the bins its shadow can reach (its world bounding box swept back along the ray to z)."""
    rows, cols = out.shape
    t_max = (level - z) / dz
    for k in range(geo.shape[0]):
        if k == skip:
            continue
        wx, wy, wz = geo[k, 16], geo[k, 17], geo[k, 18]
        # the ray from the floor point p is within the box's z range for s in [s0, s1]; there p = q - s d with q
        # in the box
        s0 = max((geo[k, 3] - wz - z) / dz, 0.0)
        s1 = min((geo[k, 3] + wz - z) / dz, t_max)
        if s1 < s0:
            continue
        x_lo = geo[k, 1] - wx - max(s0 * dx, s1 * dx) - res
        x_hi = geo[k, 1] + wx - min(s0 * dx, s1 * dx) + res
        y_lo = geo[k, 2] - wy - max(s0 * dy, s1 * dy) - res
        y_hi = geo[k, 2] + wy - min(s0 * dy, s1 * dy) + res
        j0 = max(0, int(math.floor((x_lo - x0) / res)))
        j1 = min(cols, int(math.ceil((x_hi - x0) / res)) + 1)
        i0 = max(0, int(math.floor((y_lo - y0) / res)))
        i1 = min(rows, int(math.ceil((y_hi - y0) / res)) + 1)
        body = geo[k]
        for i in range(i0, i1):
            py = y0 + (i + 0.5) * res
            for j in range(j0, j1):
                if out[i, j] != 0.0 and _blocked(body, x0 + (j + 0.5) * res, py, z, dx, dy, dz, t_max):
                    out[i, j] = 0.0


def visibility(receiver: ReceiverGrid, z: float, ray, level: float, geo: np.ndarray, skip: int = -1) -> np.ndarray:
    """1 where the bin centre at height z sees the sun along the flat-water ray up to ``level``, 0 in a body's
    shadow (``geo`` from ``blockers``; body ``skip`` is ignored), float32 (rows, cols)."""
    out = np.ones(receiver.shape, np.float32)
    if len(geo) and level > z:
        _visibility(float(receiver.origin[0]), float(receiver.origin[1]), float(receiver.resolution), float(z),
                    float(level), -float(ray[0]), -float(ray[1]), -float(ray[2]),
                    np.ascontiguousarray(geo, dtype=np.float64), int(skip), out)
    return out


def receiver_light(grid, periodic: bool, receiver: ReceiverGrid, z: float, sun, geo: np.ndarray, level: float,
                   skip: int = -1, n_water: float = WATER_REFRACTIVE_INDEX) -> HorizontalLight:
    """The light on a horizontal receiver at height z under ``grid``: caustics relative to flat water (flat = 1)
    times the bodies' shadows."""
    ray = flat_water_ray(sun, n_water)
    irradiance = caustics_from_grid(grid, sun, z, receiver, fresnel=True, n_water=n_water, periodic=periodic)
    irradiance *= np.float32(1.0 / flat_transmittance(sun, n_water))
    irradiance *= visibility(receiver, z, ray, level, geo, skip)
    return HorizontalLight(tuple(map(float, receiver.origin)), float(receiver.resolution), float(z), irradiance,
                           bool(receiver.periodic))


def body_light(grid, periodic: bool, body: BodyShape, index: int, sun, geo: np.ndarray, level: float,
               n_water: float = WATER_REFRACTIVE_INDEX) -> tuple[HorizontalLight, ...]:
    """BODY_SLICES lights over the body's footprint (its world bounding box, the body rotated) from its bottom to
    the top of its submerged part (none when it is not under the water), each shadowed by the other bodies."""
    (cx, cy, cz), (hx, hy, hz) = body.centre, body.world_half_extent
    res = 2.0 * max(hx, hy) / BODY_SLICE_BINS
    shape = (max(2, math.ceil(2.0 * hy / res)), max(2, math.ceil(2.0 * hx / res)))
    receiver = ReceiverGrid((cx - hx, cy - hy), res, shape)
    xs, ys = receiver.cell_centres()
    lowest = _lowest_water(grid, periodic, xs, ys)
    bottom, top = cz - hz, min(cz + hz, lowest - SLICE_CLEARANCE)
    if top <= bottom:
        return ()
    zs = np.linspace(bottom, top, BODY_SLICES)
    return tuple(receiver_light(grid, periodic, receiver, float(zk), sun, geo, level, index, n_water) for zk in zs)


def _lowest_water(grid, periodic: bool, xs: np.ndarray, ys: np.ndarray) -> float:
    """The lowest surface height over the rectangle of these bin centres (nearest grid cells)."""
    res = float(grid.resolution)
    rows, cols = grid.z.shape
    j = np.floor((xs - grid.origin[0]) / res).astype(np.int64)
    i = np.floor((ys - grid.origin[1]) / res).astype(np.int64)
    if periodic:
        j, i = j % cols, i % rows
    else:
        j, i = np.clip(j, 0, cols - 1), np.clip(i, 0, rows - 1)
    return float(np.min(grid.z[np.ix_(i, j)]))


CAMERA_SURFACES = ("ocean", "pool")


@dataclass(frozen=True)
class CameraConfig:
    """The underwater camera of topics camera/image and camera/camera_info."""
    surface: str = setting("ocean", "Water the camera is in: ocean or pool", choices=CAMERA_SURFACES)
    position: tuple[float, float, float] = setting((0.0, 0.0, -4.0), "Camera position (world frame)", unit="m",
                                                   low=-1e6, high=1e6, components=("x", "y", "z"))
    yaw: float = setting(0.0, "Heading of the optical axis from +x towards +y", unit="deg", low=-360.0,
                         high=360.0)
    pitch: float = setting(-20.0, "Elevation of the optical axis (positive looks up)", unit="deg", low=-90.0,
                           high=90.0)
    fov: float = setting(90.0, "Horizontal field of view", unit="deg", low=1.0, high=170.0)
    width: int = setting(640, "Image width", unit="px", low=16, high=4096)
    height: int = setting(480, "Image height", unit="px", low=16, high=4096)
    rate: float = setting(10.0, "Images per second (node clock)", unit="Hz", low=0.1, high=60.0)
    frame_id: str = setting("camera_optical", "frame_id of camera/image and camera/camera_info (z forward, x "
                            "right, y down; its pose is the position, yaw and pitch above)")

    def __post_init__(self):
        check_settings(self)
