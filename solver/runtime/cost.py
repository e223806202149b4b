"""What a run costs: wall time and peak memory, before it runs (``sph-slosh info``, cluster requests).

The model (docs/performance.md, "Estimating a run"):

    wall = compile + (settling steps + run steps) x n_fluid x u(threads) x sharing x slosh

* steps: the settling phase at the acoustic step (it has no viscous term), the run at the
  smallest of the acoustic and viscous limits at t = 0, shortened so that every sample interval
  holds a whole number of steps (exactly what the time loop does);
* u(threads): the measured cost of one fluid-particle step on one thread, divided by the thread
  speed-up: Amdahl's law with the measured serial share of a step (it predicts the measured
  2-thread speed-up within 5 %; beyond two threads it is an extrapolation);
* sharing: several jobs on one machine (a campaign runs ``cores / threads_per_run`` jobs at once)
  slow each other down (memory bandwidth, shared caches); the factor was measured;
* slosh: a sloshing liquid costs more per step than the lattice at rest (the neighbour lists are
  rebuilt every few steps, the free surface has more ghost pairs); measured over whole campaign
  runs;
* compile: the numba kernels compile on the first run after an install or a solver change
  (measured), then load from the cache in about a second.

Peak memory is a base (interpreter, numba, compiled kernels) plus a cost per fluid particle
(particle rows, neighbour lists, ghosts), both fitted to the benchmark's peak RSS at N = 10-40.

The constants below were measured on the 2-core development machine (benchmarks/last_run.txt and
the campaigns' benchmark files under benchmarks/calibration_*); another machine is faster or
slower by a roughly constant factor: ``sph-slosh calibrate`` measures it (one thread, the
benchmark case, ~10 s) and stores it for ``info`` and the cluster requests; the environment
variable SPH_SLOSH_SPEED_FACTOR (a wall-time multiplier) overrides it.
"""
from __future__ import annotations

import math
import os

# -- measured constants ------------------------------------------------------------------------
# One fluid-particle step on one thread, particles at rest on the lattice, N >= 10: 1/3.12e5 s,
# the development machine of 2026-12-20 (a 2-core AMD EPYC VM) with the current pair loops:
# benchmarks/bench.py at N = 10 and 20 on one thread gave 3.121e5 and 3.133e5
# fluid-particle-steps/s, `sph-slosh calibrate` 3.03e5 and 3.21e5 before and after the campaign of
# benchmarks/calibration_2026-12-20 (benchmarks/last_run.txt).
SECONDS_PER_PARTICLE_STEP = 1.0 / 3.12e5
# The share of a step outside the parallel kernels on one thread (Python per stage, the serial
# part of the neighbour search): benchmarks/bench.py --profile at N = 10, 3.4 %. The thread
# speed-up is Amdahl's law with it: 1.93 at 2 threads, where 1.86-1.96 (N = 10) and 1.86-2.0
# (N = 20) were measured (docs/performance.md, 2026-12-20); beyond 2 threads it is not measured
# (no machine with more cores has been available), and the waits between the ~40 parallel
# regions of a step grow with the threads.
SERIAL_FRACTION = 0.034
# Small resolutions cost more per particle (ghosts are a larger share, per-step overheads): the
# throughput relative to N = 10, measured with benchmarks/bench.py on one thread (N = 5: 0.85,
# N = 7: 0.93); it is 1 from N = 10 on (N = 10 to 40 within 10 %).
SMALL_N_THROUGHPUT = {2: 0.7, 3: 0.75, 4: 0.8, 5: 0.85, 6: 0.89, 7: 0.93, 8: 0.96, 9: 0.98}
# Sloshing over lattice, by resolution: the reference campaign's (v0.1.0, 2026-12-13) runs ran at
# 54 (N = 7) and 136-145 (N = 5) steps/s over the first periods (liquid nearly at rest) and at 45
# and 129-134 steps/s on average over 70 periods: 1.2 at N = 7, 1.05 at N = 5 (the neighbour
# lists are rebuilt every few steps once the liquid sloshes); the default campaign of
# benchmarks/calibration_2026-12-20 (N = 5 and 7, the current pair loops) still fits them
# (-20 % to +24 %). At N = 10 the paper's castor-oil case (25 periods, 2h = 3.3 dx, 2 threads,
# 2026-12-20) took 198 s, 186 s of them after the settling, against 126 s with 1.2: 1.75. A
# profile of a strongly sloshing N = 10 run shows why: a Verlet rebuild every 3.7 steps and an
# inner refresh every 1.5 (19 % of the time, partly serial) and the pair loops 26 % slower per
# pair than on the lattice (not the particles' memory order: a late N = 14 state ran its pair
# loops no faster in cell order).  Linear in N in between, constant beyond 10.  At N = 14 the
# castor-oil case (85 periods, 2 threads, before the one-pass list build) took 3029 s against the
# 42.0 min this gives (-17 %, inside the +-30 %); the one-pass build makes the list upkeep (about
# a third of that run) ~1.8x cheaper, so real runs now come in somewhat under these factors
# (not refitted: no whole run with the new build has been timed on a quiet machine yet).
# Refitted on 2026-12-24 on the whole runs of the refinement work timed on a quiet machine
# (docs/performance.md, "Estimating a run"): sunflower oil N = 14, 0 -> 55 T, 1920 s against
# 1643 s with 1.75: 2.05 at N = 14 (the castor-oil N = 14 run of 85 T above: 3029 s against
# 2952 s with it), constant beyond (the swirl sets the list upkeep, not N).
SLOSH_FACTOR = {5: 1.05, 7: 1.2, 10: 1.75, 14: 2.05}
# A run that starts from a refined state (start_from) spends all its steps in the parent's
# established, swirling and breaking flow, which costs more per step than a whole run's average
# (a ramp from rest and a planar stage first): the castor-oil N = 12 -> 14 run (30 T, quiet) took
# 1339 s against 880 s with 1.75, i.e. a factor 2.66, 1.30 times that of a whole run at N = 14;
# the sunflower-oil N = 14 -> 20 run 5145 s against 3335 s (2.70; a test job beside it for 18 of
# its 86 min).  Both ran before the cut candidate scan and the branch-free fills of the list
# builds, which make a swirling N = 14 step about 14 % cheaper (benchmarks/swirl_profile.py).
ESTABLISHED_FLOW_FACTOR = 1.27


