"""The pair loops of solver.sph.rates tested directly, against properties they must have exactly or
against analytical operators.

The harness below builds the particle rows (columns layout.J_*) and the neighbour lists of a free
particle cloud (no walls, no ghosts) and calls loop A, the shifting loop and loop B as
``Solver.rates`` does.  The tests:

* a linear velocity field gives the exact renormalised velocity gradient (any particle
  arrangement) and, on a cubic lattice, a divergence-free one gives drho/dt = 0 to round-off;
* the viscous operator reproduces the Laplacian of a shear wave (du/dt = -nu k^2 u) times the
  kernel's lattice moment (the discrete-sum error of SPH at fixed h/dx, computed independently),
  and its power is the exact pair sum and never positive;
* every pair term is antisymmetric: sum m du/dt is the external force (docs/model.md, "Pair loops
  and conservation"), pairwise and for a disordered cloud with every model term on; with
  shifting off the pair forces are central (angular momentum is conserved too).
"""
import math

import numpy as np
import pytest

from solver.sph.neighbors import build_neighbour_list_split, compact_neighbour_list
from solver.sph.layout import J_GR, J_MT, J_ND, J_P, J_RHO, J_S, J_U, J_UV, J_VOL, J_X, NJ
from solver.sph.rates import loop_a2_shifting, loop_a_gradients, loop_b_rates
from solver.sph.records import Closures, Geometry, PairList, Rates, ShiftRule, loop_constants
from solver.sph.terms import K_VISC

RHO0, C0 = 1000.0, 20.0


def pair_loops(pos, vel, rho, mass, h, mu=0.0, les_coef=0.0, delta_coef=0.0, delta_const=0.0,
               shift_coef=0.0, shifting=False, body=(0.0, 0.0, 0.0), single=False, blank=0.0):
    """Loop A, shifting, loop B over a free cloud; returns a dict of the per-particle outputs
    (allocated filled with ``blank``, -1 for the neighbour counts when it is not 0)."""
    nf = pos.shape[0]
    jd = np.zeros((nf, NJ))
    jd[:, J_X:J_X + 3] = pos
    jd[:, J_U:J_U + 3] = vel
    jd[:, J_UV:J_UV + 3] = vel
    jd[:, J_RHO] = rho
    jd[:, J_P] = C0 ** 2 * (rho - RHO0)
    jd[:, J_VOL] = mass / rho
    two_h = 2.0 * h
    reach = 1.2 * two_h
    lo, hi = pos.min(axis=0) - reach, pos.max(axis=0) + reach
    start, idx, gstart = build_neighbour_list_split(np.ascontiguousarray(pos), nf, reach, lo, hi)
    cidx, cgstart, cend = np.empty_like(idx), np.empty(nf, np.int64), np.empty(nf, np.int64)
    compact_neighbour_list(nf, start, gstart, idx, np.ascontiguousarray(pos), reach * reach, cidx,
                           cgstart, cend)
    ftype = np.float32 if single else np.float64
    kc = loop_constants(h, ftype)
    rho_off = RHO0 if single else 0.0
    x_off = 0.5 * (pos.min(axis=0) + pos.max(axis=0))

    def rows():  # the rows the loops read: jd itself, or the float32 copy Solver packs
        if not single:
            return jd
        r = jd.copy()
        r[:, J_X:J_X + 3] -= x_off
        r[:, J_RHO] -= rho_off
        return r.astype(np.float32)

    from solver.sph.kernels import wendland_w
    z1, z3 = (lambda: np.full(nf, blank)), (lambda: np.full((nf, 3), blank))
    out = {k: z3() for k in ("normal", "shift_raw", "shift", "acc", "wall_acc")}
    out.update({k: z1() for k in ("lam", "norm_d", "drho", "pv", "pt", "pd", "psc", "psm", "pw")})
    out["lmat"] = np.full((nf, 9), blank)
    out["n_neigh"] = np.full(nf, 0 if blank == 0.0 else -1, np.int64)
    grad_rho, nu_delta, mu_t = z3(), z1(), z1()
    flat = rows().reshape(-1)
    pairs = PairList(start, cgstart, cend, cidx)
    w_dx = ftype(wendland_w(np.mean(np.cbrt(mass / rho)), h))
    geo = Geometry(out["lam"], out["lmat"], out["normal"], out["shift_raw"], grad_rho,
                   out["norm_d"], nu_delta, mu_t, out["n_neigh"])
    loop_a_gradients(nf, pairs, flat, kc, Closures(w_dx, les_coef, delta_coef, delta_const,
                                                   math.inf, shift_coef), geo)
    near = np.zeros(nf, np.bool_)
    loop_a2_shifting(nf, pairs, flat, kc, geo, ShiftRule(1e30, False, False, shifting), near,
                     out["shift"])
    jd[:, J_S:J_S + 3] = out["shift"]
    jd[:, J_GR:J_GR + 3] = grad_rho
    jd[:, J_ND] = nu_delta
    jd[:, J_MT] = mu_t
    out.update(grad_rho=grad_rho, nu_delta=nu_delta, mu_t=mu_t)
    loop_b_rates(nf, pairs, rows().reshape(-1), kc, ftype(mu), ftype(rho_off),
                 np.asarray(body, float), Rates(out["drho"], out["acc"], out["wall_acc"], out["pv"],
                                                out["pt"], out["pd"], out["psc"], out["psm"],
                                                out["pw"]))
    out["cidx"], out["start"], out["cend"] = cidx, start, cend
    out["_pairs"], out["_rows"], out["_kc"] = pairs, flat, kc
    return out


