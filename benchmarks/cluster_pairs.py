"""The cluster-pair experiment: loops A and B of the cpu backend in GROMACS's cluster-pair layout
(nbnxm; its plain-C reference kernel's structure, vectorised by LLVM through numba) against the
solver's loops on the same captured state (docs/performance.md, "Cluster pairs (numba): the
experiment").  The kernels and the layout are in benchmarks/cluster_loops.py and
benchmarks/cluster_kernels.py; the solver is not changed.

    python benchmarks/cluster_pairs.py [--N 5] [--run 0.3] [--cj 8|4] [--form ref|lanes]  # check
    python benchmarks/cluster_pairs.py --from RUN.h5 --at SECONDS           # a run's snapshot
    python benchmarks/cluster_pairs.py --N 10 --time --threads 1 2 --calls 200   # quiet machine
    python benchmarks/cluster_pairs.py --asm [--cj 8] [--form lanes] [--asm-out FILE]  # compiles
    python benchmarks/cluster_pairs.py --N 8 --pairs-only 1.59 2.0          # pair counts only

The state: the paper's tank at resolution N (water, the paper's forcing with a 1-period ramp,
``--run`` simulated seconds after the settling), or the snapshot of a complete run file at
``--at`` seconds.  One more ``Solver.rates`` call on it with fresh lists, with the cpu backend's
loop A and loop B wrapped, captures the arrays they are called with and what they return.

Check (always): the cluster layout and pair list built from the captured rows; pairs computed
by the cluster kernels (masked ones included) against the solver's inner list and against the
pairs within 2h; every output of the cluster loops against the solver's loops rerun on the same
inputs (and, for scale, the solver's loops in float64 on the float64 rows against float32).
``--time``: interleaved calls of the solver's loops and the cluster kernels in one process (the
machine's drift cancels), median time per call and the ratio, and the costs of the layout, the
pair list and the per-stage column fill, for each ``--threads``.  ``--asm``: the assembly of the
cluster kernels (the parallel ones that are timed, their serial twins, and the solver's loops
compiled from their source) to ``--asm-out`` and the instructions of their innermost pair loops
(packed ps on xmm/ymm/zmm, or scalar ss; gathers, shuffles); ``NUMBA_CPU_NAME=haswell`` gives the
code of an AVX2 core.  ``--pairs-only``: the pair counts for several column edges, no kernel.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from cluster_check import asm_report, call_a, call_b, compare, fresh, reference_f64  # noqa: E402
from cluster_kernels import (CI, build_layout, build_pairs, fill_soa, pair_counts,  # noqa: E402
                             pruned_count)
from cluster_loops import make_kernels  # noqa: E402
from solver.sph.layout import NJ  # noqa: E402

A_OUT = ("lam", "lmat", "normal", "shift_raw", "grad_rho", "norm_d", "nu_delta", "mu_t", "n_neigh")
B_OUT = ("drho", "acc", "wall_acc", "pow_visc", "pow_turb", "pow_diff", "pow_shift_c",
         "pow_shift_m", "pow_wall")
N_A_IN, N_B_IN = 12, 10  # loop A's and loop B's leading input arguments (cpu backend's calls)


def paper_case(N, run):
    """The paper's tank at resolution N, water, the paper's forcing with a 1-period ramp, ``run``
    seconds after the settling."""
    from solver.case import resolve
    from solver.case.raw import PAPER_FILL_HEIGHT, PAPER_FORCING, PAPER_TANK, raw_case
    return resolve(raw_case(PAPER_TANK, PAPER_FILL_HEIGHT, "water", N,
                            forcing=dict(PAPER_FORCING, ramp_periods=1), end_time=run,
                            output={"sample_every_periods": 0.05}))


def capture(args):
    """The solver's state and the arguments/results of one call of loop A and of loop B."""
    from solver.sph.backends import cpu
    from solver.sph.integrate import Solver
    if args.source:
        from solver.case import resolve
        from solver.runtime.parent import read_parent
        from solver.runtime.refine import parent_masses, raw_of_case
        parent = read_parent(args.source, args.at)
        case = resolve(raw_of_case(parent["case"]))
        pos, vel, rho = parent["pos"], parent["vel"], parent["density"]
        mass, t = parent_masses(parent), parent["t"]
        solver = Solver(case, "cpu")
        label = f"{args.source} at t = {t:.6g} s (N = {case.resolution})"
    else:
        from solver.runtime.simulation import run_case
        case = paper_case(args.N, args.run)
        with open(os.devnull, "w") as quiet:
            r = run_case(case, backend="cpu", log_stream=quiet)
        st, solver = r["state"], r["solver"]
        pos, vel, rho, mass, t = st.pos, st.vel, st.rho, st.mass, st.t
        label = f"the paper's tank, N = {args.N}, water, {args.run} s after the settling"
    be = solver.backend
    got = {}

    def positional(name, a):
        """The call's records as the positional lists the experiment reads: loop A (nf, start,
        end, idx, rows, kc, *Closures) and Geometry's fields; loop B (nf, start, gstart, end,
        idx, rows, kc, mu, rho_off, body) and Rates' fields."""
        if name == "a":
            nf, pairs, rows, kc, co, geo = a
            return [nf, pairs.start, pairs.end, pairs.idx, rows, kc, *co], list(geo)
        nf, pairs, rows, kc, mu, rho_off, body, out = a
        return [nf, pairs.start, pairs.gstart, pairs.end, pairs.idx, rows, kc, mu, rho_off,
                body], list(out)

    def wrapped(name, orig, n_in):
        def call(*a):
            ins, outs = positional(name, a)
            assert len(ins) == n_in
            got[name + "_in"] = [x.copy() if isinstance(x, np.ndarray) else x for x in ins]
            got[name + "_rows64"] = be.jd.copy()
            out = orig(*a)
            got[name + "_out"] = [np.array(x) for x in outs]
            # the outputs that are views of the rows (grad_rho, nu_delta, mu_t): a rerun gets
            # views too, so that it calls the same compiled kernel (numba types them layout A)
            got[name + "_view"] = [not x.flags.c_contiguous for x in outs]
            return out
        return call

    orig_a, orig_b = cpu.loop_a_gradients, cpu.loop_b_rates
    cpu.loop_a_gradients = wrapped("a", orig_a, N_A_IN)
    cpu.loop_b_rates = wrapped("b", orig_b, N_B_IN)
    try:
        solver.invalidate_lists()  # lists built at this state: the inner list is exact
        solver.rates(t, pos, vel, rho, mass)
    finally:
        cpu.loop_a_gradients, cpu.loop_b_rates = orig_a, orig_b
    got.update(case=case, backend=be, stage=solver.disc.stage(False), label=label,
               nf=be.nf, ng=be.ng)
    return got