def slosh_factor(n):
    points = sorted(SLOSH_FACTOR.items())
    if n <= points[0][0]:
        return points[0][1]
    for (n0, f0), (n1, f1) in zip(points, points[1:]):
        if n <= n1:
            return f0 + (f1 - f0) * (n - n0) / (n1 - n0)
    return points[-1][1]
def run_slosh(case):
    """The slosh factor of a run's steps: slosh_factor for a forced or disturbed liquid (1 at
    rest), times ESTABLISHED_FLOW_FACTOR for a run that starts from a refined state."""
    if getattr(case, "start_from", None) is not None:  # the parent's established flow throughout
        return slosh_factor(case.resolution) * ESTABLISHED_FLOW_FACTOR
    return slosh_factor(case.resolution) if case.moving else 1.0


# Two single-thread jobs on the two cores of the development machine (the campaign): the first
# period of the N = 7 runs took 18.5 ms per step, 1.55 times the single-job lattice cost.
SHARING_FACTOR_PER_EXTRA_JOB = 0.55
# numba compilation of every kernel on a cold cache, and loading them from a warm one [s].
COMPILE_SECONDS = 25.0
LOAD_SECONDS = 2.0
# Peak RSS [MB] = base + per fluid particle (benchmark peak RSS at N = 10, 15, 20, 40:
# 175, 205, 256, 903 MB for 4,000-249,640 particles).
MEMORY_BASE_MB = 163.0
MEMORY_PER_PARTICLE_MB = 2.96e-3
# Kernel support: the constants above were measured at 2h = 2.7 dx; the pair loops (~85 % of a
# step, the benchmark's profile) grow with the neighbour count ~ (s / 2.7)^3, the rest does not:
# per-step cost x 1 + 0.85 ((s / 2.7)^3 - 1) (the larger time step of a larger support is in
# step_counts).  Measured on the study's N = 6 runs: 2h = 3.0 dx costs 1.21x the wall time of
# 2.7 dx; this model gives 1.19x.
SUPPORT_REFERENCE = 2.7
PAIR_LOOP_SHARE = 0.85


# Memory per particle grows less (the neighbour lists, not the particle rows): peak RSS above the
# base at N = 20 (30,420 particles, benchmarks/bench.py --time 0.01, one thread, 2026-12-15):
# 47 MB with 2.7 dx, 73 MB with 3.3 dx, i.e. x 1 + 0.66 ((s / 2.7)^3 - 1).
MEMORY_NEIGHBOUR_SHARE = 0.66


# What a run holds besides the particles: the cell grid of the neighbour search (one int64 start
# per cell of side `reach`, twice for the ghost search) and the time series, kept as Python lists
# of floats (~32 B a value) and once more as arrays in every checkpoint (8 B), ~80 series.
CELL_BYTES = 16.0
SERIES_COUNT = 80
SERIES_VALUE_BYTES = 40.0


