"""An underwater pinhole camera: one ray per pixel, traced to the floor, a body or the water surface from below.

Camera (ROS/OpenCV pinhole, REP-103 optical frame: z forward, x right, y down): pixel (u, v) has its centre at
integer coordinates, cx = (width - 1) / 2, cy = (height - 1) / 2, fx = fy = (width / 2) / tan(fov / 2). The ray of
pixel (u, v) is world_from_optical @ ((u - cx) / fx, (v - cy) / fy, 1), normalised; ``project`` is its exact
inverse, so a world point and the pixel that sees it agree to rounding. The camera must be under water (below the
surface grid's highest point, above the floor); the view ray is not refracted (camera and scene are in the water).

Image model (linear radiance, arbitrary units; constants below):
- Light under water (Jaffe 1990; Mobley, Light and Water, 1994): the sun direction s refracted through flat water,
  t0 (Snell), with the air-to-water Fresnel transmittance T0 (water_sim.optics.fresnel). A surface point at depth
  D = max(0, mean_level - z) with unit normal N receives
      E_dir = E_h max(0, -t0.N) / |t0_z| exp(-a_c D / |t0_z|)      (E_h: relative horizontal irradiance from the
      floor's HorizontalLight or the body's slices, caustics x shadows, 1 for flat unshadowed water; dividing by
      |t0_z| turns horizontal irradiance into the face's; Beer-Lambert along the refracted sun path)
      E_amb = AMBIENT exp(-a_c D)                                   (diffuse skylight, crude: no normal dependence)
  and reflects (Lambertian, the 1/pi folded into EXPOSURE) L_obj = albedo_c T0 (E_dir + E_amb).
- Along the view ray of length d (the standard underwater image formation model: McGlamery 1980, Jaffe 1990;
  Akkaynak & Treibitz, CVPR 2018): L = L_obj exp(-a_c d) + B_inf (1 - exp(-a_c d)), veiling light
  B_inf = BACKSCATTER_SCALE exp(-a_c BACKSCATTER_DEPTH) (a dim blue-green for sea-water absorption; scattering
  is not modelled separately, the absorption stands in for the attenuation coefficient). Rays that hit nothing
  within MAX_DISTANCE see B_inf.
- The surface from below (Snell's window; Born & Wolf 1.5): an upward ray is intersected with the height field
  (from the mean plane, FIXED_POINT_ITERATIONS fixed-point steps t <- (h(o + t d) - o_z) / d_z, h bilinear in the
  grid's z at its cell centres origin + (j + 0.5) res, periodic when the view says so; the small horizontal
  displacement of a choppy grid is ignored; outside a non-periodic grid the surface is flat at mean_level). The
  normal there is the bilinear normal_x/y/z, renormalised; cos_i = d.N. Beyond the critical angle
  (sin_i > 1/n, 48.6 deg for n = 1.333) or on the back of a wave (cos_i <= 0) total internal reflection shows the
  water below, i.e. B_inf; inside the window L_obj = T(cos_i) L_sky + (1 - T) B_inf, T the water-to-air
  transmittance (its reflected part is the water below too, which makes the window's rim continuous), L_sky a pale
  blue brightened toward the sun: SKY_BRIGHTNESS SKY (1 + SUN_GLOW max(0, -s.d_air)^32), d_air the refracted ray.
  Looking straight up under flat water the window is a disk of angular radius asin(1/n).
- Tone map: rgb8 = 255 clip(EXPOSURE L, 0, 1)^(1/GAMMA) (a table, TONE_LUT).

Bodies: spheres, boxes and cylinders (axis along the body's x), each with its rotation (body -> world); rays are
intersected in the body's frame (``ray_body_hit``), the face's normal is turned back into the world for its light.

Not modelled: shadows other than those in the light maps (no shadow rays), inter-reflection, scattering of the
sun's beam into the view ray beyond the constant veiling light, refraction of the view ray at the surface (the
sky is not imaged, only its radiance), bodies seen from inside (a camera inside a body does not see it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from water_sim.constants import WATER_REFRACTIVE_INDEX
from water_sim.optics.fresnel import UNIT_TOLERANCE, refract_one, rs_rp
from water_sim.surfaces.base import MAX_COORDINATE, MAX_SAMPLE_POINTS, SurfaceGrid

JIT = dict(cache=True, error_model="numpy", nogil=True)

MAX_IMAGE_SIDE = 4096
MAX_FOV = 170.0               # deg, horizontal
MAX_DISTANCE = 200.0          # m: rays that hit nothing nearer see the veiling light
AMBIENT = 0.15                # diffuse skylight relative to the direct sun on a face normal to it
BACKSCATTER_SCALE = 0.1       # B_inf = BACKSCATTER_SCALE exp(-a BACKSCATTER_DEPTH)
BACKSCATTER_DEPTH = 5.0       # m
SKY = (0.60, 0.80, 1.00)      # sky radiance seen through the window (same units as the floor's)
SKY_BRIGHTNESS = 1.6
SUN_GLOW = 1.5
SUN_GLOW_SQUARINGS = 5        # the glow's exponent is 2^5 = 32 (repeated squaring, no pow per pixel)
EXPOSURE = 0.75
GAMMA = 2.2
TONE_LUT_SIZE = 16384
"""Entries of the tone map's table over exposed radiance [0, 1]: within one rgb8 level of the exact curve down to
~3e-4 (a 0.3-level step at 1e-3), where the gamma curve is steepest."""
TONE_LUT = np.floor(255.0 * np.linspace(0.0, 1.0, TONE_LUT_SIZE) ** (1.0 / GAMMA) + 0.5).astype(np.uint8)
TONE_LUT.flags.writeable = False
FIXED_POINT_ITERATIONS = 5
"""Fixed-point steps of the surface hit. Each shrinks the error by about |slope| tan(theta) (theta the ray's angle
from the vertical: tan < 1.14 inside Snell's window), so for wave slopes up to ~0.3 five steps leave ~2e-3 of the
first guess's error (the wave height); outside the window the hit only decides TIR, which needs far less. Steeper
slopes at grazing rays may not converge: those rays are outside the window almost always."""
MAX_BODIES = 256
MAX_SLICES = 64               # per body
SHAPE_KINDS = ("sphere", "box", "cylinder")
"""Body kinds; a kind's code in the kernels is its index here (as water_sim.surfaces.body_shapes numbers them)."""
IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
ROTATION_TOLERANCE = 1e-6
"""A body's rotation must be orthonormal to this (max |R^T R - I|) with det R = +1."""
# a body's row in the kernels' tables (body_row): kind, centre, half extents (body axes), rotation (body -> world,
# row-major), half extents of its world axis-aligned bounding box
GEO_KIND, GEO_CENTRE, GEO_HALF, GEO_ROT, GEO_AABB, GEO_SIZE = 0, 1, 4, 7, 16, 19


def _finite_tuple(value, n: int, name: str) -> tuple[float, ...]:
    try:
        t = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} numbers, got {value!r}") from None
    if len(t) != n or not all(math.isfinite(v) for v in t):
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}")
    return t


