"""delta-LES-SPH right-hand side: the equations of docs/model.md §0.4 as three pair loops.

One RK stage (docs/model.md §6.1 and §3.2):

1. ``loop_a_gradients`` over j in N(i): renormalisation matrix M_i, lambda_i, normal n_i,
   renormalised density gradient <grad rho>^L_i, velocity gradient and ||D_i||, the eddy viscosity
   mu^T_i (4.3), the diffusion coefficient nu^delta_i (2.3) and the raw shifting velocity (3.1).
2. ``loop_a2_shifting`` applies the free-surface rule (band and vicinity, 3.2), then the cap.
3. ``loop_b_rates``: continuity (C) with density diffusion, momentum (M) with the pressure
   gradient, the shifting-momentum term and the viscous term, plus the ghost-pair (wall) force and
   the per-particle powers of docs/model.md §7.2.

Neighbours of i: idx[start[i]:end[i]] (the inner list of neighbors.compact_neighbour_slots or
compact_neighbour_list), fluid ones first, ghosts from gstart[i] on.
Arrays hold fluid particles in [0, nf) and ghosts after them; every loop is parallel over fluid i
in gather form (i writes only its own slots), so results do not depend on the thread schedule or
the thread count.  (Evaluating each fluid pair once, with per-thread buffers for the j side, was
tried and was slower: the scatter to j stops LLVM from vectorising the pair loop.)
"""
import math

import numba as nb
import numpy as np

from solver.sph.fromcache import run_from_cache
from solver.sph.kernels import wendland_constants, wendland_pair
from solver.sph.rowread import pair_at

K_VISC = 10.0  # 2 (d + 2) for d = 3 (docs/model.md §4.4)
SHIFT_R = 0.2  # anti-clumping coefficient R (docs/model.md §3.1)
SHIFT_N = 4  # anti-clumping exponent n
LAMBDA_SPLASH = 0.4  # lambda below which a particle is isolated (docs/model.md §3.4)
LAMBDA_SURFACE = 0.75  # lambda at or below which a particle is at the free surface (3.2)
MIN_NEIGHBOURS = 10  # fewer neighbours: no LES, no diffusion, no shifting (docs/model.md §3.4)

