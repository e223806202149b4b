import numpy as np

import pytest

from solver.sph.neighbors import (brute_force_neighbours, build_neighbour_list_split,
                                  build_neighbour_slots, compact_neighbour_list,
                                  compact_neighbour_slots, slot_capacity, SLOT_STATS)
from solver.sph.records import Slots


def test_neighbour_list_equals_brute_force():
    rng = np.random.default_rng(3)
    n_all, nf, cut = 3000, 2000, 0.07
    pos = rng.uniform(-0.1, 0.5, size=(n_all, 3))
    start, idx, _ = build_neighbour_list_split(pos, nf, cut, pos.min(0) - 1e-9, pos.max(0) + 1e-9)
    ref = brute_force_neighbours(pos, nf, cut)
    assert start.shape == (nf + 1,)
    for i in range(nf):
        got = np.sort(idx[start[i]:start[i + 1]])
        assert np.array_equal(got, ref[i]), i
    assert sum(len(r) for r in ref) > 10 * nf  # the test is not vacuous


def test_particles_outside_box_are_clamped_to_edge_cells():
    pos = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [-0.3, 0.0, 0.0], [1.0, 1.0, 1.0]])
    start, idx, _ = build_neighbour_list_split(pos, 3, 0.1, np.zeros(3), np.ones(3) * 0.5)
    assert sorted(idx[start[0]:start[1]]) == [1]
    assert sorted(idx[start[2]:start[3]]) == []


def test_split_list_puts_fluid_neighbours_before_ghosts():
    rng = np.random.default_rng(5)
    n_all, nf, cut = 3000, 1500, 0.08
    pos = rng.uniform(0.0, 0.5, size=(n_all, 3))
    start, idx, gstart = build_neighbour_list_split(pos, nf, cut, np.zeros(3), np.ones(3) * 0.5)
    ref = brute_force_neighbours(pos, nf, cut)
    for i in range(nf):
        fl, gh = idx[start[i]:gstart[i]], idx[gstart[i]:start[i + 1]]
        assert np.all(fl < nf) and np.all(gh >= nf), i
        assert np.array_equal(np.sort(np.concatenate([fl, gh])), ref[i]), i
    assert (gstart > start[:-1]).any() and (gstart < start[1:]).any()  # both parts occur


def test_inner_list_is_the_verlet_list_cut_at_the_inner_radius():
    """The inner list (pair loops) holds exactly the pairs within the inner cutoff, fluid first,
    in the Verlet list's order, after the particles have moved less than the skin allows."""
    rng = np.random.default_rng(7)
    n_all, nf, cut, inner = 3000, 1500, 0.08, 0.07
    pos = rng.uniform(0.0, 0.5, size=(n_all, 3))
    start, idx, gstart = build_neighbour_list_split(pos, nf, cut, np.zeros(3), np.ones(3) * 0.5)
    moved = pos + rng.uniform(-0.002, 0.002, size=pos.shape)  # < (cut - inner) / 2 per particle
    cidx = np.empty_like(idx)
    cg, ce = np.empty(nf, np.int64), np.empty(nf, np.int64)
    compact_neighbour_list(nf, start, gstart, idx, moved, inner * inner, cidx, cg, ce)
    ref = brute_force_neighbours(moved, nf, inner)
    for i in range(nf):
        fl, gh = cidx[start[i]:cg[i]], cidx[cg[i]:ce[i]]
        assert np.all(fl < nf) and np.all(gh >= nf), i
        got = np.concatenate([fl, gh])
        assert np.array_equal(np.sort(got), ref[i]), i
        verlet = idx[start[i]:start[i + 1]]
        assert np.array_equal(got, verlet[np.isin(verlet, got)]), i  # same order
    assert (ce - start[:-1]).sum() < (start[1:] - start[:-1]).sum()  # the cut removes pairs


