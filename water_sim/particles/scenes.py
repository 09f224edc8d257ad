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

from water_sim.constants import GRAVITY
from water_sim.particles.boundaries import box_obstacle, tank_walls

SCENES = ("dam_break", "tank", "drop")
SOLVERS = ("wcsph", "pbf", "dfsph", "lennard_jones")
MAX_PARTICLES = 250_000
"""Default cap on fluid particles (config.max_particles may lower or raise it up to HARD_MAX_PARTICLES)."""
HARD_MAX_PARTICLES = 2_000_000


def _finite_positive(name, value):
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {value}")
    return value


@dataclass(frozen=True)
class SPHConfig:
    scene: str = "dam_break"
    solver: str = "wcsph"
    dimensions: int = 2
    particle_spacing: float = 0.0125     # m
    column_width: float = 0.25           # m (dam break a; drop diameter)
    column_height: float = 0.5           # m (dam break column; tank / drop water depth)
    tank_length: float = 1.0             # m, along x
    tank_height: float = 0.6             # m, along z
    tank_width: float = 0.25             # m, along y (3D only)
    origin: tuple = (0.0, 0.0, 0.0)      # the tank's minimum corner (x, y, z), world coordinates
    obstacles: tuple = ()                # ((x0, y0, z0), (x1, y1, z1)) world boxes; y ignored in 2D
    drop_height: float | None = None     # drop scene: centre height above the floor (default: depth + diameter)
    viscosity: float = 0.08              # WCSPH/LJ artificial viscosity alpha
    pbf_iterations: int = 3
    pbf_substeps: int = 8
    frame_dt: float = 1.0 / 60.0         # PBF step = frame_dt / pbf_substeps
    xsph: float = 0.02                   # PBF XSPH viscosity c
    dfsph_max_error: float = 0.001       # DFSPH density solver: mean compression target (fraction of rho0)
    dfsph_max_div_error: float = 0.001   # DFSPH divergence solver: mean dt * div(v) target
    dfsph_max_iterations: int = 100      # per solver and step
    dfsph_viscosity: float = 1e-4        # DFSPH kinematic viscosity nu (m^2/s), fluid and walls
    dfsph_xsph: float = 0.02             # DFSPH XSPH velocity smoothing c per step
    dfsph_max_dt: float = 0.005          # s, DFSPH step cap (the step is CFL-adaptive below it)
    cfl: float = 0.4                     # DFSPH step dt = cfl spacing / max speed
    max_particles: int = MAX_PARTICLES
    gravity: float = GRAVITY

    def __post_init__(self):
        if self.scene not in SCENES:
            raise ValueError(f"scene must be one of {SCENES}, got {self.scene!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {self.solver!r}")
        if self.dimensions not in (2, 3):
            raise ValueError(f"dimensions must be 2 or 3, got {self.dimensions!r}")
        dx = _finite_positive("particle_spacing", self.particle_spacing)
        for name in ("column_width", "column_height", "tank_length", "tank_height", "tank_width", "frame_dt"):
            _finite_positive(name, getattr(self, name))
        if len(self.origin) != 3 or not all(math.isfinite(float(c)) for c in self.origin):
            raise ValueError(f"origin must be 3 finite numbers (x, y, z), got {self.origin!r}")
        if not (math.isfinite(self.gravity) and 0.0 <= self.gravity <= 100.0):
            raise ValueError(f"gravity must be in [0, 100] m/s^2, got {self.gravity}")
        if not (0.0 <= self.viscosity <= 1.0) or not (0.0 <= self.xsph <= 0.5):
            raise ValueError("viscosity must be in [0, 1] and xsph in [0, 0.5]")
        if not (1 <= int(self.pbf_iterations) <= 100 and 1 <= int(self.pbf_substeps) <= 100):
            raise ValueError("pbf_iterations and pbf_substeps must be in [1, 100]")
        for name, lo, hi in (("dfsph_max_error", 1e-5, 0.05), ("dfsph_max_div_error", 1e-5, 0.05),
                             ("dfsph_viscosity", 0.0, 0.1), ("dfsph_max_dt", 1e-5, 0.05), ("cfl", 0.05, 1.0),
                             ("dfsph_xsph", 0.0, 0.5)):
            val = float(getattr(self, name))
            if not (math.isfinite(val) and lo <= val <= hi):
                raise ValueError(f"{name} must be in [{lo}, {hi}], got {val}")
        if not 1 <= int(self.dfsph_max_iterations) <= 1000:
            raise ValueError("dfsph_max_iterations must be in [1, 1000]")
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
        for box in self.obstacles:
            lo, hi = (np.asarray(c, np.float64) for c in box)
            if lo.shape != (3,) or hi.shape != (3,) or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))) \
                    or np.any(hi[[0, 2]] - lo[[0, 2]] < 2 * dx):
                raise ValueError(f"obstacle {box!r} must be ((x0, y0, z0), (x1, y1, z1)) with x1 - x0, z1 - z0 >= "
                                 f"2 spacings")
        if not (1 <= int(self.max_particles) <= HARD_MAX_PARTICLES):
            raise ValueError(f"max_particles must be in [1, {HARD_MAX_PARTICLES}]")
        n = self.estimated_particles()
        if n > self.max_particles:
            raise ValueError(f"the scene needs ~{n} particles > max_particles {self.max_particles}; use a coarser "
                             f"particle_spacing")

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
