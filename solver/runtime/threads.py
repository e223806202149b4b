"""How the threads of a parallel run wait between parallel regions (the OpenMP wait policy).

A step runs ~40 parallel regions (about 10 per RK stage).  Between two of them the worker threads
either spin (and start the next region at once) or sleep (and must be woken by the kernel).  Both
were measured on the 2-core development VM (paper tank, water, N = 10, 2.7 dx, 2 threads,
benchmarks/bench.py, 2026-12-19, wall seconds per simulated second):

| machine | spin (GOMP default) | passive (sleep) | one thread |
|---|---|---|---|
| idle | 11.2-12.6 | 13.0-27.3 | 15.5-24.4 |
| one core busy with another run | 35-55 | 23.2 | 20.9 |

Waking a sleeping thread costs up to ~0.6 ms there (a virtual machine; it varied between
sittings), so on free cores spinning is up to 2.4x faster and never slower, and on a busy machine
the spinning threads steal the cores from the work and it is the other way round.  ``decide`` therefore looks at the machine before the threads start: with as
many idle cores as threads, the threads spin (libgomp's default: ``GOMP_SPINCOUNT`` 300000, then
sleep); otherwise they sleep (``OMP_WAIT_POLICY=passive``).  A policy set by the user
(OMP_WAIT_POLICY, GOMP_SPINCOUNT, or NUMBA_THREADING_LAYER) is kept.  The choice must be made
before numba starts its threads (the first parallel call, or numba.get/set_num_threads).
"""
from __future__ import annotations

import os
import time

USER_KEYS = ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT", "NUMBA_THREADING_LAYER")


def idle_cpus(interval=0.25):
    """Idle CPUs over ``interval`` seconds (from /proc/stat), or None where it cannot be read."""
    def sample():
        with open("/proc/stat", encoding="ascii") as fh:
            parts = fh.readline().split()[1:]
        vals = [int(v) for v in parts]
        idle = vals[3] + (vals[4] if len(vals) > 4 else 0)
        return idle, sum(vals[:8])
    try:
        i0, t0 = sample()
        time.sleep(interval)
        i1, t1 = sample()
    except (OSError, ValueError, IndexError):
        return None
    if t1 <= t0:
        return None
    return (os.cpu_count() or 1) * (i1 - i0) / (t1 - t0)


def decide(threads, environ=os.environ, idle=None):
    """Set the wait policy for ``threads`` threads in ``environ``; returns a one-line reason."""
    given = [k for k in USER_KEYS if environ.get(k)]
    if given:
        return "as set in the environment (" + ", ".join(f"{k}={environ[k]}" for k in given) + ")"
    cpus = os.cpu_count() or 1
    threads = cpus if threads is None else threads
    if threads <= 1:
        return "one thread: no waiting"
    idle = idle_cpus() if idle is None else idle
    if idle is None:
        return "the machine's load is unknown here: the OpenMP default (spin, then sleep)"
    if idle >= threads - 0.5:
        return (f"{idle:.1f} of {cpus} cores idle at the start: the threads spin between "
                "parallel regions (the OpenMP default; set OMP_WAIT_POLICY=passive on a machine "
                "that other jobs will share)")
    environ["OMP_WAIT_POLICY"] = "passive"
    return (f"{idle:.1f} of {cpus} cores idle at the start, {threads} threads: the threads sleep "
            "between parallel regions (OMP_WAIT_POLICY=passive; spinning would take the cores "
            "from the other jobs); fewer threads may be faster")
