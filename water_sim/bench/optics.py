"""Light benchmarks. ``optics_caustics``: the caustic mesh of an n x n FFT-ocean tile into a periodic 2n x 2n map
(water_sim.optics.caustics_from_grid, Fresnel on), against the per-vertex bilinear splat it replaced in plain numpy
(np.add.at; 7-11% RMS off a dense ray trace where the mesh is within 2%). ``optics_shadows``: the same map with
four bodies' shadows and the bodies' own light slices (water_sim.scene.water_light); the note gives it without the
slices."""
from __future__ import annotations

import numpy as np

from water_sim.bench import BenchResult, median_ms
from water_sim.constants import WATER_REFRACTIVE_INDEX
from water_sim.optics import ReceiverGrid, caustics_from_grid, transmittance
from water_sim.surfaces.ocean import OceanConfig, build_ocean

OPTICS_SIZES = (128, 256, 512)
DEPTH = 8.0          # m, receiver plane z = -DEPTH
SUN = np.array([0.3, 0.1, -1.0]) / np.linalg.norm([0.3, 0.1, -1.0])


def numpy_caustics(grid, sun, plane_z, receiver: ReceiverGrid) -> np.ndarray:
    """The reference: the same refraction, Fresnel weight and periodic bilinear splat with whole-array numpy."""
    m = np.stack([grid.normal_x, grid.normal_y, grid.normal_z], -1).reshape(-1, 3).astype(np.float64)
    p = np.stack([grid.x, grid.y, grid.z], -1).reshape(-1, 3).astype(np.float64)
    eta = 1.0 / WATER_REFRACTIVE_INDEX
    c = -(m @ sun)
    cos_t = np.sqrt(1.0 - eta * eta * (1.0 - c * c))
    t = eta * sun + (eta * c - cos_t)[:, None] * m
    w = transmittance(np.clip(c, 0.0, 1.0), 1.0, WATER_REFRACTIVE_INDEX) * grid.jacobian.ravel()
    w *= grid.resolution ** 2 / receiver.bin_area
    lam = (plane_z - p[:, 2]) / t[:, 2]
    fx = (p[:, 0] + lam * t[:, 0] - receiver.origin[0]) / receiver.resolution - 0.5
    fy = (p[:, 1] + lam * t[:, 1] - receiver.origin[1]) / receiver.resolution - 0.5
    j0, i0 = np.floor(fx), np.floor(fy)
    wx, wy = fx - j0, fy - i0
    rows, cols = receiver.shape
    j0, i0 = j0.astype(np.int64) % cols, i0.astype(np.int64) % rows
    j1, i1 = (j0 + 1) % cols, (i0 + 1) % rows
    out = np.zeros(rows * cols)
    for ii, jj, ww in ((i0, j0, (1 - wx) * (1 - wy)), (i0, j1, wx * (1 - wy)), (i1, j0, (1 - wx) * wy),
                       (i1, j1, wx * wy)):
        np.add.at(out, ii * cols + jj, w * ww)
    return out.reshape(rows, cols).astype(np.float32)


def run(repeats: int | None = None, sizes=None):
    sizes = OPTICS_SIZES if not sizes else tuple(sizes)
    for n in sizes:
        # the node's default ocean: n^2 cells of 1 m, a moderate sea (JONSWAP, 12 m/s), choppy
        ocean = build_ocean(OceanConfig(grid_size=n, patch_size=float(n), choppiness=1.0))
        grid = ocean.grid(2.0)
        receiver = ReceiverGrid.covering(ocean.geometry, True, 2 * n)
        reps = repeats or (30 if n <= 256 else 10)
        fast = median_ms(lambda i: caustics_from_grid(grid, SUN, -DEPTH, receiver, periodic=True), reps)
        ref_reps = repeats or (10 if n <= 256 else 3)
        ref = median_ms(lambda i: numpy_caustics(grid, SUN, -DEPTH, receiver), ref_reps, warmup=1)
        mean = float(caustics_from_grid(grid, SUN, -DEPTH, receiver, periodic=True).mean(dtype=np.float64))
        yield BenchResult("optics_caustics", n, fast, ref, reps, f"[{2 * n}^2 map, mean irradiance {mean:.4f}]")
        if n == 256:
            yield _shadows(n, repeats or 20)


def _shadows(n: int, reps: int) -> BenchResult:
    """Four bodies on the ocean (two boxes, two spheres, floating and submerged) over its 2n x 2n floor map."""
    from water_sim.optics.underwater import LightConfig
    from water_sim.scene import water_light
    from water_sim.world import OCEAN, World
    world = World(OceanConfig(grid_size=n, patch_size=float(n), choppiness=1.0))
    for k, (shape, size, density) in enumerate((("box", (6.0, 3.0, 1.5), 400.0), ("sphere", (1.5,), 500.0),
                                                ("box", (2.0, 2.0, 2.0), 2000.0), ("sphere", (1.0,), 3000.0))):
        world.spawn_body(OCEAN, shape, size, density, (-30.0 + 20.0 * k, 10.0 - 5.0 * k, -1.0 - 2.0 * k),
                         (0.0, 0.0, 0.0), f"body{k}", 0.0)
    light = LightConfig(ocean_floor_depth=DEPTH)
    grid = world.step(0.5).grid
    fast = median_ms(lambda i: water_light(world, OCEAN, grid, light, 2 * n), reps)
    alone = median_ms(lambda i: water_light(world, OCEAN, grid, light, 2 * n, bodies_lit=False), reps)
    return BenchResult("optics_shadows", 4, fast, None, reps,
                       f"[{2 * n}^2 floor map with 4 bodies' shadows and their light; without their slices "
                       f"{alone:.2f} ms]",
                       extra={"without_slices_ms": round(alone, 3)})