def lattice(n, dx, jitter=0.0, seed=0):
    """n^3 cubic lattice of spacing dx (cell centres), optionally jittered by +-jitter dx."""
    g = (np.arange(n) + 0.5) * dx
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    if jitter:
        pos = pos + jitter * dx * np.random.default_rng(seed).uniform(-1.0, 1.0, pos.shape)
    return pos


def interior(pos, dx, n, layers):
    """Particles at least ``layers`` lattice layers inside the cloud (their support is full)."""
    lo, hi = (layers - 0.01) * dx, (n - layers + 0.01) * dx
    return np.all((pos > lo) & (pos < hi), axis=1)


DX = 0.01
H = 1.5 * DX  # 2h = 3 dx


def _cloud(n, jitter=0.0, seed=0):
    pos = lattice(n, DX, jitter, seed)
    rho = np.full(len(pos), RHO0)
    mass = rho * DX ** 3
    return pos, rho, mass


def _disordered(n, seed, cloud_seed, drho, speed):
    """A lattice jittered by +-0.2 dx with densities perturbed by +-drho rho0 (masses to match)
    and random velocities of scale ``speed``: (pos, vel, rho, mass)."""
    rng = np.random.default_rng(seed)
    pos, rho, mass = _cloud(n, jitter=0.2, seed=cloud_seed)
    rho = rho * (1.0 + drho * rng.uniform(-1, 1, len(rho)))
    vel = rng.normal(scale=speed, size=pos.shape)
    return pos, vel, rho, rho * DX ** 3


def test_linear_velocity_field_gives_the_exact_gradient_on_a_disordered_cloud():
    n = 10
    pos, rho, mass = _cloud(n, jitter=0.25, seed=1)
    G = np.random.default_rng(2).normal(size=(3, 3))
    vel = pos @ G.T  # u = G x
    out = pair_loops(pos, vel, rho, mass, H)
    D = 0.5 * (G + G.T)
    expect = math.sqrt(2.0 * np.sum(D * D))
    inside = interior(pos, DX, n, 3)
    renormalised = out["lam"] >= 0.05
    sel = renormalised & (out["n_neigh"] >= 10)
    assert inside.sum() > 50 and np.all(sel[inside])
    err = np.abs(out["norm_d"][sel] - expect) / expect
    assert err.max() < 1e-10, err.max()
    # a linear density field: the renormalised density gradient is exact as well
    a = np.array([3.0, -1.0, 2.0])
    rho_lin = RHO0 * (1.0 + 1e-3 * (pos - pos.mean(axis=0)) @ a)
    out = pair_loops(pos, np.zeros_like(pos), rho_lin, rho_lin * DX ** 3, H)
    g_err = np.abs(out["grad_rho"][sel] - RHO0 * 1e-3 * a).max() / (RHO0 * 1e-3 * np.abs(a).max())
    assert g_err < 1e-8, g_err


def test_divergence_free_linear_field_leaves_the_density_unchanged_on_a_lattice():
    n = 10
    pos, rho, mass = _cloud(n)
    rng = np.random.default_rng(3)
    G = rng.normal(size=(3, 3))
    G -= np.trace(G) / 3.0 * np.eye(3)  # div u = 0
    out = pair_loops(pos, pos @ G.T, rho, mass, H)
    inside = interior(pos, DX, n, 3)
    scale = RHO0 * np.abs(G).max()
    assert np.abs(out["drho"][inside]).max() < 1e-10 * scale
    # and a compressing field gives drho/dt = -rho div u (to the lattice's kernel-sum accuracy)
    G2 = G + 0.7 * np.eye(3)
    out = pair_loops(pos, pos @ G2.T, rho, mass, H)
    expect = -RHO0 * np.trace(G2)
    rel = np.abs(out["drho"][inside] / expect - 1.0)
    assert rel.max() < 0.02, rel.max()


