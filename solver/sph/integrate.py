"""Classical RK4 driver and time-step control (docs/model.md §0.1, §6); the tank motion laws are
in :mod:`solver.physics.motion`.

The integrator state (``State``) is everything the next step depends on: positions, velocities,
densities, masses, time, step count and the accumulated works.  ``Solver.rates`` evaluates one RK
stage through the backend (solver/backends: ghosts, lists, loop A, shifting, loop B, stage sums)
with the stage model of the case's Discretisation (the run, or the settling phase).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from solver.physics.constants import G
from solver.physics.motion import motion_of
from solver.sph import diagnostics as dg
from solver.sph.diagnostics import S
from solver.sph.discretisation import Discretisation
from solver.sph.records import Particles


# ----------------------------------------------------------------------------------------------
@dataclass
class State:
    """Complete integrator state (fluid particles only)."""

    pos: np.ndarray
    vel: np.ndarray
    rho: np.ndarray
    mass: np.ndarray
    t: float = 0.0
    step: int = 0
    works: dict = field(default_factory=dict)  # accumulated integrals of the powers [J]
    n_reflections: int = 0  # safety reflections of particles found outside the box

    def copy(self):
        return State(self.pos.copy(), self.vel.copy(), self.rho.copy(), self.mass.copy(), self.t,
                     self.step, dict(self.works), self.n_reflections)


INTEGRATED = ("W_NF", "E_V", "E_V_turb", "E_N", "E_D", "E_shift_C", "E_shift_M", "E_shift_g",
              "E_wall", "E_C_rate", "E_V_wall", "E_V_turb_wall")

DT_LIMITS = ("acoustic", "viscous", "force", "diffusion")


class SolverError(RuntimeError):
    """The run went unstable (exit code 3)."""


def _backend_attribute(name):
    """A Solver attribute that is the backend's attribute ``name`` (read and set)."""
    return property(lambda self: getattr(self.backend, name),
                    lambda self, value: setattr(self.backend, name, value))