def solver_loops(cap):
    """Callables running the solver's loop A and loop B on the captured inputs (fresh outputs)."""
    from solver.sph.rates import loop_a_gradients, loop_b_rates
    a_in, b_in = cap["a_in"], cap["b_in"]
    oa, ob = fresh(cap["a_out"], cap["a_view"]), fresh(cap["b_out"], cap["b_view"])
    return ((lambda: call_a(loop_a_gradients, a_in, oa)), (lambda: call_b(loop_b_rates, b_in, ob)),
            oa, ob)


def cluster_setup(cap, args):
    """Layout, pair list, columns and the calls of the cluster kernels on the captured state."""
    nf, be = cap["nf"], cap["backend"]
    a_in, b_in = cap["a_in"], cap["b_in"]
    rows_a = a_in[4].view(np.float32).reshape(-1, NJ)
    rows_b = b_in[5].view(np.float32).reshape(-1, NJ)
    disc = be.disc
    skin = disc.inner_skin if args.skin is None else args.skin * disc.two_h
    rlist = disc.two_h + skin
    lay = build_layout(rows_b, nf, disc.dx, args.cj, args.column)
    Xa = np.empty((NJ, lay["perm"].shape[0]), np.float32)
    Xb = np.empty_like(Xa)
    fill_soa(rows_a, lay["perm"], Xa)
    fill_soa(rows_b, lay["perm"], Xb)
    cp = build_pairs(lay, Xb, rlist)
    k = make_kernels(args.cj, args.form, args.prune)
    oa = [np.zeros((nf,) + x.shape[1:], x.dtype) for x in cap["a_out"]]
    ob = [np.zeros((nf,) + x.shape[1:], x.dtype) for x in cap["b_out"]]
    perm = lay["perm"]
    cps, cpg, cpe, cjl, nci = cp["cp_start"], cp["cp_gstart"], cp["cp_end"], cp["cjl"], cp["nci"]
    bbj, r2 = cp["bbj"], cp["r2"]

    def run_a():
        k.loop_a(nci, perm, cps, cpe, cjl, bbj, r2, Xa, *a_in[5:12], *oa)

    def run_b():
        k.loop_b(nci, perm, cps, cpg, cpe, cjl, bbj, r2, Xb, *b_in[6:10], *ob)

    def relayout():
        return build_layout(rows_b, nf, disc.dx, args.cj, args.column)

    return dict(lay=lay, cp=cp, rlist=rlist, prune=args.prune, skin=skin, run_a=run_a,
                run_b=run_b, oa=oa, ob=ob,
                rows_a=rows_a, rows_b=rows_b, Xa=Xa, Xb=Xb, relayout=relayout)


