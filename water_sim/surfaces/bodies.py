"""Floating rigid bodies (spheres and axis-aligned boxes) on a water surface, two-way coupled with a HeightField.

Per step and body (Mueller-Fischer, GDC 2008, "object coupling"; docs/references.md, section Floating bodies):
- the water height above every footprint column (cell centres of the surface's grid; a HeightField's own columns,
  any other WaterSurface through ``sample``), and the body's submerged height per column: box
  clamp(water - bottom, 0, lz) weighted by the cell's covered area fraction, sphere the part of the vertical chord
  through the column centre below the water;
- submerged volume V = sum(h dx^2), buoyancy rho g V up (Archimedes), gravity, and drag on the velocity relative
  to the water: quadratic 0.5 rho Cd A |u_rel| u_rel per axis on the submerged frontal area (Cd = 1, the order of a
  bluff body's drag coefficient at high Reynolds number) plus a linear heave damping 2 zeta sqrt(k m),
  k = rho g A_waterplane (the columns the surface crosses), zeta = 0.1: a stand-in for wave-radiation damping,
  which for floating boxes and spheres is of the order of 10% of critical; on a non-interactive surface it is
  the only energy loss, on a HeightField the radiated waves add to it;
- symplectic Euler with the surface's step (drag implicit, so it is stable for any drag); bodies whose hydrostatic
  frequency omega = sqrt(k / m) is too fast for the step are sub-stepped against the same water sample;
- two-way coupling (HeightField only): the change since the previous step of the body's volume per column below
  the pool's mean level is passed to ``HeightField.apply_volume_change``, which lowers those columns and raises the
  ring around them (volume conserved). Measuring it against the mean level, not the live surface (as Wallace's
  WebGL Water does with its sphere), keeps the coupling from feeding on itself: the columns under a resting body
  refill and the body then sees the true water level.

Simplifications: no rotation (boxes stay axis-aligned, no torques), no added mass, buoyancy vertical only (no
horizontal Froude-Krylov force from surface slopes, so on a height field, whose water has no horizontal velocity,
bodies do not drift), bodies neither collide with each other nor share water where their footprints overlap.
Contacts are inelastic: the floor z = -depth is a resting contact (a body reaching it stops there, its downward
velocity zeroed) and a pool's walls stop a body's footprint at the wall.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from water_sim.constants import GRAVITY, WATER_DENSITY
from water_sim.scene_clock import check_not_before, steps_at
from water_sim.surfaces.base import MAX_COORDINATE, WaterSurface, validate_time
from water_sim.surfaces.heightfield import MAX_STEPS_PER_CALL, HeightField

SHAPES = ("sphere", "box")
DENSITY_RANGE = (1.0, 20000.0)   # kg/m^3: lighter than a foam, heavier than tungsten is refused
DRAG_COEFFICIENT = 1.0
HEAVE_DAMPING_RATIO = 0.1
DEFAULT_TIME_STEP = 0.01         # s, bodies on a surface without its own step (procedural oceans)
MAX_OMEGA_DT = 0.5               # omega dt per body sub-step: symplectic Euler is stable below 2, accurate below ~0.5
MAX_SUBSTEPS = 64
FOOTPRINT_COLUMNS = 8            # columns across a body on a surface without its own columns (see footprint)
MIN_BODY_SIZE = 0.01
"""m: the smallest radius or edge. Below about a centimetre surface tension (capillary length of water 2.7 mm),
which this hydrostatic model leaves out, carries a body; and its mass (rho V) would go to zero."""
MAX_BODY_SPEED = 100.0           # m/s: a spawn velocity above this is refused (fast boats reach ~40 m/s)
MAX_BODY_HEIGHT = 1e4            # m: |z| of a spawned body's centre
MAX_FOOTPRINT_COLUMNS = 128 * 128
"""Columns under one body: each body step samples the surface there, so an extreme aspect ratio (a 1000 m x 1 cm
box, whose footprint cells follow its short side) is refused rather than sampling millions of points a step."""
MAX_TOTAL_FOOTPRINT_COLUMNS = 2 * MAX_FOOTPRINT_COLUMNS
"""Columns under all bodies of one system: what one body step samples (~20 ms on a 256^2 FFT ocean here), so many
bodies cannot slow the frames without bound either."""


@dataclass
class RigidBody:
    """A sphere (size = (radius,)) or an axis-aligned box (size = full edge lengths (lx, ly, lz)); SI units."""
    name: str
    shape: str
    size: np.ndarray
    density: float
    position: np.ndarray
    velocity: np.ndarray
    _displaced: tuple = field(default=None, repr=False)   # (row, col, array): coupling volume per column last step

    @property
    def volume(self) -> float:
        if self.shape == "sphere":
            return 4.0 / 3.0 * math.pi * float(self.size[0]) ** 3
        return float(np.prod(self.size))

    @property
    def mass(self) -> float:
        return self.density * self.volume

    @property
    def half_extent(self) -> tuple[float, float, float]:
        if self.shape == "sphere":
            r = float(self.size[0])
            return r, r, r
        lx, ly, lz = (float(s) for s in self.size)
        return 0.5 * lx, 0.5 * ly, 0.5 * lz

    @property
    def bottom(self) -> float:
        return float(self.position[2]) - self.half_extent[2]


@dataclass(frozen=True)
class Footprint:
    """Columns under a body: a window of the surface grid (rows i0.., cols j0..), cell centres xs/ys, the covered
    area fraction w per column, and (spheres) the half chord length per column."""
    i0: int
    j0: int
    xs: np.ndarray
    ys: np.ndarray
    weight: np.ndarray
    half_chord: np.ndarray | None
    cell: float        # column spacing (m)


def _finite_vector(name: str, value, n: int) -> np.ndarray:
    value = np.array(value, dtype=np.float64).ravel()
    if value.shape != (n,) or not np.isfinite(value).all():
        raise ValueError(f"{name} must be {n} finite numbers, got {value}")
    return value


def _overlap(centres: np.ndarray, half_cell: float, lo: float, hi: float) -> np.ndarray:
    """Fraction of each cell [c - half_cell, c + half_cell] inside [lo, hi]."""
    return np.clip((np.minimum(centres + half_cell, hi) - np.maximum(centres - half_cell, lo)) / (2 * half_cell),
                   0.0, 1.0)


class BodySystem:
    """Bodies floating on ``surface``. On a HeightField the system owns time: ``advance_to`` sub-steps water and
    bodies together with the height field's step (advance the water only through here). On any other
    WaterSurface the bodies just float on it (no coupling), stepped with ``time_step`` (default 0.01 s)."""

    def __init__(self, surface: WaterSurface, time_step: float | None = None, floor_depth: float | None = None,
                 drag_coefficient: float = DRAG_COEFFICIENT, heave_damping_ratio: float = HEAVE_DAMPING_RATIO,
                 surface_time_origin: float = 0.0):
        if not isinstance(surface, WaterSurface):
            raise ValueError(f"surface must be a WaterSurface, got {type(surface).__name__}")
        self.surface = surface
        self.coupled = isinstance(surface, HeightField)
        if self.coupled:
            if time_step is not None and float(time_step) != surface.time_step:
                raise ValueError("bodies on a HeightField use its time_step")
            dt = surface.time_step
        else:
            dt = DEFAULT_TIME_STEP if time_step is None else float(time_step)
        if not (math.isfinite(dt) and 0.0 < dt <= 1.0):
            raise ValueError(f"time_step must be in (0, 1] s, got {dt}")
        depth = floor_depth if floor_depth is not None else getattr(surface, "depth", math.inf)
        depth = float(depth)
        if not depth > 0.0:
            raise ValueError(f"floor_depth must be > 0 (inf: no floor), got {depth}")
        for name, value in (("drag_coefficient", drag_coefficient), ("heave_damping_ratio", heave_damping_ratio)):
            if not (math.isfinite(float(value)) and float(value) >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        self.time_step = dt
        self.floor = -depth
        self.drag_coefficient = float(drag_coefficient)
        self.heave_damping_ratio = float(heave_damping_ratio)
        self._bodies: dict[int, RigidBody] = {}
        self._ids = itertools.count(1)
        self._steps = surface.steps_taken if self.coupled else 0
        self._t = surface.t if self.coupled else 0.0
        # A procedural surface is a function of absolute time (e.g. the ROS clock): the bodies' time 0 is its
        # ``surface_time_origin``.
        self._surface_time_origin = validate_time(surface_time_origin)

    # --- bodies ---------------------------------------------------------------------------------------

    @property
    def bodies(self) -> dict[int, RigidBody]:
        """The live bodies by id (a new dict; the bodies themselves are the live objects)."""
        return dict(self._bodies)

    def spawn(self, shape: str, size, density: float, position, velocity=(0.0, 0.0, 0.0), name: str = "") -> int:
        """Add a body; returns its id. Refuses unknown shapes, sizes below MIN_BODY_SIZE (on a pool: narrower than
        one of its cells) or wider than the patch, density outside DENSITY_RANGE, non-finite or out-of-patch
        poses, speeds above MAX_BODY_SPEED, footprints above MAX_FOOTPRINT_COLUMNS and bodies below the floor."""
        if shape not in SHAPES:
            raise ValueError(f"shape must be one of {SHAPES}, got {shape!r}")
        size = _finite_vector("size", size, 1 if shape == "sphere" else 3)
        if (size < MIN_BODY_SIZE).any():
            raise ValueError(f"sizes must be >= {MIN_BODY_SIZE} m (below that surface tension, which the model "
                             f"leaves out, carries a body), got {size.tolist()}")
        density = float(density)
        if not (DENSITY_RANGE[0] <= density <= DENSITY_RANGE[1]):
            raise ValueError(f"density must be in {list(DENSITY_RANGE)} kg/m^3, got {density}")
        position = _finite_vector("position", position, 3)
        velocity = _finite_vector("velocity", velocity, 3)
        if max(abs(position[0]), abs(position[1])) > MAX_COORDINATE or abs(position[2]) > MAX_BODY_HEIGHT:
            raise ValueError(f"position must lie within |x|, |y| <= {MAX_COORDINATE:g} m and |z| <= "
                             f"{MAX_BODY_HEIGHT:g} m, got {position.tolist()}")
        speed = math.hypot(*velocity)   # no overflow for any finite components
        if speed > MAX_BODY_SPEED:
            raise ValueError(f"speed must be <= {MAX_BODY_SPEED:g} m/s, got {speed:g}")
        body = RigidBody(str(name), shape, size, density, position, velocity)
        geometry = self.surface.geometry
        if max(body.half_extent[:2]) * 2.0 > min(geometry.size):
            raise ValueError(f"body ({size.tolist()}) is larger than the surface patch {geometry.size}")
        if self.coupled and min(body.half_extent[:2]) * 2.0 < geometry.resolution:
            raise ValueError(f"body ({size.tolist()}) is narrower than one cell of the pool "
                             f"({geometry.resolution:g} m): its buoyancy could not be resolved")
        columns = self.footprint_columns(body)
        if columns > MAX_FOOTPRINT_COLUMNS:
            raise ValueError(f"body ({size.tolist()}) would need {columns} footprint columns > "
                             f"{MAX_FOOTPRINT_COLUMNS} (its aspect ratio is too extreme)")
        total = columns + sum(self.footprint_columns(other) for other in self._bodies.values())
        if total > MAX_TOTAL_FOOTPRINT_COLUMNS:
            raise ValueError(f"the bodies on this surface would need {total} footprint columns > "
                             f"{MAX_TOTAL_FOOTPRINT_COLUMNS} (each body step samples them all); remove some")
        if self.coupled and not self.surface.contains(position[0], position[1]):
            raise ValueError(f"body centre ({position[0]}, {position[1]}) lies outside the pool")
        if body.bottom < self.floor:
            raise ValueError(f"body bottom {body.bottom} m lies below the floor {self.floor} m")
        if self.coupled:
            # Spawned in place: the water has already made room (its columns under the body are at the level it
            # would refill them to), so only later changes of the displacement make waves.
            fp = self.footprint(body)
            level = np.full(fp.weight.shape, self.surface.mean_level)
            body._displaced = (fp.i0, fp.j0, self.submerged_heights(body, fp, level).astype(np.float32))
        body_id = next(self._ids)
        self._bodies[body_id] = body
        return body_id

    def remove(self, body_id: int) -> RigidBody:
        """Remove a body; returns it. The water is left as it is: any hole the body still holds open refills by
        itself through the wave equation (the coupling only ever moved water, see _couple)."""
        if body_id not in self._bodies:
            raise ValueError(f"no body with id {body_id}")
        return self._bodies.pop(body_id)

    # --- geometry ---------------------------------------------------------------------------------------

    def _footprint_cell(self, body: RigidBody) -> float:
        res = self.surface.geometry.resolution
        return res if self.coupled else min(res, 2.0 * min(body.half_extent[:2]) / FOOTPRINT_COLUMNS)

    def footprint_columns(self, body: RigidBody) -> int:
        """How many columns the body's footprint has (before it is allocated)."""
        res = self._footprint_cell(body)
        hx, hy, _ = body.half_extent
        return (math.ceil(2.0 * hx / res) + 1) * (math.ceil(2.0 * hy / res) + 1)

    def footprint(self, body: RigidBody, cell: float | None = None) -> Footprint:
        """The columns under the body. On a HeightField its own cells; on other surfaces (sampled anywhere)
        columns of ``cell`` metres, by default the surface's cells refined so that the body spans at least
        FOOTPRINT_COLUMNS of them (a 1 m buoy on a 1 m ocean grid would otherwise be seen by one column)."""
        geometry = self.surface.geometry
        res = self._footprint_cell(body) if cell is None else float(cell)
        ox, oy = geometry.origin
        hx, hy, _ = body.half_extent
        x, y = float(body.position[0]), float(body.position[1])
        j0 = int(math.floor((x - hx - ox) / res))
        j1 = int(math.ceil((x + hx - ox) / res))
        i0 = int(math.floor((y - hy - oy) / res))
        i1 = int(math.ceil((y + hy - oy) / res))
        if self.coupled:   # the pool ends at its walls
            ny, nx = geometry.shape
            j0, j1, i0, i1 = max(j0, 0), min(j1, nx), max(i0, 0), min(i1, ny)
            j1, i1 = max(j1, j0), max(i1, i0)
        xs = ox + (np.arange(j0, j1) + 0.5) * res
        ys = oy + (np.arange(i0, i1) + 0.5) * res
        if body.shape == "box":
            weight = _overlap(ys, 0.5 * res, y - hy, y + hy)[:, None] * _overlap(xs, 0.5 * res, x - hx, x + hx)
            return Footprint(i0, j0, xs, ys, weight, None, res)
        r2 = (xs[None, :] - x) ** 2 + (ys[:, None] - y) ** 2
        chord2 = hx * hx - r2
        return Footprint(i0, j0, xs, ys, (chord2 > 0.0).astype(np.float64), np.sqrt(np.maximum(chord2, 0.0)),
                         res)

    def _column_extent(self, body: RigidBody, fp: Footprint, z: float):
        """(bottom, height) of the body per footprint column with its centre at height z."""
        if fp.half_chord is None:
            hz = body.half_extent[2]
            return z - hz, 2.0 * hz
        return z - fp.half_chord, 2.0 * fp.half_chord

    def submerged_heights(self, body: RigidBody, fp: Footprint, water: np.ndarray, z: float | None = None):
        """Submerged height per footprint column (m, already weighted by the covered area fraction)."""
        bottom, height = self._column_extent(body, fp, float(body.position[2]) if z is None else z)
        return np.clip(water - bottom, 0.0, height) * fp.weight

    def _water(self, fp: Footprint):
        """Water height and vertical water velocity above the footprint columns, float64 (rows, cols)."""
        shape = (fp.ys.size, fp.xs.size)
        if shape[0] == 0 or shape[1] == 0:
            return np.full(shape, -math.inf), np.zeros(shape), np.zeros((3,))
        if self.coupled:
            # The cell centres are the height field's nodes: sample() there is exactly u and v.
            rows = slice(fp.i0, fp.i0 + shape[0])
            cols = slice(fp.j0, fp.j0 + shape[1])
            return (self.surface.height[rows, cols].astype(np.float64),
                    self.surface.velocity[rows, cols].astype(np.float64), None)
        gx, gy = np.meshgrid(fp.xs, fp.ys)
        s = self.surface.sample(gx, gy, self._surface_time_origin + self._t)
        return s.z.reshape(shape), s.velocity[:, 2].reshape(shape), s.velocity

    # --- dynamics ---------------------------------------------------------------------------------------

    def _advance_body(self, body: RigidBody):
        """One step of one body; returns the new (position, velocity) without changing the body."""
        dt = self.time_step
        fp = self.footprint(body)
        res2 = fp.cell ** 2
        water, water_w, water_vel = self._water(fp)
        m = body.mass
        pos = body.position.copy()
        vel = body.velocity.copy()
        hx, hy, hz = body.half_extent
        cell_area = fp.weight * res2
        # Hydrostatic stiffness bound k <= rho g (footprint area): sub-step if omega dt is too large.
        omega = math.sqrt(WATER_DENSITY * GRAVITY * max(float(cell_area.sum()), 1e-12) / m)
        n_sub = min(MAX_SUBSTEPS, max(1, int(math.ceil(omega * dt / MAX_OMEGA_DT))))
        h_dt = dt / n_sub
        for _ in range(n_sub):
            sub = self.submerged_heights(body, fp, water, pos[2])
            volume = float(sub.sum()) * res2
            wet = sub > 0.0
            wet_area = float(cell_area[wet].sum())
            # Waterplane: the columns the surface crosses (a submerged body has none, and no heave stiffness).
            _, height = self._column_extent(body, fp, pos[2])
            waterplane = float(cell_area[wet & (sub < height * fp.weight * (1.0 - 1e-9))].sum())
            # Water velocity: the submerged-volume-weighted mean over the footprint.
            water_vel_mean = np.zeros(3)
            if volume > 0.0:
                if water_vel is None:
                    water_vel_mean[2] = float((water_w * sub).sum()) * res2 / volume
                else:
                    water_vel_mean = (water_vel * sub.reshape(-1, 1)).sum(axis=0) * res2 / volume
                # The surface's vertical velocity falls to 0 at the floor: linearly in shallow water (the
                # height field's model). At the body's centre depth it is the surface value times this factor.
                if math.isfinite(self.floor):
                    water_vel_mean[2] *= min(1.0, max(0.0, (pos[2] - self.floor) / -self.floor))
            rel = vel - water_vel_mean
            frontal = np.array([volume / (2 * hx), volume / (2 * hy), wet_area])
            if body.shape == "sphere":
                frontal[:2] = volume / body.volume * math.pi * hx * hx
            quad = 0.5 * WATER_DENSITY * self.drag_coefficient * frontal * np.abs(rel)
            lin = np.zeros(3)
            lin[2] = 2.0 * self.heave_damping_ratio * math.sqrt(WATER_DENSITY * GRAVITY * waterplane * m)
            damping = quad + lin
            force = np.array([0.0, 0.0, WATER_DENSITY * GRAVITY * volume - m * GRAVITY])
            # Drag -C (v - v_w) implicit in v: unconditionally stable however light the body.
            vel = (vel + h_dt * (force + damping * water_vel_mean) / m) / (1.0 + h_dt * damping / m)
            pos = pos + h_dt * vel
            if self.coupled:
                self._stop_at_walls(pos, vel, hx, hy)
            if pos[2] - hz < self.floor:   # resting contact with the floor
                pos[2] = self.floor + hz
                vel[2] = max(vel[2], 0.0)
        if not (np.isfinite(pos).all() and np.isfinite(vel).all()):
            raise ValueError(f"body {body.name!r} blew up (non-finite state); state left unchanged")
        return pos, vel

    def _stop_at_walls(self, pos: np.ndarray, vel: np.ndarray, hx: float, hy: float) -> None:
        """A pool's walls stop a body (inelastic contact): its footprint stays inside, the velocity into the wall
        is zeroed. In place."""
        (ox, oy), (sx, sy) = self.surface.geometry.origin, self.surface.geometry.size
        for axis, lo, hi in ((0, ox + hx, ox + sx - hx), (1, oy + hy, oy + sy - hy)):
            if pos[axis] < lo:
                pos[axis] = lo
                vel[axis] = max(vel[axis], 0.0)
            elif pos[axis] > hi:
                pos[axis] = hi
                vel[axis] = min(vel[axis], 0.0)

    def _couple(self, body: RigidBody, reference_level: float) -> None:
        """Pass the change of the body's volume per column below the reference level to the height field."""
        fp = self.footprint(body)
        new = self.submerged_heights(body, fp, np.full(fp.weight.shape, reference_level)).astype(np.float32)
        if body._displaced is None:
            i0, j0, old = fp.i0, fp.j0, np.zeros((0, 0), np.float32)
        else:
            i0, j0, old = body._displaced
        r0, c0 = min(i0, fp.i0), min(j0, fp.j0)
        r1 = max(i0 + old.shape[0], fp.i0 + new.shape[0])
        c1 = max(j0 + old.shape[1], fp.j0 + new.shape[1])
        delta = np.zeros((r1 - r0, c1 - c0), np.float32)
        occupied = np.zeros(delta.shape, bool)
        window = (slice(fp.i0 - r0, fp.i0 - r0 + new.shape[0]), slice(fp.j0 - c0, fp.j0 - c0 + new.shape[1]))
        delta[window] += new
        occupied[window] |= new > 0
        if old.size:
            previous = (slice(i0 - r0, i0 - r0 + old.shape[0]), slice(j0 - c0, j0 - c0 + old.shape[1]))
            delta[previous] -= old
            occupied[previous] |= old > 0
        if delta.size and occupied.any():
            self.surface.apply_volume_change(delta, (r0, c0), occupied)
        body._displaced = (fp.i0, fp.j0, new)

    def step(self, n: int = 1) -> None:
        """n steps of bodies (and, on a HeightField, of the water between them)."""
        if isinstance(n, bool) or int(n) != n or not (0 <= n <= MAX_STEPS_PER_CALL):
            raise ValueError(f"n must be an integer in [0, {MAX_STEPS_PER_CALL}], got {n}")
        for _ in range(int(n)):
            updates = {body_id: self._advance_body(body) for body_id, body in self._bodies.items()}
            for body_id, (pos, vel) in updates.items():
                body = self._bodies[body_id]
                body.position, body.velocity = pos, vel
                if self.coupled:
                    self._couple(body, self.surface.mean_level)
            if self.coupled:
                self.surface.step(1)
            self._steps += 1
            self._t = max(self._t, self._steps * self.time_step)

    @property
    def t(self) -> float:
        return self._t

    def advance_to(self, t: float) -> None:
        """Step water and bodies to time t (>= current), carrying the remainder like HeightField.advance_to."""
        t = validate_time(t)
        check_not_before(t, self._t)
        if self.coupled:
            n = self.surface.steps_until(t)
        else:
            n = max(0, steps_at(t, self.time_step) - self._steps)
        if n > MAX_STEPS_PER_CALL:
            raise ValueError(f"advancing to t = {t} needs {n} steps > {MAX_STEPS_PER_CALL} per call")
        self.step(n)
        if self.coupled:
            self.surface.advance_to(t)
        self._t = max(self._t, t)

    def skip_to(self, t: float) -> None:
        """Jump to time t without simulating the time between (the bodies keep their state): after a gap in the
        clock of a procedural surface. Not on a HeightField, whose water would be left behind."""
        t = validate_time(t)
        check_not_before(t, self._t)
        if self.coupled:
            raise ValueError("bodies on a HeightField cannot skip time (shift the pool's clock instead)")
        self._steps = max(self._steps, steps_at(t, self.time_step))
        self._t = t

    def displaced_below(self, body: RigidBody, level_surface: WaterSurface) -> tuple[int, int, np.ndarray]:
        """(row, col, heights): the body's volume per column of the surface's own cells (m of water column)
        below ``level_surface`` (sampled at the bodies' time): what a ripple layer over a procedural ocean is
        coupled with, the ocean itself being the still level (as the pool's mean level is for a pool). Computed on
        the body's fine footprint and summed into the surface's cells, so bodies smaller than a cell count too."""
        fp = self.footprint(body)
        shape = (fp.ys.size, fp.xs.size)
        if shape[0] == 0 or shape[1] == 0:
            return 0, 0, np.zeros((0, 0))
        gx, gy = np.meshgrid(fp.xs, fp.ys)
        level = level_surface.sample(gx, gy, self._surface_time_origin + self._t).z.reshape(shape)
        fine = self.submerged_heights(body, fp, level) * (fp.cell / self.surface.geometry.resolution) ** 2
        geometry = self.surface.geometry
        rows = np.floor((fp.ys - geometry.origin[1]) / geometry.resolution).astype(np.int64)
        cols = np.floor((fp.xs - geometry.origin[0]) / geometry.resolution).astype(np.int64)
        out = np.zeros((rows.max() - rows.min() + 1, cols.max() - cols.min() + 1))
        np.add.at(out, ((rows - rows.min())[:, None], (cols - cols.min())[None, :]), fine)
        return int(rows.min()), int(cols.min()), out

    def submerged_volume(self, body_id: int) -> float:
        """The body's submerged volume (m^3) in the current water."""
        if body_id not in self._bodies:
            raise ValueError(f"no body with id {body_id}")
        body = self._bodies[body_id]
        fp = self.footprint(body)
        water, _, _ = self._water(fp)
        return float(self.submerged_heights(body, fp, water).sum()) * fp.cell ** 2
