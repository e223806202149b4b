"""The settling phase before t = 0 (docs/model.md, "Settling"): the damped run from the
lattice, its duration and start, the settle cache, and the initial wave applied after it."""
from __future__ import annotations

import logging
import math
import time

import numpy as np

from solver.case import Case
from solver.runtime.stop import Interrupted
from solver.sph.diagnostics import S
from solver.sph.initial import apply_initial_wave, hydrostatic_state
from solver.sph.integrate import Solver, SolverError, State

log = logging.getLogger(__name__)


SETTLE_DAMPING = 2.0  # velocity damping time of the settling phase, in units of 1/sigma1


def settle(solver: Solver, state: State, damping_time, after_step=None):
    """Settling before t = 0 (docs/model.md 6.3): constant delta = 0.1, velocity damping, no viscous
    term, free-slip walls, zero tank acceleration; from ``state.t`` (< 0) to t = 0.

    ``after_step(state)`` is called after every step (progress, stop requests, checkpoints: it may
    raise to stop the phase, leaving ``state`` resumable: the settling continues from it).  At the
    end positions and densities are kept, velocities zeroed, and t, step, works and reflections
    reset.  Returns the number of settling steps (``state.step`` counts them during the phase).
    """
    solver.settling = True
    try:
        if state.t < -1e-12:
            sums = solver.rates(state.t, state.pos, state.vel, state.rho, state.mass)
        while state.t < -1e-12:
            dt, _ = solver.time_step(sums)
            dt = min(dt, 0.0 - state.t)
            solver.step(state, dt, sums)
            state.vel *= math.exp(-dt / damping_time)
            sums = solver.rates(state.t, state.pos, state.vel, state.rho, state.mass)
            if sums[S["finite"]] == 0.0:
                raise SolverError(f"non-finite values during the settling phase at t = {state.t:.6g} s "
                                  f"(step {state.step})")
            if after_step is not None:
                after_step(state)
    finally:
        solver.settling = False
    n = state.step
    state.vel[:] = 0.0
    state.t, state.step, state.works, state.n_reflections = 0.0, 0, {}, 0
    return n


def settling_time(case: Case):
    """Duration of the settling phase [s] (docs/model.md 6.3).

    The cubic lattice is not a stable arrangement under gravity (and under the shifting law): left
    alone it rearranges, disorder growing from round-off for ~4 s and then releasing ~1e-4 m g H/2
    as kinetic energy in the middle of a run (measured on the 0.4 x 0.3 x 0.15 m rest case at
    N = 5).  The settling phase makes it happen first: the lattice is jittered by
    ``settling_jitter`` dx, shifting (if on) acts with the resonant-scene strength U_max = c0/10,
    velocities are damped with time constant 2/sigma1.  auto: two natural periods T1, at least
    500 dx/c0; 10 acoustic periods H/c0 without jitter.  (The phase has no viscous term, so its
    step is the acoustic one whatever the liquid.)
    """
    st = case.model["settling_time"]
    if st != "auto":
        return float(st)
    if case.model["settling_jitter"] == 0:
        return 10.0 * case.depth / case.c0
    return max(2.0 * case.T1, 500.0 * case.dx / case.c0)


SETTLE_JITTER_SEED = 12345


def settling_start(case: Case):
    """The jittered hydrostatic lattice at t = -settling_time (the start of the settling phase)."""
    pos, vel, rho, mass = hydrostatic_state(case)
    state = State(pos, vel, rho, mass)
    jitter = case.model["settling_jitter"]
    if jitter > 0:
        rng = np.random.default_rng(SETTLE_JITTER_SEED)
        state.pos += jitter * case.dx * rng.uniform(-1.0, 1.0, state.pos.shape)
    state.t = -settling_time(case)
    return state


def settling_damping(case: Case):
    return SETTLE_DAMPING / case.sigma1


def apply_wave(case: Case, solver: Solver, state: State):
    """The optional standing wave of the case (zero velocity), after the settling."""
    if case.initial_wave:
        state.pos, state.rho, state.mass = apply_initial_wave(case, state.pos, state.rho, state.mass)
        solver.invalidate_lists()  # positions jumped: rebuild ghosts and neighbour lists


