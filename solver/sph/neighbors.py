"""Neighbour search: cell-linked list by counting sort, then a Verlet neighbour list.

The list holds, for every fluid particle i, the indices j of all particles (fluid and ghost, in the
combined arrays) with |r_i - r_j| < cutoff, j != i.  cutoff = 2h + skin, so the same list can be
reused over several RK stages and steps until some particle has moved more than skin/2
(docs/model.md §6.1).  Two layouts: CSR (``build_neighbour_list_split``: a count pass, then a
fill pass; the cuda backend's) and slots (``build_neighbour_slots``: one fill pass into slots
sized from the previous build; the cpu backend's), with the same neighbours in the same order.
Every pass is parallel over i in gather form (each i writes only its own slots).  The pair loops
use a second, inner list with a smaller skin, compacted from this one (``compact_neighbour_list``,
``compact_neighbour_slots``): fewer pairs per stage, and cheap to refresh.
"""
import math

import numba as nb
import numpy as np

from solver.sph.records import Candidates, Slots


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


# Cells per cut-off along each axis: the cell edge is >= cutoff / CELL_SPLIT and particle i's
# candidates are the (2 CELL_SPLIT + 1)^2 columns of cells around its own, each cut to the cells
# the sphere of radius cutoff around i reaches (scan_row).  Measured on a swirling N = 14 state
# (benchmarks/list_build.py; docs/performance.md, "A swirling step"): 1481 candidates per particle
# in the whole 27 cells, 983 in the cut columns with 1, 483 with 2; the build 0.70-0.81x the
# whole-cell scan's time with 1, 0.58-0.63x with 2.  1 is the default: its list is the whole-cell
# scan's element by element, so every result is bitwise unchanged; 2 orders the neighbours by the
# finer columns, which moves float32 results by round-off (the cuda-vs-cpu float32 test's E_diss
# from 6.1e-6 to 1.04e-5 of its scale, against that test's 1e-5).
CELL_SPLIT = 1


def list_cell_grid(cutoff, lo, hi, split=CELL_SPLIT):
    """The cell grid of the neighbour-list builds (cell_grid with cells of edge >= cutoff/split)."""
    return cell_grid(cutoff / split, lo, hi)


@nb.njit(cache=True, inline="always")
def count_or_fill_row(i, cand, start, n_fluid, idx, fill_pass):
    """Neighbours of fluid particle i.  Count pass: returns (all, fluid) neighbour counts; fill
    pass: writes them to idx[start[i]:], the fluid ones (j < nf) first, the ghosts after them
    from start[i] + n_fluid[i] on (returns the numbers found, fluid and ghost).  The cell grid
    of ``cand`` (records.Candidates) has cells of edge >= cutoff / split (list_cell_grid)."""
    if fill_pass:
        f0, g0 = start[i], start[i] + n_fluid[i]
        return fill_slots_row(i, cand, f0, g0, g0, start[i + 1], idx)
    return scan_row(i, cand, 0, 0, 0, 0, idx, False)


@nb.njit(cache=True, inline="always")
def fill_slots_row(i, cand, f0, f_end, g0, g_end, idx):
    """Fill pass of particle i into its slots: the fluid neighbours from idx[f0] on, the ghosts
    from idx[g0] on, each written only below f_end / g_end (a slot may be too small: the caller
    checks); returns the numbers (fluid, ghost) found."""
    return scan_row(i, cand, f0, f_end, g0, g_end, idx, True)


@nb.njit(cache=True, inline="always")
def _axis_gap(x, a, lo, edge, n):
    """Distance from coordinate x to the slab of cell a (edge ``edge`` from lo) along one axis,
    less a round-off margin; the grid's edge cells reach to infinity outward, as the clamping of
    cell_row puts every particle beyond the grid into them."""
    c0 = lo + a * edge
    g = 0.0
    if x < c0 and a > 0:
        g = c0 - x
    elif x > c0 + edge and a < n - 1:
        g = x - (c0 + edge)
    return max(g - 1e-9 * edge, 0.0)


@nb.njit(cache=True, inline="always")
def _cell_of(z, lo, inv, n):
    c = int(math.floor((z - lo) * inv))
    return min(max(c, 0), n - 1)


