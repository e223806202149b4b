"""Energies, powers and forces of one RK stage (docs/model.md §7 and §8).

``stage_sums`` reduces the per-particle arrays of loop B into the scalars listed in ``SUMS``.
Sign conventions (docs/output.md): P_V, P_V_turb, P_N <= 0 when they dissipate.

Energy identity (docs/model.md §7.2, exact for the semi-discrete system):
    d(E_K + E_P + E_C)/dt = P_NF + P_V + P_V_turb + P_N72,
    P_N72 = P_D + P_shift_C + P_shift_M + P_shift_g + P_wall,
and the paper's P_N (E_M = E_K + E_P) is P_N = P_N72 - dE_C/dt (docs/model.md §7.2).  ``P_N_resid`` is
the residual form dE_K + dE_P + dE_C - P_NF - P_V - P_V_turb, computed from the stage rates: it must
equal P_N72 to round-off (the check, never the definition).
"""
import math

import numba as nb
import numpy as np

from solver.sph.eos import pressure
from solver.sph.kernels import wendland_w_array

SUMS = ("E_K", "E_P", "E_C", "P_NF", "P_V", "P_V_turb", "P_D", "P_shift_C", "P_shift_M",
        "P_shift_g", "P_wall", "dE_K", "dE_P", "dE_C", "F_x", "F_y", "F_z", "Fg_x", "Fg_y", "Fg_z",
        "mom_x", "mom_y", "mom_z", "max_speed", "max_acc", "rho_min", "rho_max", "nu_t_max",
        "nu_delta_max", "visc_dt_min", "x_cm", "y_cm", "z_cm", "n_outside", "finite",
        "P_V_wall", "P_V_turb_wall")
# P_V_wall, P_V_turb_wall: the parts of P_V and P_V_turb of the particles within 2h of the floor
# or a side wall (where the wall layer is, and where plain Smagorinsky is known to over-dissipate)
S = {name: k for k, name in enumerate(SUMS)}
# integer slots as module constants (numba freezes them at compile time)
for _name, _k in S.items():
    globals()[f"I_{_name}"] = _k


N_BLOCKS = 16  # stage_sums: fixed particle blocks, so the sums do not depend on the thread count
I_MASS = len(SUMS)  # the block's mass, after the SUMS slots of a block row


@nb.njit(cache=True, parallel=True)
def stage_sums(fluid, rates, fields, body, a_tank, consts, full=True):
    """The SUMS of one stage: N_BLOCKS fixed blocks of particles summed in parallel (each in
    particle order), then combined in block order (sums), or by max / min.

    fluid: records.Particles (the stage state), rates: loop B's records.Rates, fields:
    records.StageFields, body = g - a_tank, consts: records.SumConstants.  ``full=False`` (RK
    stages 2-4, whose sums only feed the powers integrated over the step and the finiteness
    check): the energies, forces, centre of mass, extrema and time-step sums are left at 0
    (they cost a log, two square roots and a division per particle)."""
    nf = fluid.pos.shape[0]
    part = np.zeros((N_BLOCKS, I_MASS + 1))
    for blk in nb.prange(N_BLOCKS):
        _block_sums(blk * nf // N_BLOCKS, (blk + 1) * nf // N_BLOCKS, fluid, rates, fields, body,
                    consts, full, part[blk])
    out = np.zeros(I_MASS)
    combine_blocks(part, a_tank, out)
    return out


@nb.njit(cache=True, inline="always")
def combine_blocks(part, a_tank, out):
    """The SUMS from the block rows of ``part`` (_block_sums), in block order: sums, or max /
    min; then P_NF and the centre of mass.  Shared with the GPU backend's reduction."""
    mtot = 0.0
    for blk in range(part.shape[0]):
        mtot += part[blk, I_MASS]
        for k in range(I_MASS):
            v = part[blk, k]
            if blk == 0:
                out[k] = v
            elif (k == I_max_speed or k == I_max_acc or k == I_rho_max or k == I_nu_t_max
                  or k == I_nu_delta_max):
                out[k] = max(out[k], v)
            elif k == I_rho_min or k == I_visc_dt_min or k == I_finite:
                out[k] = min(out[k], v)
            else:
                out[k] += v
    # P_NF = sum m_i f_NF . u_i = -a_tank . sum m u (docs/model.md §7.2)
    out[I_P_NF] = -(a_tank[0] * out[I_mom_x] + a_tank[1] * out[I_mom_y]
                       + a_tank[2] * out[I_mom_z])
    out[I_x_cm] /= mtot
    out[I_y_cm] /= mtot
    out[I_z_cm] /= mtot