class Solver:
    """RK4 stepping and the time-step control of one case; the stages are evaluated by a backend
    (solver/backends) with the coefficients of the case's Discretisation."""

    def __init__(self, case, backend="cpu"):
        from solver.sph.backends import make_backend
        self.case = case
        self.disc = Discretisation.of(case)
        self.backend = make_backend(backend, self.disc)
        self.two_h = self.disc.two_h
        self.forcing = motion_of(case)  # the harmonic forcing or the case's motion table
        self.g_vec = np.array([0.0, 0.0, -G])
        # the point the moments M_* are taken about: motion.pivot, else the bottom centre
        self.pivot = (np.array(case.motion["pivot"]) if case.motion is not None else
                      np.array([0.5 * case.length, 0.5 * case.width, 0.0]))
        self.rotating = bool(getattr(self.forcing, "rotating", False))
        self.settling = False
        self.dt_limit_counts = dict.fromkeys(DT_LIMITS, 0)

    # what the loop, the checkpoints and the settle cache read (and a resume sets) of the
    # backend's lists
    ref_pos = _backend_attribute("ref_pos")
    inner_ref = _backend_attribute("inner_ref")
    lam = _backend_attribute("lam")
    n_rebuilds = _backend_attribute("n_rebuilds")
    n_inner_rebuilds = _backend_attribute("n_inner_rebuilds")

    def invalidate_lists(self):
        """Positions jumped (an initial wave): rebuild ghosts and neighbour lists next stage."""
        self.backend.ref_pos = None

    def restore_neighbour_list(self, ref_pos, inner_ref, rho, mass):
        """The ghost set and both lists exactly as built at ``ref_pos`` / ``inner_ref``."""
        self.backend.restore_neighbour_list(ref_pos, inner_ref, rho, mass, self.g_vec)

    def frame_terms(self, t, forcing=True):
        """(body, a_eff, rotation) of the tank frame at t: the uniform body force per unit mass,
        minus its part beyond the reference gravity g0 = (0, 0, -G) of the tank's axes (whose
        power -a_eff . sum m u enters P_NF), and (omega, alpha, pivot) of a rotating tank or None.
        A translating tank: body = g0 - a_tank, a_eff = a_tank. A rotating one (docs/model.md
        §0.1a): body = g_b - a_b (the gravity and the pivot's acceleration in the tank's
        axes), a_eff = -(g_b - g0 - a_b)."""
        if not forcing:
            return self.g_vec.copy(), np.zeros(3), None
        if self.rotating:
            fr = self.forcing.frame(t, G)
            f_u = (fr["g_b"] - self.g_vec) - fr["a_b"]
            return self.g_vec + f_u, -f_u, (fr["omega"], fr["alpha"], self.pivot)
        a_tank = self.forcing.acceleration(t)
        return self.g_vec - a_tank, a_tank, None

    def rates(self, t, pos, vel, rho, mass, full=True):
        """One RK stage at time t (the settling model while ``self.settling``); returns the stage
        sums (with ``full=False`` only the powers and the finiteness flag)."""
        stage = self.disc.stage(self.settling)
        body, a_eff, rot = self.frame_terms(t, stage.forcing)
        return self.backend.rates(Particles(pos, vel, rho, mass), body, a_eff, stage, full,
                                  rotation=rot)

    # -- time step ---------------------------------------------------------------------------
    def next_kick(self, t, eps):
        """The next time after t where the tank's velocity jumps (a linear motion table's rows;
        inf for a smooth motion): the loop lands a step there and calls ``kick``."""
        f = getattr(self.forcing, "next_node", None)
        return f(t, eps) if f is not None else math.inf

    def kick(self, state: State):
        """At a jump dV of the tank's velocity the liquid's velocity relative to the tank changes
        by -dV (the liquid cannot follow an instantaneous change); the impulse's work
        -dV . sum m (u- + u+)/2 (the change of the kinetic energy it causes) goes into W_NF."""
        dv = self.forcing.velocity_jump(state.t)
        if not np.any(dv):
            return
        mom_before = (state.mass[:, None] * state.vel).sum(axis=0)
        state.vel -= dv
        mom_after = mom_before - state.mass.sum() * dv
        state.works["W_NF"] = state.works.get("W_NF", 0.0) - float(
            dv @ (0.5 * (mom_before + mom_after)))

    def time_step(self, sums):
        """Delta t from the four limits of docs/model.md §6.2 and §2.3; returns (dt, limit)."""
        d = self.disc
        limits = {
            "acoustic": d.dt_acoustic,
            "viscous": d.dt_viscous_factor * sums[S["visc_dt_min"]],
            "force": d.dt_force(sums[S["max_acc"]]),
            "diffusion": d.dt_diffusion(sums[S["nu_delta_max"]]),
        }
        name = min(limits, key=limits.get)
        return limits[name], name

    # -- RK4 ---------------------------------------------------------------------------------
    def step(self, state: State, dt, sums1):
        """Advance ``state`` by one classical RK4 step; stage 1 rates must be current (sums1).
        The integrated powers of the step are added to ``state.works``."""
        b = self.backend
        t0 = state.t
        p_sum = _stage_powers(sums1)
        w_prev, first = 1.0, True
        for c, w, tc in ((0.5, 2.0, t0 + 0.5 * dt), (0.5, 2.0, t0 + 0.5 * dt), (1.0, 1.0, t0 + dt)):
            # k_sum (+)= w_prev k_prev and y = y0 + c dt k_prev (k_prev: the latest stage's rates)
            ypos, yvel, yrho = b.rk_stage_input(state, w_prev, first, c * dt)
            w_prev, first = w, False
            sums = self.rates(tc, ypos, yvel, yrho, state.mass, full=False)
            if sums[S["finite"]] == 0.0:
                i, p, a, r = b.stage_nonfinite()
                raise SolverError(f"non-finite values in an RK stage at t = {tc:.6g} s (step "
                                  f"{state.step}); particle {i}: position {p}, "
                                  f"acceleration {a}, drho/dt {r:.4g}")
            ps = _stage_powers(sums)
            for k in p_sum:
                p_sum[k] += w * ps[k]
        b.rk_finish(state, dt / 6.0)
        for k in p_sum:
            state.works[k] = state.works.get(k, 0.0) + dt / 6.0 * p_sum[k]
        state.t = t0 + dt
        state.step += 1
        state.n_reflections += b.reflect_inside(state)


def _stage_powers(s):
    p_n, _, _ = dg.derived_powers(s)
    return {
        "W_NF": s[S["P_NF"]], "E_V": -s[S["P_V"]], "E_V_turb": -s[S["P_V_turb"]], "E_N": -p_n,
        "E_D": -s[S["P_D"]], "E_shift_C": -s[S["P_shift_C"]], "E_shift_M": -s[S["P_shift_M"]],
        "E_shift_g": -s[S["P_shift_g"]], "E_wall": -s[S["P_wall"]], "E_C_rate": s[S["dE_C"]],
        "E_V_wall": -s[S["P_V_wall"]], "E_V_turb_wall": -s[S["P_V_turb_wall"]],
    }
