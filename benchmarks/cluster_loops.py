"""The cluster-pair kernels of loops A and B (see benchmarks/cluster_kernels.py for the layout).

``make_kernels(CJ, form)`` builds, for a j-cluster width CJ (4 or 8, a compile-time constant
of the inner loop), ``loop_a`` and ``loop_b`` (parallel over i-clusters, fastmath as the solver's
loops) and their serial twins ``loop_a_serial``, ``loop_b_serial`` (the same code on one thread).
Two forms of the sums over a j-cluster:

* ``ref`` (GROMACS's plain-C reference kernel): i's sums are scalars; the loop over the CJ slots
  adds each pair term to them, so a vectorised j-loop ends each j-cluster with a horizontal
  reduction of every sum;
* ``lanes`` (the structure of GROMACS's SIMD kernels): i's sums are CJ lanes each (a stack
  array, which LLVM keeps in vector registers if it can), slot jj of every j-cluster adds into
  lane jj, and the lanes are reduced once per i.

The pair terms (``a_pair``, ``b_pair``) are the arithmetic of solver/sph/rates.py
(``loop_a_row``, ``_loop_b_pairs``) term by term, with the cut-off (r < 2h) and the self pair
as a mask; the per-particle closing arithmetic is the tail of ``loop_a_row`` and of
``loop_b_row`` (copied: the solver is not changed by this experiment).  The outputs are written
at the particle's row index, so they compare one to one with the solver's.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from cluster_kernels import CI, near_box
from solver.sph.kernels import wendland_pair
from solver.sph.layout import J_GR, J_MT, J_ND, J_P, J_RHO, J_S, J_U, J_UV, J_VOL
from solver.sph.rates import invert3, normalised, symmetric_eigenvalues
from solver.sph.terms import K_VISC, LAMBDA_SPLASH, MIN_NEIGHBOURS, wall_damping


@nb.njit(inline="always")
def a_finish(i, acc, xi, yi, zi, kc, les_coef, delta_coef, delta_const, nu_delta_cap,
             shift_coef, lam, lmat, normal, shift_raw, grad_rho, norm_d, nu_delta, mu_t, n_neigh):
    """The tail of rates.loop_a_row (after its pair loop), the same arithmetic, on i's sums
    (acc: NA sums of one or more lanes each, in a_pair's order)."""
    zero = kc.zero
    m00, m01, m02 = acc[0].sum(), acc[1].sum(), acc[2].sum()
    m11, m12, m22 = acc[3].sum(), acc[4].sum(), acc[5].sum()
    u00, u01, u02 = acc[6].sum(), acc[7].sum(), acc[8].sum()
    u10, u11, u12 = acc[9].sum(), acc[10].sum(), acc[11].sum()
    u20, u21, u22 = acc[12].sum(), acc[13].sum(), acc[14].sum()
    g1x, g1y, g1z = acc[15].sum(), acc[16].sum(), acc[17].sum()
    gsx, gsy, gsz = acc[18].sum(), acc[19].sum(), acc[20].sum()
    grx, gry, grz = acc[21].sum(), acc[22].sum(), acc[23].sum()
    cnt = int(acc[24].sum())
    n_neigh[i] = cnt
    e0, e1, e2 = symmetric_eigenvalues(m00, m11, m22, m01, m02, m12)
    lam[i] = e0
    if e0 < 0.05 or e2 > 1e3 * e0:
        l00, l01, l02, l10, l11, l12, l20, l21, l22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    else:
        l00, l01, l02, l10, l11, l12, l20, l21, l22 = invert3(m00, m01, m02, m01, m11, m12,
                                                              m02, m12, m22)
    lmat[i, 0], lmat[i, 1], lmat[i, 2] = l00, l01, l02
    lmat[i, 3], lmat[i, 4], lmat[i, 5] = l10, l11, l12
    lmat[i, 6], lmat[i, 7], lmat[i, 8] = l20, l21, l22
    nx = -(l00 * g1x + l01 * g1y + l02 * g1z)
    ny = -(l10 * g1x + l11 * g1y + l12 * g1z)
    nz = -(l20 * g1x + l21 * g1y + l22 * g1z)
    nx, ny, nz, _ = normalised(nx, ny, nz)
    normal[i, 0] = nx
    normal[i, 1] = ny
    normal[i, 2] = nz
    grad_rho[i, 0] = l00 * grx + l01 * gry + l02 * grz
    grad_rho[i, 1] = l10 * grx + l11 * gry + l12 * grz
    grad_rho[i, 2] = l20 * grx + l21 * gry + l22 * grz
    shift_raw[i, 0] = -shift_coef * gsx
    shift_raw[i, 1] = -shift_coef * gsy
    shift_raw[i, 2] = -shift_coef * gsz
    g00 = u00 * l00 + u01 * l01 + u02 * l02
    g01 = u00 * l10 + u01 * l11 + u02 * l12
    g02 = u00 * l20 + u01 * l21 + u02 * l22
    g10 = u10 * l00 + u11 * l01 + u12 * l02
    g11 = u10 * l10 + u11 * l11 + u12 * l12
    g12 = u10 * l20 + u11 * l21 + u12 * l22
    g20 = u20 * l00 + u21 * l01 + u22 * l02
    g21 = u20 * l10 + u21 * l11 + u22 * l12
    g22 = u20 * l20 + u21 * l21 + u22 * l22
    d01 = 0.5 * (g01 + g10)
    d02 = 0.5 * (g02 + g20)
    d12 = 0.5 * (g12 + g21)
    dd = g00 * g00 + g11 * g11 + g22 * g22 + 2.0 * (d01 * d01 + d02 * d02 + d12 * d12)
    nd = math.sqrt(2.0 * dd)
    norm_d[i] = nd
    if e0 < LAMBDA_SPLASH or cnt < MIN_NEIGHBOURS:
        mu_t[i] = 0.0
        nu_delta[i] = 0.0
    else:
        mu_t[i] = les_coef * nd
        if kc.wall_l2 > zero:
            mu_t[i] *= wall_damping(kc, xi, yi, zi)
        nu_delta[i] = delta_const if delta_const > 0.0 else min(delta_coef * nd, nu_delta_cap)


@nb.njit(inline="always")
def b_finish(i, si, fl, gh, X, rho_off, mu, body, drho_dt, acc, wall_acc, pow_visc, pow_turb,
             pow_diff, pow_shift_c, pow_shift_m, pow_wall):
    """The tail of rates.loop_b_row (after its two pair loops), the same arithmetic."""
    rhoi_s, vi, pi_ = X[J_RHO, si], X[J_VOL, si], X[J_P, si]
    rhoi = rhoi_s + rho_off
    inv_rho = 1.0 / rhoi
    acc[i, 0] = (fl[4] + gh[4]) * inv_rho + body[0]
    acc[i, 1] = (fl[5] + gh[5]) * inv_rho + body[1]
    acc[i, 2] = (fl[6] + gh[6]) * inv_rho + body[2]
    wall_acc[i, 0] = gh[4] * inv_rho
    wall_acc[i, 1] = gh[5] * inv_rho
    wall_acc[i, 2] = gh[6] * inv_rho
    div_u, div_s = fl[0] + gh[0], fl[1] + gh[1]
    shift_c, diff = fl[2] + gh[2], fl[3] + gh[3]
    drho_dt[i] = -rhoi * (div_u + div_s) + shift_c + diff
    pow_visc[i] = vi * K_VISC * mu * (fl[7] + gh[7])
    pow_turb[i] = vi * K_VISC * (fl[8] + gh[8])
    pow_diff[i] = vi * pi_ * inv_rho * diff
    pow_shift_c[i] = vi * pi_ * inv_rho * (-rhoi * div_s + shift_c)
    pow_shift_m[i] = vi * (fl[9] + gh[9])
    pow_wall[i] = gh[10]


@intrinsic
def stack_f32(typingctx, n):
    """A pointer to n float32 on the stack of the compiled function (n a constant): a local
    array that does not escape, so LLVM may keep it in registers."""
    if not isinstance(n, types.IntegerLiteral):
        return None
    size = n.literal_value

    def codegen(context, builder, signature, args):
        ptr = cgutils.alloca_once(builder, ir.ArrayType(ir.FloatType(), size))
        return builder.bitcast(ptr, ir.PointerType(ir.FloatType()))

    return types.CPointer(types.float32)(n), codegen


NA = 25  # loop A's sums: M (6), grad u (9), sum grad W V (3), shifting (3), grad rho (3), count
NB = 11  # loop B's sums: div u, div du, shift C, diffusion, rho du/dt (3), powers (3), wall


@nb.njit(inline="always")
def a_pair(s, usi, ii, X, c):
    """Loop A's 25 terms of pair (i, s) (rates.loop_a_row's pair body; the M terms negated, the
    last one 1 inside the support, else 0); ii: i's position, velocity and density."""
    inv_h, aw, af, two_h, zero, half, one, two, shift_r, inv_wdx = c
    xi, yi, zi, uix, uiy, uiz, rhoi = ii
    rx = xi - X[0][s]
    ry = yi - X[1][s]
    rz = zi - X[2][s]
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    inside = (r < two_h) & (s != usi)  # the cut-off and the self pair as a mask
    w, f = wendland_pair(r, inv_h, aw, af, zero, half, one, two)
    fvj = f * X[J_VOL][s]  # loaded whatever the mask: a select, not a branch around a load
    fv = fvj if inside else zero
    gx, gy, gz = fv * rx, fv * ry, fv * rz
    wr = w * inv_wdx
    wr2 = wr * wr
    anti = one + shift_r * wr2 * wr2
    drho = X[J_RHO][s] - rhoi
    d0 = X[J_U][s] - uix
    d1 = X[J_U + 1][s] - uiy
    d2 = X[J_U + 2][s] - uiz
    return (-(gx * rx), -(gx * ry), -(gx * rz), -(gy * ry), -(gy * rz), -(gz * rz),
            d0 * gx, d0 * gy, d0 * gz, d1 * gx, d1 * gy, d1 * gz, d2 * gx, d2 * gy, d2 * gz,
            gx, gy, gz, anti * gx, anti * gy, anti * gz, drho * gx, drho * gy, drho * gz,
            one if inside else zero)


@nb.njit(inline="always")
def b_pair(s, usi, ii, X, c, ghost):
    """Loop B's 11 terms of pair (i, s) (rates._loop_b_pairs's pair body; the wall term
    negated); ii: i's columns, c: the constants."""
    inv_h, aw, af, eps2, zero, half, one, two, tiny, k_visc, two_h, mu, rho_off = c
    (xi, yi, zi, uix, uiy, uiz, rhoi_s, vi, pi_, six, siy, siz, gix, giy, giz, ndi, mti) = ii
    rhoi = rhoi_s + rho_off
    rx = xi - X[0][s]
    ry = yi - X[1][s]
    rz = zi - X[2][s]
    r2 = rx * rx + ry * ry + rz * rz
    inv_r2 = one / max(r2, eps2)
    r = math.sqrt(r2)
    inside = (r < two_h) & (s != usi)  # the cut-off and the self pair as a mask
    _, f = wendland_pair(r, inv_h, aw, af, zero, half, one, two)
    fvj = f * X[J_VOL][s]  # loaded whatever the mask: a select, not a branch around a load
    fv = fvj if inside else zero
    gx, gy, gz = fv * rx, fv * ry, fv * rz
    ujx, ujy, ujz = X[J_U][s], X[J_U + 1][s], X[J_U + 2][s]
    rhoj_s, pj = X[J_RHO][s], X[J_P][s]
    sjx, sjy, sjz = X[J_S][s], X[J_S + 1][s], X[J_S + 2][s]
    rhoj = rhoj_s + rho_off
    si_g = six * gx + siy * gy + siz * gz
    sj_g = sjx * gx + sjy * gy + sjz * gz
    t_div_u = (ujx - uix) * gx + (ujy - uiy) * gy + (ujz - uiz) * gz
    t_div_s = sj_g - si_g
    t_shift_c = rhoi * si_g + rhoj * sj_g
    ndj = X[J_ND][s]
    nuij = two * ndi * ndj / (ndi + ndj + tiny)
    cc = -two * (rhoj_s - rhoi_s) * inv_r2
    psx = cc * rx - (gix + X[J_GR][s])
    psy = cc * ry - (giy + X[J_GR + 1][s])
    psz = cc * rz - (giz + X[J_GR + 2][s])
    t_diff = nuij * (psx * gx + psy * gy + psz * gz)
    a_i = rhoi * si_g
    a_j = rhoj * sj_g
    smx = a_i * uix + a_j * ujx
    smy = a_i * uiy + a_j * ujy
    smz = a_i * uiz + a_j * ujz
    if ghost:
        vx, vy, vz = X[J_UV][s], X[J_UV + 1][s], X[J_UV + 2][s]
    else:
        vx, vy, vz = ujx, ujy, ujz
    pij = ((uix - vx) * rx + (uiy - vy) * ry + (uiz - vz) * rz) * inv_r2
    mtj = X[J_MT][s]
    mtij = two * mti * mtj / (mti + mtj + tiny)
    cg = k_visc * pij * (mu + mtij) - (pi_ + pj)
    uig = uix * gx + uiy * gy + uiz * gz
    t_pw = zero
    if ghost:
        t_pw = -(vi * ((pj * uix + pi_ * ujx) * gx + (pj * uiy + pi_ * ujy) * gy
                       + (pj * uiz + pi_ * ujz) * gz))
    return (t_div_u, t_div_s, t_shift_c, t_diff, cg * gx + smx, cg * gy + smy, cg * gz + smz,
            pij * uig, mtij * pij * uig, uix * smx + uiy * smy + uiz * smz, t_pw)


@nb.njit(inline="always")
def a_add(acc, lane, t):
    """acc[k, lane] += t[k] for loop A's 25 terms (written out: a loop over a tuple's items
    indexes it at run time, which numba compiles to a jump table that stops the vectoriser)."""
    acc[0, lane] += t[0]
    acc[1, lane] += t[1]
    acc[2, lane] += t[2]
    acc[3, lane] += t[3]
    acc[4, lane] += t[4]
    acc[5, lane] += t[5]
    acc[6, lane] += t[6]
    acc[7, lane] += t[7]
    acc[8, lane] += t[8]
    acc[9, lane] += t[9]
    acc[10, lane] += t[10]
    acc[11, lane] += t[11]
    acc[12, lane] += t[12]
    acc[13, lane] += t[13]
    acc[14, lane] += t[14]
    acc[15, lane] += t[15]
    acc[16, lane] += t[16]
    acc[17, lane] += t[17]
    acc[18, lane] += t[18]
    acc[19, lane] += t[19]
    acc[20, lane] += t[20]
    acc[21, lane] += t[21]
    acc[22, lane] += t[22]
    acc[23, lane] += t[23]
    acc[24, lane] += t[24]


@nb.njit(inline="always")
def b_add(acc, lane, t):
    """acc[k, lane] += t[k] for loop B's 11 terms (written out, as a_add)."""
    acc[0, lane] += t[0]
    acc[1, lane] += t[1]
    acc[2, lane] += t[2]
    acc[3, lane] += t[3]
    acc[4, lane] += t[4]
    acc[5, lane] += t[5]
    acc[6, lane] += t[6]
    acc[7, lane] += t[7]
    acc[8, lane] += t[8]
    acc[9, lane] += t[9]
    acc[10, lane] += t[10]


def make_kernels(cj, form="ref", prune=False):
    """The kernels for j-clusters of ``cj`` slots and the sums of ``form`` (module docstring);
    ``prune``: each i skips the j-clusters of its i-cluster's list whose bounding box (at the list
    build) lies beyond rlist from i itself (a scalar test per j-cluster, outside the j-loop)."""
    UCJ = np.uint64(cj)
    PRUNE = bool(prune)
    LANES = form == "lanes"
    W = cj if LANES else 1  # lanes per sum
    SA, SB = NA * W, NB * W
    if form not in ("ref", "lanes"):
        raise ValueError(f"form: {form!r}; allowed: ref, lanes")

    @nb.njit(inline="always")
    def a_sums(si, ci, cps, cpe, cjl, bbj, r2, X, kc, w_dx):
        """i's 25 sums over the j-clusters of its i-cluster's list."""
        one = kc.one
        c = (kc.inv_h, kc.aw, kc.af, kc.two_h, kc.zero, kc.half, one,
             kc.two, kc.shift_r, one / w_dx)
        usi = nb.uint64(si)
        ii = (X[0][usi], X[1][usi], X[2][usi], X[J_U][usi], X[J_U + 1][usi], X[J_U + 2][usi],
              X[J_RHO][usi])
        acc = nb.carray(stack_f32(SA), (NA, W))
        for k in range(NA):
            for lane in range(W):
                acc[k, lane] = kc.zero
        for p in range(nb.uint64(cps[ci]), nb.uint64(cpe[ci])):
            if PRUNE and not near_box(ii[0], ii[1], ii[2], bbj, cjl[p], r2):
                continue
            base = nb.uint64(cjl[p]) * UCJ
            for jj in range(UCJ):  # the j-cluster: CJ contiguous slots
                a_add(acc, jj if LANES else 0, a_pair(base + jj, usi, ii, X, c))
        return acc

    @nb.njit(inline="always")
    def a_row(si, ci, i, cps, cpe, cjl, bbj, r2, X, kc, w_dx, les_coef, delta_coef, delta_const,
              nu_delta_cap, shift_coef, lam, lmat, normal, shift_raw, grad_rho, norm_d, nu_delta,
              mu_t, n_neigh):
        acc = a_sums(si, ci, cps, cpe, cjl, bbj, r2, X, kc, w_dx)
        a_finish(i, acc, X[0][si], X[1][si], X[2][si], kc, les_coef, delta_coef, delta_const,
                 nu_delta_cap, shift_coef, lam, lmat, normal, shift_raw, grad_rho, norm_d,
                 nu_delta, mu_t, n_neigh)

    def b_sums_for(ghost):
        """Loop B's sums over fluid or ghost j-clusters (``ghost``: a constant of the compiled
        loop, as in rates._loop_b_pairs after inlining)."""

        def b_sums(si, p0, p1, cjl, bbj, r2, X, kc, mu, rho_off):
            c = (kc.inv_h, kc.aw, kc.af, kc.eps2, kc.zero, kc.half,
                 kc.one, kc.two, kc.tiny, kc.k_visc, kc.two_h, mu, rho_off)
            usi = nb.uint64(si)
            ii = (X[0][usi], X[1][usi], X[2][usi], X[J_U][usi], X[J_U + 1][usi],
                  X[J_U + 2][usi], X[J_RHO][usi], X[J_VOL][usi], X[J_P][usi], X[J_S][usi],
                  X[J_S + 1][usi], X[J_S + 2][usi], X[J_GR][usi], X[J_GR + 1][usi],
                  X[J_GR + 2][usi], X[J_ND][usi], X[J_MT][usi])
            acc = nb.carray(stack_f32(SB), (NB, W))
            for k in range(NB):
                for lane in range(W):
                    acc[k, lane] = kc.zero
            for p in range(nb.uint64(p0), nb.uint64(p1)):
                if PRUNE and not near_box(ii[0], ii[1], ii[2], bbj, cjl[p], r2):
                    continue
                base = nb.uint64(cjl[p]) * UCJ
                for jj in range(UCJ):  # the j-cluster: CJ contiguous slots
                    b_add(acc, jj if LANES else 0, b_pair(base + jj, usi, ii, X, c, ghost))
            return (acc[0].sum(), acc[1].sum(), acc[2].sum(), acc[3].sum(), acc[4].sum(),
                    acc[5].sum(), acc[6].sum(), acc[7].sum(), acc[8].sum(), acc[9].sum(),
                    acc[10].sum())

        return nb.njit(inline="always")(b_sums)

    b_sums_fluid, b_sums_ghost = b_sums_for(False), b_sums_for(True)

    @nb.njit(inline="always")
    def b_row(si, ci, i, cps, cpg, cpe, cjl, bbj, r2, X, kc, mu, rho_off, body, drho_dt, acc,
              wall_acc,
              pow_visc, pow_turb, pow_diff, pow_shift_c, pow_shift_m, pow_wall):
        fl = b_sums_fluid(si, cps[ci], cpg[ci], cjl, bbj, r2, X, kc, mu, rho_off)
        gh = b_sums_ghost(si, cpg[ci], cpe[ci], cjl, bbj, r2, X, kc, mu, rho_off)
        b_finish(i, si, fl, gh, X, rho_off, mu, body, drho_dt, acc, wall_acc, pow_visc,
                 pow_turb, pow_diff, pow_shift_c, pow_shift_m, pow_wall)

    def loop_a_py(nci, perm, cps, cpe, cjl, bbj, r2, X, kc, w_dx, les_coef, delta_coef, delta_const,
                  nu_delta_cap, shift_coef, lam, lmat, normal, shift_raw, grad_rho, norm_d,
                  nu_delta, mu_t, n_neigh):
        for ci in nb.prange(nci):
            for ii in range(CI):
                si = ci * CI + ii
                i = perm[si]
                if i >= 0:  # a dummy i-slot: nothing to compute
                    a_row(si, ci, i, cps, cpe, cjl, bbj, r2, X, kc, w_dx, les_coef, delta_coef,
                          delta_const, nu_delta_cap, shift_coef, lam, lmat, normal, shift_raw,
                          grad_rho, norm_d, nu_delta, mu_t, n_neigh)

    def loop_b_py(nci, perm, cps, cpg, cpe, cjl, bbj, r2, X, kc, mu, rho_off, body, drho_dt, acc,
                  wall_acc, pow_visc, pow_turb, pow_diff, pow_shift_c, pow_shift_m, pow_wall):
        for ci in nb.prange(nci):
            for ii in range(CI):
                si = ci * CI + ii
                i = perm[si]
                if i >= 0:
                    b_row(si, ci, i, cps, cpg, cpe, cjl, bbj, r2, X, kc, mu, rho_off, body,
                          drho_dt, acc, wall_acc, pow_visc, pow_turb, pow_diff, pow_shift_c, pow_shift_m,
                          pow_wall)

    par = nb.njit(parallel=True, fastmath=True)
    ser = nb.njit(fastmath=True)  # prange runs as range without parallel=True
    return SimpleNamespace(cj=cj, form=form, prune=PRUNE, loop_a=par(loop_a_py),
                           loop_b=par(loop_b_py),
                           loop_a_serial=ser(loop_a_py), loop_b_serial=ser(loop_b_py))