@nb.njit(cache=True, inline="always")
def _block_sums(lo, hi, fluid, rates, fields, body, consts, full, out):
    """Sums of particles [lo, hi) into out (a row of SUMS slots + the mass).

    Local accumulators, stored once at the end: accumulating into out[k] directly chains every
    addition through memory (out may alias the inputs for the compiler) and was 4x slower."""
    pos, vel, rho, mass = fluid.pos, fluid.vel, fluid.rho, fluid.mass
    acc, wall_acc, drho_dt = rates.acc, rates.wall_acc, rates.drho_dt
    pow_visc, pow_turb, pow_diff = rates.pow_visc, rates.pow_turb, rates.pow_diff
    pow_shift_c, pow_shift_m, pow_wall = rates.pow_shift_c, rates.pow_shift_m, rates.pow_wall
    shift, mu_t, nu_delta = fields.shift, fields.mu_t, fields.nu_delta
    g, c0, rho0, mu, two_h = consts.g, consts.c0, consts.rho0, consts.mu, consts.two_h
    bounds, tol = consts.bounds, consts.outside_tol
    c2 = c0 * c0
    finite = True
    mtot = e_k = e_p = e_c = mom_x = mom_y = mom_z = 0.0
    p_v = p_vt = p_d = p_sc = p_sm = p_sg = p_w = de_k = de_p = de_c = 0.0
    p_v_w = p_vt_w = 0.0
    f_x = f_y = f_z = fg_x = fg_y = fg_z = x_cm = y_cm = z_cm = n_out = 0.0
    max_speed = max_acc = rho_max = nu_t_max = nu_delta_max = 0.0
    rho_min = visc_dt_min = np.inf
    for i in range(lo, hi):
        m = mass[i]
        r = rho[i]
        ux, uy, uz = vel[i, 0], vel[i, 1], vel[i, 2]
        mtot += m
        u2 = ux * ux + uy * uy + uz * uz
        mom_x += m * ux
        mom_y += m * uy
        mom_z += m * uz
        p_v += pow_visc[i]
        p_vt += pow_turb[i]
        d_wall = min(pos[i, 0], bounds[0] - pos[i, 0], pos[i, 1], bounds[1] - pos[i, 1],
                     pos[i, 2])
        if d_wall < two_h:
            p_v_w += pow_visc[i]
            p_vt_w += pow_turb[i]
        p_d += pow_diff[i]
        p_sc += pow_shift_c[i]
        p_sm += pow_shift_m[i]
        p_sg += m * g * shift[i, 2]
        p_w += pow_wall[i]
        de_k += m * (ux * acc[i, 0] + uy * acc[i, 1] + uz * acc[i, 2])
        de_p += m * g * (uz + shift[i, 2])
        p = pressure(c2, r, rho0)
        de_c += m / r * p / r * drho_dt[i]
        if not (math.isfinite(u2) and math.isfinite(r) and math.isfinite(pos[i, 0])
                and math.isfinite(pos[i, 1]) and math.isfinite(pos[i, 2])
                and math.isfinite(acc[i, 0] + acc[i, 1] + acc[i, 2] + drho_dt[i])):
            finite = False
        if not full:
            continue
        e_k += 0.5 * m * u2
        e_p += m * g * pos[i, 2]
        e_c += m * c2 * (math.log(r / rho0) + rho0 / r - 1.0)
        f_x -= m * wall_acc[i, 0]
        f_y -= m * wall_acc[i, 1]
        f_z -= m * wall_acc[i, 2]
        fg_x -= m * (acc[i, 0] - body[0])
        fg_y -= m * (acc[i, 1] - body[1])
        fg_z -= m * (acc[i, 2] - body[2])
        x_cm += m * pos[i, 0]
        y_cm += m * pos[i, 1]
        z_cm += m * pos[i, 2]
        max_speed = max(max_speed, math.sqrt(u2))
        max_acc = max(max_acc, math.sqrt(acc[i, 0] ** 2 + acc[i, 1] ** 2 + acc[i, 2] ** 2))
        rho_min = min(rho_min, r)
        rho_max = max(rho_max, r)
        nu_t_max = max(nu_t_max, mu_t[i] / rho0)
        nu_delta_max = max(nu_delta_max, nu_delta[i])
        if (mu + mu_t[i]) > 0.0:
            visc_dt_min = min(visc_dt_min, two_h * two_h * r / (mu + mu_t[i]))
        for ax in range(3):
            x = pos[i, ax]
            if x < -tol or x > bounds[ax] + tol:
                n_out += 1.0
                break
    out[I_E_K], out[I_E_P], out[I_E_C] = e_k, e_p, e_c
    out[I_mom_x], out[I_mom_y], out[I_mom_z] = mom_x, mom_y, mom_z
    out[I_P_V], out[I_P_V_turb], out[I_P_D] = p_v, p_vt, p_d
    out[I_P_V_wall], out[I_P_V_turb_wall] = p_v_w, p_vt_w
    out[I_P_shift_C], out[I_P_shift_M], out[I_P_shift_g], out[I_P_wall] = p_sc, p_sm, p_sg, p_w
    out[I_dE_K], out[I_dE_P], out[I_dE_C] = de_k, de_p, de_c
    out[I_F_x], out[I_F_y], out[I_F_z] = f_x, f_y, f_z
    out[I_Fg_x], out[I_Fg_y], out[I_Fg_z] = fg_x, fg_y, fg_z
    out[I_x_cm], out[I_y_cm], out[I_z_cm] = x_cm, y_cm, z_cm
    out[I_max_speed], out[I_max_acc] = max_speed, max_acc
    out[I_rho_min], out[I_rho_max] = rho_min, rho_max
    out[I_nu_t_max], out[I_nu_delta_max], out[I_visc_dt_min] = nu_t_max, nu_delta_max, visc_dt_min
    out[I_n_outside] = n_out
    out[I_finite] = 1.0 if finite else 0.0
    out[I_MASS] = mtot