@nb.njit(cache=True, inline="always")
def column_span(xi, yi, zi, ax, ay, gx2, yz, cell_start):
    """[s0, s1): the cell-sorted rows of column (ax, ay) that the sphere of radius sqrt(cut2)
    around (xi, yi, zi) can reach, gx2 being the squared x-gap of column ax (_axis_gap): the
    column's cells from z - h_z to z + h_z, h_z = sqrt(cut2 - gap_xy^2) (the sphere's half-height
    over the column's nearest point, plus a round-off margin); empty (s0 = s1) when the column's
    slab lies beyond the sphere.  Along z the cells of a column are adjacent in the sorted order,
    so the span is one contiguous range.  ``yz``: the grid's y and z axes and the cut-off as
    scalars, (lo_y, 1/edge_y, n_y, lo_z, 1/edge_z, n_z, cut2) (_axes_yz); ``cell_start``: the
    start of each cell in the sorted order."""
    lo_y, inv_y, n_y, lo_z, inv_z, n_z, cut2 = yz
    gy = _axis_gap(yi, ay, lo_y, 1.0 / inv_y, n_y)
    g2 = gx2 + gy * gy
    if g2 >= cut2:
        return 0, 0
    hz = math.sqrt(cut2 - g2) * (1.0 + 1e-9) + 1e-9 / inv_z
    z0 = _cell_of(zi - hz, lo_z, inv_z, n_z)
    z1 = _cell_of(zi + hz, lo_z, inv_z, n_z)
    col = (ax * n_y + ay) * n_z
    return cell_start[col + z0], cell_start[col + z1 + 1]


@nb.njit(cache=True, inline="always")
def _axes_yz(cand):
    """column_span's scalars of the grid of ``cand`` (records.Candidates): read once per row,
    so that the scan of a row's columns takes no array out of the record."""
    return (cand.lo[1], cand.inv_cell[1], cand.ncell[1], cand.lo[2], cand.inv_cell[2],
            cand.ncell[2], cand.cut2)


@nb.njit(cache=True, inline="always")
def scan_row(i, cand, f0, f_end, g0, g_end, idx, fill_pass):
    """The candidate scan of count_or_fill_row and fill_slots_row.

    The candidates of i are the columns of cells within ``split`` cells of its own in x and y,
    each cut to the cells the cut-off sphere reaches over it (column_span): contiguous ranges of
    the cell-sorted positions ``ps`` (streamed, not gathered).  The neighbours come in column order (x, then y), by cell along z, and by
    index within a cell; columns and cells that cannot hold a neighbour are skipped, so the
    order of those found is that of the full scan.  (A branch-free fill, writing every
    candidate, measured 3x slower than this.)
    """
    pos, ps, order, nf, cc, ncell = cand.pos, cand.ps, cand.order, cand.nf, cand.cc, cand.ncell
    lo, inv_cell, split, cut2 = cand.lo, cand.inv_cell, cand.split, cand.cut2
    yz, cell_start = _axes_yz(cand), cand.cell_start
    xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
    kf, kg = f0, g0
    cnt = cf = 0
    for ax in range(max(cc[i, 0] - split, 0), min(cc[i, 0] + split + 1, ncell[0])):
        gx = _axis_gap(xi, ax, lo[0], 1.0 / inv_cell[0], ncell[0])
        if gx * gx >= cut2:
            continue
        for ay in range(max(cc[i, 1] - split, 0), min(cc[i, 1] + split + 1, ncell[1])):
            s0, s1 = column_span(xi, yi, zi, ax, ay, gx * gx, yz, cell_start)
            for s in range(s0, s1):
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
                            if kf < f_end:
                                idx[kf] = j
                            kf += 1
                        else:
                            if kg < g_end:
                                idx[kg] = j
                            kg += 1
    if not fill_pass:  # i is its own candidate (distance 0) and is fluid
        return cnt - 1, cf - 1
    return kf - f0, kg - g0


@nb.njit(cache=True, parallel=True)
def _count_or_fill(cand, start, n_fluid, idx, fill_pass):
    """count_or_fill_row for every fluid particle; the counts of the count pass."""
    nf = cand.nf
    counts = np.zeros(nf, dtype=np.int64)
    fluid = np.zeros(nf, dtype=np.int64)
    for i in nb.prange(nf):
        c, f = count_or_fill_row(i, cand, start, n_fluid, idx, fill_pass)
        if not fill_pass:
            counts[i] = c
            fluid[i] = f
    return counts, fluid


# The buffered fill (_fill_slots): particles per block of the parallel loop, and the candidates a
# block's buffer holds by default (a particle with more is scanned by the branching fill instead;
# the paper's tank has about 1,000 per particle at most resolutions, as the cells scale with 2h).
FILL_BLOCK = 64
FILL_BUFFER = 4096


