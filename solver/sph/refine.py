"""Refinement of a particle state (docs/model.md, "Refinement of a running flow"): the liquid a
coarse state occupies, filled with a finer lattice, and the coarse fields interpolated onto it.

1. **Where the liquid is.** The coarse particles' colour function
   c(x) = sum_j V_j W(|x - x_j|, h_c) (Wendland C2, the coarse smoothing length, V_j = m_j/rho_j)
   with every particle within the support of a wall mirrored across it (so a wall layer is
   liquid up to the wall, as the ghost-fluid walls make it for the solver) is about 1 inside
   the liquid, 1/2 on its surface and 0 outside, splashes and droplets included.
2. **How many fine particles.** The candidates are the nodes of the fine case's lattice over the
   whole tank (the same spacings dx_h, dy_h, dz and half-spacing offsets from the walls as the
   fine case's initial lattice); the n = round(V / V') nodes of largest colour are kept, V the
   coarse liquid volume sum_j V_j and V' the fine particle volume: the kept set fills the same
   volume, its boundary is an iso-surface of c (at about 1/2), and no threshold is tuned.
3. **The fields.** Velocity and pressure at every kept node by a first-order moving-least-squares
   fit over the coarse neighbours (weights V_j W_j; exact for linear fields, such as the
   hydrostatic pressure and a rigid translation), falling back to the Shepard average where the
   fit is ill-conditioned (fewer than about four neighbours around a splash).
Mass and momentum are made exact by the caller (solver.runtime.refine).

The option ``settled`` places the fine case's own settled state at rest instead of the lattice,
each column stretched to the coarse liquid's thickness there (:func:`column_thickness`,
:func:`bilinear`), as the initial wave of a run from rest is made; the particles keep the discrete
equilibrium the settling phase gave them near the walls and the surface.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from solver.sph.kernels import wendland_w

MLS_MIN_PIVOT = 1e-3  # smallest Cholesky pivot of the MLS moment matrix (against its largest
# diagonal entry) for which the fit is used; below it, the Shepard average


@nb.njit(cache=True, inline="always")
def _cell_of(x, lo, cell, dims):
    """The (clamped) cell indices of point ``x`` on the grid of ``_cells``."""
    c = np.empty(3, np.int64)
    for d in range(3):
        c[d] = min(max(int((x[d] - lo[d]) / cell), 0), dims[d] - 1)
    return c


@nb.njit(cache=True)
def _cells(pos, lo, cell, dims):
    """Counting sort of ``pos`` into cells of size ``cell`` from ``lo``: (start, order)."""
    n = pos.shape[0]
    ncell = dims[0] * dims[1] * dims[2]
    key = np.empty(n, np.int64)
    for i in range(n):
        c = _cell_of(pos[i], lo, cell, dims)
        key[i] = (c[0] * dims[1] + c[1]) * dims[2] + c[2]
    start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        start[key[i] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        order[fill[key[i]]] = i
        fill[key[i]] += 1
    return start, order


@nb.njit(cache=True, parallel=True)
def _colour(points, src, vol, lo, cell, dims, start, order, h):
    out = np.zeros(points.shape[0])
    two_h2 = (2.0 * h) ** 2
    for i in nb.prange(points.shape[0]):
        ci = _cell_of(points[i], lo, cell, dims)
        s = 0.0
        for a in range(max(ci[0] - 1, 0), min(ci[0] + 2, dims[0])):
            for b in range(max(ci[1] - 1, 0), min(ci[1] + 2, dims[1])):
                for c in range(max(ci[2] - 1, 0), min(ci[2] + 2, dims[2])):
                    k = (a * dims[1] + b) * dims[2] + c
                    for m in range(start[k], start[k + 1]):
                        j = order[m]
                        r2 = 0.0
                        for d in range(3):
                            r2 += (points[i, d] - src[j, d]) ** 2
                        if r2 < two_h2:
                            s += vol[j] * wendland_w(math.sqrt(r2), h)
        out[i] = s
    return out


@nb.njit(cache=True)
def _cholesky_solve(A, B, min_pivot):
    """Solve A X = B in place (B becomes X) for a symmetric 4x4 A by Cholesky; False (B
    unusable) when a pivot falls below ``min_pivot`` times the largest diagonal entry (an
    ill-conditioned moment matrix: too few or coplanar neighbours)."""
    n, k = A.shape[0], B.shape[1]
    scale = 0.0
    for e in range(n):
        scale = max(scale, A[e, e])
    if scale <= 0.0:
        return False
    Lm = np.zeros((n, n))
    for e in range(n):
        for f in range(e + 1):
            s = A[e, f]
            for g in range(f):
                s -= Lm[e, g] * Lm[f, g]
            if e == f:
                if s <= min_pivot * scale:
                    return False
                Lm[e, e] = math.sqrt(s)
            else:
                Lm[e, f] = s / Lm[f, f]
    for f in range(k):  # forward, then backward substitution, column by column
        for e in range(n):
            s = B[e, f]
            for g in range(e):
                s -= Lm[e, g] * B[g, f]
            B[e, f] = s / Lm[e, e]
        for e in range(n - 1, -1, -1):
            s = B[e, f]
            for g in range(e + 1, n):
                s -= Lm[g, e] * B[g, f]
            B[e, f] = s / Lm[e, e]
    return True


@nb.njit(cache=True, parallel=True)
def _mls(points, src, vol, fields, grid, h, min_pivot):
    """First-order MLS values of ``fields`` (n_src, k) at ``points``; returns (values, used_mls).
    ``grid``: the cell grid of ``src`` (_grid: lo, cell, dims, start, order)."""
    lo, cell, dims, start, order = grid
    n, k = points.shape[0], fields.shape[1]
    out = np.zeros((n, k))
    used = np.zeros(n, np.bool_)
    two_h2 = (2.0 * h) ** 2
    for i in nb.prange(n):
        ci = _cell_of(points[i], lo, cell, dims)
        A = np.zeros((4, 4))
        B = np.zeros((4, k))
        wsum = 0.0
        shep = np.zeros(k)
        best_r2, best_j = 1e300, -1
        for a in range(max(ci[0] - 1, 0), min(ci[0] + 2, dims[0])):
            for b in range(max(ci[1] - 1, 0), min(ci[1] + 2, dims[1])):
                for c in range(max(ci[2] - 1, 0), min(ci[2] + 2, dims[2])):
                    kc = (a * dims[1] + b) * dims[2] + c
                    for m in range(start[kc], start[kc + 1]):
                        j = order[m]
                        dv = np.empty(4)
                        dv[0] = 1.0
                        r2 = 0.0
                        for d in range(3):
                            dv[d + 1] = (src[j, d] - points[i, d]) / h
                            r2 += (src[j, d] - points[i, d]) ** 2
                        if r2 < best_r2:
                            best_r2, best_j = r2, j
                        if r2 >= two_h2:
                            continue
                        w = vol[j] * wendland_w(math.sqrt(r2), h)
                        wsum += w
                        for e in range(4):
                            for f in range(4):
                                A[e, f] += w * dv[e] * dv[f]
                            for f in range(k):
                                B[e, f] += w * dv[e] * fields[j, f]
                        for f in range(k):
                            shep[f] += w * fields[j, f]
        if wsum > 0.0:
            if _cholesky_solve(A, B, min_pivot):  # B holds the solution now
                for f in range(k):
                    out[i, f] = B[0, f]
                used[i] = True
            else:
                for f in range(k):
                    out[i, f] = shep[f] / wsum
        elif best_j >= 0:  # no neighbour within the support: the nearest coarse value
            for f in range(k):
                out[i, f] = fields[best_j, f]
    return out, used


def _grid(src, h, box):
    cell = 2.0 * h
    lo = np.array([-cell, -cell, -cell])
    hi = np.asarray(box, dtype=float) + cell
    dims = np.maximum(np.ceil((hi - lo) / cell).astype(np.int64), 1)
    start, order = _cells(np.ascontiguousarray(src, dtype=np.float64), lo, cell, dims)
    return lo, cell, dims, start, order


def mirrored(pos, vol, box, reach):
    """``pos``/``vol`` with the images of the particles within ``reach`` of each wall of the box
    (and of its edges and corners), mirrored across it: the liquid seen through the walls."""
    images = [pos]
    vols = [vol]
    L = np.asarray(box, dtype=float)
    for sx in (-1, 0, 1):
        for sy in (-1, 0, 1):
            for sz in (-1, 0, 1):
                if sx == sy == sz == 0:
                    continue
                p = pos.copy()
                keep = np.ones(len(pos), bool)
                for d, s in enumerate((sx, sy, sz)):
                    if s == -1:
                        keep &= pos[:, d] < reach
                        p[:, d] = -pos[:, d]
                    elif s == 1:
                        keep &= pos[:, d] > L[d] - reach
                        p[:, d] = 2.0 * L[d] - pos[:, d]
                images.append(p[keep])
                vols.append(vol[keep])
    return np.concatenate(images), np.concatenate(vols)


def candidate_lattice(nx, ny, dx_h, dy_h, dz, height):
    """The fine case's lattice nodes over the whole tank height (the initial lattice's spacings
    and half-spacing offsets, continued up to the roof)."""
    nz = int(math.floor(height / dz + 1e-9))
    xs = (np.arange(nx) + 0.5) * dx_h
    ys = (np.arange(ny) + 0.5) * dy_h
    zs = (np.arange(nz) + 0.5) * dz
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    return np.ascontiguousarray(np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1))


def fill_liquid(pos, vol, h, box, candidates, fine_volume):
    """(kept fine nodes, their colour, colour threshold): the round(sum vol / fine_volume)
    candidates of largest colour (ties broken by the lattice order, so the result is
    deterministic)."""
    c = colour_at(candidates, pos, vol, h, box)
    n = int(round(float(np.sum(vol)) / fine_volume))
    if not 0 < n <= len(candidates):
        raise ValueError(f"refinement: the coarse liquid's volume {float(np.sum(vol)):.4g} m^3 gives "
                         f"{n} fine particles of {fine_volume:.3g} m^3 for {len(candidates)} "
                         "lattice nodes in the tank")
    keep = np.sort(np.argsort(-c, kind="stable")[:n])
    return candidates[keep], c[keep], float(np.sort(c)[::-1][n - 1])


def colour_at(points, pos, vol, h, box):
    """The coarse particles' colour function (wall mirrors included) at ``points``."""
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    vol = np.asarray(vol, dtype=np.float64)
    src, svol = mirrored(pos, vol, box, 2.0 * h)
    lo, cell, dims, start, order = _grid(src, h, box)
    return _colour(np.ascontiguousarray(points, dtype=np.float64), src, svol, lo, cell, dims,
                   start, order, h)


