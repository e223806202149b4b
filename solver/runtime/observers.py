"""The observers of the time loop: the recorder of the samples, the progress line, the
checkpointer (checkpoints, flushes, stop requests) and the snapshot writer, with the loop's
own counters."""
from __future__ import annotations

import json
import math
import sys
import time

import numpy as np

from solver.case import Case
from solver.runtime.output import PROBE_PREFIX, OutputFile
from solver.runtime.stop import Interrupted
from solver.sph import diagnostics as dg
from solver.sph.diagnostics import S
from solver.sph.eos import pressure
from solver.sph.frame import rotation_accelerations
from solver.sph.integrate import DT_LIMITS, INTEGRATED, Solver, State


class Recorder:
    """Collects the time-series samples (and forwards them to the output file)."""

    def __init__(self, case: Case, out: OutputFile | None):
        self.case, self.out = case, out
        self.series = {}
        self.E_M0 = None

    def sample(self, solver: Solver, state: State, sums, dt_next, limit):
        s = sums
        p_n, p_n72, resid72 = dg.derived_powers(s)
        E_M = s[S["E_K"]] + s[S["E_P"]]
        if self.E_M0 is None:
            self.E_M0 = E_M
        w = state.works
        W_NF = w.get("W_NF", 0.0)
        x_tank = solver.forcing.position(state.t)
        a_tank = solver.forcing.acceleration(state.t)
        eta = dg.wall_probe_elevations(state.pos, self.case)
        acc, wall_acc = solver.backend.fluid_accelerations()
        body, _, rot = solver.frame_terms(state.t)
        if rot is not None:  # the global balance without the rotating frame's terms
            acc = acc - rotation_accelerations(state.pos, state.vel, *rot)
        mom, mom_g = dg.moments(state.pos, state.mass, acc, wall_acc, body, solver.pivot)
        row = {
            "t": state.t, "E_K": s[S["E_K"]], "E_P": s[S["E_P"]], "E_M": E_M, "E_C": s[S["E_C"]],
            "W_NF": W_NF, "P_NF": s[S["P_NF"]], "P_V": s[S["P_V"]], "P_V_turb": s[S["P_V_turb"]],
            "P_V_wall": s[S["P_V_wall"]], "P_V_turb_wall": s[S["P_V_turb_wall"]],
            "P_N": p_n,
            "E_diss": w.get("E_V", 0.0) + w.get("E_V_turb", 0.0) + w.get("E_N", 0.0),
            "E_diss_balance": W_NF - (E_M - self.E_M0),
            "F_x": s[S["F_x"]], "F_y": s[S["F_y"]], "F_z": s[S["F_z"]],
            "F_global_x": s[S["Fg_x"]], "F_global_y": s[S["Fg_y"]], "F_global_z": s[S["Fg_z"]],
            "M_x": mom[0], "M_y": mom[1], "M_z": mom[2],
            "M_global_x": mom_g[0], "M_global_y": mom_g[1], "M_global_z": mom_g[2],
            "x_tank": x_tank[0], "y_tank": x_tank[1], "a_tank": a_tank[0], "a_tank_y": a_tank[1],
            "dt": dt_next, "dt_limit": float(DT_LIMITS.index(limit)),
            "P_D": s[S["P_D"]], "P_shift_C": s[S["P_shift_C"]], "P_shift_M": s[S["P_shift_M"]],
            "P_shift_g": s[S["P_shift_g"]], "P_wall": s[S["P_wall"]], "dE_C": s[S["dE_C"]],
            "P_N_residual_error": resid72 - p_n72,
            "E_V": w.get("E_V", 0.0), "E_V_turb": w.get("E_V_turb", 0.0), "E_N": w.get("E_N", 0.0),
            "x_cm": s[S["x_cm"]], "y_cm": s[S["y_cm"]], "z_cm": s[S["z_cm"]],
            "max_speed": s[S["max_speed"]], "rho_min": s[S["rho_min"]], "rho_max": s[S["rho_max"]],
            "nu_t_max": s[S["nu_t_max"]], "nu_delta_max": s[S["nu_delta_max"]],
            "eta_x0": eta[0], "eta_xL": eta[1], "eta_y0": eta[2], "eta_yW": eta[3],
            "n_reflections": float(state.n_reflections), "step": float(state.step),
            "z_max": float(state.pos[:, 2].max()),
        }
        for k in INTEGRATED:
            if k not in row:
                row[k] = w.get(k, 0.0)
        if solver.rotating:  # the tank's attitude [deg]
            ang = np.degrees(solver.forcing.angles_at(state.t))
            row.update(roll=ang[0], pitch=ang[1], yaw=ang[2])
        probes = self.case.output["probes"]
        if probes:
            rows = solver.backend.rows() if any(p["type"] == "pressure" for p in probes) else None
            for p in probes:
                if p["type"] == "elevation":
                    v = dg.gauge_elevation(state.pos, self.case, p["x"], p["y"])
                else:
                    v = dg.probe_pressure(*rows, solver.disc.h, p["position"])
                row[PROBE_PREFIX + p["name"]] = v
        n = len(self.series.get("t", ()))
        for k, v in row.items():
            if k not in self.series and n:
                # a series this version adds, in a run resumed from an older checkpoint: nan
                # before the resume, so that every series stays as long as t
                self.series[k] = [math.nan] * n
                if self.out is not None:
                    self.out.pad_series(k, n)
            self.series.setdefault(k, []).append(v)
        if self.out is not None:
            self.out.add_sample(row)

    def arrays(self):
        return {k: np.asarray(v) for k, v in self.series.items()}


