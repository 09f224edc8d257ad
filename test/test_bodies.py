"""Floating bodies against Archimedes (rho_b V = rho_w V_submerged), free sinking, the volume conservation of the
Mueller-Fischer coupling, and floating on a procedural ocean."""
import math

import numpy as np
import pytest
import scipy.ndimage

from water_sim.constants import GRAVITY
from water_sim.surfaces.bodies import BodySystem, _dilate_square
from water_sim.surfaces.fft_ocean import FFTOcean
from water_sim.surfaces.heightfield import HeightField
from water_sim.surfaces.sea_state import SeaState

pytestmark = pytest.mark.unit


def _run(system, body_id, t_end, every=0.02):
    z = []
    for k in range(1, int(round(t_end / every)) + 1):
        system.advance_to(k * every)
        z.append(system.bodies[body_id].position[2])
    return np.array(z)


def test_box_of_half_water_density_floats_half_submerged_and_stops_bobbing():
    """Archimedes: rho_b lx ly lz = rho_w lx ly draft, so draft = lz / 2 for rho_b = 500. Released at rest with its
    bottom at the rest level it plunges, radiates waves and settles. The draft is the pool's mean level less the
    body's bottom, averaged over the last 2 s. Tolerance 2%: the 1 m box covers exactly 10 x 10 cells, so the
    held columns' area is exact; what remains is the waves the closed 20 m basin reflects back (late bobbing of
    a few cm, measured 0.7% of the draft on average). The bobbing decays to below 10% of the first plunge's
    (pool damping 0.2 /s, reflecting walls: measured 6%)."""
    hf = HeightField(20.0, 20.0, 0.1, 1.0, damping=0.2)
    system = BodySystem(hf)
    lz = 0.5
    box = system.spawn("box", (1.0, 1.0, lz), 500.0, (10.0, 10.0, 0.5 * lz))
    z = _run(system, box, 12.0)
    draft = hf.mean_level - (z[-100:].mean() - 0.5 * lz)
    assert draft == pytest.approx(0.5 * lz, rel=0.02)
    early, late = np.ptp(z[:100]), np.ptp(z[-100:])     # first and last 2 s
    assert late < 0.1 * early


def test_sphere_of_half_water_density_floats_with_its_centre_at_the_waterline():
    """Half the volume submerged: the waterline passes through the centre. Tolerance 0.03 R: the chord-per-column
    volume of a 20-cell-wide sphere errs by ~1% of 4/3 pi R^3, which moves the equilibrium by
    dV / (pi R^2) ~ 0.013 R."""
    hf = HeightField(10.0, 10.0, 0.05, 1.0, damping=0.5)
    system = BodySystem(hf)
    radius = 0.5
    ball = system.spawn("sphere", radius, 500.0, (5.0, 5.0, 0.0))
    _run(system, ball, 15.0, every=0.5)
    body = system.bodies[ball]
    assert body.position[2] - hf.mean_level == pytest.approx(0.0, abs=0.03 * radius)
    assert system.submerged_volume(ball) / body.volume == pytest.approx(0.5, abs=0.02)


def test_dense_body_sinks_and_rests_on_the_floor():
    """rho_b = 2000, released at rest fully submerged in still water: the net force is (rho_b - rho_w) V g down and
    the water it has to push aside adds C_a rho_w V to its inertia (C_a = 1/2 for a body far below the surface, a
    sphere's exact value, Lamb sec. 92), so it starts at g (rho_b - rho_w) / (rho_b + C_a rho_w) = 0.4 g down
    (drag is 0 at rest). Tolerance 1%: the pool's exchange acts on the body within the step (half of this step's
    spill, 0.3% here). It keeps speeding up and ends resting on the floor z = -depth."""
    hf = HeightField(6.0, 6.0, 0.1, 1.0)
    system = BodySystem(hf)
    box = system.spawn("box", (0.3, 0.3, 0.3), 2000.0, (3.0, 3.0, -0.3))
    vz = [0.0]
    per_body_step = round(system.body_step / hf.time_step)   # the bodies step every few water steps
    for _ in range(8):                                         # 0.33 s: 0.21 m of the 0.55 m fall
        system.step(per_body_step)
        vz.append(system.bodies[box].velocity[2])
    expected = -GRAVITY * (2000.0 - 1000.0) / (2000.0 + 0.5 * 1000.0)
    assert vz[1] / system.body_step == pytest.approx(expected, rel=0.01)
    accel = np.diff(vz) / system.body_step
    assert np.all(accel < 0.0) and np.all(accel >= expected * 1.01)
    system.advance_to(5.0)
    body = system.bodies[box]
    # resting: the contact holds it at the floor; its velocity is at most one body step's acceleration
    # (the contact stops the approach, the next sub-step's gravity starts it again)
    assert body.bottom == pytest.approx(-1.0, abs=1e-6) and abs(body.velocity[2]) <= abs(expected) * system.body_step


