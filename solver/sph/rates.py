"""delta-LES-SPH right-hand side: the equations of docs/model.md §0.4 as three pair loops.

One RK stage (docs/model.md §6.1 and §3.2):

1. ``loop_a_gradients`` over j in N(i): renormalisation matrix M_i, lambda_i, normal n_i,
   renormalised density gradient <grad rho>^L_i, velocity gradient and ||D_i||, the eddy viscosity
   mu^T_i (4.3), the diffusion coefficient nu^delta_i (2.3) and the raw shifting velocity (3.1).
2. ``loop_a2_shifting`` applies the free-surface rule (band and vicinity, 3.2), then the cap.
3. ``loop_b_rates``: continuity (C) with density diffusion, momentum (M) with the pressure
   gradient, the shifting-momentum term and the viscous term, plus the ghost-pair (wall) force and
   the per-particle powers of docs/model.md §7.2.

Each loop takes records (records.py): the inner neighbour list (PairList: the neighbours of i are
idx[start[i]:end[i]], fluid ones first, ghosts from gstart[i] on; neighbors.compact_neighbour_slots
or compact_neighbour_list), the flat particle rows (layout.py), the constants (LoopConstants) and
what the loop writes (Geometry, Rates); each pair term is a function of terms.py.
Arrays hold fluid particles in [0, nf) and ghosts after them; every loop is parallel over fluid i
in gather form (i writes only its own slots), so results do not depend on the thread schedule or
the thread count.  (Evaluating each fluid pair once, with per-thread buffers for the j side, was
tried and was slower: the scatter to j stops LLVM from vectorising the pair loop.)
"""
import math

import numba as nb

from solver.sph.fromcache import run_from_cache
from solver.sph.kernels import wendland_pair
from solver.sph import records  # noqa: F401  (its import fixes numba's alias analysis: records.py)
from solver.sph.layout import (E_GG, E_GN, E_MV, E_PS, E_RV, E_SS, E_UU, E_VV, E_XY, E_ZU,
                               W_ROW)
from solver.sph.rowread import pair_at
from solver.sph.terms import (K_VISC, LAMBDA_SPLASH, LAMBDA_SURFACE, MIN_NEIGHBOURS,
                              anticlumping_weight, continuity_divergence, density_diffusion, dot,
                              harmonic_mean, kernel_gradient, pair_force, shifting_continuity,
                              shifting_momentum, strain_norm, viscous_pi, wall_damping,
                              wall_power)


@nb.njit(cache=True, inline="always")
def normalised(x, y, z):
    """(x, y, z) / |(x, y, z)| and True, or the vector unchanged and False when it is zero."""
    n = math.sqrt(x * x + y * y + z * z)
    if n > 0.0:
        return x / n, y / n, z / n, True
    return x, y, z, False


@nb.njit(cache=True, inline="always")
def symmetric_eigenvalues(a00, a11, a22, a01, a02, a12):
    """Eigenvalues (ascending) of a symmetric 3x3 matrix, closed form (trigonometric method)."""
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    if p1 < 1e-30 * (q * q + 1e-300):
        lo, mid, hi = a00, a11, a22
        if lo > mid:
            lo, mid = mid, lo
        if mid > hi:
            mid, hi = hi, mid
        if lo > mid:
            lo, mid = mid, lo
        return lo, mid, hi
    p2 = (a00 - q) ** 2 + (a11 - q) ** 2 + (a22 - q) ** 2 + 2.0 * p1
    p = math.sqrt(p2 / 6.0)
    b00, b11, b22 = (a00 - q) / p, (a11 - q) / p, (a22 - q) / p
    b01, b02, b12 = a01 / p, a02 / p, a12 / p
    detb = (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
            + b02 * (b01 * b12 - b11 * b02))
    r = 0.5 * detb
    if r <= -1.0:
        phi = math.pi / 3.0
    elif r >= 1.0:
        phi = 0.0
    else:
        phi = math.acos(r) / 3.0
    e_max = q + 2.0 * p * math.cos(phi)
    e_min = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    e_mid = 3.0 * q - e_max - e_min
    return e_min, e_mid, e_max