class Progress:
    """The progress line: phase, simulated time, steps/s and ETA of this process's own work (a
    resumed run counts from where it resumed, not from step 0)."""

    def __init__(self, case: Case, every, stream=sys.stderr, enabled=True):
        self.case, self.every, self.stream, self.enabled = case, every, stream, enabled
        self.start(0.0, case.end_time, 0)

    def start(self, t_from, t_end, step, phase="run", t_phase=None):
        """Count a phase from (t_from, step) on, in this process; ``t_phase``: where the phase
        began (the settling phase: t < 0 up to t_end = 0), for the percentage."""
        self.t_from, self.t_end, self.step0, self.phase = t_from, t_end, step, phase
        self.t_phase = t_from if t_phase is None else t_phase
        self.t0 = self.last = time.perf_counter()

    def __call__(self, state: State, force=False):
        now = time.perf_counter()
        if not self.enabled or (now - self.last < self.every and not force):
            return
        self.last = now
        wall = now - self.t0
        done = state.t - self.t_from
        rate = (state.step - self.step0) / wall if wall > 0 else 0.0
        eta = wall * (self.t_end - state.t) / done if done > 0 else float("nan")
        if self.phase == "settling":
            span = (self.t_end - self.t_phase) or 1.0
            head = (f"settling: t = {state.t:8.4f} s of {self.t_phase:.4f} -> 0 s "
                    f"({100 * (state.t - self.t_phase) / span:5.1f} %)")
        else:
            head = (f"t = {state.t:8.4f} s ({100 * state.t / self.case.end_time:5.1f} %, "
                    f"{state.t / self.case.period:6.2f} T)")
        self.stream.write(f"[sph-slosh] {head}  step {state.step}  {rate:6.1f} steps/s  "
                          f"wall {wall:7.1f} s  ETA {eta:7.1f} s\n")
        self.stream.flush()


class LoopCounters:
    """The time loop's own state (what a checkpoint stores besides the particles and the lists)."""

    def __init__(self, phase="settling", next_sample=0.0, settling_steps=0, wall_before=0.0):
        self.phase, self.next_sample = phase, next_sample
        self.settling_steps, self.wall_before = settling_steps, wall_before
        self.wall0 = time.perf_counter()

    def wall(self):
        return self.wall_before + time.perf_counter() - self.wall0


