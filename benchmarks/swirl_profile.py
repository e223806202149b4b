"""What a step of a swirling, breaking flow costs against a step at rest on the lattice.

    python benchmarks/swirl_profile.py STATE.h5 --at SECONDS [--resolution N] [--periods 1]
        [--threads 2] [--repeat 2] [--json FILE]

The flow: the run file (or trimmed state) ``STATE.h5`` refined at ``--at`` seconds to
``--resolution`` (default: the parent's N + 2) and run ``--periods`` forcing periods with the
parent's case, writing its HDF5 output as a real run does (samples, snapshots, checkpoints; to a
temporary folder).  The lattice: the benchmark case (benchmarks/bench.py: the paper's tank,
water, from the lattice, no settling) at the same N and kernel support, for as many steps.  Both
run in this process, in turn, ``--repeat`` times (the machine's drift cancels), after a
compiling run of each; the time measured is that of the steps' loop (not the start: reading the
parent and refining it).

Per step, the median over the repeats of: the pair loops (loop A, shifting, the surface vicinity,
loop B), the list upkeep (ghost generation, the Verlet-list build, the inner-list refresh) with
how often each happens, the rest of the stage arithmetic, the energy sums, and around the steps
the samples, the checks, the snapshots, progress and checkpoints; the rest is Python.  The ratio
of the whole step is the number docs/performance.md quotes ("A swirling step").
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numba  # noqa: E402

import bench  # noqa: E402
from solver.case import resolve  # noqa: E402

PAIRS = ("loop_a_gradients", "loop_a2_shifting", "mark_surface_vicinity", "loop_b_rates")
LISTS = ("_rebuild", "_build_list", "_compact_list")  # generate_ghosts / the slots nest in them
STAGE = ("_load_stage", "_finish_rows", "copy_ghost_lambda", "_axpy_state", "_accumulate",
         "_accumulate_next")
SUMS = ("stage_sums",)
AROUND = ("check_step", "check_budget", "sample", "at", "Progress.__call__",
          "Checkpointer.__call__")


def flow_case(path, at, resolution, periods):
    import h5py
    import yaml

    from solver.runtime.refine import raw_of_case
    with h5py.File(path, "r") as fh:
        parent = yaml.safe_load(fh.attrs["case_yaml"])
    raw = raw_of_case(parent)
    raw.pop("end_time", None)
    raw.pop("duration_periods", None)
    raw["resolution"] = resolution or parent["resolution"] + 2
    raw["start_from"] = {"run": os.path.abspath(path), "time": at}
    case = resolve(dict(raw, end_time=at + periods * parent["period"]))
    return case


def _extras():
    from solver.runtime import observers, simulation
    from solver.sph.backends.cpu import CpuBackend
    ex = [(CpuBackend, n) for n in LISTS]
    ex += [(simulation, "check_step"), (simulation, "check_budget"),
           (observers.Recorder, "sample"), (observers.Snapshots, "at"),
           (simulation, "_steps")]  # the steps' loop: the wall time measured (no start-up)
    return ex


def _wrap_calls(cls, label, totals):
    f = cls.__call__

    def g(self, *a, **k):
        t = time.perf_counter()
        out = f(self, *a, **k)
        totals[label] = totals.get(label, 0.0) + time.perf_counter() - t
        return out
    cls.__call__ = g
    return f


def one(case, out_dir):
    """Wall, steps, rebuild counts and the timers of one run of ``case``."""
    from solver.runtime import observers
    from solver.runtime.simulation import run_case
    with bench.kernel_timers(_extras()) as totals:
        saved = [(cls, _wrap_calls(cls, f"{cls.__name__}.__call__", totals))
                 for cls in (observers.Progress, observers.Checkpointer)]
        try:
            out = os.path.join(out_dir, "run.h5") if out_dir else None
            for suffix in ("", ".partial", ".ckpt"):
                if out and os.path.exists(out + suffix):
                    os.remove(out + suffix)
            with open(os.devnull, "w") as quiet:
                t0 = time.perf_counter()
                r = run_case(case, out_path=out, threads=numba.get_num_threads(),
                             log_stream=quiet)
                wall = time.perf_counter() - t0
        finally:
            for cls, f in saved:
                cls.__call__ = f
    st = r["stats"]
    steps = st["steps"]
    if case.start_from:  # the series carry on the parent's, and so does the step count
        import numpy as np
        t, step = np.asarray(r["series"]["t"]), np.asarray(r["series"]["step"])
        steps -= step[np.searchsorted(t, case.start_from["time"] - 1e-9 * case.period)]
    return {"wall": totals.get("_steps", wall), "wall_with_start": wall, "steps": int(steps),
            "rebuilds": st["n_rebuilds"],
            "inner": st["n_inner_rebuilds"], "t": dict(totals)}


def per_step(runs):
    """Median over the runs of the per-step milliseconds of each part."""
    def med(f):
        return statistics.median(f(r) for r in runs)

    def part(names):
        return med(lambda r: 1e3 * sum(r["t"].get(n, 0.0) for n in names) / r["steps"])
    d = {"step_ms": med(lambda r: 1e3 * r["wall"] / r["steps"]),
         "pairs_ms": part(PAIRS), "lists_ms": part(LISTS), "stage_ms": part(STAGE),
         "sums_ms": part(SUMS), "around_ms": part(AROUND),
         "steps": med(lambda r: r["steps"]),
         "steps_per_rebuild": med(lambda r: r["steps"] / max(1, r["rebuilds"])),
         "steps_per_inner": med(lambda r: r["steps"] / max(1, r["inner"]))}
    for n in PAIRS + LISTS + AROUND:
        d[n] = part((n,))
    d["other_ms"] = d["step_ms"] - sum(d[k] for k in ("pairs_ms", "lists_ms", "stage_ms",
                                                       "sums_ms", "around_ms"))
    return d


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("state")
    ap.add_argument("--at", type=float, required=True, help="the parent's time [s]")
    ap.add_argument("--resolution", type=int, default=None)
    ap.add_argument("--periods", type=float, default=1.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    from solver.runtime.threads import decide
    print("threads:", decide(args.threads))
    numba.set_num_threads(args.threads)
    flow = flow_case(args.state, args.at, args.resolution, args.periods)
    bench.SUPPORT = flow.model["kernel_support"]
    lattice_time = None
    print(f"flow: {args.state} at {args.at} s refined to N = {flow.resolution} "
          f"({flow.n_fluid} fluid particles), {args.periods} periods; load "
          f"{os.getloadavg()[0]:.2f}")
    res = {"flow": [], "lattice": []}
    with tempfile.TemporaryDirectory() as tmp:
        warm = flow_case(args.state, args.at, args.resolution, 0.02)
        one(warm, None)
        first = one(flow, tmp)  # the flow's step count sizes the lattice run
        dt = (flow.end_time - flow.start_from["time"]) / first["steps"]
        lattice_time = min(0.3, first["steps"] * dt)
        lat = bench.case_for(flow.resolution, lattice_time)
        one(bench.case_for(flow.resolution, 0.01), None)
        res["flow"].append(first)
        for k in range(args.repeat):
            res["lattice"].append(one(lat, tmp))
            if k:
                res["flow"].append(one(flow, tmp))
        res["lattice"].append(one(lat, tmp))
    f, l = per_step(res["flow"]), per_step(res["lattice"])
    print(f"lattice: {lat.n_fluid} fluid particles, {l['steps']:.0f} steps of {lattice_time} s; "
          f"load after {os.getloadavg()[0]:.2f}")
    print(f"{'per step [ms]':28s} {'flow':>9s} {'lattice':>9s} {'ratio':>7s}")
    rows = [("whole step", "step_ms"), ("pair loops", "pairs_ms"), ("  loop A", PAIRS[0]),
            ("  shifting", PAIRS[1]), ("  surface vicinity", PAIRS[2]), ("  loop B", PAIRS[3]),
            ("list upkeep", "lists_ms"), ("  ghosts + Verlet rebuild", "_rebuild"),
            ("  Verlet list build", "_build_list"), ("  inner refresh", "_compact_list"),
            ("stage arithmetic", "stage_ms"), ("energy sums", "sums_ms"),
            ("samples, checks, snapshots", "around_ms"), ("python, other", "other_ms")]
    for label, key in rows:
        ratio = f[key] / l[key] if l[key] > 0 else math.nan
        print(f"{label:28s} {f[key]:9.3f} {l[key]:9.3f} {ratio:7.2f}")
    print(f"steps per Verlet rebuild: flow {f['steps_per_rebuild']:.2f}, lattice "
          f"{l['steps_per_rebuild']:.2f}; per inner refresh {f['steps_per_inner']:.2f}, "
          f"{l['steps_per_inner']:.2f}")
    print(f"a flow step costs {f['step_ms'] / l['step_ms']:.2f} lattice steps; without the list "
          f"upkeep {(f['step_ms'] - f['lists_ms']) / (l['step_ms'] - l['lists_ms']):.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"args": vars(args), "flow": f, "lattice": l, "runs": res}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
