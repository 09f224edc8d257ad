"""Floating bodies against linear potential-flow theory and hydrostatics: heave periods and damping of floating
spheres and a box barge against capytaine (independent BEM runs), roll and pitch periods of the barge against its
metacentric heights, the heave response in a regular Airy wave, and the pool coupling's energy.

Reference numbers: capytaine 3.0.0 run directly (not through the shipped tables), deep water, rho 1000, g 9.81,
fine meshes (5936 panels for the spheres, 1808 for the box), at the natural frequency found by the fixed point
omega^2 = C / (M + A(omega)); computed once for these tests, see docs/references.md, section Radiation
coefficients."""
import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spl
from scipy.optimize import curve_fit

from water_sim.constants import GRAVITY, WATER_DENSITY
from water_sim.surfaces.bodies import BodySystem
from water_sim.surfaces.body_hydro import rest_hydrostatics
from water_sim.surfaces.body_shapes import euler_from_quaternion, quaternion_from_euler
from water_sim.surfaces.fft_ocean import FFTOcean
from water_sim.surfaces.heightfield import HeightField
from water_sim.surfaces.lattice import WaveComponents
from water_sim.surfaces.wave_sum import SinusoidSum

pytestmark = pytest.mark.validation

# (radius m, heave period s, heave damping ratio), spheres of density 500 (draft = R)
SPHERES = ((0.5, 1.3829, 0.0838), (0.8, 1.7492, 0.0838), (1.2, 2.1424, 0.0838))
BOX, BOX_DENSITY = (8.0, 3.0, 1.5), 400.0
BOX_HEAVE = (2.5348, 0.1537)          # s, damping ratio
BOX_ROLL_A44, BOX_PITCH_A55 = 8784.5, 1.07079e5   # kg m^2 about G at the roll / pitch natural frequency


def _calm():
    return FFTOcean.from_amplitudes(np.zeros((32, 32), complex), 64.0)


def _decay(t, mean, amp, zeta, omega, phase):
    return mean + amp * np.exp(-zeta * omega * t) * np.cos(omega * np.sqrt(max(1.0 - zeta * zeta, 0.0)) * t + phase)


def _fit(t, x, period_guess):
    """Period and damping ratio of a free decay (least squares of a damped cosine)."""
    p, _ = curve_fit(_decay, t, x, p0=[0.0, x[0], 0.05, 2 * math.pi / period_guess, 0.0], maxfev=20000)
    return 2 * math.pi / p[3], p[2]


def _free_decay(shape, size, density, offset=0.0, roll=0.0, pitch=0.0, seconds=15.0, record="heave"):
    system = BodySystem(_calm(), time_step=0.01)
    centre = -rest_hydrostatics(shape, size, density).waterline      # G above the waterline at rest
    body = system.spawn(shape, size, density, (0.0, 0.0, centre + offset),
                        orientation=quaternion_from_euler(roll, pitch, 0.0))
    t, x = [], []
    for k in range(int(round(seconds / 0.01))):
        system.step(1)
        b = system.bodies[body]
        angles = euler_from_quaternion(b.orientation)
        x.append({"heave": b.position[2] - centre, "roll": angles[0], "pitch": angles[1]}[record])
        t.append((k + 1) * 0.01)
    return np.array(t), np.array(x)


@pytest.mark.parametrize("radius, period, zeta", SPHERES)
def test_sphere_heave_period_and_damping_match_capytaine(radius, period, zeta):
    """Released 2% of R above its rest draft: period within 5% and damping ratio within 25% (the issue's bounds;
    the quadratic drag on the wet faces adds ~1% of critical at this amplitude; measured period -0.2%..+0.2%,
    damping -0.5%)."""
    t, z = _free_decay("sphere", (radius,), 500.0, offset=0.02 * radius)
    fitted_period, fitted_zeta = _fit(t, z, period)
    assert fitted_period == pytest.approx(period, rel=0.05)
    assert fitted_zeta == pytest.approx(zeta, rel=0.25)