def column_thickness(colour, nx, ny, dz):
    """(nx, ny) liquid thickness of each lattice column, sum over the column of c dz, from the
    colour at the candidate lattice's nodes (its x-y-z order): every piece of liquid above a
    point of the floor counts, splashes included."""
    return np.asarray(colour, dtype=np.float64).reshape(nx, ny, -1).sum(axis=2) * dz


def bilinear(grid, x, y, dx, dy):
    """Values at (x, y) of a field given at the cell centres ((i + 1/2) dx, (j + 1/2) dy) of an
    (nx, ny) grid, bilinear, constant beyond the outer centres."""
    nx, ny = grid.shape
    fx = np.clip(np.asarray(x) / dx - 0.5, 0.0, nx - 1.0)
    fy = np.clip(np.asarray(y) / dy - 0.5, 0.0, ny - 1.0)
    i = np.minimum(fx.astype(np.int64), max(nx - 2, 0))
    j = np.minimum(fy.astype(np.int64), max(ny - 2, 0))
    a, b = fx - i, fy - j
    i1, j1 = np.minimum(i + 1, nx - 1), np.minimum(j + 1, ny - 1)
    return ((1 - a) * (1 - b) * grid[i, j] + a * (1 - b) * grid[i1, j]
            + (1 - a) * b * grid[i, j1] + a * b * grid[i1, j1])