def _slab(nxy, nz, dx):
    """A lattice slab of nxy x nxy x nz particles (cell centres, spacing dx)."""
    gx, gz = (np.arange(nxy) + 0.5) * dx, (np.arange(nz) + 0.5) * dx
    return np.stack(np.meshgrid(gx, gx, gz, indexing="ij"), axis=-1).reshape(-1, 3)


def lattice_laplacian_moment(support):
    """The ratio of the viscous operator's lattice sum to its continuous value for a long wave:
    -K/2 sum_j F(r) X^2 Z^2 / r^2 dx^3 over the cubic lattice (2h = support dx; the continuous
    integral is exactly 1 for K = 2(d + 2)).  The discrete-sum (zeroth-order) error of SPH at
    fixed h/dx: it does not vanish with the wavelength, only as the support grows."""
    h = 0.5 * support
    m = int(math.ceil(support)) + 1
    g = np.arange(-m, m + 1, dtype=float)
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    r = np.sqrt(X ** 2 + Y ** 2 + Z ** 2)
    q = r / h
    alpha = 21.0 / (16.0 * math.pi * h ** 3)
    F = np.where((q < 2.0) & (r > 0), -5.0 * alpha / h ** 2 * np.clip(1 - q / 2, 0, None) ** 3, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        term = np.where(r > 0, F * X ** 2 * Z ** 2 / np.maximum(r, 1e-300) ** 2, 0.0)
    return -0.5 * K_VISC * term.sum()


def _shear_wave_ratio(support, n_wave):
    """Viscous acceleration of u_x = U sin(k z) (wavelength n_wave dx) over -nu k^2 u_x, at the
    interior particles where |sin| > 1/2 (one value: the lattice makes it uniform)."""
    h = 0.5 * support * DX
    layers = int(math.ceil(support)) + 1
    pos = _slab(2 * layers + 1, n_wave + 2 * layers, DX)
    rho = np.full(len(pos), RHO0)
    k = 2.0 * math.pi / (n_wave * DX)
    U, nu = 0.1, 1e-3
    vel = np.zeros_like(pos)
    vel[:, 0] = U * np.sin(k * pos[:, 2])
    out = pair_loops(pos, vel, rho, rho * DX ** 3, h, mu=RHO0 * nu)
    lo, hi = (layers - 0.01) * DX, pos.max(axis=0) - (layers - 1.01) * DX
    sel = np.all((pos > lo) & (pos < hi), axis=1) & (np.abs(np.sin(k * pos[:, 2])) > 0.5)
    ratio = out["acc"][sel, 0] / (-nu * k * k * vel[sel, 0])
    assert sel.sum() > 10 and ratio.std() < 1e-9
    return ratio.mean()


@pytest.mark.parametrize("support", [2.7, 3.3])
def test_viscous_operator_is_the_laplacian_times_the_lattice_moment(support):
    """A shear wave u_x = U sin(k z): the loop's viscous acceleration is -nu k^2 u_x times the
    lattice moment of the kernel (the SPH discrete-sum error at fixed h/dx), up to the (k h)^2
    term of the kernel's smoothing, which vanishes with the wavelength."""
    moment = lattice_laplacian_moment(support)
    r24, r48 = _shear_wave_ratio(support, 24), _shear_wave_ratio(support, 48)
    # smoothing term: (k h)^2 halves twice from 24 to 48 dx; extrapolate the long-wave limit
    limit = r48 + (r48 - r24) / 3.0
    assert abs(limit / moment - 1.0) < 2e-3, (support, r24, r48, moment)
    assert abs(r48 - moment) < abs(r24 - moment)


def test_lattice_moment_of_the_viscous_term_tends_to_one_with_the_support():
    """The discrete-sum error of the viscous term shrinks as 2h/dx grows (at the paper's 2.7 dx the
    lattice under-represents the bulk viscous force by about 12 %)."""
    m = [lattice_laplacian_moment(s) for s in (2.7, 3.0, 3.3, 4.0, 6.0)]
    assert all(a < b for a, b in zip(m, m[1:])), m
    assert abs(m[-1] - 1.0) < 0.01 and 0.8 < m[0] < 0.95, m


def test_viscous_power_is_the_exact_pair_sum_and_dissipative():
    pos, vel, rho, mass = _disordered(7, seed=4, cloud_seed=5, drho=1e-3, speed=0.1)
    mu = RHO0 * 1e-3
    out = pair_loops(pos, vel, rho, mass, H, mu=mu)
    # independent O(n^2) sum: P_V = 1/2 sum_ij K mu V_i V_j F(r) r^2 pi_ij^2 (<= 0, F < 0)
    V = mass / rho
    rij = pos[:, None, :] - pos[None, :, :]
    r = np.sqrt((rij ** 2).sum(-1))
    q = r / H
    alpha = 21.0 / (16.0 * math.pi * H ** 3)
    F = np.where(q < 2.0, -5.0 * alpha / H ** 2 * np.clip(1.0 - q / 2.0, 0, None) ** 3, 0.0)
    np.fill_diagonal(F, 0.0)
    uij = vel[:, None, :] - vel[None, :, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        pij = np.where(r > 0, (uij * rij).sum(-1) / np.maximum(r, 1e-300) ** 2, 0.0)
    p_ref = 0.5 * np.sum(K_VISC * mu * V[:, None] * V[None, :] * F * r ** 2 * pij ** 2)
    p_loop = out["pv"].sum()
    assert p_ref < 0.0
    assert abs(p_loop - p_ref) < 1e-10 * abs(p_ref), (p_loop, p_ref)


@pytest.mark.parametrize("single", [False, True], ids=["float64", "float32"])
def test_momentum_sum_is_the_external_force_with_every_term_on(single):
    pos, vel, rho, mass = _disordered(8, seed=6, cloud_seed=7, drho=2e-3, speed=0.2)
    body = np.array([0.7, -0.2, -9.81])
    out = pair_loops(pos, vel, rho, mass, H, mu=RHO0 * 1e-3, les_coef=RHO0 * (0.18 * 2 * H) ** 2,
                     delta_coef=(2.22 * 2 * H) ** 2, shift_coef=0.5 * 2 * H, shifting=True,
                     body=body, single=single)
    assert np.abs(out["shift"]).max() > 0 and out["mu_t"].max() > 0 and out["nu_delta"].max() > 0
    internal = mass[:, None] * (out["acc"] - body)  # m_i du_i/dt minus the body force
    scale = np.abs(internal).sum(axis=0).max()  # the size of the pair terms summed
    resid = np.abs(internal.sum(axis=0)).max() / scale
    assert resid < (1e-6 if single else 1e-14), resid
    # the continuity equation conserves mass only with the density diffusion's zero-sum form:
    # sum V_i drho_i/dt has no such property; not asserted.


def test_two_particles_exchange_equal_and_opposite_central_forces():
    rng = np.random.default_rng(8)
    pos = np.array([[0.0, 0.0, 0.0], [0.6, 0.5, -0.4]]) * H
    vel = rng.normal(scale=0.3, size=(2, 3))
    rho = np.array([RHO0 * 1.002, RHO0 * 0.999])
    mass = np.array([1.0, 1.3]) * RHO0 * DX ** 3
    body = np.array([0.0, 0.0, -9.81])
    out = pair_loops(pos, vel, rho, mass, H, mu=RHO0 * 1e-2, body=body)
    f = mass[:, None] * (out["acc"] - body)
    assert np.abs(f[0]).max() > 0
    assert np.abs(f[0] + f[1]).max() < 1e-14 * np.abs(f[0]).max()
    # central: the pair force is along r_ij, so the torque about any point cancels
    r01 = pos[0] - pos[1]
    assert np.linalg.norm(np.cross(f[0], r01)) < 1e-12 * np.linalg.norm(f[0]) * np.linalg.norm(r01)


def test_angular_momentum_is_conserved_without_shifting():
    pos, vel, rho, mass = _disordered(7, seed=9, cloud_seed=10, drho=2e-3, speed=0.2)
    out = pair_loops(pos, vel, rho, mass, H, mu=RHO0 * 1e-3, les_coef=RHO0 * (0.18 * 2 * H) ** 2,
                     delta_coef=(2.22 * 2 * H) ** 2)
    internal = mass[:, None] * out["acc"]
    torque = np.cross(pos - pos.mean(axis=0), internal).sum(axis=0)
    scale = (np.linalg.norm(pos - pos.mean(axis=0), axis=1)[:, None] * np.abs(internal)).sum()
    assert np.abs(torque).max() < 1e-13 * scale
