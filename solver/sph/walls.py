"""Ghost-fluid (mirror) particles for the six walls of the box tank (docs/model.md §5).

A fluid particle within ``reach`` of k walls makes 2^k - 1 ghosts: one for every non-empty subset of
those walls (face, edge and corner ghosts).  A ghost is stored as its parent index and one code per
axis: 0 = not reflected, 1 = reflected across the low wall (x -> -x), 2 = across the high wall
(x -> 2L - x).  Ghost fields are recomputed from the parent at every RK stage:

* position r_g = R_g r_i (mirror), volume V_g = V_i (docs/model.md §5.2);
* pressure p_g = p_i + rho_i g_eff . (r_g - r_i), clamped at p_g >= 0 for roof ghosts
  (docs/model.md §5.2); density rho_g = rho0 + p_g / c0^2 (docs/model.md §5.2);
* velocity: free-slip u_g = R_g u_i; no-slip u_g = (-1)^|s| u_i (docs/model.md §5.3);
* after loop A: lambda_g = lambda_i, ||D||-derived nu_delta_g, mu_T_g copied; delta u_g = R_g delta u_i;
  <grad rho>_g = R_g (<grad rho>_i - G_h) + G_h with G_h = rho_i g_eff / c0^2.
"""
import numba as nb
import numpy as np

from solver.sph.eos import density


@nb.njit(cache=True, inline="always")
def _axis_count(x, bound, reach):
    """Number of reflection options of a coordinate: 1 (none) + the walls closer than reach."""
    return 1 + (1 if x < reach else 0) + (1 if bound - x < reach else 0)


@nb.njit(cache=True, inline="always")
def _axis_code(x, reach, k):
    """The k-th reflection option of a coordinate: 0 (none), then 1 (low wall) if it is within
    reach of it, then 2 (high wall)."""
    if k == 0:
        return 0
    if k == 1 and x < reach:
        return 1
    return 2


@nb.njit(cache=True, inline="always")
def ghost_count_row(i, pos, bounds, reach):
    """Ghosts of fluid particle i: one per non-empty subset of the walls within reach."""
    return (_axis_count(pos[i, 0], bounds[0], reach) * _axis_count(pos[i, 1], bounds[1], reach)
            * _axis_count(pos[i, 2], bounds[2], reach) - 1)


@nb.njit(cache=True, inline="always")
def ghost_fill_row(i, g, pos, bounds, reach, parent, code):
    """Write the ghosts of fluid particle i from slot g on (parent, per-axis codes)."""
    nx = _axis_count(pos[i, 0], bounds[0], reach)
    ny = _axis_count(pos[i, 1], bounds[1], reach)
    nz = _axis_count(pos[i, 2], bounds[2], reach)
    for a in range(nx):
        for b in range(ny):
            for c in range(nz):
                if a == 0 and b == 0 and c == 0:
                    continue
                parent[g] = i
                code[g, 0] = _axis_code(pos[i, 0], reach, a)
                code[g, 1] = _axis_code(pos[i, 1], reach, b)
                code[g, 2] = _axis_code(pos[i, 2], reach, c)
                g += 1


@nb.njit(cache=True)
def generate_ghosts(pos, bounds, reach):
    """Ghost parents and reflection codes for fluid positions ``pos`` (n, 3).

    bounds = (L, W, D); a wall makes ghosts of the particles closer to it than ``reach``.
    Returns parent (ng,) int64 and code (ng, 3) int8, the ghosts of particle 0 first, then 1...
    """
    n = pos.shape[0]
    count = 0
    for i in range(n):
        count += ghost_count_row(i, pos, bounds, reach)
    parent = np.empty(count, np.int64)
    code = np.empty((count, 3), np.int8)
    g = 0
    for i in range(n):
        ghost_fill_row(i, g, pos, bounds, reach, parent, code)
        g += ghost_count_row(i, pos, bounds, reach)
    return parent, code


@nb.njit(cache=True, inline="always")
def _mirror(x, c, bound):
    if c == 1:
        return -x
    if c == 2:
        return 2.0 * bound - x
    return x


@nb.njit(cache=True, inline="always")
def frame_acceleration(rx, ry, rz, wx, wy, wz, ax, ay, az):
    """The rotating tank frame's position terms per unit mass at r' = (rx, ry, rz) from the
    pivot: Euler -alpha x r' and centrifugal -omega x (omega x r') (tank axes; docs/model.md
    §0.1a). Shared by the per-particle frame terms (frame.frame_row) and the ghosts'
    extrapolation (ghost_state_row)."""
    cx, cy, cz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx  # omega x r'
    return (-(ay * rz - az * ry) - (wy * cz - wz * cy),
            -(az * rx - ax * rz) - (wz * cx - wx * cz),
            -(ax * ry - ay * rx) - (wx * cy - wy * cx))


@nb.njit(cache=True, inline="always")
def add_coriolis(fx, fy, fz, wx, wy, wz, ux, uy, uz):
    """(f - 2 omega x u): the Coriolis acceleration of a velocity u in a frame turning at omega,
    added to f (tank axes)."""
    return (fx - 2.0 * (wy * uz - wz * uy), fy - 2.0 * (wz * ux - wx * uz),
            fz - 2.0 * (wx * uy - wy * ux))