@nb.njit(cache=True, inline="always")
def invert3(m00, m01, m02, m10, m11, m12, m20, m21, m22):
    """Inverse of a 3x3 matrix as 9 scalars (row-major); the identity if it is singular."""
    c00 = m11 * m22 - m12 * m21
    c01 = m12 * m20 - m10 * m22
    c02 = m10 * m21 - m11 * m20
    det = m00 * c00 + m01 * c01 + m02 * c02
    if abs(det) < 1e-300:
        return 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    inv = 1.0 / det
    return (c00 * inv, (m02 * m21 - m01 * m22) * inv, (m01 * m12 - m02 * m11) * inv,
            c01 * inv, (m00 * m22 - m02 * m20) * inv, (m02 * m10 - m00 * m12) * inv,
            c02 * inv, (m01 * m20 - m00 * m21) * inv, (m00 * m11 - m01 * m10) * inv)


@nb.njit(cache=True, inline="always")
def loop_a_row(i, pairs, jd, kc, co, geo):
    """Loop A for fluid particle i (loop_a_gradients' body; a GPU thread runs it for one i):
    pairs a records.PairList, kc records.LoopConstants, co records.Closures, geo the
    records.Geometry it writes row i of."""
    zero, one = kc.zero, kc.one
    inv_wdx = one / co.w_dx
    # M_ab = sum V_j (grad W)_a (r_j - r_i)_b ; Gu_ab = sum (u_j - u_i)_a (grad W)_b V_j
    m00 = m01 = m02 = m11 = m12 = m22 = zero
    u00 = u01 = u02 = u10 = u11 = u12 = u20 = u21 = u22 = zero
    g1x = g1y = g1z = zero
    gsx = gsy = gsz = zero
    grx = gry = grz = zero
    bi = nb.uint64(i) * W_ROW
    xi, yi = pair_at(jd, bi + E_XY)
    zi, uix = pair_at(jd, bi + E_ZU)
    uiy, uiz = pair_at(jd, bi + E_UU)
    rhoi, _ = pair_at(jd, bi + E_RV)
    two_h = kc.two_h
    cnt = 0
    for k in range(nb.uint64(pairs.start[i]), nb.uint64(pairs.end[i])):
        b = nb.uint64(pairs.idx[k]) * W_ROW
        xj, yj = pair_at(jd, b + E_XY)
        zj, ujx = pair_at(jd, b + E_ZU)
        ujy, ujz = pair_at(jd, b + E_UU)
        rhoj, vj = pair_at(jd, b + E_RV)
        rx = xi - xj
        ry = yi - yj
        rz = zi - zj
        r = math.sqrt(rx * rx + ry * ry + rz * rz)
        # no "r < 2h" branch: W = F = 0 beyond the support (see kernels.wendland_pair)
        cnt += 1 if r < two_h else 0
        w, gx, gy, gz = kernel_gradient(r, rx, ry, rz, vj, kc)  # grad_i W_ij V_j
        m00 -= gx * rx
        m01 -= gx * ry
        m02 -= gx * rz
        m11 -= gy * ry
        m12 -= gy * rz
        m22 -= gz * rz
        g1x += gx
        g1y += gy
        g1z += gz
        anti = anticlumping_weight(w, inv_wdx, kc)
        gsx += anti * gx
        gsy += anti * gy
        gsz += anti * gz
        drho = rhoj - rhoi
        grx += drho * gx
        gry += drho * gy
        grz += drho * gz
        d0 = ujx - uix
        d1 = ujy - uiy
        d2 = ujz - uiz
        u00 += d0 * gx
        u01 += d0 * gy
        u02 += d0 * gz
        u10 += d1 * gx
        u11 += d1 * gy
        u12 += d1 * gz
        u20 += d2 * gx
        u21 += d2 * gy
        u22 += d2 * gz
    geo.n_neigh[i] = cnt
    e0, e1, e2 = symmetric_eigenvalues(m00, m11, m22, m01, m02, m12)
    geo.lam[i] = e0
    # Renormalisation L = M^-1, or I where M is ill-conditioned (docs/model.md §2.1).
    if e0 < 0.05 or e2 > 1e3 * e0:
        l00, l01, l02, l10, l11, l12, l20, l21, l22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    else:
        l00, l01, l02, l10, l11, l12, l20, l21, l22 = invert3(m00, m01, m02, m01, m11, m12,
                                                              m02, m12, m22)
    lmat = geo.lmat
    lmat[i, 0], lmat[i, 1], lmat[i, 2] = l00, l01, l02
    lmat[i, 3], lmat[i, 4], lmat[i, 5] = l10, l11, l12
    lmat[i, 6], lmat[i, 7], lmat[i, 8] = l20, l21, l22
    # outward normal n = -L sum grad W V (docs/model.md §3.2)
    nx = -(l00 * g1x + l01 * g1y + l02 * g1z)
    ny = -(l10 * g1x + l11 * g1y + l12 * g1z)
    nz = -(l20 * g1x + l21 * g1y + l22 * g1z)
    nx, ny, nz, _ = normalised(nx, ny, nz)
    normal = geo.normal
    normal[i, 0] = nx
    normal[i, 1] = ny
    normal[i, 2] = nz
    grad_rho = geo.grad_rho  # <grad rho>^L (docs/model.md §2.1)
    grad_rho[i, 0] = l00 * grx + l01 * gry + l02 * grz
    grad_rho[i, 1] = l10 * grx + l11 * gry + l12 * grz
    grad_rho[i, 2] = l20 * grx + l21 * gry + l22 * grz
    shift_raw = geo.shift_raw  # delta u* of the shifting law (docs/model.md §3.1)
    shift_raw[i, 0] = -co.shift_coef * gsx
    shift_raw[i, 1] = -co.shift_coef * gsy
    shift_raw[i, 2] = -co.shift_coef * gsz
    # velocity gradient (grad u)_ab = sum_c Gu_ac L_bc (docs/model.md §4.1)
    nd = strain_norm(u00 * l00 + u01 * l01 + u02 * l02, u00 * l10 + u01 * l11 + u02 * l12,
                     u00 * l20 + u01 * l21 + u02 * l22, u10 * l00 + u11 * l01 + u12 * l02,
                     u10 * l10 + u11 * l11 + u12 * l12, u10 * l20 + u11 * l21 + u12 * l22,
                     u20 * l00 + u21 * l01 + u22 * l02, u20 * l10 + u21 * l11 + u22 * l12,
                     u20 * l20 + u21 * l21 + u22 * l22)
    geo.norm_d[i] = nd
    if e0 < LAMBDA_SPLASH or cnt < MIN_NEIGHBOURS:
        geo.mu_t[i] = 0.0
        geo.nu_delta[i] = 0.0
    else:
        # mu^T = rho0 (C_s 2h)^2 ||D|| (docs/model.md §4.3; Di Mascio et al. 2017)
        mt = co.les_coef * nd
        if kc.wall_l2 > zero:  # model.les_wall_damping: mixing-length
            mt *= wall_damping(kc, xi, yi, zi)
        geo.mu_t[i] = mt
        # nu^delta: constant delta h c0 (§2.2) or (C_delta l)^2 ||D|| capped (§2.3)
        geo.nu_delta[i] = (co.delta_const if co.delta_const > 0.0
                           else min(co.delta_coef * nd, co.nu_delta_cap))