def pairs_only(cap, args):
    """The pair counts of the layouts of each column edge (no kernel is compiled)."""
    nf, disc = cap["nf"], cap["backend"].disc
    a_in = cap["a_in"]
    inner = int((a_in[2] - a_in[1][:nf]).sum())
    within = int(cap["a_out"][-1].sum())
    rows = cap["b_in"][5].view(np.float32).reshape(-1, NJ)
    skin = disc.inner_skin if args.skin is None else args.skin * disc.two_h
    print(f"2h = {disc.two_h / disc.dx:.2f} dx; pairs: inner list {inner}, within 2h {within}")
    out = []
    for col in args.pairs_only or [None]:
        lay = build_layout(rows, nf, disc.dx, args.cj, col)
        X = np.empty((NJ, lay["perm"].shape[0]), np.float32)
        fill_soa(rows, lay["perm"], X)
        computed, whole, ncp = pair_counts(lay, build_pairs(lay, X, disc.two_h + skin))
        nreal = int((lay["perm"] >= 0).sum())
        r = {"column_dx": lay["a"] / disc.dx, "slots_per_row": lay["perm"].shape[0] / nreal,
             "pairs_computed": computed, "ratio_inner": computed / inner,
             "ratio_2h": computed / within}
        print(f"CJ = {args.cj}, column {r['column_dx']:.3f} dx: {r['slots_per_row']:.3f} slots "
              f"per row, computed {computed}: {r['ratio_inner']:.3f} x the inner list, "
              f"{r['ratio_2h']:.3f} x the pairs within 2h")
        out.append(r)
    return out


