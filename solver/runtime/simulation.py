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
import time

import numpy as np

from solver.case import Case
from solver.physics.constants import G
from solver.runtime.output import PROBE_PREFIX, OutputFile, write_xdmf
from solver.runtime.storage import OutputError
from solver.sph import diagnostics as dg
from solver.sph.diagnostics import S
from solver.sph.initial import apply_initial_wave, hydrostatic_state
from solver.sph.integrate import DT_LIMITS, INTEGRATED, Solver, SolverError, State

log = logging.getLogger(__name__)

RHO_BAND = (0.5, 2.0)  # densities outside rho0 * band mean the run has gone unstable
DT_COLLAPSE = 1e-3  # a step below this fraction of the acoustic step means collapse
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
            acc = acc - dg.rotation_accelerations(state.pos, state.vel, *rot)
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


SNAPSHOTS_AUTO_COUNT = 20  # output.snapshot_every_periods: auto gives about this many snapshots


def snapshot_cadence(case: Case):
    """Snapshot interval [s] of output.snapshot_every_periods (auto: every max(1, round(D/20))
    forcing periods for a run of D periods), or None."""
    every = case.output["snapshot_every_periods"]
    if every is None:
        return None
    if every == "auto":
        every = max(1, round(case.end_time / case.period / SNAPSHOTS_AUTO_COUNT))
    return every * case.period


MAX_SNAPSHOTS = 100_000  # more snapshots than this is an input error, whatever the disk


def snapshot_count(case: Case):
    """An upper bound of the number of snapshots a run writes, without listing them."""
    o = case.output
    step = snapshot_cadence(case)
    cadence = int(case.end_time / step + 1e-9) + 1 if step else 0
    return cadence + len(o["snapshot_times"]) + len(o["snapshot_periods"]) + 1


def sample_count(case: Case):
    """The number of time-series samples of a run."""
    return int(case.end_time / (case.output["sample_every_periods"] * case.period) + 1e-9) + 2


def snapshot_times(case: Case):
    """(times within [0, end], requested times beyond the end).  The final state is always one.
    Raises CaseError for more than MAX_SNAPSHOTS (an interval far too short)."""
    from solver.case import CaseError
    n = snapshot_count(case)
    if n > MAX_SNAPSHOTS:
        raise CaseError(f"output.snapshot_every_periods = {case.output['snapshot_every_periods']}: "
                        f"gives {n:.3g} snapshots in {case.end_time / case.period:.4g} periods; "
                        f"allowed: at most {MAX_SNAPSHOTS} (a larger interval, or null for none)")
    o = case.output
    times = set(o["snapshot_times"]) | {p * case.period for p in o["snapshot_periods"]}
    step = snapshot_cadence(case)
    if step:
        times |= {k * step for k in range(int(case.end_time / step + 1e-9) + 1)}
    eps = 1e-9 * case.period
    beyond = sorted(t for t in times if t > case.end_time + eps)
    inside = sorted(t for t in times if 0.0 <= t <= case.end_time + eps)
    if not inside or inside[-1] < case.end_time - eps:
        inside.append(case.end_time)
    return inside, beyond


def case_warnings(case: Case):
    """Things in a valid case a user should hear about before the run (one line each)."""
    out = []
    _, beyond = snapshot_times(case)
    if beyond:
        out.append(f"output: {len(beyond)} snapshot time(s) after the end of the run "
                   f"({case.end_time:.6g} s = {case.end_time / case.period:.4g} T) will not be "
                   f"written: {', '.join(f'{t:.6g} s' for t in beyond[:5])}"
                   + (" ..." if len(beyond) > 5 else ""))
    return out


def _worst_particle(case: Case, state: State):
    """(index, description) of the particle that tripped an instability check, for the message."""
    pos, vel, rho = state.pos, state.vel, state.rho
    bad = ~(np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1) & np.isfinite(rho))
    if bad.any():
        i = int(np.argmax(bad))
        return i, f"particle {i}: position {pos[i]}, velocity {vel[i]}, density {rho[i]:.6g}"
    box = np.array([case.length, case.width, case.height])
    out = np.maximum(np.max(-pos, axis=1), np.max(pos - box, axis=1))
    if out.max() > 0:
        i = int(np.argmax(out))
        return i, f"particle {i} at {np.array2string(pos[i], precision=4)} m, {out[i]:.3g} m outside"
    dev = np.abs(rho / case.rho0 - 1.0)
    i = int(np.argmax(dev))
    return i, (f"particle {i}: density {rho[i]:.6g} kg/m^3 = {rho[i] / case.rho0:.4g} rho0 at "
               f"{np.array2string(pos[i], precision=4)} m")


