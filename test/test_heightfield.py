"""Height-field water (Mueller-Fischer 2008) against analytic numbers: shallow-water wave speed sqrt(g h), volume
conservation of reflecting walls, the 2D stability bound, Mur absorbing walls, damping decay; and input checks."""
import math

import numpy as np
import pytest

from water_sim.constants import GRAVITY
from water_sim.surfaces.heightfield import DEFAULT_CFL, MAX_STEPS_PER_CALL, HeightField

pytestmark = pytest.mark.unit


def _state(hf):
    return hf.height.copy(), hf.velocity.copy(), hf.t, hf.steps_taken


def _assert_unchanged(hf, before):
    after = _state(hf)
    assert np.array_equal(after[0], before[0]) and np.array_equal(after[1], before[1])
    assert after[2:] == before[2:]


def test_default_step_is_below_the_2d_stability_bound():
    hf = HeightField(10.0, 5.0, 0.1, 1.0)
    c = math.sqrt(GRAVITY * 1.0)
    assert hf.geometry.shape == (50, 100)
    assert hf.wave_speed == pytest.approx(c)
    # docs/references.md, Height field: the 2D explicit scheme is stable only for c dt / dx <= 1/sqrt(2); default
    # is 90% of it.
    assert hf.cfl == pytest.approx(0.9 / math.sqrt(2.0))
    assert DEFAULT_CFL < 1.0 / math.sqrt(2.0)


def test_too_large_internal_step_is_refused():
    bound = 0.1 / (math.sqrt(GRAVITY) * math.sqrt(2.0))
    with pytest.raises(ValueError, match="stability bound"):
        HeightField(10.0, 10.0, 0.1, 1.0, time_step=1.01 * bound)
    # The talk's 1D bound c dt < dx is too loose in 2D: dt = 0.9 dx / c must be refused as well.
    with pytest.raises(ValueError, match="stability bound"):
        HeightField(10.0, 10.0, 0.1, 1.0, time_step=0.9 * 0.1 / math.sqrt(GRAVITY))
    HeightField(10.0, 10.0, 0.1, 1.0, time_step=bound)   # the bound itself is allowed


def test_wave_front_travels_at_shallow_water_speed():
    """A point disturbance in a large pool: the radius where |u| first exceeds a threshold grows at c = sqrt(g h)
    (3.132 m/s at h = 1 m, docs/references.md, Height field). The fit starts at t = 1 s, once the front has left
    the bump (r0 ~ 3 sigma).
    Tolerance 3%: the front is carried by the long waves of the bump (k dx ~ 0.3), whose numerical phase speed
    errs by ~(k dx)^2 / 24 (1 - CFL^2) < 0.5%, plus the threshold's small drift with the 1/sqrt(r) decay
    (measured: +0.1% at 1e-4 m, -1.0% at 1e-3 m)."""
    hf = HeightField(40.0, 40.0, 0.1, 1.0)
    c = math.sqrt(GRAVITY * 1.0)
    hf.disturb(20.0, 20.0, 0.3, 0.05)
    xc, yc = hf.geometry.cell_centres()
    r = np.hypot(xc[None, :] - 20.0, yc[:, None] - 20.0)
    times = np.arange(1.0, 5.01, 0.25)
    fronts = []
    for t in times:
        hf.advance_to(t)
        fronts.append(r[np.abs(hf.height) > 5e-4].max())
    speed = np.polyfit(times, fronts, 1)[0]
    assert speed == pytest.approx(c, rel=0.03)
    # The front is still inside the pool (no wall reflection in the fit): 0.96 + 3.13 * 5 < 20 m.
    assert max(fronts) < 19.0


def test_reflecting_walls_conserve_volume():
    """sum(u) is conserved by the flux form to round-off. Tolerance 1e-6 relative: each step's remaining error is
    one float32 summation of the grid (relative ~1e-7 of sum|u|, and sum|u| ~ 10 x sum(u) here); without the
    exact-sum correction the float32 drift measured 1.6e-4 (see heightfield._steps)."""
    obstacles = np.zeros((150, 150), bool)
    obstacles[60:80, 30:40] = True
    hf = HeightField(15.0, 15.0, 0.1, 1.0, obstacles=obstacles)
    hf.disturb(7.0, 7.5, 0.3, 0.1)
    hf.disturb(11.0, 3.0, 0.5, -0.05)
    v0 = hf.total_volume()
    hf.step(5000)
    assert abs(hf.total_volume() - v0) <= 1e-6 * abs(v0)
    assert np.all(hf.height[obstacles] == 0.0)      # obstacles stay dry walls
    assert np.abs(hf.height).max() > 1e-4            # and the water is still moving (the test is not vacuous)


