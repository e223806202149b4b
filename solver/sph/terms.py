"""The terms of the equations, one function each, with its formula and its source.

The pair loops of ``rates.py`` are sums over the neighbours j of a fluid particle i; each term
below is the contribution of one pair (or a per-particle closure), an inline numba function of
scalars and 3-tuples (numba inlines it into the loop, so the tuples cost nothing), in the
precision of its arguments.  Every literal comes from ``kc`` (``records.LoopConstants``), so that
no float64 constant promotes a float32 loop.  Notation as in docs/model.md §0.2: r_ij = r_i - r_j,
g = grad_i W_ij V_j, V_j = m_j / rho_j, u the velocity, du the shifting velocity.

Adding a pair term is one function here, its call in the loop of rates.py that sums it, and its
test (docs/architecture.md, "Adding a pair term").
"""
import math

import numba as nb

from solver.sph.kernels import wendland_pair

K_VISC = 10.0  # 2 (d + 2) for d = 3 (docs/model.md §4.4)
SHIFT_R = 0.2  # anti-clumping coefficient R (docs/model.md §3.1)
SHIFT_N = 4  # anti-clumping exponent n (written out as wr2 * wr2 in anticlumping_weight)
LAMBDA_SPLASH = 0.4  # lambda below which a particle is isolated (docs/model.md §3.4)
LAMBDA_SURFACE = 0.75  # lambda at or below which a particle is at the free surface (3.2)
MIN_NEIGHBOURS = 10  # fewer neighbours: no LES, no diffusion, no shifting (docs/model.md §3.4)