BUDGET_BROKEN = 0.5  # |E_diss - E_diss_balance| above this fraction of the energies: stop


def _check_budget(case: Case, rec: Recorder, state: State):
    """Stop the run when the two routes to the dissipated energy disagree grossly.

    E_diss (integrated dissipation powers) and W_NF - (E_M - E_M(0)) differ by the time-integration
    error only (< 1 % in every sound run measured); a time step far beyond the acoustic limit can
    keep positions and densities finite while the integrated powers run away (seen at cfl = 2: 237 J
    against 0.45 J), so a completed run would otherwise look valid."""
    e = rec.series["E_diss"][-1]
    b = rec.series["E_diss_balance"][-1]
    e_ref = float(state.mass.sum()) * G * case.depth / 2
    scale = max(abs(e), abs(b), 1e-3 * e_ref)
    if abs(e - b) > BUDGET_BROKEN * scale:
        speed = np.linalg.norm(state.vel, axis=1)
        i = int(np.argmax(speed))
        raise SolverError(
            f"energy budget broken at t = {state.t:.6g} s (step {state.step}): E_diss = {e:.4g} J "
            f"from the dissipation powers against W_NF - dE_M = {b:.4g} J; the time integration is "
            f"no longer accurate (time step too large? cfl = {case.model['cfl']}); fastest "
            f"particle {i}: |u| = {speed[i]:.4g} m/s at {np.array2string(state.pos[i], precision=4)} m")


def _check(case: Case, solver: Solver, sums, dt, state: State):
    """Stop the run (SolverError) on NaN/inf, a particle 2h outside the tank, densities out of
    the band, or a collapsed time step; the message names time, step, particle and quantity."""
    t, step = state.t, state.step
    where = f"at t = {t + 0.0:.6g} s (step {step})"
    if sums[S["finite"]] == 0.0:
        _, who = _worst_particle(case, state)
        raise SolverError(f"non-finite position, velocity, density or rate {where}; {who}")
    if sums[S["n_outside"]] > 0:
        _, who = _worst_particle(case, state)
        raise SolverError(f"{int(sums[S['n_outside']])} particle(s) left the tank by more than 2h "
                          f"{where}; {who}")
    lo, hi = sums[S["rho_min"]] / case.rho0, sums[S["rho_max"]] / case.rho0
    if lo < RHO_BAND[0] or hi > RHO_BAND[1]:
        _, who = _worst_particle(case, state)
        raise SolverError(f"density out of the band {RHO_BAND} rho0 (min {lo:.4g}, max {hi:.4g}) "
                          f"{where}; {who}")
    dt_ac = solver.disc.dt_acoustic
    if dt < DT_COLLAPSE * dt_ac:
        raise SolverError(f"time step collapsed to {dt:.3g} s (acoustic {dt_ac:.3g} s) {where}")


class StopRequest:
    """Set by the CLI's signal handlers; the time loop checks it after every step.

    The first signal is acknowledged at once on ``stream`` (the loop stops after the current step,
    or after the numba compilation when the kernels are still compiling: ``compiling`` is set by
    the loop meanwhile).  A second signal exits at once (``os._exit(128 + signum)``), without a new
    checkpoint: the last one written is kept."""

    def __init__(self, stream=None):
        self.signum = 0
        self.stream = stream
        self.compiling = False

    def __call__(self, signum, frame=None):
        if self.signum and self.stream is not None:
            self._say(f"second signal ({signum}): exiting now without a checkpoint (the last one "
                      "written, if any, is kept)")
            os._exit(128 + signum)
        self.signum = signum
        if self.stream is not None:
            when = ("after the compilation of the kernels" if self.compiling else
                    "at the end of the current step")
            self._say(f"signal {signum} received: stopping {when} (send it again to exit at once)")

    def _say(self, text):
        try:
            self.stream.write(f"[sph-slosh] {text}\n")
            self.stream.flush()
        except (OSError, ValueError):
            pass


