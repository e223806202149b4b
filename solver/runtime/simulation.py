"""The time loop of one case: settling, initial wave, RK4 steps, samples, snapshots, checks.

Observers (the recorder, the snapshot writer, the progress line) watch the loop; the numerics live in
``integrate.Solver``.  Steps are shortened so that they land exactly on sample and snapshot times,
so the time series are uniformly sampled.
"""
from __future__ import annotations

import logging
import math
import os
import sys
from dataclasses import dataclass

import numpy as np

from solver.case import Case
from solver.runtime.checks import check_budget, check_step
from solver.runtime.observers import (Checkpointer, LoopCounters, Progress, Recorder, Snapshots,
                                      root_attrs, write_snapshot)
from solver.runtime.output import OutputFile, write_xdmf
from solver.runtime.resume import open_checkpoint, resume
from solver.runtime.schedule import snapshot_times
from solver.runtime.settling import settling_phase, settling_start
from solver.runtime.stop import Interrupted
from solver.runtime.storage import OutputError
from solver.runtime.window_stop import WindowStop
from solver.sph.integrate import Solver, SolverError

log = logging.getLogger(__name__)


def output_paths(out_path):
    """(final, partial, checkpoint) paths of one run."""
    out_path = os.fspath(out_path)
    return out_path, out_path + ".partial", out_path + ".ckpt"


@dataclass
class RunContext:
    """Everything one run's loop and its observers share (built by :func:`run_case`)."""

    case: Case
    solver: Solver
    state: object
    loop: LoopCounters
    out: OutputFile | None
    paths: tuple  # (final, partial, checkpoint), or (None, None, None) without an output file
    resumed: bool
    stop: object
    threads: int
    settle_cache: str | None
    progress: bool
    log_stream: object
    rec: Recorder = None
    window_stop: WindowStop = None
    prog: Progress = None
    snaps: Snapshots = None
    ckpt: Checkpointer = None


def run_case(case: Case, out_path=None, progress=False, snapshot_extra=False, restart=False,
             stop=None, threads=1, log_stream=sys.stderr, settle_cache=None, backend=None):
    """Run one case.  Returns a dict: series (numpy arrays), state, solver, stats.

    With ``out_path`` the HDF5 file is written as the run goes, to ``OUT.h5.partial``, renamed to
    ``OUT.h5`` when the run ends (complete, or failed with the reason).  A checkpoint
    ``OUT.h5.ckpt`` is written every ``output.checkpoint_every_seconds`` of wall time (and
    ``checkpoint_every_periods`` of simulated time), in the settling phase as in the run, and when
    ``stop`` is set (a signal); if one exists when the run starts, the run resumes from it unless
    ``restart``.  ``settle_cache``: a folder of settled states (solver.runtime.settle_cache), or
    None. Raises SolverError when the run goes unstable, Interrupted after a stop request,
    ResumeError for a checkpoint of another case.  ``backend``: "cpu" or "cuda" (default:
    model.backend). ``snapshot_extra`` is accepted for compatibility and unused.

    The loop itself only steps; what happens around the steps is done by observers: ``Progress``
    (the progress line), ``Checkpointer`` (checkpoints, flushes, stop requests), ``Recorder`` (the
    samples), ``Snapshots``, and the instability checks (``check_step``, ``check_budget``).
    """
    ctx = _start(case, out_path, restart, stop, threads, log_stream, settle_cache, progress,
                 backend)
    status, reason = "failed", "interrupted"
    try:
        _steps(ctx)
        status, reason = "complete", ""
    except SolverError as exc:
        status, reason = "failed", str(exc)
        raise
    except Interrupted as exc:
        status, reason = "interrupted", str(exc)
        raise
    except OutputError as exc:
        status, reason = "interrupted", f"I/O error: {exc}"
        if ctx.out is not None and exc.path != ctx.paths[2] + ".tmp":
            # the partial file failed: a checkpoint (another file) may still fit and keeps the
            # progress; where it does not, the previous checkpoint stays
            try:
                ctx.ckpt.write(ctx.state, flush=False)
            except OutputError:
                pass
        raise
    except BaseException as exc:  # KeyboardInterrupt, MemoryError, OSError...: never complete
        status = "interrupted"
        st = ctx.state
        reason = f"interrupted at t = {st.t:.6g} s (step {st.step}): {type(exc).__name__}: {exc}"
        raise
    finally:
        wall = ctx.loop.wall()
        ctx.prog(ctx.state, force=True)
        stats = _finish(ctx, status, reason, wall)
    return {"series": ctx.rec.arrays(), "state": ctx.state, "solver": ctx.solver, "stats": stats}