@run_from_cache  # fast-math: run as cached, never as compiled here (fromcache.py)
@nb.njit(cache=True, parallel=True, fastmath=True)
def loop_a_gradients(nf, pairs, jd, kc, co, geo):
    """Loop A (docs/model.md §6.1): geometry, gradients, closures and the raw shifting velocity
    of every fluid particle, into the records.Geometry ``geo``.

    pairs: records.PairList (the inner list); jd: the flat particle rows (layout.py, read in
    pairs: rowread.pair_at); kc: records.LoopConstants and co: records.Closures, in the rows'
    precision where they enter the pair sums.  M is symmetric, so 6 of its 9 sums are accumulated.
    """
    for i in nb.prange(nf):
        loop_a_row(i, pairs, jd, kc, co, geo)


@nb.njit(cache=True, inline="always")
def vicinity_row(p, nf, pairs, jd, kc, lam, parent, near):
    """The marks of fluid particle p (mark_surface_vicinity's body; ``near`` cleared before)."""
    two_h = kc.two_h
    two_h2 = two_h * two_h
    if lam[p] <= LAMBDA_SURFACE:
        near[p] = True
        bp = nb.uint64(p) * W_ROW
        xp, yp = pair_at(jd, bp + E_XY)
        zp, _ = pair_at(jd, bp + E_ZU)
        for k in range(nb.uint64(pairs.start[p]), nb.uint64(pairs.end[p])):
            j = pairs.idx[k]
            b = nb.uint64(j) * W_ROW
            xj, yj = pair_at(jd, b + E_XY)
            zj, _ = pair_at(jd, b + E_ZU)
            dx = xp - xj
            dy = yp - yj
            dz = zp - zj
            if dx * dx + dy * dy + dz * dz < two_h2:
                near[j if j < nf else parent[j - nf]] = True