def check(cap, cl):
    """Pair counts and the outputs' agreement; a dict of the results (printed as it goes)."""
    nf = cap["nf"]
    run_a, run_b, sa, sb = solver_loops(cap)
    run_a()
    run_b()
    same = all(np.array_equal(x, y) for x, y in zip(sa + sb, cap["a_out"] + cap["b_out"]))
    print(f"the solver's loops rerun on the captured inputs: "
          f"{'bit-identical' if same else 'DIFFERENT'} to the captured outputs")
    cl["run_a"]()
    cl["run_b"]()
    a_in = cap["a_in"]
    inner = int((a_in[2] - a_in[1][:nf]).sum())
    within = int(cap["a_out"][-1].sum())
    computed, whole, ncp = pair_counts(cl["lay"], cl["cp"])
    lay, disc = cl["lay"], cap["backend"].disc
    nreal = int((lay["perm"] >= 0).sum())
    print(f"\nlayout: CI = {CI}, CJ = {lay['cj']}, columns {lay['ncx']} x {lay['ncy']} of "
          f"{lay['a'] * 1e3:.2f} mm, {lay['perm'].shape[0]} slots for {nreal} rows "
          f"({cap['nf']} fluid, {cap['ng']} ghosts): {lay['perm'].shape[0] / nreal:.3f} slots "
          f"per row; 2h = {disc.two_h / disc.dx:.2f} dx, "
          f"rlist = 2h + {cl['skin'] / disc.two_h:.3f} x 2h")
    print(f"pairs: solver's inner list {inner} (2h + inner skin), within 2h {within}; "
          f"cluster pairs {ncp}, pairs computed {computed} (dummy i-slots skipped; whole "
          f"i-clusters {whole})")
    print(f"  ratio computed / inner list {computed / inner:.3f}, computed / within 2h "
          f"{computed / within:.3f} (whole i-clusters: {whole / inner:.3f}, {whole / within:.3f})")
    pruned = pruned_count(lay, cl["cp"], cl["Xb"])
    print(f"  with each i's own prune (its distance to the j-cluster boxes < rlist): computed "
          f"{pruned}, ratio {pruned / inner:.3f} / {pruned / within:.3f}"
          f"{' (the kernels prune)' if cl['prune'] else ' (not used: run with --prune)'}")
    res = {"pairs_pruned": pruned, "ratio_pruned_2h": pruned / within, "prune": cl["prune"],
           "pairs_inner_list": inner, "pairs_within_2h": within, "cluster_pairs": ncp,
           "pairs_computed": computed, "pairs_whole_clusters": whole,
           "ratio_inner": computed / inner, "ratio_2h": computed / within,
           "solver_rerun_bit_identical": bool(same)}
    ref64 = reference_f64(cap)
    print("\noutput        max|d|/max|ref|  sum|d|/sum|ref|  worst i   against float64: "
          "solver f32  cluster   agree")
    errs = {}
    for names, mine, ref, r64 in ((A_OUT, cl["oa"], sa, ref64["a"]),
                                  (B_OUT, cl["ob"], sb, ref64["b"])):
        for name, x, y, z in zip(names, mine, ref, r64):
            e = compare(x, y[:nf], z[:nf])
            errs[name] = e
            print(f"{name:12s} {e['rel_max']:15.2e}  {e['rel_l1']:15.2e}  {e['worst']:7d}   "
                  f"{'':16s}{e['f32_noise']:9.2e}  {e['cluster_f64']:8.2e}   "
                  f"{'yes' if e['ok'] else 'NO'}")
    print("agree: sum|d|/sum|ref| < 1e-6 (tests/test_rates.py's float32 bound), or the cluster "
          "loops within 2x of the solver's float32 loops' distance to float64")
    res["errors"] = errs
    res["all_agree"] = all(e["ok"] for e in errs.values())
    return res


def _median_ms(f, reps):
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(ts)


