"""The CUDA backend (numba.cuda; issue 15, docs/backends.md).

The physics is not copied: every kernel here is one thread per row calling the same per-row
functions the CPU loops call (rates.loop_a_row, vicinity_row, shifting_row, loop_b_row,
backends.cpu.load_row, finish_row, accumulate_next_row, axpy_row, reflect_row,
neighbors.compact_row, diagnostics._block_sums and combine_blocks).  Pair loops in gather form
(one thread per fluid particle, no atomics), in the precision of model.precision with a float64
state, as on the CPU.

What lives on the device: the particle rows, the ghost rows, both neighbour lists, the RK4
stage states and sums, the per-particle powers; the stage sums are reduced on the device in a
fixed order (SUM_CHUNKS particle chunks, then the chunks in order), so a run is reproducible.

What does not, yet (measured cost on a GPU still to come): the ghost set and the Verlet list
are built on the host when a particle has moved half the skin (positions copied back, the list
copied up; the inner list is compacted on the device); the integrator state is copied up at
the first stage of a step and back after it (the host ``State`` stays the loop's state, which
keeps samples, snapshots, checkpoints and the settling damping unchanged and checkpoints
interchangeable with the CPU backend).

Runs without a GPU under numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``): slow (the
kernels are interpreted), for tests on a few hundred particles.
"""
from __future__ import annotations

import os

import numpy as np

from .. import diagnostics as dg
from ..case import G
from ..kernels import wendland_w
from ..neighbors import build_neighbour_list_split, compact_row
from ..rates import (J_GR, J_MT, J_ND, J_P, J_RHO, J_S, J_U, J_UV, J_VOL, J_X, NJ, loop_a_row,
                     loop_b_row, loop_constants, shifting_row, vicinity_row)
from ..walls import generate_ghosts
from .cpu import (accumulate_next_row, accumulate_row, axpy_row, displacement_row, finish_row,
                  load_row, reflect_row)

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
            from . import BackendUnavailable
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
        self.ref_pos = None  # host copies (checkpoints, settle cache)
        self.inner_ref = None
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
    def _rebuild(self, pos_host):
        parent, code = generate_ghosts(pos_host, self.bounds, self.disc.reach)
        cu = self.cuda
        self.parent, self.code = cu.to_device(parent), cu.to_device(code)
        self._allocate(pos_host.shape[0], parent.shape[0])
        self.ref_pos = pos_host.copy()
        self.d_ref = cu.to_device(self.ref_pos)
        self.n_rebuilds += 1

    def _build_list(self):
        reach = self.disc.reach
        pos_all = self.pos_all.copy_to_host()
        start, idx, gstart = build_neighbour_list_split(np.ascontiguousarray(pos_all), self.nf,
                                                        reach, -reach * np.ones(3),
                                                        self.bounds + reach)
        cu = self.cuda
        self.start, self.idx, self.gstart = cu.to_device(start), cu.to_device(idx), cu.to_device(gstart)
        self.cidx = cu.device_array(max(1, idx.shape[0]), np.int32)
        self.cgstart = cu.device_array(self.nf, np.int64)
        self.cend = cu.device_array(self.nf, np.int64)

    def _compact_list(self, pos):
        """Inner list from the Verlet list on the device; ``pos``: the fluid positions (device)."""
        cut = self.disc.inner_cut
        self.K["k_compact"][_grid(self.nf)](self.nf, self.start, self.gstart, self.idx,
                                            self.pos_all, cut * cut, self.cidx, self.cgstart,
                                            self.cend)
        self.inner_ref = pos.copy_to_host()
        self.d_inner = self.cuda.to_device(self.inner_ref)
        self.n_inner_rebuilds += 1

    def restore_neighbour_list(self, ref_pos, inner_ref, rho, mass, body):
        """The ghost set and both lists exactly as built at ``ref_pos`` / ``inner_ref``."""
        nf = ref_pos.shape[0]
        self._state_buffers(nf)
        cu = self.cuda
        self._rebuild(np.ascontiguousarray(ref_pos))
        self.n_rebuilds -= 1
        zero = np.zeros_like(ref_pos)
        d_rho, d_mass = cu.to_device(rho), cu.to_device(mass)
        self._load(cu.to_device(ref_pos), cu.to_device(zero), d_rho, d_mass, body,
                   self.disc.settling)
        self._build_list()
        d_inner = cu.to_device(np.ascontiguousarray(inner_ref))
        self._load(d_inner, cu.to_device(zero), d_rho, d_mass, body, self.disc.settling)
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
    def rates(self, t, pos, vel, rho, mass, body, a_tank, stage, full=True):
        """One RK stage (see CpuBackend.rates); returns the stage sums (host array)."""
        K, cu = self.K, self.cuda
        pos, vel, rho, mass = self._device_state(pos, vel, rho, mass)
        nf = pos.shape[0]
        rebuild = self.ref_pos is None or self.ref_pos.shape[0] != nf or self.inner_ref is None
        d_outer = d_inner = 0.0
        if not rebuild:
            K["k_displacements"][_grid(self.nchunks)](self.nchunks, nf, pos, self.d_ref,
                                                      self.d_inner, self.disp)
            d = self.disp.copy_to_host()
            d_outer, d_inner = float(d[:, 0].max()), float(d[:, 1].max())
        rebuild = rebuild or d_outer > (0.5 * self.skin) ** 2
        inner = rebuild or d_inner > (0.5 * self.inner_skin) ** 2
        if inner and d_outer > (0.5 * (self.skin - self.inner_skin)) ** 2:
            rebuild = True
        d_body = cu.to_device(np.ascontiguousarray(body, dtype=np.float64))
        if rebuild:
            self._rebuild(pos.copy_to_host())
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

    def reflect_inside(self, state):
        """Particles reflected in the last step (done on the device by rk_finish)."""
        n, self._reflections = self._reflections, 0
        return n