@run_from_cache  # fast-math: run as cached, never as compiled here (fromcache.py)
@nb.njit(cache=True, parallel=True, fastmath=True)
def mark_surface_vicinity(nf, pairs, jd, kc, lam, parent, near):
    """near[i] = True for every fluid i within 2h of a particle with lambda <= 0.75 (the
    vicinity rule of docs/model.md §3.2), marked from the surface particles' side.

    The rule is symmetric in the pair, so each fluid p with lambda_p <= 0.75 marks its fluid
    neighbours within 2h, and for a ghost neighbour (an image of fluid i) marks i: i is within 2h
    of p's image exactly when p is within 2h of i's (same mirror), and i's image is in p's list.
    Marking from the ~10 % surface particles replaces a scan of every particle's neighbours.
    Concurrent stores write the same value (True).
    """
    near[:] = False
    for p in nb.prange(nf):
        vicinity_row(p, nf, pairs, jd, kc, lam, parent, near)


@nb.njit(cache=True, inline="always")
def shifting_row(i, pairs, jd, kc, geo, rule, near_surface, shift):
    """The final shifting velocity of fluid particle i (loop_a2_shifting's body); with the lambda
    normal it replaces geo.normal[i] by that normal."""
    lam = geo.lam
    lmat = geo.lmat
    normal = geo.normal  # written: the lambda normal
    shift_raw = geo.shift_raw
    sx, sy, sz = shift_raw[i, 0], shift_raw[i, 1], shift_raw[i, 2]
    li = lam[i]
    if (not rule.enabled) or li < LAMBDA_SPLASH or geo.n_neigh[i] < MIN_NEIGHBOURS:
        sx = sy = sz = 0.0
    else:
        band = li <= LAMBDA_SURFACE
        near = band or (rule.vicinity and near_surface[i])
        bi = nb.uint64(i) * W_ROW
        xi, yi = pair_at(jd, bi + E_XY)
        zi, _ = pair_at(jd, bi + E_ZU)
        lambda_normal = rule.lambda_normal
        if near and lambda_normal:
            glx = gly = glz = 0.0
            for k in range(nb.uint64(pairs.start[i]), nb.uint64(pairs.end[i])):
                j = nb.uint64(pairs.idx[k])
                b = j * W_ROW
                xj, yj = pair_at(jd, b + E_XY)
                zj, _ = pair_at(jd, b + E_ZU)
                _, vj = pair_at(jd, b + E_RV)
                rx = xi - xj
                ry = yi - yj
                rz = zi - zj
                # no "r < 2h" branch: F = 0 beyond the support (the loop vectorises)
                _, f = wendland_pair(math.sqrt(rx * rx + ry * ry + rz * rz), kc.inv_h, kc.aw,
                                     kc.af, kc.zero, kc.half, kc.one, kc.two)
                c = (lam[j] - li) * f * vj  # (lambda_j - lambda_i) grad_i W_ij V_j / r_ij
                glx += c * rx
                gly += c * ry
                glz += c * rz
        if near:
            nx, ny, nz = normal[i, 0], normal[i, 1], normal[i, 2]
            if lambda_normal:
                nx = -(lmat[i, 0] * glx + lmat[i, 1] * gly + lmat[i, 2] * glz)
                ny = -(lmat[i, 3] * glx + lmat[i, 4] * gly + lmat[i, 5] * glz)
                nz = -(lmat[i, 6] * glx + lmat[i, 7] * gly + lmat[i, 8] * glz)
                nx, ny, nz, unit = normalised(nx, ny, nz)
                if unit:
                    normal[i, 0] = nx
                    normal[i, 1] = ny
                    normal[i, 2] = nz
            sn = sx * nx + sy * ny + sz * nz
            if band or sn >= 0.0:
                sx -= sn * nx
                sy -= sn * ny
                sz -= sn * nz
        s = math.sqrt(sx * sx + sy * sy + sz * sz)
        u_cap = rule.u_cap
        if s > u_cap:
            f = u_cap / s
            sx *= f
            sy *= f
            sz *= f
    shift[i, 0] = sx
    shift[i, 1] = sy
    shift[i, 2] = sz


