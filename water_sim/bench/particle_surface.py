"""Water-surface reconstruction from particles (particles/surface.py) per published frame, at 20k and 100k
particles, 2D (colour field + marching squares) and 3D (splashsurf through pysplashsurf): a dam-break column a x 2a
(x W in 3D) at 5 mm spacing with every particle jittered by up to 0.3 spacings (seeded), so the field is not a
lattice's. Reference: one DFSPH step of the same column at its start (what a frame costs at least), in the same run."""
from __future__ import annotations

import math

import numpy as np

from water_sim.bench import BenchResult, median_ms
from water_sim.particles import ParticleFluid, SPHConfig
from water_sim.particles.surface import reconstruct

SIZES = (20_000, 100_000)
SPACING = 0.005


def _column(n: int, dimensions: int) -> ParticleFluid:
    if dimensions == 2:
        a = SPACING * math.sqrt(n / 2.0)
        width = 0.25
    else:
        a = SPACING * (n / 2.0) ** (1.0 / 3.0)   # a x a x 2a
        width = a
    cfg = SPHConfig(scene="dam_break", solver="dfsph", dimensions=dimensions, particle_spacing=SPACING,
                    column_width=a, column_height=2 * a, tank_length=4 * a, tank_height=2.4 * a, tank_width=width,
                    max_particles=max(n + 10, 1000))
    return ParticleFluid(cfg)


def run(repeats: int | None = None, sizes=None):
    rng = np.random.default_rng(7)
    for dimensions in (2, 3):
        for n in sizes or SIZES:
            fluid = _column(n, dimensions)
            cfg = fluid.config
            positions = fluid.positions.astype(np.float64)
            jitter = rng.uniform(-0.3, 0.3, positions.shape) * SPACING
            if dimensions == 2:
                jitter[:, 1] = 0.0
            positions += jitter
            reconstruct(positions, SPACING, dimensions, cfg.origin, cfg.tank_length, cfg.tank_width)   # compile
            reps = repeats or (10 if n <= 20_000 else 3)
            surface = reconstruct(positions, SPACING, dimensions, cfg.origin, cfg.tank_length, cfg.tank_width)
            ms = median_ms(lambda i: reconstruct(positions, SPACING, dimensions, cfg.origin, cfg.tank_length,
                                                 cfg.tank_width), reps)
            fluid.solver.step()                           # compile
            ref = median_ms(lambda i: fluid.solver.step(), max(3, reps // 2))
            volume = fluid.n_particles * SPACING ** dimensions
            yield BenchResult(f"sph_surface_{dimensions}d", fluid.n_particles, ms, ref, reps,
                              f"[{len(surface.triangles)} triangles, enclosed {surface.enclosed / volume - 1:+.1%} "
                              f"of the particles' volume; reference: one DFSPH step of the column]",
                              {"triangles": len(surface.triangles),
                               "enclosed_error": surface.enclosed / volume - 1.0})
