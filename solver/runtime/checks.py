"""The instability checks of the time loop and the warnings a case gets before it runs:
densities out of band, a collapsing time step, a broken energy budget."""
from __future__ import annotations

import numpy as np

from solver.case import Case
from solver.physics.constants import G
from solver.runtime.observers import Recorder
from solver.runtime.schedule import snapshot_times
from solver.sph.diagnostics import S
from solver.sph.integrate import Solver, SolverError, State

RHO_BAND = (0.5, 2.0)  # densities outside rho0 * band mean the run has gone unstable


DT_COLLAPSE = 1e-3  # a step below this fraction of the acoustic step means collapse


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


def check_budget(case: Case, rec: Recorder, state: State):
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


def check_step(case: Case, solver: Solver, sums, dt, state: State):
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