def timing(cap, cl, args):
    """Interleaved calls, per thread count: the medians and the ratio; the build costs."""
    import numba
    run_a, run_b, _, _ = solver_loops(cap)
    out = {}
    for th in args.threads:
        if th > numba.config.NUMBA_NUM_THREADS:
            raise SystemExit(f"--threads {th}: numba has {numba.config.NUMBA_NUM_THREADS} "
                             "(unset NUMBA_NUM_THREADS or set it higher)")
        numba.set_num_threads(th)
        for f in (run_a, cl["run_a"], run_b, cl["run_b"]):
            f()
        t = {k: [] for k in ("a", "ca", "b", "cb")}
        for _ in range(args.calls):
            for key, f in (("a", run_a), ("ca", cl["run_a"]), ("b", run_b), ("cb", cl["run_b"])):
                t0 = time.perf_counter()
                f()
                t[key].append(time.perf_counter() - t0)
        lay, Xb = cl["lay"], cl["Xb"]
        reps = max(5, args.calls // 10)
        build = {"layout_ms": _median_ms(cl["relayout"], reps),
                 "pair_list_ms": _median_ms(lambda: build_pairs(lay, Xb, cl["rlist"]), reps),
                 "fill_columns_ms": _median_ms(lambda: fill_soa(cl["rows_b"], lay["perm"], Xb),
                                               reps)}
        r = {}
        for loop, mine, ref in (("A", "ca", "a"), ("B", "cb", "b")):
            q = np.quantile(np.array(t[mine]) / np.array(t[ref]), [0.25, 0.5, 0.75])
            r[loop] = {"solver_ms": 1e3 * statistics.median(t[ref]),
                       "cluster_ms": 1e3 * statistics.median(t[mine]),
                       "ratio_median": float(q[1]), "ratio_quartiles": [float(q[0]), float(q[2])]}
            print(f"threads {th}, loop {loop}: solver {r[loop]['solver_ms']:.3f} ms, cluster "
                  f"{r[loop]['cluster_ms']:.3f} ms per call (medians of {args.calls}); "
                  f"cluster / solver {q[1]:.3f} (quartiles {q[0]:.3f}-{q[2]:.3f})")
        print(f"threads {th}, builds: layout (sort) {build['layout_ms']:.3f} ms, pair list "
              f"{build['pair_list_ms']:.3f} ms (at a list rebuild); column fill "
              f"{build['fill_columns_ms']:.3f} ms (per stage and loop)")
        out[th] = dict(r, builds=build)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--N", type=int, default=5, help="paper's tank resolution (default 5)")
    ap.add_argument("--run", type=float, default=0.3,
                    help="simulated seconds before the capture (default 0.3)")
    ap.add_argument("--from", dest="source", default=None, help="a complete run file instead")
    ap.add_argument("--at", type=float, default=None, help="its snapshot's time [s]")
    ap.add_argument("--cj", type=int, choices=(4, 8), default=8, help="j-cluster width")
    ap.add_argument("--form", choices=("ref", "lanes"), default="ref",
                    help="sums over a j-cluster: scalars (ref) or CJ lanes (lanes)")
    ap.add_argument("--prune", action="store_true",
                    help="each i skips the j-clusters whose box lies beyond rlist from it")
    ap.add_argument("--skin", type=float, default=None,
                    help="pair-list skin as a fraction of 2h (default: the solver's inner skin)")
    ap.add_argument("--column", type=float, default=None,
                    help="column edge in dx (default cbrt(CJ))")
    ap.add_argument("--pairs-only", type=float, nargs="*", default=None, metavar="COLUMN",
                    help="only the pair counts, for these column edges in dx (none: the default)")
    ap.add_argument("--time", action="store_true", help="timing mode (a quiet machine)")
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--asm", action="store_true", help="dump and read the kernels' assembly")
    ap.add_argument("--asm-out", default=None, help="assembly file (default cluster_asm_CJ.s)")
    ap.add_argument("--json", default=None, help="write the results to this file")
    args = ap.parse_args(argv)
    if args.source and args.at is None:
        ap.error("--from needs --at SECONDS")
    res = {"args": vars(args)}
    if args.asm:
        res["asm"] = asm_report(args.cj, args.form,
                                args.asm_out or f"cluster_asm_{args.form}_{args.cj}.s",
                                args.prune)
    else:
        if args.time:
            from solver.runtime.threads import decide
            print("threads:", decide(max(args.threads)))
        cap = capture(args)
        print(f"state: {cap['label']}; {cap['nf']} fluid rows, {cap['ng']} ghosts")
        if args.pairs_only is not None:
            res["pairs"] = pairs_only(cap, args)
            return _write(args, res)
        cl = cluster_setup(cap, args)
        res["check"] = check(cap, cl)
        if args.time:
            res["timing"] = timing(cap, cl, args)
        else:
            print("\ntimings: run with --time on a quiet machine")
    return _write(args, res)


def _write(args, res):
    """Write --json; the exit status: 1 when an output of the cluster loops does not agree."""
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1, default=str)
    return 0 if res.get("check", {}).get("all_agree", True) else 1


if __name__ == "__main__":
    sys.exit(main())