def memory_mb(case):
    """Peak memory [MB] of a run, from the case alone (nothing allocated)."""
    from solver.runtime.schedule import sample_count
    from solver.sph.discretisation import Discretisation
    d = Discretisation.of(case)
    particles = MEMORY_PER_PARTICLE_MB * case.n_fluid * support_factor(
        case.model["kernel_support"], MEMORY_NEIGHBOUR_SHARE)
    r = d.reach
    cells = ((case.length + 2 * r) / r + 1) * ((case.width + 2 * r) / r + 1) * (
        (case.height + 2 * r) / r + 1)
    series = sample_count(case) * SERIES_COUNT * SERIES_VALUE_BYTES
    table = 0
    if getattr(case, "motion", None) is not None:  # a motion table, its spline and its copy
        from solver.physics.motion import table_bytes, table_rows
        table = table_bytes(table_rows(case.motion["file"]), 1 + len(case.motion["columns"]))
    return MEMORY_BASE_MB + particles + (cells * CELL_BYTES + series + table) / 1e6


def _proc_status_mb(*keys):
    """{key: MB} of /proc/self/status lines (VmSize, VmRSS, VmData, ...); empty off Linux."""
    out = {}
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                k, _, v = line.partition(":")
                if k in keys:
                    out[k] = int(v.split()[0]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    return out


def memory_limits_mb():
    """[(MB this process may still take, what sets it, hard)] for every limit that can be read:
    MemAvailable (not hard: an estimate may be wrong and --max-memory overrides it), a cgroup
    limit, ``ulimit -v`` (RLIMIT_AS) and RLIMIT_DATA (hard: the kernel enforces them).  A
    process limit counts what the process has mapped already: left = limit - VmSize + VmRSS, as
    the peak estimates include the resident baseline."""
    limits = []
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    limits.append((int(line.split()[1]) / 1024.0, "available on this machine",
                                   False))
                    break
    except (OSError, ValueError, IndexError):
        pass
    for limit_f, used_f in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                            ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                             "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            with open(limit_f, encoding="ascii") as fh:
                text = fh.read().strip()
            if text == "max":
                continue
            with open(used_f, encoding="ascii") as fh:
                used = int(fh.read().strip())
            left = (int(text) - used) / 1e6
            if left < 1e9:  # (a huge number means no limit)
                limits.append((left, "left under the cgroup's memory limit", True))
        except (OSError, ValueError):
            continue
    try:
        import resource
    except ImportError:  # not POSIX
        return limits
    vm = _proc_status_mb("VmSize", "VmRSS", "VmData")
    for rl, name, mapped in ((resource.RLIMIT_AS, "ulimit -v (RLIMIT_AS)", "VmSize"),
                             (resource.RLIMIT_DATA, "ulimit -d (RLIMIT_DATA)", "VmData")):
        soft, _ = resource.getrlimit(rl)
        if soft == resource.RLIM_INFINITY or soft < 0:
            continue
        left = soft / 2**20 - vm.get(mapped, 0.0) + vm.get("VmRSS", 0.0)
        limits.append((max(left, 0.0), f"left under {name}", True))
    return limits


def available_memory_mb():
    """Memory this process may still take [MB]: the smallest of MemAvailable, a cgroup limit and
    the process limits (memory_limits_mb); None where none can be read."""
    limits = memory_limits_mb()
    return min(v for v, _, _ in limits) if limits else None


def parse_memory(text):
    """'64G', '2000M', '512MB', '1.5GB' or a number of MB -> MB."""
    t = str(text).strip().upper().rstrip("B")
    scale = {"K": 1e-3, "M": 1.0, "G": 1e3, "T": 1e6}
    try:
        if t and t[-1] in scale:
            v = float(t[:-1]) * scale[t[-1]]
        else:
            v = float(t)
    except ValueError:
        v = -1.0
    if not (v > 0 and math.isfinite(v)):
        raise ValueError(f"--max-memory: got '{text}'; allowed: a size such as 2000M, 64G or a "
                         "number of MB")
    return v


def support_factor(support, share=PAIR_LOOP_SHARE):
    return 1.0 + share * ((float(support) / SUPPORT_REFERENCE) ** 3 - 1.0)


# The relative error of the wall-time estimate against the measured campaign runs (docs).
UNCERTAINTY = 0.3


def thread_speedup(threads):
    """Speed-up over one thread: Amdahl's law with the measured serial fraction."""
    if threads <= 1:
        return 1.0
    return 1.0 / (SERIAL_FRACTION + (1.0 - SERIAL_FRACTION) / threads)


def step_counts(case):
    """(settling steps, run steps) the time loop will take (at the t = 0 limits)."""
    from solver.runtime.settling import settling_time
    from solver.sph.discretisation import Discretisation
    d = Discretisation.of(case)
    dt_ac = d.dt_acoustic
    dt_diff = d.dt_diffusion(d.settling.delta_const)  # the settling phase's constant delta
    settle = math.ceil(settling_time(case) / min(dt_ac, dt_diff) - 1e-9)
    dt_visc = d.dt_viscous(case.nu)
    dt = min(dt_ac, dt_visc)
    sample = case.output["sample_every_periods"] * case.period
    span = case.end_time
    if getattr(case, "start_from", None) is not None:  # a refined start: no settling, and only
        settle, span = 0, case.end_time - case.start_from["time"]  # from the parent's instant on
    whole, rest = divmod(span, sample)
    if rest < 1e-9 * case.period:
        rest = 0.0
    steps = int(whole) * math.ceil(sample / dt - 1e-9) + (math.ceil(rest / dt - 1e-9) if rest else 0)
    return settle, steps


def kernels_cached():
    """Whether numba's cache holds compiled kernels of this solver (a warm start)."""
    from solver.sph import rates
    folder = os.environ.get("NUMBA_CACHE_DIR")
    places = [os.path.join(os.path.dirname(os.path.abspath(rates.__file__)), "__pycache__")]
    if folder:
        places.append(folder)
    for p in places:
        for root, _, files in os.walk(p):
            if any(f.startswith("rates.") and f.endswith(".nbi") for f in files):
                return True
    return False


def estimate(case, threads=1, jobs=1, cached=None, speed=None):
    """Wall time [s] and peak memory [MB] of one run; a dict with the parts."""
    settle, steps = step_counts(case)
    n = case.n_fluid
    small = SMALL_N_THROUGHPUT.get(case.resolution, 1.0) if case.resolution < 10 else 1.0
    per_step = (n * SECONDS_PER_PARTICLE_STEP / small / thread_speedup(threads)
                * support_factor(case.model["kernel_support"]))
    factor, factor_source = speed_factor() if speed is None else (speed, "given")
    per_step *= (1.0 + SHARING_FACTOR_PER_EXTRA_JOB * max(0, jobs - 1)) * factor
    cached = kernels_cached() if cached is None else cached
    compile_s = LOAD_SECONDS if cached else COMPILE_SECONDS
    settle_s = settle * per_step
    run_s = steps * per_step * run_slosh(case)
    return {"wall_s": compile_s + settle_s + run_s, "compile_s": compile_s, "settle_s": settle_s,
            "run_s": run_s, "settle_steps": settle, "steps": steps,
            "memory_mb": memory_mb(case), "cached": cached,
            "uncertainty": UNCERTAINTY, "speed_factor": factor, "speed_source": factor_source}


CLUSTER_DEFAULTS = {"runtime_safety": 2.0, "memory_safety": 1.5, "max_runtime_hours": 72.0,
                    "node_memory_gb": 64.0, "speed_factor": 1.0}

# The cuda backend's throughput [fluid-particle steps per second] for the scheduler's runtime
# request.  NOT MEASURED: no GPU has been available yet (docs/backends.md); this is the
# backend's design target on one H100, used until benchmarks/gpu_check.sh gives a number (cluster config key
# gpu_fluid_particle_steps_per_s overrides it).
GPU_FLUID_PARTICLE_STEPS_PER_S = 2.0e7
GPU_COMPILE_SECONDS = 120.0  # numba compiling the kernels on a fresh node (not measured either)


def gpu_estimate(case, fps=None):
    """Wall time [s] of one run on the cuda backend from an assumed throughput, and host memory
    [MB] (the host keeps the state and builds the neighbour lists: as a cpu run)."""
    fps = fps or GPU_FLUID_PARTICLE_STEPS_PER_S
    settle, steps = step_counts(case)
    run_s = steps * case.n_fluid / fps * run_slosh(case)
    est = estimate(case, 1, jobs=1, cached=False, speed=1.0)
    return {"wall_s": GPU_COMPILE_SECONDS + settle * case.n_fluid / fps + run_s,
            "memory_mb": est["memory_mb"], "fps": fps}


def scheduler_request(case, threads, cluster=None):
    """Runtime [min] per submission, memory [MB] and the number of submissions for a cluster job.

    runtime = estimate x runtime_safety (cold numba cache: a job on a fresh node compiles),
    mem_mb = estimate x memory_safety; a run longer than max_runtime_hours is split into
    submissions that each resume from the checkpoint (SLURM's SIGTERM at the time limit makes the
    solver write one and exit).  The compute node's speed is cluster.speed_factor (a wall-time
    multiplier against the development machine; default 1), not the calibration of the machine
    that submits."""
    c = dict(CLUSTER_DEFAULTS, **(cluster or {}))
    gpu = case.model.get("backend") == "cuda"
    if gpu:
        est = gpu_estimate(case, c.get("gpu_fluid_particle_steps_per_s"))
    else:
        est = estimate(case, threads, jobs=1, cached=False, speed=c["speed_factor"])
    total_min = est["wall_s"] * c["runtime_safety"] / 60.0
    max_min = c["max_runtime_hours"] * 60.0
    submissions = max(1, math.ceil(total_min / max_min))
    runtime = max(10, math.ceil(min(total_min, max_min)))
    mem_mb = max(1000, math.ceil(est["memory_mb"] * c["memory_safety"]))
    if gpu:
        note = (f"estimate {est['wall_s'] / 3600:.3g} h on one GPU at an assumed (not measured) "
                f"{est['fps']:.3g} fluid-particle steps/s, {est['memory_mb'] / 1e3:.3g} GB host peak")
    else:
        note = (f"estimate {est['wall_s'] / 3600:.3g} h on {threads} thread(s), "
                f"{est['memory_mb'] / 1e3:.3g} GB peak")
    return {"runtime": runtime, "mem_mb": mem_mb, "submissions": submissions,
            "estimate_s": est["wall_s"], "estimate_mb": est["memory_mb"], "note": note,
            "gpus": 1 if gpu else 0}


def format_seconds(s):
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.1f} min"
    if s < 48 * 3600:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"


