"""The Verlet-list build on a swirling state, per cell split (solver.sph.neighbors.CELL_SPLIT).

    python benchmarks/list_build.py STATE.h5 --at SECONDS [--resolution N] [--splits 1 2 3]
        [--threads 2] [--calls 30] [--json FILE]

The state: ``STATE.h5`` refined at ``--at`` to ``--resolution`` and run 0.1 period (as
benchmarks/swirl_profile.py), then the rows of its last stage (fluid and ghosts).  For every
split: the list built from them (one pass into the slots of the previous build, as the cpu backend
does), checked to hold, for every particle, the same neighbours as the split-1 list; the
candidates scanned per fluid particle; and, interleaved over ``--calls`` rounds, the median time
of the build and of the inner-list refresh from it.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numba
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import swirl_profile  # noqa: E402
from solver.sph import neighbors as nbm  # noqa: E402
from solver.sph.records import Candidates  # noqa: E402


@numba.njit(parallel=True)
def _candidates(cand):
    """Candidates scanned per fluid particle (the same column and cell cuts as scan_row)."""
    pos, nf, cc, ncell = cand.pos, cand.nf, cand.cc, cand.ncell
    lo, inv_cell, split, cut2 = cand.lo, cand.inv_cell, cand.split, cand.cut2
    out = np.zeros(nf, np.int64)
    for i in numba.prange(nf):
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        n = 0
        for ax in range(max(cc[i, 0] - split, 0), min(cc[i, 0] + split + 1, ncell[0])):
            gx = nbm._axis_gap(xi, ax, lo[0], 1.0 / inv_cell[0], ncell[0])
            if gx * gx >= cut2:
                continue
            for ay in range(max(cc[i, 1] - split, 0), min(cc[i, 1] + split + 1, ncell[1])):
                s0, s1 = nbm.column_span(xi, yi, zi, ax, ay, gx * gx, nbm._axes_yz(cand),
                                         cand.cell_start)
                n += s1 - s0
        out[i] = n
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("state")
    ap.add_argument("--at", type=float, required=True)
    ap.add_argument("--resolution", type=int, default=None)
    ap.add_argument("--splits", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--calls", type=int, default=30)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    from solver.runtime.simulation import run_case
    from solver.runtime.threads import decide
    print("threads:", decide(args.threads))
    numba.set_num_threads(args.threads)
    case = swirl_profile.flow_case(args.state, args.at, args.resolution, 0.1)
    with open(os.devnull, "w") as quiet:
        r = run_case(case, log_stream=quiet, threads=args.threads)
    be = r["solver"].backend
    rows, nf, reach = be.pos_all, be.nf, be.disc.reach
    lo, hi = -reach * np.ones(3), be.bounds + reach
    cut = be.disc.inner_cut
    print(f"state: {args.state} at {args.at} s -> N = {case.resolution}, 0.1 T on: {nf} fluid "
          f"rows, {rows.shape[0] - nf} ghosts; reach {reach * 1e3:.2f} mm; load "
          f"{os.getloadavg()[0]:.2f}")
    lists, caps, res = {}, {}, {}
    for sp in args.splits:
        start, fend, gstart, gend, idx = nbm.build_neighbour_slots(rows, nf, reach, lo, hi,
                                                                   split=sp)
        caps[sp] = nbm.slot_capacity(fend, start, gend, gstart)
        lists[sp] = (start, fend, gstart, gend, idx)
        glo, ncell, inv = nbm.list_cell_grid(reach, lo, hi, sp)
        cc = nbm._cell_coords(rows, glo, inv, ncell)
        cs, order = nbm._counting_sort(cc, ncell)
        ps = nbm._sorted_positions(rows, order)
        cand = _candidates(Candidates(rows, ps, order, nf, cc, ncell, cs, glo, inv, sp,
                                       reach * reach))
        pairs = int((fend - start[:-1]).sum() + (gend - gstart).sum())
        res[sp] = {"cells": [int(c) for c in ncell], "candidates_per_particle":
                   float(cand.mean()), "verlet_pairs": pairs}
    base = min(args.splits)
    s0, f0, g0, e0, i0 = lists[base]
    for sp in args.splits:
        s1, f1, g1, e1, i1 = lists[sp]
        same = all(np.array_equal(np.sort(i0[s0[i]:f0[i]]), np.sort(i1[s1[i]:f1[i]])) and
                   np.array_equal(np.sort(i0[g0[i]:e0[i]]), np.sort(i1[g1[i]:e1[i]]))
                   for i in range(nf))
        res[sp]["same_neighbours_as_split_%d" % base] = bool(same)
    t = {sp: {"build": [], "inner": []} for sp in args.splits}
    cg, ce = np.empty(nf, np.int64), np.empty(nf, np.int64)
    for _ in range(args.calls):
        for sp in args.splits:
            t0 = time.perf_counter()
            slots = nbm.build_neighbour_slots(rows, nf, reach, lo, hi, caps[sp], split=sp)
            cidx = np.empty_like(slots.idx)  # as the cpu backend: the inner list in the same slots
            t1 = time.perf_counter()
            nbm.compact_neighbour_slots(nf, slots, rows, cut * cut, cidx, cg, ce)
            t2 = time.perf_counter()
            t[sp]["build"].append(t1 - t0)
            t[sp]["inner"].append(t2 - t1)
    print(f"{'split':>5} {'cells':>12} {'candidates':>11} {'Verlet pairs':>13} {'same':>5} "
          f"{'build [ms]':>10} {'inner [ms]':>10}")
    for sp in args.splits:
        d = res[sp]
        d["build_ms"] = 1e3 * statistics.median(t[sp]["build"])
        d["inner_ms"] = 1e3 * statistics.median(t[sp]["inner"])
        print(f"{sp:5d} {'x'.join(map(str, d['cells'])):>12} {d['candidates_per_particle']:11.0f} "
              f"{d['verlet_pairs']:13d} {str(d['same_neighbours_as_split_%d' % base]):>5} "
              f"{d['build_ms']:10.3f} {d['inner_ms']:10.3f}")
    print(f"load after {os.getloadavg()[0]:.2f}; threads {args.threads}, medians of {args.calls}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"args": vars(args), "splits": res}, fh, indent=1)
    return 0 if all(d["same_neighbours_as_split_%d" % base] for d in res.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