class Interrupted(RuntimeError):
    """The run was stopped by a signal (after writing a checkpoint, where it had an output)."""

    def __init__(self, signum, t, step, checkpoint=True):
        then = ("checkpoint written, rerun the same command to resume" if checkpoint else
                "no checkpoint written (nothing to save yet); rerun the same command to start")
        super().__init__(f"stopped by signal {signum} at t = {t:.6g} s (step {step}); {then}")
        self.signum = signum


class ResumeError(ValueError):
    """A checkpoint exists but does not belong to this case (exit code 2)."""


def output_paths(out_path):
    """(final, partial, checkpoint) paths of one run."""
    out_path = os.fspath(out_path)
    return out_path, out_path + ".partial", out_path + ".ckpt"


class _Loop:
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

    def __init__(self, case, out, path, solver, rec, loop, stop, threads, t_start):
        self.case, self.out, self.path, self.solver = case, out, path, solver
        self.rec, self.loop, self.stop, self.threads = rec, loop, stop, threads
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
                _write_snapshot(self.out, self.case, self.solver, state)


def _resume(case, solver, ck, partial, log_stream):
    """(state, output file, loop) of a run resumed from the checkpoint ``ck``."""
    loop_d = ck["loop"]
    loop = _Loop(loop_d.get("phase", "run"), loop_d.get("next_sample", 0.0),
                 loop_d.get("settling_steps", 0), loop_d.get("wall_seconds", 0.0))
    state = State(ck["pos"], ck["vel"], ck["rho"], ck["mass"], ck["t"], ck["step"],
                  ck["works"], ck["n_reflections"])
    solver.restore_neighbour_list(ck["ref_pos"], ck["inner_ref"], state.rho, state.mass)
    solver.n_rebuilds = ck["n_rebuilds"]
    solver.n_inner_rebuilds = ck["n_inner_rebuilds"]
    solver.dt_limit_counts.update(ck["dt_limit_counts"])
    out = None
    if partial is not None:
        lost = []
        try:
            out = OutputFile.reopen(partial, loop_d["n_samples"], loop_d["n_snapshots"],
                                    ck["series"])
            lost = out.missing
            before = str(out.f.attrs.get("backend", "cpu"))
            if solver.backend.name not in before.split(","):  # resumed on another backend
                out.set_attrs(backend=f"{before},{solver.backend.name}")
        except OutputError:
            raise
        except (OSError, KeyError, ValueError) as exc:  # partial file missing or damaged
            log.warning("partial output unusable (%s): rewritten from the checkpoint; snapshots "
                        "before t = %.6g s are lost", exc, state.t)
            out = OutputFile(partial, case, _root_attrs(case, state, loop.settling_steps,
                                                        solver.backend.name))
            for k in range(loop_d["n_samples"]):
                out.add_sample({key: v[k] for key, v in ck["series"].items()})
            out.flush()
            out.n_snap = loop_d["n_snapshots"]
            lost = list(range(loop_d["n_snapshots"]))
        if lost:
            _record_missing(case, out, lost, log_stream)
    where = " (settling phase, before t = 0)" if loop.phase == "settling" else ""
    log_stream.write(f"[sph-slosh] resuming from the checkpoint{where} at t = {state.t:.6g} s "
                     f"({state.t / case.period:.3f} T), step {state.step}\n")
    return state, out, loop


def _open_checkpoint(case, ckpt_path, restart, threads, log_stream=sys.stderr):
    """The checkpoint to resume from, or None (``restart`` deletes it).

    The checkpoint is verified first (checkpoint.read_checkpoint); a damaged one is moved aside
    to ``<name>.damaged`` with one line on ``log_stream``, and the previous checkpoint
    (``OUT.h5.ckpt.prev``) is tried next; with neither, the run starts from t = 0 (the settled
    state comes from the cache where it has it)."""
    from solver.runtime.checkpoint import (
        CheckpointDamaged,
        CheckpointFormatError,
        case_hash,
        previous_path,
        read_checkpoint,
    )
    if ckpt_path is None:
        return None
    candidates = [p for p in (ckpt_path, previous_path(ckpt_path)) if os.path.exists(p)]
    if restart:
        for p in candidates:
            os.remove(p)
        return None
    for i, path in enumerate(candidates):
        try:
            ck = read_checkpoint(path)
        except CheckpointFormatError as exc:
            raise ResumeError(f"{exc}; rerun with --restart to start over") from None
        except CheckpointDamaged as exc:
            aside = path + ".damaged"
            os.replace(path, aside)
            fallback = ("the previous checkpoint" if i + 1 < len(candidates) else
                        "the start (t = 0; a cached settled state is used where there is one)")
            log_stream.write(f"[sph-slosh] warning: {exc}; moved to {aside}, resuming from "
                             f"{fallback}\n")
            continue
        if ck["case_hash"] != case_hash(case):
            raise ResumeError(
                f"checkpoint '{path}' was written for a different case (the case file or "
                "an option changed since); rerun with --restart to start over, or restore the case")
        if ck["threads"] != threads:
            log.warning("resuming with %d thread(s), the checkpoint was written with %d: results "
                        "will not be bitwise equal to an uninterrupted run", threads, ck["threads"])
        return ck
    return None