@nb.njit(cache=True, inline="always")
def buffered_scan_row(i, cand, buf):
    """Particle i's neighbours (fluid and ghosts, in scan_row's order) into buf[:n]; returns n,
    or -1 when its candidates outnumber the buffer.  Every candidate is written and the count
    advanced by the test (no branch on it: the test's outcome is a coin toss for the branch
    predictor, and most candidates fail it)."""
    pos, ps, order, cc, ncell = cand.pos, cand.ps, cand.order, cand.cc, cand.ncell
    lo, inv_cell, split, cut2 = cand.lo, cand.inv_cell, cand.split, cand.cut2
    yz, cell_start = _axes_yz(cand), cand.cell_start
    xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
    n = 0
    cap = buf.shape[0]
    for ax in range(max(cc[i, 0] - split, 0), min(cc[i, 0] + split + 1, ncell[0])):
        gx = _axis_gap(xi, ax, lo[0], 1.0 / inv_cell[0], ncell[0])
        if gx * gx >= cut2:
            continue
        for ay in range(max(cc[i, 1] - split, 0), min(cc[i, 1] + split + 1, ncell[1])):
            s0, s1 = column_span(xi, yi, zi, ax, ay, gx * gx, yz, cell_start)
            if n + (s1 - s0) > cap:
                return -1
            for s in range(s0, s1):
                dx = xi - ps[s, 0]
                dy = yi - ps[s, 1]
                dz = zi - ps[s, 2]
                j = order[s]
                buf[n] = j
                n += (dx * dx + dy * dy + dz * dz < cut2) & (j != i)
    return n


@nb.njit(cache=True, parallel=True)
def _fill_slots(cand, start, gstart, idx, n_fluid, n_ghost, buf_size):
    """fill_slots_row for every fluid particle: its fluid neighbours into [start[i], gstart[i]),
    its ghosts into [gstart[i], start[i + 1]); the numbers found into n_fluid, n_ghost.  Through a
    buffer per block of FILL_BLOCK particles (buffered_scan_row), the neighbours then dealt into
    the fluid and ghost slots in order: the same list as fill_slots_row's."""
    nf = cand.nf
    nblocks = (nf + FILL_BLOCK - 1) // FILL_BLOCK
    for b in nb.prange(nblocks):
        buf = np.empty(buf_size, np.int32)
        for i in range(b * FILL_BLOCK, min(nf, (b + 1) * FILL_BLOCK)):
            n = buffered_scan_row(i, cand, buf)
            if n < 0:
                f, g = fill_slots_row(i, cand, start[i], gstart[i], gstart[i], start[i + 1], idx)
            else:
                kf, kg = start[i], gstart[i]
                f_end, g_end = gstart[i], start[i + 1]
                for k in range(n):
                    j = buf[k]
                    if j < nf:
                        if kf < f_end:
                            idx[kf] = j
                        kf += 1
                    else:
                        if kg < g_end:
                            idx[kg] = j
                        kg += 1
                f, g = kf - start[i], kg - gstart[i]
            n_fluid[i] = f
            n_ghost[i] = g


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
    start, _, gstart, _, idx = build_neighbour_slots(pos, nf, cutoff, lo, hi)  # exact slots: CSR
    return start, idx, gstart


# How often the one-pass build found a slot too small and filled again (per process; read by
# benchmarks/bench.py --profile): "builds" counts the calls given a capacity, "refills" the
# second fills among them.
SLOT_STATS = {"builds": 0, "refills": 0}


