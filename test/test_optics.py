"""Fresnel, Snell and caustics (water_sim.optics) against analytic numbers (docs/references.md,
sections Optics and Caustics)."""
import math

import numpy as np
import pytest

from water_sim.constants import WATER_REFRACTIVE_INDEX as N
from water_sim.optics import (
    ReceiverGrid,
    caustics_from_grid,
    caustics_on_plane,
    reflectance,
    reflectance_sp,
    refract,
    transmittance,
)
from water_sim.surfaces.ocean import OceanConfig, build_ocean
from water_sim.surfaces.sea_state import SeaState

pytestmark = pytest.mark.unit


# --- Fresnel ---------------------------------------------------------------------------------------------------

def test_normal_incidence_transmittance():
    # T = 1 - ((n - 1)/(n + 1))^2 = 0.979630 for n = 1.333 (both polarisations equal at normal incidence)
    expected = 1.0 - ((N - 1.0) / (N + 1.0)) ** 2
    assert abs(expected - 0.97963) < 5e-6
    assert transmittance(1.0, 1.0, N) == pytest.approx(expected, abs=1e-12)
    assert transmittance(1.0, N, 1.0) == pytest.approx(expected, abs=1e-12)   # reciprocity


def test_r_plus_t_and_brewster_and_grazing():
    c = np.linspace(0.0, 1.0, 101)
    assert np.allclose(reflectance(c, 1.0, N) + transmittance(c, 1.0, N), 1.0, atol=1e-15)
    brewster = math.atan(N)                      # tan(theta_B) = n2/n1: R_p = 0
    rs, rp = reflectance_sp(math.cos(brewster), 1.0, N)
    assert rp < 1e-20 and rs > 0.07               # R_s(Brewster) = ((n^2-1)/(n^2+1))^2 = 0.0768 for n = 1.333
    assert rs == pytest.approx(((N * N - 1) / (N * N + 1)) ** 2, rel=1e-9)
    assert reflectance(1e-6, 1.0, N) > 0.9999     # grazing: R -> 1
    assert reflectance(0.0, 1.0, N) == pytest.approx(1.0, abs=1e-12)


def test_total_internal_reflection():
    critical = math.asin(1.0 / N)
    assert math.degrees(critical) == pytest.approx(48.61, abs=0.01)
    beyond = np.cos(critical + np.array([1e-6, 0.1, 0.5]))
    assert np.all(reflectance(beyond, N, 1.0) == 1.0)
    assert reflectance(math.cos(critical - 1e-3), N, 1.0) < 1.0
    d = np.array([math.sin(critical + 0.01), 0.0, math.cos(critical + 0.01)])   # upward, from the water
    t, ok = refract(d, [0.0, 0.0, 1.0], N, 1.0)
    assert not ok and np.all(t == 0.0)


def test_snell_random_directions():
    rng = np.random.default_rng(3)
    d = rng.normal(size=(2000, 3))
    d[:, 2] = -np.abs(d[:, 2])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    m = rng.normal(size=(2000, 3)) * [0.3, 0.3, 1.0]
    m[:, 2] = np.abs(m[:, 2]) + 0.2
    m /= np.linalg.norm(m, axis=1, keepdims=True)
    for n1, n2 in ((1.0, N), (N, 1.0)):
        t, ok = refract(d, m, n1, n2)
        sin_i = np.linalg.norm(np.cross(d, m), axis=1)
        sin_t = np.linalg.norm(np.cross(t, m), axis=1)
        assert np.allclose(np.linalg.norm(t[ok], axis=1), 1.0, atol=1e-12)
        assert np.allclose(n1 * sin_i[ok], n2 * sin_t[ok], atol=1e-12)
        assert np.array_equal(ok, n1 * sin_i < n2)             # TIR exactly beyond the critical angle
        # t stays on the far side of the interface and in the plane of incidence
        assert np.all(np.sign((t[ok] * m[ok]).sum(1)) == np.sign((d[ok] * m[ok]).sum(1)))
        assert np.allclose((np.cross(d, m)[ok] * t[ok]).sum(1), 0.0, atol=1e-12)
    assert ok.sum() < ok.size   # from the water some rays are beyond 48.6 deg


