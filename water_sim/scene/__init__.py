"""The test scene: every model of the package at once, as plain data per frame (no ROS, no rerun).

``TestScene`` owns a ``World`` (ocean with ripples and floating bodies, the pool with dropped bodies, the SPH
tank) and a ``SceneScript`` of scripted "user" actions (bodies dropped, disturbances) at scene times; each
``frame(t)`` steps everything to simulated time t and adds what the viewer shows beyond the surfaces: caustics
on the ocean floor, the pool floor and on the top of submerged bodies (``water_sim.optics``), probe heights and
step times. The Rerun adapter (``water_sim.viz.rerun_scene``) logs these frames; the ROS node builds the same
frames from its own world (``scene_frame``), so the viewer, the topics and the services show the same water.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from water_sim.config.schema import check_settings, setting
from water_sim.optics.caustics import ReceiverGrid, caustics_from_grid
from water_sim.world import OCEAN, POOL, SPH, OceanSnapshot, ParticleSnapshot, PoolSnapshot, World

SPH_REPEAT_S = 6.0
"""The scripted dam break is released again this often (s): the surge is the interesting part."""
CAUSTICS_MAX_CELLS = 256
"""Caustic receivers are at most this many bins across (a finer receiver only adds splat noise)."""


@dataclass(frozen=True)
class SceneConfig:
    """The light and the scripted actions of the test scene."""
    script: bool = setting(False, "Run the test scene's scripted bodies and disturbances")
    sun_elevation: float = setting(60.0, "Sun elevation above the horizon", unit="deg", low=5.0, high=90.0)
    sun_azimuth: float = setting(30.0, "Direction the sunlight comes from (from +x towards +y)", unit="deg",
                                 low=-360.0, high=360.0)
    ocean_floor_depth: float = setting(10.0, "Depth of the caustics-lit ocean floor below the mean level",
                                       unit="m", low=0.5, high=1000.0)

    def __post_init__(self):
        check_settings(self)

    def sun_direction(self) -> np.ndarray:
        """Unit vector along the sunlight (pointing down, from the sun)."""
        el, az = math.radians(self.sun_elevation), math.radians(self.sun_azimuth)
        return np.array([-math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), -math.sin(el)])


@dataclass(frozen=True)
class ScriptEvent:
    """One scripted action at scene time ``t`` (s after the scene's start): ``kind`` "spawn_body" or "disturb"
    (``args`` as World.spawn_body / World.disturb take them, world coordinates), or "restart_sph"."""
    t: float
    kind: str
    args: dict


def default_script(world: World) -> tuple[ScriptEvent, ...]:
    """The scripted "user": bodies on the ocean and dropped into the pool, a block sunk on the pool floor (its top
    catches caustics), pool disturbances every 1.5 s around its centre, ocean ripples, a push on the SPH tank, and
    the dam break released again every SPH_REPEAT_S."""
    events = [
        ScriptEvent(0.0, "spawn_body", dict(surface=OCEAN, shape="box", size=(8.0, 3.0, 1.5), density=400.0,
                                            position=(-20.0, 10.0, 1.0), name="barge")),
        ScriptEvent(0.0, "spawn_body", dict(surface=OCEAN, shape="sphere", size=(1.2,), density=500.0,
                                            position=(15.0, -8.0, 1.0), name="buoy")),
        ScriptEvent(2.0, "disturb", dict(target=OCEAN, x=0.0, y=0.0, radius=3.0, strength=0.8)),
    ]
    pool = world.pool
    if pool is not None:
        ox, oy = pool.geometry.origin
        sx, sy = pool.geometry.size
        depth = pool.depth
        block_h = min(0.3, 0.4 * depth)
        events += [
            ScriptEvent(0.0, "spawn_body", dict(surface=POOL, shape="box", size=(1.2, 1.2, block_h),
                                                density=2500.0, position=(ox + 0.7 * sx, oy + 0.5 * sy,
                                                                          -depth + 0.5 * block_h),
                                                name="sunken_block")),
            ScriptEvent(0.5, "spawn_body", dict(surface=POOL, shape="box", size=(0.6, 0.6, 0.6), density=600.0,
                                                position=(ox + 0.3 * sx, oy + 0.35 * sy, 0.8), name="crate")),
            ScriptEvent(2.5, "spawn_body", dict(surface=POOL, shape="sphere", size=(0.3,), density=700.0,
                                                position=(ox + 0.45 * sx, oy + 0.7 * sy, 1.2), name="ball")),
        ]
        for k in range(40):   # the user taps the water on a circle around the centre
            angle = 2.4 * k
            events.append(ScriptEvent(1.0 + 1.5 * k, "disturb", dict(
                target=POOL, x=ox + sx * (0.5 + 0.3 * math.cos(angle)), y=oy + sy * (0.5 + 0.3 * math.sin(angle)),
                radius=0.25, strength=0.06)))
    if world.sph_config is not None:
        cfg = world.sph_config
        events += [ScriptEvent(SPH_REPEAT_S * k, "restart_sph", {}) for k in range(1, 20)]
        events.append(ScriptEvent(4.0, "disturb", dict(
            target=SPH, x=cfg.origin[0] + 0.8 * cfg.tank_length,
            y=cfg.origin[1] + 0.5 * (cfg.tank_width if cfg.dimensions == 3 else 0.0),
            radius=0.1 * cfg.tank_length, strength=1.0)))
    return tuple(sorted(events, key=lambda e: e.t))


class SceneScript:
    """Applies scripted events when their time comes (each once; a refused one is reported, not retried)."""

    def __init__(self, events: tuple[ScriptEvent, ...]):
        self.events = tuple(sorted(events, key=lambda e: e.t))
        self._next = 0

    def restart(self) -> None:
        self._next = 0

    def due(self, scene_t: float) -> list[ScriptEvent]:
        out = []
        while self._next < len(self.events) and self.events[self._next].t <= scene_t:
            out.append(self.events[self._next])
            self._next += 1
        return out

    @staticmethod
    def apply(world: World, event: ScriptEvent, now: float) -> str:
        """Carry out one event on ``world`` at clock time ``now``; returns what happened (ValueError: refused)."""
        if event.kind == "spawn_body":
            a = event.args
            body_id = world.spawn_body(a["surface"], a["shape"], a["size"], a["density"], a["position"],
                                       a.get("velocity", (0.0, 0.0, 0.0)), a["name"], now)
            return f"body {body_id} '{a['name']}' on the {a['surface']}"
        if event.kind == "disturb":
            a = event.args
            return world.disturb(a["target"], a["x"], a["y"], a["radius"], a["strength"])
        if event.kind == "restart_sph":
            return world.restart_sph()
        raise ValueError(f"unknown script event kind {event.kind!r}")


@dataclass(frozen=True)
class Caustics:
    """Irradiance relative to flat water without losses, on a horizontal receiver at height z."""
    receiver: ReceiverGrid
    z: float
    irradiance: np.ndarray     # float32 (rows, cols)


@dataclass(frozen=True)
class BodyView:
    """A floating body as the viewer shows it."""
    body_id: int
    name: str
    surface: str
    shape: str
    size: tuple[float, ...]     # sphere (radius,), box full edges
    position: tuple[float, float, float]
    caustics: Caustics | None   # on its top face, when it is under the water


@dataclass(frozen=True)
class SceneFrame:
    t: float
    ocean: OceanSnapshot
    pool: PoolSnapshot | None
    sph: ParticleSnapshot | None
    bodies: tuple[BodyView, ...]
    ocean_floor: Caustics | None
    pool_floor: Caustics | None
    sph_config: object = None                       # the particle scene's SPHConfig (tank, obstacles)
    probes: dict = field(default_factory=dict)     # name -> value (m, %, ...), plotted
    timings_ms: dict = field(default_factory=dict)  # name -> ms


def _receiver_over(geometry, periodic: bool) -> ReceiverGrid:
    """A receiver covering a surface's patch, at its resolution or coarser (a divisor of its shape)."""
    rows, cols = geometry.shape
    factor = next(f for f in range(math.ceil(max(rows, cols) / CAUSTICS_MAX_CELLS), rows + 1)
                  if rows % f == 0 and cols % f == 0)
    return ReceiverGrid.covering(geometry, periodic=periodic, coarsen=factor)


def scene_frame(world: World, config: SceneConfig, ocean: OceanSnapshot, pool: PoolSnapshot | None,
                sph: ParticleSnapshot | None, timings_ms: dict | None = None) -> SceneFrame:
    """The frame the viewer shows for these snapshots: caustics under the ocean, the pool and on submerged bodies
    (sunlight refracted by each surface), bodies, probes."""
    timings = dict(timings_ms or {})
    start = time.perf_counter()
    sun = config.sun_direction()
    ocean_floor_z = -config.ocean_floor_depth
    o_receiver = _receiver_over(world.ocean.geometry, periodic=True)
    ocean_floor = Caustics(o_receiver, ocean_floor_z,
                           caustics_from_grid(ocean.grid, sun, ocean_floor_z, o_receiver))
    pool_floor = None
    if pool is not None and world.pool is not None:
        p_receiver = _receiver_over(world.pool.geometry, periodic=False)
        pool_floor = Caustics(p_receiver, -world.pool.depth,
                              caustics_from_grid(pool.grid, sun, -world.pool.depth, p_receiver))
    bodies = []
    for body_id, surface, body in world.bodies():
        hx, hy, hz = body.half_extent
        top = float(body.position[2]) + hz
        caustics = None
        # A box under the pool's water catches the refracted sunlight on its top face (the floor under it is
        # still lit as if the box were not there: no shadowing, see optics.caustics).
        if surface == POOL and pool_floor is not None and body.shape == "box" \
                and top < float(np.min(pool.grid.z)) - 0.02:
            res = 0.5 * world.pool.geometry.resolution
            receiver = ReceiverGrid(origin=(float(body.position[0]) - hx, float(body.position[1]) - hy),
                                    resolution=res, shape=(max(2, round(2 * hy / res)), max(2, round(2 * hx / res))))
            caustics = Caustics(receiver, top, caustics_from_grid(pool.grid, sun, top, receiver))
        bodies.append(BodyView(body_id, body.name, surface, body.shape, tuple(float(s) for s in body.size),
                               tuple(float(p) for p in body.position), caustics))
    timings["optics"] = 1e3 * (time.perf_counter() - start)
    probes = {"ocean_centre_height_m": float(_centre(ocean.height_map))}
    if pool is not None:
        probes["pool_centre_height_m"] = float(_centre(pool.height_map))
    for b in bodies:
        probes[f"{b.name}_z_m"] = b.position[2]
    if sph is not None:
        probes["sph_density_error_mean_pct"] = 100.0 * sph.density_error[0]
        probes["sph_density_error_max_pct"] = 100.0 * sph.density_error[1]
        probes["sph_max_speed_mps"] = float(np.sqrt(np.max(np.sum(sph.velocities.astype(np.float64) ** 2, 1))))
        cfg = world.sph_config
        if cfg is not None and cfg.scene == "dam_break" and len(sph.positions):
            # Martin & Moyce's (1952) surge front Z = x_front / a (front: the farthest particle's edge)
            front = float(np.max(sph.positions[:, 0])) - cfg.origin[0] + 0.5 * cfg.particle_spacing
            probes["sph_front_Z"] = front / cfg.column_width
    t = ocean.t
    return SceneFrame(t, ocean, pool, sph, tuple(bodies), ocean_floor, pool_floor, world.sph_config, probes,
                      timings)


def _centre(a: np.ndarray) -> float:
    return a[a.shape[0] // 2, a.shape[1] // 2]


class TestScene:
    """The scripted scene without ROS: ``frame(t)`` advances everything to simulated time t (>= the last one)."""

    __test__ = False   # not a pytest class

    def __init__(self, world: World, config: SceneConfig | None = None):
        self.world = world
        self.config = SceneConfig(script=True) if config is None else config
        self.script = SceneScript(default_script(world) if self.config.script else ())
        self.log: list[str] = []   # what the script did (and what was refused), in order

    def frame(self, t: float) -> SceneFrame:
        for event in self.script.due(t):
            try:
                self.log.append(f"t={event.t:g}: {SceneScript.apply(self.world, event, t)}")
            except ValueError as error:
                self.log.append(f"t={event.t:g}: {event.kind} refused: {error}")
        timings = {}
        start = time.perf_counter()
        ocean = self.world.step(t)
        timings["ocean"] = 1e3 * (time.perf_counter() - start)
        start = time.perf_counter()
        pool = self.world.step_pool(t)
        timings["pool"] = 1e3 * (time.perf_counter() - start)
        start = time.perf_counter()
        sph = self.world.step_sph(t)
        timings["sph"] = 1e3 * (time.perf_counter() - start)
        return scene_frame(self.world, self.config, ocean, pool, sph, timings)
