"""Particle-water scenes and their validated configuration.

Coordinates: the world is z up. The tank's minimum corner is ``origin``; the tank is [0, L] x [0, W] x [0, H]
relative to it (L = tank_length along x, W = tank_width along y, H = tank_height along z), with a floor and four
walls (two in 2D) and an open top. A 2D fluid lives in the x-z plane at y = origin_y. Scenes:
  dam_break  a column column_width (a) x column_height against the x = 0 wall (full width in 3D), released at t = 0
             (Martin & Moyce 1952 use column_height = 2a, n^2 = 2, the default);
  tank       water column_height deep filling the tank, at rest;
  drop       the tank water column_height deep plus a disc/ball of diameter column_width whose centre is
             drop_height above the floor at the tank's centre, falling from rest.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from water_sim.config.schema import check_settings, per_choice, setting
from water_sim.constants import GRAVITY
from water_sim.particles.boundaries import box_obstacle, tank_walls
from water_sim.particles.solvers import SOLVERS

SCENES = ("dam_break", "tank", "drop")
MAX_PARTICLES = 250_000
"""Default cap on fluid particles (config.max_particles may lower or raise it up to HARD_MAX_PARTICLES)."""
HARD_MAX_PARTICLES = 2_000_000
TANK_LIMIT = 1000.0
"""m: the largest tank side (and obstacle size) accepted."""


@dataclass(frozen=True)
class SPHConfig:
    scene: str = setting("dam_break", "Particle scene", choices=SCENES)
    # DFSPH by default: at these defaults (a = 0.25 m, a/20) its dam-break front stays within 14 % of Martin &
    # Moyce over T = 1.5-3 with their late slope, and it has a pressure; WCSPH, the textbook reference, runs 21-39 %
    # ahead there (docs/references.md, section Dam break at the defaults)
    solver: str = setting("dfsph", "Particle solver", choices=SOLVERS)
    dimensions: int = setting(2, "2 (the x-z plane) or 3", low=2, high=3)
    particle_spacing: float = setting(0.0125, "Initial particle spacing", unit="m", low=0.001, high=1.0)
    column_width: float = setting(0.25, "Dam-break column width a / drop diameter", unit="m", low=0.001, high=100.0)
    column_height: float = setting(0.5, "Dam-break column height / tank water depth", unit="m", low=0.001,
                                   high=100.0)
    tank_length: float = setting(1.0, "Tank length along x", unit="m", low=0.01, high=TANK_LIMIT)
    tank_height: float = setting(0.6, "Tank height along z", unit="m", low=0.01, high=TANK_LIMIT)
    tank_width: float = setting(0.25, "Tank width along y (3D)", unit="m", low=0.01, high=TANK_LIMIT)
    origin: tuple = setting((0.0, 0.0, 0.0), "The tank's minimum corner in the world frame", unit="m", low=-1e6,
                            high=1e6, components=("x", "y", "z"))
    obstacle_x: float = setting(0.0, "Box obstacle on the tank floor: its near face from the tank's x = 0 wall",
                                unit="m", low=0.0, high=TANK_LIMIT)
    obstacle_width: float = setting(0.0, "Box obstacle length along x; 0 = no obstacle", unit="m", low=0.0,
                                    high=TANK_LIMIT)
    obstacle_height: float = setting(0.0, "Box obstacle height", unit="m", low=0.0, high=TANK_LIMIT)
    obstacle_y: float = setting(0.0, "Box obstacle (3D): its near face from the tank's y = 0 wall", unit="m",
                                low=0.0, high=TANK_LIMIT)
    obstacle_depth: float = setting(0.0, "Box obstacle (3D) extent along y; 0 = the tank's whole width", unit="m",
                                    low=0.0, high=TANK_LIMIT)
    drop_height: float | None = setting(None, "drop scene: centre height of the drop above the floor",
                                        unit="m", low=0.001, high=TANK_LIMIT, off=0.0)
    max_particles: int = setting(MAX_PARTICLES, "Cap on fluid particles (a larger scene is refused)", low=1,
                                 high=HARD_MAX_PARTICLES)
    gravity: float = setting(GRAVITY, "Gravitational acceleration", unit="m/s^2", low=0.0, high=100.0)
    solver_settings: object = per_choice("solver", SOLVERS)

    def __post_init__(self):
        check_settings(self)
        settings_type = SOLVERS[self.solver].Settings
        if self.solver_settings is None:
            object.__setattr__(self, "solver_settings", settings_type())
        elif not isinstance(self.solver_settings, settings_type):
            raise ValueError(f"solver_settings of {self.solver} must be a {settings_type.__name__}, got "
                             f"{type(self.solver_settings).__name__}")
        dx = self.particle_spacing
        dims = [self.tank_length, self.tank_height] + ([self.tank_width] if self.dimensions == 3 else [])
        if dx > min(dims) / 4.0:
            raise ValueError(f"particle_spacing {dx} m is too coarse for the tank (needs <= {min(dims) / 4} m)")
        if self.column_height > self.tank_height:
            raise ValueError(f"column_height {self.column_height} m exceeds tank_height {self.tank_height} m")
        if self.scene == "dam_break" and self.column_width > self.tank_length:
            raise ValueError(f"column_width {self.column_width} m exceeds tank_length {self.tank_length} m")
        if min(self.column_width, self.column_height) < 2.0 * dx:
            raise ValueError("the water column must be at least 2 particles wide and high")
        if self.scene == "drop":
            top = self.drop_centre_height() + 0.5 * self.column_width
            if top > self.tank_height or self.drop_centre_height() - 0.5 * self.column_width < self.column_height:
                raise ValueError("the drop must lie above the water and inside the tank")
            if self.column_width > min(dims[:1] + dims[2:]):
                raise ValueError("the drop is wider than the tank")
        if self.obstacle_width > 0.0:
            if self.obstacle_width < 2 * dx or self.obstacle_height < 2 * dx:
                raise ValueError(f"the obstacle must be at least 2 spacings ({2 * dx} m) long and high")
            if self.obstacle_x + self.obstacle_width > self.tank_length or self.obstacle_height > self.tank_height:
                raise ValueError("the obstacle must lie inside the tank")
            if self.dimensions == 3 and self.obstacle_y + self._obstacle_y_extent() > self.tank_width:
                raise ValueError("the obstacle must lie inside the tank's width")
        n = self.estimated_particles()
        if n > self.max_particles:
            raise ValueError(f"the scene needs ~{n} particles > max_particles {self.max_particles}; use a coarser "
                             f"particle_spacing")

    def _obstacle_y_extent(self) -> float:
        return self.obstacle_depth if self.obstacle_depth > 0.0 else self.tank_width - self.obstacle_y

    @property
    def obstacles(self) -> tuple:
        """The obstacle boxes ((x0, y0, z0), (x1, y1, z1)) in world coordinates (y ignored in 2D)."""
        if self.obstacle_width <= 0.0 or self.obstacle_height <= 0.0:
            return ()
        ox, oy, oz = (float(c) for c in self.origin)
        x0, y0 = ox + self.obstacle_x, oy + self.obstacle_y
        return (((x0, y0, oz), (x0 + self.obstacle_width, y0 + self._obstacle_y_extent(), oz + self.obstacle_height)),)

    def drop_centre_height(self) -> float:
        return self.drop_height if self.drop_height is not None else self.column_height + self.column_width

    def estimated_particles(self) -> int:
        dx, d = self.particle_spacing, self.dimensions
        width = self.tank_width if d == 3 else 1.0
        if self.scene == "dam_break":
            vol = self.column_width * self.column_height * width
        else:
            vol = self.tank_length * self.column_height * width
            if self.scene == "drop":
                r = 0.5 * self.column_width
                vol += (math.pi * r * r) if d == 2 else (4.0 / 3.0 * math.pi * r ** 3)
        return int(vol / dx ** d) + 1

    def estimated_boundary_particles(self, layers: int = 2) -> int:
        """Wall and obstacle particles (boundaries.py: ``layers`` layers outside the tank's floor and side walls,
        inside each obstacle's surface), from the areas, before any is made."""
        dx, t = self.particle_spacing, layers * self.particle_spacing
        length, height = self.tank_length, self.tank_height
        if self.dimensions == 2:
            volume = (length + 2 * t) * t + 2 * height * t
            for lo, hi in self.obstacles:
                volume += 2 * ((hi[0] - lo[0]) + (hi[2] - lo[2])) * t
            return int(volume / dx ** 2) + 1
        width = self.tank_width
        volume = (length + 2 * t) * (width + 2 * t) * t + 2 * (width + 2 * t) * height * t + 2 * length * height * t
        for lo, hi in self.obstacles:
            a, b, c = (hi[k] - lo[k] for k in range(3))
            volume += 2 * (a * b + b * c + a * c) * t
        return int(volume / dx ** 3) + 1

    def estimated_neighbour_cells(self) -> int:
        """Cells of the neighbour grid (cell = kernel support 2 spacings) over the tank and its walls."""
        cell, pad = 2.0 * self.particle_spacing, 4.0 * self.particle_spacing
        sides = [self.tank_length, self.tank_height] + ([self.tank_width] if self.dimensions == 3 else [])
        return math.prod(math.ceil((side + pad) / cell) + 1 for side in sides)

    def v_max_expected(self) -> float:
        """Free-fall speed sqrt(2 g H) from the highest fluid point (the WCSPH speed-of-sound estimate)."""
        top = self.column_height
        if self.scene == "drop":
            top = self.drop_centre_height() + 0.5 * self.column_width
        return math.sqrt(2.0 * max(self.gravity, 0.5) * top)


@dataclass
class SceneGeometry:
    fluid: np.ndarray          # (n, dim) internal coordinates (relative to origin; 2D: (x, z))
    boundary: np.ndarray       # (m, dim)
    domain_hi: np.ndarray      # (dim,) tank extent
    dim: int = 2
    notes: dict = field(default_factory=dict)


def _block(lo, hi, dx):
    axes = [lo_k + (np.arange(max(0, int(math.floor((hi_k - lo_k) / dx + 1e-6)))) + 0.5) * dx
            for lo_k, hi_k in zip(lo, hi)]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def build_scene(cfg: SPHConfig) -> SceneGeometry:
    d, dx = cfg.dimensions, cfg.particle_spacing
    L, H, W = cfg.tank_length, cfg.tank_height, cfg.tank_width
    if d == 2:
        hi = np.array([L, H])
        col = (cfg.column_width, cfg.column_height)
        tank = (L, cfg.column_height)
    else:
        hi = np.array([L, W, H])
        col = (cfg.column_width, W, cfg.column_height)
        tank = (L, W, cfg.column_height)
    if cfg.scene == "dam_break":
        fluid = _block(np.zeros(d), col, dx)
    else:
        fluid = _block(np.zeros(d), tank, dx)
        if cfg.scene == "drop":
            r = 0.5 * cfg.column_width
            centre = hi / 2.0
            centre[-1] = cfg.drop_centre_height()
            ball = _block(centre - r, centre + r, dx)
            ball = ball[np.sum((ball - centre) ** 2, axis=1) <= r * r]
            fluid = np.concatenate([fluid, ball], axis=0)
    walls = [tank_walls(d, dx, L, H, W)]
    origin = np.asarray(cfg.origin, np.float64)
    for lo_w, hi_w in cfg.obstacles:
        lo_w = np.asarray(lo_w, np.float64) - origin
        hi_w = np.asarray(hi_w, np.float64) - origin
        if d == 2:
            lo_w, hi_w = lo_w[[0, 2]], hi_w[[0, 2]]
        box = box_obstacle(lo_w, hi_w, dx)
        walls.append(box)
        inside = np.all((fluid > lo_w - 0.5 * dx) & (fluid < hi_w + 0.5 * dx), axis=1)
        fluid = fluid[~inside]
    return SceneGeometry(fluid, np.concatenate(walls, axis=0), hi, d)