def test_fresnel_bad_input():
    with pytest.raises(ValueError):
        reflectance(1.2, 1.0, N)
    with pytest.raises(ValueError):
        reflectance(np.nan, 1.0, N)
    with pytest.raises(ValueError):
        transmittance(0.5, 0.0, N)
    with pytest.raises(ValueError):
        refract([0.0, 0.0, -2.0], [0.0, 0.0, 1.0], 1.0, N)      # not unit
    with pytest.raises(ValueError):
        refract(np.zeros((4, 3)) + [0, 0, -1], np.zeros((3, 3)) + [0, 0, 1], 1.0, N)


# --- caustics: energy and flat water ---------------------------------------------------------------------------

def _sun(zenith_deg, azimuth_deg=30.0):
    z, a = math.radians(zenith_deg), math.radians(azimuth_deg)
    return np.array([math.sin(z) * math.cos(a), math.sin(z) * math.sin(a), -math.cos(z)])


@pytest.fixture(scope="module")
def ocean_grid():
    # a 64 m tile holds this 8 m fetch-limited sea (the default sea's 61 m waves need >= 122 m)
    sea = SeaState(wind_speed=5.0, fetch=10_000.0)
    ocean = build_ocean(OceanConfig(grid_size=128, patch_size=64.0, choppiness=1.0, seed=2, sea_state=sea))
    return ocean.geometry, ocean.grid(3.0)


@pytest.mark.parametrize("depth", [2.0, 10.0, 40.0])
@pytest.mark.parametrize("zenith", [0.0, 30.0, 60.0])
def test_energy_conserved_on_periodic_tile(ocean_grid, depth, zenith):
    geometry, grid = ocean_grid
    assert grid.jacobian.min() > 0.0 and grid.normal_z.min() > 0.5   # no folds, no back-lit facets at 60 deg
    sun = _sun(zenith)
    for bins in (128, 32, 256):
        e = caustics_from_grid(grid, sun, -depth, ReceiverGrid.covering(geometry, True, bins), fresnel=False,
                               periodic=True)
        # the sun-facing projected areas of a closed periodic sheet sum to the tile's (float64 sums of float32
        # positions, ~1e-7 each); the coverage of each footprint is exact: 1e-6
        assert abs(e.mean(dtype=np.float64) - 1.0) < 1e-6
        assert e.max() > 1.05 and e.min() < 0.95          # there are caustics (the test can fail)


def test_energy_with_fresnel_is_mean_transmittance(ocean_grid):
    geometry, grid = ocean_grid
    sun = _sun(5.0)
    e = caustics_from_grid(grid, sun, -8.0, ReceiverGrid.covering(geometry, True), fresnel=True, periodic=True)
    m = np.stack([grid.normal_x, grid.normal_y, grid.normal_z], -1).reshape(-1, 3).astype(np.float64)
    cos_i = np.clip(-(m @ sun), 0.0, 1.0)
    # flux-weighted: each vertex's share of the light is its sun-facing area, (-s.n)/n_z of its flat cell
    # (choppy compression aside, which the mesh counts exactly and this estimate not: 1e-4)
    weight = cos_i / m[:, 2]
    expected = (transmittance(cos_i, 1.0, N) * weight).sum() / weight.sum()
    assert 0.975 < expected < 0.98                     # near-vertical sun: close to 0.9796
    assert e.mean(dtype=np.float64) == pytest.approx(expected, abs=1e-4)


@pytest.mark.parametrize("zenith", [0.0, 40.0])
def test_flat_water_uniform(zenith):
    n, res = 64, 0.5
    xs = (np.arange(n) + 0.5) * res
    gx, gy = np.meshgrid(xs, xs)
    pts = np.stack([gx, gy, np.zeros_like(gx)], -1).astype(np.float32)
    nrm = np.zeros_like(pts)
    nrm[..., 2] = 1.0
    rec = ReceiverGrid((0.0, 0.0), res, (n, n), periodic=True)
    tile = (n * res, n * res)
    e = caustics_on_plane(pts, nrm, _sun(zenith), -3.7, rec, fresnel=False, period=tile)
    assert np.abs(e - 1.0).max() < 1e-5      # float32 positions (~1e-7 m) move footprint edges by ~1e-6 bins
    ef = caustics_on_plane(pts, nrm, _sun(zenith), -3.7, rec, fresnel=True, period=tile)
    cos_i = math.cos(math.radians(zenith))
    assert np.allclose(ef, transmittance(cos_i, 1.0, N), atol=1e-5)
    # a finer receiver inside the lit area of a closed surface (bins need not match the cells)
    inner = ReceiverGrid((5.0, 5.0), res / 3, (40, 40), periodic=False)
    assert np.abs(caustics_on_plane(pts, nrm, _sun(zenith), -1.0, inner, fresnel=False) - 1.0).max() < 1e-5


