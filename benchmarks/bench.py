"""Speed benchmark: the seed paper's tank (water, resonant forcing) at several resolutions.

usage: python benchmarks/bench.py [--N 10 15 20 40] [--time 0.2] [--time40 0.02] [--threads 2]
                                   [--repeat 3] [--precision float64|float32] [--support auto|S]
                                   [--backend cpu|cuda] [--profile]

Prints, per N: the kernel support 2h/dx it ran (auto: 3.3 from N = 8), fluid particles, steps, mean dt, fluid-particle-steps per second, wall seconds per
simulated second, peak RSS, the RSS after each repeated run (equal values: no allocation that grows
with time), threads and the machine load.  Each N runs in a fresh subprocess (so the peak RSS is
that of N alone); a short compiling/warm-up run is discarded and the median of --repeat timed runs
is quoted.  With --profile, a per-kernel time table of one run of the first N (cpu backend).
With --backend cuda: the stages on the GPU (solver/backends/cuda.py); the peak RSS is then the
host's, and the GPU's peak memory is printed as gpu_peak_mb (numba's memory info, sampled).
"""
from __future__ import annotations

import argparse
import contextlib
import os
import resource
import statistics
import sys
import time

import numba  # noqa: E402  (numba starts its threads on the first parallel call, not here)

from solver.case import resolve  # noqa: E402
from solver.case.raw import PAPER_FILL_HEIGHT, PAPER_FORCING, PAPER_TANK, raw_case  # noqa: E402
from solver.runtime.simulation import run_case  # noqa: E402


PRECISION = None  # model.precision of the benchmark cases (--precision; None: the model default)
SUPPORT = "auto"  # model.kernel_support (--support; auto: the resolution's rule, printed per N)
BACKEND = "cpu"  # --backend


def case_for(N, sim_time):
    raw = raw_case(PAPER_TANK, PAPER_FILL_HEIGHT, "water", N, forcing=PAPER_FORCING,
                   end_time=sim_time,
                   model={"settling_time": 0, "settling_jitter": 0, "kernel_support": SUPPORT},
                   output={"sample_every_periods": 0.05})
    if PRECISION is not None:
        raw["model"]["precision"] = PRECISION
    return resolve(raw)


def _gpu_used_mb():
    """Memory in use on the current GPU [MB] (nan without one)."""
    try:
        from numba import cuda
        free, total = cuda.current_context().get_memory_info()
        return (total - free) / 1e6
    except Exception:
        return float("nan")


GPU_PEAK = [float("nan")]


def timed(case):
    t0 = time.perf_counter()
    r = run_case(case, backend=BACKEND)
    if BACKEND == "cuda":  # the run's device buffers are still held (r["solver"]): its footprint
        used = _gpu_used_mb()
        GPU_PEAK[0] = used if GPU_PEAK[0] != GPU_PEAK[0] else max(GPU_PEAK[0], used)
    wall = time.perf_counter() - t0
    return wall, r


# Floating-point operations per pair interaction, counted from the source of the pair loops
# (solver/sph/rates.py; an FMA counts 2, sqrt, max and a division 1 each): loop A (loop_a_row)
# 78, loop B (_loop_b_pairs, a fluid pair) 137; the columns each pair loads of its neighbour's
# row, two per load (solver/sph/rowread.py): loop A 8 of the 20, loop B 18 for a fluid pair (17
# used) and 20 for a ghost pair (most pairs are fluid pairs), plus the 8-byte index
# (docs/performance.md).
FLOPS_PER_PAIR = {"loop_a_gradients": 78, "loop_b_rates": 137}
ROW_COLUMNS = {"loop_a_gradients": 8, "loop_b_rates": 18}
# the kernels that run as numba parallel regions (prange); the rest of a step is serial
PARALLEL = {"loop_a_gradients", "loop_a2_shifting", "mark_surface_vicinity", "loop_b_rates",
            "_load_stage", "_finish_rows", "copy_ghost_lambda", "compact_neighbour_slots",
            "_axpy_state", "_accumulate", "_accumulate_next", "stage_sums"}


