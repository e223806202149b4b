import numpy as np

import pytest

from solver.sph.neighbors import (brute_force_neighbours, build_neighbour_list_split,
                                  build_neighbour_slots, compact_neighbour_list,
                                  compact_neighbour_slots, slot_capacity, SLOT_STATS)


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
    compact_neighbour_slots(nf, start, fend, gstart, gend, idx, moved, inner * inner, *out)
    compact_neighbour_list(nf, cs, cg, cidx_csr, moved, inner * inner, *ref)
    for i in range(nf):
        assert np.array_equal(out[0][start[i]:out[2][i]], ref[0][cs[i]:ref[2][i]]), i
        assert out[1][i] - start[i] == ref[1][i] - cs[i], i
    assert (out[2] - start[:-1]).sum() > 10 * nf
