"""Classical RK4 driver, time-step control and the tank forcing law (docs/model.md §0.1, §6, §9.3).

The integrator state (``State``) is everything the next step depends on: positions, velocities,
densities, masses, time, step count and the accumulated works.  ``Solver.rates`` evaluates one RK
stage: ghosts, loop A, shifting, loop B, stage sums.  The neighbour list (with its ghost set) is
kept over stages and steps until a particle has moved more than half the skin.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from . import diagnostics as dg
from .case import G, Case
from .diagnostics import S
from .kernels import wendland_w
from .neighbors import build_neighbour_list_split, compact_neighbour_list
from .rates import (J_GR, J_MT, J_ND, J_P, J_RHO, J_S, J_U, J_UV, J_VOL, J_X, NJ, loop_a2_shifting,
                    loop_a_gradients, loop_b_rates, loop_constants, mark_surface_vicinity)
from .walls import copy_ghost_lambda, generate_ghosts, ghost_fields_row, ghost_state_row


# ----------------------------------------------------------------------------------------------
class Forcing:
    """Tank motion x(t) = A erf(2t/tau) sin(sigma t) along x (seed paper eq. 8), exact derivatives.

    A symmetry-breaking transverse motion y(t) = eps A sin(sigma t) for t < perturbation time
    (docs/model.md §6.3) can be added.
    """

    def __init__(self, amplitude, period, ramp_periods=0.0, eps=0.0, eps_periods=0.0):
        self.A = amplitude
        self.sigma = 2.0 * math.pi / period
        self.tau = ramp_periods * period
        self.eps = eps if amplitude > 0 else 0.0
        self.t_eps = eps_periods * period

    def ramp(self, t):
        """A(t), dA/dt, d2A/dt2."""
        if self.tau <= 0.0:
            return self.A, 0.0, 0.0
        a = self.A * math.erf(2.0 * t / self.tau)
        da = self.A * 4.0 / (math.sqrt(math.pi) * self.tau) * math.exp(-(2.0 * t / self.tau) ** 2)
        dda = -da * 8.0 * t / self.tau ** 2
        return a, da, dda

    def position(self, t):
        a, _, _ = self.ramp(t)
        y = self.eps * self.A * math.sin(self.sigma * t) if t < self.t_eps else 0.0
        return np.array([a * math.sin(self.sigma * t), y, 0.0])

    def acceleration(self, t):
        """Tank acceleration a_tank(t) = X''(t) [m/s^2]; the fluid feels f_NF = -a_tank."""
        if self.A == 0.0:
            return np.zeros(3)
        a, da, dda = self.ramp(t)
        s, c = math.sin(self.sigma * t), math.cos(self.sigma * t)
        ax = dda * s + 2.0 * da * self.sigma * c - a * self.sigma ** 2 * s
        ay = -self.eps * self.A * self.sigma ** 2 * s if t < self.t_eps else 0.0
        return np.array([ax, ay, 0.0])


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
              "E_wall", "E_C_rate")

DT_LIMITS = ("acoustic", "viscous", "force", "diffusion")


@nb.njit(cache=True, inline="always")
def _pack_row(jd, k, c0, c1, x_off, rho_off, out):
    """out[k, c0:c1] = jd[k, c0:c1] in out's precision (model.precision = float32), positions
    relative to x_off (the tank centre) and density as rho - rho_off: the pair loops use only
    differences of positions, and rho_j - rho_i (~1e-3 rho) keeps its digits."""
    for c in range(c0, c1):
        v = jd[k, c]
        if c < J_X + 3:
            v -= x_off[c]
        elif c == J_RHO:
            v -= rho_off
        out[k, c] = v


@nb.njit(cache=True, parallel=True)
def _load_stage(pos, vel, rho, mass, c0, rho0, parent, code, bounds, g_eff, no_slip, clone,
                pos_all, u_fs, u_vis, rho_all, p_all, vol_all, jd, single, x_off, jd32):
    """Rows of the stage state: fluid rows [0, nf) from (pos, vel, rho, mass), pressure from the
    EOS, and the ghost rows from their parents (walls.ghost_state_row, docs/model.md §5.2-5.3); with
    ``single`` also the float32 copy of the columns known before loop A (all but J_S..J_MT).
    One parallel loop for the three (issue 3: each parallel region costs a thread wake-up)."""
    nf = pos.shape[0]
    c2 = c0 * c0
    inv_c2 = 1.0 / c2
    for k in nb.prange(nf + parent.shape[0]):
        if k < nf:
            for a in range(3):
                pos_all[k, a] = pos[k, a]
                u_fs[k, a] = vel[k, a]
                u_vis[k, a] = vel[k, a]
            rho_all[k] = rho[k]
            p_all[k] = c2 * (rho[k] - rho0)
            vol_all[k] = mass[k] / rho[k]
        else:
            g = k - nf
            i = parent[g]
            ghost_state_row(g, k, i, code, bounds, g_eff, inv_c2, rho0, no_slip, clone, pos, vel,
                            c2 * (rho[i] - rho0), rho[i], mass[i] / rho[i], pos_all, u_fs, u_vis,
                            rho_all, p_all, vol_all)
        if single:
            _pack_row(jd, k, J_X, J_P + 1, x_off, rho0, jd32)
            _pack_row(jd, k, J_UV, NJ, x_off, rho0, jd32)


@nb.njit(cache=True, parallel=True)
def _finish_rows(nf, parent, code, g_eff, c0, clone, rho_all, shift, grad_rho, nu_delta, mu_t,
                 jd, single, x_off, rho0, jd32):
    """Ghost rows of the loop-A fields (walls.ghost_fields_row); with ``single`` the float32 copy
    of those columns (J_S..J_MT) for every row."""
    inv_c2 = 1.0 / (c0 * c0)
    for k in nb.prange(nf + parent.shape[0]):
        if k >= nf:
            ghost_fields_row(k - nf, k, parent[k - nf], code, g_eff, inv_c2, clone, rho_all,
                             shift, grad_rho, nu_delta, mu_t)
        if single:
            _pack_row(jd, k, J_S, J_MT + 1, x_off, rho0, jd32)


@nb.njit(cache=True)
def _max_displacements2(pos, ref, ref2):
    """Largest squared displacement of a particle from ref and from ref2 (one pass; serial: a
    parallel region costs ~20 us to start, more than this pass at N = 10-20)."""
    m1 = m2 = 0.0
    for i in range(pos.shape[0]):
        d = d2 = 0.0
        for a in range(3):
            e = pos[i, a] - ref[i, a]
            e2 = pos[i, a] - ref2[i, a]
            d += e * e
            d2 += e2 * e2
        m1 = max(m1, d)
        m2 = max(m2, d2)
    return m1, m2


@nb.njit(cache=True, parallel=True)
def _axpy_state(pos0, vel0, rho0_, c, dpos, dvel, drho, pos, vel, rho):
    """Stage state y = y0 + c k."""
    for i in nb.prange(pos0.shape[0]):
        for a in range(3):
            pos[i, a] = pos0[i, a] + c * dpos[i, a]
            vel[i, a] = vel0[i, a] + c * dvel[i, a]
        rho[i] = rho0_[i] + c * drho[i]


@nb.njit(cache=True, inline="always")
def _accumulate_row(i, w, reset, vel, shift, acc, drho, kpos, kvel, krho):
    """Row i of k_sum (+)= w k for the RK4 combination; position rate is u + du."""
    for a in range(3):
        vp = w * (vel[i, a] + shift[i, a])
        va = w * acc[i, a]
        if reset:
            kpos[i, a] = vp
            kvel[i, a] = va
        else:
            kpos[i, a] += vp
            kvel[i, a] += va
    if reset:
        krho[i] = w * drho[i]
    else:
        krho[i] += w * drho[i]


@nb.njit(cache=True, parallel=True)
def _accumulate(w, vel, shift, acc, drho, kpos, kvel, krho, reset):
    """k_sum (+)= w k for the RK4 combination (the last stage of a step)."""
    for i in nb.prange(vel.shape[0]):
        _accumulate_row(i, w, reset, vel, shift, acc, drho, kpos, kvel, krho)


@nb.njit(cache=True, parallel=True)
def _accumulate_next(w, reset, vel, shift, acc, drho, kpos, kvel, krho, c, pos0, vel0, rho0_,
                     ypos, yvel, yrho):
    """_accumulate(w, ...) of the latest stage and the next stage state y = y0 + c k of that
    stage (k = (u + du, du/dt, drho/dt)) in one parallel loop.  vel may be yvel: each element is
    read before it is overwritten."""
    for i in nb.prange(vel.shape[0]):
        _accumulate_row(i, w, reset, vel, shift, acc, drho, kpos, kvel, krho)
        for a in range(3):
            ypos[i, a] = pos0[i, a] + c * (vel[i, a] + shift[i, a])
            yvel[i, a] = vel0[i, a] + c * acc[i, a]
        yrho[i] = rho0_[i] + c * drho[i]


class SolverError(RuntimeError):
    """The run went unstable (exit code 3)."""


class Solver:
    """Right-hand side and RK4 stepping for one case."""

    def __init__(self, case: Case):
        self.case = case
        m = case.model
        self.h = case.h
        self.two_h = 2.0 * case.h
        self.skin = m["neighbour_skin"] * self.two_h
        self.inner_skin = m["neighbour_inner_skin"] * self.two_h
        self.bounds = np.array([case.length, case.width, case.height])
        self.c0 = case.c0
        self.rho0 = case.rho0
        self.mu = case.rho0 * case.nu
        self.no_slip = case.boundary == "no-slip"
        self.les_coef = (case.rho0 * (m["smagorinsky_constant"] * self.two_h) ** 2
                         if case.turbulence == "les" else 0.0)
        ell = self.two_h if m["delta_length"] == "2h" else case.dx
        self.delta_coef = (m["delta_constant"] * ell) ** 2
        self.diffusion = m["density_diffusion"]
        self.delta_const = m["delta"] * self.h * self.c0
        self.nu_delta_cap = case.nu_delta_cap
        self.shifting = case.shifting
        self.vicinity = m["shifting_free_surface"] == "vicinity"
        self.lambda_normal = m["shifting_normal"] == "lambda"
        shift_len = self.two_h if m["shifting_length"] == "2h" else case.dx
        self.shift_coef = case.u_max * shift_len
        self.u_cap = 0.5 * case.u_max
        # settling (docs/model.md 6.3): shifting at the resonant-scene strength U_max = c0/10 whatever
        # the scene, so that the settled state does not depend on the forcing
        self.settle_shift_coef = (self.c0 / 10.0) * shift_len
        self.w_dx = wendland_w(case.dx, self.h)
        # model.precision: the pair loops run on self.jd (float64) or on a float32 copy of it
        self.single = m["precision"] == "float32"
        ftype = np.float32 if self.single else np.float64
        self.kc = loop_constants(self.h, ftype)
        self.w_dx_c = ftype(self.w_dx)
        self.mu_c = ftype(self.mu)
        self.rho_off = ftype(self.rho0 if self.single else 0.0)
        self.x_off = 0.5 * self.bounds
        self.forcing = Forcing(case.amplitude, case.period, case.ramp_periods,
                               case.transverse_seed, case.perturbation_periods)
        self.g_vec = np.array([0.0, 0.0, -G])
        self.ref_pos = None
        self.inner_ref = None
        self.n_rebuilds = 0
        self.n_inner_rebuilds = 0
        self.settling = False
        self.dt_limit_counts = dict.fromkeys(DT_LIMITS, 0)

    # -- workspace ---------------------------------------------------------------------------
    def _allocate(self, nf, ng):
        nt = nf + ng
        z3 = lambda n: np.zeros((n, 3))
        self.nf, self.ng = nf, ng
        # What the pair loops read of a neighbour j sits in one row of self.jd (fluid and ghosts,
        # columns in rates.J_*): one address per neighbour instead of one per array, which made
        # the vectorised pair loops 15-20 % faster (issue 3).  The named arrays are views of it.
        self.jd = np.zeros((nt, NJ))
        jd = self.jd
        self.pos_all, self.u_fs, self.u_vis = jd[:, J_X:J_X + 3], jd[:, J_U:J_U + 3], jd[:, J_UV:J_UV + 3]
        self.rho_all, self.p_all, self.vol_all = jd[:, J_RHO], jd[:, J_P], jd[:, J_VOL]
        self.shift, self.grad_rho = jd[:, J_S:J_S + 3], jd[:, J_GR:J_GR + 3]
        self.nu_delta, self.mu_t = jd[:, J_ND], jd[:, J_MT]
        # the rows the pair loops read: jd itself, or its float32 copy (packed before each loop)
        self.jd_loops = np.zeros((nt, NJ), np.float32) if self.single else jd
        self.lam, self.normal = np.zeros(nt), z3(nt)
        self.lmat = np.zeros((nf, 9))
        self.shift_raw = z3(nt)
        self.norm_d = np.zeros(nt)
        self.n_neigh = np.zeros(nf, np.int64)
        self.near_surface = np.zeros(nf, np.bool_)
        if not hasattr(self, "acc") or self.acc.shape[0] != nf:
            self.acc, self.wall_acc, self.drho = z3(nf), z3(nf), np.zeros(nf)
            self.powers = [np.zeros(nf) for _ in range(6)]

    def _rebuild(self, pos):
        reach = self.two_h + self.skin
        parent, code = generate_ghosts(pos, self.bounds, reach)
        self.parent, self.code = parent, code
        self._allocate(pos.shape[0], parent.shape[0])
        self.ref_pos = pos.copy()
        self.n_rebuilds += 1

    def restore_neighbour_list(self, ref_pos, inner_ref, rho, mass):
        """Rebuild the ghost set, the Verlet list and the inner list exactly as they were built at
        ``ref_pos`` and ``inner_ref`` (resume from a checkpoint, issue 5): they depend only on
        those positions."""
        self._rebuild(ref_pos)
        self.n_rebuilds -= 1
        self._place(ref_pos, rho, mass)
        self._build_list()
        self._place(inner_ref, rho, mass)
        self._compact_list(inner_ref)
        self.n_inner_rebuilds -= 1

    def _place(self, pos, rho, mass):
        """Fluid and ghost positions (and a state at rest) for the list builds of a restore."""
        self._load(pos, np.zeros_like(pos), rho, mass, self.g_vec, False)

    def _load(self, pos, vel, rho, mass, body, clone):
        no_slip = self.no_slip and not self.settling  # the settling phase has free-slip walls
        _load_stage(pos, vel, rho, mass, self.c0, self.rho0, self.parent, self.code, self.bounds,
                    body, no_slip, clone, self.pos_all, self.u_fs, self.u_vis, self.rho_all,
                    self.p_all, self.vol_all, self.jd, self.single, self.x_off, self.jd_loops)

    def _compact_list(self, pos):
        cut = self.two_h + self.inner_skin
        compact_neighbour_list(self.nf, self.start, self.gstart, self.idx, self.pos_all, cut * cut,
                               self.cidx, self.cgstart, self.cend)
        self.inner_ref = pos.copy()
        self.n_inner_rebuilds += 1

    def _build_list(self):
        reach = self.two_h + self.skin
        lo = -reach * np.ones(3)
        hi = self.bounds + reach
        self.start, self.idx, self.gstart = build_neighbour_list_split(self.pos_all, self.nf, reach,
                                                                       lo, hi)
        self.cidx = np.empty_like(self.idx)
        self.cgstart = np.empty(self.nf, np.int64)
        self.cend = np.empty(self.nf, np.int64)

    def rates(self, t, pos, vel, rho, mass, full=True):
        """One RK stage at time t: fills self.acc, self.drho, self.shift[:nf]; returns stage sums
        (with ``full=False`` only the powers and the finiteness flag: diagnostics.stage_sums)."""
        # Two lists (issue 3): the Verlet list (2h + skin, cell-list build, with the ghost set) and
        # the inner list the pair loops use (2h + inner skin, compacted from the Verlet list).  The
        # inner one is refreshed when a particle has moved half the inner skin; it is complete
        # only if the Verlet list still holds every pair within 2h + inner skin, i.e. no particle
        # has moved more than (skin - inner skin) / 2 since the Verlet build.
        rebuild = (self.ref_pos is None or self.ref_pos.shape != pos.shape
                   or self.inner_ref is None)
        d_outer, d_inner = (0.0, 0.0) if rebuild else _max_displacements2(pos, self.ref_pos,
                                                                          self.inner_ref)
        rebuild = rebuild or d_outer > (0.5 * self.skin) ** 2
        inner = rebuild or d_inner > (0.5 * self.inner_skin) ** 2
        if inner and d_outer > (0.5 * (self.skin - self.inner_skin)) ** 2:
            rebuild = True
        if rebuild:
            self._rebuild(pos)
        nf = self.nf
        a_tank = np.zeros(3) if self.settling else self.forcing.acceleration(t)
        body = self.g_vec - a_tank
        clone = False
        self._load(pos, vel, rho, mass, body, clone)
        if rebuild:
            self._build_list()
        if inner:
            self._compact_list(pos)
        if self.settling:
            delta_const, delta_coef = 0.1 * self.h * self.c0, 0.0
        elif self.diffusion == "constant":
            delta_const, delta_coef = self.delta_const, 0.0
        elif self.diffusion == "off":
            delta_const, delta_coef = 0.0, 0.0
        else:
            delta_const, delta_coef = 0.0, self.delta_coef
        if self.settling:
            # rearrange the lattice with the resonant-scene shifting strength; no viscous or eddy
            # viscosity term, free-slip walls: the settled state depends on neither the viscosity
            # nor the wall condition (docs/model.md 6.3), so runs of one density share it
            shift_coef, u_cap = self.settle_shift_coef, 0.5 * self.c0 / 10.0
            les_coef, mu, mu_c = 0.0, 0.0, self.mu_c * 0
        else:
            shift_coef, u_cap = self.shift_coef, self.u_cap
            les_coef, mu, mu_c = self.les_coef, self.mu, self.mu_c
        jflat = self.jd_loops.reshape(-1)
        loop_a_gradients(nf, self.start, self.cend, self.cidx, jflat, self.kc, self.w_dx_c,
                         les_coef, delta_coef, delta_const, self.nu_delta_cap, shift_coef,
                         self.lam, self.lmat, self.normal, self.shift_raw, self.grad_rho,
                         self.norm_d, self.nu_delta, self.mu_t, self.n_neigh)
        copy_ghost_lambda(nf, self.parent, self.lam)
        if self.vicinity and self.shifting:
            mark_surface_vicinity(nf, self.start, self.cend, self.cidx, jflat, self.kc, self.lam,
                                  self.parent, self.near_surface)
        loop_a2_shifting(nf, self.start, self.cend, self.cidx, jflat, self.kc,
                         self.lam, self.lmat, self.normal, self.shift_raw, self.n_neigh, u_cap,
                         self.vicinity, self.near_surface, self.lambda_normal, self.shifting,
                         self.shift)
        _finish_rows(nf, self.parent, self.code, body, self.c0, clone, self.rho_all, self.shift,
                     self.grad_rho, self.nu_delta, self.mu_t, self.jd, self.single, self.x_off,
                     self.rho0, self.jd_loops)
        pv, pt, pd, psc, psm, pw = self.powers
        loop_b_rates(nf, self.start, self.cgstart, self.cend, self.cidx, jflat, self.kc, mu_c,
                     self.rho_off, body, self.drho, self.acc, self.wall_acc, pv, pt, pd, psc, psm,
                     pw)
        sums = dg.stage_sums(pos, vel, rho, mass, self.shift, self.acc, self.wall_acc, self.drho,
                             self.mu_t, self.nu_delta, pv, pt, pd, psc, psm, pw, body, a_tank, G,
                             self.c0, self.rho0, mu, self.two_h, self.bounds, self.two_h, full)
        return sums

    # -- time step ---------------------------------------------------------------------------
    def time_step(self, sums):
        """Delta t from the four limits of docs/model.md §6.2 and §2.3; returns (dt, limit)."""
        m = self.case.model
        limits = {
            "acoustic": m["cfl"] * self.two_h / self.c0,
            "viscous": m["dt_viscous_factor"] * sums[S["visc_dt_min"]],
            "force": m["dt_force_factor"] * math.sqrt(self.case.dx / max(sums[S["max_acc"]], 1e-12)),
            "diffusion": (m["dt_viscous_factor"] * self.two_h ** 2 / sums[S["nu_delta_max"]]
                          if sums[S["nu_delta_max"]] > 0 else math.inf),
        }
        name = min(limits, key=limits.get)
        return limits[name], name

    # -- RK4 ---------------------------------------------------------------------------------
    def step(self, state: State, dt, sums1):
        """Advance ``state`` by one classical RK4 step; stage 1 rates must be current (sums1).

        Returns the RK4-weighted powers of the step (dict of integrated energies increments).
        """
        nf = state.pos.shape[0]
        if not hasattr(self, "_k") or self._k[0].shape[0] != nf:
            self._k = (np.zeros((nf, 3)), np.zeros((nf, 3)), np.zeros(nf))
            self._y = (np.zeros((nf, 3)), np.zeros((nf, 3)), np.zeros(nf))
        kpos, kvel, krho = self._k
        ypos, yvel, yrho = self._y
        t0 = state.t
        p_sum = _stage_powers(sums1)
        w_prev, vel_prev = 1.0, state.vel
        for c, w, tc in ((0.5, 2.0, t0 + 0.5 * dt), (0.5, 2.0, t0 + 0.5 * dt), (1.0, 1.0, t0 + dt)):
            # k_sum (+)= w_prev k_prev and y = y0 + c dt k_prev (k_prev: the latest stage's rates)
            _accumulate_next(w_prev, vel_prev is state.vel, vel_prev, self.shift, self.acc,
                             self.drho, kpos, kvel, krho, c * dt, state.pos, state.vel, state.rho,
                             ypos, yvel, yrho)
            w_prev, vel_prev = w, yvel
            sums = self.rates(tc, ypos, yvel, yrho, state.mass, full=False)
            if sums[S["finite"]] == 0.0:
                bad = ~(np.isfinite(self.acc).all(axis=1) & np.isfinite(self.drho)
                        & np.isfinite(ypos).all(axis=1))
                i = int(np.argmax(bad))
                raise SolverError(f"non-finite values in an RK stage at t = {tc:.6g} s (step "
                                  f"{state.step}); particle {i}: position {ypos[i]}, "
                                  f"acceleration {self.acc[i]}, drho/dt {self.drho[i]:.4g}")
            ps = _stage_powers(sums)
            for k in p_sum:
                p_sum[k] += w * ps[k]
        _accumulate(1.0, yvel, self.shift, self.acc, self.drho, kpos, kvel, krho, False)
        _axpy_state(state.pos, state.vel, state.rho, dt / 6.0, kpos, kvel, krho,
                    state.pos, state.vel, state.rho)
        for k in p_sum:
            state.works[k] = state.works.get(k, 0.0) + dt / 6.0 * p_sum[k]
        state.t = t0 + dt
        state.step += 1
        state.n_reflections += _reflect_inside(state.pos, state.vel, self.bounds)


def _stage_powers(s):
    p_n, _, _ = dg.derived_powers(s)
    return {
        "W_NF": s[S["P_NF"]], "E_V": -s[S["P_V"]], "E_V_turb": -s[S["P_V_turb"]], "E_N": -p_n,
        "E_D": -s[S["P_D"]], "E_shift_C": -s[S["P_shift_C"]], "E_shift_M": -s[S["P_shift_M"]],
        "E_shift_g": -s[S["P_shift_g"]], "E_wall": -s[S["P_wall"]], "E_C_rate": s[S["dE_C"]],
    }


@nb.njit(cache=True)
def _reflect_inside(pos, vel, bounds):
    """Safety net (docs/model.md §5.1): reflect a particle found outside the box back inside."""
    n = 0
    for i in range(pos.shape[0]):
        hit = False
        for a in range(3):
            if pos[i, a] < 0.0:
                pos[i, a] = -pos[i, a]
                vel[i, a] = -vel[i, a]
                hit = True
            elif pos[i, a] > bounds[a]:
                pos[i, a] = 2.0 * bounds[a] - pos[i, a]
                vel[i, a] = -vel[i, a]
                hit = True
        if hit:
            n += 1
    return n
