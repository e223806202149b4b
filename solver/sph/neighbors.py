"""Neighbour search: cell-linked list by counting sort, then a CSR (Verlet) neighbour list.

The list holds, for every fluid particle i, the indices j of all particles (fluid and ghost, in the
combined arrays) with |r_i - r_j| < cutoff, j != i.  cutoff = 2h + skin, so the same list can be
reused over several RK stages and steps until some particle has moved more than skin/2
(docs/model.md §6.1).  Both passes are parallel over i in gather form (each i writes only its own slots).
The pair loops use a second, inner list with a smaller skin, compacted from this one
(``compact_neighbour_list``): fewer pairs per stage, and cheap to refresh.
"""
import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def cell_row(p, pos, lo, inv_cell, ncell, cc):
    """Cell coordinates of particle p (clamped to the grid) into cc[p]."""
    for a in range(3):
        c = int(math.floor((pos[p, a] - lo[a]) * inv_cell[a]))
        if c < 0:
            c = 0
        elif c >= ncell[a]:
            c = ncell[a] - 1
        cc[p, a] = c


@nb.njit(cache=True, inline="always")
def cell_index(p, cc, ncell):
    """Flat index of particle p's cell (x-major, z fastest: a column of cells is contiguous)."""
    return (cc[p, 0] * ncell[1] + cc[p, 1]) * ncell[2] + cc[p, 2]


@nb.njit(cache=True)
def _cell_coords(pos, lo, inv_cell, ncell):
    n = pos.shape[0]
    cc = np.empty((n, 3), dtype=np.int64)
    for p in range(n):
        cell_row(p, pos, lo, inv_cell, ncell, cc)
    return cc


@nb.njit(cache=True)
def _counting_sort(cc, ncell):
    """(cell_start, order): the particles sorted by cell, in index order within a cell."""
    n = cc.shape[0]
    ncells = ncell[0] * ncell[1] * ncell[2]
    cell_of = np.empty(n, dtype=np.int64)
    cell_start = np.zeros(ncells + 1, dtype=np.int64)
    for p in range(n):
        c = cell_index(p, cc, ncell)
        cell_of[p] = c
        cell_start[c + 1] += 1
    for c in range(ncells):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for p in range(n):
        c = cell_of[p]
        order[fill[c]] = p
        fill[c] += 1
    return cell_start, order


@nb.njit(cache=True, parallel=True)
def _sorted_positions(pos, order):
    ps = np.empty((order.shape[0], 3))
    for s in nb.prange(order.shape[0]):
        p = order[s]
        ps[s, 0], ps[s, 1], ps[s, 2] = pos[p, 0], pos[p, 1], pos[p, 2]
    return ps


@nb.njit(cache=True, inline="always")
def count_or_fill_row(i, pos, ps, order, nf, cc, ncell, cell_start, cut2, start, n_fluid, idx,
                      fill_pass):
    """Neighbours of fluid particle i.  Count pass: returns (all, fluid) neighbour counts; fill
    pass: writes them to idx[start[i]:], the fluid ones (j < nf) first, the ghosts after them
    from start[i] + n_fluid[i] on (returns zeros).

    The candidates of i are the 3 x 3 columns of cells around it; along z the three cells of a
    column are adjacent in the sorted order, so each column is one contiguous range of the
    cell-sorted positions ``ps`` (streamed, not gathered): 2x faster than reading pos[order[s]]
    cell by cell, which matters because a sloshing run rebuilds the list every few
    steps.  (A branch-free fill, writing every candidate, measured 3x slower than this.)
    """
    xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
    kf = start[i] if fill_pass else 0
    kg = start[i] + n_fluid[i] if fill_pass else 0
    cnt = cf = 0
    z0 = max(cc[i, 2] - 1, 0)
    z1 = min(cc[i, 2] + 1, ncell[2] - 1)
    for ax in range(max(cc[i, 0] - 1, 0), min(cc[i, 0] + 2, ncell[0])):
        for ay in range(max(cc[i, 1] - 1, 0), min(cc[i, 1] + 2, ncell[1])):
            col = (ax * ncell[1] + ay) * ncell[2]
            for s in range(cell_start[col + z0], cell_start[col + z1 + 1]):
                dx = xi - ps[s, 0]
                dy = yi - ps[s, 1]
                dz = zi - ps[s, 2]
                if not fill_pass:  # branch-free count (i itself is counted, see below)
                    inside = 1 if dx * dx + dy * dy + dz * dz < cut2 else 0
                    cnt += inside
                    cf += inside if order[s] < nf else 0
                elif dx * dx + dy * dy + dz * dz < cut2:
                    j = order[s]
                    if j != i:
                        if j < nf:
                            idx[kf] = j
                            kf += 1
                        else:
                            idx[kg] = j
                            kg += 1
    if not fill_pass:  # i is its own candidate (distance 0) and is fluid
        return cnt - 1, cf - 1
    return 0, 0


