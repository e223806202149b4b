"""The per-row functions both backends share (numba device-inlinable functions of one row
index): loading a stage's rows (fluid and ghosts) with the equation of state, finishing the
ghost rows after loop A, the list displacements, the RK4 combination and the wall reflection.
The cpu backend calls them from parallel loops, the cuda backend from its kernels."""
from __future__ import annotations

import numba as nb

from solver.sph.eos import pressure
from solver.sph.layout import J_MT, J_P, J_RHO, J_S, J_UV, J_X, NJ
from solver.sph.walls import ghost_fields_row, ghost_state_row


@nb.njit(cache=True, inline="always")
def _pack_row(jd, k, c0, c1, x_off, rho_off, out):
    """out[k, c0:c1] = jd[k, c0:c1] in out's precision (model.precision = float32), positions
    relative to x_off (the tank centre) and density as rho - rho_off: the pair loops use only
    differences of positions, and rho_j - rho_i (~1e-3 rho) keeps its digits."""
    for c in range(c0, c1):
        v = jd[k, c]
        if c < J_X + 3:
            v -= x_off[c]
        elif c == J_RHO:
            v -= rho_off
        out[k, c] = v


@nb.njit(cache=True, inline="always")
def load_row(k, nf, pos, vel, rho, mass, c2, inv_c2, rho0, parent, code, bounds, g_eff, no_slip,
             clone, pos_all, u_fs, u_vis, rho_all, p_all, vol_all, jd, single, x_off, jd32):
    """Row k of the stage state: a fluid row from (pos, vel, rho, mass) with the EOS pressure, or
    a ghost row from its parent (walls.ghost_state_row, docs/model.md §5.2-5.3); with ``single``
    also its float32 copy of the columns known before loop A (all but J_S..J_MT)."""
    if k < nf:
        for a in range(3):
            pos_all[k, a] = pos[k, a]
            u_fs[k, a] = vel[k, a]
            u_vis[k, a] = vel[k, a]
        rho_all[k] = rho[k]
        p_all[k] = pressure(c2, rho[k], rho0)
        vol_all[k] = mass[k] / rho[k]
    else:
        g = k - nf
        i = parent[g]
        ghost_state_row(g, k, i, code, bounds, g_eff, inv_c2, rho0, no_slip, clone, pos, vel,
                        pressure(c2, rho[i], rho0), rho[i], mass[i] / rho[i], pos_all, u_fs, u_vis,
                        rho_all, p_all, vol_all)
    if single:
        _pack_row(jd, k, J_X, J_P + 1, x_off, rho0, jd32)
        _pack_row(jd, k, J_UV, NJ, x_off, rho0, jd32)


@nb.njit(cache=True, inline="always")
def finish_row(k, nf, parent, code, g_eff, inv_c2, clone, rho_all, shift, grad_rho, nu_delta,
               mu_t, jd, single, x_off, rho0, jd32):
    """Row k after loop A: a ghost's loop-A fields (walls.ghost_fields_row); with ``single`` the
    float32 copy of those columns (J_S..J_MT)."""
    if k >= nf:
        ghost_fields_row(k - nf, k, parent[k - nf], code, g_eff, inv_c2, clone, rho_all,
                         shift, grad_rho, nu_delta, mu_t)
    if single:
        _pack_row(jd, k, J_S, J_MT + 1, x_off, rho0, jd32)


@nb.njit(cache=True, inline="always")
def displacement_row(i, pos, ref, ref2):
    """Squared displacements of particle i from ref and from ref2."""
    d = d2 = 0.0
    for a in range(3):
        e = pos[i, a] - ref[i, a]
        e2 = pos[i, a] - ref2[i, a]
        d += e * e
        d2 += e2 * e2
    return d, d2


@nb.njit(cache=True, inline="always")
def axpy_row(i, pos0, vel0, rho0_, c, dpos, dvel, drho, pos, vel, rho):
    """Row i of y = y0 + c k."""
    for a in range(3):
        pos[i, a] = pos0[i, a] + c * dpos[i, a]
        vel[i, a] = vel0[i, a] + c * dvel[i, a]
    rho[i] = rho0_[i] + c * drho[i]


@nb.njit(cache=True, inline="always")
def accumulate_row(i, w, reset, vel, shift, acc, drho, kpos, kvel, krho):
    """Row i of k_sum (+)= w k for the RK4 combination; position rate is u + du."""
    for a in range(3):
        vp = w * (vel[i, a] + shift[i, a])
        va = w * acc[i, a]
        if reset:
            kpos[i, a] = vp
            kvel[i, a] = va
        else:
            kpos[i, a] += vp
            kvel[i, a] += va
    if reset:
        krho[i] = w * drho[i]
    else:
        krho[i] += w * drho[i]


@nb.njit(cache=True, inline="always")
def accumulate_next_row(i, w, reset, vel, shift, acc, drho, kpos, kvel, krho, c, pos0, vel0,
                        rho0_, ypos, yvel, yrho):
    """Row i of accumulate and of the next stage state y = y0 + c k (k = (u + du, du/dt,
    drho/dt)).  vel may be yvel: each element is read before it is overwritten."""
    accumulate_row(i, w, reset, vel, shift, acc, drho, kpos, kvel, krho)
    for a in range(3):
        ypos[i, a] = pos0[i, a] + c * (vel[i, a] + shift[i, a])
        yvel[i, a] = vel0[i, a] + c * acc[i, a]
    yrho[i] = rho0_[i] + c * drho[i]


@nb.njit(cache=True, inline="always")
def reflect_row(i, pos, vel, bounds):
    """Safety net (docs/model.md §5.1): reflect particle i back inside the box if it is outside;
    returns 1 if it was."""
    hit = 0
    for a in range(3):
        if pos[i, a] < 0.0:
            pos[i, a] = -pos[i, a]
            vel[i, a] = -vel[i, a]
            hit = 1
        elif pos[i, a] > bounds[a]:
            pos[i, a] = 2.0 * bounds[a] - pos[i, a]
            vel[i, a] = -vel[i, a]
            hit = 1
    return hit