def split_children(pos, k, spacing, box, fine_spacing):
    """(children positions, parent index) of splitting every particle into k^3 children on a
    k x k x k sub-lattice of the coarse spacings ``spacing`` (dx_h, dy_h, dz) around it, kept
    half a fine spacing inside the walls (the option start_from.method: split)."""
    off = ((np.arange(k) + 0.5) / k - 0.5)
    O = np.stack(np.meshgrid(off, off, off, indexing="ij"), axis=-1).reshape(-1, 3)
    O = O * np.asarray(spacing, dtype=float)
    kids = (pos[:, None, :] + O[None, :, :]).reshape(-1, 3)
    lo = 0.5 * np.asarray(fine_spacing, dtype=float)
    kids = np.clip(kids, lo, np.asarray(box, dtype=float) - lo)
    return np.ascontiguousarray(kids), np.repeat(np.arange(len(pos)), k ** 3)


def interpolate(points, pos, vol, fields, h, box):
    """First-order MLS values of ``fields`` (n_coarse, k) of the coarse particles at ``points``;
    returns (values (n, k), share of the points where the MLS fit was used)."""
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    vals, used = _mls(np.ascontiguousarray(points, dtype=np.float64), pos,
                      np.asarray(vol, dtype=np.float64),
                      np.ascontiguousarray(fields, dtype=np.float64), _grid(pos, h, box), h,
                      MLS_MIN_PIVOT)
    return vals, float(used.mean()) if len(used) else 1.0
