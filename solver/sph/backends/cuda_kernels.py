"""The CUDA kernels of the cuda backend: one thread per row, each calling the shared per-row
functions (rows.py, rates.py, walls.py, frame.py, neighbors.py, diagnostics.py); compiled on
first use, so that importing this module needs no GPU. ``cuda_status`` says whether they can run
here."""
from __future__ import annotations

import os

from solver.sph import diagnostics as dg
from solver.sph.backends.rows import (accumulate_next_row, accumulate_row, axpy_row,
                                      displacement_row, finish_row, load_row, reflect_row)
from solver.sph.frame import add_frame_sums, frame_block
from solver.sph.neighbors import cell_index, cell_row, compact_row, count_or_fill_row
from solver.sph.rates import loop_a_row, loop_b_row, shifting_row, vicinity_row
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
    _KERNELS = {**_stage_kernels(), **_step_kernels(), **_list_kernels()}
    _KERNELS["cuda"] = _cuda
    return _KERNELS


def _grid(n):
    return (max(1, (n + THREADS - 1) // THREADS), THREADS)


def _stage_kernels():
    """The kernels of one RK stage: rows, loop A, shifting, loop B, the stage sums."""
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
    def k_loop_a(nf, pairs, jd, kc, co, geo):
        i = cuda.grid(1)
        if i < nf:
            loop_a_row(i, pairs, jd, kc, co, geo)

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
    def k_vicinity(nf, pairs, jd, kc, lam, parent, near):
        p = cuda.grid(1)
        if p < nf:
            vicinity_row(p, nf, pairs, jd, kc, lam, parent, near)

    @cuda.jit(fastmath=True, cache=True)
    def k_shifting(nf, pairs, jd, kc, geo, rule, near_surface, shift):
        i = cuda.grid(1)
        if i < nf:
            shifting_row(i, pairs, jd, kc, geo, rule, near_surface, shift)

    @cuda.jit(cache=True)
    def k_finish(nt, nf, parent, code, g_eff, inv_c2, clone, rho_all, shift, grad_rho, nu_delta,
                 mu_t, jd, single, x_off, rho0, jd32):
        k = cuda.grid(1)
        if k < nt:
            finish_row(k, nf, parent, code, g_eff, inv_c2, clone, rho_all, shift, grad_rho,
                       nu_delta, mu_t, jd, single, x_off, rho0, jd32)

    @cuda.jit(fastmath=True, cache=True)
    def k_loop_b(nf, pairs, jd, kc, mu, rho_off, body, out):
        i = cuda.grid(1)
        if i < nf:
            loop_b_row(i, pairs, jd, kc, mu, rho_off, body, out)

    @cuda.jit(cache=True)
    def k_frame(nchunks, nf, pos, vel, mass, omega, alpha, pivot, acc, part):
        c = cuda.grid(1)
        if c < nchunks:  # a rotating tank: the frame terms into acc, a chunk's sums into part[c]
            frame_block(c * nf // nchunks, (c + 1) * nf // nchunks, pos, vel, mass, omega, alpha,
                        pivot, acc, part[c])

    @cuda.jit(cache=True)
    def k_frame_sums(part, sums):
        if cuda.grid(1) == 0:  # one thread: the chunks in their order
            add_frame_sums(part, sums)

    @cuda.jit(cache=True)
    def k_block_sums(nchunks, nf, fluid, rates, fields, body, consts, full, part):
        c = cuda.grid(1)
        if c < nchunks:
            dg._block_sums(c * nf // nchunks, (c + 1) * nf // nchunks, fluid, rates, fields, body,
                           consts, full, part[c])

    @cuda.jit(cache=True)
    def k_combine(part, a_tank, out):
        if cuda.grid(1) == 0:  # one thread: the chunks in their order
            dg.combine_blocks(part, a_tank, out)
    return {k: v for k, v in locals().items() if k.startswith("k_")}


def _step_kernels():
    """The list displacements, the inner-list compaction and the RK4 combination."""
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
    return {k: v for k, v in locals().items() if k.startswith("k_")}


def _list_kernels():
    """The ghost set and the cell-list build of the Verlet list."""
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
    def k_neigh(nf, cand, start, n_fluid, idx, fill_pass, counts, fluid):
        i = cuda.grid(1)
        if i < nf:
            c, f = count_or_fill_row(i, cand, start, n_fluid, idx, fill_pass)
            if not fill_pass:
                counts[i] = c
                fluid[i] = f
    return {k: v for k, v in locals().items() if k.startswith("k_")}
