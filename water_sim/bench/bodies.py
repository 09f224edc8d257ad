"""Floating-body benchmarks: 20 bodies (spheres, boxes and cylinders) on the default FFT ocean stepped at the
world's body step (OCEAN_BODY_STEP, 20 Hz, sub-stepped inside), against sampling the ocean at the same points
alone; and 20 bodies in the default pool (10 x 6 m, 5 cm cells) stepped with its water, against the water's step
alone. A row meets its target when the bodies' step fits the step's own duration (ocean: <= 50 ms; pool: <= its
time step)."""
from __future__ import annotations

import numpy as np

from water_sim.bench import BenchResult, median_ms
from water_sim.surfaces.bodies import BodySystem
from water_sim.surfaces.ocean import OceanConfig, build_ocean
from water_sim.world import OCEAN_BODY_STEP, PoolConfig

BODIES = 20
SHAPES = (("sphere", (0.5,)), ("box", (2.0, 1.0, 0.6)), ("cylinder", (0.3, 2.0)))
POOL_SHAPES = (("sphere", (0.2,)), ("box", (0.4, 0.3, 0.2)), ("cylinder", (0.12, 0.5)))


def _spawn(system: BodySystem, shapes, xs, ys) -> None:
    for k, (x, y) in enumerate(zip(xs, ys)):
        shape, size = shapes[k % len(shapes)]
        system.spawn(shape, size, 500.0, (x, y, 0.0))


def run(repeats: int | None = None, sizes=None):
    reps = repeats or 30
    ocean = build_ocean(OceanConfig())
    system = BodySystem(ocean, time_step=OCEAN_BODY_STEP)
    rng = np.random.default_rng(3)
    _spawn(system, SHAPES, rng.uniform(-100.0, 100.0, BODIES), rng.uniform(-100.0, 100.0, BODIES))
    points = np.concatenate([b.position + b.mesh[0] @ b.rotation.T for b in system.bodies.values()])
    fast = median_ms(lambda i: system.step(1), reps)
    ref = median_ms(lambda i: ocean.sample(points[:, 0], points[:, 1], 1000.0 + 0.01 * i), reps)
    yield BenchResult("bodies_ocean", BODIES, fast, ref, reps,
                      f"[{1000.0 / fast:.0f} steps/s of {1.0 / OCEAN_BODY_STEP:.0f} Hz; reference: the ocean "
                      f"sampled at the {len(points)} mesh vertices]")

    pool = PoolConfig().build()
    bodies = BodySystem(pool)
    (ox, oy), (sx, sy) = pool.geometry.origin, pool.geometry.size
    gx, gy = np.meshgrid(np.linspace(ox + 1.0, ox + sx - 1.0, 5), np.linspace(oy + 1.0, oy + sy - 1.0, 4))
    _spawn(bodies, POOL_SHAPES, gx.ravel(), gy.ravel())
    bodies.step(10)
    fast = median_ms(lambda i: bodies.step(1), reps)
    water = PoolConfig().build()
    ref = median_ms(lambda i: water.step(1), reps)
    yield BenchResult("bodies_pool", BODIES, fast, ref, reps,
                      f"[{1000.0 / fast:.0f} steps/s of {1.0 / pool.time_step:.0f} Hz; reference: the water's "
                      f"step alone]")
