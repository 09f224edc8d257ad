"""The composed simulation: which bodies of water exist, and one immutable snapshot per step.

No ROS, no rerun: the node and the viewer adapters translate what this returns. Times are simulation seconds
(the ROS node passes its clock, so with use_sim_time the model follows /clock). The procedural ocean is a function
of time, so any past or future time can be asked for; stepping only decides which time is published.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import numpy as np

from water_sim.particles.fluid import ParticleFluid
from water_sim.scene_clock import SceneClock
from water_sim.particles.scenes import SPHConfig
from water_sim.surfaces.base import PatchGeometry, SurfaceGrid, SurfaceSample, validate_points, validate_time
from water_sim.surfaces.bodies import BodySystem, RigidBody
from water_sim.surfaces.heightfield import HeightField
from water_sim.surfaces.ocean import OceanConfig, build_ocean
from water_sim.surfaces.procedural import ProceduralSurface
from water_sim.surfaces.ripples import RippledOcean, RippleLayer, couple_bodies

OCEAN = "ocean"
POOL = "pool"
SPH = "sph"
POOL_BOUNDARIES = ("reflect", "absorb")
OCEAN_BODY_STEP = 0.05
"""s: step of the bodies floating on the ocean."""
POOL_SAMPLE_WINDOW = 0.1
"""s: the pool and the ripples are simulated, only their current state exists; a query stamp must lie this close
to it (farther from it the ocean is sampled without its ripples)."""


@dataclass(frozen=True)
class PoolConfig:
    """An interactive height-field pool: a closed basin whose minimum corner is ``origin`` (m, in the world frame)."""
    size_x: float = 10.0
    size_y: float = 6.0
    resolution: float = 0.05
    depth: float = 1.0
    damping: float = 0.1
    boundary: str = "reflect"
    origin: tuple[float, float] = (0.0, 0.0)

    def build(self) -> HeightField:
        if self.boundary not in POOL_BOUNDARIES:
            raise ValueError(f"pool boundary must be one of {', '.join(POOL_BOUNDARIES)}, got {self.boundary!r}")
        return HeightField(self.size_x, self.size_y, self.resolution, self.depth, origin=self.origin,
                           damping=self.damping, boundary=self.boundary)


@dataclass(frozen=True)
class RippleConfig:
    """The ripple layer over the ocean: a square of ``extent`` metres around the patch centre, on the ocean's
    cells; ``depth`` sets its wave speed sqrt(g depth)."""
    extent: float = 64.0
    depth: float = 2.0

    def build(self, ocean: PatchGeometry) -> RippleLayer:
        return RippleLayer(ocean, self.extent, self.depth)


@dataclass(frozen=True)
class ParticleSnapshot:
    """The SPH fluid at one time: its scene start on the clock plus its simulated time."""
    t: float
    positions: np.ndarray     # (n, 3) float32
    velocities: np.ndarray    # (n, 3) float32
    density: np.ndarray       # (n,) kg/m^3
    pressure: np.ndarray      # (n,) Pa
    density_error: tuple[float, float]   # mean, max |rho/rho0 - 1|
    behind_s: float           # how far the simulation lags the clock (it never skips or stretches time)
    failed: str | None        # why the fluid stopped (numerical blow-up), None while it runs
    compute_ms: float


@dataclass(frozen=True)
class PoolSnapshot:
    """The pool at one time (its simulated time mapped onto the clock)."""
    t: float
    grid: SurfaceGrid
    height_map: np.ndarray
    compute_ms: float


@dataclass(frozen=True)
class OceanSnapshot:
    """The ocean at one time: the displaced surface (grid) and the height map above the cell centres."""
    t: float
    grid: SurfaceGrid
    height_map: np.ndarray   # float32 (rows, cols)
    compute_ms: float        # wall time it took to make this snapshot


class World:
    """The water bodies of a scene: the procedural ocean (with an optional ripple layer), an optional pool, and
    the bodies floating on either.

    Stepping (``step``, ``step_pool``) and queries (``sample``) may run in two threads at once: the ocean has one
    model instance for each (same config, so the same surface; the models reuse frame buffers and are not
    thread-safe) and a lock for each, so a query does not wait for a frame being made; the simulated pool and
    ripples have one state each, guarded by their own locks.
    """

    def __init__(self, ocean_config: OceanConfig | None = None, pool_config: PoolConfig | None = None,
                 ripple_config: RippleConfig | None = None, sph_config: SPHConfig | None = None):
        self._ocean_config = OceanConfig() if ocean_config is None else ocean_config
        self._ocean: ProceduralSurface = build_ocean(self._ocean_config)
        self._query_ocean: ProceduralSurface = build_ocean(self._ocean_config)
        self._step_lock = threading.Lock()
        self._query_lock = threading.Lock()
        self._paused_at: float | None = None
        self._latest: OceanSnapshot | None = None
        # The pool is simulated (stateful): one instance, one lock for stepping, queries and disturbances. Its
        # simulated time 0 is the clock time of its first step, pauses not counted (``_pool_clock``).
        self._pool_lock = threading.Lock()
        self._pool_config = pool_config
        self._pool = None if pool_config is None else pool_config.build()
        self._pool_bodies = None if self._pool is None else BodySystem(self._pool)
        self._pool_clock = SceneClock()
        # Bodies on the ocean float on the stepping ocean model and its ripples (they push the ripples; the
        # procedural ocean itself never changes); created with the first such body, its time 0 at that spawn.
        self._ocean_bodies: BodySystem | None = None
        self._body_surface: dict[int, tuple[str, int]] = {}   # world id -> (surface, id in that surface's system)
        self._next_body_id = 1
        self._ripple_config = ripple_config
        self._ripples = None if ripple_config is None else ripple_config.build(self._ocean.geometry)
        # The particle fluid: its scene starts at the clock time of its first step (and again after a reset).
        self._sph_lock = threading.Lock()
        self._sph_config = sph_config
        self._sph = None if sph_config is None else ParticleFluid(sph_config)
        self._sph_clock = SceneClock()

    # --- configuration --------------------------------------------------------------------------------

    @property
    def ocean_config(self) -> OceanConfig:
        return self._ocean_config

    @property
    def ocean(self) -> ProceduralSurface:
        return self._ocean

    def configure_ocean(self, config: OceanConfig) -> None:
        """Replace the ocean model. Builds the new one first: on any error the running ocean stays untouched."""
        if config == self._ocean_config:
            return
        ocean, query_ocean = build_ocean(config), build_ocean(config)
        ripples = self._ripples
        if self._ripple_config is not None and ocean.geometry != self._ocean.geometry:
            ripples = self._ripple_config.build(ocean.geometry)   # on the new cells, at rest
        with self._step_lock, self._query_lock:
            self._ocean, self._query_ocean, self._ocean_config = ocean, query_ocean, config
            self._ripples = ripples
            self._latest = None
            if self._ocean_bodies is not None:   # the bodies float on, on the new sea
                self._ocean_bodies.surface = self._ocean_surface_for_bodies()

    def configure_ripples(self, config: RippleConfig | None) -> None:
        """Replace (or remove) the ripple layer; new ripples start at rest. Built first: on error nothing
        changes."""
        if config == self._ripple_config:
            return
        ripples = None if config is None else config.build(self._ocean.geometry)
        with self._step_lock, self._query_lock:
            self._ripples, self._ripple_config, self._latest = ripples, config, None
            if self._ocean_bodies is not None:
                self._ocean_bodies.surface = self._ocean_surface_for_bodies()

    def configure_sph(self, config: SPHConfig | None) -> None:
        """Replace (or remove) the particle fluid; the new scene starts at the next step. Built first."""
        if config == self._sph_config:
            return
        fluid = None if config is None else ParticleFluid(config)
        with self._sph_lock:
            self._sph, self._sph_config = fluid, config
            self._sph_clock.restart()

    @property
    def sph_config(self) -> SPHConfig | None:
        return self._sph_config

    def restart_sph(self) -> str:
        """The particle scene from its initial state again, starting at the next step."""
        with self._sph_lock:
            if self._sph is None:
                raise ValueError("there is no particle fluid (sph.enabled)")
            self._sph.reset()
            self._sph_clock.restart()
        return "particle scene restarted"

    def step_sph(self, now: float, max_wall_s: float | None = None) -> ParticleSnapshot | None:
        """Advance the particle fluid towards clock time ``now``, spending at most ``max_wall_s`` of wall time
        (it then lags, and says so in ``behind_s``); the first step after a (re)start shows simulated time 0."""
        now = validate_time(now)
        with self._sph_lock:
            fluid = self._sph
            if fluid is None:
                return None
            start = time.perf_counter()
            target = self._sph_clock.target(now)
            if self._paused_at is None and target > fluid.t:
                fluid.advance_to(target, max_wall_s=max_wall_s)
            return ParticleSnapshot(
                t=self._sph_clock.clock_time(fluid.t), positions=fluid.positions.astype(np.float32),
                velocities=fluid.velocities.astype(np.float32), density=fluid.density.astype(np.float32),
                pressure=fluid.pressure.astype(np.float32), density_error=fluid.density_error(),
                behind_s=float(fluid.behind_s), failed=fluid.failed,
                compute_ms=1e3 * (time.perf_counter() - start))

    def _ocean_surface_for_bodies(self):
        """(step lock held) What bodies on the ocean float on: the ocean, with its ripples when there are any."""
        return self._ocean if self._ripples is None else RippledOcean(self._ocean, self._ripples)

    def configure_pool(self, config: PoolConfig | None) -> None:
        """Replace (or remove, with None) the pool; a new pool starts at rest. Built first: on error nothing
        changes."""
        if config == self._pool_config:
            return
        pool = None if config is None else config.build()
        with self._pool_lock:
            self._set_pool(pool, config)

    @property
    def pool(self) -> HeightField | None:
        return self._pool

    @property
    def surfaces(self) -> tuple[str, ...]:
        return (OCEAN, POOL) if self._pool is not None else (OCEAN,)

    @property
    def targets(self) -> tuple[str, ...]:
        """What ``disturb`` can act on."""
        return self.surfaces + ((SPH,) if self._sph is not None else ())

    # --- time -----------------------------------------------------------------------------------------

    @property
    def paused(self) -> bool:
        return self._paused_at is not None

    def set_paused(self, paused: bool, now: float) -> None:
        """Pause: the published state stays at the time of pausing; resume: it follows the clock again."""
        now = validate_time(now)
        if paused and self._paused_at is None:
            self._paused_at = now
        elif not paused and self._paused_at is not None:
            # The simulated bodies go on where they stopped.
            with self._pool_lock:
                self._pool_clock.resume(now - self._paused_at)
            with self._sph_lock:
                self._sph_clock.resume(now - self._paused_at)
            with self._step_lock:
                if self._ripples is not None:
                    self._ripples.clock.resume(now - self._paused_at)
            self._paused_at = None

    def reset(self) -> str:
        """Back to the initial state. The procedural ocean has no state besides its parameters."""
        with self._step_lock, self._query_lock:
            self._latest = None
            self._ocean_bodies = None
            if self._ripple_config is not None:
                self._ripples = self._ripple_config.build(self._ocean.geometry)
        with self._sph_lock:
            if self._sph is not None:
                self._sph.reset()
                self._sph_clock.restart()
        with self._pool_lock:
            self._body_surface.clear()
            if self._pool_config is not None:
                self._set_pool(self._pool_config.build(), self._pool_config)
                return "pool and ripples back at rest, bodies removed; the ocean is a closed-form function of time"
        return "ripples back at rest, bodies removed; the ocean is a closed-form function of time"

    def _set_pool(self, pool: HeightField | None, config: PoolConfig | None) -> None:
        """(pool lock held) A new pool at rest; the bodies on the old one are gone."""
        self._pool, self._pool_config = pool, config
        self._pool_clock.restart()
        self._pool_bodies = None if pool is None else BodySystem(pool)
        for body_id in [i for i, (surface, _) in self._body_surface.items() if surface == POOL]:
            del self._body_surface[body_id]

    def step(self, now: float) -> OceanSnapshot:
        """The snapshot to publish at clock time ``now`` (the paused time while paused). The procedural ocean may
        be stepped to any time, also ahead of the clock."""
        t = validate_time(now if self._paused_at is None else self._paused_at)
        with self._step_lock:
            if self._latest is not None and self._latest.t == t:
                return self._latest
            start = time.perf_counter()
            if self._ocean_bodies is not None and t > self._ocean_bodies_origin + self._ocean_bodies.t:
                self._ocean_bodies.advance_to(t - self._ocean_bodies_origin)
                if self._ripples is not None:
                    couple_bodies(self._ripples, self._ocean_bodies, self._ocean)
            grid = self._ocean.grid(t)
            height = self._ocean.height_map(t)
            if self._ripples is not None:
                self._ripples.advance(t, running=self._paused_at is None)
                grid = self._ripples.add_to_grid(grid)
                height = self._ripples.add_to_height_map(height)
            height.flags.writeable = False
            self._latest = OceanSnapshot(t=t, grid=grid, height_map=height,
                                         compute_ms=1e3 * (time.perf_counter() - start))
            return self._latest

    def step_pool(self, now: float) -> PoolSnapshot | None:
        """Advance the pool to clock time ``now`` (not while paused, never backwards) and return its state."""
        now = validate_time(now)
        with self._pool_lock:
            if self._pool is None:
                return None
            start = time.perf_counter()
            target = self._pool_clock.target(now)
            if self._paused_at is None and target > self._pool.t:
                self._pool_bodies.advance_to(target)   # water and bodies together
            grid = self._pool.grid(self._pool.t)
            return PoolSnapshot(t=self._pool_clock.clock_time(self._pool.t), grid=grid, height_map=grid.z,
                                compute_ms=1e3 * (time.perf_counter() - start))

    # --- floating bodies ------------------------------------------------------------------------------

    def spawn_body(self, surface: str, shape: str, size, density: float, position, velocity, name: str,
                   now: float) -> int:
        """A floating body on ``surface`` ("pool": two-way coupled; "ocean": floats on the procedural surface);
        returns its id. ``size``: sphere (radius, -, -), box full edge lengths. Raises ValueError with the reason."""
        size = [float(v) for v in size]
        if shape == "sphere":
            size = size[:1]
        if surface == POOL and self._pool is not None:
            with self._pool_lock:
                local = self._pool_bodies.spawn(shape, size, density, position, velocity, name)
        elif surface == OCEAN:
            with self._step_lock:
                if self._ocean_bodies is None:
                    self._ocean_bodies_origin = validate_time(now)
                    # 20 Hz body steps: each samples the ocean at a new time (one FFT of its sampling grid);
                    # bodies sub-step themselves where their heave period needs it.
                    self._ocean_bodies = BodySystem(self._ocean_surface_for_bodies(), time_step=OCEAN_BODY_STEP,
                                                    surface_time_origin=self._ocean_bodies_origin)
                local = self._ocean_bodies.spawn(shape, size, density, position, velocity, name)
        else:
            raise ValueError(f"unknown surface {surface!r}; known surfaces: {', '.join(self.surfaces)}")
        body_id = self._next_body_id
        self._next_body_id += 1
        self._body_surface[body_id] = (surface, local)
        return body_id

    def remove_body(self, body_id: int) -> str:
        if body_id not in self._body_surface:
            raise ValueError(f"no body with id {body_id}")
        surface, local = self._body_surface.pop(body_id)
        if surface == POOL:
            with self._pool_lock:
                self._pool_bodies.remove(local)
        else:
            with self._step_lock:
                self._ocean_bodies.remove(local)
        return f"body {body_id} removed from the {surface}"

    def bodies(self) -> list[tuple[int, str, RigidBody]]:
        """(id, surface, body) of every body, ascending id (the bodies are live objects: read, do not keep)."""
        systems = {POOL: self._pool_bodies, OCEAN: self._ocean_bodies}
        out = []
        for body_id, (surface, local) in sorted(self._body_surface.items()):
            system = systems[surface]
            body = None if system is None else system.bodies.get(local)
            if body is not None:
                out.append((body_id, surface, body))
        return out

    # --- queries and interaction ----------------------------------------------------------------------

    def sample(self, surface: str, x, y, t: float) -> SurfaceSample:
        """Height, normal, velocity of ``surface`` above (x, y) at time t. Raises ValueError with the reason."""
        x, y = validate_points(x, y)
        t = validate_time(t)
        if surface == OCEAN:
            with self._query_lock:
                sample = self._query_ocean.sample(x, y, t)
                ripples = self._ripples
            state_t = None if ripples is None else ripples.state_time()
            if state_t is not None and abs(t - state_t) <= POOL_SAMPLE_WINDOW:
                sample = ripples.add_to_sample(sample, x, y)
            return sample
        if surface == POOL and self._pool is not None:
            with self._pool_lock:
                state_t = self._pool_clock.clock_time(self._pool.t)
                if abs(t - state_t) > POOL_SAMPLE_WINDOW:
                    raise ValueError(f"the pool is simulated: only its current state (t = {state_t:.3f} s) can be "
                                     f"sampled, not t = {t:.3f} s (use a zero stamp for now)")
                return self._pool.sample(x, y, self._pool.t)
        raise ValueError(f"unknown surface {surface!r}; known surfaces: {', '.join(self.surfaces)}")

    def disturb(self, target: str, x: float, y: float, radius: float, strength: float) -> str:
        """Disturb a water body; raises ValueError when it cannot be (the ocean is procedural)."""
        for name, value in (("x", x), ("y", y), ("radius", radius), ("strength", strength)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
        if radius <= 0.0:
            raise ValueError(f"radius must be > 0 m, got {radius}")
        if target == OCEAN and self._ripples is not None:
            self._ripples.disturb(x, y, radius, strength)
            return f"ripples on the ocean at ({x:g}, {y:g}), radius {radius:g} m, strength {strength:g} m"
        if target == OCEAN:
            raise ValueError("the ocean is procedural (a function of time) and cannot be disturbed without its "
                             "ripple layer (ocean.ripples.enabled)")
        if target == POOL and self._pool is not None:
            with self._pool_lock:
                self._pool.disturb(x, y, radius, strength)
            return f"pool disturbed at ({x:g}, {y:g}), radius {radius:g} m, strength {strength:g} m"
        if target == SPH and self._sph is not None:
            with self._sph_lock:
                count = self._sph.disturb(x, y, radius, strength)
            return f"{count} particles pushed radially at {strength:g} m/s around ({x:g}, {y:g})"
        raise ValueError(f"unknown target {target!r}; known targets: {', '.join(self.targets)}")

