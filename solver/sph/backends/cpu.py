"""The CPU backend: numba kernels, parallel over fluid particles, in the gather form.

A backend owns the particle rows of a stage, the ghosts, the two neighbour lists and the RK4
buffers, and evaluates what the time loop (``integrate.Solver``) asks of it:

* ``rates(t, pos, vel, rho, mass, body, a_tank, stage, full)``: one RK stage (ghosts, lists when
  due, loop A, shifting, loop B, stage sums); fills ``acc``, ``drho``, ``shift``;
* ``rk_stage_input``, ``rk_finish``: the RK4 combination and the stage states y = y0 + c dt k;
* ``restore_neighbour_list``, ``reflect_inside``, ``lam`` (snapshots), the rebuild counters.

Every coefficient comes from the case's ``Discretisation`` (solver/discretisation.py) and the
``StageModel`` of the stage; the backend makes no model decision.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from solver.sph import diagnostics as dg
from solver.sph.backends.base import StageBackend
from solver.sph.backends.rows import (accumulate_next_row, accumulate_row, axpy_row,
                                      displacement_row, finish_row, load_row, reflect_row)
from solver.sph.frame import N_FRAME, add_frame_sums, frame_block, frame_vector
from solver.sph.rowread import loop_rows
from solver.sph.neighbors import build_neighbour_slots, compact_neighbour_slots, slot_capacity
from solver.sph.layout import J_GR, J_MT, J_ND, J_P, J_RHO, J_S, J_U, J_UV, J_VOL, J_X, NJ
from solver.sph.rates import (loop_a2_shifting, loop_a_gradients, loop_b_rates,
                              mark_surface_vicinity)
from solver.sph.records import Geometry, PairList, Particles, Rates, StageFields
from solver.sph.walls import copy_ghost_lambda, generate_ghosts


@nb.njit(cache=True, parallel=True)
def _load_stage(pos, vel, rho, mass, c0, rho0, parent, code, bounds, g_eff, no_slip, clone,
                pos_all, u_fs, u_vis, rho_all, p_all, vol_all, jd, single, x_off, jd32):
    """All rows of the stage state (load_row), fluid and ghosts in one parallel loop (each
    parallel region costs a thread wake-up)."""
    nf = pos.shape[0]
    c2 = c0 * c0
    inv_c2 = 1.0 / c2
    for k in nb.prange(nf + parent.shape[0]):
        load_row(k, nf, pos, vel, rho, mass, c2, inv_c2, rho0, parent, code, bounds, g_eff,
                 no_slip, clone, pos_all, u_fs, u_vis, rho_all, p_all, vol_all, jd, single, x_off,
                 jd32)


@nb.njit(cache=True, parallel=True)
def _finish_rows(nf, parent, code, g_eff, c0, clone, rho_all, shift, grad_rho, nu_delta, mu_t,
                 jd, single, x_off, rho0, jd32):
    """finish_row for every row."""
    inv_c2 = 1.0 / (c0 * c0)
    for k in nb.prange(nf + parent.shape[0]):
        finish_row(k, nf, parent, code, g_eff, inv_c2, clone, rho_all, shift, grad_rho, nu_delta,
                   mu_t, jd, single, x_off, rho0, jd32)


@nb.njit(cache=True)
def _max_displacements2(pos, ref, ref2):
    """Largest squared displacement of a particle from ref and from ref2 (one pass; serial: a
    parallel region costs ~20 us to start, more than this pass at N = 10-20)."""
    m1 = m2 = 0.0
    for i in range(pos.shape[0]):
        d, d2 = displacement_row(i, pos, ref, ref2)
        m1 = max(m1, d)
        m2 = max(m2, d2)
    return m1, m2


@nb.njit(cache=True, parallel=True)
def _axpy_state(pos0, vel0, rho0_, c, dpos, dvel, drho, pos, vel, rho):
    """Stage state y = y0 + c k."""
    for i in nb.prange(pos0.shape[0]):
        axpy_row(i, pos0, vel0, rho0_, c, dpos, dvel, drho, pos, vel, rho)


@nb.njit(cache=True, parallel=True)
def _accumulate(w, vel, shift, acc, drho, kpos, kvel, krho, reset):
    """k_sum (+)= w k for the RK4 combination (the last stage of a step)."""
    for i in nb.prange(vel.shape[0]):
        accumulate_row(i, w, reset, vel, shift, acc, drho, kpos, kvel, krho)


@nb.njit(cache=True, parallel=True)
def _accumulate_next(w, reset, vel, shift, acc, drho, kpos, kvel, krho, c, pos0, vel0, rho0_,
                     ypos, yvel, yrho):
    """_accumulate(w, ...) of the latest stage and the next stage state in one parallel loop."""
    for i in nb.prange(vel.shape[0]):
        accumulate_next_row(i, w, reset, vel, shift, acc, drho, kpos, kvel, krho, c, pos0, vel0,
                            rho0_, ypos, yvel, yrho)


@nb.njit(cache=True)
def _reflect_inside(pos, vel, bounds):
    """reflect_row for every particle; the number reflected."""
    n = 0
    for i in range(pos.shape[0]):
        n += reflect_row(i, pos, vel, bounds)
    return n


class CpuBackend(StageBackend):
    """Stage evaluation and RK4 stage sums on the CPU (numba, ``numba.set_num_threads`` threads)."""

    name = "cpu"

    def __init__(self, disc):
        super().__init__(disc)
        self.ref_pos = None
        self.inner_ref = None

    # -- workspace ---------------------------------------------------------------------------
    def _allocate(self, nf, ng):
        nt = nf + ng
        z3 = lambda n: np.zeros((n, 3))
        self.nf, self.ng = nf, ng
        # What the pair loops read of a neighbour j sits in one row of self.jd (fluid and ghosts,
        # columns in layout.J_*): one address per neighbour instead of one per array, which made
        # the vectorised pair loops 15-20 % faster.  The named arrays are views of it.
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
            self.out = Rates(self.drho, self.acc, self.wall_acc, *self.powers)
        self.geo = Geometry(self.lam, self.lmat, self.normal, self.shift_raw, self.grad_rho,
                            self.norm_d, self.nu_delta, self.mu_t, self.n_neigh)
        self.fields = StageFields(self.shift, self.mu_t, self.nu_delta)

    def _rebuild(self, pos):
        parent, code = generate_ghosts(pos, self.bounds, self.disc.reach)
        self.parent, self.code = parent, code
        self._allocate(pos.shape[0], parent.shape[0])
        self.ref_pos = pos.copy()
        self.n_rebuilds += 1

    def restore_neighbour_list(self, ref_pos, inner_ref, rho, mass, body):
        """Rebuild the ghost set, the Verlet list and the inner list exactly as they were built at
        ``ref_pos`` and ``inner_ref`` (resume from a checkpoint): they depend only on
        those positions."""
        self._rebuild(ref_pos)
        self.n_rebuilds -= 1
        self._place(ref_pos, rho, mass, body)
        self._build_list()
        self._place(inner_ref, rho, mass, body)
        self._compact_list(inner_ref)
        self.n_inner_rebuilds -= 1

    def _place(self, pos, rho, mass, body):
        """Fluid and ghost positions (and a state at rest) for the list builds of a restore."""
        self._load(pos, np.zeros_like(pos), rho, mass, body, self.disc.settling)

    def _load(self, pos, vel, rho, mass, body, stage, rotation=None):
        # a rotating tank: the ghosts' pressure extrapolation gets the frame's terms too
        if rotation is not None:
            body = frame_vector(body, *rotation)
        _load_stage(pos, vel, rho, mass, self.c0, self.rho0, self.parent, self.code, self.bounds,
                    body, stage.no_slip, False, self.pos_all, self.u_fs, self.u_vis, self.rho_all,
                    self.p_all, self.vol_all, self.jd, self.single, self.x_off, self.jd_loops)

    def _compact_list(self, pos):
        cut = self.disc.inner_cut
        compact_neighbour_slots(self.nf, self.slots, self.pos_all, cut * cut, self.cidx,
                                self.cgstart, self.cend)
        self.inner_ref = pos.copy()
        self.n_inner_rebuilds += 1

    def _build_list(self):
        reach = self.disc.reach
        lo = -reach * np.ones(3)
        hi = self.bounds + reach
        # one pass into slots sized from the previous build (neighbors.build_neighbour_slots);
        # a backend's first build counts first
        capacity = self._capacity if getattr(self, "_capacity_nf", None) == self.nf else None
        self.slots = build_neighbour_slots(self.pos_all, self.nf, reach, lo, hi, capacity)
        self.start, self.fend, self.gstart, self.gend, self.idx = self.slots
        self._capacity = slot_capacity(self.fend, self.start, self.gend, self.gstart)
        self._capacity_nf = self.nf
        self.cidx = np.empty_like(self.idx)
        self.cgstart = np.empty(self.nf, np.int64)
        self.cend = np.empty(self.nf, np.int64)
        self.pairs = PairList(self.start, self.cgstart, self.cend, self.cidx)

    # -- the steps of one stage (StageBackend.rates) ------------------------------------------
    def _stage_state(self, pos, vel, rho, mass, rotation):
        return pos, vel, rho, mass

    def _displacements(self, pos):
        stale = (self.ref_pos is None or self.ref_pos.shape != pos.shape
                 or self.inner_ref is None)
        if stale:
            return True, 0.0, 0.0
        return (False, *_max_displacements2(pos, self.ref_pos, self.inner_ref))

    def _body(self, body):
        return body

    def _loop_a(self, stage):
        self._jflat = loop_rows(self.jd_loops)  # float32 rows as 64-bit words: two columns each
        loop_a_gradients(self.nf, self.pairs, self._jflat, self.kc,
                         self.stage_records(stage).closures, self.geo)

    def _ghost_lambda(self):
        copy_ghost_lambda(self.nf, self.parent, self.lam)

    def _mark_vicinity(self):
        mark_surface_vicinity(self.nf, self.pairs, self._jflat, self.kc, self.lam, self.parent,
                              self.near_surface)

    def _shifting(self, stage):
        loop_a2_shifting(self.nf, self.pairs, self._jflat, self.kc, self.geo,
                         self.stage_records(stage).shift_rule, self.near_surface, self.shift)

    def _finish_rows(self, body):
        _finish_rows(self.nf, self.parent, self.code, body, self.c0, False, self.rho_all,
                     self.shift, self.grad_rho, self.nu_delta, self.mu_t, self.jd, self.single,
                     self.x_off, self.rho0, self.jd_loops)

    def _loop_b(self, stage, body):
        loop_b_rates(self.nf, self.pairs, self._jflat, self.kc, stage.mu_loops, self.rho_off, body,
                     self.out)

    def _sums(self, pos, vel, rho, mass, body, a_tank, stage, full, rotation):
        if rotation is not None:  # a rotating tank: the per-particle frame terms (frame.py)
            part = np.zeros((dg.N_BLOCKS, N_FRAME))
            frame_rotation_terms(self.nf, pos, vel, mass, *rotation, self.acc, part)
        sums = dg.stage_sums(Particles(pos, vel, rho, mass), self.out, self.fields, body, a_tank,
                             self.stage_records(stage).sums, full)
        if rotation is not None:  # the frame's power into P_NF, its force out of Fg
            add_frame_sums(part, sums)
        return sums

    # -- RK4 combination ---------------------------------------------------------------------
    def rk_stage_input(self, state, w_prev, first, c_dt):
        """k_sum (+)= w_prev k_prev (reset on the ``first`` stage) and the next stage state
        y = y0 + c_dt k_prev, from the latest stage's rates; returns y = (pos, vel, rho)."""
        nf = state.pos.shape[0]
        if not hasattr(self, "_k") or self._k[0].shape[0] != nf:
            self._k = (np.zeros((nf, 3)), np.zeros((nf, 3)), np.zeros(nf))
            self._y = (np.zeros((nf, 3)), np.zeros((nf, 3)), np.zeros(nf))
        kpos, kvel, krho = self._k
        ypos, yvel, yrho = self._y
        vel_prev = state.vel if first else yvel
        _accumulate_next(w_prev, first, vel_prev, self.shift, self.acc, self.drho, kpos, kvel,
                         krho, c_dt, state.pos, state.vel, state.rho, ypos, yvel, yrho)
        return self._y

    def rk_finish(self, state, dt6):
        """The last stage into k_sum and y0 + dt/6 k_sum into ``state`` (in place)."""
        kpos, kvel, krho = self._k
        _accumulate(1.0, self._y[1], self.shift, self.acc, self.drho, kpos, kvel, krho, False)
        _axpy_state(state.pos, state.vel, state.rho, dt6, kpos, kvel, krho,
                    state.pos, state.vel, state.rho)

    def stage_nonfinite(self):
        """(index, position, acceleration, drho/dt) of the first particle of the latest stage with
        a non-finite rate or stage position."""
        ypos = self._y[0]
        bad = ~(np.isfinite(self.acc).all(axis=1) & np.isfinite(self.drho)
                & np.isfinite(ypos).all(axis=1))
        i = int(np.argmax(bad))
        return i, ypos[i], self.acc[i], self.drho[i]

    def reflect_inside(self, state):
        return _reflect_inside(state.pos, state.vel, self.bounds)

    def fluid_accelerations(self):
        """(acc, wall_acc) of the fluid particles at the latest stage, host arrays (the moments
        of the samples)."""
        return self.acc[:self.nf], self.wall_acc[:self.nf]

    def rows(self):
        """(positions, pressures, volumes) of every row (fluid and ghosts) of the latest stage,
        host arrays (the probes)."""
        return self.pos_all, self.p_all, self.vol_all


@nb.njit(cache=True, parallel=True)
def frame_rotation_terms(nf, pos, vel, mass, omega, alpha, pivot, acc, part):
    """frame.frame_block of each of the dg.N_BLOCKS fixed particle blocks: the rotating frame's
    terms added to acc, each block's sums into its row of part."""
    for blk in nb.prange(dg.N_BLOCKS):
        frame_block(blk * nf // dg.N_BLOCKS, (blk + 1) * nf // dg.N_BLOCKS, pos, vel, mass, omega,
                    alpha, pivot, acc, part[blk])