def build_neighbour_slots(pos, nf, cutoff, lo, hi, capacity=None, split=CELL_SPLIT,
                          fill_buffer=FILL_BUFFER):
    """The neighbour list of build_neighbour_list_split in slots: particle i's fluid neighbours
    in idx[start[i]:fend[i]], its ghosts in idx[gstart[i]:gend[i]], in the same order as there.

    ``capacity`` = (fluid, ghost) slot sizes per particle, e.g. the previous build's counts with a
    margin (``slot_capacity``): then one pass over the candidates fills the list, where the
    CSR build needs two (count, then fill), and a sloshing run rebuilds every few steps.  Without
    it, or when a slot proves too small, the list is filled again into slots of the exact counts
    (then the layout is the CSR one: fend = gstart, gend = start[1:]).  ``split``: cells per
    cut-off (CELL_SPLIT); ``fill_buffer``: the candidates a particle may have for the buffered
    fill (more: the branching fill).  Returns records.Slots (start, fend, gstart, gend, idx).
    """
    lo, ncell, inv_cell = list_cell_grid(cutoff, lo, hi, split)
    cc = _cell_coords(pos, lo, inv_cell, ncell)
    cell_start, order = _counting_sort(cc, ncell)
    ps = _sorted_positions(pos, order)
    cand = Candidates(pos, ps, order, nf, cc, ncell, cell_start, lo, inv_cell, split,
                      cutoff * cutoff)
    if capacity is None:
        dummy_idx = np.empty(0, dtype=np.int32)
        dummy_start = np.zeros(nf + 1, dtype=np.int64)
        counts, fluid = _count_or_fill(cand, dummy_start, dummy_start, dummy_idx, False)
        capacity = (fluid, counts - fluid)
    else:
        SLOT_STATS["builds"] += 1
    n_fluid = np.empty(nf, dtype=np.int64)
    n_ghost = np.empty(nf, dtype=np.int64)
    while True:
        cap_f, cap_g = capacity
        start = np.zeros(nf + 1, dtype=np.int64)
        np.cumsum(cap_f + cap_g, out=start[1:])
        gstart = start[:-1] + cap_f
        idx = np.empty(start[-1], dtype=np.int32)
        _fill_slots(cand, start, gstart, idx, n_fluid, n_ghost, fill_buffer)
        if np.all(n_fluid <= cap_f) and np.all(n_ghost <= cap_g):
            return Slots(start, start[:-1] + n_fluid, gstart, gstart + n_ghost, idx)
        capacity = (n_fluid.copy(), n_ghost.copy())  # a slot was too small: exact sizes
        SLOT_STATS["refills"] += 1


def slot_capacity(fend, start, gend, gstart):
    """Slot sizes for the next build from this build's counts: n + 4 + n/8 each, room for the
    neighbours a particle gains before the next rebuild (a particle moves at most half the skin
    in between)."""
    nfl = fend - start[:-1]
    ngh = gend - gstart
    return nfl + 4 + nfl // 8, ngh + 4 + ngh // 8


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
    """The inner-list slots of particle i from the CSR list (compact_neighbour_list's body)."""
    c = _keep_within(i, start[i], gstart[i], start[i], idx, pos, cut2, cidx)
    cgstart[i] = c
    cend[i] = _keep_within(i, gstart[i], start[i + 1], c, idx, pos, cut2, cidx)


@nb.njit(cache=True, inline="always")
def compact_slots_row(i, slots, pos, cut2, cidx, cgstart, cend):
    """The inner list of particle i from its Verlet neighbours in ``slots`` (records.Slots): those
    closer than sqrt(cut2), in order, into cidx from slots.start[i] on, the fluid ones in
    cidx[start[i]:cgstart[i]], the ghosts in cidx[cgstart[i]:cend[i]]."""
    c = _keep_within(i, slots.start[i], slots.fend[i], slots.start[i], slots.idx, pos, cut2, cidx)
    cgstart[i] = c
    cend[i] = _keep_within(i, slots.gstart[i], slots.gend[i], c, slots.idx, pos, cut2, cidx)


@nb.njit(cache=True, inline="always")
def _keep_within(i, k0, k1, c, idx, pos, cut2, cidx):
    """Copy the j of idx[k0:k1] closer to i than sqrt(cut2) to cidx from c on; the next free c.
    Every j is written and c advanced by the test (no branch on it); c never passes k, so the
    writes stay in i's own slots."""
    xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
    for k in range(k0, k1):
        j = idx[k]
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        dz = zi - pos[j, 2]
        cidx[c] = j
        c += dx * dx + dy * dy + dz * dz < cut2
    return c


@nb.njit(cache=True, parallel=True)
def compact_neighbour_list(nf, start, gstart, idx, pos, cut2, cidx, cgstart, cend):
    """The inner list: the pairs of the Verlet list (start, gstart, idx) closer than sqrt(cut2),
    in the same slots and order, fluid ones in cidx[start[i]:cgstart[i]], ghosts in
    cidx[cgstart[i]:cend[i]].  The pair loops run over it; it is rebuilt from the Verlet list
    (a pass over the list, ~10x cheaper than a cell-list build) whenever a particle has moved
    half the inner skin (Solver.rates)."""
    for i in nb.prange(nf):
        compact_row(i, start, gstart, idx, pos, cut2, cidx, cgstart, cend)


@nb.njit(cache=True, parallel=True)
def compact_neighbour_slots(nf, slots, pos, cut2, cidx, cgstart, cend):
    """compact_neighbour_list for the slot list of build_neighbour_slots (records.Slots)."""
    for i in nb.prange(nf):
        compact_slots_row(i, slots, pos, cut2, cidx, cgstart, cend)