def _start(case, out_path, restart, stop, threads, log_stream, settle_cache, progress, backend):
    """The run's context: a fresh start or a resume from the checkpoint, with its observers."""
    solver = Solver(case, backend or case.model["backend"])
    paths = output_paths(out_path) if out_path is not None else (None, None, None)
    ck = open_checkpoint(case, paths[2], restart, threads, log_stream)
    parent = None
    if ck is None and case.start_from is not None:  # a refined start (solver.runtime.refine)
        state, out, loop, parent = _refined_start(case, solver, paths, out_path, log_stream,
                                                  threads, settle_cache, progress)
    elif ck is None:
        loop = LoopCounters()
        state = settling_start(case)
        out = (OutputFile(paths[1], case, root_attrs(case, state, 0, solver.backend.name))
               if out_path is not None else None)
    else:
        if case.start_from is not None:
            _check_parent_unchanged(case, paths[1])
        state, out, loop = resume(case, solver, ck, paths[1], log_stream)
    ctx = RunContext(case, solver, state, loop, out, paths, ck is not None, stop, threads,
                     settle_cache, progress, log_stream)
    ctx.rec = Recorder(case, out)
    ctx.window_stop = WindowStop(case)
    if ck is not None and loop.phase == "run":
        ctx.rec.series = {k: list(v) for k, v in ck["series"].items()}
        ctx.rec.E_M0 = ck["loop"]["E_M0"]
    if parent is not None:
        ctx.rec.series = {k: list(v) for k, v in parent["series"].items()}
        # the budget carries on: E_M0 moves by the jump of E_M the refinement made at t
        ctx.rec.E_M0 = parent["E_M0"] + parent["E_M_jump"]
    ctx.prog = Progress(case, case.output["progress_every_seconds"], stream=log_stream,
                        enabled=progress)
    eps = 1e-9 * case.period
    # snapshots still to write (one at exactly the checkpoint time is written after resuming)
    fresh = ck is None and parent is None  # (a refined start begins at the parent's instant)
    ctx.snaps = Snapshots(case, out, solver, [t for t in snapshot_times(case)[0]
                                              if fresh or loop.phase == "settling"
                                              or t > state.t - eps])
    ctx.ckpt = Checkpointer(ctx, state.t)
    return ctx