KERNELS = ("loop_a_gradients", "loop_a2_shifting", "mark_surface_vicinity", "loop_b_rates",
           "_load_stage", "_finish_rows", "copy_ghost_lambda", "build_neighbour_slots",
           "generate_ghosts", "compact_neighbour_slots", "_axpy_state", "_accumulate",
           "_accumulate_next")


@contextlib.contextmanager
def kernel_timers(extra=()):
    """Wall time per solver kernel while the block runs: yields {name: seconds}, filled by
    wrapping the cpu backend's kernels and the stage sums (and ``extra``: (object, attribute)
    pairs, e.g. a class's method), unwrapped on exit."""
    from solver.sph.backends import cpu

    totals = {}

    def wrap(mod, name):
        f = getattr(mod, name)

        def g(*a, **k):
            t = time.perf_counter()
            out = f(*a, **k)
            totals[name] = totals.get(name, 0.0) + time.perf_counter() - t
            return out
        setattr(mod, name, g)
        return f

    saved = []
    try:
        for mod, name in [(cpu, k) for k in KERNELS] + [(cpu.dg, "stage_sums")] + list(extra):
            saved.append((mod, name, wrap(mod, name)))
        yield totals
    finally:
        for mod, name, f in saved:
            setattr(mod, name, f)


def profile(case):
    """Wall time per kernel over one run, by wrapping the solver's kernels; the serial share of
    the wall time (outside the parallel kernels), the pairs per stage and the pair loops' rates."""
    from solver.sph import neighbors

    slots0 = dict(neighbors.SLOT_STATS)
    with kernel_timers() as totals:
        wall, r = timed(case)
    print(f"\nprofile N={case.resolution}: wall {wall:.2f} s, {r['stats']['steps']} steps, "
          f"{r['stats']['n_rebuilds']} neighbour-list rebuilds, "
          f"{r['stats']['n_inner_rebuilds']} inner-list refreshes")
    one_pass = neighbors.SLOT_STATS["builds"] - slots0["builds"]
    refills = neighbors.SLOT_STATS["refills"] - slots0["refills"]
    print(f"  one-pass list builds {one_pass}, of which {refills} found a slot too small "
          "and filled again")
    acc = 0.0
    for name, t in sorted(totals.items(), key=lambda kv: -kv[1]):
        acc += t
        print(f"  {name:24s} {t:8.3f} s  {100 * t / wall:5.1f} %")
    print(f"  {'(python, other)':24s} {wall - acc:8.3f} s  {100 * (wall - acc) / wall:5.1f} %")
    par = sum(t for k, t in totals.items() if k in PARALLEL)
    print(f"serial share (outside the parallel kernels): {100 * (wall - par) / wall:.1f} % of the "
          f"wall time on {numba.get_num_threads()} thread(s)")
    be = r["solver"].backend
    pairs = int((be.cend - be.start[:be.nf]).sum())
    stages = 4 * r["stats"]["steps"] + 1
    single = case.model["precision"] == "float32"
    word = 4 if single else 8
    print(f"pairs per stage (the inner list, fluid + ghost neighbours): {pairs} "
          f"({pairs / case.n_fluid:.1f} per fluid particle)")
    for name in ("loop_a_gradients", "loop_b_rates"):
        t = totals.get(name, 0.0)
        if t > 0:
            rate = pairs * stages / t
            gflops = rate * FLOPS_PER_PAIR[name] / 1e9
            gbytes = rate * (ROW_COLUMNS[name] * word + 8) / 1e9
            print(f"  {name:18s} {rate:9.3e} pairs/s  {gflops:6.2f} GFLOP/s  {gbytes:6.2f} GB/s of "
                  f"neighbour rows read ({FLOPS_PER_PAIR[name]} flop, "
                  f"{ROW_COLUMNS[name] * word + 8} B per pair)")


