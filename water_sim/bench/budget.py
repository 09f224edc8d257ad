"""The budget's estimates (water_sim.budget) against what the parts measure on this machine: per configuration
the median frame time (ocean frame, pool steps over one 30 Hz period, the messages) and the peak of the memory
building and stepping allocate (tracemalloc, which sees numpy's buffers).

Rows: budget_<case> (n = grid or cell count; median_ms = measured frame ms; extra: estimated_ms,
measured_mib, estimated_mib). The estimate should bound the measurement (ratio >= 1) without being far above it.
"""
from __future__ import annotations

import time
import tracemalloc

import numpy as np

from water_sim import budget
from water_sim.bench import BenchResult
from water_sim.config import groups
from water_sim.world import World

RATE = 30.0
CASES = {
    "fft_256": {},
    "fft_512": {"ocean.grid_size": 512},
    "fft_1024": {"ocean.grid_size": 1024},
    "gerstner_256_w64": {"ocean.model": "gerstner", "ocean.wave_count": 64},
    "sinusoid_512_w128": {"ocean.model": "sinusoid", "ocean.wave_count": 128, "ocean.grid_size": 512},
    "pool_1cm": {"pool.enabled": True, "pool.resolution": 0.01},
}


def _frame(world: World, t: float) -> None:
    from water_sim.ros import messages  # message conversion is part of a frame (rclpy types, no node)

    snapshot = world.step(t)
    pool = world.step_pool(t)
    hdr = messages.header(t, "world")
    messages.height_image(snapshot.height_map, hdr)
    messages.surface_cloud(snapshot.grid, hdr)
    if pool is not None:
        messages.height_image(pool.height_map, hdr)
        messages.surface_cloud(pool.grid, hdr)


def run(repeats: int | None = None, sizes=None):
    from water_sim.ros import messages  # noqa: F401 - imported before memory is traced (rclpy's own objects)

    repeats = repeats or 7
    # One-time loading (numba kernels from their cache, FFT plans' wisdom) is the process's, not a configuration's.
    for change in CASES.values():
        warm = groups.world_config_from({**groups.defaults(), **change, "ocean.grid_size": 16})
        _frame(World(warm.ocean, warm.pool, warm.ripples, warm.sph), 0.0)
    for name, change in CASES.items():
        config = groups.world_config_from(dict(groups.defaults(), **change))
        estimate = budget.estimate(config, RATE)
        tracemalloc.start()
        world = World(config.ocean, config.pool, config.ripples, config.sph)
        _frame(world, 0.0)
        _frame(world, 1.0 / RATE)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        times = []
        for k in range(repeats):
            start = time.perf_counter()
            _frame(world, (k + 2) / RATE)
            times.append(time.perf_counter() - start)
        measured_ms = 1e3 * float(np.median(times))
        estimated_ms = 1e3 * estimate.frame_total
        # Messages are held in up to MESSAGE_COPIES frames in a running node; the measurement makes one at a time.
        n = config.ocean.grid_size if config.pool is None else int(round(config.pool.size_x / config.pool.resolution))
        yield BenchResult(f"budget_{name}", n, measured_ms, None, repeats,
                          f"estimated {estimated_ms:.1f} ms ({estimated_ms / measured_ms:.1f}x); memory measured "
                          f"{peak / budget.MIB:.0f} MiB (one frame of messages), estimated "
                          f"{estimate.memory_total / budget.MIB:.0f} MiB",
                          {"estimated_ms": round(estimated_ms, 3), "measured_mib": round(peak / budget.MIB, 1),
                           "estimated_mib": round(estimate.memory_total / budget.MIB, 1)})