# --- caustics: a single sinusoid, exact 1D mapping -------------------------------------------------------------

WAVELENGTH, AMPLITUDE = 1.0, 0.005
K = 2 * math.pi / WAVELENGTH


def _h(x):
    return AMPLITUDE * np.sin(K * x), AMPLITUDE * K * np.cos(K * x), -AMPLITUDE * K * K * np.sin(K * x)


def _mapping(x, depth):
    """Vertical sun on h = A sin(kx): the ray refracts by theta_t = asin(sin(alpha)/n) at the facet of slope
    alpha = atan(h'), so it leaves at delta = alpha - theta_t from the vertical towards +x (down the slope's
    normal) and reaches z = -depth at X = x + (h + depth) tan(delta).
    dX/dx = 1 + h' tan(delta) + (h + depth) sec^2(delta) delta',  delta' = alpha' (1 - cos(alpha)/(n cos theta_t)),
    alpha' = h'' / (1 + h'^2)."""
    h, h1, h2 = _h(x)
    alpha = np.arctan(h1)
    theta_t = np.arcsin(np.sin(alpha) / N)
    delta = alpha - theta_t
    d_delta = h2 / (1 + h1 * h1) * (1 - np.cos(alpha) / (N * np.cos(theta_t)))
    big_x = x + (h + depth) * np.tan(delta)
    slope = 1 + h1 * np.tan(delta) + (h + depth) * d_delta / np.cos(delta) ** 2
    return big_x, slope


def _fold_depth():
    """Smallest depth at which dX/dx = 0 somewhere (exact mapping, fine x grid)."""
    x = np.linspace(0.0, WAVELENGTH, 200001)
    h, h1, _ = _h(x)
    _, s0 = _mapping(x, 0.0)
    _, s1 = _mapping(x, 1.0)
    rate = s1 - s0                                   # dX/dx is affine in depth
    neg = rate < 0
    return float(np.min(-s0[neg] / rate[neg]))