class Checkpointer:
    """Observer of every step (both phases): the periodic checkpoint (every
    ``checkpoint_every_seconds`` of wall time, every ``checkpoint_every_periods`` in the run), the
    flush of the partial output, and the stop requests (a checkpoint, then Interrupted)."""

    def __init__(self, ctx, t_start):
        """``ctx``: the run's RunContext (solver.runtime.simulation); ``t_start``: the time the
        run starts (or resumes) at."""
        case = ctx.case
        self.case, self.out, self.path, self.solver = case, ctx.out, ctx.paths[2], ctx.solver
        self.rec, self.loop, self.stop, self.threads = ctx.rec, ctx.loop, ctx.stop, ctx.threads
        self.eps = 1e-9 * case.period
        self.every_wall = case.output["checkpoint_every_seconds"]
        self.every_sim = (case.output["checkpoint_every_periods"] * case.period
                          if case.output["checkpoint_every_periods"] else math.inf)
        self.next_sim = ((math.floor(max(t_start, 0.0) / self.every_sim + 1e-9) + 1) * self.every_sim
                         if self.every_sim < math.inf else math.inf)
        self.last = self.last_flush = time.perf_counter()

    def write(self, state, flush=True):
        from solver.runtime.checkpoint import write_checkpoint
        loop, rec = self.loop, self.rec
        if flush:
            self.out.flush()
        write_checkpoint(self.path, self.case, state, self.solver, {
            "phase": loop.phase, "next_sample": loop.next_sample,
            "n_samples": len(rec.series.get("t", [])),
            "n_snapshots": self.out.n_snap, "E_M0": rec.E_M0,
            "settling_steps": loop.settling_steps, "wall_seconds": loop.wall()}, rec.series,
            self.threads)

    def __call__(self, state):
        signum = self.stop.signum if self.stop is not None else 0
        if self.out is None:
            if signum:
                raise Interrupted(signum, state.t, state.step, checkpoint=False)
            return
        now = time.perf_counter()
        if (signum or now - self.last >= self.every_wall
                or (self.loop.phase == "run" and state.t >= self.next_sim - self.eps)):
            self.write(state)
            self.last = self.last_flush = time.perf_counter()
            while self.next_sim <= state.t + self.eps:
                self.next_sim += self.every_sim
            if signum:
                raise Interrupted(signum, state.t, state.step)
        elif now - self.last_flush > 30.0:
            self.out.flush()
            self.last_flush = time.perf_counter()


class Snapshots:
    """The snapshots still to write: the loop shortens a step to land on the next one and calls
    ``at`` at every step boundary (the final state is always one, snapshot_times)."""

    def __init__(self, case, out, solver, times):
        self.case, self.out, self.solver, self.times = case, out, solver, list(times)
        self.eps = 1e-9 * case.period

    def target(self, target):
        """The next step end: ``target``, or the next snapshot if it comes first."""
        if self.times and self.times[0] < target - self.eps:
            return self.times[0]
        return target

    def at(self, state):
        if self.times and abs(state.t - self.times[0]) < self.eps:
            self.times.pop(0)
            if self.out is not None:
                write_snapshot(self.out, self.case, self.solver, state)


def write_snapshot(out, case, solver, state):
    nf = state.pos.shape[0]
    p = pressure(case.c0 * case.c0, state.rho, case.rho0)
    # what a refinement from this snapshot needs beside the fields (solver.runtime.refine): the
    # integrated works, the step and the reflections at this instant
    out.add_snapshot(state.t, state.pos, state.vel, p, state.rho,
                     extra={"lambda": solver.lam[:nf].copy(), "mass": state.mass},
                     attrs={"works": json.dumps(state.works), "step": state.step,
                            "n_reflections": state.n_reflections})


def root_attrs(case, state, n_settle, backend):
    """Root attributes of the output file known when it is created."""
    return {"n_fluid": case.n_fluid, "dx": case.dx, "h": case.h, "c0": case.c0,
            "mass": float(state.mass.sum()), "rho0": case.rho0, "nu": case.nu,
            "boundary": case.boundary, "turbulence": case.turbulence,
            "settling_steps": n_settle, "backend": backend}