@pytest.mark.parametrize("margin", ["from the previous build", "too small"])
def test_the_slot_list_holds_the_csr_list_in_the_same_order(margin):
    """The one-pass build into slots sized from an earlier build (the particles have moved since)
    gives every particle the CSR build's neighbours in the CSR build's order, fluid then ghosts;
    with slots too small it falls back to exact slots, which are the CSR layout itself.  The inner
    list compacted from the slots equals the one compacted from the CSR list."""
    rng = np.random.default_rng(11)
    n_all, nf, cut, inner = 3000, 1500, 0.08, 0.07
    lo, hi = np.zeros(3), np.ones(3) * 0.5
    before = rng.uniform(0.0, 0.5, size=(n_all, 3))
    pos = before + rng.uniform(-0.004, 0.004, size=before.shape)
    s0, f0, g0, e0, _ = build_neighbour_slots(before, nf, cut, lo, hi)
    cap = slot_capacity(f0, s0, e0, g0)
    if margin == "too small":
        cap = (cap[0] // 2, cap[1] // 2)
    stats = dict(SLOT_STATS)
    start, fend, gstart, gend, idx = build_neighbour_slots(pos, nf, cut, lo, hi, cap)
    assert SLOT_STATS["builds"] == stats["builds"] + 1
    assert SLOT_STATS["refills"] == stats["refills"] + (margin == "too small")
    cs, cidx_csr, cg = build_neighbour_list_split(pos, nf, cut, lo, hi)
    for i in range(nf):
        assert np.array_equal(idx[start[i]:fend[i]], cidx_csr[cs[i]:cg[i]]), i
        assert np.array_equal(idx[gstart[i]:gend[i]], cidx_csr[cg[i]:cs[i + 1]]), i
    if margin == "too small":
        assert np.array_equal(start, cs) and np.array_equal(gstart, cg)
    else:
        assert start[-1] > cs[-1]  # slots with room: a layout with gaps
    moved = pos + rng.uniform(-0.002, 0.002, size=pos.shape)
    out = [np.empty_like(idx), np.empty(nf, np.int64), np.empty(nf, np.int64)]
    ref = [np.empty_like(cidx_csr), np.empty(nf, np.int64), np.empty(nf, np.int64)]
    compact_neighbour_slots(nf, Slots(start, fend, gstart, gend, idx), moved, inner * inner, *out)
    compact_neighbour_list(nf, cs, cg, cidx_csr, moved, inner * inner, *ref)
    for i in range(nf):
        assert np.array_equal(out[0][start[i]:out[2][i]], ref[0][cs[i]:ref[2][i]]), i
        assert out[1][i] - start[i] == ref[1][i] - cs[i], i
    assert (out[2] - start[:-1]).sum() > 10 * nf


@pytest.mark.parametrize("split", [1, 2, 3])
def test_every_cell_split_and_both_fills_find_exactly_the_neighbours_within_the_cutoff(split):
    """The candidate scan cut to the columns and cells the cut-off sphere reaches (any cells per
    cut-off), with the buffered fill and with the branching fill it falls back to (a buffer of
    one candidate forces it for every particle), finds every pair within the cut-off and no other,
    particles beyond the grid (clamped into its edge cells) and pairs at nearly the cut-off
    included; both fills give the same order, and with one cell per cut-off that order is the
    whole 27-cell scan's: fluid by x, y columns, then z cells, then index."""
    rng = np.random.default_rng(5 + split)
    n_all, nf, cut = 2500, 1500, 0.07
    lo, hi = np.zeros(3), np.ones(3) * 0.4
    pos = rng.uniform(-0.03, 0.43, size=(n_all, 3))  # some beyond the grid on every side
    pos[1] = pos[0] + np.array([cut * (1 - 1e-12), 0.0, 0.0])  # a pair just inside the cut-off
    pos[2] = pos[0] + np.array([0.0, cut * (1 + 1e-12), 0.0])  # and one just outside
    ref = brute_force_neighbours(pos, nf, cut)
    buffered = build_neighbour_slots(pos, nf, cut, lo, hi, split=split)
    branching = build_neighbour_slots(pos, nf, cut, lo, hi, split=split, fill_buffer=1)
    whole = [None] * nf
    if split == 1:  # the 27 whole cells, in the scan's order (the solver's lists before the cut)
        from solver.sph.neighbors import cell_grid
        glo, ncell, inv = cell_grid(cut, lo, hi)
        cc = np.clip(np.floor((pos - glo) * inv).astype(int), 0, ncell - 1)
        flat = (cc[:, 0] * ncell[1] + cc[:, 1]) * ncell[2] + cc[:, 2]
        for i in range(nf):
            cand = [j for ax in range(cc[i, 0] - 1, cc[i, 0] + 2)
                    for ay in range(cc[i, 1] - 1, cc[i, 1] + 2)
                    for c in sorted(set((ax * ncell[1] + ay) * ncell[2]
                                        + np.clip(cc[i, 2] + np.arange(-1, 2), 0, ncell[2] - 1)))
                    if 0 <= ax < ncell[0] and 0 <= ay < ncell[1]
                    for j in np.nonzero(flat == c)[0]
                    if j != i and np.sum((pos[j] - pos[i]) ** 2) < cut * cut]
            whole[i] = [j for j in cand if j < nf] + [j for j in cand if j >= nf]
    for i in range(nf):
        s, f, g, e, idx = buffered
        got = np.concatenate([idx[s[i]:f[i]], idx[g[i]:e[i]]])
        assert np.array_equal(np.sort(got), ref[i]), i
        assert np.all(idx[s[i]:f[i]] < nf) and np.all(idx[g[i]:e[i]] >= nf), i
        s2, f2, g2, e2, idx2 = branching
        assert np.array_equal(got, np.concatenate([idx2[s2[i]:f2[i]], idx2[g2[i]:e2[i]]])), i
        if whole[i] is not None:
            assert np.array_equal(got, whole[i]), i
    assert 1 in ref[0] and 2 not in ref[0]
    assert sum(len(r) for r in ref) > 10 * nf


def test_the_inner_list_refresh_keeps_exactly_the_pairs_within_its_cut():
    """The branch-free compaction (every candidate written, the end advanced by the test) keeps,
    for every particle, exactly its Verlet neighbours within the inner cut, in their order, and
    writes nothing outside the particle's own slots."""
    rng = np.random.default_rng(21)
    n_all, nf, cut, inner = 2000, 1200, 0.08, 0.06
    lo, hi = np.zeros(3), np.ones(3) * 0.4
    pos = rng.uniform(0.0, 0.4, size=(n_all, 3))
    start, fend, gstart, gend, idx = build_neighbour_slots(
        pos, nf, cut, lo, hi, slot_capacity(*_exact(pos, nf, cut, lo, hi)))
    cidx = np.full_like(idx, -7)
    cg, ce = np.empty(nf, np.int64), np.empty(nf, np.int64)
    compact_neighbour_slots(nf, Slots(start, fend, gstart, gend, idx), pos, inner * inner, cidx, cg,
                            ce)
    for i in range(nf):
        for k0, k1, c0, c1 in ((start[i], fend[i], start[i], cg[i]), (gstart[i], gend[i], cg[i],
                                                                     ce[i])):
            verlet = idx[k0:k1]
            keep = verlet[np.sum((pos[verlet] - pos[i]) ** 2, axis=1) < inner * inner]
            assert np.array_equal(cidx[c0:c1], keep), i
        assert ce[i] <= gend[i]
        assert np.all(cidx[gend[i]:start[i + 1]] == -7), i  # the slot's unused tail: untouched
    assert (start[1:] - gend).sum() > 0  # slots with room: the last check is not vacuous


def _exact(pos, nf, cut, lo, hi):
    s, f, g, e, _ = build_neighbour_slots(pos, nf, cut, lo, hi)
    return f, s, e, g