@nb.njit(cache=True, inline="always")
def ghost_state_row(g, j, i, code, bounds, g_eff, inv_c2, rho0, no_slip, clone,
                    ppos, pvel, pp, prho, pvol, pos, u_fs, u_vis, rho, p, vol):
    """Row j of ghost g from its parent i: position ppos[i], velocity pvel[i], pressure pp,
    density prho and volume pvol of the parent (docs/model.md §5.2-5.3)."""
    nref = 0
    dp = 0.0
    for a in range(3):
        c = code[g, a]
        xg = _mirror(ppos[i, a], c, bounds[a])
        pos[j, a] = xg
        dp += g_eff[a] * (xg - ppos[i, a])
        if c != 0:
            nref += 1
            u_fs[j, a] = -pvel[i, a]
        else:
            u_fs[j, a] = pvel[i, a]
    if g_eff.shape[0] == 12:
        # a rotating tank (g_eff = body, omega, alpha, pivot): the hydrostatic extrapolation
        # with the local body force b - alpha x r' - omega x (omega x r') at the midpoint of
        # parent and ghost (exact for its linear variation; docs/model.md §0.1a)
        fx, fy, fz = frame_acceleration(0.5 * (pos[j, 0] + ppos[i, 0]) - g_eff[9],
                                        0.5 * (pos[j, 1] + ppos[i, 1]) - g_eff[10],
                                        0.5 * (pos[j, 2] + ppos[i, 2]) - g_eff[11],
                                        g_eff[3], g_eff[4], g_eff[5], g_eff[6], g_eff[7], g_eff[8])
        dp = ((g_eff[0] + fx) * (pos[j, 0] - ppos[i, 0]) + (g_eff[1] + fy) * (pos[j, 1] - ppos[i, 1])
              + (g_eff[2] + fz) * (pos[j, 2] - ppos[i, 2]))
    sign = -1.0 if nref % 2 == 1 else 1.0
    for a in range(3):
        u_vis[j, a] = sign * pvel[i, a] if no_slip else u_fs[j, a]
    if clone:
        pg = pp
        rg = prho
    else:
        pg = pp + prho * dp
        if code[g, 2] == 2 and pg < 0.0:  # roof ghost: no suction (docs/model.md §5.2)
            pg = 0.0
        rg = density(inv_c2, pg, rho0)
    p[j] = pg
    rho[j] = rg
    vol[j] = pvol


@nb.njit(cache=True, parallel=True)
def update_ghost_state(nf, parent, code, bounds, g_eff, c0, rho0, no_slip, clone,
                       pos, u_fs, u_vis, rho, p, vol):
    """Ghost positions, velocities, pressure, density and volume from the parents (docs/model.md §5.2-5.3).

    The combined arrays hold fluid particles in [0, nf) and ghosts after them.  With ``clone``
    the ghost keeps the parent's pressure and density (clone particles, docs/model.md §5.4).
    """
    ng = parent.shape[0]
    inv_c2 = 1.0 / (c0 * c0)
    for g in nb.prange(ng):
        i = parent[g]
        ghost_state_row(g, nf + g, i, code, bounds, g_eff, inv_c2, rho0, no_slip, clone,
                        pos, u_fs, p[i], rho[i], vol[i], pos, u_fs, u_vis, rho, p, vol)


@nb.njit(cache=True)
def copy_ghost_lambda(nf, parent, lam):
    # serial: a parallel region costs ~20 us to start, more than this copy at N = 10-20
    for g in range(parent.shape[0]):
        lam[nf + g] = lam[parent[g]]


@nb.njit(cache=True, inline="always")
def ghost_fields_row(g, j, i, code, g_eff, inv_c2, clone, rho, shift, grad_rho, nu_delta, mu_t):
    """Row j of ghost g: the loop-A fields of its parent i, mirrored or copied (docs/model.md §5.2)."""
    for a in range(3):
        gh = 0.0 if clone else rho[i] * g_eff[a] * inv_c2
        if code[g, a] != 0:
            shift[j, a] = -shift[i, a]
            grad_rho[j, a] = -(grad_rho[i, a] - gh) + gh
        else:
            shift[j, a] = shift[i, a]
            grad_rho[j, a] = grad_rho[i, a]
    nu_delta[j] = nu_delta[i]
    mu_t[j] = mu_t[i]


@nb.njit(cache=True, parallel=True)
def update_ghost_fields(nf, parent, code, g_eff, c0, clone, rho, shift, grad_rho, nu_delta, mu_t):
    """Fields computed in loop A, mirrored or copied to the ghosts (docs/model.md §5.2)."""
    inv_c2 = 1.0 / (c0 * c0)
    for g in nb.prange(parent.shape[0]):
        ghost_fields_row(g, nf + g, parent[g], code, g_eff, inv_c2, clone, rho, shift, grad_rho,
                         nu_delta, mu_t)