@nb.njit(cache=True, inline="always")
def dot(a, b):
    """a . b of two 3-tuples."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@nb.njit(cache=True, inline="always")
def kernel_gradient(r, rx, ry, rz, vj, kc):
    """W_ij and grad_i W_ij V_j (3 scalars) of the Wendland C2 kernel (docs/model.md §1; Wendland
    1995): grad_i W_ij = F(r) r_ij with F = -5 alpha_W t^3 / h^2, t = max(1 - r/2h, 0); W = F = 0
    from r = 2h on, so the loops need no cut-off branch (kernels.wendland_pair).  Flat scalars,
    not a nested tuple: numba's array analysis fails on nested tuples inlined into a parallel
    loop."""
    w, f = wendland_pair(r, kc.inv_h, kc.aw, kc.af, kc.zero, kc.half, kc.one, kc.two)
    fv = f * vj
    return w, fv * rx, fv * ry, fv * rz


@nb.njit(cache=True, inline="always")
def anticlumping_weight(w, inv_wdx, kc):
    """The bracket of the shifting law, 1 + R (W_ij / W(dx))^n with R = 0.2, n = 4 (docs/model.md
    §3.1; the delta+-SPH shifting of Sun et al. 2017): the short-range repulsion against clumping."""
    wr = w * inv_wdx
    wr2 = wr * wr
    return kc.one + kc.shift_r * wr2 * wr2


@nb.njit(cache=True, inline="always")
def harmonic_mean(a, b, kc):
    """2 a b / (a + b) of two non-negative coefficients (the pair values nu^delta_ij and mu^T_ij,
    docs/model.md §2.3 and §4.3); 0 when a = b = 0 (the guard ``tiny`` in the denominator leaves
    every other value bit-identical)."""
    return kc.two * a * b / (a + b + kc.tiny)


@nb.njit(cache=True, inline="always")
def continuity_divergence(ui, uj, g):
    """(u_j - u_i) . grad_i W_ij V_j: the pair term of -rho_i div(u) in (C) (docs/model.md §0.4)."""
    return (uj[0] - ui[0]) * g[0] + (uj[1] - ui[1]) * g[1] + (uj[2] - ui[2]) * g[2]


@nb.njit(cache=True, inline="always")
def shifting_continuity(rhoi, rhoj, si_g, sj_g):
    """(rho_i du_i + rho_j du_j) . grad_i W_ij V_j: the shifting term div(rho du) of (C)
    (docs/model.md §0.4; the delta-ALE form of Antuono et al. 2021); si_g = du_i . g."""
    return rhoi * si_g + rhoj * sj_g


@nb.njit(cache=True, inline="always")
def density_diffusion(nu_ij, drho, inv_r2, rij, gr_i, gr_j, g, kc):
    """nu^delta_ij psi_ij . grad_i W_ij V_j, the renormalised delta-SPH diffusion D_i (docs/model.md
    §2.1; Antuono et al. 2010, 2012): psi_ij = 2 (rho_j - rho_i) (r_j - r_i) / r_ij^2
    - (<grad rho>^L_i + <grad rho>^L_j); drho = rho_j - rho_i."""
    c = -kc.two * drho * inv_r2  # (r_j - r_i) = -r_ij
    psx = c * rij[0] - (gr_i[0] + gr_j[0])
    psy = c * rij[1] - (gr_i[1] + gr_j[1])
    psz = c * rij[2] - (gr_i[2] + gr_j[2])
    return nu_ij * (psx * g[0] + psy * g[1] + psz * g[2])


@nb.njit(cache=True, inline="always")
def shifting_momentum(rhoi, rhoj, si_g, sj_g, ui, uj):
    """rho_i u_i (du_i . grad_i W_ij V_j) + rho_j u_j (du_j . grad_i W_ij V_j): the pair term of
    div(rho u (x) du) in (M) (docs/model.md §0.4; Antuono et al. 2021)."""
    a_i = rhoi * si_g
    a_j = rhoj * sj_g
    return (a_i * ui[0] + a_j * uj[0], a_i * ui[1] + a_j * uj[1], a_i * ui[2] + a_j * uj[2])


@nb.njit(cache=True, inline="always")
def viscous_pi(ui, vj, rij, inv_r2):
    """pi_ij = (u_i - u_j) . r_ij / r_ij^2 (docs/model.md §4.4), with u_j the viscous velocity of a
    ghost neighbour (§5.3)."""
    return ((ui[0] - vj[0]) * rij[0] + (ui[1] - vj[1]) * rij[1] + (ui[2] - vj[2]) * rij[2]) * inv_r2


@nb.njit(cache=True, inline="always")
def pair_force(pij, mu, mt_ij, pi_, pj, kc):
    """The factor of grad_i W_ij V_j in rho_i du_i/dt: K pi_ij (mu + mu^T_ij) - (p_i + p_j), the
    viscous and eddy-viscous force (docs/model.md §4.4, K = 2 (d + 2)) and the pressure gradient
    of (M) (§0.4)."""
    return kc.k_visc * pij * (mu + mt_ij) - (pi_ + pj)


@nb.njit(cache=True, inline="always")
def wall_power(vi, pi_, pj, ui, uj, g):
    """V_i (p_j u_i + p_i u_j) . grad_i W_ij V_j of a ghost pair: minus the power of the wall's
    pressure force on particle i (docs/model.md §7.2, P_wall)."""
    return vi * ((pj * ui[0] + pi_ * uj[0]) * g[0] + (pj * ui[1] + pi_ * uj[1]) * g[1]
                 + (pj * ui[2] + pi_ * uj[2]) * g[2])


@nb.njit(cache=True, inline="always")
def wall_damping(kc, x, y, z):
    """The near-wall factor of the eddy viscosity, l^2 / (C_s 2h)^2 with the mixing length
    1/l^2 = 1/(C_s 2h)^2 + 1/(kappa y)^2 (Mason & Thomson 1992, J. Fluid Mech. 242, 51): y^2 /
    (y^2 + (C_s 2h/kappa)^2), y the distance to the nearest wall of the box."""
    d = min(x - kc.lo_x, kc.hi_x - x, y - kc.lo_y, kc.hi_y - y, z - kc.lo_z, kc.hi_z - z)
    d = max(d, kc.zero)
    return d * d / (d * d + kc.wall_l2)


@nb.njit(cache=True, inline="always")
def strain_norm(g00, g01, g02, g10, g11, g12, g20, g21, g22):
    """||D|| = sqrt(2 D:D) of the strain rate D = (grad u + grad u^T)/2 (docs/model.md §4.2)."""
    d01 = 0.5 * (g01 + g10)
    d02 = 0.5 * (g02 + g20)
    d12 = 0.5 * (g12 + g21)
    dd = g00 * g00 + g11 * g11 + g22 * g22 + 2.0 * (d01 * d01 + d02 * d02 + d12 * d12)
    return math.sqrt(2.0 * dd)
