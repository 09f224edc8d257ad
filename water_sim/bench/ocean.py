"""Ocean benchmarks: FFT frame (height, displacement, slopes, normals, Jacobian) per N against the numpy reference,
Gerstner W = 32 on 256^2 against its numpy reference, and sample() of 10^4 points with displacement inversion."""
from __future__ import annotations

import numpy as np

from water_sim.bench import BenchResult, median_ms
from water_sim.surfaces import reference
from water_sim.surfaces.fft_ocean import FFTOcean
from water_sim.surfaces.lattice import draw_components
from water_sim.surfaces.sea_state import SeaState
from water_sim.surfaces.wave_sum import GerstnerWaves

FFT_SIZES = (128, 256, 512, 1024)
SEA_STATE = SeaState(spectrum="jonswap", wind_speed=10.0, fetch=100_000.0)
SAMPLE_POINTS = 10_000


def _time(i: int) -> float:
    """A new time every call, so no frame cache is hit."""
    return 10.0 + 0.0167 * i


def run(repeats: int | None = None, sizes=None):
    sizes = FFT_SIZES if not sizes else tuple(sizes)
    for n in sizes:
        ocean = FFTOcean(SEA_STATE, grid_size=n, patch_size=float(n), choppiness=1.0, seed=1)
        fast = median_ms(lambda i: ocean.grid(_time(i)), repeats or (50 if n <= 512 else 20))
        ref_repeats = repeats or (10 if n <= 256 else 5 if n <= 512 else 3)
        ref = median_ms(lambda i: reference.fft_ocean_frame(ocean.h0, float(n), _time(i), 1.0), ref_repeats,
                        warmup=1)
        yield BenchResult("ocean_fft_frame", n, fast, ref, repeats or (50 if n <= 512 else 20),
                          f"[{ocean.fft_backend}]")

    n = 256
    waves = draw_components(SEA_STATE, 32, n, float(n), seed=1)
    gerstner = GerstnerWaves(waves, n, float(n), choppiness=1.0)
    xs, ys = gerstner.geometry.cell_centres()
    fast = median_ms(lambda i: gerstner.grid(_time(i)), repeats or 50)
    ref = median_ms(lambda i: reference.gerstner_frame(waves, gerstner.steepness, xs, ys, _time(i)),
                    repeats or 5, warmup=1)
    yield BenchResult("ocean_gerstner32", n, fast, ref, repeats or 50)

    rng = np.random.default_rng(0)
    ocean = FFTOcean(SEA_STATE, grid_size=256, patch_size=256.0, choppiness=1.0, seed=1)
    px = rng.uniform(-128.0, 128.0, SAMPLE_POINTS)
    py = rng.uniform(-128.0, 128.0, SAMPLE_POINTS)
    fast = median_ms(lambda i: ocean.sample(px, py, _time(i)), repeats or 20)
    yield BenchResult("ocean_fft_sample", SAMPLE_POINTS, fast, None, repeats or 20,
                      "N=256 frame + velocity + inversion at a new time each call")
    fast = median_ms(lambda i: gerstner.sample(px, py, _time(i)), repeats or 20)
    yield BenchResult("ocean_gerstner_sample", SAMPLE_POINTS, fast, None, repeats or 20, "W=32")