def test_result_does_not_depend_on_the_call_pattern():
    """Fixed internal steps with the remainder carried: 1 call to t = 1 s or 60 calls of 1/60 s, or grid/sample
    queries in between, give bitwise the same state (floor(t / dt) steps in all cases)."""
    def run(times):
        hf = HeightField(8.0, 6.0, 0.05, 0.8, damping=0.1)
        hf.disturb(3.0, 2.0, 0.2, 0.05)
        for i, t in enumerate(times):
            if i % 7 == 3:
                hf.grid(t)
            elif i % 7 == 5:
                hf.sample([1.0, 2.0], [1.0, 3.0], t)
            else:
                hf.advance_to(t)
        return hf

    one = run([1.0])
    many = run([k / 60.0 for k in range(1, 61)])
    assert one.steps_taken == many.steps_taken == int(1.0 // one.time_step)
    assert np.array_equal(one.height, many.height) and np.array_equal(one.velocity, many.velocity)
    assert np.isfinite(one.height).all() and np.abs(one.height).max() < 0.05   # stable: no growth


def test_absorbing_wall_reflects_far_less_than_a_reflecting_one():
    """A plane pulse at normal incidence in a 400 x 8 channel (side walls reflecting, so the wave stays plane):
    after both halves hit the end walls and had time to come back (t = 12 s, the walls are 20 m = 6.4 s away),
    the interior energy relative to the start. Mur's first-order condition is exact at normal incidence up to the
    grid dispersion of the pulse (k dx ~ 0.1), so ratio < 0.1 is a loose bound (measured ~5e-7)."""
    ratios = {}
    for kind in ("reflect", "absorb"):
        hf = HeightField(40.0, 0.8, 0.1, 1.0, boundary=(kind, kind, "reflect", "reflect"))
        xc, _ = hf.geometry.cell_centres()
        pulse = 0.01 * np.exp(-(xc - 20.0) ** 2 / 2.0)
        hf.set_state(np.broadcast_to(pulse, hf.geometry.shape))
        e0 = hf.energy()
        hf.advance_to(12.0)
        ratios[kind] = hf.energy() / e0
    # The reflecting channel keeps its energy (leapfrog conserves a discrete energy; ours agrees to O(dt^2)).
    assert ratios["reflect"] == pytest.approx(1.0, abs=0.02)
    assert ratios["absorb"] / ratios["reflect"] < 0.1


def test_absorbing_pool_loses_a_point_disturbance():
    """All four edges absorbing: a circular wave leaves the pool; oblique incidence reflects more than normal
    incidence (Engquist-Majda first order), still well under 1% of the energy is left (measured 2e-6)."""
    hf = HeightField(20.0, 20.0, 0.1, 1.0, boundary="absorb")
    hf.disturb(10.0, 10.0, 0.5, 0.05)
    e0 = hf.energy()
    hf.advance_to(15.0)
    assert hf.energy() < 0.01 * e0


def test_damping_decays_energy_at_its_rate():
    """v *= exp(-gamma dt) is the damped oscillator u'' + gamma u' + w^2 u = 0 for each mode, whose energy decays as
    exp(-gamma t) for gamma << w. Tolerance 5%: the energy ripple is O(gamma / (2 w)) ~ 4% for the bump's dominant
    w = c k ~ 6 rad/s (measured 1.3%)."""
    hf = HeightField(20.0, 20.0, 0.1, 1.0, damping=0.5)
    hf.disturb(10.0, 10.0, 0.5, 0.05)
    e0 = hf.energy()
    hf.advance_to(4.0)
    assert hf.energy() / e0 == pytest.approx(math.exp(-0.5 * 4.0), rel=0.05)


def test_grid_and_sample_describe_the_same_surface():
    hf = HeightField(4.0, 3.0, 0.1, 1.0)
    xc, yc = hf.geometry.cell_centres()
    slope = 0.02
    hf.set_state(np.broadcast_to(slope * xc, hf.geometry.shape))
    grid = hf.grid(0.0)
    assert grid.z.dtype == np.float32 and not grid.z.flags.writeable
    assert np.array_equal(grid.x[0], xc.astype(np.float32)) and np.all(grid.jacobian == 1.0)
    # A plane z = s x: normal (-s, 0, 1) / sqrt(1 + s^2) everywhere (central or one-sided differences are exact).
    assert np.allclose(grid.normal_x, -slope / math.sqrt(1 + slope ** 2), atol=1e-6)
    assert np.allclose(grid.normal_z, 1 / math.sqrt(1 + slope ** 2), atol=1e-6)
    s = hf.sample([1.23, 2.5], [0.7, 1.5], 0.0)
    assert np.allclose(s.z, slope * np.array([1.23, 2.5]), atol=1e-6)   # bilinear is exact on a plane
    assert np.allclose(s.normal[:, 0], -slope / math.sqrt(1 + slope ** 2), atol=1e-6)
    assert np.array_equal(hf.height_map(0.0), grid.z)
    g2 = np.meshgrid(xc, yc)
    assert np.allclose(hf.sample(g2[0], g2[1], 0.0).z.reshape(hf.geometry.shape), grid.z, atol=1e-7)


def test_volume_change_conserves_volume_and_moves_water_to_the_ring():
    hf = HeightField(5.0, 5.0, 0.1, 1.0)
    v0 = hf.total_volume()
    delta = np.full((4, 4), 0.01, np.float32)
    ring = hf.apply_volume_change(delta, offset=(20, 20))
    assert ring == 20                                          # 6 x 6 - 4 x 4 cells around the footprint
    assert np.allclose(hf.height[20:24, 20:24], -0.01)
    assert np.allclose(hf.height[19, 19:25], 0.01 * 16 / 20)
    # Float32 round-off of the single additions: |u| ~ 0.01, eps 6e-8.
    assert abs(hf.total_volume() - v0) < 1e-9
    full = np.zeros(hf.geometry.shape, np.float32)
    full[0:2, 0:2] = 0.005                                     # a corner: ring clipped to the pool
    assert hf.apply_volume_change(full) == 5


def test_a_disturbance_moves_only_the_water_no_body_holds():
    """A held cell's level is its body's (hold): a tap over a deep-floating body neither adds to those cells nor is
    refused for their level (a 0.6 m deep hull column in a 1 m pool is below the +-0.5 m a tap may reach)."""
    hf = HeightField(5.0, 5.0, 0.05, 1.0)
    lids = np.zeros(hf.geometry.shape, bool)
    lids[40:52, 40:52] = True
    hf.hold(lids, np.full(hf.geometry.shape, -0.6))
    held_before, free_before = hf.height[lids].copy(), hf.height[~lids].astype(np.float64).sum()
    v0 = hf.total_volume()
    hf.disturb(2.3, 2.3, 0.2, 0.05)                          # centred on the held block
    assert np.array_equal(hf.height[lids], held_before)
    assert hf.height[~lids].max() > 0.01                     # the free water around it rose
    # the volume added is the Gaussian's outside the held 0.6 m square it is centred on: 2 pi r^2 s (1 - erf(0.3 /
    # (r sqrt 2))^2); cell-centre sampling of the 0.2 m Gaussian cut at the square's edges is 0.7 % low with 5 cm
    # cells (3 % with 10 cm), 2 % leaves room for that
    added = (hf.height[~lids].astype(np.float64).sum() - free_before) * 0.05 ** 2
    expected = 2.0 * math.pi * 0.2 ** 2 * 0.05 * (1.0 - math.erf(0.3 / (0.2 * math.sqrt(2.0))) ** 2)
    assert added == pytest.approx(expected, rel=0.02)
    assert hf.total_volume() - v0 == pytest.approx(expected, rel=0.02)
    lids[:] = True
    hf.hold(lids, np.zeros(hf.geometry.shape))
    with pytest.raises(ValueError, match="a body covers"):
        hf.disturb(2.5, 2.5, 0.01, 0.05)


def test_bad_inputs_are_refused_and_change_nothing():
    for kwargs in (dict(depth=0.0), dict(depth=math.nan), dict(resolution=-0.1), dict(size_x=math.inf),
                   dict(size_x=500.0, resolution=0.1), dict(damping=-1.0), dict(boundary="periodic"),
                   dict(wave_speed=0.0), dict(origin=(0.0, math.nan)), dict(obstacles=np.zeros((3, 3), bool)),
                   dict(time_step=0.0)):
        args = dict(size_x=10.0, size_y=10.0, resolution=0.1, depth=1.0) | kwargs
        with pytest.raises(ValueError):
            HeightField(**args)
    hf = HeightField(10.0, 10.0, 0.1, 1.0)
    hf.disturb(5.0, 5.0, 0.3, 0.1)
    hf.advance_to(0.5)
    before = _state(hf)
    bad_calls = [
        lambda: hf.disturb(11.0, 5.0, 0.3, 0.1),            # outside
        lambda: hf.disturb(5.0, 5.0, 0.0, 0.1),             # radius <= 0
        lambda: hf.disturb(5.0, 5.0, 20.0, 0.1),            # radius > domain
        lambda: hf.disturb(5.0, 5.0, 0.3, 2.0),             # |strength| > depth / 2
        lambda: hf.disturb(5.0, math.nan, 0.3, 0.1),
        lambda: hf.advance_to(0.1),                         # backwards
        lambda: hf.advance_to(math.inf),
        lambda: hf.advance_to(0.5 + (MAX_STEPS_PER_CALL + 10) * hf.time_step),
        lambda: hf.step(-1),
        lambda: hf.apply_volume_change(np.full((2, 2), np.nan)),
        lambda: hf.apply_volume_change(np.ones((2, 2)), offset=(99, 99)),
        lambda: hf.set_state(np.zeros((3, 3))),
        lambda: hf.sample([5.0, 12.0, -1.0], [5.0, 5.0, 5.0], 0.5),
    ]
    for call in bad_calls:
        with pytest.raises(ValueError):
            call()
        _assert_unchanged(hf, before)
    with pytest.raises(ValueError, match="2 of 3 points"):
        hf.sample([5.0, 12.0, -1.0], [5.0, 5.0, 5.0], 0.5)
