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

from . import diagnostics as dg
from .case import G, Case
from .diagnostics import S
from .initial import apply_initial_wave, hydrostatic_state
from .integrate import DT_LIMITS, INTEGRATED, Solver, SolverError, State
from .output import OutputFile, write_xdmf

log = logging.getLogger(__name__)

RHO_BAND = (0.5, 2.0)  # densities outside rho0 * band mean the run has gone unstable
DT_COLLAPSE = 1e-3  # a step below this fraction of the acoustic step means collapse
SETTLE_MAX_STEPS = 300  # cost cap of the auto settling phase (very viscous liquids)
SETTLE_DAMPING = 2.0  # velocity damping time of the settling phase, in units of 1/sigma1


def settle(solver: Solver, state: State, duration, damping_time):
    """Settling before t = 0 (MODEL.md correction 9): constant delta = 0.1, velocity damping.

    Positions and densities are kept, velocities are zeroed at the end.
    """
    if duration <= 0:
        return 0
    solver.settling = True
    t_end = state.t + duration
    n = 0
    sums = solver.rates(state.t, state.pos, state.vel, state.rho, state.mass)
    while state.t < t_end - 1e-12:
        dt, _ = solver.time_step(sums)
        dt = min(dt, t_end - state.t)
        solver.step(state, dt, sums)
        state.vel *= math.exp(-dt / damping_time)
        sums = solver.rates(state.t, state.pos, state.vel, state.rho, state.mass)
        if sums[S["finite"]] == 0.0:
            raise SolverError("non-finite values during the settling phase")
        n += 1
    solver.settling = False
    state.vel[:] = 0.0
    state.t, state.step, state.works, state.n_reflections = 0.0, 0, {}, 0
    return n


def settling_time(case: Case):
    """Duration of the settling phase [s] (MODEL.md correction 9).

    The cubic lattice is not a stable arrangement under gravity (and under the shifting law): left
    alone it rearranges, disorder growing from round-off for ~4 s and then releasing ~1e-4 m g H/2
    as kinetic energy in the middle of a run (measured on the 0.4 x 0.3 x 0.15 m rest case at
    N = 5).  The settling phase makes it happen first: the lattice is jittered by
    ``settling_jitter`` dx, shifting (if on) acts with the resonant-scene strength U_max = c0/10,
    velocities are damped with time constant 2/sigma1.  auto: two natural periods T1, at least
    500 dx/c0, at most 300 initial time steps where the viscous limit governs; 10 acoustic periods H/c0 without jitter.
    """
    st = case.model["settling_time"]
    if st != "auto":
        return float(st)
    if case.model["settling_jitter"] == 0:
        return 10.0 * case.depth / case.c0
    dt0 = min(case.model["cfl"] * 2 * case.h / case.c0,
              case.model["dt_viscous_factor"] * (2 * case.h) ** 2 / case.nu)
    t_settle = max(2.0 * case.T1, 500.0 * case.dx / case.c0)
    if dt0 < case.model["cfl"] * 2 * case.h / case.c0:  # viscous step governs: cap the cost
        t_settle = min(t_settle, SETTLE_MAX_STEPS * dt0)
    return t_settle


