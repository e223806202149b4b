"""What a run costs: wall time and peak memory, before it runs (``sph-slosh info``, cluster requests).

The model (docs/performance.md, "Estimating a run"):

    wall = compile + (settling steps + run steps) x n_fluid x u(threads) x sharing x slosh

* steps: the settling phase at the acoustic step (it has no viscous term), the run at the
  smallest of the acoustic and viscous limits at t = 0, shortened so that every sample interval
  holds a whole number of steps (exactly what the time loop does);
* u(threads): the measured cost of one fluid-particle step on one thread, divided by the thread
  speed-up; the speed-up beyond the measured two threads is Amdahl's law with the serial fraction
  that the measured 2-thread speed-up implies (an assumption: it is likely pessimistic on a large
  node, which errs on the safe side for a scheduler request);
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
the reference campaign's benchmark files under reference_results/); another machine is faster or
slower by a constant factor, which ``speed_factor`` (or the environment variable
SPH_SLOSH_SPEED_FACTOR: wall-time multiplier) corrects.
"""
from __future__ import annotations

import math
import os

# -- measured constants ------------------------------------------------------------------------
# One fluid-particle step on one thread, particles at rest on the lattice, N >= 10: 1/1.24e5 s
# (benchmarks/last_run.txt, N = 10 and 20 on one thread: 1.236e5 and 1.254e5 fluid-particle-steps/s).
SECONDS_PER_PARTICLE_STEP = 1.0 / 1.245e5
# Speed-up of two threads over one (same file: N = 10 2.141e5 / 1.236e5, N = 20 2.161e5 / 1.254e5).
SPEEDUP_2_THREADS = 1.725
# Small resolutions cost more per particle (ghosts are a larger share, per-step overheads): the
# throughput relative to N = 10, measured with benchmarks/bench.py on one thread (N = 5: 0.85,
# N = 7: 0.93); it is 1 from N = 10 on (N = 10 to 40 within 10 %).
SMALL_N_THROUGHPUT = {2: 0.7, 3: 0.75, 4: 0.8, 5: 0.85, 6: 0.89, 7: 0.93, 8: 0.96, 9: 0.98}
# Sloshing over lattice: the reference campaign's N = 7 runs ran at 54 steps/s over the first
# period (liquid nearly at rest) and 45 steps/s on average over 70 periods: 1.2.
SLOSH_FACTOR = 1.2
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
# The relative error of the wall-time estimate against the measured campaign runs (docs).
UNCERTAINTY = 0.3


def thread_speedup(threads):
    """Speed-up over one thread: measured at 2, Amdahl's law with the implied serial fraction."""
    if threads <= 1:
        return 1.0
    serial = 2.0 / SPEEDUP_2_THREADS - 1.0
    return 1.0 / (serial + (1.0 - serial) / threads)


def speed_factor():
    try:
        return float(os.environ.get("SPH_SLOSH_SPEED_FACTOR", "1"))
    except ValueError:
        return 1.0


def step_counts(case):
    """(settling steps, run steps) the time loop will take (at the t = 0 limits)."""
    from .simulation import settling_time
    m = case.model
    two_h = 2 * case.h
    dt_ac = m["cfl"] * two_h / case.c0
    dt_diff = m["dt_viscous_factor"] * two_h ** 2 / (0.1 * case.h * case.c0)
    settle = math.ceil(settling_time(case) / min(dt_ac, dt_diff) - 1e-9)
    dt_visc = m["dt_viscous_factor"] * two_h ** 2 / case.nu
    dt = min(dt_ac, dt_visc)
    sample = case.output["sample_every_periods"] * case.period
    whole, rest = divmod(case.end_time, sample)
    if rest < 1e-9 * case.period:
        rest = 0.0
    steps = int(whole) * math.ceil(sample / dt - 1e-9) + (math.ceil(rest / dt - 1e-9) if rest else 0)
    return settle, steps


def kernels_cached():
    """Whether numba's cache holds compiled kernels of this solver (a warm start)."""
    folder = os.environ.get("NUMBA_CACHE_DIR")
    here = os.path.dirname(os.path.abspath(__file__))
    places = [os.path.join(here, "__pycache__")]
    if folder:
        places.append(folder)
    for p in places:
        for root, _, files in os.walk(p):
            if any(f.startswith("rates.") and f.endswith(".nbi") for f in files):
                return True
    return False


def estimate(case, threads=1, jobs=1, cached=None):
    """Wall time [s] and peak memory [MB] of one run; a dict with the parts."""
    settle, steps = step_counts(case)
    n = case.n_fluid
    small = SMALL_N_THROUGHPUT.get(case.resolution, 1.0) if case.resolution < 10 else 1.0
    per_step = n * SECONDS_PER_PARTICLE_STEP / small / thread_speedup(threads)
    per_step *= (1.0 + SHARING_FACTOR_PER_EXTRA_JOB * max(0, jobs - 1)) * speed_factor()
    cached = kernels_cached() if cached is None else cached
    compile_s = LOAD_SECONDS if cached else COMPILE_SECONDS
    settle_s = settle * per_step
    moving = case.amplitude > 0 or bool(case.initial_wave)
    run_s = steps * per_step * (SLOSH_FACTOR if moving else 1.0)
    return {"wall_s": compile_s + settle_s + run_s, "compile_s": compile_s, "settle_s": settle_s,
            "run_s": run_s, "settle_steps": settle, "steps": steps,
            "memory_mb": MEMORY_BASE_MB + MEMORY_PER_PARTICLE_MB * n, "cached": cached,
            "uncertainty": UNCERTAINTY}


CLUSTER_DEFAULTS = {"runtime_safety": 2.0, "memory_safety": 1.5, "max_runtime_hours": 72.0,
                    "node_memory_gb": 64.0}


def scheduler_request(case, threads, cluster=None):
    """Runtime [min] per submission, memory [MB] and the number of submissions for a cluster job.

    runtime = estimate x runtime_safety (cold numba cache: a job on a fresh node compiles),
    mem_mb = estimate x memory_safety; a run longer than max_runtime_hours is split into
    submissions that each resume from the checkpoint (SLURM's SIGTERM at the time limit makes the
    solver write one and exit)."""
    c = dict(CLUSTER_DEFAULTS, **(cluster or {}))
    est = estimate(case, threads, jobs=1, cached=False)
    total_min = est["wall_s"] * c["runtime_safety"] / 60.0
    max_min = c["max_runtime_hours"] * 60.0
    submissions = max(1, math.ceil(total_min / max_min))
    runtime = max(10, math.ceil(min(total_min, max_min)))
    mem_mb = max(1000, math.ceil(est["memory_mb"] * c["memory_safety"]))
    note = (f"estimate {est['wall_s'] / 3600:.3g} h on {threads} thread(s), "
            f"{est['memory_mb'] / 1e3:.3g} GB peak")
    return {"runtime": runtime, "mem_mb": mem_mb, "submissions": submissions,
            "estimate_s": est["wall_s"], "estimate_mb": est["memory_mb"], "note": note}


def format_seconds(s):
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.1f} min"
    if s < 48 * 3600:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"