def test_box_barge_heave_roll_and_pitch_periods():
    """The 8 x 3 x 1.5 m barge at density 400 (draft 0.6 m): heave period and damping against capytaine; roll and
    pitch periods against T = 2 pi sqrt((I + A) / (rho g V GM)) with GM from its geometry (KB + BM - KG: 0.800 m
    transverse, 8.439 m longitudinal) and capytaine's A44 / A55 about G. Bounds 5% (periods) and 25% (damping)."""
    t, z = _free_decay("box", BOX, BOX_DENSITY, offset=0.02)
    period, zeta = _fit(t, z, BOX_HEAVE[0])
    assert period == pytest.approx(BOX_HEAVE[0], rel=0.05)
    assert zeta == pytest.approx(BOX_HEAVE[1], rel=0.25)
    mass = BOX_DENSITY * np.prod(BOX)
    volume = mass / WATER_DENSITY
    lx, ly, lz = BOX
    for record, angle, inertia, added, gm in (("roll", dict(roll=0.03), mass * (ly ** 2 + lz ** 2) / 12.0,
                                               BOX_ROLL_A44, 0.3 + ly ** 2 / (12 * 0.6) - 0.75),
                                              ("pitch", dict(pitch=0.01), mass * (lx ** 2 + lz ** 2) / 12.0,
                                               BOX_PITCH_A55, 0.3 + lx ** 2 / (12 * 0.6) - 0.75)):
        expected = 2 * math.pi * math.sqrt((inertia + added) / (WATER_DENSITY * GRAVITY * volume * gm))
        t, x = _free_decay("box", BOX, BOX_DENSITY, record=record, **angle)
        period, _ = _fit(t, x, expected)
        assert period == pytest.approx(expected, rel=0.05), record


def _airy(period: float, amplitude: float) -> SinusoidSum:
    """One deep-water Airy wave along x on a patch of 4 wavelengths (a lattice wave)."""
    omega = 2 * math.pi / period
    k = omega ** 2 / GRAVITY
    patch = 4 * 2 * math.pi / k
    waves = WaveComponents(np.array([amplitude]), np.array([k]), np.array([0.0]), np.array([omega]),
                           np.array([0.0]))
    return SinusoidSum(waves, 16, patch)


