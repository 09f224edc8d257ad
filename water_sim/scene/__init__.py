"""The test scene: every model of the package at once, as plain data per frame (no ROS, no rerun).

``TestScene`` owns a ``World`` (ocean with ripples and floating bodies, the pool with dropped bodies, the SPH
tank) and a ``SceneScript`` of scripted "user" actions (bodies dropped, disturbances) at scene times; each
``frame(t)`` steps everything to simulated time t and adds what the viewer shows beyond the surfaces: the light
under each water (caustics and shadows on the floors and the bodies, ``water_sim.optics.underwater``), the
underwater camera's image, probe heights and step times. The Rerun adapter (``water_sim.viz.rerun_scene``) logs
these frames; the ROS node builds the same frames from its own world (``scene_frame``), so the viewer, the
topics and the services show the same water.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from water_sim.config.schema import check_settings, setting
from water_sim.optics.camera import BodyShape, HorizontalLight, PinholeCamera, UnderwaterView, render
from water_sim.optics.caustics import ReceiverGrid, flat_water_ray
from water_sim.optics.underwater import (
    CameraConfig,
    LightConfig,
    blockers,
    body_light,
    receiver_light,
    sun_transmission,
)
from water_sim.world import OCEAN, POOL, SPH, OceanSnapshot, ParticleSnapshot, PoolSnapshot, World

SPH_REPEAT_S = 6.0
"""The scripted dam break is released again this often (s): the surge is the interesting part."""
CAUSTICS_BINS = 256
"""Bins along the longer side of the viewer's floor maps."""
BODY_ALBEDO = {OCEAN: (0.78, 0.35, 0.16), POOL: (0.88, 0.70, 0.24)}
"""Linear RGB of the bodies as the camera sees them (the viewer's colours)."""
TOP_FACE_TILT = 5.0
"""deg: a submerged box's (a cylinder's cap's) upper face tilted less than this from the horizontal is lit by the
body's top light slice (the viewer's caustics on it; the slice is at its bounding box's top, which a face tilted
by a degrees lies below by at most its half width times sin a: 5 cm for a 1.2 m block at 5 deg, where caustics
change over metres of depth)."""
_TOP_FACE_COS = math.cos(math.radians(TOP_FACE_TILT))


@dataclass(frozen=True)
class SceneConfig:
    """The scripted actions of the test scene."""
    script: bool = setting(False, "Run the test scene's scripted bodies and disturbances")

    def __post_init__(self):
        check_settings(self)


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
                                       a.get("velocity", (0.0, 0.0, 0.0)), a["name"], now,
                                       orientation=a.get("orientation", (0.0, 0.0, 0.0, 1.0)))
            return f"body {body_id} '{a['name']}' on the {a['surface']}"
        if event.kind == "disturb":
            a = event.args
            return world.disturb(a["target"], a["x"], a["y"], a["radius"], a["strength"])
        if event.kind == "restart_sph":
            return world.restart_sph()
        raise ValueError(f"unknown script event kind {event.kind!r}")


@dataclass(frozen=True)
class Caustics:
    """Irradiance relative to flat water without losses (caustics x shadows), on a horizontal receiver at height z,
    and the sun's Beer-Lambert transmission to it per channel (R, G, B)."""
    receiver: ReceiverGrid
    z: float
    irradiance: np.ndarray     # float32 (rows, cols)
    transmission: np.ndarray = field(default_factory=lambda: np.ones(3))


@dataclass(frozen=True)
class WaterLight:
    """The light under one water for one frame: its floor, and every body on it with its light slices."""
    surface: str
    periodic: bool
    mean_level: float
    floor: HorizontalLight
    bodies: tuple[BodyShape, ...]
    body_ids: tuple[int, ...]

    def caustics(self, light: LightConfig, of: HorizontalLight | None = None) -> Caustics:
        """The viewer's Caustics of the floor (or of one of the bodies' slices), with the sun's absorption."""
        f = self.floor if of is None else of
        rows, cols = f.irradiance.shape
        receiver = ReceiverGrid(f.origin, f.resolution, (rows, cols), f.periodic)
        ray = flat_water_ray(light.sun_direction())
        return Caustics(receiver, f.z, f.irradiance, sun_transmission(self.mean_level - f.z, ray, light.absorption()))


@dataclass(frozen=True)
class CameraFrame:
    """The underwater camera's image (rgb8, rows top to bottom) and the camera it was taken with."""
    surface: str
    camera: PinholeCamera
    image: np.ndarray


@dataclass(frozen=True)
class BodyView:
    """A floating body as the viewer shows it: its shape and size (body_shapes), centre and orientation."""
    body_id: int
    name: str
    surface: str
    shape: str
    size: tuple[float, ...]     # sphere (radius,), box full edges, cylinder (radius, length along its x)
    position: tuple[float, float, float]
    caustics: Caustics | None   # on its top face, when it is under the water (world coordinates)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)   # unit quaternion x, y, z, w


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
    camera: CameraFrame | None = None