def _refined_start(case, solver, paths, out_path, log_stream, threads, settle_cache, progress):
    """(state, output file, loop counters, parent) of a run that starts from another run's state
    refined to this case's resolution; the output holds the parent's samples before the instant."""
    from solver.runtime.parent import read_parent
    from solver.runtime.refine import SETTLED_MISFIT_WARN, parent_attrs, refined_state
    sf = case.start_from
    parent = read_parent(sf["run"], sf["time"], case)
    settled = coarse = None
    if sf.get("method") == "settled":  # the fine and the coarse discretisations' equilibria
        from solver.case import resolve
        from solver.runtime.refine import raw_of_case
        from solver.runtime.settling import settled_rest
        from solver.sph.integrate import Solver
        pcase = resolve(raw_of_case(parent["case"]))
        coarse = settled_rest(pcase, Solver(pcase, solver.backend.name), threads, settle_cache,
                              log_stream, progress)
        settled = settled_rest(case, solver, threads, settle_cache, log_stream, progress)
    state, report = refined_state(case, parent, settled, coarse)
    if report.get("refine_misfit", 0.0) > SETTLED_MISFIT_WARN:
        log.warning("start_from.method = settled: %.1f %% of the fine particles lie outside the "
                    "coarse liquid (stretch %.3g to %.3g): the scene's surface is not a stretched "
                    "flat one; the method lattice fits it", 100 * report["refine_misfit"],
                    report["refine_stretch_min"], report["refine_stretch_max"])
    parent["E_M_jump"] = (report["refine_E_K_fine"] + report["refine_E_P_fine"]
                          - report["refine_E_K_coarse"] - report["refine_E_P_coarse"])
    log_stream.write(
        f"[sph-slosh] refined from {sf['run']} at t = {parent['t']:.6g} s "
        f"({parent['t'] / case.period:.3f} T): N = {parent['resolution']} -> {case.resolution}, "
        f"{report['refine_parent_n']:,} -> {report['refine_n']:,} particles; E_K "
        f"{report['refine_E_K_coarse']:.5g} -> {report['refine_E_K_fine']:.5g} J, E_P "
        f"{report['refine_E_P_coarse']:.6g} -> {report['refine_E_P_fine']:.6g} J\n")
    loop = LoopCounters("run", parent["next_sample"], 0, 0.0)  # on the parent's sample grid
    out = None
    if out_path is not None:
        attrs = dict(root_attrs(case, state, 0, solver.backend.name), **parent_attrs(parent),
                     **report)
        attrs["n_fluid"] = len(state.pos)
        out = OutputFile(paths[1], case, attrs)
        n = parent["index"]
        for k in range(n):
            out.add_sample({key: v[k] for key, v in parent["series"].items()})
        out.flush()
    return state, out, loop, parent


def _check_parent_unchanged(case, partial):
    """A refined run resumed from its checkpoint: its parent must be the file it started from."""
    import h5py

    from solver.runtime.parent import RefineError, file_sha256
    try:
        with h5py.File(partial, "r") as f:
            recorded = f.attrs.get("parent_sha256")
    except OSError:
        return  # (the partial file is rebuilt from the checkpoint; nothing to compare)
    run = case.start_from["run"]
    if recorded is not None and (not os.path.isfile(run) or file_sha256(run) != recorded):
        raise RefineError(f"start_from.run '{run}': changed or gone since this run started from "
                          "it (its SHA-256 differs); restore it, or start again with --restart")


def _steps(ctx):
    """The settling phase (unless done) and the RK4 steps to the end time, landing on every
    sample time; ``ctx.state`` is the state throughout."""
    case, solver, loop, rec, snaps = ctx.case, ctx.solver, ctx.loop, ctx.rec, ctx.snaps
    stop, observers = ctx.stop, (ctx.prog, ctx.ckpt)
    sample_dt = case.output["sample_every_periods"] * case.period
    eps = 1e-9 * case.period
    if stop is not None:
        stop.compiling = True  # until the first step has run (StopRequest's message)

    def after_step(st):
        if stop is not None:
            stop.compiling = False
        for obs in observers:
            obs(st)

    if loop.phase == "settling":
        ctx.state = settling_phase(ctx, ctx.state, after_step)
    state = ctx.state
    ctx.prog.start(state.t, case.end_time, state.step)
    sums = solver.rates(state.t, state.pos, state.vel, state.rho, state.mass)
    while True:
        dt_lim, limit = solver.time_step(sums)
        check_step(case, solver, sums, dt_lim, state)
        stop_now = False
        if abs(state.t - loop.next_sample) < eps:
            rec.sample(solver, state, sums, dt_lim, limit)
            check_budget(case, rec, state)
            loop.next_sample += sample_dt
            # the measuring window converged (case key early_stop): the run ends here
            stop_now = ctx.window_stop.due(state.t) and ctx.window_stop(rec.series)
        snaps.at(state)
        if stop_now and state.t < case.end_time - eps:
            _stopped_early(ctx, state)
            return
        if state.t >= case.end_time - eps:
            if rec.series["t"][-1] < state.t - eps:  # the series always ends at the end
                rec.sample(solver, state, sums, dt_lim, limit)
                check_budget(case, rec, state)
            return
        # land on the next sample time or the end; a snapshot in between shortens the step,
        # one within eps of them is taken there (so snapshots never change the sampled steps)
        target = snaps.target(min(loop.next_sample, case.end_time))
        kick_at = solver.next_kick(state.t, eps)  # a linear motion table's next row
        if kick_at < target - eps:
            target = kick_at
        n = max(1, math.ceil((target - state.t) / dt_lim - 1e-9))
        dt = (target - state.t) / n
        solver.dt_limit_counts[limit] += 1
        solver.step(state, dt, sums)
        if n == 1 and abs(state.t - kick_at) < eps:
            solver.kick(state)
        sums = solver.rates(state.t, state.pos, state.vel, state.rho, state.mass)
        after_step(state)


