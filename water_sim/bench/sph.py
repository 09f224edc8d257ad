"""SPH benchmarks (2D, float32): one WCSPH step, one PBF substep and one DFSPH step per particle count on a Martin &
Moyce dam break (column a x 2a, a = spacing sqrt(n / 2), spacing 5 mm, tank 4a long), in particle-steps per second
with the split neighbour search / density / forces / integration (PBF: density = the constraint passes'
density+lambda, forces = their position corrections, integration = velocity update + XSPH; DFSPH: neighbours =
sort + tables, density = density, alpha factor and table gradients, divergence / pressure = the two Jacobi solvers,
integration = viscosity, gravity and advection); then the real-time factor (simulated seconds per wall second) of a
20k-particle dam break over 1 simulated second in 1/60 s frames: PBF at its default settings (8 substeps,
3 iterations) and at a cheaper 3-substep setting, DFSPH at its defaults (CFL 0.4, mean density error target 0.1 %),
each with the density error it reaches (mean / max compression at the worst frame). DFSPH also at the same 20k
particles with a 10x coarser spacing (5 cm, a = 5 m: a larger dam, NOT the benchmark scale), which shows how the
CFL step (~ sqrt(spacing) at a fixed particle count) sets the real-time factor.
No reference implementation: reference_median_ms is null."""
from __future__ import annotations

import math
import time

from water_sim.bench import BenchResult, median_ms
from water_sim.particles import ParticleFluid, SPHConfig
from water_sim.particles.pbf import PBFSettings

SPH_SIZES = (5_000, 20_000, 50_000, 100_000)
SPACING = 0.005
REALTIME_N = 20_000
REALTIME_SIM_S = 1.0


def _dam_break(n: int, solver: str, spacing: float = SPACING, **extra) -> ParticleFluid:
    a = spacing * math.sqrt(n / 2.0)
    cfg = SPHConfig(scene="dam_break", solver=solver, dimensions=2, particle_spacing=spacing, column_width=a,
                    column_height=2 * a, tank_length=4 * a, tank_height=2.4 * a, max_particles=max(n + 10, 1000),
                    **extra)
    return ParticleFluid(cfg)


def _split(solver, steps: int) -> str:
    t = solver.timings
    return ", ".join(f"{k[:5]} {1e3 * v / steps:.2f}" for k, v in t.items()) + " ms"


def _step_rows(solver_name: str, sizes, repeats):
    for n in sizes:
        fluid = _dam_break(n, solver_name)
        s = fluid.solver
        fluid.advance_to(0.02)                     # compile + leave the initial lattice
        for k in s.timings:
            s.timings[k] = 0.0
        reps = repeats or (30 if n <= 20_000 else 10)
        before = s.steps
        ms = median_ms(lambda i: s.step(), reps)
        steps = s.steps - before
        rate = s.n / (ms * 1e-3)
        extra = f", {s.iterations} iterations" if solver_name == "pbf" else ""
        if solver_name == "dfsph":
            extra = f", last step {s.iterations} density + {s.div_iterations} divergence iterations"
        yield BenchResult(f"sph_{solver_name}_step", s.n, ms, None, reps,
                          f"[{rate / 1e6:.2f} M particle-steps/s; {_split(s, steps)}{extra}; 2D]",
                          {"particle_steps_per_s": rate,
                           "split_ms": {k: 1e3 * v / max(steps, 1) for k, v in s.timings.items()}})


def _frames(fluid: ParticleFluid, repeats):
    """Run the dam break frame by frame (after one 1/60 s frame of compilation); returns (wall s, frames, worst mean,
    worst max, mean of the frames' mean errors)."""
    fluid.advance_to(1.0 / 60.0)
    sim = REALTIME_SIM_S if not repeats else max(1, repeats) / 60.0
    start = time.perf_counter()
    worst_mean, worst_max, means = 0.0, 0.0, []
    frames = int(round(sim * 60))
    for k in range(frames):
        fluid.advance_to((k + 2) / 60.0)
        mean, mx = fluid.density_error()
        worst_mean, worst_max = max(worst_mean, mean), max(worst_max, mx)
        means.append(mean)
    return time.perf_counter() - start, frames, worst_mean, worst_max, sum(means) / len(means)


def _realtime_row(substeps: int, repeats):
    fluid = _dam_break(REALTIME_N, "pbf", solver_settings=PBFSettings(substeps=substeps))
    wall, frames, worst_mean, worst_max, avg = _frames(fluid, repeats)
    factor = frames / 60.0 / wall
    return BenchResult(f"sph_pbf_realtime_s{substeps}", fluid.n_particles, 1e3 * wall / frames, None, frames,
                       f"[real-time factor {factor:.2f}x (ms per 1/60 s frame), density error mean/max over "
                       f"frames {100 * worst_mean:.2f}% / {100 * worst_max:.1f}%, final mean "
                       f"{100 * fluid.density_error()[0]:.2f}%; {substeps} substeps x "
                       f"{fluid.config.solver_settings.iterations} iterations; 2D dam break]",
                       {"real_time_factor": factor, "density_error_mean": worst_mean, "density_error_max": worst_max,
                        "density_error_mean_avg": avg})


def _dfsph_realtime_row(repeats, spacing: float = SPACING, name: str = "sph_dfsph_realtime"):
    fluid = _dam_break(REALTIME_N, "dfsph", spacing=spacing)
    steps0 = fluid.steps
    wall, frames, worst_mean, worst_max, avg = _frames(fluid, repeats)
    steps = fluid.steps - steps0
    factor = frames / 60.0 / wall
    a = spacing * math.sqrt(REALTIME_N / 2.0)
    return BenchResult(name, fluid.n_particles, 1e3 * wall / frames, None, frames,
                       f"[real-time factor {factor:.3f}x (ms per 1/60 s frame), {steps / (frames / 60.0):.0f} CFL "
                       f"steps per simulated s, {1e3 * wall / max(steps, 1):.2f} ms per step; density error (mean over "
                       f"particles) worst frame {100 * worst_mean:.2f}%, average {100 * avg:.2f}%, max "
                       f"{100 * worst_max:.1f}%; spacing {1e3 * spacing:.0f} mm, a = {a:.2f} m; 2D dam break]",
                       {"real_time_factor": factor, "density_error_mean": worst_mean, "density_error_max": worst_max,
                        "density_error_mean_avg": avg, "steps_per_sim_s": steps / (frames / 60.0),
                        "ms_per_step": 1e3 * wall / max(steps, 1), "spacing_m": spacing, "column_width_m": a})


def run(repeats: int | None = None, sizes=None):
    sizes = SPH_SIZES if not sizes else tuple(sizes)
    yield from _step_rows("wcsph", sizes, repeats)
    yield from _step_rows("pbf", sizes, repeats)
    yield from _step_rows("dfsph", sizes, repeats)
    yield _realtime_row(8, repeats)
    yield _realtime_row(3, repeats)
    yield _dfsph_realtime_row(repeats)
    yield _dfsph_realtime_row(repeats, 10 * SPACING, "sph_dfsph_realtime_a5m")