# -- this machine's speed ------------------------------------------------------------------------
CALIBRATION_ENV = "SPH_SLOSH_CALIBRATION"


def calibration_path():
    """$SPH_SLOSH_CALIBRATION, else $XDG_CACHE_HOME/sph-slosh/calibration.json (~/.cache/...)."""
    if os.environ.get(CALIBRATION_ENV):
        return os.environ[CALIBRATION_ENV]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "sph-slosh", "calibration.json")


def measure_speed(seconds_simulated=0.2):
    """Fluid-particle-steps per second of the benchmark case (the paper's tank, water, N = 10,
    from the lattice, no settling) on one thread, after a warm-up; returns a dict."""
    import platform
    import time

    import numba

    from solver.case import resolve
    from solver.case.raw import PAPER_FILL_HEIGHT, PAPER_FORCING, PAPER_TANK, raw_case
    from solver.runtime.simulation import run_case

    raw = raw_case(PAPER_TANK, PAPER_FILL_HEIGHT, "water", 10, forcing=PAPER_FORCING,
                   model={"settling_time": 0, "settling_jitter": 0, "kernel_support": 2.7},
                   output={"sample_every_periods": 0.05, "snapshot_every_periods": None})
    saved = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        run_case(resolve(dict(raw, end_time=0.02)))  # compile / load the kernels
        case = resolve(dict(raw, end_time=seconds_simulated))
        t0 = time.perf_counter()
        r = run_case(case)
        wall = time.perf_counter() - t0
    finally:
        numba.set_num_threads(saved)
    fps = case.n_fluid * r["stats"]["steps"] / wall
    return {"fluid_particle_steps_per_s": fps, "speed_factor": (1.0 / SECONDS_PER_PARTICLE_STEP) / fps,
            "machine": platform.processor() or platform.machine(), "node": platform.node(),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "load_average": os.getloadavg()[0] if hasattr(os, "getloadavg") else None}


def speed_factor():
    """Wall-time multiplier of this machine against the development machine the constants were
    measured on: $SPH_SLOSH_SPEED_FACTOR, else the file `sph-slosh calibrate` wrote, else 1."""
    if os.environ.get("SPH_SLOSH_SPEED_FACTOR"):
        try:
            return float(os.environ["SPH_SLOSH_SPEED_FACTOR"]), "SPH_SLOSH_SPEED_FACTOR"
        except ValueError:
            pass
    p = calibration_path()
    if os.path.exists(p):
        import json
        try:
            with open(p, encoding="utf-8") as fh:
                return float(json.load(fh)["speed_factor"]), p
        except (OSError, ValueError, KeyError):
            pass
    return 1.0, None