def _sinusoid_irradiance(depth, cols=1024, per_bin=16, rows=32):
    s = WAVELENGTH / cols
    xs = (np.arange(cols) + 0.5) * s
    ys = (np.arange(rows) + 0.5) * s
    gx, gy = np.meshgrid(xs, ys)
    h, h1, _ = _h(gx)
    pts = np.stack([gx, gy, h], -1).astype(np.float32)
    nrm = np.stack([-h1, np.zeros_like(h1), np.ones_like(h1)], -1) / np.sqrt(1 + h1 * h1)[..., None]
    rec = ReceiverGrid((0.0, 0.0), s * per_bin, (rows // per_bin, cols // per_bin), periodic=True)
    e = caustics_on_plane(pts, nrm.astype(np.float32), [0.0, 0.0, -1.0], -depth, rec, fresnel=False,
                          period=(WAVELENGTH, rows * s))
    centres, _ = rec.cell_centres()
    return centres, e.mean(axis=0, dtype=np.float64), rec.resolution


def _analytic_at(centres, depth):
    """E/E0 = 1/|dX/dx| at X = each centre (single branch before the fold): invert X(x) by bisection."""
    lo = centres - 0.5 * WAVELENGTH
    hi = centres + 0.5 * WAVELENGTH
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        big_x, _ = _mapping(mid, depth)
        lo, hi = np.where(big_x < centres, mid, lo), np.where(big_x < centres, hi, mid)
    _, slope = _mapping(0.5 * (lo + hi), depth)
    assert slope.min() > 0
    return 1.0 / slope


def test_fold_depth_matches_paraxial_lens():
    # paraxial: the crest is a lens of radius 1/(A k^2); a single refracting surface focuses at n R / (n - 1)
    # below it, i.e. at depth n / ((n - 1) A k^2) - A below z = 0. The first fold is at the crest (h' = 0, no
    # slope corrections), where the exact dX/dx = 1 + (A + d) A k^2 (1/n - 1) gives the same depth: float64.
    paraxial = N / ((N - 1) * AMPLITUDE * K * K) - AMPLITUDE
    assert _fold_depth() == pytest.approx(paraxial, rel=1e-9)


@pytest.mark.parametrize("fraction", [0.3, 0.6])
def test_sinusoid_matches_exact_mapping(fraction):
    depth = fraction * _fold_depth()
    centres, e, res = _sinusoid_irradiance(depth)
    expected = _analytic_at(centres, depth)
    # a bin holds the bin average of E (res = wavelength/64), the analytic value is at its centre: they differ
    # by res^2 E''/24 <= 0.1% at the crest for f = 0.6; the piecewise-linear mapping of 16 vertices per bin adds
    # O((1/16)^2): 1%
    assert np.max(np.abs(e / expected - 1.0)) < 1e-2
    assert expected.max() > 1.0 / (1.0 - fraction) * 0.95     # the test sees the focusing (crest E = 1/(1-f))


def test_peak_grows_sharply_at_fold():
    fold = _fold_depth()
    peaks = [_sinusoid_irradiance(f * fold)[1].max() for f in (0.5, 0.8, 0.95, 1.0)]
    assert peaks[0] == pytest.approx(2.0, rel=0.01)           # 1/(1 - 0.5) at the crest
    assert peaks[0] < peaks[1] < peaks[2] < peaks[3]
    assert peaks[3] > 4.0 * peaks[0]                            # resolution-limited, but far above the lens's 2


# --- caustics: convergence against a dense ray trace -----------------------------------------------------------

TILE = 16.0                                                     # m, periodic tile of the band-limited surface
WAVES = [((4, 3), 0.05), ((-2, 6), 0.04), ((7, 1), 0.02), ((1, -3), 0.06)]   # (tile wavenumbers, amplitude m)


def _band_limited(x, y):
    """A sum of sinusoids periodic on TILE (wavelengths 2.3-5 m, slopes up to 0.4, focus near 6 m): height and
    unit upward normal, float64."""
    h, hx, hy = np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
    for (a, b), amp in WAVES:
        kx, ky = 2 * math.pi * a / TILE, 2 * math.pi * b / TILE
        phase = kx * x + ky * y + 0.7 * a
        h += amp * np.sin(phase)
        hx += amp * kx * np.cos(phase)
        hy += amp * ky * np.cos(phase)
    norm = np.sqrt(1.0 + hx * hx + hy * hy)
    return h, np.stack([-hx / norm, -hy / norm, 1.0 / norm], -1)


def _ray_traced(sun, depth, bins, per_bin=48, seed=0):
    """Independent reference: jittered photons (per_bin^2 per bin) at exact heights and normals, refracted by
    vector Snell (water_sim.optics.refract), each carrying its sun-facing share E0 (-s.n)/n_z dA of the light,
    counted in the bin they hit (box filter), periodic."""
    rng = np.random.default_rng(seed)
    n = bins * per_bin
    step = TILE / n
    out = np.zeros((bins, bins))
    for r0 in range(0, n, 256):   # rows of photons in chunks (bounded memory)
        gy, gx = np.mgrid[r0:min(r0 + 256, n), 0:n].astype(np.float64)
        x = (gx + rng.random(gx.shape)) * step
        y = (gy + rng.random(gy.shape)) * step
        h, m = _band_limited(x, y)
        m = m.reshape(-1, 3)
        t, ok = refract(np.broadcast_to(sun, m.shape), m, 1.0, N)
        assert ok.all()
        lam = (-depth - h.ravel()) / t[:, 2]
        hit_x = (x.ravel() + lam * t[:, 0]) % TILE
        hit_y = (y.ravel() + lam * t[:, 1]) % TILE
        weight = -(m @ sun) / m[:, 2] * step * step
        out += np.histogram2d(hit_y, hit_x, bins=bins, range=[[0, TILE], [0, TILE]], weights=weight)[0]
    return out / (abs(sun[2]) * (TILE / bins) ** 2)


def _meshed(sun, depth, cells, bins):
    c = (np.arange(cells) + 0.5) * (TILE / cells)
    gx, gy = np.meshgrid(c, c)
    h, m = _band_limited(gx, gy)
    pts = np.stack([gx, gy, h], -1)
    rec = ReceiverGrid((0.0, 0.0), TILE / bins, (bins, bins), periodic=True)
    return caustics_on_plane(pts, m, sun, -depth, rec, fresnel=False, period=(TILE, TILE)).astype(np.float64)


@pytest.mark.parametrize("depth", [3.0, 5.0])
def test_caustics_converge_to_a_dense_ray_trace(depth):
    """The issue's case: sampled at the receiver's own resolution, the map is within 3% RMS of the surface ray
    traced densely (per-vertex splatting was 7% at 3 m, 11% at 5 m)."""
    sun = _sun(25.0, 40.0)
    bins = 64
    reference = _ray_traced(sun, depth, bins)
    assert reference.max() > 1.8 and reference.min() < 0.65        # real caustics: bright lines, dark gaps
    mesh = _meshed(sun, depth, bins, bins)
    # the reference's own noise (2304 jittered photons per bin) is 0.35% RMS (two seeds); measured 0.9% at 3 m,
    # 1.8% at 5 m, falling to 0.5% and 0.3% with 2x and 4x the cells; 3% RMS is the bound
    rms = np.sqrt(np.mean((mesh - reference) ** 2)) / reference.mean()
    assert rms < 0.03, f"RMS {100 * rms:.2f}% off the ray trace at depth {depth} m"
    # and the map does not depend on how finely the same surface is sampled: 2x and 4x the cells agree
    for cells in (2 * bins, 4 * bins):
        finer = _meshed(sun, depth, cells, bins)
        assert np.sqrt(np.mean((finer - reference) ** 2)) / reference.mean() < 0.03


# --- bad input -------------------------------------------------------------------------------------------------

def test_caustics_bad_input():
    n = 8
    pts = np.zeros((n, n, 3), np.float32)
    nrm = np.zeros_like(pts)
    nrm[..., 2] = 1.0
    rec = ReceiverGrid((0.0, 0.0), 1.0, (n, n))
    down = [0.0, 0.0, -1.0]
    bad = pts.copy()
    bad[2, 3, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        caustics_on_plane(bad, nrm, down, -1.0, rec)
    with pytest.raises(ValueError, match="unit"):
        caustics_on_plane(pts, 2 * nrm, down, -1.0, rec)
    with pytest.raises(ValueError, match="shape"):
        caustics_on_plane(pts[..., :2], nrm, down, -1.0, rec)
    with pytest.raises(ValueError, match="shape"):
        caustics_on_plane(pts, nrm[:4], down, -1.0, rec)
    with pytest.raises(ValueError, match="unit"):
        caustics_on_plane(pts, nrm, [0.0, 0.0, -1.1], -1.0, rec)
    with pytest.raises(ValueError, match="z must be < 0"):
        caustics_on_plane(pts, nrm, [0.0, 0.0, 1.0], -1.0, rec)
    with pytest.raises(ValueError, match="not below"):
        caustics_on_plane(pts, nrm, down, 0.5, rec)
    with pytest.raises(ValueError, match="period"):
        caustics_on_plane(pts, nrm, down, -1.0, rec, period=(0.0, 8.0))
    with pytest.raises(ValueError, match="tile"):
        caustics_on_plane(pts, nrm, down, -1.0, ReceiverGrid((0.0, 0.0), 1.0, (4, 4), periodic=True),
                          period=(8.0, 8.0))
    with pytest.raises(ValueError, match="resolution"):
        ReceiverGrid((0.0, 0.0), 0.0, (n, n))
    with pytest.raises(ValueError, match="shape"):
        ReceiverGrid((0.0, 0.0), 1.0, (0, n))


def test_points_below_plane_deposit_nothing():
    # a submerged box top at z = -0.5 under a surface partly below it: only points above the plane deposit
    n = 16
    xs = np.arange(n) + 0.5
    gx, gy = np.meshgrid(xs, xs)
    z = np.where(gx < 8, 0.0, -1.0)
    pts = np.stack([gx, gy, z], -1).astype(np.float32)
    nrm = np.zeros_like(pts)
    nrm[..., 2] = 1.0
    e = caustics_on_plane(pts, nrm, [0.0, 0.0, -1.0], -0.5, ReceiverGrid((0.0, 0.0), 1.0, (n, n)),
                          fresnel=False)
    # lit: the cells between points wholly above the plane (centres 0.5 .. 7.5: bins 1..6 fully, 0 and 7 half)
    assert np.allclose(e[1:-1, 1:7], 1.0, atol=1e-6) and np.all(e[:, 8:] == 0.0)