@run_from_cache  # fast-math: run as cached, never as compiled here (fromcache.py)
@nb.njit(cache=True, parallel=True, fastmath=True)
def loop_a2_shifting(nf, pairs, jd, kc, geo, rule, near_surface, shift):
    """Final shifting velocity: free-surface rule first, then the cap |du| <= U_max/2 (3.1-3.2).

    Band rule: 0.4 <= lambda_i <= 0.75 keeps only the tangential part; lambda_i < 0.4 or fewer than
    10 neighbours gives du = 0.  Vicinity rule (default, docs/model.md §3.2): a particle with a neighbour
    of lambda_j <= 0.75 (near_surface[i], from mark_surface_vicinity) also loses its outward normal
    component (kept when it points inwards).

    With ``rule.lambda_normal`` the normal of a particle to be projected is
    n = -<grad lambda>^L / |.| (lambda falls towards the surface; PySPH delta+ practice) instead
    of the kernel-sum normal of loop A: below the top layer the kernel-sum normal is noise, and
    projecting on it lets the outward push leak through (energy injection P_shift_g > 0 measured
    at rest).

    geo: loop A's records.Geometry; rule: records.ShiftRule; shift: the (nf, 3) output.
    """
    for i in nb.prange(nf):
        shifting_row(i, pairs, jd, kc, geo, rule, near_surface, shift)


