"""WCSPH hydrostatics, momentum conservation, EOS edge cases, the blow-up guard and config validation; PBF and
Lennard-Jones tanks at rest."""
import math

import numpy as np
import pytest

from water_sim.particles import ParticleFluid, SPHConfig
from water_sim.particles.wcsph import WCSPH

TANK = dict(scene="tank", particle_spacing=0.01, column_height=0.3, tank_length=0.4, tank_height=0.4)


@pytest.fixture(scope="module")
def settled_tank():
    """1200-particle 2D WCSPH tank settled for 1 s, pressure averaged over the next 0.2 s (several acoustic
    periods 4 H / c = 0.05 s, so the residual ringing averages out)."""
    f = ParticleFluid(SPHConfig(solver="wcsph", **TANK))
    f.advance_to(1.0)
    acc = np.zeros(f.n_particles)
    times = np.arange(1.01, 1.205, 0.01)
    for t in times:
        f.advance_to(t)
        acc += f.pressure
    return f, acc / len(times)


@pytest.mark.validation
def test_hydrostatic_pressure(settled_tank):
    f, p = settled_tank
    z = f.positions[:, 2].astype(np.float64)
    surface = TANK["column_height"]
    depth = surface - z
    # 5-layer bands below the first 5 layers (depth >= 5 spacings): mean p = rho g depth within 5 %. Single
    # particles scatter by ~+-7 % around it (the packing is no longer a lattice), so bands, not particles.
    for d0 in np.arange(0.05, 0.3, 0.05):
        band = (depth >= d0) & (depth < d0 + 0.05)
        assert band.sum() > 150
        ratio = p[band].mean() / (1000.0 * 9.81 * depth[band].mean())
        assert ratio == pytest.approx(1.0, abs=0.05), (d0, ratio)
    slope = np.polyfit(depth[depth > 0.05], p[depth > 0.05], 1)[0]
    assert slope == pytest.approx(9810.0, rel=0.05)


@pytest.mark.validation
def test_hydrostatic_density_error(settled_tank):
    f, _ = settled_tank
    mean, worst = f.density_error()
    assert worst <= 0.01 and mean <= 0.005
    mean_abs, worst_abs = f.density_error("absolute")      # includes the free surface's kernel deficit
    assert mean_abs >= mean and worst_abs > 0.1
    with pytest.raises(ValueError):
        f.density_error("relative")
    assert f.failed is None and f.solver.max_speed() < 0.2
    pos = f.positions
    assert np.all(np.isfinite(pos)) and pos[:, 2].min() > 0.0 and pos[:, 0].min() > 0.0 and pos[:, 0].max() < 0.4


@pytest.mark.unit
def test_momentum_conserved_without_walls():
    """A free 2D blob in zero gravity with random velocities: every pair force is bitwise antisymmetric (same
    float32 operations on x_ij = -x_ji), so total momentum changes only by the float32 rounding of the per-particle
    sums, ~1e-7 of sum m |v| per step, random-walking: after 300 steps <~ 1e-7 sqrt(300 n) relative per particle,
    i.e. well below 1e-5 of the momentum scale m sum |v|."""
    rng = np.random.default_rng(0)
    dx = 0.01
    g = np.stack(np.meshgrid(np.arange(30), np.arange(30), indexing="ij"), -1).reshape(-1, 2) * dx + 0.5
    blob = g[np.sum((g - g.mean(0)) ** 2, axis=1) < (0.14) ** 2]
    s = WCSPH(blob, np.zeros((0, 2)), 2, dx, (1.3, 1.3), v_max_expected=1.0, gravity=0.0)
    s.v[:2] = rng.normal(0.0, 0.3, (2, s.n)).astype(np.float32)
    s.v[:2] += np.array([[0.2], [-0.1]], np.float32)
    p0 = s.mass * s.v.astype(np.float64).sum(axis=1)
    scale = s.mass * np.abs(s.v.astype(np.float64)).sum()
    for _ in range(300):
        s.step()
    p1 = s.mass * s.v.astype(np.float64).sum(axis=1)
    assert np.all(np.abs(p1 - p0) < 1e-5 * scale), (p1 - p0) / scale
    assert np.abs(s.v).max() > 0.05   # it did move


@pytest.mark.unit
def test_isolated_particle_feels_only_gravity_and_eos_clamps():
    s = WCSPH(np.array([[0.5, 0.5]]), np.zeros((0, 2)), 2, 0.01, (1.0, 1.0), v_max_expected=1.0)
    s.step(1e-4)
    assert s.rho[0] == pytest.approx(s.mass * s.kernel.poly6 * s.h ** 6, rel=1e-5)
    assert s.rho[0] < s.rho0 and s.p[0] == 0.0          # Tait below rest density is clamped to 0
    assert s.v[1, 0] == pytest.approx(-9.81e-4, rel=1e-5) and s.v[0, 0] == 0.0


