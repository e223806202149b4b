"""The records of the pair loops (solver/sph/records.py) and the named terms (terms.py).

* every output of loop A, the shifting loop and loop B is written through its record (a numba
  bug loses stores through a namedtuple inside a parallel loop when they are inlined there:
  records.py), in both precisions;
* the constants record holds the values of the formulas it names, in the rows' precision;
* single terms against their formulas, evaluated by hand.
"""
import math

import numpy as np
import pytest

from solver.sph.kernels import wendland_constants
from solver.sph.records import LoopConstants, loop_constants
from solver.sph import terms
from test_rates import lattice, pair_loops


@pytest.mark.parametrize("single", [False, True])
def test_loops_write_every_output(single):
    """Outputs allocated NaN (counts -1) come back finite: each loop wrote every row of every
    field through its record, with every model term on."""
    dx = 0.01
    pos = lattice(6, dx, jitter=0.2)
    nf = pos.shape[0]
    rng = np.random.default_rng(1)
    vel = rng.normal(0.0, 0.01, (nf, 3))
    rho = 1000.0 + rng.normal(0.0, 0.5, nf)
    mass = 1000.0 * dx ** 3 * np.ones(nf)
    out = pair_loops(pos, vel, rho, mass, 1.65 * dx, mu=1e-3, les_coef=1.0, delta_coef=1e-4,
                     shift_coef=1e-3, shifting=True, single=single, blank=np.nan)
    for k in ("lam", "lmat", "normal", "shift_raw", "grad_rho", "norm_d", "nu_delta", "mu_t",
              "shift", "drho", "acc", "wall_acc", "pv", "pt", "pd", "psc", "psm", "pw"):
        assert np.isfinite(out[k]).all(), k
    assert (out["n_neigh"] > 0).all()
    assert np.abs(out["acc"]).max() > 0 and np.abs(out["shift"]).max() > 0


@pytest.mark.parametrize("single", [False, True])
def test_shifting_writes_the_lambda_normal(single):
    """With the lambda normal, the shifting pass writes the normal of every particle it projects
    (free-surface band, enough neighbours, a non-zero <grad lambda>): rows cleared to NaN before
    the pass are finite after it there, and unit vectors."""
    from solver.sph.rates import loop_a2_shifting
    from solver.sph.records import Geometry, ShiftRule
    dx = 0.01
    pos = lattice(6, dx, jitter=0.2)
    nf = pos.shape[0]
    rho = 1000.0 * np.ones(nf)
    mass = 1000.0 * dx ** 3 * np.ones(nf)
    o = pair_loops(pos, np.zeros((nf, 3)), rho, mass, 1.65 * dx, shift_coef=1e-3, shifting=True,
                   single=single)
    band = (o["lam"] >= 0.4) & (o["lam"] <= 0.75) & (o["n_neigh"] >= 10)
    assert band.sum() > 20
    normal = np.full((nf, 3), np.nan)
    geo = Geometry(o["lam"], o["lmat"], normal, o["shift_raw"], o["grad_rho"], o["norm_d"],
                   o["nu_delta"], o["mu_t"], o["n_neigh"])
    loop_a2_shifting(nf, o["_pairs"], o["_rows"], o["_kc"], geo, ShiftRule(1e30, False, True, True),
                     np.zeros(nf, np.bool_), np.zeros((nf, 3)))
    written = np.isfinite(normal).all(axis=1)
    assert written[band].mean() > 0.9
    assert np.allclose(np.linalg.norm(normal[written], axis=1), 1.0, atol=1e-5)
    assert not written[~band & (o["lam"] > 0.75)].any()


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_loop_constants_named_values(dtype):
    h = 0.0123
    kc = loop_constants(h, dtype, 4e-4, (0.0, -1.0, 0.0), (1.0, 2.0, 3.0))
    assert isinstance(kc, LoopConstants)
    assert all(type(v) is np.dtype(dtype).type for v in kc)
    inv_h, aw, af = wendland_constants(h)
    assert kc.inv_h == dtype(inv_h) and kc.aw == dtype(aw) and kc.af == dtype(af)
    assert kc.two_h == dtype(2 * h) and kc.eps2 == dtype(1e-12 * h * h)
    assert kc.k_visc == dtype(terms.K_VISC) == 10 and kc.shift_r == dtype(terms.SHIFT_R)
    assert (kc.lo_y, kc.hi_z, kc.wall_l2) == (dtype(-1.0), dtype(3.0), dtype(4e-4))
    assert kc.tiny == dtype(1e-300 if dtype == np.float64 else 1e-30)


def test_terms_against_their_formulas():
    kc = loop_constants(0.02)
    f = lambda term: term.py_func
    rng = np.random.default_rng(3)
    ui, uj, vj, rij, gri, grj, g = (tuple(rng.normal(size=3)) for _ in range(7))
    r2 = float(np.dot(rij, rij))
    # harmonic mean: 2ab/(a+b), 0 for a = b = 0
    assert f(terms.harmonic_mean)(2.0, 3.0, kc) == pytest.approx(2 * 2 * 3 / 5, rel=1e-15)
    assert f(terms.harmonic_mean)(0.0, 0.0, kc) == 0.0
    # pi_ij = (u_i - u_j) . r_ij / r^2
    assert f(terms.viscous_pi)(ui, vj, rij, 1 / r2) == pytest.approx(
        np.dot(np.subtract(ui, vj), rij) / r2, rel=1e-12)
    # psi_ij . g with psi = 2 (rho_j - rho_i)(r_j - r_i)/r^2 - (<grad rho>_i + <grad rho>_j)
    psi = 2 * 1.5 * (-np.asarray(rij)) / r2 - (np.add(gri, grj))
    assert f(terms.density_diffusion)(0.7, 1.5, 1 / r2, rij, gri, grj, g, kc) == pytest.approx(
        0.7 * np.dot(psi, g), rel=1e-12)
    # pair force: K pi (mu + mu_t) - (p_i + p_j)
    assert f(terms.pair_force)(0.3, 1e-3, 2e-3, 5.0, 7.0, kc) == pytest.approx(
        10 * 0.3 * 3e-3 - 12.0, rel=1e-14)
    # anti-clumping bracket: 1 + 0.2 (W/W(dx))^4
    assert f(terms.anticlumping_weight)(0.5, 1 / 0.25, kc) == pytest.approx(1 + 0.2 * 2.0 ** 4)
    # ||D|| = sqrt(2 D:D): simple shear du_x/dy = s gives |s|
    assert f(terms.strain_norm)(0, 2.5, 0, 0, 0, 0, 0, 0, 0) == pytest.approx(2.5)
    # kernel gradient: F(r) V_j r_ij with the Wendland C2 F = -5 alpha/h^2 (1 - q/2)^3
    h = 0.02
    w, *gk = f(terms.kernel_gradient)(math.sqrt(r2) * 0.01, *np.multiply(rij, 0.01), 2.0, kc)
    q = math.sqrt(r2) * 0.01 / h
    alpha = 21 / (16 * math.pi * h ** 3)
    assert w == pytest.approx(alpha * (1 - q / 2) ** 4 * (2 * q + 1), rel=1e-12)
    assert gk == pytest.approx(tuple(-5 * alpha / h ** 2 * (1 - q / 2) ** 3 * 2.0 * 0.01 * x
                                     for x in rij), rel=1e-12)