@nb.njit(cache=True, inline="always")
def _loop_b_pairs(i, ka, kb, idx, jd, ghost, kc, mu, rho_off):
    """Pair sums of loop B for i over idx[ka:kb] (all fluid, or all ghosts when ``ghost``: a
    constant of each call, so each loop is compiled without the other's terms).

    jd's density column holds rho - rho_off (rho_off = 0 in float64; rho0 in float32, so that the
    differences rho_j - rho_i keep their digits); rho_i, rho_j below are the densities."""
    zero = kc.zero
    bi = nb.uint64(i) * W_ROW
    xi, yi = pair_at(jd, bi + E_XY)
    zi, uix = pair_at(jd, bi + E_ZU)
    uiy, uiz = pair_at(jd, bi + E_UU)
    rhoi_s, vi = pair_at(jd, bi + E_RV)
    pi_, six = pair_at(jd, bi + E_PS)
    siy, siz = pair_at(jd, bi + E_SS)
    gix, giy = pair_at(jd, bi + E_GG)
    giz, ndi = pair_at(jd, bi + E_GN)
    mti, _ = pair_at(jd, bi + E_MV)
    rhoi = rhoi_s + rho_off
    ui = (uix, uiy, uiz)
    si = (six, siy, siz)
    gr_i = (gix, giy, giz)
    div_u = div_s = shift_c = diff = zero  # continuity (C)
    ax = ay = az = zero  # rho_i du_i/dt without the body force
    s_visc = s_turb = s_shift = zero  # u_i . (viscous, turbulent, shifting-momentum) sums
    pw = zero  # wall power (ghost pairs)
    for k in range(nb.uint64(ka), nb.uint64(kb)):
        b = nb.uint64(idx[k]) * W_ROW
        xj, yj = pair_at(jd, b + E_XY)
        zj, ujx = pair_at(jd, b + E_ZU)
        ujy, ujz = pair_at(jd, b + E_UU)
        rhoj_s, vj = pair_at(jd, b + E_RV)
        pj, sjx = pair_at(jd, b + E_PS)
        sjy, sjz = pair_at(jd, b + E_SS)
        gjx, gjy = pair_at(jd, b + E_GG)
        gjz, ndj = pair_at(jd, b + E_GN)
        mtj, vx = pair_at(jd, b + E_MV)
        rij = (xi - xj, yi - yj, zi - zj)
        r2 = dot(rij, rij)
        inv_r2 = kc.one / max(r2, kc.eps2)
        _, gx, gy, gz = kernel_gradient(math.sqrt(r2), rij[0], rij[1], rij[2], vj, kc)
        g = (gx, gy, gz)  # grad_i W_ij V_j (0 beyond 2h)
        uj = (ujx, ujy, ujz)
        rhoj = rhoj_s + rho_off
        si_g = dot(si, g)
        sj_g = (sjx * g[0] + sjy * g[1] + sjz * g[2])
        # continuity (C): -rho_i div(u + du) + div(rho du) + D_i
        div_u += continuity_divergence(ui, uj, g)
        div_s += sj_g - si_g
        shift_c += shifting_continuity(rhoi, rhoj, si_g, sj_g)
        diff += density_diffusion(harmonic_mean(ndi, ndj, kc), rhoj_s - rhoi_s, inv_r2, rij,
                                  gr_i, (gjx, gjy, gjz), g, kc)
        # momentum (M)
        sm = shifting_momentum(rhoi, rhoj, si_g, sj_g, ui, uj)
        if ghost:  # the viscous ghost velocity (docs/model.md §5.3)
            vy, vz = pair_at(jd, b + E_VV)
            pij = viscous_pi(ui, (vx, vy, vz), rij, inv_r2)
        else:
            pij = viscous_pi(ui, uj, rij, inv_r2)
        mtij = harmonic_mean(mti, mtj, kc)
        cg = pair_force(pij, mu, mtij, pi_, pj, kc)  # pressure + viscous + turbulent, along g
        ax += cg * g[0] + sm[0]
        ay += cg * g[1] + sm[1]
        az += cg * g[2] + sm[2]
        uig = dot(ui, g)
        s_visc += pij * uig
        s_turb += mtij * pij * uig
        s_shift += dot(ui, sm)
        if ghost:
            pw -= wall_power(vi, pi_, pj, ui, uj, g)
    return div_u, div_s, shift_c, diff, ax, ay, az, s_visc, s_turb, s_shift, pw