def test_dropped_body_splashes_and_the_coupling_conserves_volume():
    """A box dropped from 0.3 m hits the water at sqrt(2 g 0.3) = 2.4 m/s and pushes its displaced volume into the
    ring around it: waves of several mm at least (threshold 5 mm; measured 0.21 m, the 1-cell ring takes the
    0.15 m^3 within a few steps). Total water volume is only moved, so it stays at its initial value up to
    round-off: every step the held cells' volume moves to their spill cells in float32 (~1e-8 m of a 0.1 m cell,
    1e-10 m^3 per cell and step); 1e-5 m^3 bounds 100 steps of 64 cells (measured 7e-7 m^3)."""
    hf = HeightField(10.0, 10.0, 0.1, 1.0)
    system = BodySystem(hf)
    v0 = hf.total_volume()
    box = system.spawn("box", (0.8, 0.8, 0.4), 600.0, (5.0, 5.0, 0.5))
    max_u = 0.0
    for k in range(1, 101):
        system.advance_to(0.02 * k)
        max_u = max(max_u, float(np.abs(hf.height).max()))
    assert max_u > 5e-3
    assert abs(hf.total_volume() - v0) < 1e-5
    assert system.bodies[box].bottom < 0.0                    # it did go in
    system.remove(box)                                        # its displaced water comes back, volume unchanged
    assert abs(hf.total_volume() - v0) < 1e-5


def test_very_light_body_stays_finite():
    """Density 1 kg/m^3: hydrostatic frequency sqrt(rho_w g / (rho_b lz)) ~ 313 rad/s, far beyond the water step;
    the body sub-steps (and drag is implicit), so it rides the waves its own splash made (a 25 g plate) instead of
    blowing up: finite, within 5 cm of the water level and slower than 1 m/s after 4 s (its draft at rest would
    be 0.1 mm)."""
    hf = HeightField(6.0, 6.0, 0.1, 1.0, damping=0.5)
    system = BodySystem(hf)
    box = system.spawn("box", (0.5, 0.5, 0.1), 1.0, (3.0, 3.0, 0.2))
    system.advance_to(4.0)
    body = system.bodies[box]
    assert np.isfinite(body.position).all()
    assert abs(hf.mean_level - body.bottom) < 0.05 and np.linalg.norm(body.velocity) < 1.0


def test_body_floats_on_a_procedural_ocean():
    """On an FFT ocean (no coupling) a box of density 500 follows the surface: its centre stays at the mean water
    level at the body and its mean draft is lz / 2. The sea (JONSWAP, U10 = 5 m/s, short fetch) has waves of
    ~2 s period, much longer than the box's heave period 2 pi sqrt(lz / (2 g)) = 1 s, so the box follows the local
    level quasi-statically; tolerance 0.1 lz (the heave response lags and the footprint averages the waves)."""
    ocean = FFTOcean(SeaState(spectrum="jonswap", wind_speed=5.0, fetch=10_000.0), grid_size=64, patch_size=64.0,
                     seed=1)
    system = BodySystem(ocean, time_step=0.02)
    lz = 1.0
    box = system.spawn("box", (2.0, 2.0, lz), 500.0, (0.0, 0.0, 0.0))
    z, water = [], []
    for k in range(1, 401):
        system.advance_to(0.02 * k)
        body = system.bodies[box]
        z.append(body.position[2])
        water.append(ocean.sample([body.position[0]], [body.position[1]], system.t).z[0])
    z, water = np.array(z[100:]), np.array(water[100:])      # after the 2 s release transient
    assert np.std(water) > 0.02                               # there are waves to float on
    assert np.mean(z) == pytest.approx(np.mean(water), abs=0.1 * lz)
    assert np.mean(water - (z - 0.5 * lz)) == pytest.approx(0.5 * lz, abs=0.1 * lz)