@nb.njit(cache=True, parallel=True)
def _count_or_fill(pos, ps, order, nf, cc, ncell, cell_start, cut2, start, n_fluid, idx, fill_pass):
    """count_or_fill_row for every fluid particle; the counts of the count pass."""
    counts = np.zeros(nf, dtype=np.int64)
    fluid = np.zeros(nf, dtype=np.int64)
    for i in nb.prange(nf):
        c, f = count_or_fill_row(i, pos, ps, order, nf, cc, ncell, cell_start, cut2, start,
                                 n_fluid, idx, fill_pass)
        if not fill_pass:
            counts[i] = c
            fluid[i] = f
    return counts, fluid


def cell_grid(cutoff, lo, hi):
    """(lo, ncell, inv_cell) of the cell grid over the box [lo, hi]: cells of edge >= cutoff."""
    lo = np.asarray(lo, dtype=np.float64)
    span = np.asarray(hi, dtype=np.float64) - lo
    ncell = np.maximum(1, np.floor(span / cutoff)).astype(np.int64)
    inv_cell = ncell / span  # cell edge span/ncell >= cutoff along every axis
    return lo, ncell, inv_cell


def build_neighbour_list_split(pos, nf, cutoff, lo, hi):
    """CSR neighbour list of the first ``nf`` particles of ``pos`` among all of ``pos``.

    pos: (n, 3) float64 positions (fluid first, then ghosts); lo, hi: bounding box corners.
    Returns (start, idx, ghost_start): neighbours of i are idx[start[i]:start[i+1]] (int32), the
    fluid ones first, the ghosts from ghost_start[i] on (the pair loops treat the two apart).
    """
    lo, ncell, inv_cell = cell_grid(cutoff, lo, hi)
    cc = _cell_coords(pos, lo, inv_cell, ncell)
    cell_start, order = _counting_sort(cc, ncell)
    ps = _sorted_positions(pos, order)
    dummy_idx = np.empty(0, dtype=np.int32)
    dummy_start = np.zeros(nf + 1, dtype=np.int64)
    counts, fluid = _count_or_fill(pos, ps, order, nf, cc, ncell, cell_start, cutoff * cutoff,
                                   dummy_start, dummy_start, dummy_idx, False)
    start = np.zeros(nf + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    idx = np.empty(start[-1], dtype=np.int32)
    _count_or_fill(pos, ps, order, nf, cc, ncell, cell_start, cutoff * cutoff, start, fluid, idx, True)
    return start, idx, start[:-1] + fluid


def brute_force_neighbours(pos, nf, cutoff):
    """Reference O(n^2) search (tests only): list of sorted neighbour arrays."""
    out = []
    for i in range(nf):
        d2 = np.sum((pos - pos[i]) ** 2, axis=1)
        nb_ = np.nonzero(d2 < cutoff * cutoff)[0]
        out.append(nb_[nb_ != i])
    return out


@nb.njit(cache=True, inline="always")
def compact_row(i, start, gstart, idx, pos, cut2, cidx, cgstart, cend):
    """The inner-list slots of particle i (compact_neighbour_list's body)."""
    xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
    c = start[i]
    for k in range(start[i], start[i + 1]):
        if k == gstart[i]:
            cgstart[i] = c
        j = idx[k]
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        dz = zi - pos[j, 2]
        if dx * dx + dy * dy + dz * dz < cut2:
            cidx[c] = j
            c += 1
    if gstart[i] == start[i + 1]:
        cgstart[i] = c
    cend[i] = c


@nb.njit(cache=True, parallel=True)
def compact_neighbour_list(nf, start, gstart, idx, pos, cut2, cidx, cgstart, cend):
    """The inner list: the pairs of the Verlet list (start, gstart, idx) closer than sqrt(cut2),
    in the same slots and order, fluid ones in cidx[start[i]:cgstart[i]], ghosts in
    cidx[cgstart[i]:cend[i]].  The pair loops run over it; it is rebuilt from the Verlet list
    (a pass over the list, ~10x cheaper than a cell-list build) whenever a particle has moved
    half the inner skin (Solver.rates)."""
    for i in nb.prange(nf):
        compact_row(i, start, gstart, idx, pos, cut2, cidx, cgstart, cend)