def _stopped_early(ctx, state):
    """The window converged before the end time: say so, keep the final state as a snapshot (as
    at the end time) and record why in the output's attributes (written when it closes)."""
    ws = ctx.window_stop
    if ctx.out is not None and not abs(ctx.out.last_snapshot_time - state.t) < 1e-9 * ctx.case.period:
        write_snapshot(ctx.out, ctx.case, ctx.solver, state)
    ctx.log_stream.write(f"[sph-slosh] early stop at t = {state.t:.6g} s "
                         f"({state.t / ctx.case.period:.2f} T) of {ctx.case.end_time:.6g} s: "
                         f"{ws.result['reason']}\n")


def _finish(ctx, status, reason, wall):
    """The run's statistics; with an output file: close it with its status and, when the run has
    ended (complete or failed), rename it into place and drop the checkpoint."""
    solver, state, rec, loop, out = ctx.solver, ctx.state, ctx.rec, ctx.loop, ctx.out
    final, partial, ckpt_path = ctx.paths
    resumed = ctx.resumed
    z_max = rec.series.get("z_max", [np.nan])
    stats = {"steps": state.step, "wall_seconds": wall, "n_rebuilds": solver.n_rebuilds,
             "n_inner_rebuilds": solver.n_inner_rebuilds,
             "max_z": float(np.max(z_max)) if len(z_max) else np.nan,
             "settling_steps": loop.settling_steps, "n_reflections": state.n_reflections,
             "dt_limit_counts": dict(solver.dt_limit_counts), "resumed": resumed}
    if out is not None:
        governing = max(solver.dt_limit_counts, key=solver.dt_limit_counts.get)
        ws = ctx.window_stop
        extra = {}
        if ws.rule is not None:  # the window's start and why the run stopped (or did not)
            extra = {"early_stop_window_start": ws.t_start, "stopped_early": bool(
                status == "complete" and state.t < ctx.case.end_time - 1e-9 * ctx.case.period)}
            if ws.result is not None:
                extra["early_stop_reason"] = ws.result["reason"]
        try:
            out.close(status, reason=reason, steps=state.step, wall_seconds=wall, **extra,
                      n_rebuilds=solver.n_rebuilds, n_inner_rebuilds=solver.n_inner_rebuilds,
                      n_reflections=state.n_reflections,
                      dt_governing_limit=governing,
                      dt_limit_counts=str(dict(solver.dt_limit_counts)))
        except OutputError as exc:  # disk full while closing: keep the checkpoint, report
            if status in ("complete", "failed"):
                log.error("could not finalise %s: %s", partial, exc)
                raise
            return stats  # (the run stops on an error already; the partial file stays)
        if status in ("complete", "failed"):
            # the run has ended: the result file appears in one rename, the checkpoint goes (the
            # sidecar first: if it cannot be written, the checkpoint is still there to resume)
            write_xdmf(partial, as_path=final)
            os.replace(partial, final)
            from solver.runtime.checkpoint import previous_path
            for p in (ckpt_path, previous_path(ckpt_path)):
                if os.path.exists(p):
                    os.remove(p)
    return stats
