"""The CUDA backend (numba.cuda; docs/backends.md).

The physics is not copied: every kernel here is one thread per row calling the same per-row
functions the CPU loops call (rates.loop_a_row, vicinity_row, shifting_row, loop_b_row,
backends.rows.load_row, finish_row, accumulate_next_row, axpy_row, reflect_row,
neighbors.compact_row, diagnostics._block_sums and combine_blocks, and for a rotating tank
frame.frame_block and add_frame_sums).  Pair loops in gather form (one thread per fluid
particle, no atomics), in the precision of model.precision with a float64 state, as on the CPU.

What lives on the device: the particle rows, the ghost rows, both neighbour lists, the RK4
stage states and sums, the per-particle powers; the stage sums are reduced on the device in a
fixed order (SUM_CHUNKS particle chunks, then the chunks in order), so a run is reproducible.

The ghost set and the Verlet list are built on the device (counts, a counting sort into cells
with each cell put back in index order, count and fill passes), in the CPU backend's order; the
prefix sums between the passes are done on the host (one copy of the counts each way).  What
does not stay on the device, yet (its cost on a GPU still to be measured): the integrator state
is copied up at the first stage of a step and back after it (the host ``State`` stays the loop's
state, which keeps samples, snapshots, checkpoints and the settling damping unchanged and
checkpoints interchangeable with the CPU backend).

Runs without a GPU under numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``): slow (the
kernels are interpreted), for tests on a few hundred particles.
"""
from __future__ import annotations

import numpy as np

from solver.sph import diagnostics as dg
from solver.sph.backends.base import BackendUnavailable, StageBackend
from solver.sph.backends.cuda_kernels import SUM_CHUNKS, _grid, _kernels, cuda_status
from solver.sph.frame import N_FRAME, frame_vector
from solver.sph.neighbors import CELL_SPLIT, list_cell_grid
from solver.sph.records import Candidates, Geometry, PairList, Particles, Rates, StageFields
from solver.sph.layout import J_GR, J_MT, J_ND, J_P, J_RHO, J_S, J_U, J_UV, J_VOL, J_X, NJ