def _heave_rao(period: float) -> float:
    amplitude = 0.01
    ocean = _airy(period, amplitude)
    system = BodySystem(ocean, time_step=0.01)
    body = system.spawn("sphere", (0.5,), 500.0, (0.0, 0.0, 0.0))
    z = []
    n = int(round(12 * period / 0.01))
    for _ in range(n):
        system.step(1)
        z.append(system.bodies[body].position[2])
    z = np.array(z[n // 2:])                       # after the transient (6 periods)
    return 0.5 * np.ptp(z) / amplitude


def test_heave_rao_goes_to_one_at_long_periods_and_peaks_near_the_natural_period():
    """Sphere R 0.5 m, density 500 (natural heave period 1.383 s): in a 1 cm Airy wave the heave amplitude over
    the wave amplitude tends to 1 for long waves (quasi-static following; 10% bound: at 8 s the dynamic
    amplification is 1 / (1 - (1.38/8)^2) = 1.03) and is largest near the natural period (sweep 0.9-2.4 s: the
    peak within 15% of 1.383 s)."""
    assert _heave_rao(8.0) == pytest.approx(1.0, abs=0.1)
    periods = np.array([0.9, 1.1, 1.3, 1.4, 1.5, 1.7, 2.0, 2.4])
    raos = np.array([_heave_rao(p) for p in periods])
    assert raos.max() > 1.5
    assert periods[np.argmax(raos)] == pytest.approx(1.383, rel=0.15)


def _pool_energy(pool: HeightField) -> float:
    """Physical energy of the pool's water relative to its mean level: potential rho g / 2 sum (u - mean)^2 dA
    plus the kinetic energy of the horizontal flow rho d / 2 sum |grad phi|^2 dA, v = -d L phi (L the Laplacian
    with the held cells' walls), solved here with conjugate gradients (independent of the model's own
    bookkeeping)."""
    u = pool.height.astype(np.float64)
    v = pool.velocity.astype(np.float64)
    ny, nx = u.shape
    res, depth = pool.geometry.resolution, pool.depth
    wx, wy = pool._wx.astype(np.float64), pool._wy.astype(np.float64)
    index = np.arange(ny * nx).reshape(ny, nx)
    a = np.concatenate([index[:, :-1].ravel(), index[:-1, :].ravel()])
    b = np.concatenate([index[:, 1:].ravel(), index[1:, :].ravel()])
    w = np.concatenate([wx[:, 1:nx].ravel(), wy[1:ny, :].ravel()])
    a, b, w = a[w > 0], b[w > 0], w[w > 0]
    lap = sp.coo_matrix((np.concatenate([w, w, -w, -w]), (np.concatenate([a, b, a, b]), np.concatenate([a, b, b, a]))),
                        shape=(ny * nx, ny * nx)).tocsr()
    connected = np.abs(lap).sum(axis=1).A.ravel() > 0
    sub = lap[connected][:, connected]
    rhs = v.ravel()[connected] - v.ravel()[connected].mean()
    psi = spl.cg(sub + sp.eye(sub.shape[0]) * 1e-9, rhs, rtol=1e-10, maxiter=5000)[0] * res ** 2 / depth
    kinetic = 0.5 * WATER_DENSITY * depth * float(psi @ (sub @ psi))
    potential = 0.5 * WATER_DENSITY * GRAVITY * float(((u - u.mean()) ** 2).sum()) * res ** 2
    return potential + kinetic


@pytest.mark.parametrize("shape, size", [("box", (1.0, 1.0, 0.3)), ("sphere", (0.4,)), ("cylinder", (0.3, 1.0))])
def test_pool_coupling_never_gains_energy(shape, size):
    """Pool damping 0, body drag 0, no input: a body released 5 cm above its rest position in a closed pool. The
    pool's water energy plus the body's (kinetic and gravitational) may only fall: the exchange is the midpoint
    of the spilled volume's potential energy (docs/references.md, Floating bodies). Tolerance 1e-3 of the energy
    released (leapfrog's bounded oscillation of the water's energy; measured: it falls by 1.3-1.7 J of ~100 J)."""
    pool = HeightField(10.0, 6.0, 0.05, 1.0, damping=0.0)
    system = BodySystem(pool, drag_coefficient=0.0)
    body_id = system.spawn(shape, size, 500.0, (5.0, 3.0, 0.05))

    def total():
        b = system.bodies[body_id]
        spin = b.rotation.T @ b.angular_velocity
        return (_pool_energy(pool) + 0.5 * b.mass * float(b.velocity @ b.velocity)
                + 0.5 * float((b.inertia * spin ** 2).sum()) + b.mass * GRAVITY * float(b.position[2]))

    start = total()
    released = system.bodies[body_id].mass * GRAVITY * 0.05
    energies = []
    for _ in range(6):
        system.step(250)
        energies.append(total())
    assert max(energies) <= start + 1e-3 * released + 1e-6 * abs(start), (start, energies)


def test_two_hundred_bodies_dropped_in_the_pool_stay_finite_and_settle():
    """200 spheres and boxes dropped together 5 cm above the water of a 10 x 6 m pool (default damping 0.1 /s):
    they splash, touch each other and the walls, and settle: every state finite, every body inside the pool and
    afloat, none faster than the entry speed sqrt(2 g 0.05) = 1 m/s after 4 s and their mean speed below 0.3 m/s
    (the closed basin still sloshes with the 200 splashes' waves, which decay at 0.1 /s: measured 0.20 m/s)."""
    pool = HeightField(10.0, 6.0, 0.05, 1.0, damping=0.1)
    system = BodySystem(pool)
    rng = np.random.default_rng(7)
    xs, ys = np.meshgrid(np.linspace(0.5, 9.5, 20), np.linspace(0.6, 5.4, 10))
    for k, (x, y) in enumerate(zip(xs.ravel(), ys.ravel())):
        if k % 2:
            system.spawn("sphere", (0.15,), rng.uniform(300.0, 800.0), (x, y, 0.2))
        else:
            system.spawn("box", (0.25, 0.2, 0.15), rng.uniform(300.0, 800.0), (x, y, 0.125),
                         orientation=quaternion_from_euler(0.0, 0.0, rng.uniform(0.0, math.pi)))
    system.advance_to(4.0)
    bodies = list(system.bodies.values())
    assert len(bodies) == 200
    for b in bodies:
        assert np.isfinite(b.position).all() and np.isfinite(b.velocity).all()
        assert 0.0 <= b.position[0] <= 10.0 and 0.0 <= b.position[1] <= 6.0
        assert abs(b.position[2] - pool.mean_level) < 0.3
    speeds = [np.linalg.norm(b.velocity) for b in bodies]
    assert max(speeds) < 1.0 and np.mean(speeds) < 0.3