def water_light(world: World, surface: str, grid, light: LightConfig, bins: int, bodies_lit: bool = True,
                floor: HorizontalLight | None = None) -> WaterLight:
    """The light under ``surface`` (OCEAN or POOL) whose grid this frame is ``grid``: its floor map (``bins`` along
    the longer side; the ocean's is one periodic tile at light.ocean_floor_depth, the pool's its floor; ``floor``:
    that map, already made for this grid) and, with ``bodies_lit``, the light slices of the bodies on it, all
    shadowed by those bodies."""
    periodic = surface == OCEAN
    part = world.ocean if periodic else world.pool
    floor_z = -light.ocean_floor_depth if periodic else -world.pool.depth
    level = 0.0   # both waters rest at z = 0 (REP-103 z up)
    sun = light.sun_direction()
    entries = [(body_id, body) for body_id, s, body in world.bodies() if s == surface]
    shapes = [BodyShape(body.shape, tuple(map(float, body.position)), body.half_extent, BODY_ALBEDO[surface],
                        rotation=body.rotation) for _, body in entries]
    geo = blockers(shapes)
    if floor is None:
        floor = receiver_light(grid, periodic, ReceiverGrid.covering(part.geometry, periodic, bins), floor_z, sun, geo,
                               level)
    lit = tuple(dataclasses.replace(b, light=body_light(grid, periodic, b, k, sun, geo, level) if bodies_lit else ())
                for k, b in enumerate(shapes))
    return WaterLight(surface, periodic, level, floor, lit, tuple(i for i, _ in entries))


def has_top_face(body: BodyShape) -> bool:
    """Whether the body has a flat top within TOP_FACE_TILT of the horizontal: a box with one of its axes (about)
    vertical, a cylinder standing on a cap."""
    rot = body.rotation
    if body.kind == "box":
        return max(abs(c) for c in rot[2]) >= _TOP_FACE_COS
    return body.kind == "cylinder" and abs(rot[2][0]) >= _TOP_FACE_COS


def pinhole(config: CameraConfig) -> PinholeCamera:
    return PinholeCamera(config.position, config.yaw, config.pitch, config.fov, config.width, config.height)


def camera_image(camera: CameraConfig, water: WaterLight, grid, light: LightConfig) -> CameraFrame:
    """What the underwater camera sees of this water (ValueError: the camera is not in it)."""
    view = UnderwaterView(grid, water.mean_level, water.floor, water.bodies, tuple(light.sun_direction()),
                          tuple(light.absorption()), surface_periodic=water.periodic)
    cam = pinhole(camera)
    return CameraFrame(camera.surface, cam, render(cam, view))


def scene_frame(world: World, light: LightConfig, ocean: OceanSnapshot, pool: PoolSnapshot | None,
                sph: ParticleSnapshot | None, timings_ms: dict | None = None, camera: CameraConfig | None = None,
                bins: int = CAUSTICS_BINS) -> SceneFrame:
    """The frame the viewer shows for these snapshots: the light under the ocean and the pool (caustics and the
    bodies' shadows on the floors, light on the bodies), bodies, the camera's image, probes."""
    timings = dict(timings_ms or {})
    start = time.perf_counter()
    waters = {OCEAN: water_light(world, OCEAN, ocean.grid, light, bins)}
    if pool is not None and world.pool is not None:
        waters[POOL] = water_light(world, POOL, pool.grid, light, bins)
    tops = {}
    for water in waters.values():
        for body_id, body in zip(water.body_ids, water.bodies):
            top = body.centre[2] + body.world_half_extent[2]
            if has_top_face(body) and body.light and body.light[-1].z == top:   # under water: its top face is lit
                tops[body_id] = water.caustics(light, body.light[-1])
    bodies = tuple(BodyView(body_id, body.name, surface, body.shape, tuple(float(s) for s in body.size),
                            tuple(float(p) for p in body.position), tops.get(body_id),
                            tuple(float(q) for q in body.orientation))
                   for body_id, surface, body in world.bodies())
    timings["optics"] = 1e3 * (time.perf_counter() - start)
    camera_frame = None
    if camera is not None and camera.surface in waters:
        start = time.perf_counter()
        grid = ocean.grid if camera.surface == OCEAN else pool.grid
        camera_frame = camera_image(camera, waters[camera.surface], grid, light)
        timings["camera"] = 1e3 * (time.perf_counter() - start)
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
    pool_floor = waters[POOL].caustics(light) if POOL in waters else None
    return SceneFrame(ocean.t, ocean, pool, sph, bodies, waters[OCEAN].caustics(light), pool_floor,
                      world.sph_config, probes, timings, camera_frame)


def _centre(a: np.ndarray) -> float:
    return a[a.shape[0] // 2, a.shape[1] // 2]


class TestScene:
    """The scripted scene without ROS: ``frame(t)`` advances everything to simulated time t (>= the last one)."""

    __test__ = False   # not a pytest class

    def __init__(self, world: World, config: SceneConfig | None = None, light: LightConfig | None = None,
                 camera: CameraConfig | None = None, bins: int = CAUSTICS_BINS):
        self.world = world
        self.config = SceneConfig(script=True) if config is None else config
        self.light = LightConfig() if light is None else light
        self.camera = camera
        self.bins = bins
        self._next_image = 0.0   # scene time of the camera's next image (at camera.rate)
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
        camera = None
        if self.camera is not None and t >= self._next_image:
            camera = self.camera
            self._next_image = max(self._next_image + 1.0 / camera.rate, t)
        return scene_frame(self.world, self.light, ocean, pool, sph, timings, camera, self.bins)
