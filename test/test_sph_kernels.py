"""Mueller 2003 kernels: normalisation in 2D and 3D, the spiky gradient is the derivative of the spiky kernel."""
import math

import numpy as np
import pytest

from water_sim.particles import kernels as K

pytestmark = pytest.mark.unit

H = 0.037


def _radial_integral(f, dim, h=H):
    """int_0^h f(r) |S^{d-1}| r^{d-1} dr by Gauss-Legendre (the kernels are polynomial up to h/(2r))."""
    x, w = np.polynomial.legendre.leggauss(200)
    r = 0.5 * h * (x + 1.0)
    shell = 2.0 * math.pi * r if dim == 2 else 4.0 * math.pi * r * r
    return float(np.sum(0.5 * h * w * f(r) * shell))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", [K.poly6_np, K.spiky_np, K.viscosity_np])
def test_kernels_integrate_to_one(kernel, dim):
    assert _radial_integral(lambda r: kernel(r, H, dim), dim) == pytest.approx(1.0, abs=1e-10)


@pytest.mark.parametrize("dim", [2, 3])
def test_poly6_integrates_to_one_on_a_cartesian_quadrature(dim):
    """Independent of the radial form: midpoint sum over a cube/square grid of the support."""
    n = 200 if dim == 2 else 80
    c = (np.arange(n) + 0.5) / n * 2 * H - H
    grids = np.meshgrid(*([c] * dim), indexing="ij")
    r = np.sqrt(sum(g * g for g in grids))
    total = K.poly6_np(r, H, dim).sum() * (2 * H / n) ** dim
    assert total == pytest.approx(1.0, rel=2e-3)


@pytest.mark.parametrize("dim", [2, 3])
def test_spiky_gradient_is_the_derivative(dim):
    r = np.linspace(0.05, 0.95, 19) * H
    e = 1e-6 * H
    fd = (K.spiky_np(r + e, H, dim) - K.spiky_np(r - e, H, dim)) / (2 * e)
    np.testing.assert_allclose(K.spiky_grad_np(r, H, dim), fd, rtol=1e-6)
    if dim == 2:
        wrong = -10.0 / (math.pi * H ** 5) * (H - r) ** 2   # the often-copied 2D constant
        assert not np.allclose(wrong, fd, rtol=0.5)
        np.testing.assert_allclose(fd / wrong, 3.0, rtol=1e-5)


@pytest.mark.parametrize("dim", [2, 3])
def test_viscosity_laplacian_matches_finite_differences(dim):
    r = np.linspace(0.2, 0.9, 8) * H
    e = 1e-4 * H
    w0, wp, wm = (K.viscosity_np(x, H, dim) for x in (r, r + e, r - e))
    d2 = (wp - 2 * w0 + wm) / e ** 2
    d1 = (wp - wm) / (2 * e)
    lap = d2 + (dim - 1) * d1 / r
    np.testing.assert_allclose(K.viscosity_laplacian_np(r, H, dim), lap, rtol=1e-4)


def test_numba_kernels_match_numpy():
    k = K.constants(H, 2)
    for r in (0.0, 0.3 * H, 0.99 * H, H, 2 * H):
        assert K.poly6(np.float32(r * r), np.float32(H * H), np.float32(k.poly6)) == pytest.approx(
            float(K.poly6_np(r, H, 2)), rel=1e-5, abs=1e-3)
        g = K.spiky_grad_over_r(np.float32(r * r), np.float32(H), np.float32(k.spiky_grad))
        expect = 0.0 if r == 0 else float(K.spiky_grad_np(r, H, 2)) / r
        assert g == pytest.approx(expect, rel=1e-4, abs=1e-3)


def test_bad_kernel_arguments():
    with pytest.raises(ValueError):
        K.constants(0.0, 2)
    with pytest.raises(ValueError):
        K.constants(0.1, 4)
    with pytest.raises(ValueError):
        K.constants(float("nan"), 3)