def derived_powers(s):
    """P_N (paper convention) and its residual check from one stage's sums."""
    p_n72 = (s[S["P_D"]] + s[S["P_shift_C"]] + s[S["P_shift_M"]] + s[S["P_shift_g"]]
             + s[S["P_wall"]])
    p_n = p_n72 - s[S["dE_C"]]
    resid72 = (s[S["dE_K"]] + s[S["dE_P"]] + s[S["dE_C"]] - s[S["P_NF"]] - s[S["P_V"]]
               - s[S["P_V_turb"]])
    return p_n, p_n72, resid72


def moments(pos, mass, acc, wall_acc, body, pivot):
    """(M, M_global) [N m]: the moment about ``pivot`` of the force of the liquid on the tank,
    from the wall terms, M = -sum m (r - p) x a_wall (each particle's wall force taken at the
    particle), and from the global balance, -sum m (r - p) x (a - body). They differ by the
    moment of the internal pair forces, which is not zero in SPH: the viscous term acts along
    the relative velocity, not along the line between the particles (docs/output.md)."""
    r = np.asarray(pos, dtype=float) - np.asarray(pivot, dtype=float)
    m = np.asarray(mass, dtype=float)[:, None]
    w = np.asarray(wall_acc, dtype=float)
    g = np.asarray(acc, dtype=float) - np.asarray(body, dtype=float)
    return -(m * np.cross(r, w)).sum(axis=0), -(m * np.cross(r, g)).sum(axis=0)


def wall_probe_elevations(pos, case):
    """Free-surface elevation eta at the four wall mid-points (docs/model.md §9.3).

    eta = z of the highest fluid particle in the column within one spacing of the wall and of the
    wall's mid-line, + dz/2 (the top layer sits half a spacing below the surface), - H.
    Order: (x = 0, y = W/2), (x = L, y = W/2), (x = L/2, y = 0), (x = L/2, y = W).
    """
    L, W, H, d = case.length, case.width, case.depth, case.dz
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
    dxh, dyh = case.dx_h, case.dy_h
    sel = (
        (x < dxh) & (np.abs(y - 0.5 * W) < dyh),
        (x > L - dxh) & (np.abs(y - 0.5 * W) < dyh),
        (y < dyh) & (np.abs(x - 0.5 * L) < dxh),
        (y > W - dyh) & (np.abs(x - 0.5 * L) < dxh),
    )
    out = np.full(4, np.nan)
    for k, s in enumerate(sel):
        if np.any(s):
            out[k] = z[s].max() + 0.5 * d - H
    return out


def gauge_elevation(pos, case, x, y):
    """Free-surface height above the floor at (x, y) [m], the column rule of the wall probes:
    the highest fluid particle within one spacing of the point along x and along y, + dz/2
    (resolution: dz vertically, 2 dx horizontally).  nan where the column is dry.  The rule is
    solver.surface.height_field's, at one node."""
    from solver.sph.surface import height_field
    return float(height_field(pos, case.length, case.width, case.dx_h, case.dy_h, case.dz,
                              [x], [y])[0, 0])


PROBE_WET_MIN = 0.5  # Shepard sum sum W V below which a pressure probe is dry (nan)


def probe_pressure(rows_pos, rows_p, rows_vol, h, point):
    """Pressure at ``point`` [Pa]: the Shepard (normalised kernel) interpolation of the stage
    rows, fluid and ghosts (a point on a wall gets the ghost extrapolation of docs/model.md §5.2);
    nan where the kernel sum is below PROBE_WET_MIN (the point is out of the liquid)."""
    d = rows_pos - np.asarray(point)
    r = np.sqrt((d * d).sum(axis=1))
    near = r < 2.0 * h
    if not np.any(near):
        return np.nan
    wv = wendland_w_array(r[near], h) * rows_vol[near]
    total = wv.sum()
    if total < PROBE_WET_MIN:
        return np.nan
    return float((wv * rows_p[near]).sum() / total)