def _record_missing(case, out, lost, log_stream):
    """Record in the output the snapshots a damaged partial file lost (attributes
    snapshots_missing: their count, snapshots_missing_t: their times [s])."""
    times = snapshot_times(case)[0]
    lost_t = [times[k] for k in lost if k < len(times)]
    before = list(out.f.attrs.get("snapshots_missing_t", []))
    all_t = sorted(set(before) | set(lost_t))
    out.set_attrs(snapshots_missing=len(all_t), snapshots_missing_t=np.asarray(all_t, dtype=float))
    log_stream.write(f"[sph-slosh] warning: {len(lost_t)} snapshot(s) lost with the damaged partial "
                     f"file (t = {', '.join(f'{t:.6g}' for t in lost_t[:5])}"
                     f"{' ...' if len(lost_t) > 5 else ''} s); recorded in the output as "
                     "snapshots_missing\n")


def run_case(case: Case, out_path=None, progress=False, snapshot_extra=False, restart=False,
             stop=None, threads=1, log_stream=sys.stderr, settle_cache=None, backend=None):
    """Run one case.  Returns a dict: series (numpy arrays), state, solver, stats.

    With ``out_path`` the HDF5 file is written as the run goes, to ``OUT.h5.partial``, renamed to
    ``OUT.h5`` when the run ends (complete, or failed with the reason).  A checkpoint
    ``OUT.h5.ckpt`` is written every ``output.checkpoint_every_seconds`` of wall time (and
    ``checkpoint_every_periods`` of simulated time), in the settling phase as in the run, and when
    ``stop`` is set (a signal); if one exists when the run starts, the run resumes from it unless
    ``restart``.  ``settle_cache``: a folder of settled states (solver.settle_cache), or None.
    Raises SolverError when the run goes unstable, Interrupted after a stop request, ResumeError
    for a checkpoint of another case.  ``backend``: "cpu" or "cuda" (default: model.backend).

    The loop itself only steps; what happens around the steps is done by observers: ``Progress``
    (the progress line), ``Checkpointer`` (checkpoints, flushes, stop requests), ``Recorder`` (the
    samples), ``Snapshots``, and the instability checks (``_check``, ``_check_budget``).
    """
    solver = Solver(case, backend or case.model["backend"])
    final = partial = ckpt_path = None
    if out_path is not None:
        final, partial, ckpt_path = output_paths(out_path)
    ck = _open_checkpoint(case, ckpt_path, restart, threads, log_stream)
    if ck is None:
        loop = _Loop()
        state = settling_start(case)
        out = (OutputFile(partial, case, _root_attrs(case, state, 0, solver.backend.name))
               if out_path is not None else None)
    else:
        state, out, loop = _resume(case, solver, ck, partial, log_stream)
    rec = Recorder(case, out)
    if ck is not None and loop.phase == "run":
        rec.series = {k: list(v) for k, v in ck["series"].items()}
        rec.E_M0 = ck["loop"]["E_M0"]
    prog = Progress(case, case.output["progress_every_seconds"], stream=log_stream, enabled=progress)
    sample_dt = case.output["sample_every_periods"] * case.period
    eps = 1e-9 * case.period
    # snapshots still to write (one at exactly the checkpoint time is written after resuming)
    snaps = Snapshots(case, out, solver, [t for t in snapshot_times(case)[0]
                                          if ck is None or loop.phase == "settling"
                                          or t > state.t - eps])
    ckpt = Checkpointer(case, out, ckpt_path, solver, rec, loop, stop, threads, state.t)
    observers = (prog, ckpt)

    if stop is not None:
        stop.compiling = True  # until the first step has run (StopRequest's message)

    def after_step(st):
        if stop is not None:
            stop.compiling = False
        for obs in observers:
            obs(st)

    status, reason = "failed", "interrupted"
    try:
        if loop.phase == "settling":
            state = _settling_phase(case, solver, state, loop, out, stop, threads, settle_cache,
                                    prog, after_step, progress, log_stream)
        prog.start(state.t, case.end_time, state.step)
        sums = solver.rates(state.t, state.pos, state.vel, state.rho, state.mass)
        while True:
            dt_lim, limit = solver.time_step(sums)
            _check(case, solver, sums, dt_lim, state)
            if abs(state.t - loop.next_sample) < eps:
                rec.sample(solver, state, sums, dt_lim, limit)
                _check_budget(case, rec, state)
                loop.next_sample += sample_dt
            snaps.at(state)
            if state.t >= case.end_time - eps:
                if rec.series["t"][-1] < state.t - eps:  # the series always ends at the end
                    rec.sample(solver, state, sums, dt_lim, limit)
                    _check_budget(case, rec, state)
                break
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
        status, reason = "complete", ""
    except SolverError as exc:
        status, reason = "failed", str(exc)
        raise
    except Interrupted as exc:
        status, reason = "interrupted", str(exc)
        raise
    except OutputError as exc:
        status, reason = "interrupted", f"I/O error: {exc}"
        if out is not None and exc.path != ckpt_path + ".tmp":
            # the partial file failed: a checkpoint (another file) may still fit and keeps the
            # progress; where it does not, the previous checkpoint stays
            try:
                ckpt.write(state, flush=False)
            except OutputError:
                pass
        raise
    except BaseException as exc:  # KeyboardInterrupt, MemoryError, OSError...: never complete
        status = "interrupted"
        reason = f"interrupted at t = {state.t:.6g} s (step {state.step}): {type(exc).__name__}: {exc}"
        raise
    finally:
        wall = loop.wall()
        prog(state, force=True)
        stats = _finish(case, solver, state, rec, loop, out, status, reason, wall, ck is not None,
                        partial, final, ckpt_path)
    return {"series": rec.arrays(), "state": state, "solver": solver, "stats": stats}


