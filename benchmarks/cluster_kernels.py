"""The cluster layout and the cluster-pair list (GROMACS's nbnxm layout) of the experiment
``benchmarks/cluster_pairs.py`` (docs/performance.md, "Cluster pairs (numba): the experiment"):
loops A and B of solver/sph/rates.py in the cluster-pair form.  The solver does not use them.

Layout (``build_layout``): the rows' particles, fluid and ghosts apart, sorted into columns of
edge ``a`` in x-y (``a`` = column x dx, default cbrt(CJ) dx: a full cluster is about a cube) and
by z within a column; each column cut into j-clusters of CJ contiguous slots, its last cluster
padded with dummy slots (row -1, at FAR: W = F = 0 and masked); an i-cluster is CI = 4 contiguous
fluid slots (CJ / CI of them per j-cluster).  ``fill_soa`` copies the float32 rows the solver's
loops read into structure-of-arrays columns ``X[c, slot]`` in that order (per stage).

Pairs (``build_pairs``): for every i-cluster the j-clusters whose bounding boxes come within
``rlist`` = 2h + skin, fluid j-clusters first, then ghost ones (as the solver's rows: only the
ghost part of loop B carries the wall terms).

The kernels that read this layout are in benchmarks/cluster_loops.py.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from solver.sph.layout import NJ

CI = 4  # i-cluster width (GROMACS's CPU i-cluster)
FAR = 1.0e4  # position of the dummy slots [m, rows' coordinates]: beyond every support


# -- layout ------------------------------------------------------------------------------------
@nb.njit(cache=False)
def _sorted_set(xyz, k0, k1, lo, inv_a, ncx, ncy, cj):
    """Rows k0..k1-1 in column order, z-sorted within a column, each column padded to a multiple
    of cj: (perm: slot -> row or -1, cstart: first cluster of each column, ncx * ncy + 1)."""
    n = k1 - k0
    ncol = ncx * ncy
    col = np.empty(n, np.int64)
    start = np.zeros(ncol + 1, np.int64)
    for k in range(n):
        cx = min(max(int((xyz[k0 + k, 0] - lo[0]) * inv_a), 0), ncx - 1)
        cy = min(max(int((xyz[k0 + k, 1] - lo[1]) * inv_a), 0), ncy - 1)
        col[k] = cx * ncy + cy
        start[col[k] + 1] += 1
    for c in range(ncol):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for k in range(n):
        order[fill[col[k]]] = k
        fill[col[k]] += 1
    cstart = np.zeros(ncol + 1, np.int64)
    for c in range(ncol):
        a, b = start[c], start[c + 1]
        if b - a > 1:
            zs = np.empty(b - a)
            for m in range(b - a):
                zs[m] = xyz[k0 + order[a + m], 2]
            o = np.argsort(zs, kind="mergesort")
            seg = order[a:b].copy()
            for m in range(b - a):
                order[a + m] = seg[o[m]]
        cstart[c + 1] = cstart[c] + (b - a + cj - 1) // cj
    perm = np.full(cstart[ncol] * cj, -1, np.int64)
    for c in range(ncol):
        s0 = cstart[c] * cj
        for m in range(start[c + 1] - start[c]):
            perm[s0 + m] = k0 + order[start[c] + m]
    return perm, cstart


def build_layout(rows32, nf, dx, cj, column=None):
    """The cluster layout of the float32 rows (nt, NJ) with nf fluid rows first: a dict with perm
    (slot -> row, -1 for a dummy), nsf (fluid slots), the grid (lo, a, ncx, ncy) and the column
    tables cs_f, cs_g (first j-cluster of each column; ghost clusters numbered after the fluid
    ones)."""
    xyz = rows32[:, 0:3].astype(np.float64)
    a = (column if column is not None else cj ** (1.0 / 3.0)) * dx
    lo = xyz[:, :2].min(axis=0) - 1e-6
    ncx, ncy = (int(math.floor((xyz[:, d].max() - lo[d]) / a)) + 1 for d in (0, 1))
    perm_f, cs_f = _sorted_set(xyz, 0, nf, lo, 1.0 / a, ncx, ncy, cj)
    perm_g, cs_g = _sorted_set(xyz, nf, rows32.shape[0], lo, 1.0 / a, ncx, ncy, cj)
    ncf = perm_f.shape[0] // cj
    return {"perm": np.concatenate([perm_f, perm_g]), "nsf": perm_f.shape[0], "cj": cj,
            "lo": lo, "a": a, "ncx": ncx, "ncy": ncy, "cs_f": cs_f, "cs_g": cs_g + ncf}


@nb.njit(cache=False, parallel=True)
def fill_soa(rows32, perm, X):
    """X[c, s] = rows32[perm[s], c]; a dummy slot: position FAR, every other column 0."""
    for s in nb.prange(perm.shape[0]):
        k = perm[s]
        if k < 0:
            for c in range(NJ):
                X[c, s] = FAR if c < 3 else 0.0
        else:
            for c in range(NJ):
                X[c, s] = rows32[k, c]


@nb.njit(cache=False, parallel=True)
def _bboxes(X, perm, width, bb):
    """bb[c] = (lo x, y, z, hi x, y, z) of the real slots of cluster c of ``width`` slots (an
    all-dummy cluster: lo = +inf, hi = -inf)."""
    for c in nb.prange(bb.shape[0]):
        for d in range(3):
            bb[c, d], bb[c, 3 + d] = np.inf, -np.inf
        for s in range(c * width, (c + 1) * width):
            if perm[s] >= 0:
                for d in range(3):
                    v = np.float64(X[d, s])
                    bb[c, d] = min(bb[c, d], v)
                    bb[c, 3 + d] = max(bb[c, 3 + d], v)


@nb.njit(cache=False, inline="always")
def _near(bb_i, ci, bb_j, cj, r2):
    d2 = 0.0
    for d in range(3):
        g = max(bb_j[cj, d] - bb_i[ci, 3 + d], bb_i[ci, d] - bb_j[cj, 3 + d], 0.0)
        d2 += g * g
    return d2 < r2


@nb.njit(cache=False, inline="always")
def _scan(ic, bb_i, bb_j, cs, lo, inv_a, ncx, ncy, rlist, out, n0, fill):
    """The j-clusters of the column table cs near i-cluster ic: counted (returned), and written to
    out[n0:] when ``fill``."""
    n = 0
    if bb_i[ic, 0] > bb_i[ic, 3]:
        return 0  # an all-dummy i-cluster
    x0 = max(int(math.floor((bb_i[ic, 0] - rlist - lo[0]) * inv_a)), 0)
    x1 = min(int(math.floor((bb_i[ic, 3] + rlist - lo[0]) * inv_a)), ncx - 1)
    y0 = max(int(math.floor((bb_i[ic, 1] - rlist - lo[1]) * inv_a)), 0)
    y1 = min(int(math.floor((bb_i[ic, 4] + rlist - lo[1]) * inv_a)), ncy - 1)
    r2 = rlist * rlist
    for cx in range(x0, x1 + 1):
        for cy in range(y0, y1 + 1):
            c = cx * ncy + cy
            for jc in range(cs[c], cs[c + 1]):
                if _near(bb_i, ic, bb_j, jc, r2):
                    if fill:
                        out[n0 + n] = jc
                    n += 1
    return n


@nb.njit(cache=False, parallel=True)
def _pair_list(bb_i, bb_j, cs_f, cs_g, lo, inv_a, ncx, ncy, rlist):
    """(cp_start, cp_gstart, cp_end, cjl): CSR lists of the near j-clusters of every i-cluster,
    fluid ones in [cp_start, cp_gstart), ghost ones in [cp_gstart, cp_end); count, then fill."""
    nci = bb_i.shape[0]
    nfl = np.zeros(nci, np.int64)
    ngh = np.zeros(nci, np.int64)
    dummy = np.empty(0, np.int64)
    for ic in nb.prange(nci):
        nfl[ic] = _scan(ic, bb_i, bb_j, cs_f, lo, inv_a, ncx, ncy, rlist, dummy, 0, False)
        ngh[ic] = _scan(ic, bb_i, bb_j, cs_g, lo, inv_a, ncx, ncy, rlist, dummy, 0, False)
    cp_start = np.zeros(nci, np.int64)
    tot = 0
    for ic in range(nci):
        cp_start[ic] = tot
        tot += nfl[ic] + ngh[ic]
    cjl = np.empty(tot, np.int64)
    cp_gstart = cp_start + nfl
    cp_end = cp_gstart + ngh
    for ic in nb.prange(nci):
        _scan(ic, bb_i, bb_j, cs_f, lo, inv_a, ncx, ncy, rlist, cjl, cp_start[ic], True)
        _scan(ic, bb_i, bb_j, cs_g, lo, inv_a, ncx, ncy, rlist, cjl, cp_gstart[ic], True)
    return cp_start, cp_gstart, cp_end, cjl


def build_pairs(lay, X, rlist):
    """The cluster-pair list of layout ``lay`` (X filled for it) with cut-off ``rlist``: a dict
    (cp_start, cp_gstart, cp_end, cjl, nci)."""
    cj, perm, nsf = lay["cj"], lay["perm"], lay["nsf"]
    bb_j = np.empty((perm.shape[0] // cj, 6))
    _bboxes(X, perm, cj, bb_j)
    bb_i = np.empty((nsf // CI, 6))
    _bboxes(X, perm, CI, bb_i)
    cps, cpg, cpe, cjl = _pair_list(bb_i, bb_j, lay["cs_f"], lay["cs_g"], lay["lo"],
                                    1.0 / lay["a"], lay["ncx"], lay["ncy"], rlist)
    return {"cp_start": cps, "cp_gstart": cpg, "cp_end": cpe, "cjl": cjl, "nci": nsf // CI,
            "bbj": bb_j.astype(np.float32), "r2": np.float32(rlist * rlist)}


@nb.njit(cache=False, parallel=True)
def _pruned(perm, X, cps, cpe, cjl, bbj, r2, out):
    for ci in nb.prange(cps.shape[0]):
        for ii in range(CI):
            si = ci * CI + ii
            if perm[si] < 0:
                continue
            n = 0
            for p in range(cps[ci], cpe[ci]):
                if near_box(X[0, si], X[1, si], X[2, si], bbj, cjl[p], r2):
                    n += 1
            out[si] = n


@nb.njit(inline="always")
def near_box(x, y, z, bbj, jc, r2):
    """Whether the point (x, y, z) comes within sqrt(r2) of j-cluster jc's bounding box."""
    gx = max(bbj[jc, 0] - x, x - bbj[jc, 3], np.float32(0.0))
    gy = max(bbj[jc, 1] - y, y - bbj[jc, 4], np.float32(0.0))
    gz = max(bbj[jc, 2] - z, z - bbj[jc, 5], np.float32(0.0))
    return gx * gx + gy * gy + gz * gz < r2


def pruned_count(lay, cp, X):
    """Pairs computed when each real i skips the j-clusters of its i-cluster's list whose bounding
    box lies beyond rlist from i itself (the kernels' ``prune``)."""
    out = np.zeros(lay["perm"].shape[0], np.int64)
    _pruned(lay["perm"], X, cp["cp_start"], cp["cp_end"], cp["cjl"], cp["bbj"], cp["r2"], out)
    return int(out.sum()) * lay["cj"]


def pair_counts(lay, cp):
    """(pairs computed with the dummy i-slots skipped, pairs of the whole i-clusters CI x CJ per
    cluster pair, cluster pairs)."""
    cj, perm = lay["cj"], lay["perm"]
    real = (perm[:lay["nsf"]] >= 0).reshape(-1, CI).sum(axis=1)
    per = cp["cp_end"] - cp["cp_start"]
    return int((real * per).sum() * cj), int(per.sum() * CI * cj), int(per.sum())
