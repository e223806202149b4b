"""The CUDA backend (numba.cuda; docs/backends.md).

The physics is not copied: every kernel here is one thread per row calling the same per-row
functions the CPU loops call (rates.loop_a_row, vicinity_row, shifting_row, loop_b_row,
backends.cpu.load_row, finish_row, accumulate_next_row, axpy_row, reflect_row,
neighbors.compact_row, diagnostics._block_sums and combine_blocks).  Pair loops in gather form
(one thread per fluid particle, no atomics), in the precision of model.precision with a float64
state, as on the CPU.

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

import os

import numpy as np

from solver.physics.constants import G
from solver.sph import diagnostics as dg
from solver.sph.backends.cpu import (
    accumulate_next_row,
    accumulate_row,
    axpy_row,
    displacement_row,
    finish_row,
    load_row,
    reflect_row,
)
from solver.sph.kernels import wendland_w
from solver.sph.neighbors import cell_grid, cell_index, cell_row, compact_row, count_or_fill_row
from solver.sph.rates import (
    J_GR,
    J_MT,
    J_ND,
    J_P,
    J_RHO,
    J_S,
    J_U,
    J_UV,
    J_VOL,
    J_X,
    NJ,
    loop_a_row,
    loop_b_row,
    loop_constants,
    shifting_row,
    vicinity_row,
)
from solver.sph.walls import ghost_count_row, ghost_fill_row

THREADS = 128  # threads per block
SUM_CHUNKS = 1024  # particle chunks of the stage sums (a fixed order whatever the launch)


def cuda_status():
    """(True, "") if the cuda backend can run here, else (False, what is missing)."""
    try:
        from numba import cuda
    except Exception as exc:  # numba without its CUDA target
        return False, (f"numba.cuda cannot be imported ({exc}); install the GPU extra: "
                       "pip install -e '.[gpu]'")
    if os.environ.get("NUMBA_ENABLE_CUDASIM") == "1":
        if os.environ.get("NUMBA_DISABLE_JIT") != "1":
            # the simulator runs the kernels as Python and calls the shared row functions, which
            # are numba-compiled CPU functions: it fails inside a kernel ("can't unbox array")
            return False, ("NUMBA_ENABLE_CUDASIM=1 (numba's CUDA simulator) also needs "
                           "NUMBA_DISABLE_JIT=1: set both to simulate the GPU on the CPU (slow, "
                           "for tests), or unset NUMBA_ENABLE_CUDASIM to use a real GPU")
        return True, ""
    try:
        ok = cuda.is_available()
    except Exception as exc:  # a broken driver or toolkit
        return False, f"CUDA is not usable here ({type(exc).__name__}: {exc})"
    if not ok:
        return False, ("no usable CUDA GPU here (no NVIDIA driver or device found by numba.cuda); "
                       "run on a machine with an NVIDIA GPU and numba-cuda "
                       "(pip install -e '.[gpu]'), or set NUMBA_ENABLE_CUDASIM=1 for the "
                       "(slow) simulator")
    return True, ""


_KERNELS = None
cuda = None  # numba.cuda, imported by _kernels (a module global: the simulator swaps it)


def _kernels():
    """The CUDA kernels, compiled on first use (importing this module needs no GPU)."""
    global _KERNELS, cuda
    if _KERNELS is not None:
        return _KERNELS
    from numba import cuda as _cuda
    cuda = _cuda

    @cuda.jit(cache=True)
    def k_load(nt, nf, pos, vel, rho, mass, c2, inv_c2, rho0, parent, code, bounds, g_eff,
               no_slip, clone, pos_all, u_fs, u_vis, rho_all, p_all, vol_all, jd, single, x_off,
               jd32):
        k = cuda.grid(1)
        if k < nt:
            load_row(k, nf, pos, vel, rho, mass, c2, inv_c2, rho0, parent, code, bounds, g_eff,
                     no_slip, clone, pos_all, u_fs, u_vis, rho_all, p_all, vol_all, jd, single,
                     x_off, jd32)

    @cuda.jit(fastmath=True, cache=True)
    def k_loop_a(nf, start, end, idx, jd, kc, w_dx, les_coef, delta_coef, delta_const,
                 nu_delta_cap, shift_coef, lam, lmat, normal, shift_raw, grad_rho, norm_d,
                 nu_delta, mu_t, n_neigh):
        i = cuda.grid(1)
        if i < nf:
            loop_a_row(i, start, end, idx, jd, kc, w_dx, les_coef, delta_coef, delta_const,
                       nu_delta_cap, shift_coef, lam, lmat, normal, shift_raw, grad_rho, norm_d,
                       nu_delta, mu_t, n_neigh)

    @cuda.jit(cache=True)
    def k_ghost_lambda(nf, ng, parent, lam):
        g = cuda.grid(1)
        if g < ng:
            lam[nf + g] = lam[parent[g]]

    @cuda.jit(cache=True)
    def k_clear(n, flags):
        i = cuda.grid(1)
        if i < n:
            flags[i] = False

    @cuda.jit(fastmath=True, cache=True)
    def k_vicinity(nf, start, end, idx, jd, kc, lam, parent, near):
        p = cuda.grid(1)
        if p < nf:
            vicinity_row(p, nf, start, end, idx, jd, kc, lam, parent, near)

    @cuda.jit(fastmath=True, cache=True)
    def k_shifting(nf, start, end, idx, jd, kc, lam, lmat, normal, shift_raw, n_neigh, u_cap,
                   vicinity, near_surface, lambda_normal, enabled, shift):
        i = cuda.grid(1)
        if i < nf:
            shifting_row(i, start, end, idx, jd, kc, lam, lmat, normal, shift_raw, n_neigh, u_cap,
                         vicinity, near_surface, lambda_normal, enabled, shift)

    @cuda.jit(cache=True)
    def k_finish(nt, nf, parent, code, g_eff, inv_c2, clone, rho_all, shift, grad_rho, nu_delta,
                 mu_t, jd, single, x_off, rho0, jd32):
        k = cuda.grid(1)
        if k < nt:
            finish_row(k, nf, parent, code, g_eff, inv_c2, clone, rho_all, shift, grad_rho,
                       nu_delta, mu_t, jd, single, x_off, rho0, jd32)

    @cuda.jit(fastmath=True, cache=True)
    def k_loop_b(nf, start, gstart, end, idx, jd, kc, mu, rho_off, body, drho_dt, acc, wall_acc,
                 pv, pt, pd, psc, psm, pw):
        i = cuda.grid(1)
        if i < nf:
            loop_b_row(i, start, gstart, end, idx, jd, kc, mu, rho_off, body, drho_dt, acc,
                       wall_acc, pv, pt, pd, psc, psm, pw)

    @cuda.jit(cache=True)
    def k_block_sums(nchunks, nf, pos, vel, rho, mass, shift, acc, wall_acc, drho_dt, mu_t,
                     nu_delta, pv, pt, pd, psc, psm, pw, body, g, c0, rho0, mu, two_h, bounds,
                     tol, full, part):
        c = cuda.grid(1)
        if c < nchunks:
            dg._block_sums(c * nf // nchunks, (c + 1) * nf // nchunks, pos, vel, rho, mass, shift,
                           acc, wall_acc, drho_dt, mu_t, nu_delta, pv, pt, pd, psc, psm, pw, body,
                           g, c0, rho0, mu, two_h, bounds, tol, full, part[c])

    @cuda.jit(cache=True)
    def k_combine(part, a_tank, out):
        if cuda.grid(1) == 0:  # one thread: the chunks in their order
            dg.combine_blocks(part, a_tank, out)

    @cuda.jit(cache=True)
    def k_displacements(nchunks, nf, pos, ref, ref2, out):
        c = cuda.grid(1)
        if c < nchunks:
            m1 = m2 = 0.0
            for i in range(c * nf // nchunks, (c + 1) * nf // nchunks):
                d, d2 = displacement_row(i, pos, ref, ref2)
                m1 = max(m1, d)
                m2 = max(m2, d2)
            out[c, 0] = m1
            out[c, 1] = m2

    @cuda.jit(cache=True)
    def k_compact(nf, start, gstart, idx, pos, cut2, cidx, cgstart, cend):
        i = cuda.grid(1)
        if i < nf:
            compact_row(i, start, gstart, idx, pos, cut2, cidx, cgstart, cend)

    @cuda.jit(cache=True)
    def k_accumulate_next(nf, w, reset, vel, shift, acc, drho, kpos, kvel, krho, c, pos0, vel0,
                          rho0_, ypos, yvel, yrho):
        i = cuda.grid(1)
        if i < nf:
            accumulate_next_row(i, w, reset, vel, shift, acc, drho, kpos, kvel, krho, c, pos0,
                                vel0, rho0_, ypos, yvel, yrho)

    @cuda.jit(cache=True)
    def k_finish_step(nf, vel, shift, acc, drho, kpos, kvel, krho, dt6, pos0, vel0, rho0_,
                      bounds, hits):
        i = cuda.grid(1)
        if i < nf:
            accumulate_row(i, 1.0, False, vel, shift, acc, drho, kpos, kvel, krho)
            axpy_row(i, pos0, vel0, rho0_, dt6, kpos, kvel, krho, pos0, vel0, rho0_)
            hits[i] = reflect_row(i, pos0, vel0, bounds)

    # -- ghosts and the Verlet list on the device ---------------------------------------------
    @cuda.jit(cache=True)
    def k_ghost_count(nf, pos, bounds, reach, counts):
        i = cuda.grid(1)
        if i < nf:
            counts[i] = ghost_count_row(i, pos, bounds, reach)

    @cuda.jit(cache=True)
    def k_ghost_fill(nf, pos, bounds, reach, offsets, parent, code):
        i = cuda.grid(1)
        if i < nf:
            ghost_fill_row(i, offsets[i], pos, bounds, reach, parent, code)

    @cuda.jit(cache=True)
    def k_cells(nt, pos, lo, inv_cell, ncell, cc, cell_of, cell_count):
        p = cuda.grid(1)
        if p < nt:
            cell_row(p, pos, lo, inv_cell, ncell, cc)
            c = cell_index(p, cc, ncell)
            cell_of[p] = c
            cuda.atomic.add(cell_count, c, 1)  # a per-cell counter, not particle data

    @cuda.jit(cache=True)
    def k_cell_fill(nt, cell_of, fill, order):
        p = cuda.grid(1)
        if p < nt:
            order[cuda.atomic.add(fill, cell_of[p], 1)] = p

    @cuda.jit(cache=True)
    def k_cell_sort(ncells, cell_start, order):
        """Each cell's particles in index order (the fill above is in arrival order): the same
        order as the CPU's counting sort, so the lists are those of the CPU backend."""
        c = cuda.grid(1)
        if c < ncells:
            for a in range(cell_start[c] + 1, cell_start[c + 1]):
                v = order[a]
                b = a - 1
                while b >= cell_start[c] and order[b] > v:
                    order[b + 1] = order[b]
                    b -= 1
                order[b + 1] = v

    @cuda.jit(cache=True)
    def k_sorted(nt, pos, order, ps):
        s = cuda.grid(1)
        if s < nt:
            p = order[s]
            ps[s, 0] = pos[p, 0]
            ps[s, 1] = pos[p, 1]
            ps[s, 2] = pos[p, 2]

    @cuda.jit(cache=True)
    def k_neigh(nf, pos, ps, order, cc, ncell, cell_start, cut2, start, n_fluid, idx, fill_pass,
                counts, fluid):
        i = cuda.grid(1)
        if i < nf:
            c, f = count_or_fill_row(i, pos, ps, order, nf, cc, ncell, cell_start, cut2, start,
                                     n_fluid, idx, fill_pass)
            if not fill_pass:
                counts[i] = c
                fluid[i] = f

    _KERNELS = {k: v for k, v in locals().items() if k.startswith("k_")}
    _KERNELS["cuda"] = _cuda
    return _KERNELS