class CudaBackend(StageBackend):
    """Stage evaluation and RK4 stage sums on one NVIDIA GPU (the interface of CpuBackend)."""

    name = "cuda"

    def __init__(self, disc):
        ok, why = cuda_status()
        if not ok:
            raise BackendUnavailable(f"backend cuda: {why}")
        super().__init__(disc)
        self.K = _kernels()
        self.cuda = self.K["cuda"]
        cu = self.cuda
        self.d_bounds, self.d_x_off = cu.to_device(self.bounds), cu.to_device(self.x_off)
        self.sum_bounds = self.d_bounds  # the stage sums read the tank's size on the device
        self.d_ref = None  # the list reference positions (device; ref_pos / inner_ref: host copies)
        self.d_inner = None
        self.nf = -1
        self._reflections = 0
        self._rotation = None  # (omega, alpha, pivot) of the stage, host arrays, or None
        self._frame = None  # the stage's frame.frame_vector (device), for a rotating tank

    # -- device buffers ----------------------------------------------------------------------
    def _state_buffers(self, nf):
        """Device copies of the host state, the RK4 sums and stage states (per particle count)."""
        if self.nf == nf:
            return
        cu = self.cuda
        z3, z1 = (lambda: cu.device_array((nf, 3))), (lambda: cu.device_array(nf))
        self.nf = nf
        self.s_pos, self.s_vel, self.s_rho, self.s_mass = z3(), z3(), z1(), z1()
        self.k = (z3(), z3(), z1())
        self.y = (z3(), z3(), z1())
        self.acc, self.wall_acc, self.drho = z3(), z3(), z1()
        self.powers = [z1() for _ in range(6)]
        self.n_neigh = cu.device_array(nf, np.int64)
        self.near_surface = cu.device_array(nf, np.bool_)
        self.lmat = cu.device_array((nf, 9))
        self.hits = cu.device_array(nf, np.int64)
        self.nchunks = max(1, min(SUM_CHUNKS, nf))
        self.part = cu.device_array((self.nchunks, dg.I_MASS + 1))
        self.part_frame = cu.device_array((self.nchunks, N_FRAME))
        self.sums = cu.device_array(dg.I_MASS)
        self.disp = cu.device_array((self.nchunks, 2))
        self._mass_src = None

    def _allocate(self, nf, ng):
        cu = self.cuda
        nt = nf + ng
        self.ng, self.nt = ng, nt
        self.jd = cu.device_array((nt, NJ))
        self.jd.copy_to_device(np.zeros((nt, NJ)))
        jd = self.jd
        self.pos_all, self.u_fs, self.u_vis = jd[:, J_X:J_X + 3], jd[:, J_U:J_U + 3], jd[:, J_UV:J_UV + 3]
        self.rho_all, self.p_all, self.vol_all = jd[:, J_RHO], jd[:, J_P], jd[:, J_VOL]
        self.shift, self.grad_rho = jd[:, J_S:J_S + 3], jd[:, J_GR:J_GR + 3]
        self.nu_delta, self.mu_t = jd[:, J_ND], jd[:, J_MT]
        if self.single:
            self.jd_loops = cu.device_array((nt, NJ), np.float32)
            self.jd_loops.copy_to_device(np.zeros((nt, NJ), np.float32))
        else:
            self.jd_loops = jd
        self.d_lam, self.normal = cu.device_array(nt), cu.device_array((nt, 3))
        self.shift_raw = cu.device_array((nt, 3))
        self.norm_d = cu.device_array(nt)

    @property
    def lam(self):
        """lambda of every row (host copy, for the snapshots)."""
        return self.d_lam.copy_to_host()

    # -- lists -------------------------------------------------------------------------------
    # list references: on the device; host copies only when asked (checkpoints, settle cache)
    @property
    def ref_pos(self):
        return None if self.d_ref is None else self.d_ref.copy_to_host()

    @ref_pos.setter
    def ref_pos(self, value):  # None: rebuild the ghosts and both lists at the next stage
        self.d_ref = None if value is None else self.cuda.to_device(np.ascontiguousarray(value))

    @property
    def inner_ref(self):
        return None if self.d_inner is None else self.d_inner.copy_to_host()

    @inner_ref.setter
    def inner_ref(self, value):
        self.d_inner = None if value is None else self.cuda.to_device(np.ascontiguousarray(value))

    def _prefix(self, counts):
        """Exclusive prefix sum of a device count array (on the host: one copy each way)."""
        c = counts.copy_to_host()
        out = np.zeros(c.shape[0] + 1, np.int64)
        np.cumsum(c, out=out[1:])
        return out

    def _rebuild(self, pos):
        """The ghost set of the fluid positions ``pos`` (device), in the CPU's order."""
        K, cu = self.K, self.cuda
        nf = pos.shape[0]
        counts = cu.device_array(nf, np.int64)
        reach = self.disc.reach
        K["k_ghost_count"][_grid(nf)](nf, pos, self.d_bounds, reach, counts)
        off = self._prefix(counts)
        ng = int(off[-1])
        self.parent = cu.device_array(max(ng, 1), np.int64)
        self.code = cu.device_array((max(ng, 1), 3), np.int8)
        if ng:
            K["k_ghost_fill"][_grid(nf)](nf, pos, self.d_bounds, reach, cu.to_device(off[:-1]),
                                         self.parent, self.code)
        self._allocate(nf, ng)
        self.d_ref = cu.device_array_like(pos)
        self.d_ref.copy_to_device(pos)
        self.n_rebuilds += 1

    def _build_list(self):
        """The Verlet list (2h + skin) of the rows' positions, built on the device by a counting
        sort into cells and two passes (count, fill) over the neighbouring columns of cells
        (neighbors.scan_row)."""
        K, cu = self.K, self.cuda
        nf, nt = self.nf, self.nt
        reach = self.disc.reach
        lo, ncell, inv_cell = list_cell_grid(reach, -reach * np.ones(3), self.bounds + reach)
        ncells = int(np.prod(ncell))
        d_ncell, d_lo, d_inv = cu.to_device(ncell), cu.to_device(lo), cu.to_device(inv_cell)
        cc = cu.device_array((nt, 3), np.int64)
        cell_of = cu.device_array(nt, np.int64)
        cell_count = cu.to_device(np.zeros(ncells, np.int64))
        K["k_cells"][_grid(nt)](nt, self.pos_all, d_lo, d_inv, d_ncell, cc, cell_of, cell_count)
        cell_start = self._prefix(cell_count)
        d_cell_start = cu.to_device(cell_start)
        order = cu.device_array(nt, np.int64)
        K["k_cell_fill"][_grid(nt)](nt, cell_of, cu.to_device(cell_start[:-1].copy()), order)
        K["k_cell_sort"][_grid(ncells)](ncells, d_cell_start, order)
        ps = cu.device_array((nt, 3))
        K["k_sorted"][_grid(nt)](nt, self.pos_all, order, ps)
        counts = cu.device_array(nf, np.int64)
        fluid = cu.device_array(nf, np.int64)
        dummy = cu.device_array(1, np.int32)
        dstart = cu.to_device(np.zeros(nf + 1, np.int64))
        cut2 = reach * reach
        cand = Candidates(self.pos_all, ps, order, nf, cc, d_ncell, d_cell_start, d_lo, d_inv,
                          CELL_SPLIT, cut2)
        K["k_neigh"][_grid(nf)](nf, cand, dstart, dstart, dummy, False, counts, fluid)
        start = self._prefix(counts)
        fl = fluid.copy_to_host()
        self.start = cu.to_device(start)
        self.gstart = cu.to_device(start[:-1] + fl)
        self.idx = cu.device_array(max(1, int(start[-1])), np.int32)
        K["k_neigh"][_grid(nf)](nf, cand, self.start, cu.to_device(fl), self.idx, True, counts,
                                fluid)
        self.cidx = cu.device_array(self.idx.shape[0], np.int32)
        self.cgstart = cu.device_array(nf, np.int64)
        self.cend = cu.device_array(nf, np.int64)

    def _compact_list(self, pos):
        """Inner list from the Verlet list on the device; ``pos``: the fluid positions (device)."""
        cut = self.disc.inner_cut
        self.K["k_compact"][_grid(self.nf)](self.nf, self.start, self.gstart, self.idx,
                                            self.pos_all, cut * cut, self.cidx, self.cgstart,
                                            self.cend)
        self.d_inner = self.cuda.device_array_like(pos)
        self.d_inner.copy_to_device(pos)
        self.n_inner_rebuilds += 1

    def restore_neighbour_list(self, ref_pos, inner_ref, rho, mass, body):
        """The ghost set and both lists exactly as built at ``ref_pos`` / ``inner_ref``."""
        nf = ref_pos.shape[0]
        self._state_buffers(nf)
        cu = self.cuda
        d_ref = cu.to_device(np.ascontiguousarray(ref_pos))
        self._rebuild(d_ref)
        self.n_rebuilds -= 1
        zero = cu.to_device(np.zeros_like(ref_pos))
        d_rho, d_mass = cu.to_device(rho), cu.to_device(mass)
        d_body = cu.to_device(np.ascontiguousarray(body, dtype=np.float64))
        self._load(d_ref, zero, d_rho, d_mass, d_body, self.disc.settling)
        self._build_list()
        d_inner = cu.to_device(np.ascontiguousarray(inner_ref))
        self._load(d_inner, zero, d_rho, d_mass, d_body, self.disc.settling)
        self._compact_list(d_inner)
        self.n_inner_rebuilds -= 1

    def _load(self, pos, vel, rho, mass, body, stage, rotation=None):
        c2 = self.c0 * self.c0
        # a rotating tank: the ghosts' pressure extrapolation gets the frame's terms too
        g_eff = body if rotation is None else self._frame
        self.K["k_load"][_grid(self.nt)](
            self.nt, self.nf, pos, vel, rho, mass, c2, 1.0 / c2, self.rho0, self.parent,
            self.code, self.d_bounds, g_eff, stage.no_slip, False, self.pos_all, self.u_fs,
            self.u_vis, self.rho_all, self.p_all, self.vol_all, self.jd, self.single,
            self.d_x_off, self.jd_loops)

    def _device_state(self, pos, vel, rho, mass):
        """Device arrays of a stage state: host arrays (the integrator state) are copied up."""
        if isinstance(pos, np.ndarray):
            self._state_buffers(pos.shape[0])
            self.s_pos.copy_to_device(np.ascontiguousarray(pos))
            self.s_vel.copy_to_device(np.ascontiguousarray(vel))
            self.s_rho.copy_to_device(np.ascontiguousarray(rho))
            pos, vel, rho = self.s_pos, self.s_vel, self.s_rho
        if isinstance(mass, np.ndarray):
            if self._mass_src is not mass:  # masses change only with an initial wave
                self.s_mass.copy_to_device(np.ascontiguousarray(mass))
                self._mass_src = mass
            mass = self.s_mass
        return pos, vel, rho, mass

    # -- the steps of one stage (StageBackend.rates) ------------------------------------------
    def _stage_state(self, pos, vel, rho, mass, rotation):
        self._rotation = rotation  # for _body: the frame goes up with the body force
        return self._device_state(pos, vel, rho, mass)

    def _displacements(self, pos):
        nf = pos.shape[0]
        if self.d_ref is None or self.d_ref.shape[0] != nf or self.d_inner is None:
            return True, 0.0, 0.0
        self.K["k_displacements"][_grid(self.nchunks)](self.nchunks, nf, pos, self.d_ref,
                                                       self.d_inner, self.disp)
        d = self.disp.copy_to_host()
        return False, float(d[:, 0].max()), float(d[:, 1].max())

    def _body(self, body):
        """The body force on the device; for a rotating tank in one copy with the frame,
        frame.frame_vector (b, omega, alpha, p): the body force is its first 3 entries."""
        if self._rotation is None:
            self._frame = None
            return self.cuda.to_device(np.ascontiguousarray(body, dtype=np.float64))
        self._frame = self.cuda.to_device(frame_vector(body, *self._rotation))
        return self._frame[:3]

    def _records(self):
        """(PairList, Geometry, Rates) of the current device buffers (records.py)."""
        pairs = PairList(self.start, self.cgstart, self.cend, self.cidx)
        geo = Geometry(self.d_lam, self.lmat, self.normal, self.shift_raw, self.grad_rho,
                       self.norm_d, self.nu_delta, self.mu_t, self.n_neigh)
        return pairs, geo, Rates(self.drho, self.acc, self.wall_acc, *self.powers)

    def _loop_a(self, stage):
        nf = self.nf
        self._jflat = self.jd_loops.reshape(self.nt * NJ)
        pairs, geo, _ = self._records()
        self.K["k_loop_a"][_grid(nf)](nf, pairs, self._jflat, self.kc,
                                      self.stage_records(stage).closures, geo)

    def _ghost_lambda(self):
        if self.ng:
            self.K["k_ghost_lambda"][_grid(self.ng)](self.nf, self.ng, self.parent, self.d_lam)

    def _mark_vicinity(self):
        gf = _grid(self.nf)
        pairs, _, _ = self._records()
        self.K["k_clear"][gf](self.nf, self.near_surface)
        self.K["k_vicinity"][gf](self.nf, pairs, self._jflat, self.kc, self.d_lam, self.parent,
                                 self.near_surface)

    def _shifting(self, stage):
        pairs, geo, _ = self._records()
        rule = self.stage_records(stage).shift_rule
        self.K["k_shifting"][_grid(self.nf)](self.nf, pairs, self._jflat, self.kc, geo, rule,
                                             self.near_surface, self.shift)

    def _finish_rows(self, body):
        self.K["k_finish"][_grid(self.nt)](
            self.nt, self.nf, self.parent, self.code, body, 1.0 / (self.c0 * self.c0), False,
            self.rho_all, self.shift, self.grad_rho, self.nu_delta, self.mu_t, self.jd,
            self.single, self.d_x_off, self.rho0, self.jd_loops)

    def _loop_b(self, stage, body):
        pairs, _, out = self._records()
        self.K["k_loop_b"][_grid(self.nf)](self.nf, pairs, self._jflat, self.kc, stage.mu_loops,
                                           self.rho_off, body, out)

    def _sums(self, pos, vel, rho, mass, body, a_tank, stage, full, rotation):
        if rotation is not None:  # a rotating tank: the per-particle frame terms (frame.py)
            fr = self._frame
            self.K["k_frame"][_grid(self.nchunks)](self.nchunks, self.nf, pos, vel, mass,
                                                   fr[3:6], fr[6:9], fr[9:12], self.acc,
                                                   self.part_frame)
        _, _, out = self._records()
        self.K["k_block_sums"][_grid(self.nchunks)](
            self.nchunks, self.nf, Particles(pos, vel, rho, mass), out,
            StageFields(self.shift, self.mu_t, self.nu_delta), body,
            self.stage_records(stage).sums, full, self.part)
        self.K["k_combine"][1, 1](self.part, self.cuda.to_device(
            np.ascontiguousarray(a_tank, np.float64)), self.sums)
        if rotation is not None:  # the frame's power into P_NF, its force out of Fg
            self.K["k_frame_sums"][1, 1](self.part_frame, self.sums)
        return self.sums.copy_to_host()

    # -- RK4 combination ---------------------------------------------------------------------
    def rk_stage_input(self, state, w_prev, first, c_dt):
        """See CpuBackend.rk_stage_input; y0 is the state copied up by the stage-1 ``rates``
        (the loop calls ``step`` right after ``rates`` of the same state)."""
        kpos, kvel, krho = self.k
        ypos, yvel, yrho = self.y
        vel_prev = self.s_vel if first else yvel
        self.K["k_accumulate_next"][_grid(self.nf)](
            self.nf, w_prev, first, vel_prev, self.shift, self.acc, self.drho, kpos, kvel, krho,
            c_dt, self.s_pos, self.s_vel, self.s_rho, ypos, yvel, yrho)
        return self.y

    def rk_finish(self, state, dt6):
        """The last stage into k_sum, y0 + dt/6 k_sum and the reflection safety net on the
        device; the new state copied back into ``state``."""
        kpos, kvel, krho = self.k
        self.K["k_finish_step"][_grid(self.nf)](self.nf, self.y[1], self.shift, self.acc,
                                                self.drho, kpos, kvel, krho, dt6, self.s_pos,
                                                self.s_vel, self.s_rho, self.d_bounds, self.hits)
        self.s_pos.copy_to_host(state.pos)
        self.s_vel.copy_to_host(state.vel)
        self.s_rho.copy_to_host(state.rho)
        self._reflections = int(self.hits.copy_to_host().sum())

    def stage_nonfinite(self):
        ypos, acc, drho = self.y[0].copy_to_host(), self.acc.copy_to_host(), self.drho.copy_to_host()
        bad = ~(np.isfinite(acc).all(axis=1) & np.isfinite(drho) & np.isfinite(ypos).all(axis=1))
        i = int(np.argmax(bad))
        return i, ypos[i], acc[i], drho[i]

    def fluid_accelerations(self):
        """(acc, wall_acc) of the fluid particles at the latest stage, copied to the host (the
        moments, at sample times only)."""
        return self.acc.copy_to_host(), self.wall_acc.copy_to_host()

    def rows(self):
        """(positions, pressures, volumes) of every row of the latest stage, copied to the host
        (the pressure probes, at sample times only)."""
        jd = self.jd.copy_to_host()
        return jd[:, J_X:J_X + 3], jd[:, J_P], jd[:, J_VOL]

    def reflect_inside(self, state):
        """Particles reflected in the last step (done on the device by rk_finish)."""
        n, self._reflections = self._reflections, 0
        return n