def _finite(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def _readonly(a: np.ndarray) -> np.ndarray:
    """A read-only view: the kernel's array types then never depend on whether the caller's arrays were writable
    (an FFT ocean's are not), so it compiles (and caches) one signature."""
    v = a.view()
    v.flags.writeable = False
    return v


def _set(obj, **values):
    for k, v in values.items():
        object.__setattr__(obj, k, v)


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera: position (m, world), yaw about +z (deg; 0 looks along +x, 90 along +y), pitch (deg,
    positive up, [-90, 90]), horizontal field of view (deg, (0, 170]), image size in pixels (1..4096)."""
    position: tuple[float, float, float]
    yaw: float = 0.0
    pitch: float = 0.0
    fov: float = 60.0
    width: int = 640
    height: int = 480

    def __post_init__(self):
        pos = _finite_tuple(self.position, 3, "camera position")
        if max(abs(c) for c in pos) > MAX_COORDINATE:
            raise ValueError(f"camera position must lie within +-{MAX_COORDINATE:g} m, got {pos}")
        yaw = _finite(self.yaw, "camera yaw")
        pitch = _finite(self.pitch, "camera pitch")
        if not -90.0 <= pitch <= 90.0:
            raise ValueError(f"camera pitch must be in [-90, 90] deg, got {pitch}")
        fov = _finite(self.fov, "camera fov")
        if not 0.0 < fov <= MAX_FOV:
            raise ValueError(f"camera fov must be in (0, {MAX_FOV:g}] deg, got {fov}")
        size = []
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= MAX_IMAGE_SIDE:
                raise ValueError(f"camera {name} must be an integer in [1, {MAX_IMAGE_SIDE}], got {v!r}")
            size.append(int(v))
        _set(self, position=pos, yaw=yaw, pitch=pitch, fov=fov, width=size[0], height=size[1])

    def intrinsics(self) -> tuple[float, float, float, float]:
        """(fx, fy, cx, cy) in pixels, ROS/OpenCV convention (pixel centres at integer coordinates)."""
        f = 0.5 * self.width / math.tan(math.radians(self.fov) / 2.0)
        return f, f, (self.width - 1) / 2.0, (self.height - 1) / 2.0

    def world_from_optical(self) -> np.ndarray:
        """3x3 rotation, columns = the optical frame's x (right), y (down), z (forward) in world coordinates."""
        cy, sy = math.cos(math.radians(self.yaw)), math.sin(math.radians(self.yaw))
        cp, sp = math.cos(math.radians(self.pitch)), math.sin(math.radians(self.pitch))
        forward = (cp * cy, cp * sy, sp)
        left = (-sy, cy, 0.0)
        up = (-sp * cy, -sp * sy, cp)
        return np.array([[-left[k], -up[k], forward[k]] for k in range(3)], dtype=np.float64)

    def project(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, in_front) of world points (..., 3): pixel coordinates (float64, NaN for points not in front)
        and whether the point is in front of the camera (optical z > 0). Straight lines (both in the water)."""
        p = np.asarray(points, dtype=np.float64)
        if p.ndim < 1 or p.shape[-1] != 3:
            raise ValueError(f"points must have shape (..., 3), got {p.shape}")
        q = (p - np.asarray(self.position)) @ self.world_from_optical()   # optical coordinates, R^T (p - c)
        fx, fy, cx, cy = self.intrinsics()
        in_front = q[..., 2] > 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.where(in_front, q[..., 2], np.nan)
            u = fx * q[..., 0] / z + cx
            v = fy * q[..., 1] / z + cy
        return u, v, in_front


@dataclass(frozen=True)
class HorizontalLight:
    """Relative irradiance on a horizontal receiver at height z: caustics x shadows, loss-free (flat water = 1).
    Bins as ReceiverGrid: row i along y, column j along x, centres origin + (j + 0.5) res; looked up bilinearly
    (clamped to the edge bins within the map's rectangle). ``periodic``: lookups wrap (an ocean tile); otherwise
    outside the rectangle the value is 1.0 (unmodified sunlight)."""
    origin: tuple[float, float]
    resolution: float
    z: float
    irradiance: np.ndarray
    periodic: bool = False

    def __post_init__(self):
        origin = _finite_tuple(self.origin, 2, "light origin")
        res = _finite(self.resolution, "light resolution")
        if res <= 0.0:
            raise ValueError(f"light resolution must be > 0, got {res}")
        z = _finite(self.z, "light z")
        irr = np.ascontiguousarray(self.irradiance, dtype=np.float32)
        if irr.ndim != 2 or irr.size == 0 or irr.size > MAX_SAMPLE_POINTS:
            raise ValueError(f"light irradiance must be a non-empty (rows, cols) array of at most "
                             f"{MAX_SAMPLE_POINTS} bins, got shape {irr.shape}")
        if not np.isfinite(irr).all() or irr.min() < 0.0:
            raise ValueError("light irradiance must be finite and >= 0")
        _set(self, origin=origin, resolution=res, z=z, irradiance=irr, periodic=bool(self.periodic))


@dataclass(frozen=True)
class BodyShape:
    """A body seen by the camera: ``kind`` in SHAPE_KINDS, its centre, ``half_extent`` along its own axes (a box's
    half edges, a sphere's (r, r, r), a cylinder's (L/2, r, r): its axis is the body's x), its ``rotation`` (3x3,
    body -> world, orthonormal; identity: upright and axis-aligned; a sphere's changes nothing), its albedo
    (linear RGB, [0, 1]) and its light: HorizontalLight slices at strictly increasing z over its footprint
    (bilinear in x, y within a slice, linear in z between the two around a point, clamped to the nearest outside;
    none: 1.0)."""
    kind: str
    centre: tuple[float, float, float]
    half_extent: tuple[float, float, float]
    albedo: tuple[float, float, float] = (0.8, 0.45, 0.2)
    light: tuple[HorizontalLight, ...] = ()
    rotation: tuple[tuple[float, float, float], ...] = IDENTITY

    def __post_init__(self):
        if self.kind not in SHAPE_KINDS:
            raise ValueError(f"body kind must be one of {SHAPE_KINDS}, got {self.kind!r}")
        centre = _finite_tuple(self.centre, 3, "body centre")
        half = _finite_tuple(self.half_extent, 3, "body half_extent")
        if min(half) <= 0.0:
            raise ValueError(f"body half_extent must be > 0, got {half}")
        if self.kind == "sphere" and not half[0] == half[1] == half[2]:
            raise ValueError(f"a sphere's half_extent must be (r, r, r), got {half}")
        if self.kind == "cylinder" and not half[1] == half[2]:
            raise ValueError(f"a cylinder's half_extent must be (L/2, r, r), got {half}")
        albedo = _finite_tuple(self.albedo, 3, "body albedo")
        if not all(0.0 <= a <= 1.0 for a in albedo):
            raise ValueError(f"body albedo must lie in [0, 1], got {albedo}")
        light = tuple(self.light)
        if len(light) > MAX_SLICES or not all(isinstance(s, HorizontalLight) for s in light):
            raise ValueError(f"body light must be at most {MAX_SLICES} HorizontalLight slices")
        if any(b.z <= a.z for a, b in zip(light, light[1:])):
            raise ValueError(f"body light slices must have strictly increasing z, got {[s.z for s in light]}")
        _set(self, centre=centre, half_extent=half, albedo=albedo, light=light, rotation=_rotation(self.rotation))

    @property
    def world_half_extent(self) -> tuple[float, float, float]:
        """Half extents of the body's axis-aligned bounding box in the world (= half_extent when upright)."""
        return world_half_extent(self.kind, self.half_extent, self.rotation)


def _rotation(value) -> tuple[tuple[float, float, float], ...]:
    try:
        m = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"body rotation must be a 3x3 matrix, got {value!r}") from None
    if m.shape != (3, 3) or not np.isfinite(m).all():
        raise ValueError(f"body rotation must be a finite 3x3 matrix, got {value!r}")
    error = float(np.abs(m.T @ m - np.eye(3)).max())
    if error > ROTATION_TOLERANCE or np.linalg.det(m) < 0.0:
        raise ValueError(f"body rotation must be a rotation matrix (orthonormal, det +1), got |R^T R - I| = "
                         f"{error:.1e}, det {np.linalg.det(m):.3f}")
    return tuple(tuple(float(c) for c in row) for row in m)


def world_half_extent(kind: str, half, rotation) -> tuple[float, float, float]:
    """Half extents of the world axis-aligned bounding box of a body (kind, half extents along its axes, rotation
    body -> world): a box's |R| h, a cylinder's (axis R e_x) L/2 |a_i| + r sqrt(1 - a_i^2), a sphere's r."""
    if kind == "sphere":
        return tuple(float(h) for h in half)
    r = np.asarray(rotation, dtype=np.float64)
    if kind == "cylinder":
        axis = np.abs(r[:, 0])
        return tuple(float(v) for v in half[0] * axis + half[1] * np.sqrt(np.maximum(0.0, 1.0 - axis * axis)))
    return tuple(float(v) for v in np.abs(r) @ np.asarray(half, dtype=np.float64))


def body_row(body: BodyShape) -> tuple[float, ...]:
    """The body's GEO_SIZE numbers in the kernels' tables: kind code, centre, half extents (body axes), rotation
    (row-major), world bounding-box half extents."""
    return (float(SHAPE_KINDS.index(body.kind)), *body.centre, *body.half_extent,
            *(c for row in body.rotation for c in row), *body.world_half_extent)


def _sun_direction(value) -> tuple[float, float, float]:
    s = _finite_tuple(value, 3, "sun_direction")
    norm = math.sqrt(sum(c * c for c in s))
    if abs(norm - 1.0) > UNIT_TOLERANCE:
        raise ValueError(f"sun_direction must be a unit vector, got |s| = {norm}")
    if not s[2] < 0.0:
        raise ValueError(f"sun_direction points from the sun, so its z must be < 0 (sun above the horizon), "
                         f"got {s}")
    return tuple(c / norm for c in s)


def _pack_maps(lights) -> tuple[np.ndarray, np.ndarray]:
    """All maps' bins in one flat float32 array and a (n, 8) float64 table: offset, rows, cols, origin x, origin y,
    1 / resolution, z, periodic."""
    meta = np.zeros((max(len(lights), 1), 8), np.float64)
    offset = 0
    for k, m in enumerate(lights):
        rows, cols = m.irradiance.shape
        meta[k] = (offset, rows, cols, m.origin[0], m.origin[1], 1.0 / m.resolution, m.z, m.periodic)
        offset += rows * cols
    if len(lights) == 1:
        return lights[0].irradiance.reshape(-1), meta    # a view, no copy (the floor alone)
    flat = (np.concatenate([m.irradiance.reshape(-1) for m in lights]) if lights
            else np.ones(1, np.float32))
    return flat, meta


@dataclass(frozen=True)
class UnderwaterView:
    """What an underwater camera sees: the water surface above it (a SurfaceGrid; ``surface_periodic`` wraps its
    lookups, an ocean tile), the mean water level, the floor plane z = floor.z with its light, bodies, the sun
    (unit, from the sun, z < 0), absorption per metre (R, G, B, >= 0), the water's refractive index and the
    floor's albedo. Validated and packed for the renderer once, at construction."""
    surface: SurfaceGrid
    mean_level: float
    floor: HorizontalLight
    bodies: tuple[BodyShape, ...]
    sun_direction: tuple[float, float, float]
    absorption: tuple[float, float, float]
    n_water: float = WATER_REFRACTIVE_INDEX
    floor_albedo: tuple[float, float, float] = (0.76, 0.70, 0.50)
    surface_periodic: bool = False

    def __post_init__(self):
        g = self.surface
        if not isinstance(g, SurfaceGrid):
            raise ValueError(f"surface must be a SurfaceGrid, got {type(g).__name__}")
        arrays = [np.ascontiguousarray(a, dtype=np.float32) for a in (g.z, g.normal_x, g.normal_y, g.normal_z)]
        shape = arrays[0].shape
        if len(shape) != 2 or arrays[0].size == 0 or any(a.shape != shape for a in arrays):
            raise ValueError(f"surface z and normal_x/y/z must share one non-empty (rows, cols) shape, got "
                             f"{[a.shape for a in arrays]}")
        if not all(np.isfinite(a).all() for a in arrays):
            raise ValueError("surface z and normals must be finite (no NaN or inf)")
        if float(arrays[3].min()) <= 0.0:
            raise ValueError("surface normals must point up (normal_z > 0)")
        s_origin = _finite_tuple(g.origin, 2, "surface origin")
        s_res = _finite(g.resolution, "surface resolution")
        if s_res <= 0.0:
            raise ValueError(f"surface resolution must be > 0, got {s_res}")
        mean_level = _finite(self.mean_level, "mean_level")
        if not isinstance(self.floor, HorizontalLight):
            raise ValueError(f"floor must be a HorizontalLight, got {type(self.floor).__name__}")
        bodies = tuple(self.bodies)
        if len(bodies) > MAX_BODIES or not all(isinstance(b, BodyShape) for b in bodies):
            raise ValueError(f"bodies must be at most {MAX_BODIES} BodyShape")
        sun = _sun_direction(self.sun_direction)
        absorption = _finite_tuple(self.absorption, 3, "absorption")
        if min(absorption) < 0.0:
            raise ValueError(f"absorption must be >= 0 per metre, got {absorption}")
        n_water = _finite(self.n_water, "n_water")
        if n_water < 1.0:
            raise ValueError(f"n_water must be >= 1, got {n_water}")
        albedo = _finite_tuple(self.floor_albedo, 3, "floor_albedo")
        if not all(0.0 <= a <= 1.0 for a in albedo):
            raise ValueError(f"floor_albedo must lie in [0, 1], got {albedo}")
        z_max, z_min = float(arrays[0].max()), float(arrays[0].min())
        if not self.floor.z < min(z_min, mean_level):
            raise ValueError(f"the floor z = {self.floor.z} must lie below the water surface (lowest point "
                             f"{z_min}, mean level {mean_level})")
        _set(self, bodies=bodies, mean_level=mean_level, sun_direction=sun, absorption=absorption,
             n_water=n_water, floor_albedo=albedo, surface_periodic=bool(self.surface_periodic))

        # --- packed once for the kernel ---
        tx, ty, tz, cos_sun, _ = refract_one(sun[0], sun[1], sun[2], 0.0, 0.0, 1.0, 1.0, n_water)
        rs, rp = rs_rp(cos_sun, 1.0, n_water)
        a = np.array(absorption)
        slices = [m for b in bodies for m in b.light]
        flat, meta = _pack_maps((self.floor, *slices))
        body_slices = np.zeros((max(len(bodies), 1), 2), np.int64)
        start = 1
        for k, b in enumerate(bodies):
            body_slices[k] = (start, len(b.light))
            start += len(b.light)
        body_geo = np.zeros((max(len(bodies), 1), GEO_SIZE + 3), np.float64)   # body_row, albedo
        for k, b in enumerate(bodies):
            body_geo[k] = (*body_row(b), *b.albedo)
        vec = np.array([  # the kernel's scene constants (see _render_kernel)
            *sun, tx, ty, tz, 1.0 - 0.5 * (rs + rp), *a, *self.veiling_light_of(a), *albedo,
            *(np.array(SKY) * SKY_BRIGHTNESS), mean_level, self.floor.z, n_water, *s_origin, s_res,
            float(self.surface_periodic), z_max], np.float64)
        _set(self, _packed=(tuple(_readonly(x) for x in arrays), _readonly(flat), _readonly(meta),
                            _readonly(body_geo), _readonly(body_slices), len(bodies), _readonly(vec)), _z_max=z_max)

    @staticmethod
    def veiling_light_of(absorption) -> np.ndarray:
        """B_inf (R, G, B) for absorption a: BACKSCATTER_SCALE exp(-a BACKSCATTER_DEPTH)."""
        return BACKSCATTER_SCALE * np.exp(-np.asarray(absorption, np.float64) * BACKSCATTER_DEPTH)

    def sun_in_water(self) -> tuple[np.ndarray, float]:
        """(t0, T0): the sun's direction refracted through flat water and the air-to-water transmittance."""
        vec = self._packed[-1]
        return vec[3:6].copy(), float(vec[6])


# indices into the kernel's scene vector (UnderwaterView._packed)
_SUN, _T0DIR, _T0, _ABS, _BINF, _FLOOR_ALB, _SKY = 0, 3, 6, 7, 10, 13, 16
_MEAN, _FLOOR_Z, _NW, _SOX, _SOY, _SRES, _SPER = 19, 20, 21, 22, 23, 24, 25


@nb.njit(inline="always", **JIT)
def _cell(x, y, ox, oy, inv_res, rows, cols, periodic):
    """Bilinear stencil at (x, y) of a grid with cell centres origin + (j + 0.5) / inv_res: (inside, i0, i1, j0,
    j1, wy, wx). Periodic wraps; otherwise inside the grid's rectangle the edge cells are clamped and outside it
    inside = False."""
    fx = (x - ox) * inv_res - 0.5
    fy = (y - oy) * inv_res - 0.5
    if periodic:   # indices clamped as well: rounding (or a NaN) must never index outside
        fx -= cols * math.floor(fx * (1.0 / cols))
        fy -= rows * math.floor(fy * (1.0 / rows))
        j0 = min(max(int(fx), 0), cols - 1)
        i0 = min(max(int(fy), 0), rows - 1)
        wx = min(max(fx - j0, 0.0), 1.0)
        wy = min(max(fy - i0, 0.0), 1.0)
        j1 = j0 + 1 if j0 + 1 < cols else 0
        i1 = i0 + 1 if i0 + 1 < rows else 0
        return True, i0, i1, j0, j1, wy, wx
    if not (-0.5 <= fx <= cols - 0.5 and -0.5 <= fy <= rows - 0.5):
        return False, 0, 0, 0, 0, 0.0, 0.0
    fx = min(max(fx, 0.0), cols - 1.0)
    fy = min(max(fy, 0.0), rows - 1.0)
    j0 = int(fx)
    i0 = int(fy)
    j1 = min(j0 + 1, cols - 1)
    i1 = min(i0 + 1, rows - 1)
    return True, i0, i1, j0, j1, fy - i0, fx - j0


@nb.njit(inline="always", **JIT)
def _bilinear(a, i0, i1, j0, j1, wy, wx):
    top = (1.0 - wx) * a[i0, j0] + wx * a[i0, j1]
    bottom = (1.0 - wx) * a[i1, j0] + wx * a[i1, j1]
    return (1.0 - wy) * top + wy * bottom


@nb.njit(inline="always", **JIT)
def _map_value(flat, meta, k, x, y):
    """Bilinear relative irradiance of packed map k at (x, y); 1.0 outside a non-periodic map."""
    off = int(meta[k, 0])
    rows = int(meta[k, 1])
    cols = int(meta[k, 2])
    inside, i0, i1, j0, j1, wy, wx = _cell(x, y, meta[k, 3], meta[k, 4], meta[k, 5], rows, cols,
                                                 meta[k, 7] != 0.0)
    if not inside:
        return 1.0
    top = (1.0 - wx) * flat[off + i0 * cols + j0] + wx * flat[off + i0 * cols + j1]
    bottom = (1.0 - wx) * flat[off + i1 * cols + j0] + wx * flat[off + i1 * cols + j1]
    return (1.0 - wy) * top + wy * bottom


@nb.njit(**JIT)
def _body_light(flat, meta, start, count, x, y, z):
    """A body's relative horizontal irradiance at (x, y, z): its slices, linear in z, clamped outside."""
    if count == 0:
        return 1.0
    last = start + count - 1
    k = start
    w = 0.0                      # weight of slice k + 1
    if z >= meta[last, 6]:
        k = last
    elif z > meta[start, 6]:
        while meta[k + 1, 6] <= z:
            k += 1
        w = (z - meta[k, 6]) / (meta[k + 1, 6] - meta[k, 6])
    e = 0.0
    for m in range(2):           # one inlined lookup, run for each of the two slices (compile time)
        wm = 1.0 - w if m == 0 else w
        if wm > 0.0:
            e += wm * _map_value(flat, meta, k + m, x, y)
    return e


@nb.njit(inline="always", **JIT)
def ray_body_hit(geo, ox, oy, oz, dx, dy, dz):
    """Nearest entry distance (inf when missed or the origin is inside) and outward unit normal (world) of the ray
    o + t d with a body (a ``body_row``). The box and the cylinder are intersected in the body's frame, o' = R^T
    (o - c), d' = R^T d (slabs; the quadratic of the round side and the caps' slab), the normal returned is R n'
    (exact for an upright body: R = I adds and multiplies only zeros and ones)."""
    px, py, pz = ox - geo[1], oy - geo[2], oz - geo[3]
    if geo[0] == 0.0:   # sphere (no rotation needed)
        r = geo[4]
        b = px * dx + py * dy + pz * dz
        c = px * px + py * py + pz * pz - r * r
        disc = b * b - c
        if c <= 0.0 or disc < 0.0:
            return np.inf, 0.0, 0.0, 0.0
        t = -b - math.sqrt(disc)
        if t <= 0.0:
            return np.inf, 0.0, 0.0, 0.0
        return t, (px + t * dx) / r, (py + t * dy) / r, (pz + t * dz) / r
    # into the body's frame: R^T (o - c) and R^T d, R[i, j] = geo[7 + 3 i + j]
    lx = geo[7] * px + geo[10] * py + geo[13] * pz
    ly = geo[8] * px + geo[11] * py + geo[14] * pz
    lz = geo[9] * px + geo[12] * py + geo[15] * pz
    ex = geo[7] * dx + geo[10] * dy + geo[13] * dz
    ey = geo[8] * dx + geo[11] * dy + geo[14] * dz
    ez = geo[9] * dx + geo[12] * dy + geo[15] * dz
    t_near = -np.inf
    t_far = np.inf
    sign = 0.0
    if geo[0] == 1.0:   # box: slab test (Kay & Kajiya 1986)
        axis = 0
        for k in range(3):
            o = (lx, ly, lz)[k]
            d = (ex, ey, ez)[k]
            h = geo[4 + k]
            if d == 0.0:
                if abs(o) > h:
                    return np.inf, 0.0, 0.0, 0.0
                continue
            t1 = (-h - o) / d
            t2 = (h - o) / d
            if t1 > t2:
                t1, t2 = t2, t1
            if t1 > t_near:
                t_near = t1
                axis = k
                sign = -1.0 if d > 0.0 else 1.0
            t_far = min(t_far, t2)
        if t_near > t_far or t_near <= 0.0:
            return np.inf, 0.0, 0.0, 0.0
        return t_near, sign * geo[7 + axis], sign * geo[10 + axis], sign * geo[13 + axis]   # sign R e_axis
    # cylinder, axis x: half length geo[4], radius geo[5]; round side (y' + t e_y)^2 + (z' + t e_z)^2 = r^2
    r = geo[5]
    a = ey * ey + ez * ez
    c = ly * ly + lz * lz - r * r
    if a == 0.0:   # along the axis
        if c > 0.0:
            return np.inf, 0.0, 0.0, 0.0
    else:
        b = ly * ey + lz * ez
        disc = b * b - a * c
        if disc < 0.0:
            return np.inf, 0.0, 0.0, 0.0
        s = math.sqrt(disc)
        t_near = (-b - s) / a
        t_far = (-b + s) / a
    cap = False
    h = geo[4]
    if ex == 0.0:
        if abs(lx) > h:
            return np.inf, 0.0, 0.0, 0.0
    else:
        t1 = (-h - lx) / ex
        t2 = (h - lx) / ex
        if t1 > t2:
            t1, t2 = t2, t1
        if t1 > t_near:
            t_near = t1
            cap = True
            sign = -1.0 if ex > 0.0 else 1.0
        t_far = min(t_far, t2)
    if t_near > t_far or t_near <= 0.0:
        return np.inf, 0.0, 0.0, 0.0
    if cap:
        return t_near, sign * geo[7], sign * geo[10], sign * geo[13]
    qy = ly + t_near * ey
    qz = lz + t_near * ez
    inv = 1.0 / math.sqrt(qy * qy + qz * qz)
    qy *= inv
    qz *= inv
    return (t_near, geo[8] * qy + geo[9] * qz, geo[11] * qy + geo[12] * qz, geo[14] * qy + geo[15] * qz)


@nb.njit(**JIT)
def _window(dx, dy, dz, nx, ny, nz, n_water, sx, sy, sz, glow, glow_squarings):
    """Snell's window for the upward unit ray d meeting the surface with upward unit normal n: (T, T sky factor),
    T the water-to-air transmittance, 0 beyond the critical angle or on the back of a wave. Scalars only (a cheap
    call: keeping Fresnel out of the kernel's body keeps its compile time down)."""
    cos_i = dx * nx + dy * ny + dz * nz
    if cos_i <= 0.0 or 1.0 - cos_i * cos_i > 1.0 / (n_water * n_water):
        return 0.0, 0.0
    rs, rp = rs_rp(cos_i, n_water, 1.0)
    transmit = 1.0 - 0.5 * (rs + rp)
    if transmit <= 0.0:
        return 0.0, 0.0
    qx, qy, qz, _, _ = refract_one(dx, dy, dz, nx, ny, nz, n_water, 1.0)
    g = max(-(qx * sx + qy * sy + qz * sz), 0.0)
    for _ in range(glow_squarings):
        g *= g
    return transmit, transmit * (1.0 + glow * g)


@nb.njit(**JIT)
def _render_row(v, rot, cam, intr, sz, snx, sny, snz, flat, meta, body_geo, body_slices, n_bodies, cull, kd, ka,
                vec, max_distance, ambient, exposure, tone_lut, glow, glow_squarings, fp_iterations, want_rgb,
                out_linear, out_rgb):
    """Row v of the image (module docstring): writes out_rgb[v] (want_rgb) or out_linear[v]. A serial function
    of its own, so the parallel kernel around it stays small (numba's parfor passes compile a large loop body
    several times slower than a plain function)."""
    width = out_rgb.shape[1] if want_rgb else out_linear.shape[1]
    inv_fx, inv_fy, cx, cy = 1.0 / intr[0], 1.0 / intr[1], intr[2], intr[3]
    ox, oy, oz = cam[0], cam[1], cam[2]
    t0x, t0y, t0z = vec[_T0DIR], vec[_T0DIR + 1], vec[_T0DIR + 2]
    inv_t0z = 1.0 / abs(t0z)
    transmit0 = vec[_T0]
    mean_level = vec[_MEAN]
    floor_z = vec[_FLOOR_Z]
    n_water = vec[_NW]
    s_rows, s_cols = sz.shape
    s_ox, s_oy, s_inv, s_per = vec[_SOX], vec[_SOY], 1.0 / vec[_SRES], vec[_SPER] != 0.0
    far = 2.0 * max_distance   # surface distances are capped here (bounded lookup coordinates)
    lut_top = tone_lut.size - 1.0
    lut_scale = exposure * lut_top
    a0, a1, a2 = vec[_ABS], vec[_ABS + 1], vec[_ABS + 2]
    b0, b1, b2 = vec[_BINF], vec[_BINF + 1], vec[_BINF + 2]
    ay = (v - cy) * inv_fy
    rx = rot[0, 1] * ay + rot[0, 2]
    ry = rot[1, 1] * ay + rot[1, 2]
    rz = rot[2, 1] * ay + rot[2, 2]
    # pass 1: the row's unit ray directions and the surface's first guess (the mean plane) for the up-rays
    ray = np.empty((5, width))   # dx, dy, dz, 1 / dz, surface distance t
    up = np.empty(width, np.int64)
    n_up = 0
    for u in range(width):
        ax = (u - cx) * inv_fx
        dx = rot[0, 0] * ax + rx
        dy = rot[1, 0] * ax + ry
        dz = rot[2, 0] * ax + rz
        inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
        ray[0, u] = dx * inv
        ray[1, u] = dy * inv
        ray[2, u] = dz * inv
        if dz > 0.0:
            ray[3, u] = 1.0 / (dz * inv)
            ray[4, u] = min((mean_level - oz) * ray[3, u], far)
            up[n_up] = u
            n_up += 1
    # pass 2: fixed-point steps t <- (h(o + t d) - o_z) / d_z, one step for all up-rays of the row at a time
    # (independent rays, so the lookups overlap instead of forming one long latency chain per pixel)
    for _ in range(fp_iterations):
        for k in range(n_up):
            u = up[k]
            t = ray[4, u]
            inside, i0, i1, j0, j1, wy, wx = _cell(ox + t * ray[0, u], oy + t * ray[1, u], s_ox, s_oy, s_inv,
                                                   s_rows, s_cols, s_per)
            h = _bilinear(sz, i0, i1, j0, j1, wy, wx) if inside else mean_level
            ray[4, u] = min(max((h - oz) * ray[3, u], 0.0), far)
    # pass 3: nearest hit and its radiance
    for u in range(width):
        dx, dy, dz = ray[0, u], ray[1, u], ray[2, u]
        # nearest hit: 0 nothing, 1 floor, 2 body, 3 surface
        t_hit = max_distance
        what = 0
        nx = ny = 0.0
        nz = 1.0
        body = 0
        if dz < 0.0:
            t = (floor_z - oz) / dz
            if t < t_hit:
                t_hit = t
                what = 1
        for b in range(n_bodies):
            cb = cull[b, 0] * dx + cull[b, 1] * dy + cull[b, 2] * dz
            if cull[b, 3] > 0.0 and (cb >= 0.0 or cb * cb < cull[b, 3]):
                continue   # misses the body's bounding sphere (the camera is outside it)
            t, bx, by, bz = ray_body_hit(body_geo[b], ox, oy, oz, dx, dy, dz)
            if t < t_hit:
                t_hit = t
                what = 2
                body = b
                nx, ny, nz = bx, by, bz
        if dz > 0.0 and ray[4, u] < t_hit:
            t_hit = ray[4, u]
            what = 3
        # object radiance l0..l2 (what == 0 and TIR: the veiling light itself, nothing to attenuate)
        l0, l1, l2 = b0, b1, b2
        attenuate = what != 0
        if what == 3:
            inside, i0, i1, j0, j1, wy, wx = _cell(ox + t_hit * dx, oy + t_hit * dy, s_ox, s_oy, s_inv,
                                                   s_rows, s_cols, s_per)
            if inside:
                nx = _bilinear(snx, i0, i1, j0, j1, wy, wx)
                ny = _bilinear(sny, i0, i1, j0, j1, wy, wx)
                nz = _bilinear(snz, i0, i1, j0, j1, wy, wx)
                inv = 1.0 / math.sqrt(nx * nx + ny * ny + nz * nz)
                nx *= inv
                ny *= inv
                nz *= inv
            transmit, sky = _window(dx, dy, dz, nx, ny, nz, n_water, vec[_SUN], vec[_SUN + 1], vec[_SUN + 2],
                                    glow, glow_squarings)
            if transmit == 0.0:   # total internal reflection: the veiling light, nothing to attenuate
                attenuate = False
            else:
                l0 = sky * vec[_SKY] + (1.0 - transmit) * b0
                l1 = sky * vec[_SKY + 1] + (1.0 - transmit) * b1
                l2 = sky * vec[_SKY + 2] + (1.0 - transmit) * b2
        elif what == 1:
            light = _map_value(flat, meta, 0, ox + t_hit * dx, oy + t_hit * dy)
            l0 = light * kd[0] + ka[0]
            l1 = light * kd[1] + ka[1]
            l2 = light * kd[2] + ka[2]
        elif what == 2:
            px = ox + t_hit * dx
            py = oy + t_hit * dy
            pz = oz + t_hit * dz
            light = _body_light(flat, meta, body_slices[body, 0], body_slices[body, 1], px, py, pz)
            direct = light * max(-(t0x * nx + t0y * ny + t0z * nz), 0.0) * inv_t0z
            depth = max(mean_level - pz, 0.0)
            e = transmit0 * body_geo[body, GEO_SIZE]
            l0 = e * (direct * math.exp(-a0 * depth * inv_t0z) + ambient * math.exp(-a0 * depth))
            e = transmit0 * body_geo[body, GEO_SIZE + 1]
            l1 = e * (direct * math.exp(-a1 * depth * inv_t0z) + ambient * math.exp(-a1 * depth))
            e = transmit0 * body_geo[body, GEO_SIZE + 2]
            l2 = e * (direct * math.exp(-a2 * depth * inv_t0z) + ambient * math.exp(-a2 * depth))
        if attenuate:   # Beer-Lambert along the view ray plus backscatter toward the veiling light
            e = math.exp(-a0 * t_hit)
            l0 = l0 * e + b0 * (1.0 - e)
            e = math.exp(-a1 * t_hit)
            l1 = l1 * e + b1 * (1.0 - e)
            e = math.exp(-a2 * t_hit)
            l2 = l2 * e + b2 * (1.0 - e)
        if want_rgb:
            out_rgb[v, u, 0] = tone_lut[int(min(max(lut_scale * l0, 0.0), lut_top) + 0.5)]
            out_rgb[v, u, 1] = tone_lut[int(min(max(lut_scale * l1, 0.0), lut_top) + 0.5)]
            out_rgb[v, u, 2] = tone_lut[int(min(max(lut_scale * l2, 0.0), lut_top) + 0.5)]
        else:
            out_linear[v, u, 0] = l0
            out_linear[v, u, 1] = l1
            out_linear[v, u, 2] = l2


@nb.njit(parallel=True, **JIT)
def _render_kernel(rot, cam, intr, rows_order, sz, snx, sny, snz, flat, meta, body_geo, body_slices, n_bodies,
                   vec, max_distance, ambient, exposure, tone_lut, glow, glow_squarings, fp_iterations,
                   want_rgb, out_linear, out_rgb):
    """One ray per pixel (module docstring), rows in parallel. vec: the scene constants (UnderwaterView._packed,
    indices _SUN...); rows_order: the order rows are handed to the threads in. Writes out_rgb (want_rgb) or
    out_linear."""
    height = out_rgb.shape[0] if want_rgb else out_linear.shape[0]
    t0z = vec[_T0DIR + 2]
    inv_t0z = 1.0 / abs(t0z)
    # the floor's light, less its map: L_obj = E_h kd + ka per channel (one depth for the whole plane)
    floor_depth = max(vec[_MEAN] - vec[_FLOOR_Z], 0.0)
    kd = np.empty(3)
    ka = np.empty(3)
    for c in range(3):
        a = vec[_ABS + c]
        kd[c] = vec[_FLOOR_ALB + c] * vec[_T0] * (-t0z) * inv_t0z * math.exp(-a * floor_depth * inv_t0z)
        ka[c] = vec[_FLOOR_ALB + c] * vec[_T0] * ambient * math.exp(-a * floor_depth)
    # bounding spheres of the bodies from the camera: o - c and |o - c|^2 - R^2 (the per-pixel test is one dot)
    cull = np.empty((n_bodies, 4))
    for b in range(n_bodies):
        for k in range(3):
            cull[b, k] = cam[k] - body_geo[b, 1 + k]
        # bounding radius^2: sphere r^2, box |h|^2, cylinder (L/2)^2 + r^2 (rotation-invariant)
        r2 = body_geo[b, 4] ** 2
        if body_geo[b, 0] != 0.0:
            r2 += body_geo[b, 5] ** 2
        if body_geo[b, 0] == 1.0:
            r2 += body_geo[b, 6] ** 2
        cull[b, 3] = cull[b, 0] ** 2 + cull[b, 1] ** 2 + cull[b, 2] ** 2 - r2 * (1.0 + 1e-9)
    for r in nb.prange(height):
        _render_row(rows_order[r], rot, cam, intr, sz, snx, sny, snz, flat, meta, body_geo, body_slices, n_bodies,
                    cull, kd, ka, vec, max_distance, ambient, exposure, tone_lut, glow, glow_squarings,
                    fp_iterations, want_rgb, out_linear, out_rgb)


def render(camera: PinholeCamera, view: UnderwaterView, linear: bool = False) -> np.ndarray:
    """The camera's image of the view: uint8 (height, width, 3) rgb8 (row v, column u: the ROS image layout), or
    with ``linear`` the float32 linear radiance before the tone map (module docstring). Raises ValueError for a
    camera that is not under water: above the surface's highest point or not above the floor. A camera above the
    local surface but below a crest elsewhere (in a trough's air) is rendered as if under water (surface
    distances are clamped at 0)."""
    if not isinstance(camera, PinholeCamera):
        raise ValueError(f"camera must be a PinholeCamera, got {type(camera).__name__}")
    if not isinstance(view, UnderwaterView):
        raise ValueError(f"view must be an UnderwaterView, got {type(view).__name__}")
    cam = np.array(camera.position, np.float64)
    if not cam[2] < view._z_max:
        raise ValueError(f"the camera (z = {cam[2]}) must be under water, below the surface's highest point "
                         f"z = {view._z_max}")
    if not cam[2] > view.floor.z:
        raise ValueError(f"the camera (z = {cam[2]}) must be above the floor z = {view.floor.z}")
    arrays, flat, meta, body_geo, body_slices, n_bodies, vec = view._packed
    h, w = camera.height, camera.width
    if linear:
        out_linear, out_rgb = np.empty((h, w, 3), np.float32), np.empty((1, 1, 3), np.uint8)
    else:
        out_linear, out_rgb = np.empty((1, 1, 3), np.float32), np.empty((h, w, 3), np.uint8)
    # rows in golden-ratio order: numba splits the prange into contiguous blocks, one per thread, and the rows that
    # see the surface (TIR tests, Fresnel, refraction) cost ~3x those that see the floor; this spreads each
    # thread's rows over the whole image
    order = np.argsort((np.arange(h) * 0.6180339887498949) % 1.0, kind="stable")
    _render_kernel(_readonly(camera.world_from_optical()), _readonly(cam), _readonly(np.array(camera.intrinsics())),
                   _readonly(order), *arrays, flat, meta,
                   body_geo, body_slices, n_bodies, vec, MAX_DISTANCE, AMBIENT, EXPOSURE, TONE_LUT, SUN_GLOW,
                   SUN_GLOW_SQUARINGS, FIXED_POINT_ITERATIONS, not linear, out_linear, out_rgb)
    return out_linear if linear else out_rgb