def test_spawn_and_remove_validate():
    hf = HeightField(6.0, 6.0, 0.1, 1.0)
    system = BodySystem(hf)
    for args in (("cone", 0.5, 500.0, (3, 3, 0)), ("sphere", -0.5, 500.0, (3, 3, 0)),
                 ("box", (1.0, 1.0), 500.0, (3, 3, 0)), ("box", (1.0, 1.0, 0.0), 500.0, (3, 3, 0)),
                 ("sphere", 0.5, 0.5, (3, 3, 0)), ("sphere", 0.5, 30000.0, (3, 3, 0)),
                 ("sphere", 0.5, 500.0, (3, math.nan, 0)), ("sphere", 0.5, 500.0, (9, 3, 0)),
                 ("sphere", 0.5, 500.0, (3, 3, -2.0)), ("sphere", 10.0, 500.0, (3, 3, 0))):
        with pytest.raises(ValueError):
            system.spawn(*args)
    assert system.bodies == {}
    with pytest.raises(ValueError):
        system.remove(42)
    ball = system.spawn("sphere", 0.3, 500.0, (3.0, 3.0, 0.0), name="ball")
    assert system.bodies[ball].mass == pytest.approx(500.0 * 4.0 / 3.0 * math.pi * 0.027)
    system.bodies[ball].velocity[:] = math.nan                # a corrupted state is refused, not integrated
    with pytest.raises(ValueError, match="non-finite"):
        system.step(1)
    assert system.remove(ball).name == "ball" and system.bodies == {}


def test_pool_walls_stop_a_drifting_body():
    """A box sliding at 3 m/s towards a wall is stopped there (inelastic contact with friction): it ends inside
    the pool, at rest against or off the wall, and afloat (its centre within its bounding radius of the water
    level; the drag on its front face and the impact pitch it, which is what a box does)."""
    hf = HeightField(6.0, 4.0, 0.1, 1.0, damping=0.5)
    system = BodySystem(hf)
    box = system.spawn("box", (0.6, 0.6, 0.4), 500.0, (5.0, 2.0, 0.0), velocity=(3.0, 0.0, 0.0))
    system.advance_to(3.0)
    body = system.bodies[box]
    assert np.isfinite(body.position).all() and np.isfinite(body.orientation).all()
    assert body.position[0] + body.world_half_extent[0] <= 6.0 + 1e-6 and body.velocity[0] <= 0.5
    assert abs(body.position[2] - hf.mean_level) < body.bounding_radius


def test_a_body_smaller_than_the_ocean_cells_still_floats_at_its_archimedes_draft():
    # A flat 2 m-cell ocean and a 0.5 m sphere of density 500: half its volume submerged puts its centre at the
    # waterline (the fine footprint sees the sphere; the ocean's own columns would miss it).
    import numpy as np

    from water_sim.surfaces.bodies import BodySystem
    from water_sim.surfaces.fft_ocean import FFTOcean
    flat = FFTOcean.from_amplitudes(np.zeros((32, 32), complex), 64.0)
    system = BodySystem(flat)
    body_id = system.spawn("sphere", (0.5,), 500.0, (0.3, -0.7, 0.2))
    system.advance_to(30.0)
    centre = system.bodies[body_id].position[2]
    # 8 columns across: the column sum of the sphere's chords is within ~3% of 4/3 pi r^3 (depends on where the
    # columns fall), which moves the centre by up to ~2% of r (volume near the waterline ~ pi r^2 per metre).
    assert abs(centre) < 0.025 * 0.5


@pytest.mark.unit
def test_the_ring_dilation_is_scipys_iterated_8_connected_one():
    """The pool ring (bodies._dilate_square, array shifts) against scipy's binary_dilation with a 3 x 3 element
    iterated width times, on random masks of random shapes (edges included: nothing grows beyond them)."""
    rng = np.random.default_rng(0)
    for _ in range(300):
        mask = rng.random((rng.integers(1, 12), rng.integers(1, 12))) < 0.1
        for width in (1, 2, 3):
            expected = scipy.ndimage.binary_dilation(mask, np.ones((3, 3), bool), iterations=width)
            np.testing.assert_array_equal(_dilate_square(mask, width), expected)