@pytest.mark.unit
def test_speed_of_sound_and_time_step():
    f = ParticleFluid(SPHConfig(solver="wcsph", **TANK))
    s = f.solver
    assert s.c == pytest.approx(10.0 * math.sqrt(2 * 9.81 * 0.3))
    assert s.B == pytest.approx(1000.0 * s.c ** 2 / 7.0)
    assert s.stable_dt(0.0, 0.0) == pytest.approx(0.4 * s.h / s.c)
    assert s.stable_dt(5.0, 0.0) == pytest.approx(0.4 * s.h / (s.c + 5.0))


@pytest.mark.unit
def test_blow_up_guard_restores_and_stops():
    f = ParticleFluid(SPHConfig(solver="wcsph", **TANK))
    f.advance_to(0.01)
    good = f.positions.copy()
    f.solver.v[0, 5] = np.nan
    n = f.advance_to(0.02)                      # no exception
    assert f.failed and "blow-up" in f.failed
    assert np.array_equal(f.positions, good) and f.t == pytest.approx(0.01)
    assert f.advance_to(0.05) == 0 and f.behind_s == pytest.approx(0.04)
    assert n >= 0
    f.reset()
    assert f.failed is None and f.t == 0.0


@pytest.mark.unit
def test_advance_to_reports_lag_instead_of_skipping():
    f = ParticleFluid(SPHConfig(solver="wcsph", **TANK))
    n = f.advance_to(0.1, max_steps=10)
    assert n == 10 and f.t < 0.1 and f.behind_s == pytest.approx(0.1 - f.t)
    f.advance_to(0.1)
    assert f.t == 0.1 and f.behind_s == 0.0
    n = f.advance_to(0.3, max_wall_s=1e-6)                 # wall budget spent at once: it lags, and says so
    assert n <= 2 and f.behind_s == pytest.approx(0.3 - f.t) and f.behind_s > 0.19
    with pytest.raises(ValueError):
        f.advance_to(0.05)
    with pytest.raises(ValueError):
        f.advance_to(float("nan"))


@pytest.mark.unit
def test_disturb():
    f = ParticleFluid(SPHConfig(solver="wcsph", origin=(1.0, 2.0, -0.5), **TANK))
    assert np.allclose(f.positions[:, 1], 2.0)
    assert f.positions[:, 0].min() > 1.0 and f.positions[:, 2].min() > -0.5
    hit = f.disturb(1.2, 2.0, 0.05, 0.5)
    v = f.velocities
    assert hit > 0 and np.abs(v[:, 0]).max() <= 0.5 + 1e-6 and np.all(v[:, 1] == 0)
    x = f.positions[:, 0]
    assert np.all(v[x > 1.21, 0] >= 0) and np.all(v[x < 1.19, 0] <= 0)
    for bad in [(float("nan"), 2.0, 0.1, 0.1), (5.0, 2.0, 0.1, 0.1), (1.2, 2.0, 0.0, 0.1), (1.2, 2.0, 0.1, 50.0)]:
        with pytest.raises(ValueError):
            f.disturb(*bad)


@pytest.mark.unit
@pytest.mark.parametrize("kwargs", [
    dict(scene="pool"), dict(solver="sph"), dict(dimensions=4), dict(particle_spacing=0.0),
    dict(particle_spacing=float("nan")), dict(particle_spacing=0.5), dict(column_height=0.7),
    dict(column_width=2.0), dict(tank_length=-1.0), dict(origin=(0.0, 0.0)), dict(origin=(0, float("inf"), 0)),
    dict(particle_spacing=0.0002), dict(max_particles=0), dict(column_width=0.01),
    dict(scene="drop", column_height=0.5), dict(obstacle_x=0.5, obstacle_width=0.001, obstacle_height=0.1),
    dict(obstacle_x=0.9, obstacle_width=0.2, obstacle_height=0.1),
])
def test_bad_configs_refused(kwargs):
    with pytest.raises(ValueError):
        SPHConfig(**kwargs)


@pytest.mark.unit
def test_config_type_checked():
    with pytest.raises(TypeError):
        ParticleFluid({"scene": "tank"})


@pytest.mark.unit
def test_3d_tank_and_obstacle_run():
    f = ParticleFluid(SPHConfig(dimensions=3, scene="tank", particle_spacing=0.025, column_height=0.15,
                                tank_length=0.3, tank_height=0.3, tank_width=0.2,
                                obstacle_x=0.1, obstacle_width=0.1, obstacle_y=0.05, obstacle_depth=0.1,
                                obstacle_height=0.1))
    np.testing.assert_allclose(np.array(f.config.obstacles), [[[0.1, 0.05, 0.0], [0.2, 0.15, 0.1]]], atol=1e-12)
    assert f.positions.shape == (f.n_particles, 3)
    f.advance_to(0.05)
    assert f.failed is None and f.density_error()[1] < 0.03


