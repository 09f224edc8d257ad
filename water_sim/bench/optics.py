"""Caustics benchmark: photon splatting of an n x n FFT-ocean grid into an equal periodic receiver
(water_sim.optics.caustics_from_grid, Fresnel on) against a plain numpy version of the same splat (np.add.at)."""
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
        ocean = build_ocean(OceanConfig(grid_size=n, patch_size=n * 0.25, choppiness=1.0))
        grid = ocean.grid(2.0)
        receiver = ReceiverGrid.covering(ocean.geometry, True)
        reps = repeats or (50 if n <= 256 else 20)
        fast = median_ms(lambda i: caustics_from_grid(grid, SUN, -DEPTH, receiver), reps)
        ref_reps = repeats or (10 if n <= 256 else 5)
        ref = median_ms(lambda i: numpy_caustics(grid, SUN, -DEPTH, receiver), ref_reps, warmup=1)
        diff = float(np.abs(caustics_from_grid(grid, SUN, -DEPTH, receiver)
                            - numpy_caustics(grid, SUN, -DEPTH, receiver)).max())
        yield BenchResult("optics_caustics", n, fast, ref, reps, f"[max |fast - numpy| {diff:.1e}]")
