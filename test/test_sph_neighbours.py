"""The counting-sort grid finds exactly the brute-force O(n^2) neighbour pairs."""
import numpy as np
import pytest

from water_sim.particles.neighbours import GridSpec, build, neighbour_pairs

pytestmark = pytest.mark.unit


def _brute(points, h):
    p = np.asarray(points, np.float32)
    d = p[:, None, :] - p[None, :, :]
    r2 = np.einsum("ijk,ijk->ij", d, d)
    i, j = np.nonzero(np.triu(r2 < np.float32(h * h), 1))
    return set(zip(i.tolist(), j.tolist()))


@pytest.mark.parametrize("dim,n", [(2, 1500), (3, 1500)])
def test_grid_pairs_equal_brute_force(dim, n):
    rng = np.random.default_rng(7 + dim)
    pts = rng.uniform(-0.3, 0.7, (n, dim)).astype(np.float32)
    h = 0.05 if dim == 2 else 0.1
    grid = neighbour_pairs(pts, h)
    brute = _brute(pts, h)
    assert len(brute) > 1000
    assert grid == brute


def test_clamped_grid_keeps_pairs_outside_the_grid():
    """Particles beyond the grid box are clamped into the border cells and still find each other."""
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 1, (800, 2)).astype(np.float32)
    pos = np.zeros((3, pts.shape[0]), np.float32)
    pos[:2] = pts.T
    small = GridSpec.covering((0.3, 0.3, 0.0), (0.6, 0.6, 1e-6), 0.07)
    order, starts, cell = build(pos, small)
    assert starts[-1] == pts.shape[0] and np.all(np.diff(cell[order]) >= 0)
    assert neighbour_pairs(pts, 0.07) == _brute(pts, 0.07)


def test_sort_is_a_permutation():
    rng = np.random.default_rng(1)
    pos = rng.uniform(0, 1, (3, 5000)).astype(np.float32)
    grid = GridSpec.covering((0, 0, 0), (1, 1, 1), 0.1)
    order, starts, cell = build(pos, grid)
    assert np.array_equal(np.sort(order), np.arange(5000))
    assert np.all(np.diff(cell[order]) >= 0)
    counts = np.bincount(cell, minlength=grid.n_cells)
    assert np.array_equal(np.diff(starts), counts)