# Columns of the per-particle row (Solver.jd) that the pair loops read of a neighbour: loop A
# reads the first 8 (position, velocity, density, volume), loop B all of them.
J_X, J_U, J_RHO, J_VOL, J_P, J_S, J_GR, J_ND, J_MT, J_UV = 0, 3, 6, 7, 8, 9, 12, 15, 16, 17
NJ = 20
# The pair loops read the columns two at a time (rowread.pair_at: one 64-bit gather per two
# float32 columns), as the column pairs E_* = (2e, 2e + 1) of a row of W_ROW pairs:
# (x, y), (z, u_x), (u_y, u_z), (rho, V), (p, du_x), (du_y, du_z), (grad rho x, y),
# (grad rho z, nu_delta), (mu_t, u_visc x), (u_visc y, z).  Offsets are unsigned: numba tests
# every signed index for a negative value (Python's wrap-around), which made LLVM load the index
# list with a gather and recompute each row address per column (measured at N = 10, one thread:
# loop A 1.29x, loop B 1.21x faster, bit-identical).
(E_XY, E_ZU, E_UU, E_RV, E_PS, E_SS, E_GG, E_GN, E_MV, E_VV) = (np.uint64(e) for e in range(NJ // 2))
W_ROW = np.uint64(NJ // 2)
assert (J_X, J_U, J_RHO, J_VOL, J_P, J_S, J_GR, J_ND, J_MT, J_UV, NJ) == (
    0, 3, 6, 7, 8, 9, 12, 15, 16, 17, 20), "the column pairs E_* follow this layout"

# The pair loops run in the precision of the rows they are given (Solver.jd, float64, or its
# float32 copy: model.precision).  Every constant a pair loop uses comes from ``kc``, an array of
# that precision, so that no float64 literal promotes a float32 pair computation to float64.
(KC_INV_H, KC_AW, KC_AF, KC_TWO_H, KC_EPS2, KC_ZERO, KC_HALF, KC_ONE, KC_TWO, KC_TINY, KC_KVISC,
 KC_SHIFT_R, KC_WALL_L2, KC_LO_X, KC_LO_Y, KC_LO_Z, KC_HI_X, KC_HI_Y, KC_HI_Z) = range(19)


def loop_constants(h, dtype=np.float64, wall_len2=0.0, lo=(0.0, 0.0, 0.0), hi=(0.0, 0.0, 0.0)):
    """``kc`` of the pair loops in ``dtype``: Wendland constants (1/h, alpha, -5 alpha/h^2), 2h,
    the r^2 floor 1e-12 h^2, the literals 0, 1/2, 1, 2, the denominator guard of the harmonic means
    (1e-300 in float64, 1e-30 in float32: a + b + tiny is 0 only if a = b = 0), K_VISC, SHIFT_R;
    the near-wall damping of the eddy viscosity: wall_len2 = (C_s 2h / kappa)^2 (0: off) and the
    tank's walls lo, hi in the coordinates of the rows the loops read."""
    inv_h, aw, af = wendland_constants(h)
    tiny = 1e-300 if np.dtype(dtype) == np.float64 else 1e-30
    return np.array([inv_h, aw, af, 2.0 * h, 1e-12 * h * h, 0.0, 0.5, 1.0, 2.0, tiny, K_VISC,
                     SHIFT_R, wall_len2, *lo, *hi], dtype=dtype)


@nb.njit(cache=True, inline="always")
def wall_damping(kc, x, y, z):
    """The near-wall factor of the eddy viscosity, l^2 / (C_s 2h)^2 with the mixing length
    1/l^2 = 1/(C_s 2h)^2 + 1/(kappa y)^2 (Mason & Thomson 1992, J. Fluid Mech. 242, 51): y^2 /
    (y^2 + (C_s 2h/kappa)^2), y the distance to the nearest wall of the box."""
    d = min(x - kc[KC_LO_X], kc[KC_HI_X] - x, y - kc[KC_LO_Y], kc[KC_HI_Y] - y,
            z - kc[KC_LO_Z], kc[KC_HI_Z] - z)
    d = max(d, kc[KC_ZERO])
    return d * d / (d * d + kc[KC_WALL_L2])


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
def loop_a_row(i, start, end, idx, jd, kc, w_dx, les_coef, delta_coef, delta_const, nu_delta_cap,
               shift_coef, lam, lmat, normal, shift_raw, grad_rho, norm_d, nu_delta, mu_t,
               n_neigh):
    """Loop A for fluid particle i (loop_a_gradients' body; a GPU thread runs it for one i)."""
    inv_h, aw, af, two_h = kc[KC_INV_H], kc[KC_AW], kc[KC_AF], kc[KC_TWO_H]
    zero, half, one, two, shift_r = kc[KC_ZERO], kc[KC_HALF], kc[KC_ONE], kc[KC_TWO], kc[KC_SHIFT_R]
    inv_wdx = one / w_dx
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
    cnt = 0
    for k in range(nb.uint64(start[i]), nb.uint64(end[i])):
        b = nb.uint64(idx[k]) * W_ROW
        xj, yj = pair_at(jd, b + E_XY)
        zj, ujx = pair_at(jd, b + E_ZU)
        ujy, ujz = pair_at(jd, b + E_UU)
        rhoj, vj = pair_at(jd, b + E_RV)
        rx = xi - xj
        ry = yi - yj
        rz = zi - zj
        r = math.sqrt(rx * rx + ry * ry + rz * rz)
        # no "r < 2h" branch: W = F = 0 beyond the support (see wendland_pair)
        cnt += 1 if r < two_h else 0
        w, f = wendland_pair(r, inv_h, aw, af, zero, half, one, two)
        fv = f * vj
        gx, gy, gz = fv * rx, fv * ry, fv * rz  # grad_i W_ij V_j
        m00 -= gx * rx
        m01 -= gx * ry
        m02 -= gx * rz
        m11 -= gy * ry
        m12 -= gy * rz
        m22 -= gz * rz
        g1x += gx
        g1y += gy
        g1z += gz
        wr = w * inv_wdx
        wr2 = wr * wr
        anti = one + shift_r * wr2 * wr2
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
    n_neigh[i] = cnt
    e0, e1, e2 = symmetric_eigenvalues(m00, m11, m22, m01, m02, m12)
    lam[i] = e0
    # Renormalisation L = M^-1, or I where M is ill-conditioned (docs/model.md §2.1).
    if e0 < 0.05 or e2 > 1e3 * e0:
        l00, l01, l02, l10, l11, l12, l20, l21, l22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    else:
        l00, l01, l02, l10, l11, l12, l20, l21, l22 = invert3(m00, m01, m02, m01, m11, m12,
                                                              m02, m12, m22)
    lmat[i, 0], lmat[i, 1], lmat[i, 2] = l00, l01, l02
    lmat[i, 3], lmat[i, 4], lmat[i, 5] = l10, l11, l12
    lmat[i, 6], lmat[i, 7], lmat[i, 8] = l20, l21, l22
    # outward normal n = -L sum grad W V (docs/model.md §3.2)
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
    # velocity gradient (grad u)_ab = sum_c Gu_ac L_bc; D = sym part; ||D|| = sqrt(2 D:D)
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
        if kc[KC_WALL_L2] > zero:  # model.les_wall_damping: mixing-length
            mu_t[i] *= wall_damping(kc, xi, yi, zi)
        nu_delta[i] = delta_const if delta_const > 0.0 else min(delta_coef * nd, nu_delta_cap)


@run_from_cache  # fast-math: run as cached, never as compiled here (fromcache.py)
@nb.njit(cache=True, parallel=True, fastmath=True)
def loop_a_gradients(nf, start, end, idx, jd, kc, w_dx,
                     les_coef, delta_coef, delta_const, nu_delta_cap, shift_coef,
                     lam, lmat, normal, shift_raw, grad_rho, norm_d, nu_delta, mu_t, n_neigh):
    """Loop A (docs/model.md §6.1): geometry, gradients, closures and the raw shifting velocity.

    les_coef = rho0 (C_s 2h)^2 (mu^T = les_coef ||D||, 4.3); delta_coef = (C_delta l)^2
    (nu^delta = delta_coef ||D||, 2.3); delta_const > 0 selects the constant delta-SPH coefficient
    delta h c0 (2.2); nu_delta_cap caps the dynamic coefficient; shift_coef = U_max 2h (delta u* = -shift_coef sum [1 + R (W/W(dx))^n] grad W V).
    Scalars instead of small arrays: no heap allocation per particle.  jd is the flat view of
    the particle rows (columns J_*, read in pairs: rowread.pair_at); M is symmetric, so 6 of its 9 sums are accumulated.  The
    pair sums are in the precision of jd and kc; w_dx has it too.
    """
    for i in nb.prange(nf):
        loop_a_row(i, start, end, idx, jd, kc, w_dx, les_coef, delta_coef, delta_const,
                   nu_delta_cap, shift_coef, lam, lmat, normal, shift_raw, grad_rho, norm_d,
                   nu_delta, mu_t, n_neigh)


@nb.njit(cache=True, inline="always")
def vicinity_row(p, nf, start, end, idx, jd, kc, lam, parent, near):
    """The marks of fluid particle p (mark_surface_vicinity's body; ``near`` cleared before)."""
    two_h = kc[KC_TWO_H]
    two_h2 = two_h * two_h
    if lam[p] <= LAMBDA_SURFACE:
        near[p] = True
        bp = nb.uint64(p) * W_ROW
        xp, yp = pair_at(jd, bp + E_XY)
        zp, _ = pair_at(jd, bp + E_ZU)
        for k in range(nb.uint64(start[p]), nb.uint64(end[p])):
            j = idx[k]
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
def mark_surface_vicinity(nf, start, end, idx, jd, kc, lam, parent, near):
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
        vicinity_row(p, nf, start, end, idx, jd, kc, lam, parent, near)


@nb.njit(cache=True, inline="always")
def shifting_row(i, start, end, idx, jd, kc, lam, lmat, normal, shift_raw, n_neigh, u_cap,
                 vicinity, near_surface, lambda_normal, enabled, shift):
    """The final shifting velocity of fluid particle i (loop_a2_shifting's body)."""
    inv_h, aw, af = kc[KC_INV_H], kc[KC_AW], kc[KC_AF]
    zero, half, one, two = kc[KC_ZERO], kc[KC_HALF], kc[KC_ONE], kc[KC_TWO]
    sx, sy, sz = shift_raw[i, 0], shift_raw[i, 1], shift_raw[i, 2]
    li = lam[i]
    if (not enabled) or li < LAMBDA_SPLASH or n_neigh[i] < MIN_NEIGHBOURS:
        sx = sy = sz = 0.0
    else:
        band = li <= LAMBDA_SURFACE
        near = band or (vicinity and near_surface[i])
        bi = nb.uint64(i) * W_ROW
        xi, yi = pair_at(jd, bi + E_XY)
        zi, _ = pair_at(jd, bi + E_ZU)
        if near and lambda_normal:
            glx = gly = glz = 0.0
            for k in range(nb.uint64(start[i]), nb.uint64(end[i])):
                j = nb.uint64(idx[k])
                b = j * W_ROW
                xj, yj = pair_at(jd, b + E_XY)
                zj, _ = pair_at(jd, b + E_ZU)
                _, vj = pair_at(jd, b + E_RV)
                rx = xi - xj
                ry = yi - yj
                rz = zi - zj
                # no "r < 2h" branch: F = 0 beyond the support (the loop vectorises)
                _, f = wendland_pair(math.sqrt(rx * rx + ry * ry + rz * rz), inv_h, aw, af,
                                     zero, half, one, two)
                c = (lam[j] - li) * f * vj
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
def loop_a2_shifting(nf, start, end, idx, jd, kc, lam, lmat, normal, shift_raw, n_neigh, u_cap,
                     vicinity, near_surface, lambda_normal, enabled, shift):
    """Final shifting velocity: free-surface rule first, then the cap |du| <= U_max/2 (3.1-3.2).

    Band rule: 0.4 <= lambda_i <= 0.75 keeps only the tangential part; lambda_i < 0.4 or fewer than
    10 neighbours gives du = 0.  Vicinity rule (default, docs/model.md §3.2): a particle with a neighbour
    of lambda_j <= 0.75 (near_surface[i], from mark_surface_vicinity) also loses its outward normal
    component (kept when it points inwards).

    With ``lambda_normal`` the normal of a particle to be projected is n = -<grad lambda>^L / |.|
    (lambda falls towards the surface; PySPH delta+ practice) instead of the kernel-sum normal of
    loop A: below the top layer the kernel-sum normal is noise, and projecting on it lets the
    outward push leak through (energy injection P_shift_g > 0 measured at rest).

    jd: flat particle rows (columns J_*, read in pairs: rowread.pair_at), kc: loop_constants
    in the rows' precision.
    """
    for i in nb.prange(nf):
        shifting_row(i, start, end, idx, jd, kc, lam, lmat, normal, shift_raw, n_neigh, u_cap,
                     vicinity, near_surface, lambda_normal, enabled, shift)


@nb.njit(cache=True, inline="always")
def _loop_b_pairs(i, ka, kb, idx, jd, ghost, kc, mu, rho_off):
    """Pair sums of loop B for i over idx[ka:kb] (all fluid, or all ghosts when ``ghost``).

    jd's density column holds rho - rho_off (rho_off = 0 in float64; rho0 in float32, so that the
    differences rho_j - rho_i keep their digits); rho_i, rho_j below are the densities."""
    inv_h, aw, af, eps2 = kc[KC_INV_H], kc[KC_AW], kc[KC_AF], kc[KC_EPS2]
    zero, half, one, two = kc[KC_ZERO], kc[KC_HALF], kc[KC_ONE], kc[KC_TWO]
    tiny, k_visc = kc[KC_TINY], kc[KC_KVISC]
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
        rx = xi - xj
        ry = yi - yj
        rz = zi - zj
        r2 = rx * rx + ry * ry + rz * rz
        inv_r2 = one / max(r2, eps2)
        _, f = wendland_pair(math.sqrt(r2), inv_h, aw, af, zero, half, one, two)
        fv = f * vj
        gx, gy, gz = fv * rx, fv * ry, fv * rz  # grad_i W_ij V_j (0 beyond 2h)
        rhoj = rhoj_s + rho_off
        si_g = six * gx + siy * gy + siz * gz
        sj_g = sjx * gx + sjy * gy + sjz * gz
        # continuity (C): -rho_i div(u + du) + div(rho du) + D_i
        div_u += (ujx - uix) * gx + (ujy - uiy) * gy + (ujz - uiz) * gz
        div_s += sj_g - si_g
        shift_c += rhoi * si_g + rhoj * sj_g
        nuij = two * ndi * ndj / (ndi + ndj + tiny)
        c = -two * (rhoj_s - rhoi_s) * inv_r2  # (r_j - r_i) = -r_ij
        psx = c * rx - (gix + gjx)
        psy = c * ry - (giy + gjy)
        psz = c * rz - (giz + gjz)
        diff += nuij * (psx * gx + psy * gy + psz * gz)
        # momentum (M): shifting momentum rho_i u_i (du_i . gW) + rho_j u_j (du_j . gW)
        a_i = rhoi * si_g
        a_j = rhoj * sj_g
        smx = a_i * uix + a_j * ujx
        smy = a_i * uiy + a_j * ujy
        smz = a_i * uiz + a_j * ujz
        # viscosity: pi_ij = (u_i - u_j) . r_ij / r^2 with the viscous ghost velocity
        if ghost:
            vy, vz = pair_at(jd, b + E_VV)
        else:
            vx, vy, vz = ujx, ujy, ujz
        pij = ((uix - vx) * rx + (uiy - vy) * ry + (uiz - vz) * rz) * inv_r2
        mtij = two * mti * mtj / (mti + mtj + tiny)
        # pressure + viscous + turbulent, all along grad W
        cg = k_visc * pij * (mu + mtij) - (pi_ + pj)
        ax += cg * gx + smx
        ay += cg * gy + smy
        az += cg * gz + smz
        uig = uix * gx + uiy * gy + uiz * gz
        s_visc += pij * uig
        s_turb += mtij * pij * uig
        s_shift += uix * smx + uiy * smy + uiz * smz
        if ghost:
            pw -= vi * ((pj * uix + pi_ * ujx) * gx + (pj * uiy + pi_ * ujy) * gy
                        + (pj * uiz + pi_ * ujz) * gz)
    return div_u, div_s, shift_c, diff, ax, ay, az, s_visc, s_turb, s_shift, pw


@nb.njit(cache=True, inline="always")
def loop_b_row(i, start, gstart, end, idx, jd, kc, mu, rho_off, body, drho_dt, acc, wall_acc,
               pow_visc, pow_turb, pow_diff, pow_shift_c, pow_shift_m, pow_wall):
    """Loop B for fluid particle i (loop_b_rates' body)."""
    fl = _loop_b_pairs(i, start[i], gstart[i], idx, jd, False, kc, mu, rho_off)
    gh = _loop_b_pairs(i, gstart[i], end[i], idx, jd, True, kc, mu, rho_off)
    bi = nb.uint64(i) * W_ROW
    rhoi_s, vi = pair_at(jd, bi + E_RV)
    pi_, _ = pair_at(jd, bi + E_PS)
    rhoi = rhoi_s + rho_off
    inv_rho = 1.0 / rhoi
    acc[i, 0] = (fl[4] + gh[4]) * inv_rho + body[0]
    acc[i, 1] = (fl[5] + gh[5]) * inv_rho + body[1]
    acc[i, 2] = (fl[6] + gh[6]) * inv_rho + body[2]
    # the ghost-pair part alone: F_tank = -sum m_i wall_acc_i (docs/model.md §8)
    wall_acc[i, 0] = gh[4] * inv_rho
    wall_acc[i, 1] = gh[5] * inv_rho
    wall_acc[i, 2] = gh[6] * inv_rho
    div_u, div_s = fl[0] + gh[0], fl[1] + gh[1]
    shift_c, diff = fl[2] + gh[2], fl[3] + gh[3]
    drho_dt[i] = -rhoi * (div_u + div_s) + shift_c + diff
    # m_i / rho_i = V_i
    pow_visc[i] = vi * K_VISC * mu * (fl[7] + gh[7])
    pow_turb[i] = vi * K_VISC * (fl[8] + gh[8])
    pow_diff[i] = vi * pi_ * inv_rho * diff
    pow_shift_c[i] = vi * pi_ * inv_rho * (-rhoi * div_s + shift_c)
    pow_shift_m[i] = vi * (fl[9] + gh[9])
    pow_wall[i] = gh[10]


@run_from_cache  # fast-math: run as cached, never as compiled here (fromcache.py)
@nb.njit(cache=True, parallel=True, fastmath=True)
def loop_b_rates(nf, start, gstart, end, idx, jd, kc, mu, rho_off, body, drho_dt, acc, wall_acc, pow_visc,
                 pow_turb, pow_diff, pow_shift_c, pow_shift_m, pow_wall):
    """Loop B: equations (C) and (M) of docs/model.md §0.4 and the per-particle powers of 7.2.

    body = g + f_NF(t) (m/s^2).  wall_acc[i] collects the ghost-pair part of du_i/dt, so that the
    force of the liquid on the tank is F = -sum_i m_i wall_acc[i] (docs/model.md §8).  Per particle:
    pow_visc = m_i u_i . F_v(mu), pow_turb = m_i u_i . F_v(mu^T), pow_diff = V_i p_i/rho_i D_i,
    pow_shift_c = V_i p_i/rho_i [shifting terms of (C)], pow_shift_m = m_i u_i . [shifting term of
    (M)], pow_wall = -V_i sum_{j ghost} V_j (p_j u_i + p_i u_j) . grad W.

    Written for speed, with the same terms as the equations:
    * the fluid neighbours and the ghosts of i are two loops (the neighbour list holds them in
      that order, from gstart[i] on); the ghost loop alone carries the viscous ghost velocity and
      the wall terms, so the fluid loop has fewer sums and no selection factor;
    * the momentum terms of one pair are summed into one vector, rho_i du_i/dt pair part =
      [K pi_ij (mu + mu^T_ij) - (p_i + p_j)] grad W V_j + shifting-momentum vector, and the powers
      u_i . (term) are accumulated as scalars;
    * no data-dependent branch in the pair loops (``ghost`` is a constant of each loop): pairs
      beyond 2h give W = F = 0; the harmonic means 2ab/(a + b) get a 1e-300 in the denominator,
      which is 0 when a = b = 0 and bit-identical otherwise;
    * a neighbour's data is one row of jd (columns J_*): one address per neighbour, read two
      columns per load (rowread.pair_at: in float32 one 64-bit gather per two columns);
    * the pair sums are in jd's precision (kc, mu and rho_off have it too); see _loop_b_pairs for
      the density column.
    """
    for i in nb.prange(nf):
        loop_b_row(i, start, gstart, end, idx, jd, kc, mu, rho_off, body, drho_dt, acc, wall_acc,
                   pow_visc, pow_turb, pow_diff, pow_shift_c, pow_shift_m, pow_wall)
