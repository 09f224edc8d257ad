"""A ripple layer over a procedural ocean: an open (absorbing-edged) HeightField whose cells are the ocean grid's
cells in a square region around the patch centre, so disturbances make local waves on the ocean.

The ocean stays a closed-form function of time; the ripples are simulated in their own time (a clock offset,
like the pool's) and added on top: height z + r, normal of the sum of both surfaces' slopes, vertical velocity
v_ocean + v_ripple (superposition of linear waves). Outside the region, and at times other than the ripples'
current state, the ocean is returned unchanged.
"""
from __future__ import annotations

import math
import threading

import numpy as np

from water_sim.scene_clock import SceneClock
from water_sim.surfaces.base import PatchGeometry, SurfaceGrid, SurfaceSample, WaterSurface, validate_points
from water_sim.surfaces.heightfield import HeightField

RIPPLE_DAMPING = 0.2
"""1/s: ripples fade in ~5 s besides leaving through the absorbing edges (small waves on a real sea are damped
much faster than the swell by breaking and wind; a game-like default)."""


class RippleLayer:
    def __init__(self, ocean: PatchGeometry, extent: float, depth: float, damping: float = RIPPLE_DAMPING):
        extent = float(extent)
        if not (math.isfinite(extent) and extent > 0.0):
            raise ValueError(f"ripple extent must be > 0 m, got {extent}")
        res = ocean.resolution
        rows, cols = ocean.shape
        n = int(round(extent / res))
        if not (3 <= n <= min(rows, cols)):
            raise ValueError(f"ripple extent {extent} m must span 3 to {min(rows, cols)} ocean cells of {res:g} m")
        self.offset = ((rows - n) // 2, (cols - n) // 2)   # (row, col) of the region's first ocean cell
        origin = (ocean.origin[0] + self.offset[1] * res, ocean.origin[1] + self.offset[0] * res)
        self.field = HeightField(n * res, n * res, res, depth, origin=origin, damping=damping, boundary="absorb")
        self.lock = threading.Lock()
        self.clock = SceneClock()
        self.displaced: dict[int, tuple[int, int, np.ndarray]] = {}   # body id -> coupling state (couple_bodies)

    @property
    def geometry(self) -> PatchGeometry:
        return self.field.geometry

    def state_time(self) -> float | None:
        """Clock time of the ripples' current state (None before their first step)."""
        return None if self.clock.start is None else self.clock.clock_time(self.field.t)

    def advance(self, now: float, running: bool) -> None:
        """Step the ripples to clock time ``now`` (their time 0 is the first call); not while paused (the caller
        resumes ``clock`` after a pause)."""
        with self.lock:
            target = self.clock.target(now)
            if running and target > self.field.t:
                self.field.advance_to(target)

    def disturb(self, x: float, y: float, radius: float, strength: float) -> None:
        with self.lock:
            self.field.disturb(x, y, radius, strength)

    def add_to_height_map(self, height: np.ndarray) -> np.ndarray:
        """The ocean's height map plus the ripples (a new array)."""
        out = height.copy()
        r, c = self.offset
        n = self.field.geometry.shape[0]
        with self.lock:
            out[r:r + n, c:c + n] += self.field.height
        return out

    def add_to_grid(self, grid: SurfaceGrid) -> SurfaceGrid:
        """The ocean's frame plus the ripples at each node's cell: z + r, normals tilted by the ripple slopes."""
        r, c = self.offset
        n = self.field.geometry.shape[0]
        with self.lock:
            ripple = self.field.height.astype(np.float32)
        res = self.field.geometry.resolution
        ry, rx = np.gradient(ripple, res)
        block = np.stack([grid.x, grid.y, grid.z, grid.normal_x, grid.normal_y, grid.normal_z, grid.jacobian])
        region = (slice(None), slice(r, r + n), slice(c, c + n))
        x, y, z, nx, ny, nz, jac = block[region]
        z += ripple
        nx[:], ny[:], nz[:] = _tilted(nx, ny, nz, rx, ry)
        block.flags.writeable = False
        x, y, z, nx, ny, nz, jac = block
        return SurfaceGrid(t=grid.t, origin=grid.origin, resolution=grid.resolution, x=x, y=y, z=z,
                           normal_x=nx, normal_y=ny, normal_z=nz, jacobian=jac)

    def add_to_sample(self, sample: SurfaceSample, x: np.ndarray, y: np.ndarray) -> SurfaceSample:
        """Ripples added to an ocean sample at (x, y) (points outside the region unchanged)."""
        inside = self.field.contains(x, y)
        if not inside.any():
            return sample
        with self.lock:
            z, zx, zy, w = self.field.bilinear(x[inside], y[inside])
        height = sample.z.copy()
        normal = sample.normal.copy()
        velocity = sample.velocity.copy()
        height[inside] += z
        n = normal[inside]
        normal[inside] = np.stack(_tilted(n[:, 0], n[:, 1], n[:, 2], zx, zy), axis=-1)
        velocity[inside, 2] += w
        return SurfaceSample(z=height, normal=normal, velocity=velocity)


class RippledOcean(WaterSurface):
    """The ocean with its ripples, as one WaterSurface (what floating bodies on the ocean feel)."""

    def __init__(self, ocean: WaterSurface, ripples: RippleLayer):
        self.ocean = ocean
        self.ripples = ripples

    @property
    def geometry(self) -> PatchGeometry:
        return self.ocean.geometry

    def grid(self, t: float) -> SurfaceGrid:
        return self.ripples.add_to_grid(self.ocean.grid(t))

    def sample(self, x, y, t: float) -> SurfaceSample:
        x, y = validate_points(x, y)
        return self.ripples.add_to_sample(self.ocean.sample(x, y, t), x, y)


def couple_bodies(ripples: RippleLayer, bodies, ocean: WaterSurface) -> None:
    """Bodies on the ocean make ripples: the change (since the last call) of each body's volume below the ocean
    surface moves water out of its columns into the ring around them (HeightField.apply_volume_change, volume
    conserved), as bodies in the pool do below its mean level. ``bodies``: a BodySystem on the (rippled) ocean."""
    seen = set()
    rows, cols = ripples.field.geometry.shape
    r_off, c_off = ripples.offset
    for body_id, body in bodies.bodies.items():
        seen.add(body_id)
        i0, j0, new = bodies.displaced_below(body, ocean)
        i0, j0 = i0 - r_off, j0 - c_off            # ocean cells -> ripple cells
        old_i0, old_j0, old = ripples.displaced.get(body_id, (i0, j0, np.zeros((0, 0))))
        ripples.displaced[body_id] = (i0, j0, new)
        r0, c0 = max(min(i0, old_i0), 0), max(min(j0, old_j0), 0)
        r1 = min(max(i0 + new.shape[0], old_i0 + old.shape[0]), rows)
        c1 = min(max(j0 + new.shape[1], old_j0 + old.shape[1]), cols)
        if r1 <= r0 or c1 <= c0:
            continue                                # outside the ripple region
        delta = np.zeros((r1 - r0, c1 - c0))
        for sign, (a, b, heights) in ((1.0, (i0, j0, new)), (-1.0, (old_i0, old_j0, old))):
            window = delta[max(a - r0, 0):max(min(a + heights.shape[0], r1) - r0, 0),
                           max(b - c0, 0):max(min(b + heights.shape[1], c1) - c0, 0)]
            window += sign * heights[max(r0 - a, 0):max(r0 - a, 0) + window.shape[0],
                                     max(c0 - b, 0):max(c0 - b, 0) + window.shape[1]]
        if np.any(delta != 0.0):
            with ripples.lock:
                ripples.field.apply_volume_change(delta, (r0, c0), delta != 0.0)
    for body_id in [i for i in ripples.displaced if i not in seen]:
        del ripples.displaced[body_id]


def _tilted(nx, ny, nz, slope_x, slope_y):
    """Unit normal of a surface whose slopes are those of (nx, ny, nz) plus (slope_x, slope_y):
    n ~ (-s_x, -s_y, 1), and the ocean normal gives s = -(nx, ny) / nz (nz > 0: oriented upward)."""
    nz = np.maximum(nz, 1e-6)   # a vertical ocean normal (J = 0 exactly) would divide by zero
    gx = nx / nz - slope_x
    gy = ny / nz - slope_y
    inv = 1.0 / np.sqrt(gx * gx + gy * gy + 1.0)
    return gx * inv, gy * inv, inv