def _grid(n):
    return (max(1, (n + THREADS - 1) // THREADS), THREADS)


class CudaBackend:
    """Stage evaluation and RK4 stage sums on one NVIDIA GPU (the interface of CpuBackend)."""

    name = "cuda"

    def __init__(self, disc):
        ok, why = cuda_status()
        if not ok:
            from solver.sph.backends import BackendUnavailable
            raise BackendUnavailable(f"backend cuda: {why}")
        self.K = _kernels()
        self.cuda = self.K["cuda"]
        self.disc = disc
        self.h, self.two_h = disc.h, disc.two_h
        self.skin, self.inner_skin = disc.skin, disc.inner_skin
        self.bounds = np.array(disc.bounds)
        self.c0, self.rho0 = disc.c0, disc.rho0
        self.single = disc.single
        ftype = disc.ftype
        self.kc = loop_constants(self.h, ftype)
        self.w_dx_c = ftype(wendland_w(disc.dx, disc.h))
        self.rho_off = ftype(self.rho0 if self.single else 0.0)
        self.x_off = 0.5 * self.bounds
        cu = self.cuda
        self.d_kc, self.d_bounds, self.d_x_off = (cu.to_device(self.kc), cu.to_device(self.bounds),
                                                  cu.to_device(self.x_off))
        self.d_ref = None  # the list reference positions (device; ref_pos / inner_ref: host copies)
        self.d_inner = None
        self.n_rebuilds = 0
        self.n_inner_rebuilds = 0
        self.nf = -1
        self._reflections = 0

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
        sort into cells and two passes (count, fill) over the 27 neighbouring cells."""
        K, cu = self.K, self.cuda
        nf, nt = self.nf, self.nt
        reach = self.disc.reach
        lo, ncell, inv_cell = cell_grid(reach, -reach * np.ones(3), self.bounds + reach)
        ncells = int(np.prod(ncell))
        d_ncell = cu.to_device(ncell)
        cc = cu.device_array((nt, 3), np.int64)
        cell_of = cu.device_array(nt, np.int64)
        cell_count = cu.to_device(np.zeros(ncells, np.int64))
        K["k_cells"][_grid(nt)](nt, self.pos_all, cu.to_device(lo), cu.to_device(inv_cell),
                                d_ncell, cc, cell_of, cell_count)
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
        K["k_neigh"][_grid(nf)](nf, self.pos_all, ps, order, cc, d_ncell, d_cell_start, cut2,
                                dstart, dstart, dummy, False, counts, fluid)
        start = self._prefix(counts)
        fl = fluid.copy_to_host()
        self.start = cu.to_device(start)
        self.gstart = cu.to_device(start[:-1] + fl)
        self.idx = cu.device_array(max(1, int(start[-1])), np.int32)
        K["k_neigh"][_grid(nf)](nf, self.pos_all, ps, order, cc, d_ncell, d_cell_start, cut2,
                                self.start, cu.to_device(fl), self.idx, True, counts, fluid)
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

    def _load(self, pos, vel, rho, mass, body, stage):
        c2 = self.c0 * self.c0
        self.K["k_load"][_grid(self.nt)](
            self.nt, self.nf, pos, vel, rho, mass, c2, 1.0 / c2, self.rho0, self.parent,
            self.code, self.d_bounds, body, stage.no_slip, False, self.pos_all, self.u_fs,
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

    # -- one stage ---------------------------------------------------------------------------
    def rates(self, t, pos, vel, rho, mass, body, a_tank, stage, full=True, rotation=None):
        """One RK stage (see CpuBackend.rates); returns the stage sums (host array). A rotating
        tank (``rotation``) is not implemented here: Solver refuses it before the first stage."""
        assert rotation is None, "the cuda backend has no rotating-frame terms"
        K, cu = self.K, self.cuda
        pos, vel, rho, mass = self._device_state(pos, vel, rho, mass)
        nf = pos.shape[0]
        stale = self.d_ref is None or self.d_ref.shape[0] != nf or self.d_inner is None
        d_outer = d_inner = 0.0
        if not stale:
            K["k_displacements"][_grid(self.nchunks)](self.nchunks, nf, pos, self.d_ref,
                                                      self.d_inner, self.disp)
            d = self.disp.copy_to_host()
            d_outer, d_inner = float(d[:, 0].max()), float(d[:, 1].max())
        rebuild, inner = self.disc.list_refresh(stale, d_outer, d_inner)
        d_body = cu.to_device(np.ascontiguousarray(body, dtype=np.float64))
        if rebuild:
            self._rebuild(pos)
        self._load(pos, vel, rho, mass, d_body, stage)
        if rebuild:
            self._build_list()
        if inner:
            self._compact_list(pos)
        disc = self.disc
        jflat = self.jd_loops.reshape(self.nt * NJ)
        gf, gt = _grid(nf), _grid(self.nt)
        K["k_loop_a"][gf](nf, self.start, self.cend, self.cidx, jflat, self.d_kc, self.w_dx_c,
                          stage.les_coef, stage.delta_coef, stage.delta_const, disc.nu_delta_cap,
                          stage.shift_coef, self.d_lam, self.lmat, self.normal, self.shift_raw,
                          self.grad_rho, self.norm_d, self.nu_delta, self.mu_t, self.n_neigh)
        if self.ng:
            K["k_ghost_lambda"][_grid(self.ng)](nf, self.ng, self.parent, self.d_lam)
        if disc.vicinity and disc.shifting:
            K["k_clear"][gf](nf, self.near_surface)
            K["k_vicinity"][gf](nf, self.start, self.cend, self.cidx, jflat, self.d_kc, self.d_lam,
                                self.parent, self.near_surface)
        K["k_shifting"][gf](nf, self.start, self.cend, self.cidx, jflat, self.d_kc, self.d_lam,
                            self.lmat, self.normal, self.shift_raw, self.n_neigh, stage.u_cap,
                            disc.vicinity, self.near_surface, disc.lambda_normal, disc.shifting,
                            self.shift)
        K["k_finish"][gt](self.nt, nf, self.parent, self.code, d_body, 1.0 / (self.c0 * self.c0),
                          False, self.rho_all, self.shift, self.grad_rho, self.nu_delta, self.mu_t,
                          self.jd, self.single, self.d_x_off, self.rho0, self.jd_loops)
        pv, pt, pd, psc, psm, pw = self.powers
        K["k_loop_b"][gf](nf, self.start, self.cgstart, self.cend, self.cidx, jflat, self.d_kc,
                          stage.mu_loops, self.rho_off, d_body, self.drho, self.acc,
                          self.wall_acc, pv, pt, pd, psc, psm, pw)
        K["k_block_sums"][_grid(self.nchunks)](
            self.nchunks, nf, pos, vel, rho, mass, self.shift, self.acc, self.wall_acc,
            self.drho, self.mu_t, self.nu_delta, pv, pt, pd, psc, psm, pw, d_body, G, self.c0,
            self.rho0, stage.mu, self.two_h, self.d_bounds, self.two_h, full, self.part)
        K["k_combine"][1, 1](self.part, cu.to_device(np.ascontiguousarray(a_tank, np.float64)),
                             self.sums)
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