def settling_phase(ctx, state, after_step):
    """The settling phase (fresh or resumed), or its result from the settle cache; then the
    initial wave.  Returns the state at t = 0. ``ctx``: the run's RunContext
    (solver.runtime.simulation)."""
    case, solver, loop, out, stop = ctx.case, ctx.solver, ctx.loop, ctx.out, ctx.stop
    threads, settle_cache, prog = ctx.threads, ctx.settle_cache, ctx.prog
    progress, log_stream = ctx.progress, ctx.log_stream
    from solver.runtime.settle_cache import SettleCache, restore, settle_inputs, settle_key
    t_kern = time.perf_counter()
    if progress:
        log_stream.write("[sph-slosh] loading the numba kernels (compiled on the first run "
                         "after an install or a solver change, then cached) ...\n")
        log_stream.flush()
    cache = SettleCache(settle_cache)
    inputs = settle_inputs(case, threads, settling_time(case), settling_damping(case))
    key = settle_key(inputs)
    if settling_time(case) == 0:  # nothing to share: no cache file, no lock
        cache = SettleCache(None)
    cached = cache.load(key)  # (a disabled cache: None; its lock and store do nothing)
    if cached is None:
        with cache.lock(key, stop, log_stream if progress else None) as got:
            if not got:  # a signal while waiting for another job: nothing to save yet
                raise Interrupted(stop.signum, state.t, state.step, checkpoint=False)
            cached = cache.load(key)  # the other job may have stored it meanwhile
            if cached is None:
                loop.settling_steps = _run_settling(case, solver, state, prog, after_step, t_kern,
                                                    progress, log_stream)
                _store_settled(cache, key, inputs, state, solver, loop.settling_steps)
    if cached is not None:
        state = restore(solver, State, cached)
        loop.settling_steps = cached["steps"]
        if progress:
            log_stream.write(f"[sph-slosh] settled state ({loop.settling_steps} steps) read from the "
                             f"cache {cache.path(key)}\n")
    if out is not None:
        out.set_attrs(settling_steps=loop.settling_steps)
    loop.phase = "run"
    apply_wave(case, solver, state)
    return state


def settled_rest(case, solver, threads, settle_cache, log_stream, progress):
    """(pos, rho, mass) of the case's settled state at rest at t = 0 (no initial wave), from the
    settle cache or settled here; the solver's lists are left to be rebuilt for the next state
    (the refinement method ``settled``, solver.runtime.refine)."""
    from solver.runtime.settle_cache import SettleCache, settle_inputs, settle_key
    cache = SettleCache(settle_cache if settling_time(case) > 0 else None)
    inputs = settle_inputs(case, threads, settling_time(case), settling_damping(case))
    key = settle_key(inputs)
    d = cache.load(key)
    if d is None:
        if progress:
            log_stream.write(f"[sph-slosh] settling the fine case at rest "
                             f"({settling_time(case):.4g} s) for the refined state\n")
            log_stream.flush()
        state = settling_start(case)
        steps = settle(solver, state, settling_damping(case))
        _store_settled(cache, key, inputs, state, solver, steps)
        d = {"pos": state.pos, "rho": state.rho, "mass": state.mass}
    elif progress:
        log_stream.write(f"[sph-slosh] the fine case's settled state read from the cache "
                         f"{cache.path(key)}\n")
    solver.invalidate_lists()
    return d["pos"].copy(), d["rho"].copy(), d["mass"].copy()


def _store_settled(cache, key, inputs, state, solver, n_settle):
    """Store the settled state; a cache that cannot be written costs a warning, not the run."""
    try:
        cache.store(key, inputs, state, solver, n_settle)
    except OSError as exc:
        log.warning("could not store the settled state in %s (%s); the run goes on", cache.folder,
                    exc)


def _run_settling(case, solver, state, prog, after_step, t_kern, progress, log_stream):
    """The settling phase from ``state`` (fresh or resumed), with progress and stop checks."""
    prog.start(state.t, 0.0, state.step, "settling", -settling_time(case))
    first = [True]

    def hook(st):
        if first[0]:
            first[0] = False
            if progress:
                log_stream.write(f"[sph-slosh] kernels ready after {time.perf_counter() - t_kern:.1f} s;"
                                 f" settling {settling_time(case):.4g} s before t = 0\n")
                log_stream.flush()
        after_step(st)

    return settle(solver, state, settling_damping(case), after_step=hook)
