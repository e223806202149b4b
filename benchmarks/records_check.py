"""The pair loops with records against the same loops with positional arguments, in one process.

    python benchmarks/records_check.py [--old-commit f27beda] [--N 10] [--run 0.3]
                                       [--threads 1 2] [--calls 200] [--sums] [--json FILE]

The positional form is the previous version of solver/sph/rates.py, read from git (``git show
COMMIT:solver/sph/rates.py``) and imported beside the current one as ``rates_positional``.  The
state: the paper's tank at N (water, the paper's forcing with a 1-period ramp, ``--run`` s after
the settling), float32 rows as the solver runs them; one ``Solver.rates`` call with fresh lists,
then both forms of loop A, the vicinity marks, the shifting pass and loop B on its arrays (and
with ``--sums`` of diagnostics.stage_sums, the old form from the same commit).

Check: every output of the two forms is bitwise equal.  Timing: the two forms called in turn,
``--calls`` times each per loop and thread count (the machine's drift falls on both alike),
median ms per call and the ratio records/positional with its quartiles.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def load_positional(commit, source="solver/sph/rates.py", name="rates_positional"):
    """The module ``source`` of ``commit`` as the module ``name``."""
    src = subprocess.run(["git", "show", f"{commit}:{source}"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    d = tempfile.mkdtemp(prefix=f"{name}-")
    path = os.path.join(d, f"{name}.py")
    with open(path, "w") as f:
        f.write(src)
    sys.path.insert(0, d)
    # fromcache's compiling child imports the module by name
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (d, os.environ.get("PYTHONPATH")) if p)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def capture(N, run):
    from solver.case import resolve
    from solver.case.raw import PAPER_FILL_HEIGHT, PAPER_FORCING, PAPER_TANK, raw_case
    from solver.runtime.simulation import run_case
    case = resolve(raw_case(PAPER_TANK, PAPER_FILL_HEIGHT, "water", N,
                            forcing=dict(PAPER_FORCING, ramp_periods=1), end_time=run,
                            output={"sample_every_periods": 0.05}))
    with open(os.devnull, "w") as quiet:
        r = run_case(case, backend="cpu", log_stream=quiet)
    st, solver = r["state"], r["solver"]
    solver.invalidate_lists()
    solver.rates(st.t, st.pos, st.vel, st.rho, st.mass)
    return solver.backend, solver.disc.stage(False), (st.pos, st.vel, st.rho, st.mass)


def fresh_like(a):
    return np.zeros_like(a)


def forms(be, stage, old, old_dg, state):
    """{loop: (positional call, records call, positional outputs, records outputs)}."""
    from solver.sph import rates
    from solver.sph.records import Geometry, Rates
    lo, hi = (-be.x_off, be.x_off) if be.single else (np.zeros(3), be.bounds)
    kc_old = old.loop_constants(be.h, be.disc.ftype, be.disc.les_wall_len2, lo, hi)
    co, rule = be.stage_records(stage)[:2]  # closures, shift_rule
    p, jd = be.pairs, be._jflat
    nf = be.nf
    # the outputs that are column views of the rows (grad_rho, nu_delta, mu_t) stay views
    rows_a, rows_b = np.zeros_like(be.jd), np.zeros_like(be.jd)

    def geo_out(rows):
        g = be.geo
        return Geometry(fresh_like(g.lam), fresh_like(g.lmat), fresh_like(g.normal),
                        fresh_like(g.shift_raw), rows[:, 12:15], fresh_like(g.norm_d),
                        rows[:, 15], rows[:, 16], fresh_like(g.n_neigh))
    ga, gb = geo_out(rows_a), geo_out(rows_b)
    out = be.out
    ra = Rates(*(fresh_like(x) for x in out))
    rb = Rates(*(fresh_like(x) for x in out))
    sa, sb = fresh_like(be.shift), fresh_like(be.shift)
    na, nb_ = np.zeros(nf, np.bool_), np.zeros(nf, np.bool_)
    body = np.array([0.0, 0.0, -9.81])
    calls = {
        "loop_a_gradients": (
            lambda: old.loop_a_gradients(nf, p.start, p.end, p.idx, jd, kc_old, *co, *ga),
            lambda: rates.loop_a_gradients(nf, p, jd, be.kc, co, gb), list(ga), list(gb)),
        "mark_surface_vicinity": (
            lambda: old.mark_surface_vicinity(nf, p.start, p.end, p.idx, jd, kc_old, be.lam,
                                              be.parent, na),
            lambda: rates.mark_surface_vicinity(nf, p, jd, be.kc, be.lam, be.parent, nb_),
            [na], [nb_]),
        "loop_a2_shifting": (
            lambda: old.loop_a2_shifting(nf, p.start, p.end, p.idx, jd, kc_old, be.lam, be.lmat,
                                         ga.normal, be.shift_raw, be.n_neigh, *rule[:2],
                                         be.near_surface, *rule[2:], sa),
            lambda: rates.loop_a2_shifting(nf, p, jd, be.kc, be.geo._replace(normal=gb.normal),
                                           rule, be.near_surface, sb), [sa, ga.normal],
            [sb, gb.normal]),
        "loop_b_rates": (
            lambda: old.loop_b_rates(nf, p.start, p.gstart, p.end, p.idx, jd, kc_old,
                                     stage.mu_loops, be.rho_off, body, *ra),
            lambda: rates.loop_b_rates(nf, p, jd, be.kc, stage.mu_loops, be.rho_off, body, rb),
            list(ra), list(rb)),
    }
    if old_dg is not None:
        from solver.physics.constants import G
        from solver.sph import diagnostics as dg
        from solver.sph.records import Particles
        pos, vel, rho, mass = state
        res_a, res_b = np.zeros(dg.I_MASS), np.zeros(dg.I_MASS)

        def sums_old():
            res_a[:] = old_dg.stage_sums(pos, vel, rho, mass, be.shift, *out[1:3], out[0],
                                         be.mu_t, be.nu_delta, *out[3:], body, np.zeros(3), G,
                                         be.c0, be.rho0, stage.mu, be.two_h, be.bounds, be.two_h,
                                         True)

        def sums_new():
            res_b[:] = dg.stage_sums(Particles(pos, vel, rho, mass), out, be.fields, body,
                                     np.zeros(3), be.stage_records(stage).sums, True)
        calls["stage_sums"] = (sums_old, sums_new, [res_a], [res_b])
    return calls


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old-commit", default="f27beda")
    ap.add_argument("--N", type=int, default=10)
    ap.add_argument("--run", type=float, default=0.3)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--json", default=None)
    ap.add_argument("--sums", action="store_true",
                    help="also diagnostics.stage_sums (records since the commit after f27beda)")
    args = ap.parse_args(argv)
    old = load_positional(args.old_commit)
    old_dg = (load_positional(args.old_commit, "solver/sph/diagnostics.py", "diagnostics_positional")
              if args.sums else None)
    be, stage, state = capture(args.N, args.run)
    calls = forms(be, stage, old, old_dg, state)
    print(f"N = {args.N}: {be.nf} fluid, {be.ng} ghosts, {int(be.pairs.end[:be.nf].sum() - be.pairs.start[:be.nf].sum())} "
          f"pairs in the inner list; rows {be.jd_loops.dtype}; old form {args.old_commit}; "
          f"load {os.getloadavg()[0]:.2f}", flush=True)
    for name, (f_old, f_new, o_old, o_new) in calls.items():
        f_old(), f_new()
        same = all(np.array_equal(a, b) for a, b in zip(o_old, o_new))
        print(f"  {name:22s} outputs bitwise equal: {same}", flush=True)
    res = {}
    for th in args.threads:
        numba.set_num_threads(th)
        for name, (f_old, f_new, _, _) in calls.items():
            t_old, t_new = [], []
            for k in range(args.calls):
                for f, ts in (((f_old, t_old), (f_new, t_new)) if k % 2 == 0
                              else ((f_new, t_new), (f_old, t_old))):
                    t0 = time.perf_counter()
                    f()
                    ts.append(time.perf_counter() - t0)
            ratio = [b / a for a, b in zip(t_old, t_new)]
            q = statistics.quantiles(ratio, n=4)
            res[f"{name}_t{th}"] = {"old_ms": 1e3 * statistics.median(t_old),
                                   "new_ms": 1e3 * statistics.median(t_new),
                                   "ratio_median": statistics.median(ratio),
                                   "ratio_q1": q[0], "ratio_q3": q[2]}
            print(f"  threads {th} {name:22s} positional {1e3 * statistics.median(t_old):7.3f} ms, "
                  f"records {1e3 * statistics.median(t_new):7.3f} ms: ratio "
                  f"{statistics.median(ratio):.3f} ({q[0]:.3f}-{q[2]:.3f})", flush=True)
    print(f"load after {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