def _rss_now_mb():
    """Current resident set size [MB] (Linux /proc; nan elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError):
        return float("nan")


def single(N, sim_time, threads, repeat):
    """One resolution in this process (called in a fresh subprocess per N, so that the peak RSS
    is that of N alone).  Prints one JSON line."""
    import json

    from solver.runtime.threads import decide
    wait = decide(threads)  # the CLI's rule, before numba starts its threads
    numba.set_num_threads(threads)
    run_case(case_for(N, min(sim_time, 0.01)))  # compile / warm the cache
    case = case_for(N, sim_time)
    walls = []
    rss_mid = []
    for _ in range(repeat):
        wall, r = timed(case)
        walls.append(wall)
        rss_mid.append(_rss_now_mb())
    wall = statistics.median(walls)
    steps = r["stats"]["steps"]
    print(json.dumps({
        "N": N, "support": case.model["kernel_support"], "fluid": case.n_fluid, "steps": steps,
        "dt": sim_time / steps,
        "fps": case.n_fluid * steps / wall, "wall_per_sim": wall / sim_time, "walls": walls,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "rss_after_runs_mb": rss_mid, "rebuilds": r["stats"]["n_rebuilds"],
        "inner_rebuilds": r["stats"]["n_inner_rebuilds"], "backend": BACKEND,
        "gpu_peak_mb": GPU_PEAK[0], "load": os.getloadavg()[0], "wait": wait}))


def main(argv=None):
    import json
    import subprocess

    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, nargs="+", default=[10, 15, 20])
    ap.add_argument("--time", type=float, default=0.2, help="simulated seconds per run")
    ap.add_argument("--time40", type=float, default=0.02,
                    help="simulated seconds for N >= 40 (cost ~ N^4)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--precision", choices=("float64", "float32"), default=None,
                    help="model.precision of the pair loops (default: the model's default)")
    ap.add_argument("--support", default="auto",
                    help="model.kernel_support, 2h/dx (default auto: the resolution's rule)")
    ap.add_argument("--backend", choices=("cpu", "cuda"), default="cpu")
    ap.add_argument("--single", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    global PRECISION, SUPPORT, BACKEND
    PRECISION = args.precision
    BACKEND = args.backend
    SUPPORT = args.support if args.support == "auto" else float(args.support)
    if args.single is not None:
        single(args.single, args.time, args.threads, args.repeat)
        return
    print(f"backend {args.backend}, threads {args.threads} (layer {numba.config.THREADING_LAYER}, OMP_WAIT_POLICY="
          f"{os.environ.get('OMP_WAIT_POLICY')}), precision {case_for(10, 0.1).model['precision']}, "
          f"cpus {os.cpu_count()}, "
          f"load before {os.getloadavg()[0]:.2f}")
    print(f"{'N':>4} {'2h/dx':>5} {'fluid':>8} {'steps':>6} {'dt[s]':>9} {'fps/s':>10} {'wall/sim':>9} "
          f"{'peakRSS[MB]':>11} {'RSS/run[MB]':>14} {'load':>5}")
    for N in args.N:
        t = args.time40 if N >= 40 else args.time
        cmd = [sys.executable, __file__, "--single", str(N), "--time", str(t), "--threads",
               str(args.threads), "--repeat", str(args.repeat)]
        if args.precision is not None:
            cmd += ["--precision", args.precision]
        cmd += ["--support", str(args.support), "--backend", args.backend]
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
        d = json.loads(out.strip().splitlines()[-1])
        print(f"{N:4d} {d['support']:5g} {d['fluid']:8d} {d['steps']:6d} {d['dt']:9.3e} {d['fps']:10.3e} "
              f"{d['wall_per_sim']:9.2f} {d['peak_rss_mb']:11.0f} "
              f"{'/'.join(f'{x:.0f}' for x in d['rss_after_runs_mb']):>14} {d['load']:5.2f}"
              f"   (runs: {', '.join(f'{w:.2f}' for w in d['walls'])} s, sim {t} s"
              + (f", GPU peak {d['gpu_peak_mb']:.0f} MB" if args.backend == "cuda" else "") + ")")
        print(f"       threads: {d['wait']}")
        sys.stdout.flush()
    if args.profile:
        from solver.runtime.threads import decide
        print("threads:", decide(args.threads))
        numba.set_num_threads(args.threads)
        run_case(case_for(args.N[0], 0.01))
        profile(case_for(args.N[0], args.time))


if __name__ == "__main__":
    main()