@nb.njit(cache=True, inline="always")
def loop_b_row(i, pairs, jd, kc, mu, rho_off, body, out):
    """Loop B for fluid particle i (loop_b_rates' body): row i of the records.Rates ``out``."""
    fl = _loop_b_pairs(i, pairs.start[i], pairs.gstart[i], pairs.idx, jd, False, kc, mu, rho_off)
    gh = _loop_b_pairs(i, pairs.gstart[i], pairs.end[i], pairs.idx, jd, True, kc, mu, rho_off)
    bi = nb.uint64(i) * W_ROW
    rhoi_s, vi = pair_at(jd, bi + E_RV)
    pi_, _ = pair_at(jd, bi + E_PS)
    rhoi = rhoi_s + rho_off
    inv_rho = 1.0 / rhoi
    acc, wall_acc = out.acc, out.wall_acc
    acc[i, 0] = (fl[4] + gh[4]) * inv_rho + body[0]
    acc[i, 1] = (fl[5] + gh[5]) * inv_rho + body[1]
    acc[i, 2] = (fl[6] + gh[6]) * inv_rho + body[2]
    # the ghost-pair part alone: F_tank = -sum m_i wall_acc_i (docs/model.md §8)
    wall_acc[i, 0] = gh[4] * inv_rho
    wall_acc[i, 1] = gh[5] * inv_rho
    wall_acc[i, 2] = gh[6] * inv_rho
    div_u, div_s = fl[0] + gh[0], fl[1] + gh[1]
    shift_c, diff = fl[2] + gh[2], fl[3] + gh[3]
    out.drho_dt[i] = -rhoi * (div_u + div_s) + shift_c + diff
    # m_i / rho_i = V_i
    out.pow_visc[i] = vi * K_VISC * mu * (fl[7] + gh[7])
    out.pow_turb[i] = vi * K_VISC * (fl[8] + gh[8])
    out.pow_diff[i] = vi * pi_ * inv_rho * diff
    out.pow_shift_c[i] = vi * pi_ * inv_rho * (-rhoi * div_s + shift_c)
    out.pow_shift_m[i] = vi * (fl[9] + gh[9])
    out.pow_wall[i] = gh[10]


@run_from_cache  # fast-math: run as cached, never as compiled here (fromcache.py)
@nb.njit(cache=True, parallel=True, fastmath=True)
def loop_b_rates(nf, pairs, jd, kc, mu, rho_off, body, out):
    """Loop B: equations (C) and (M) of docs/model.md §0.4 and the per-particle powers of 7.2,
    into the records.Rates ``out``.

    body = g + f_NF(t) (m/s^2).  out.wall_acc[i] collects the ghost-pair part of du_i/dt, so that
    the force of the liquid on the tank is F = -sum_i m_i wall_acc[i] (docs/model.md §8).  Per
    particle: pow_visc = m_i u_i . F_v(mu), pow_turb = m_i u_i . F_v(mu^T), pow_diff = V_i
    p_i/rho_i D_i, pow_shift_c = V_i p_i/rho_i [shifting terms of (C)], pow_shift_m = m_i u_i .
    [shifting term of (M)], pow_wall = -V_i sum_{j ghost} V_j (p_j u_i + p_i u_j) . grad W.

    Each pair term is a function of terms.py.  Written for speed, with the same terms as the
    equations:
    * the fluid neighbours and the ghosts of i are two loops (the neighbour list holds them in
      that order, from gstart[i] on); the ghost loop alone carries the viscous ghost velocity and
      the wall terms, so the fluid loop has fewer sums and no selection factor;
    * the momentum terms of one pair are summed into one vector, rho_i du_i/dt pair part =
      [K pi_ij (mu + mu^T_ij) - (p_i + p_j)] grad W V_j + shifting-momentum vector, and the powers
      u_i . (term) are accumulated as scalars;
    * no data-dependent branch in the pair loops (``ghost`` is a constant of each loop): pairs
      beyond 2h give W = F = 0; the harmonic means 2ab/(a + b) get a 1e-300 in the denominator,
      which is 0 when a = b = 0 and bit-identical otherwise;
    * a neighbour's data is one row of jd (layout.py): one address per neighbour, read two
      columns per load (rowread.pair_at: in float32 one 64-bit gather per two columns);
    * the pair sums are in jd's precision (kc, mu and rho_off have it too); see _loop_b_pairs for
      the density column.
    """
    for i in nb.prange(nf):
        loop_b_row(i, pairs, jd, kc, mu, rho_off, body, out)
