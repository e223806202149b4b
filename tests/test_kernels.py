"""Wendland C2: normalisation and lattice moments (docs/model.md §1)."""
import math

import numpy as np
import pytest

from solver.sph.kernels import (wendland_constants, wendland_gradient_factor_array, wendland_pair,
                                wendland_w, wendland_w_array)


def test_normalisation_continuum():
    h = 0.7
    r = np.linspace(0, 2 * h, 200001)
    w = wendland_w_array(r, h)
    integral = np.trapezoid(4 * math.pi * r ** 2 * w, r)
    assert integral == pytest.approx(1.0, abs=1e-6)
    assert wendland_w(2 * h, h) == 0.0 and wendland_w(3 * h, h) == 0.0
    assert wendland_w(0.0, h) == pytest.approx(21 / (16 * math.pi * h ** 3))


def test_gradient_is_derivative():
    h = 0.3
    r = np.linspace(0.01, 2 * h - 1e-3, 50)
    eps = 1e-7
    dw = (wendland_w_array(r + eps, h) - wendland_w_array(r - eps, h)) / (2 * eps)
    # grad W = F(r) r_vec, so dW/dr = F(r) r
    assert np.allclose(wendland_gradient_factor_array(r, h) * r, dw, rtol=1e-5, atol=1e-8)
    inv_h, aw, af = wendland_constants(h)
    for rr in r[::7]:
        w, f = wendland_pair(rr, inv_h, aw, af, 0.0, 0.5, 1.0, 2.0)
        assert w == pytest.approx(wendland_w(rr, h)) and f == pytest.approx(
            wendland_gradient_factor_array(np.array([rr]), h)[0])


def _lattice_offsets(dx, n=4):
    k = np.arange(-n, n + 1)
    X, Y, Z = np.meshgrid(k, k, k, indexing="ij")
    return np.stack([X.ravel(), Y.ravel(), Z.ravel()], 1) * dx


def test_lattice_moments():
    dx = 0.01
    h = 1.35 * dx
    off = _lattice_offsets(dx)  # r_j - r_i for the particle at the origin
    r = np.linalg.norm(off, axis=1)
    v = dx ** 3
    w = wendland_w_array(r, h)
    assert np.sum(w) * v == pytest.approx(1.0065, abs=5e-4)  # docs/model.md §1: 1.0065
    assert np.count_nonzero((r > 0) & (r < 2 * h)) == 80
    f = wendland_gradient_factor_array(r, h)
    grad = f[:, None] * (-off)  # grad_i W_ij = F (r_i - r_j)
    # zero first moment and zero kernel-gradient sum on the symmetric lattice
    assert np.allclose(np.sum(w[:, None] * off, 0), 0, atol=1e-12)
    assert np.allclose(grad.sum(0), 0, atol=1e-6)
    m = np.einsum("ja,jb->ab", off, grad) * v  # sum (r_j - r_i) (x) grad W V
    assert np.allclose(m, 0.9841 * np.eye(3), atol=5e-4)  # docs/model.md §1
    # viscous operator on u = (y^2, 0, 0): K sum pi grad W V = (1.7745, 0, 0)
    u_j = np.stack([off[:, 1] ** 2, 0 * r, 0 * r], 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        pi = np.where(r > 0, np.sum((0 - u_j) * (-off), 1) / r ** 2, 0.0)
    visc = 10 * np.sum(pi[:, None] * grad, 0) * v
    assert np.allclose(visc, [1.7745, 0, 0], atol=2e-3)
