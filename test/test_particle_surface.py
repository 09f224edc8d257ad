"""The water surface made from the particles (particles/surface.py) against geometry that is known without the
model: a block of particles on a lattice fills exactly its cells, and a settled tank holds N spacing^d of water,
so its surface must lie at N spacing^d / (tank area) and enclose that volume."""
import numpy as np
import pytest

from water_sim.particles import ParticleFluid, SPHConfig
from water_sim.particles.surface import _marching_squares, _segment_count, reconstruct

SPACING = 0.01


def _block(counts, spacing=SPACING):
    """Particle centres of a lattice block with its minimum corner at 0: it fills [0, n spacing] per axis."""
    axes = [(np.arange(n) + 0.5) * spacing for n in counts]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(counts))


@pytest.mark.unit
def test_2d_block_outline_lies_on_the_block_and_encloses_its_area():
    g = _block((40, 30))
    positions = np.zeros((len(g), 3))
    positions[:, 0], positions[:, 2] = g[:, 0], g[:, 1]
    surface = reconstruct(positions, SPACING, 2, tank_length=0.4)
    # c = 1/2 marks the edge of the filled half space: the block's top at 0.30 m; half a spacing is the
    # resolution a particle model has (the bound)
    tops = surface.heights[0]
    assert tops.shape == (40,) and np.isfinite(tops).all()
    assert np.abs(tops - 0.30).max() < 0.5 * SPACING
    assert surface.enclosed == pytest.approx(0.4 * 0.3, rel=0.03)
    # the outline is closed and counter-clockwise around the water: every segment end is another's start
    seg = surface.segments[:, :, [0, 2]].astype(np.float64)
    starts = {tuple(np.round(p, 6)) for p in seg[:, 0]}
    assert all(tuple(np.round(p, 6)) in starts for p in seg[:, 1])
    # the extruded mesh's normals point out of the water: at the top face, up
    v = surface.vertices.astype(np.float64)
    a, b, c = (v[surface.triangles[:, k]] for k in range(3))
    normals = np.cross(b - a, c - a)
    centres = (a + b + c) / 3.0
    top = np.abs(centres[:, 2] - 0.3) < 0.002
    inner = top & (centres[:, 0] > 0.05) & (centres[:, 0] < 0.35)
    assert inner.sum() > 10 and (normals[inner, 2] > 0).all()


@pytest.mark.unit
def test_3d_block_mesh_is_closed_around_the_block_and_encloses_its_volume():
    s = 0.02
    g = _block((20, 10, 15), s)
    surface = reconstruct(g, s, 3, tank_length=0.4, tank_width=0.2)
    # splashsurf's iso-level 0.6 and its smoothing shrink a block a little: measured -2.1 % in volume; 3 % is
    # the bound
    assert surface.enclosed == pytest.approx(0.4 * 0.2 * 0.3, rel=0.03)
    heights = surface.heights
    assert heights.shape == (10, 20) and np.isfinite(heights).all()
    assert np.abs(heights - 0.30).max() < 0.5 * s


@pytest.mark.unit
def test_no_particles_make_an_empty_surface_and_bad_input_is_refused():
    for dims in (2, 3):
        surface = reconstruct(np.zeros((0, 3)), SPACING, dims, tank_length=0.4, tank_width=0.2)
        assert len(surface.vertices) == 0 and len(surface.triangles) == 0 and surface.enclosed == 0.0
        assert np.isnan(surface.heights).all()
    for bad in (dict(spacing=0.0), dict(spacing=float("nan")), dict(dimensions=1)):
        args = dict(positions=np.zeros((3, 3)), spacing=SPACING, dimensions=2) | bad
        with pytest.raises(ValueError):
            reconstruct(**args)
    with pytest.raises(ValueError):
        reconstruct(np.zeros((3, 2)), SPACING, 2)


@pytest.mark.unit
def test_a_particle_thrown_far_up_does_not_make_the_grid_allocate_without_bound():
    g = _block((40, 30))
    positions = np.zeros((len(g) + 1, 3))
    positions[:-1, 0], positions[:-1, 2] = g[:, 0], g[:, 1]
    alone = reconstruct(positions[:-1], SPACING, 2, tank_length=0.4)
    for height in (1e3, 1e4, 1e6):                  # 1e4 m up: 2e6 x 80 cells at the fine grid
        positions[-1] = (0.2, 0.0, height)
        surface = reconstruct(positions, SPACING, 2, tank_length=0.4)
        # the lone particle is a layer of its own, which makes no outline (its field peaks at 1/pi < 1/2): the
        # water's outline is exactly the one without it
        assert len(surface.segments) == len(alone.segments) and surface.enclosed == alone.enclosed
        np.testing.assert_array_equal(surface.heights, alone.heights)


@pytest.mark.validation
@pytest.mark.parametrize("dimensions, solver", [(2, "dfsph"), (3, "dfsph")])
def test_settled_tank_surface_is_flat_at_the_water_level_and_keeps_the_volume(dimensions, solver):
    """A resting tank: its water, N spacing^d, spread over the tank's floor stands at N spacing^d / area; the
    surface must be flat there within half a spacing and enclose that volume within 3 % (the issue's bounds)."""
    spacing = SPACING if dimensions == 2 else 0.02
    f = ParticleFluid(SPHConfig(scene="tank", solver=solver, dimensions=dimensions, particle_spacing=spacing,
                                column_height=0.2, tank_length=0.4, tank_height=0.4, tank_width=0.2))
    f.advance_to(0.5)
    assert f.failed is None
    cfg = f.config
    area = cfg.tank_length * (cfg.tank_width if dimensions == 3 else 1.0)
    volume = f.n_particles * spacing ** dimensions
    level = volume / area
    surface = reconstruct(f.positions, spacing, dimensions, cfg.origin, cfg.tank_length, cfg.tank_width)
    heights = surface.heights
    assert np.isfinite(heights).all()
    # the columns next to the walls see the corner's missing neighbours (the colour field dips there): those
    # within one kernel radius (2 spacings) of a wall are left out of the flatness
    inner = heights[(slice(2, -2) if dimensions == 3 else slice(None)), 2:-2]
    assert np.abs(inner - level).max() < 0.5 * spacing, (level, inner.min(), inner.max())
    assert surface.enclosed == pytest.approx(volume, rel=0.03)


@pytest.mark.unit
def test_the_segment_buffer_is_counted_exactly():
    """The outline's buffer is sized by a counting pass (a grid of millions of cells would otherwise allocate a
    segment slot per cell); on random fields, saddles included, it matches what marching squares writes."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        field = rng.random((rng.integers(2, 20), rng.integers(2, 20)))
        out = np.empty((2 * field.size, 4))
        assert _marching_squares(field, 0.5, 0.0, 0.0, 1.0, out) == _segment_count(field, 0.5)
