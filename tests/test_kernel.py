"""Kernels (tisph/sph/kernel.py: quintic spline, Wendland C2, C4): normalisation, support, monotonicity, gradient sign,
Taichi == numpy == finite differences."""
import math

import numpy as np
import pytest
import taichi as ti

from tisph.model.kernels import KERNELS, SUPPORT_FACTOR, normalisation
from tisph.sph.kernel import Kernel

H = 0.37  # an arbitrary smoothing length: the normalisation must scale as 1/h^d


CASES = [(name, dim) for name in KERNELS for dim in (1, 2, 3) if name == "quintic" or dim > 1]


def radial_integral(name, dim, h, n=200_001):
    """Integral of W over R^dim, computed along r with the trapezoid rule (W is C^2 or smoother: the error
    is ~ 1e-10 or below)."""
    kern = Kernel(dim, h, name)
    r = np.linspace(0.0, SUPPORT_FACTOR[name] * h, n)
    shell = {1: 2.0 * np.ones_like(r), 2: 2.0 * math.pi * r, 3: 4.0 * math.pi * r**2}[dim]
    f = shell * kern.w_numpy(r)
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(r)))


@pytest.mark.parametrize("name, dim", CASES)
@pytest.mark.parametrize("h", [1.0, H])
def test_integral_of_w_is_one(name, dim, h):
    assert Kernel(dim, h, name).sigma == normalisation(dim, h, name)
    assert radial_integral(name, dim, h) == pytest.approx(1.0, abs=1e-9)


def test_unknown_kernel_and_dimension_are_refused():
    with pytest.raises(ValueError, match="unknown kernel"):
        Kernel(2, H, "cubic")
    with pytest.raises(ValueError, match="dimensions"):
        Kernel(1, H, "wendland_c2")


@pytest.mark.parametrize("name, dim", CASES)
def test_w_vanishes_at_and_beyond_support(name, dim):
    kern = Kernel(dim, H, name)
    SUPPORT = SUPPORT_FACTOR[name]
    r = np.array([SUPPORT * H * (1 + 1e-12), SUPPORT * H * 1.0001, 10 * H])
    assert np.all(kern.w_numpy(r) == 0.0)
    assert kern.w_numpy(0.0) > 0.0


def evaluate_taichi(kern, r_np):
    """W(r) and dW/dr(r) evaluated in a Taichi kernel."""
    n = len(r_np)
    r, w, dw = ti.field(ti.f64, n), ti.field(ti.f64, n), ti.field(ti.f64, n)
    r.from_numpy(r_np)

    @ti.kernel
    def run():
        for i in range(n):
            w[i] = kern.w(r[i])
            dw[i] = kern.dw_dr(r[i])

    run()
    return w.to_numpy(), dw.to_numpy()


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_taichi_matches_numpy_and_finite_differences(ti_cpu, name, dim):
    kern = Kernel(dim, H, name)
    SUPPORT = SUPPORT_FACTOR[name]
    r = np.linspace(0.0, 1.2 * SUPPORT * H, 4001)
    w, dw = evaluate_taichi(kern, r)
    np.testing.assert_allclose(w, kern.w_numpy(r), rtol=1e-13, atol=1e-15 * kern.sigma)
    # central differences of the numpy kernel, step eps: truncation error ~ eps^2 |W'''|
    eps = 1e-6 * H
    fd = (kern.w_numpy(r + eps) - kern.w_numpy(r - eps)) / (2 * eps)
    scale = np.abs(dw).max()
    inside = r > eps  # at r = 0 the even extension has a kink in the one-sided numpy evaluation
    assert np.abs(dw - fd)[inside].max() < 1e-7 * scale
    # dW/dr <= 0 everywhere, = 0 at r = 0 (smooth peak) and at and beyond the support
    assert np.all(dw <= 0.0)
    assert dw[0] == 0.0 and np.all(dw[r >= SUPPORT * H * (1 + 1e-12)] == 0.0)
    assert np.all(dw[(r > 0.01 * H) & (r < 0.99 * SUPPORT * H)] < 0.0)


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_formula_and_sign(ti_cpu, name, dim):
    """grad_i W_ij = r_ij/|r_ij| dW/dr with r_ij = x_i - x_j (as tisph/sph/fluid.py uses it): checked against a
    finite-difference gradient of W(|x_i - x_j|) in x_i. It points from x_i towards x_j (dW/dr < 0)."""
    rng = np.random.default_rng(1)
    kern = Kernel(dim, H, name)
    SUPPORT = SUPPORT_FACTOR[name]
    r_ij = rng.normal(size=(50, dim))
    r_ij *= (rng.uniform(0.05, 0.95, 50) * SUPPORT * H / np.linalg.norm(r_ij, axis=1))[:, None]
    dist = np.linalg.norm(r_ij, axis=1)
    _, dw = evaluate_taichi(kern, dist)
    grad = r_ij / dist[:, None] * dw[:, None]
    eps = 1e-6 * H
    fd = np.empty_like(r_ij)
    for a in range(dim):
        step = np.zeros(dim)
        step[a] = eps
        fd[:, a] = (kern.w_numpy(np.linalg.norm(r_ij + step, axis=1))
                    - kern.w_numpy(np.linalg.norm(r_ij - step, axis=1))) / (2 * eps)
    assert np.abs(grad - fd).max() < 1e-7 * np.abs(grad).max()
    assert np.all(np.einsum("nd,nd->n", grad, -r_ij) > 0.0)  # along x_j - x_i


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_factor_is_finite_at_zero(ti_cpu, name, dim):
    """F = (dW/dr)/r (Kernel.f): the quotient for r > 0, and at r = 0 (a particle meeting its own mirror image)
    its limit, which is W''(0) since W'(0) = 0: checked against the second difference of the numpy kernel,
    d(eps) = 2 (W(eps) - W(0)) / eps^2, Richardson-extrapolated (2 d(eps/2) - d(eps)): the Wendland kernels have
    a q^3 term, which makes d(eps) first order."""
    kern = Kernel(dim, H, name)
    r_np = np.r_[0.0, np.linspace(0.01, 1.1 * SUPPORT_FACTOR[name], 200) * H]
    r, f = ti.field(ti.f64, len(r_np)), ti.field(ti.f64, len(r_np))
    r.from_numpy(r_np)

    @ti.kernel
    def run():
        for i in range(len(r_np)):
            f[i] = kern.f(r[i])

    run()
    out = f.to_numpy()
    _, dw = evaluate_taichi(kern, r_np)
    np.testing.assert_array_equal(out[1:], dw[1:] / r_np[1:])
    def d(eps):
        return 2.0 * (kern.w_numpy(eps) - kern.w_numpy(0.0)) / eps**2

    eps = 1e-3 * H
    assert out[0] == pytest.approx(2.0 * d(eps / 2) - d(eps), rel=1e-6) and out[0] < 0.0
