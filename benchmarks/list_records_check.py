"""The neighbour-list builds with records (records.Candidates, records.Slots) against the
positional form they replaced: the same lists, and the time of each, interleaved in one process.

    python benchmarks/list_records_check.py [--old-commit 5ad73a3] [--N 10] [--run 0.3]
        [--threads 1 2] [--calls 100] [--json FILE]

The positional form is solver/sph/neighbors.py of ``--old-commit`` (read from git, imported
beside the current one). The state: the paper's tank, water, ``--run`` seconds from the lattice
with a one-period ramp (records_check.capture), its fluid and ghost rows. Timed, call by call in
alternating order: the one-pass build into slots sized from the previous build (the cpu
backend's rebuild) and the inner-list refresh from it. Nothing else should run on the machine.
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

from records_check import capture, load_positional  # noqa: E402
from solver.sph import neighbors as new  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old-commit", default="5ad73a3")
    ap.add_argument("--N", type=int, default=10)
    ap.add_argument("--run", type=float, default=0.3)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--calls", type=int, default=100)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    old = load_positional(args.old_commit, "solver/sph/neighbors.py", "neighbors_positional")
    be, _, _ = capture(args.N, args.run)
    rows, nf, reach = be.pos_all, be.nf, be.disc.reach
    lo, hi = -reach * np.ones(3), be.bounds + reach
    cut2 = be.disc.inner_cut ** 2
    cap = be._capacity
    out = {m: (np.empty(nf, np.int64), np.empty(nf, np.int64)) for m in ("old", "new")}

    def build_old():
        return old.build_neighbour_slots(rows, nf, reach, lo, hi, cap)

    def build_new():
        return new.build_neighbour_slots(rows, nf, reach, lo, hi, cap)

    def inner_old(s, cidx):
        old.compact_neighbour_slots(nf, *s, rows, cut2, cidx, *out["old"])

    def inner_new(s, cidx):
        new.compact_neighbour_slots(nf, s, rows, cut2, cidx, *out["new"])

    so, sn = build_old(), build_new()
    co, cn = np.empty_like(so[4]), np.empty_like(sn.idx)
    inner_old(so, co)
    inner_new(sn, cn)
    # the slots' gaps hold nothing written: compare what the builds wrote
    same = (all(np.array_equal(a, b) for a, b in zip(so[:4], sn[:4]))
            and all(np.array_equal(a, b) for a, b in zip(out["old"], out["new"]))
            and all(np.array_equal(so[4][sn.start[i]:sn.fend[i]], sn.idx[sn.start[i]:sn.fend[i]])
                    and np.array_equal(so[4][sn.gstart[i]:sn.gend[i]],
                                       sn.idx[sn.gstart[i]:sn.gend[i]])
                    and np.array_equal(co[sn.start[i]:out["old"][1][i]],
                                       cn[sn.start[i]:out["new"][1][i]]) for i in range(nf)))
    print(f"N = {args.N}: {nf} fluid, {rows.shape[0] - nf} ghosts, "
          f"{int((sn.fend - sn.start[:-1]).sum() + (sn.gend - sn.gstart).sum())} Verlet pairs; "
          f"old form {args.old_commit}; lists identical: {same}; load "
          f"{os.getloadavg()[0]:.2f}", flush=True)
    res = {"same": bool(same), "N": args.N, "nf": int(nf)}
    for th in args.threads:
        numba.set_num_threads(th)
        t = {k: [] for k in ("build_old", "build_new", "inner_old", "inner_new")}
        for k in range(args.calls):
            for m in (("old", "new") if k % 2 == 0 else ("new", "old")):
                b, c = (build_old, inner_old) if m == "old" else (build_new, inner_new)
                t0 = time.perf_counter()
                s = b()
                t1 = time.perf_counter()
                c(s, np.empty_like(s[4]))
                t2 = time.perf_counter()
                t[f"build_{m}"].append(t1 - t0)
                t[f"inner_{m}"].append(t2 - t1)
        for part in ("build", "inner"):
            ratio = [b / a for a, b in zip(t[f"{part}_old"], t[f"{part}_new"])]
            q = statistics.quantiles(ratio, n=4)
            r = {"old_ms": 1e3 * statistics.median(t[f"{part}_old"]),
                 "new_ms": 1e3 * statistics.median(t[f"{part}_new"]),
                 "ratio_median": statistics.median(ratio), "ratio_q1": q[0], "ratio_q3": q[2]}
            res[f"{part}_t{th}"] = r
            print(f"  threads {th} {part:6s} positional {r['old_ms']:8.3f} ms, records "
                  f"{r['new_ms']:8.3f} ms: ratio {r['ratio_median']:.3f} ({q[0]:.3f}-{q[2]:.3f})",
                  flush=True)
    print(f"load after {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