def _settling_phase(case, solver, state, loop, out, stop, threads, settle_cache, prog, after_step,
                    progress, log_stream):
    """The settling phase (fresh or resumed), or its result from the settle cache; then the
    initial wave.  Returns the state at t = 0."""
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


def _finish(case, solver, state, rec, loop, out, status, reason, wall, resumed, partial, final,
            ckpt_path):
    """The run's statistics; with an output file: close it with its status and, when the run has
    ended (complete or failed), rename it into place and drop the checkpoint."""
    z_max = rec.series.get("z_max", [np.nan])
    stats = {"steps": state.step, "wall_seconds": wall, "n_rebuilds": solver.n_rebuilds,
             "n_inner_rebuilds": solver.n_inner_rebuilds,
             "max_z": float(np.max(z_max)) if len(z_max) else np.nan,
             "settling_steps": loop.settling_steps, "n_reflections": state.n_reflections,
             "dt_limit_counts": dict(solver.dt_limit_counts), "resumed": resumed}
    if out is not None:
        governing = max(solver.dt_limit_counts, key=solver.dt_limit_counts.get)
        try:
            out.close(status, reason=reason, steps=state.step, wall_seconds=wall,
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


def _root_attrs(case, state, n_settle, backend):
    """Root attributes of the output file known when it is created."""
    return {"n_fluid": case.n_fluid, "dx": case.dx, "h": case.h, "c0": case.c0,
            "mass": float(state.mass.sum()), "rho0": case.rho0, "nu": case.nu,
            "boundary": case.boundary, "turbulence": case.turbulence,
            "settling_steps": n_settle, "backend": backend}


def _write_snapshot(out, case, solver, state):
    nf = state.pos.shape[0]
    p = case.c0 ** 2 * (state.rho - case.rho0)
    out.add_snapshot(state.t, state.pos, state.vel, p, state.rho,
                     extra={"lambda": solver.lam[:nf].copy()})