@pytest.mark.validation
def test_pbf_tank_at_rest_keeps_density_error_at_real_time_settings():
    """PBF at its default (real-time) settings: 1/60 s frames, 8 substeps, 3 Jacobi iterations. The mean
    compression stays <= 1 %; single particles (the bottom layer, where Jacobi propagates the column's weight
    slowest) reach a few %."""
    cfg = SPHConfig(solver="pbf", **TANK)
    pbf = cfg.solver_settings
    assert pbf.frame_dt == pytest.approx(1 / 60) and pbf.substeps == 8 and pbf.iterations == 3
    f = ParticleFluid(cfg)
    errors = []
    for t in (0.25, 0.5, 0.75, 1.0):
        f.advance_to(t)
        errors.append(f.density_error())
    assert f.failed is None
    assert all(mean <= 0.01 for mean, _ in errors), errors
    assert all(worst <= 0.06 for _, worst in errors), errors
    assert f.solver.max_speed() < 1.0
    z = f.positions[:, 2]
    assert z.min() > 0.0 and abs(np.quantile(z, 0.99) - 0.29) < 0.02    # the surface stays where it was


@pytest.mark.unit
@pytest.mark.parametrize("solver, has_pressure", [("wcsph", True), ("dfsph", True), ("pbf", False),
                                                  ("lennard_jones", False)])
def test_only_solvers_with_an_equation_of_state_report_a_pressure(solver, has_pressure):
    """PBF (a position constraint) and the Lennard-Jones baseline (pair forces) have no pressure: None, not a
    field of zeros a user would read as "no load"."""
    f = ParticleFluid(SPHConfig(solver=solver, **TANK))
    f.advance_to(0.02)
    assert (f.pressure is not None) == has_pressure
    if has_pressure:
        assert f.pressure.shape == (f.n_particles,) and f.pressure.max() > 100.0   # ~rho g 0.3 m at the floor


@pytest.mark.validation
def test_lennard_jones_tank_settles():
    f = ParticleFluid(SPHConfig(solver="lennard_jones", **TANK))
    f.advance_to(0.3)
    top1 = float(np.quantile(f.positions[:, 2], 0.99))
    f.advance_to(0.6)
    top2 = float(np.quantile(f.positions[:, 2], 0.99))
    pos = f.positions
    assert f.failed is None and np.all(np.isfinite(pos))
    assert f.solver.max_speed() < 0.5 and abs(top2 - top1) < 0.005
    assert pos[:, 2].min() > 0.0 and 0.0 < pos[:, 0].min() and pos[:, 0].max() < 0.4
    assert 0.2 < top2 < 0.31


@pytest.mark.unit
@pytest.mark.parametrize("solver", ["wcsph", "pbf", "lennard_jones"])
def test_drop_scene_runs(solver):
    f = ParticleFluid(SPHConfig(scene="drop", solver=solver, particle_spacing=0.01, tank_length=0.6,
                                tank_height=0.6, column_height=0.15, column_width=0.16))
    z0 = f.positions[:, 2].max()
    f.advance_to(0.2)
    assert f.failed is None and f.positions[:, 2].max() < z0 and np.all(np.isfinite(f.velocities))


@pytest.mark.validation
def test_sph_bench_rows():
    from water_sim.bench import sph
    rows = list(sph.run(repeats=1, sizes=[2000]))
    assert [r.bench for r in rows] == ["sph_wcsph_step", "sph_pbf_step", "sph_dfsph_step", "sph_pbf_realtime_s8",
                                       "sph_pbf_realtime_s3", "sph_dfsph_realtime", "sph_dfsph_realtime_a5m"]
    assert all(r.median_ms > 0 and "particle-steps/s" in r.note for r in rows[:3])
    assert all("real-time factor" in r.note and r.extra["real_time_factor"] > 0 for r in rows[3:])
    assert 0.0 <= rows[5].extra["density_error_mean"] <= rows[5].extra["density_error_max"]
    assert all('"real_time_factor"' in r.as_json() for r in rows[3:])


@pytest.mark.unit
def test_pbf_never_takes_a_sliver_step():
    f = ParticleFluid(SPHConfig(solver="pbf", **TANK))
    dt = f.config.solver_settings.frame_dt / f.config.solver_settings.substeps
    assert f.advance_to(dt + 1e-9) == 1 and f.behind_s == pytest.approx(1e-9, abs=1e-12)
    assert f.advance_to(1.75 * dt) == 1 and f.t == pytest.approx(1.75 * dt) and f.behind_s == 0.0
    assert f.failed is None and f.solver.max_speed() < 1.0