def initial_state(case: Case, solver: Solver):
    """Hydrostatic lattice, settled, then the optional standing wave (zero velocity)."""
    pos, vel, rho, mass = hydrostatic_state(case)
    state = State(pos, vel, rho, mass)
    t_ac = case.depth / case.c0
    jitter = case.model["settling_jitter"]
    if jitter > 0:
        rng = np.random.default_rng(12345)
        state.pos += jitter * case.dx * rng.uniform(-1.0, 1.0, state.pos.shape)
    state.t = -settling_time(case)
    n_settle = settle(solver, state, -state.t, SETTLE_DAMPING / case.sigma1)
    if case.initial_wave:
        state.pos, state.rho, state.mass = apply_initial_wave(case, state.pos, state.rho, state.mass)
        solver.ref_pos = None  # positions jumped: rebuild ghosts and neighbour list
    return state, n_settle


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
        row = {
            "t": state.t, "E_K": s[S["E_K"]], "E_P": s[S["E_P"]], "E_M": E_M, "E_C": s[S["E_C"]],
            "W_NF": W_NF, "P_NF": s[S["P_NF"]], "P_V": s[S["P_V"]], "P_V_turb": s[S["P_V_turb"]],
            "P_N": p_n,
            "E_diss": w.get("E_V", 0.0) + w.get("E_V_turb", 0.0) + w.get("E_N", 0.0),
            "E_diss_balance": W_NF - (E_M - self.E_M0),
            "F_x": s[S["F_x"]], "F_y": s[S["F_y"]], "F_z": s[S["F_z"]],
            "F_global_x": s[S["Fg_x"]], "F_global_y": s[S["Fg_y"]], "F_global_z": s[S["Fg_z"]],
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
        for k, v in row.items():
            self.series.setdefault(k, []).append(v)
        if self.out is not None:
            self.out.add_sample(row)

    def arrays(self):
        return {k: np.asarray(v) for k, v in self.series.items()}


class Progress:
    def __init__(self, case: Case, every, stream=sys.stderr, enabled=True):
        self.case, self.every, self.stream, self.enabled = case, every, stream, enabled
        self.t0 = self.last = time.perf_counter()

    def __call__(self, state: State, force=False):
        now = time.perf_counter()
        if not self.enabled or (now - self.last < self.every and not force):
            return
        self.last = now
        wall = now - self.t0
        frac = state.t / self.case.end_time
        rate = state.step / wall if wall > 0 else 0.0
        eta = wall * (1 - frac) / frac if frac > 0 else float("nan")
        self.stream.write(f"[sph-slosh] t = {state.t:8.4f} s ({100 * frac:5.1f} %, "
                          f"{state.t / self.case.period:6.2f} T)  step {state.step}  "
                          f"{rate:6.1f} steps/s  wall {wall:7.1f} s  ETA {eta:7.1f} s\n")
        self.stream.flush()


def _snapshot_times(case: Case):
    o = case.output
    times = set(o["snapshot_times"]) | {p * case.period for p in o["snapshot_periods"]}
    if o["snapshot_every_periods"]:
        step = o["snapshot_every_periods"] * case.period
        times |= {k * step for k in range(int(case.end_time / step + 1e-9) + 1)}
    return sorted(t for t in times if 0.0 <= t <= case.end_time + 1e-12)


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
    dt_ac = case.model["cfl"] * solver.two_h / case.c0
    if dt < DT_COLLAPSE * dt_ac:
        raise SolverError(f"time step collapsed to {dt:.3g} s (acoustic {dt_ac:.3g} s) {where}")


class StopRequest:
    """Set by the CLI's signal handlers; the time loop checks it after every step."""

    def __init__(self):
        self.signum = 0

    def __call__(self, signum, frame=None):
        self.signum = signum


class Interrupted(RuntimeError):
    """The run was stopped by a signal after writing a checkpoint."""

    def __init__(self, signum, t, step):
        super().__init__(f"stopped by signal {signum} at t = {t:.6g} s (step {step}); "
                         "checkpoint written, rerun the same command to resume")
        self.signum = signum


class ResumeError(ValueError):
    """A checkpoint exists but does not belong to this case (exit code 2)."""


def output_paths(out_path):
    """(final, partial, checkpoint) paths of one run (issue 5)."""
    out_path = os.fspath(out_path)
    return out_path, out_path + ".partial", out_path + ".ckpt"


def run_case(case: Case, out_path=None, progress=False, snapshot_extra=False, restart=False,
             stop=None, threads=1, log_stream=sys.stderr):
    """Run one case.  Returns a dict: series (numpy arrays), state, solver, stats.

    With ``out_path`` the HDF5 file is written as the run goes, to ``OUT.h5.partial``, renamed to
    ``OUT.h5`` when the run ends (complete, or failed with the reason).  A checkpoint
    ``OUT.h5.ckpt`` is written every ``output.checkpoint_every_seconds`` of wall time (and
    ``checkpoint_every_periods`` of simulated time) and when ``stop`` is set (a signal); if one
    exists when the run starts, the run resumes from it unless ``restart``.  Raises SolverError
    when the run goes unstable, Interrupted after a stop request, ResumeError for a checkpoint of
    another case.
    """
    from .checkpoint import CheckpointFormatError, case_hash, read_checkpoint, write_checkpoint

    wall0 = time.perf_counter()
    solver = Solver(case)
    final = partial = ckpt_path = None
    if out_path is not None:
        final, partial, ckpt_path = output_paths(out_path)
    ck = None
    if ckpt_path is not None and os.path.exists(ckpt_path):
        if restart:
            os.remove(ckpt_path)
        else:
            try:
                ck = read_checkpoint(ckpt_path)
            except CheckpointFormatError as exc:
                raise ResumeError(f"{exc}; rerun with --restart to start over") from None
            if ck["case_hash"] != case_hash(case):
                raise ResumeError(
                    f"checkpoint '{ckpt_path}' was written for a different case (the case file or "
                    "an option changed since); rerun with --restart to start over, or restore the case")
            if ck["threads"] != threads:
                log.warning("resuming with %d thread(s), the checkpoint was written with %d: results "
                            "will not be bitwise equal to an uninterrupted run", threads, ck["threads"])
    rec = None
    out = None
    if ck is None:
        state, n_settle = initial_state(case, solver)
        if out_path is not None:
            out = OutputFile(partial, case, _root_attrs(case, state, n_settle))
        rec = Recorder(case, out)
        next_sample = 0.0
        wall_before = 0.0
    else:
        state = State(ck["pos"], ck["vel"], ck["rho"], ck["mass"], ck["t"], ck["step"],
                      ck["works"], ck["n_reflections"])
        solver.restore_neighbour_list(ck["ref_pos"], ck["inner_ref"], state.rho, state.mass)
        solver.n_rebuilds = ck["n_rebuilds"]
        solver.n_inner_rebuilds = ck["n_inner_rebuilds"]
        solver.dt_limit_counts.update(ck["dt_limit_counts"])
        loop = ck["loop"]
        n_settle = loop.get("settling_steps", 0)
        try:
            out = OutputFile.reopen(partial, loop["n_samples"], loop["n_snapshots"])
        except (OSError, KeyError) as exc:  # partial file missing or damaged: rebuild the series
            log.warning("partial output unusable (%s): rewritten from the checkpoint; snapshots "
                        "before t = %.6g s are lost", exc, state.t)
            out = OutputFile(partial, case, _root_attrs(case, state, n_settle))
            for k in range(loop["n_samples"]):
                out.add_sample({key: v[k] for key, v in ck["series"].items()})
            out.flush()
            out.n_snap = loop["n_snapshots"]
        rec = Recorder(case, out)
        rec.series = {k: list(v) for k, v in ck["series"].items()}
        rec.E_M0 = loop["E_M0"]
        next_sample = loop["next_sample"]
        wall_before = loop["wall_seconds"]
        log_stream.write(f"[sph-slosh] resuming from the checkpoint at t = {state.t:.6g} s "
                         f"({state.t / case.period:.3f} T), step {state.step}\n")
    prog = Progress(case, case.output["progress_every_seconds"], enabled=progress)
    sample_dt = case.output["sample_every_periods"] * case.period
    eps = 1e-9 * case.period
    # snapshots still to write (one at exactly the checkpoint time is written after resuming)
    snaps = [t for t in _snapshot_times(case) if ck is None or t > state.t - eps]
    ck_wall = case.output["checkpoint_every_seconds"]
    ck_sim = (case.output["checkpoint_every_periods"] * case.period
              if case.output["checkpoint_every_periods"] else math.inf)
    next_ck_sim = (math.floor(state.t / ck_sim + 1e-9) + 1) * ck_sim if ck_sim < math.inf else math.inf
    last_ck = time.perf_counter()
    status, reason = "failed", "interrupted"
    last_flush = time.perf_counter()

    def checkpoint():
        out.flush()
        write_checkpoint(ckpt_path, case, state, solver, {
            "next_sample": next_sample, "n_samples": len(rec.series.get("t", [])),
            "n_snapshots": out.n_snap, "E_M0": rec.E_M0, "settling_steps": n_settle,
            "wall_seconds": wall_before + time.perf_counter() - wall0}, rec.series, threads)

    try:
        sums = solver.rates(state.t, state.pos, state.vel, state.rho, state.mass)
        while True:
            dt_lim, limit = solver.time_step(sums)
            _check(case, solver, sums, dt_lim, state)
            if abs(state.t - next_sample) < eps:
                rec.sample(solver, state, sums, dt_lim, limit)
                _check_budget(case, rec, state)
                next_sample += sample_dt
            if snaps and abs(state.t - snaps[0]) < eps:
                snaps.pop(0)
                if out is not None:
                    _write_snapshot(out, case, solver, state)
            if state.t >= case.end_time - eps:
                break
            target = min(next_sample, case.end_time, snaps[0] if snaps else math.inf)
            n = max(1, math.ceil((target - state.t) / dt_lim - 1e-9))
            dt = (target - state.t) / n
            solver.dt_limit_counts[limit] += 1
            solver.step(state, dt, sums)
            sums = solver.rates(state.t, state.pos, state.vel, state.rho, state.mass)
            prog(state)
            if out is not None:
                now = time.perf_counter()
                signum = stop.signum if stop is not None else 0
                if signum or now - last_ck >= ck_wall or state.t >= next_ck_sim - eps:
                    checkpoint()
                    last_ck = last_flush = time.perf_counter()
                    while next_ck_sim <= state.t + eps:
                        next_ck_sim += ck_sim
                    if signum:
                        raise Interrupted(signum, state.t, state.step)
                elif now - last_flush > 30.0:
                    out.flush()
                    last_flush = time.perf_counter()
            elif stop is not None and stop.signum:
                raise Interrupted(stop.signum, state.t, state.step)
        status, reason = "complete", ""
    except SolverError as exc:
        status, reason = "failed", str(exc)
        raise
    except Interrupted as exc:
        status, reason = "interrupted", str(exc)
        raise
    except BaseException as exc:  # KeyboardInterrupt, MemoryError, OSError...: never complete
        status = "interrupted"
        reason = f"interrupted at t = {state.t:.6g} s (step {state.step}): {type(exc).__name__}: {exc}"
        raise
    finally:
        wall = wall_before + time.perf_counter() - wall0
        prog(state, force=True)
        z_max = rec.series.get("z_max", [np.nan])
        stats = {"steps": state.step, "wall_seconds": wall, "n_rebuilds": solver.n_rebuilds,
                 "n_inner_rebuilds": solver.n_inner_rebuilds,
                 "max_z": float(np.max(z_max)) if len(z_max) else np.nan,
                 "settling_steps": n_settle, "n_reflections": state.n_reflections,
                 "dt_limit_counts": dict(solver.dt_limit_counts), "resumed": ck is not None}
        if out is not None:
            governing = max(solver.dt_limit_counts, key=solver.dt_limit_counts.get)
            try:
                out.close(status, reason=reason, steps=state.step, wall_seconds=wall,
                          n_rebuilds=solver.n_rebuilds, n_inner_rebuilds=solver.n_inner_rebuilds,
                          n_reflections=state.n_reflections,
                          dt_governing_limit=governing,
                          dt_limit_counts=str(dict(solver.dt_limit_counts)))
            except OSError as exc:  # disk full while closing: keep the checkpoint, report
                log.error("could not finalise %s: %s", partial, exc)
                raise
            if status in ("complete", "failed"):
                # the run has ended: the result file appears in one rename, the checkpoint goes
                os.replace(partial, final)
                write_xdmf(final)  # (none is written for the partial file)
                if os.path.exists(ckpt_path):
                    os.remove(ckpt_path)
    return {"series": rec.arrays(), "state": state, "solver": solver, "stats": stats}


def _root_attrs(case, state, n_settle):
    """Root attributes of the output file known when it is created."""
    return {"n_fluid": case.n_fluid, "dx": case.dx, "h": case.h, "c0": case.c0,
            "mass": float(state.mass.sum()), "rho0": case.rho0, "nu": case.nu,
            "boundary": case.boundary, "turbulence": case.turbulence,
            "settling_steps": n_settle}


def _write_snapshot(out, case, solver, state):
    nf = state.pos.shape[0]
    p = case.c0 ** 2 * (state.rho - case.rho0)
    out.add_snapshot(state.t, state.pos, state.vel, p, state.rho,
                     extra={"lambda": solver.lam[:nf].copy()})
